"""PostureSolver: inverse kinematics inside the joint limits, deterministic, None when unreachable; the
numba kernel finds the solutions of the iteration with MuJoCo's kinematics."""

from __future__ import annotations

import numpy as np
import pytest

from at_suite.controllers import PostureSolver
from at_suite.errors import ConfigError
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


def reference(solver: PostureSolver, **options) -> PostureSolver:
    """The solver's iteration with MuJoCo's kinematics and Jacobian (``stall=None``: every start runs
    until it converges or its iterations are spent, the iteration as first written)."""
    return PostureSolver(solver.model, solver.site_id, solver.joint_ids, solver.qpos_idx, solver.dof_idx,
                         restarts=len(solver.restarts), backend="reference", **options)


def sample_goals(solver: PostureSolver, qpos: np.ndarray, n: int, seed: int = 7) -> list:
    """``n`` reachable site poses: the forward kinematics of random configurations inside the limits."""
    rng = np.random.default_rng(seed)
    return [solver.site_pose(qpos, q) for q in solver.draw_restarts(rng, n)]


def assert_same_solutions(a: list, b: list, atol: float = 1e-6) -> None:
    assert len(a) == len(b)
    for qa, qb in zip(a, b):
        np.testing.assert_allclose(qa, qb, rtol=0, atol=atol)


def test_kernel_finds_the_reference_solutions(setup):
    env, solver = setup
    assert solver.backend == "kernel"
    slow = reference(solver, stall=None)
    qpos = env.sim.data.qpos.copy()
    q_now = qpos[env.arm_qpos_indexes].copy()
    for pos, R in sample_goals(solver, qpos, 4):
        found = solver.solutions(qpos, q_now, pos, R)
        assert found
        assert_same_solutions(found, slow.solutions(qpos, q_now, pos, R))
        np.testing.assert_allclose(solver.nearest(qpos, q_now, pos, R), slow.nearest(qpos, q_now, pos, R),
                                   rtol=0, atol=1e-6)
        np.testing.assert_array_equal(solver.first(qpos, q_now, pos, R), found[0])


def test_restarts_are_drawn_inside_the_limits_and_repeatable(setup):
    env, solver = setup
    drawn = solver.draw_restarts(np.random.default_rng(3), 50)
    assert drawn.shape == (50, len(solver.qpos_idx))
    assert np.all(drawn >= solver.lower) and np.all(drawn <= solver.upper)
    np.testing.assert_array_equal(drawn, solver.draw_restarts(np.random.default_rng(3), 50))
    qpos = env.sim.data.qpos.copy()
    q_now = qpos[env.arm_qpos_indexes].copy()
    (pos, R), = sample_goals(solver, qpos, 1, seed=11)
    assert_same_solutions(solver.solutions(qpos, q_now, pos, R, solver.restarts),
                          solver.solutions(qpos, q_now, pos, R))
    fresh = solver.nearest(qpos, q_now, pos, R, drawn[:19])
    np.testing.assert_array_equal(fresh, solver.nearest(qpos, q_now, pos, R, drawn[:19].copy()))


# A free-floating base (a joint that is not the arm's above the chain), a hinge with a reference angle
# and an anchor off the body's origin on a tilted axis, two hinges in one body, a fixed body between
# joints and a rotated site: what the kernel reads from the model besides a plain serial chain.
FLOATING_ARM = """
<mujoco>
  <worldbody>
    <body name="base" pos="0.1 -0.2 0.5" quat="0.9 0.1 0.3 0.2">
      <freejoint/>
      <geom size="0.05" mass="1"/>
      <body name="l1" pos="0 0 0.1">
        <joint name="j1" type="hinge" axis="0.2 0.1 1" pos="0.01 0.02 0" range="-2.5 2.5" ref="0.3"/>
        <geom type="capsule" fromto="0 0 0 0 0 0.3" size="0.02"/>
        <body name="l2" pos="0 0 0.3" quat="0.7 0.7 0 0">
          <joint name="j2" type="hinge" axis="0 1 0" range="-2 2"/>
          <joint name="j3" type="hinge" axis="1 0 0" pos="0 0 0.02" range="-1.5 1.5"/>
          <geom type="capsule" fromto="0 0 0 0 0 0.3" size="0.02"/>
          <body name="fixed" pos="0 0.01 0.3" euler="0.2 0 0.4">
            <body name="l3" pos="0 0 0.05">
              <joint name="j4" type="hinge" axis="0 0 1" range="-3 3"/>
              <geom type="capsule" fromto="0 0 0 0.2 0 0" size="0.02"/>
              <site name="tip" pos="0.2 0.01 0" quat="0.8 0 0.6 0"/>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
"""


def model_solver(xml: str, joints: list[str], site: str, **options) -> PostureSolver:
    import mujoco

    m = mujoco.MjModel.from_xml_string(xml)
    ids = np.array([m.joint(j).id for j in joints])
    return PostureSolver(m, m.site(site).id, ids, m.jnt_qposadr[ids], m.jnt_dofadr[ids], **options)


def test_kernel_reads_the_chain_below_a_floating_base():
    solver = model_solver(FLOATING_ARM, ["j1", "j2", "j3", "j4"], "tip")
    assert solver.backend == "kernel"
    slow = reference(solver, stall=None)
    qpos = solver.model.qpos0.copy()
    qpos[:7] = [0.3, 0.1, 0.4, 0.8, 0.2, -0.3, 0.4]  # the base somewhere else, turned
    qpos[:7][3:] /= np.linalg.norm(qpos[3:7])
    q_now = np.zeros(4)
    goals = sample_goals(solver, qpos, 4, seed=5)
    assert sum(bool(solver.solutions(qpos, q_now, pos, R)) for pos, R in goals) >= 3
    for pos, R in goals:
        assert_same_solutions(solver.solutions(qpos, q_now, pos, R), slow.solutions(qpos, q_now, pos, R))


def test_a_chain_the_kernel_cannot_run_falls_back_to_the_reference():
    slide = FLOATING_ARM.replace('name="j2" type="hinge"', 'name="j2" type="slide"')
    solver = model_solver(slide, ["j1", "j2", "j3", "j4"], "tip")
    assert solver.backend == "reference"
    with pytest.raises(ConfigError, match="backend"):
        model_solver(slide, ["j1", "j2", "j3", "j4"], "tip", backend="kernel")
    assert model_solver(FLOATING_ARM, ["j1", "j3", "j4"], "tip").backend == "reference"  # j2 not the arm's, arm joint j1 above it
    with pytest.raises(ConfigError, match="backend"):
        model_solver(FLOATING_ARM, ["j1", "j2", "j3", "j4"], "tip", backend="numba")
