"""Arms other than Panda: the envs build, run on the fast control path, and track position goals."""

import numpy as np
import pytest
import robosuite

import at_suite  # noqa: F401
from at_suite.agents import ServoPolicy


@pytest.mark.slow
@pytest.mark.parametrize("robot", ["IIWA", "UR5e"])
def test_waypoint_reach_other_arm_servo_reaches_position(robot):
    env = robosuite.make("WaypointReach", robots=robot, n_waypoints=1, horizon=120)
    assert env.fast_arm_control is not None
    obs = env.reset(seed=0)
    start_error = env.waypoint_errors()["position_error"]
    policy = ServoPolicy(env.observation_spec_flat)
    openings = []
    for _ in range(env.horizon):
        obs, _, done, info = env.step(policy.action(obs["at-state"]))
        openings.append(env.gripper_opening())
        if done:
            break
    assert np.all(np.isfinite(obs["at-state"]))
    assert info["position_error"] < 0.01 < start_error
    assert info["orientation_error"] < np.deg2rad(5)
    # the opening is a distance in metres for every gripper, and follows the gripper goal
    assert 0.0 <= min(openings) and max(openings) < 0.2
    goal_closed = env.sequencer.current.gripper_closed
    assert (openings[-1] < openings[0]) == goal_closed or abs(openings[-1] - openings[0]) < 1e-3


def test_unsupported_controller_asks_for_fast_control_false():
    from robosuite.controllers import load_composite_controller_config

    from at_suite.envs import EnvConfigError

    cfg = load_composite_controller_config(controller="BASIC", robot="Panda")
    cfg["body_parts"]["right"]["type"] = "OSC_POSITION"
    with pytest.raises(EnvConfigError, match="fast_control"):
        robosuite.make("WaypointReach", robots="Panda", controller_configs=cfg)
