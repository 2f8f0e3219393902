"""The fast env step: the compiled substep loop and the one-state paths give the values of the reference
code, bit for bit (observations, rewards, info, simulation state)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from at_suite import geometry as geo
from at_suite.agents.servo import ServoPolicy
from at_suite.envs import ENVS
from at_suite.envs.observation import OBS_KEY
from at_suite.rewards import RewardConfig, gripper_error, waypoint_reward

COMMON = dict(has_renderer=False, has_offscreen_renderer=False, control_freq=20, hard_reset=False)


def _reference_loop(env) -> None:
    """Make ``env.step`` take robosuite's own substep loop (FastArmControl.control once per substep)."""
    env._plain_substeps = lambda: False


def _episode(env, seed: int, steps: int, rng: np.random.Generator) -> list:
    """Observations, rewards, numeric info and simulation state of a seeded servo episode, then random actions."""
    servo = ServoPolicy(env.observation_spec_flat)
    obs = env.reset(seed=seed)
    out = [{k: np.array(v) for k, v in obs.items()}]
    for t in range(steps):
        action = servo.action(obs[OBS_KEY]) if t < steps - 10 else rng.uniform(-1, 1, env.action_dim)
        obs, reward, done, info = env.step(action)
        out.append({**{k: np.array(v) for k, v in obs.items()}, "reward": reward,
                    "info": {k: v for k, v in info.items() if k != "events"}, "events": info["events"],
                    "qpos": env.sim.data.qpos.copy(), "qvel": env.sim.data.qvel.copy(),
                    "ctrl": env.sim.data.ctrl.copy(), "time": env.sim.data.time})
    return out


def _assert_identical(a: list, b: list) -> None:
    assert len(a) == len(b)
    for t, (x, y) in enumerate(zip(a, b)):
        assert x.keys() == y.keys(), t
        for k in x:
            if isinstance(x[k], dict):
                assert x[k] == y[k], (t, k)
            else:
                np.testing.assert_array_equal(x[k], y[k], err_msg=f"step {t}, {k}")


@pytest.mark.parametrize("name", ["WaypointReach", "BallValve", "WaypointDoor"])
def test_compiled_step_matches_robosuite_loop(name):
    """Two envs, same seed and actions: robosuite's substep loop with the fast controller, and the compiled
    loop, give the same episode bit for bit (also across a reset, where robosuite's first update is stale)."""
    env_ref = ENVS[name](robots="Panda", horizon=1000, seed=0, **COMMON)
    env_fast = ENVS[name](robots="Panda", horizon=1000, seed=0, **COMMON)
    _reference_loop(env_ref)
    for seed in (0, 1):
        a = _episode(env_ref, seed, 40, np.random.default_rng(seed))
        b = _episode(env_fast, seed, 40, np.random.default_rng(seed))
        _assert_identical(a, b)
    assert env_fast.fast_arm_control.compiled_substeps
    env_ref.close()
    env_fast.close()


def test_compiled_step_without_lite_physics():
    """``lite_physics=False`` (mj_forward, control, mj_step per substep; the controller's own forward) too."""
    env_ref = ENVS["WaypointReach"](robots="Panda", horizon=1000, seed=0, lite_physics=False, **COMMON)
    env_fast = ENVS["WaypointReach"](robots="Panda", horizon=1000, seed=0, lite_physics=False, **COMMON)
    _reference_loop(env_ref)
    _assert_identical(_episode(env_ref, 3, 25, np.random.default_rng(3)),
                      _episode(env_fast, 3, 25, np.random.default_rng(3)))


def test_step_after_done_and_bad_action_still_refused():
    env = ENVS["WaypointReach"](robots="Panda", horizon=2, seed=0, **COMMON)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        env.step(np.zeros(env.action_dim + 1))
    env.step(np.zeros(env.action_dim))
    env.step(np.zeros(env.action_dim))
    with pytest.raises(ValueError, match="terminated episode"):
        env.step(np.zeros(env.action_dim))


# -- the one-state paths of the per-step math, against numpy's own expressions ----------------------------
def _rotations(n: int, rng: np.random.Generator) -> np.ndarray:
    R = Rotation.random(n, random_state=int(rng.integers(1 << 31))).as_matrix()
    near_identity = np.eye(3)[None] + 1e-9 * rng.normal(size=(n // 4, 3, 3))
    half_turns = Rotation.from_rotvec(np.pi * np.eye(3)).as_matrix()
    return np.concatenate([R, near_identity, half_turns, R[: n // 4] + 1e-6 * rng.normal(size=(n // 4, 3, 3))])


def _quat_reference(R: np.ndarray) -> np.ndarray:
    """Shepperd's method on numpy scalars (the expressions geometry's one-matrix path follows)."""
    t = R[0, 0] + R[1, 1] + R[2, 2]
    if t > 0:
        s = 2.0 * np.sqrt(1.0 + t)
        q = np.array([0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s])
    elif R[0, 0] > R[1, 1] and R[0, 0] > R[2, 2]:
        s = 2.0 * np.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2])
        q = np.array([(R[2, 1] - R[1, 2]) / s, 0.25 * s, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s])
    elif R[1, 1] > R[2, 2]:
        s = 2.0 * np.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2])
        q = np.array([(R[0, 2] - R[2, 0]) / s, (R[0, 1] + R[1, 0]) / s, 0.25 * s, (R[1, 2] + R[2, 1]) / s])
    else:
        s = 2.0 * np.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1])
        q = np.array([(R[1, 0] - R[0, 1]) / s, (R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, 0.25 * s])
    q /= np.linalg.norm(q)
    return -q if q[0] < 0 else q


def test_geometry_one_state_paths_equal_numpy():
    rng = np.random.default_rng(0)
    Rs = _rotations(800, rng)
    for i, R in enumerate(Rs):
        R2 = Rs[(7 * i) % len(Rs)]
        q = _quat_reference(R)
        np.testing.assert_array_equal(geo.mat_to_quat(R), q)
        rel = _quat_reference(R.T @ R2)
        rel = rel / np.linalg.norm(rel, axis=-1, keepdims=True)
        assert geo.angle_between(R, R2) == 2.0 * np.arccos(np.clip(np.abs(rel[..., 0]), 0.0, 1.0))
        v = rng.normal(size=int(rng.integers(1, 9))) * 10.0 ** rng.integers(-6, 3)
        assert geo.norm(v) == float(np.linalg.norm(v))
        qa, qb = rng.normal(size=4), rng.normal(size=4)
        np.testing.assert_array_equal(geo.quat_normalize(qa), qa / np.linalg.norm(qa, axis=-1, keepdims=True))
        na, nb = qa / np.linalg.norm(qa, axis=-1, keepdims=True), qb / np.linalg.norm(qb, axis=-1, keepdims=True)
        assert geo.quat_angle_between(qa, qb) == 2.0 * np.arccos(np.clip(np.abs(np.sum(na * nb, axis=-1)), 0.0, 1.0))
    # one value through the batch path (an array of one) gives the same as through the one-value path
    Q = rng.normal(size=(64, 4))
    for a, b in zip(geo.quat_angle_between(Q, Q[::-1]), [geo.quat_angle_between(x, y) for x, y in zip(Q, Q[::-1])]):
        assert a == b
    assert np.isnan(geo.quat_angle(np.array([np.nan, 0.0, 0.0, 1.0])))


def test_reward_one_state_path_equals_batch_path():
    rng = np.random.default_rng(1)
    configs = [RewardConfig(), RewardConfig.paper_eq10(),
               RewardConfig(position_coarse_weight=0.3, orientation_coarse_weight=0.2, reached_credit=0.5)]
    for i in range(3000):
        config = configs[i % 3]
        e = rng.uniform(0, 1, 3) * 10.0 ** rng.integers(-5, 1, 3)
        reached = int(rng.integers(0, 4))
        one = waypoint_reward(float(e[0]), float(e[1]), float(e[2]), config, reached=reached)
        batch = waypoint_reward(e[:1], e[1:2], e[2:3], config, reached=np.array([reached]))
        assert (one.total, one.position, one.gripper, one.orientation, one.reached) == \
            (batch.total[0], batch.position[0], batch.gripper[0], batch.orientation[0], batch.reached[0])
        fingers, goal = rng.normal(size=2) * 0.04, float(rng.uniform(0, 0.08))
        assert gripper_error(fingers, goal) == gripper_error(fingers[None], np.array([goal]))[0]
