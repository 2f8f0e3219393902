"""PostureSolver: inverse kinematics inside the joint limits, deterministic, None when unreachable."""

from __future__ import annotations

import numpy as np
import pytest

from at_suite.controllers import PostureSolver
from at_suite.envs.gymnasium_env import make_gymnasium_env


@pytest.fixture(scope="module")
def setup():
    gym_env = make_gymnasium_env("WaypointReach", nullspace_posture="start")
    gym_env.reset(seed=0)
    env = gym_env.unwrapped.robosuite_env
    solver = env.make_posture_solver()
    assert isinstance(solver, PostureSolver)
    yield env, solver
    gym_env.close()


def test_solution_reaches_the_pose_inside_the_limits(setup):
    env, solver = setup
    q_now = env.sim.data.qpos[env.arm_qpos_indexes].copy()
    q_goal = q_now + np.array([0.3, 0.2, -0.2, 0.3, 0.4, -0.3, 0.5])
    pos, R = solver.site_pose(env.sim.data.qpos, q_goal)
    q = solver.nearest(env.sim.data.qpos, q_now, pos, R)
    assert q is not None
    assert np.all(q >= solver.lower - 1e-9) and np.all(q <= solver.upper + 1e-9)
    got_pos, got_R = solver.site_pose(env.sim.data.qpos, q)
    assert np.linalg.norm(got_pos - pos) < 2e-3 and np.linalg.norm(got_R - R) < 5e-3


@pytest.mark.slow
def test_nearest_is_the_closest_of_all_solutions_and_repeatable(setup):
    env, solver = setup
    q_now = env.sim.data.qpos[env.arm_qpos_indexes].copy()
    pos, R = solver.site_pose(env.sim.data.qpos, q_now + np.array([0.0, 0.3, 0.0, 0.4, 0.0, -0.2, 0.0]))
    found = solver.solutions(env.sim.data.qpos, q_now, pos, R)
    nearest = solver.nearest(env.sim.data.qpos, q_now, pos, R)
    assert len(found) >= 2
    assert np.linalg.norm(nearest - q_now) == pytest.approx(min(np.linalg.norm(q - q_now) for q in found))
    np.testing.assert_array_equal(nearest, solver.nearest(env.sim.data.qpos, q_now, pos, R))


@pytest.mark.slow
def test_unreachable_pose_gives_none(setup):
    env, solver = setup
    q_now = env.sim.data.qpos[env.arm_qpos_indexes].copy()
    pos, R = solver.site_pose(env.sim.data.qpos, q_now)
    assert solver.nearest(env.sim.data.qpos, q_now, pos + np.array([3.0, 0.0, 0.0]), R) is None
