"""nullspace_posture: OSC's null-space target is the current waypoint's IK solution, or robosuite's start."""

from __future__ import annotations

import numpy as np
import pytest

from at_suite.agents.servo import ServoPolicy
from at_suite.envs import EnvConfigError
from at_suite.envs.gymnasium_env import make_gymnasium_env

# WaypointReach episodes (its defaults) where the servo stalls under robosuite's start posture, at rest
# short of the goal with a wrist joint on its limit (joint 6: the bias stalls of docs/experiments.md,
# "Why it failed on WaypointReach"; or joint 7), and completes with the waypoint posture. (seed, joint on its limit,
# 1-based); found with benchmarks/servo_failures.py --posture start on seeds 1000-1099 and 2000-2099.
JOINT_LIMIT_STALLS = [(1052, 6), (1083, 6), (1090, 7), (2006, 7)]


def null_target(env) -> np.ndarray:
    robot = env.robots[0]
    return np.array(robot.part_controllers[robot.arms[0]].initial_joint, dtype=float)


def site_pose_base(env, q):
    """Base-frame pose of the controlled site with the arm at ``q``."""
    return env.to_base(*env.posture_solver.site_pose(env.sim.data.qpos, q))


@pytest.mark.slow
@pytest.mark.parametrize("fast_control", [True, False])
def test_waypoint_posture_reaches_each_current_waypoint(fast_control):
    gym_env = make_gymnasium_env("WaypointReach", fast_control=fast_control)
    env = gym_env.unwrapped.robosuite_env
    seen = set()
    servo = ServoPolicy(gym_env.observation_spec)
    obs, _ = gym_env.reset(seed=3)
    for _ in range(300):
        index = env.sequencer.index
        if index not in seen and not env.sequencer.done:
            seen.add(index)
            q0 = null_target(env)
            if fast_control:
                np.testing.assert_array_equal(env.fast_arm_control.nullspace_target, q0)
            pos, R = site_pose_base(env, q0)
            wp = env.sequencer.current
            assert np.linalg.norm(pos - wp.position) < 2e-3 and np.linalg.norm(R - wp.rotation) < 5e-3
        obs, _, terminated, truncated, _ = gym_env.step(servo.action(obs))
        if terminated or truncated:
            break
    assert len(seen) >= 2  # the target moved on with the sequencer
    gym_env.close()


@pytest.mark.parametrize("seed", [3, 1083])
def test_start_posture_is_robosuites(seed):
    gym_env = make_gymnasium_env("WaypointReach", nullspace_posture="start")
    gym_env.reset(seed=seed)
    env = gym_env.unwrapped.robosuite_env
    np.testing.assert_allclose(null_target(env), env.sim.data.qpos[env.arm_qpos_indexes], atol=1e-12)
    gym_env.close()


def run_servo(posture: str, seed: int) -> tuple[bool, np.ndarray, float]:
    """One servo episode: its success, the arm joints' final margins to their limits (rad) and speed."""
    gym_env = make_gymnasium_env("WaypointReach", nullspace_posture=posture)
    env = gym_env.unwrapped.robosuite_env
    servo = ServoPolicy(gym_env.observation_spec)
    obs, _ = gym_env.reset(seed=seed)
    done = False
    while not done:
        obs, _, terminated, truncated, info = gym_env.step(servo.action(obs))
        done = terminated or truncated
    q = env.sim.data.qpos[env.arm_qpos_indexes]
    solver = env.posture_solver
    margin = np.minimum(q - solver.lower, solver.upper - q)
    speed = float(np.linalg.norm(env.sim.data.qvel[env.arm_qvel_indexes]))
    gym_env.close()
    return bool(info["is_success"]), margin, speed


@pytest.mark.slow
@pytest.mark.parametrize("seed,joint", JOINT_LIMIT_STALLS)
def test_waypoint_posture_frees_a_joint_limit_stall(seed, joint):
    success, margin, speed = run_servo("start", seed)
    assert not success and speed < 1e-2, (success, speed)  # stalled: the arm at rest off the goal
    assert int(np.argmin(margin)) + 1 == joint and margin.min() < 1e-2, margin  # on that joint's limit
    assert run_servo("waypoint", seed)[0]


def test_unknown_posture_is_rejected_by_name():
    with pytest.raises(EnvConfigError, match="nullspace_posture"):
        make_gymnasium_env("WaypointReach", nullspace_posture="ik")
