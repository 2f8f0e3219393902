"""nullspace_posture: OSC's null-space target is the current waypoint's IK solution, or robosuite's start."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("robosuite")

from at_suite.agents.servo import ServoPolicy  # noqa: E402
from at_suite.envs import EnvConfigError  # noqa: E402
from at_suite.envs.gymnasium_env import make_gymnasium_env  # noqa: E402

# a WaypointReach episode (its defaults) where the servo stalls with joint 6 on its limit under
# robosuite's start posture and completes with the waypoint's (benchmarks/servo_failures.py)
STALL_SEED = 1052


def null_target(env) -> np.ndarray:
    robot = env.robots[0]
    return np.array(robot.part_controllers[robot.arms[0]].initial_joint, dtype=float)


def site_pose_base(env, q):
    """Base-frame pose of the controlled site with the arm at ``q``."""
    pos, R = env._posture_solver.site_pose(env.sim.data.qpos, q)
    R_bw, p_bw = env.base_T_world[:3, :3], env.base_T_world[:3, 3]
    return R_bw @ pos + p_bw, R_bw @ R


@pytest.mark.parametrize("fast_control", [True, False])
def test_waypoint_posture_reaches_each_current_waypoint(fast_control):
    gym_env = make_gymnasium_env("WaypointReach", fast_control=fast_control)
    env = gym_env.unwrapped.env
    seen = set()
    servo = ServoPolicy(gym_env.observation_spec)
    obs, _ = gym_env.reset(seed=3)
    for _ in range(300):
        index = env.sequencer.index
        if index not in seen and not env.sequencer.done:
            seen.add(index)
            q0 = null_target(env)
            if fast_control:
                np.testing.assert_array_equal(env._fast._q0, q0)
            pos, R = site_pose_base(env, q0)
            wp = env.sequencer.current
            assert np.linalg.norm(pos - wp.position) < 2e-3 and np.linalg.norm(R - wp.rotation) < 5e-3
        obs, _, terminated, truncated, _ = gym_env.step(servo.action(obs))
        if terminated or truncated:
            break
    assert len(seen) >= 2  # the target moved on with the sequencer
    gym_env.close()


def test_start_posture_is_robosuites():
    gym_env = make_gymnasium_env("WaypointReach", nullspace_posture="start")
    gym_env.reset(seed=3)
    env = gym_env.unwrapped.env
    np.testing.assert_allclose(null_target(env), env.sim.data.qpos[env._arm_qpos_idx], atol=1e-12)
    gym_env.close()


def test_waypoint_posture_frees_a_joint_limit_stall():
    results = {}
    for posture in ("start", "waypoint"):
        gym_env = make_gymnasium_env("WaypointReach", nullspace_posture=posture)
        servo = ServoPolicy(gym_env.observation_spec)
        obs, _ = gym_env.reset(seed=STALL_SEED)
        done = False
        while not done:
            obs, _, terminated, truncated, info = gym_env.step(servo.action(obs))
            done = terminated or truncated
        results[posture] = info["is_success"]
        gym_env.close()
    assert results == {"start": False, "waypoint": True}


def test_unknown_posture_is_rejected_by_name():
    with pytest.raises(EnvConfigError, match="nullspace_posture"):
        make_gymnasium_env("WaypointReach", nullspace_posture="ik")
