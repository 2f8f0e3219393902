"""Equivalence tests: at_suite.controllers.FastArmControl vs robosuite's stock OSC_POSE control path."""

from __future__ import annotations

import copy

import numpy as np
import pytest
import robosuite as suite

from at_suite.controllers import (
    FastArmControl,
    FastControlUnsupported,
    install_fast_control,
    supports_fast_control,
)

TORQUE_RTOL = 1e-6
TRAJ_TOL = 1e-5


def make_env(name="Door", robot="Panda", seed=0, hard_reset=False, **kw):
    return suite.make(
        name,
        robots=robot,
        has_renderer=False,
        has_offscreen_renderer=False,
        use_camera_obs=False,
        control_freq=20,
        hard_reset=hard_reset,
        seed=seed,
        **kw,
    )


class Shadow:
    """Runs the stock robosuite control and the fast path on the *same* sim state at every substep.

    The stock result is what the sim keeps; the fast ctrl is recorded and compared.  The gripper model's
    ``current_action`` (stateful for some grippers) is rolled back so both paths see the same value."""

    def __init__(self, env):
        self.env = env
        self.fast = FastArmControl(env)
        self.stock_pre_action = env._pre_action
        env._pre_action = self
        self.errs = []
        self.first_errs = []

    def __call__(self, action, policy_step=False):
        env = self.env
        action_before = np.array(action, copy=True)
        gr = env.robots[0].gripper[env.robots[0].arms[0]]
        pre = copy.deepcopy(getattr(gr, "current_action", None))
        self.stock_pre_action(action, policy_step)
        stock = env.sim.data.ctrl.copy()
        post = copy.deepcopy(getattr(gr, "current_action", None))
        if pre is not None:
            gr.current_action = pre
        env.sim.data.ctrl[:] = 0.0
        self.fast.control(action, policy_step)
        fast = env.sim.data.ctrl.copy()
        if post is not None:
            np.testing.assert_array_equal(np.asarray(gr.current_action), np.asarray(post))
        np.testing.assert_array_equal(action, action_before)  # never modifies the caller's action
        env.sim.data.ctrl[:] = stock
        scale = np.abs(stock).max() + 1e-12
        err = float(np.abs(fast - stock).max() / scale)
        self.errs.append(err)
        if policy_step:
            self.first_errs.append(err)


def _perturb(env, rng, scale=0.25):
    c = env.robots[0].part_controllers[env.robots[0].arms[0]]
    env.sim.data.qpos[c.qpos_index] += rng.normal(0.0, scale, len(c.qpos_index))
    env.sim.data.qvel[c.qvel_index] = rng.normal(0.0, 0.5, len(c.qvel_index))


@pytest.mark.slow
@pytest.mark.parametrize(
    "name,robot,hard_reset",
    [("Door", "Panda", False), ("Lift", "UR5e", True)],
)
def test_torques_match_stock_same_state(name, robot, hard_reset):
    """Same state + same action -> same ctrl (arm torques + gripper), every substep, incl. right after reset."""
    env = make_env(name, robot, hard_reset=hard_reset)
    env.reset()
    sh = Shadow(env)
    rng = np.random.default_rng(123)
    low, high = env.action_spec
    for ep in range(2):
        for t in range(12):
            if t % 3 == 1:  # random states (t=0 keeps robosuite's stale-first-update case realistic)
                _perturb(env, rng)
            # include out-of-range actions to exercise input clipping
            env.step(rng.uniform(1.5 * low, 1.5 * high))
        env.reset()
        sh.fast.reset()
    # a state set right after reset (robosuite then uses its stale cached controller state)
    _perturb(env, rng)
    env.step(rng.uniform(low, high))
    errs = np.array(sh.errs)
    n_sub = int(round(env.control_timestep / env.model_timestep))
    assert len(errs) == (2 * 12 + 1) * n_sub
    assert len(sh.first_errs) == 2 * 12 + 1
    assert errs.max() < TORQUE_RTOL, (errs.max(), errs.argmax())


def _eef(env):
    robot = env.robots[0]
    arm = robot.arms[0]
    sid = robot.eef_site_id[arm]
    return np.array(env.sim.data.site_xpos[sid]), np.array(env.sim.data.site_xmat[sid]).reshape(3, 3)


def _rot_angle(Ra, Rb):
    """Rotation angle between two rotation matrices (accurate for small angles, unlike arccos of the trace)."""
    D = Ra.T @ Rb
    s = 0.5 * np.linalg.norm([D[2, 1] - D[1, 2], D[0, 2] - D[2, 0], D[1, 0] - D[0, 1]])
    c = 0.5 * (np.trace(D) - 1.0)
    return float(np.arctan2(s, c))


@pytest.mark.slow
@pytest.mark.parametrize(
    "name,robot,steps",
    [("Door", "Panda", 200), ("Lift", "Panda", 100), ("Lift", "Jaco", 100)],
)
def test_trajectory_matches_stock(name, robot, steps):
    env_s = make_env(name, robot, seed=7)
    env_f = make_env(name, robot, seed=7)
    env_s.reset()
    env_f.reset()
    np.testing.assert_array_equal(env_s.sim.data.qpos, env_f.sim.data.qpos)
    ctl = FastArmControl.install(env_f)
    assert isinstance(ctl, FastArmControl)
    rng = np.random.default_rng(5)
    low, high = env_s.action_spec
    c = env_s.robots[0].part_controllers[env_s.robots[0].arms[0]]
    qidx = c.qpos_index
    worst_q = worst_p = worst_r = 0.0
    for t in range(steps):
        a = rng.uniform(low, high)
        a_copy = a.copy()
        os_, rs, _, _ = env_s.step(a)
        of, rf, _, _ = env_f.step(a)
        np.testing.assert_array_equal(a, a_copy)
        worst_q = max(worst_q, np.abs(env_s.sim.data.qpos[qidx] - env_f.sim.data.qpos[qidx]).max())
        ps, Rs = _eef(env_s)
        pf, Rf = _eef(env_f)
        worst_p = max(worst_p, np.abs(ps - pf).max())
        worst_r = max(worst_r, _rot_angle(Rs, Rf))
    np.testing.assert_allclose(env_s.sim.data.qpos, env_f.sim.data.qpos, atol=TRAJ_TOL, rtol=0)
    assert worst_q < TRAJ_TOL and worst_p < TRAJ_TOL and worst_r < TRAJ_TOL, (worst_q, worst_p, worst_r)
    np.testing.assert_allclose(os_["robot0_eef_pos"], of["robot0_eef_pos"], atol=TRAJ_TOL)
    assert abs(rs - rf) < 1e-4


def test_install_reset_and_api():
    env = make_env("Lift", "Panda", seed=3)
    env.reset()
    ctl = install_fast_control(env)
    low, high = env.action_spec
    rng = np.random.default_rng(0)
    for _ in range(3):
        env.step(rng.uniform(low, high))
    env.reset()  # wrapped: re-resets the fast controller
    assert ctl._stale == (not env.robots[0].part_controllers["right"].new_update)
    env.step(rng.uniform(low, high))
    with pytest.raises(AssertionError):
        ctl.control(np.zeros(env.action_dim + 1), True)
    ctl.uninstall()
    assert "_pre_action" not in env.__dict__ and "reset" not in env.__dict__
    env.step(rng.uniform(low, high))


def _cfg_with_arm(arm_type):
    from robosuite.controllers import load_composite_controller_config, load_part_controller_config

    cfg = load_composite_controller_config(controller="BASIC", robot="Panda")
    part = cfg["body_parts"]["right"]
    if arm_type.startswith("JOINT"):
        g = part.get("gripper")
        part = load_part_controller_config(default_controller=arm_type)
        part["gripper"] = g
        cfg["body_parts"]["right"] = part
    else:
        part["type"] = arm_type
    return cfg


@pytest.mark.parametrize("arm_type", ["OSC_POSITION", "JOINT_POSITION"])
def test_unsupported_controllers(arm_type):
    env = make_env("Lift", "Panda", controller_configs=_cfg_with_arm(arm_type))
    env.reset()
    assert not supports_fast_control(env.robots[0])
    with pytest.raises(FastControlUnsupported, match="does not support"):
        FastArmControl(env)


def test_supported_default():
    env = make_env("Lift", "Panda")
    env.reset()
    assert supports_fast_control(env.robots[0])


@pytest.mark.parametrize("lite_physics", [True, False])
def test_step_physics_matches_the_substep_loop(lite_physics):
    """``step_physics`` (one compiled loop) == robosuite's substep loop calling ``control`` each substep, bit
    for bit, from a fresh reset (robosuite's stale first update) on."""
    import mujoco

    env_a = make_env("Door", "Panda", seed=7, lite_physics=lite_physics)
    env_b = make_env("Door", "Panda", seed=7, lite_physics=lite_physics)
    env_a.reset()
    env_b.reset()
    ctl_a, ctl_b = FastArmControl(env_a), FastArmControl(env_b)
    assert ctl_b.compiled_substeps
    m_a, d_a = env_a.sim.model._model, env_a.sim.data._data
    n_sub = int(env_a.control_timestep / env_a.model_timestep)
    rng = np.random.default_rng(11)
    low, high = env_a.action_spec
    for _ in range(15):
        action = rng.uniform(1.5 * low, 1.5 * high)
        for i in range(n_sub):
            (mujoco.mj_step1 if lite_physics else mujoco.mj_forward)(m_a, d_a)
            ctl_a.control(action, i == 0)
            (mujoco.mj_step2 if lite_physics else mujoco.mj_step)(m_a, d_a)
        ctl_b.step_physics(action, n_sub, lite_physics)
        for field in ("qpos", "qvel", "ctrl", "qacc", "time"):
            np.testing.assert_array_equal(getattr(d_a, field), getattr(env_b.sim.data._data, field), err_msg=field)
        np.testing.assert_array_equal(ctl_a.torques, ctl_b.torques)
