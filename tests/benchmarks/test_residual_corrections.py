"""benchmarks/residual_corrections.py: the cosine and size of a correction against the servo's action (pure)."""

from __future__ import annotations

import math

import numpy as np
import pytest


@pytest.fixture(scope="module")
def bench(load_benchmark):
    return load_benchmark("residual_corrections")


def test_an_opposing_correction_has_cosine_minus_one_and_its_scaled_size(bench):
    servo = np.array([[1.0, 0.0, 0.0, 0.0, 0.2, 0.0, 1.0], [0.0, 0.5, 0.0, 0.0, 0.0, -0.1, -1.0]])
    correction = np.array([[-1.0, 0.0, 0.0, 0.0, -0.5, 0.0], [0.0, -0.5, 0.0, 0.0, 0.0, 1.0]])
    stats = bench.correction_stats(servo, correction, 0.3)
    assert stats["translation"]["cosine"] == pytest.approx(-1.0)
    assert stats["translation"]["size"] == pytest.approx(0.3 * 0.75)
    assert stats["rotation"]["cosine"] == pytest.approx(-1.0)
    assert stats["rotation"]["size"] == pytest.approx(0.3 * 0.75)


def test_steps_where_either_is_zero_are_left_out_of_the_cosine(bench):
    servo = np.array([[1.0, 0, 0, 0, 0, 0, 1], [0, 0, 0, 0, 0, 0, 1]])
    correction = np.array([[0, 1.0, 0, 0, 0, 0], [1.0, 0, 0, 0, 0, 0]])
    stats = bench.correction_stats(servo, correction, 0.5)
    assert stats["translation"]["cosine"] == pytest.approx(0.0)  # only the first step counts
    assert math.isnan(stats["rotation"]["cosine"])
    assert stats["rotation"]["size"] == 0.0


def test_the_opposing_correction_points_against_each_servo_input_with_size_k(bench):
    servo = np.array([0.0, 3.0, -4.0, 0.0, 0.0, 0.0, 1.0])
    c = bench.opposing_correction(servo, 0.5)
    assert np.allclose(c[:3], [0.0, -0.3, 0.4]) and np.array_equal(c[3:], np.zeros(3))
    stats = bench.correction_stats(servo[None], c[None], 1.0)
    assert stats["translation"]["cosine"] == pytest.approx(-1.0) and math.isnan(stats["rotation"]["cosine"])


def test_a_part_correction_points_along_one_servo_input_only(bench):
    servo = np.array([0.0, 3.0, -4.0, 0.1, 0.0, 0.0, 1.0])
    assert np.allclose(bench.part_correction(servo, "translation", -1.0), [0.0, -0.6, 0.8, 0.0, 0.0, 0.0])
    assert np.allclose(bench.part_correction(servo, "rotation", 0.5), [0.0, 0.0, 0.0, 0.5, 0.0, 0.0])
    assert not bench.part_correction(np.zeros(7), "rotation", 1.0).any()
    batch = np.stack([servo, np.zeros(7)])  # batched, row by row as alone
    assert np.array_equal(bench.part_correction(batch, "translation", -1.0),
                          np.stack([bench.part_correction(servo, "translation", -1.0), np.zeros(6)]))


def _row(state, variant, reward, ret, critic):
    return {"seed": 7, "t": state, "variant": variant, "reward": reward, "return": ret, "critic": {"m": critic}}


def test_the_ranking_compares_plus_and_minus_state_by_state(bench):
    rows = [  # two states, listed out of order; translation: reward and return rank + first in both, the critic in one
        _row(1, "+t", 0.02, 0.2, -0.1), _row(1, "-t", -0.02, -0.2, 0.1), _row(1, "+r", -0.01, 1.0, 0.3),
        _row(2, "+t", 0.01, 0.1, 0.5), _row(2, "-t", -0.01, -0.1, 0.1), _row(2, "+r", 0.03, 2.0, -0.4),
        _row(2, "-r", -0.03, -2.0, 0.0), _row(1, "-r", 0.01, -1.0, 0.2),
    ]
    out = bench.ranking_summary(rows, ["m"])
    assert out["ranking"]["t"] == {"reward": 1.0, "return": 1.0, "critic": {"m": 0.5}}
    assert out["ranking"]["r"] == {"reward": 0.5, "return": 1.0, "critic": {"m": 0.5}}
    assert out["variants"]["+r"]["return"] == pytest.approx(1.5)
    assert out["variants"]["-t"]["critic"]["m"] == pytest.approx(0.1)


def test_the_ranking_refuses_rows_missing_at_a_state(bench):
    rows = [_row(1, v, 0.0, 0.0, 0.0) for v in ("+t", "-t", "+r", "-r")] + [_row(2, "+t", 0.0, 0.0, 0.0)]
    with pytest.raises(ValueError, match="the '-t' rows are not at the states of the '\\+t' rows"):
        bench.ranking_summary(rows, ["m"])


@pytest.mark.slow
@pytest.mark.parametrize("hold", [1, 3])
def test_one_step_replays_the_correction_for_one_decision_then_the_servo(bench, hold):
    from at_suite.agents.residual import residual_action
    from at_suite.agents.servo import ServoPolicy
    from at_suite.envs.gymnasium_env import make_gymnasium_env

    kwargs = {"n_waypoints": 1, "horizon": 30}
    config = {"env": "WaypointReach", "env_kwargs": kwargs, "residual": {"scale": 0.3, "hold": hold},
              "hyperparameters": {"gamma": 0.9}}
    still = bench.one_step(config, [], 0.0, episodes=1, seed=3, times=[2, 5], horizon=8)
    assert len(still["rows"]) == 2 * 4 and all(r["reward"] == 0.0 and r["return"] == 0.0 for r in still["rows"])
    moved = bench.one_step(config, [], None, episodes=1, seed=3, times=[2, 5], horizon=8)  # the config's 0.3
    assert moved["scale"] == 0.3 and moved["hold"] == hold and moved["gamma"] == 0.9

    env = make_gymnasium_env("WaypointReach", **kwargs)  # the +r row at step 5, by hand
    servo = ServoPolicy(env.observation_spec)
    try:
        def episode(plus: bool):
            obs, _ = env.reset(seed=3)
            for _ in range(5):
                obs, *_ = env.step(servo.action(obs).astype(np.float32))
            c = bench.part_correction(servo.action(obs), "rotation", 1.0) if plus else np.zeros(6)
            rewards = []
            for k in range(8):
                arm = residual_action(servo.action(obs), c if k < hold else np.zeros(6), 0.3)
                obs, reward, *_ = env.step(arm.astype(np.float32))
                rewards.append(reward)
            return sum(rewards[:hold]), sum(0.9 ** (k // hold) * r for k, r in enumerate(rewards))
        (r1, g1), (r0, g0) = episode(True), episode(False)
    finally:
        env.close()
    row = next(r for r in moved["rows"] if r["t"] == 5 and r["variant"] == "+r")
    assert row["reward"] == pytest.approx(r1 - r0) and row["return"] == pytest.approx(g1 - g0)
    assert row["return"] != 0.0


@pytest.mark.slow
def test_one_step_refuses_a_replay_past_the_episode(bench):
    config = {"env": "WaypointReach", "env_kwargs": {"n_waypoints": 1, "horizon": 10}, "residual": {"scale": 0.3}}
    with pytest.raises(SystemExit, match="--times: seed 3's episode ended before step 12"):
        bench.one_step(config, [], None, episodes=1, seed=3, times=[12], horizon=5)


def test_fit_ranks_a_correction_whose_effect_dominates_the_reward(bench, tmp_path):
    """A buffer whose reward is the correction along the servo's translation input: both regressions
    rank + above - (nearly) everywhere, and rotation, 0 in every state, has no ranking; a non-residual
    buffer is refused."""
    import pickle

    from gymnasium import spaces
    from stable_baselines3.common.buffers import ReplayBuffer

    from at_suite.agents.servo import ServoPolicy
    from at_suite.envs.observation import waypoint_observation_spec

    spec = waypoint_observation_spec(7)
    g = np.random.default_rng(0)
    buf = ReplayBuffer(800, spaces.Box(-10, 10, (spec.size,), np.float32), spaces.Box(-1, 1, (6,), np.float32),
                       device="cpu", n_envs=2)  # 400 steps (sb3 splits its size over the envs), 300 filled
    start = sum(k for name, k in spec.components[:[n for n, _ in spec.components].index("pos_error")])
    for _ in range(300):
        obs = np.zeros((2, spec.size), np.float32)
        obs[:, start:start + 3] = g.normal(0, 1, (2, 3))  # the servo's translation input follows pos_error
        act = g.uniform(-1, 1, (2, 6)).astype(np.float32)
        base = ServoPolicy(spec).action(obs)[:, :3]
        reward = 5 * np.sum(act[:, :3] * base, axis=1) / np.linalg.norm(base, axis=1)
        buf.add(obs, obs, act, reward, np.zeros(2), [{}, {}])
    path = tmp_path / "buffer.pkl"
    path.write_bytes(pickle.dumps(buf))
    rows = bench.fit_reward(str(path), 600, steps=400)  # every stored transition, none of the empty rows
    assert [r["model"] for r in rows] == ["critic-shaped", "linear in the correction"]
    for row in rows:
        assert row["translation"]["plus_above_minus"] > 0.9 and row["translation"]["mean_difference"] > 5
        assert math.isnan(row["rotation"]["mean_difference"]) and math.isnan(row["rotation"]["plus_above_minus"])

    wide = ReplayBuffer(10, spaces.Box(-1, 1, (spec.size,), np.float32), spaces.Box(-1, 1, (7,), np.float32),
                        device="cpu")
    for _ in range(10):
        wide.add(np.zeros(spec.size), np.zeros(spec.size), np.zeros(7), np.zeros(1), np.zeros(1), [{}])
    path.write_bytes(pickle.dumps(wide))
    with pytest.raises(SystemExit, match="expected a residual run's buffer"):
        bench.fit_reward(str(path), 10, steps=1)


@pytest.mark.parametrize("added", [3, 7])  # a buffer of 5 steps, partly filled and wrapped
def test_buffer_transitions_are_oldest_first_with_the_envs_of_a_step_side_by_side(bench, added):
    from gymnasium import spaces
    from stable_baselines3.common.buffers import ReplayBuffer

    buf = ReplayBuffer(10, spaces.Box(-1, 1, (2,), np.float32), spaces.Box(-1, 1, (6,), np.float32),
                       device="cpu", n_envs=2)  # sb3 splits its size over the envs: 5 steps
    for step in range(added):
        buf.add(np.zeros((2, 2)), np.zeros((2, 2)), np.zeros((2, 6)), np.array([10 * step, 10 * step + 1]),
                np.zeros(2), [{}, {}])
    kept = range(max(0, added - 5), added)
    expected = [10 * step + env for step in kept for env in (0, 1)]
    obs, act, rew = bench.buffer_transitions(buf, 100)
    assert rew.tolist() == expected and obs.shape == (len(expected), 2) and act.shape == (len(expected), 6)
    assert bench.buffer_transitions(buf, 3)[2].tolist() == expected[:3]
