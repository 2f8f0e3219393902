"""Tests for at_suite.agents.push_policies on a point-mass Push model (no simulator)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from at_suite.agents.push_policies import RandomPushPolicy, ScriptedPushPolicy
from at_suite.tasks.push import (
    PushConfigError,
    PushGeometry,
    optimal_action,
    plan_push,
    reached,
    sample_disc,
)

G = PushGeometry()
MAX_PUSHES = 10


def run_episode(policy, disc, goal, geometry=G, noise=0.0, rng=None):
    """Point-mass Push: a valid push moves the disc exactly to its end point, an invalid one leaves it.
    Returns (pushes to success or None, invalid pushes)."""
    disc = np.asarray(disc, dtype=float)
    invalid = 0
    for n in range(1, MAX_PUSHES + 1):
        obs = np.concatenate([disc, goal])
        if noise:
            obs = obs + rng.normal(0.0, noise, size=4) * [1, 1, 0, 0]
        action, state = policy.predict(obs, deterministic=True)
        assert state is None and action.shape == (2,) and action.dtype == np.float32
        plan = plan_push(disc, action, geometry)
        if plan.valid:
            disc = np.array(plan.disc_end)
        else:
            invalid += 1
        if reached(float(np.linalg.norm(disc - goal))):
            return n, invalid
    return None, invalid


class TestScriptedPolicy:
    def test_action_is_optimal_action(self):
        obs = np.array([0.5, 0.0, 0.6, 0.1])
        action, state = ScriptedPushPolicy(G).predict(obs)
        assert state is None and action.dtype == np.float32
        np.testing.assert_allclose(action, optimal_action(obs[:2], obs[2:], G), atol=1e-7)
        np.testing.assert_allclose(action, [0.125, math.hypot(0.1, 0.1) / 0.25], atol=1e-7)

    def test_batched(self):
        obs = np.array([[0.5, 0.0, 0.6, 0.0], [0.5, 0.0, 0.5, 0.1], [0.5, 0.0, 0.5, 0.0]])
        action, _ = ScriptedPushPolicy(G).predict(obs)
        assert action.shape == (3, 2)
        np.testing.assert_allclose(action, [[0.0, 0.4], [0.25, 0.4], [0.0, 0.0]], atol=1e-7)

    def test_default_geometry(self):
        assert ScriptedPushPolicy().geometry == PushGeometry()

    @pytest.mark.parametrize("mode", ["fixed_goal", "random_goal"])
    def test_reaches_goal_from_1000_starts(self, mode):
        rng = np.random.default_rng(1234)
        policy = ScriptedPushPolicy(G)
        pushes, invalid = [], 0
        for _ in range(1000):
            goal = G.default_goal if mode == "fixed_goal" else sample_disc(rng, G)
            disc = sample_disc(rng, G, away_from=goal, min_distance=0.03)
            n, bad = run_episode(policy, disc, goal)
            pushes.append(n)
            invalid += bad
        assert all(n is not None for n in pushes)  # 100%
        # the object space's diagonal (0.36 m) is under two full pushes
        assert max(pushes) <= 2 and invalid == 0

    def test_with_one_cm_observation_noise(self):
        rng = np.random.default_rng(99)
        policy = ScriptedPushPolicy(G)
        results = []
        for _ in range(300):
            disc = sample_disc(rng, G, away_from=G.default_goal, min_distance=0.03)
            results.append(run_episode(policy, disc, G.default_goal, noise=0.01, rng=rng)[0])
        assert np.mean([n is not None for n in results]) >= 0.95

    @pytest.mark.parametrize("obs", [np.zeros(3), np.zeros((2, 5)), np.zeros((1, 2, 4)),
                                     [0.5, math.nan, 0.5, 0.0], "abcd"])
    def test_refuses_bad_observation(self, obs):
        with pytest.raises(PushConfigError, match=r"^observation"):
            ScriptedPushPolicy(G).predict(obs)

    def test_refuses_bad_geometry(self):
        with pytest.raises(PushConfigError, match=r"^geometry"):
            ScriptedPushPolicy({"disc_radius": 0.05})  # type: ignore[arg-type]


class TestRandomPolicy:
    def test_reproducible_by_seed(self):
        obs = np.array([0.5, 0.0, 0.55, 0.0])
        a = [RandomPushPolicy(seed=5).predict(obs)[0] for _ in range(2)]
        np.testing.assert_array_equal(a[0], a[1])
        p1, p2 = RandomPushPolicy(seed=8), RandomPushPolicy(seed=8)
        np.testing.assert_array_equal([p1.predict(obs)[0] for _ in range(50)],
                                      [p2.predict(obs)[0] for _ in range(50)])
        assert not np.array_equal(RandomPushPolicy(seed=1).predict(obs)[0],
                                  RandomPushPolicy(seed=2).predict(obs)[0])

    def test_reset_restarts_sequence(self):
        p = RandomPushPolicy(seed=3)
        first = [p.predict(np.zeros(4))[0] for _ in range(5)]
        p.reset()
        np.testing.assert_array_equal(first, [p.predict(np.zeros(4))[0] for _ in range(5)])

    def test_range_shape_and_spread(self):
        p = RandomPushPolicy(seed=0)
        action, state = p.predict(np.zeros((4000, 4)))
        assert state is None and action.shape == (4000, 2) and action.dtype == np.float32
        assert np.all((action >= 0.0) & (action <= 1.0))
        np.testing.assert_allclose(action.mean(axis=0), [0.5, 0.5], atol=0.02)
        single, _ = p.predict(np.zeros(4), deterministic=False)
        assert single.shape == (2,)

    def test_random_episodes_never_raise(self):
        rng = np.random.default_rng(0)
        policy = RandomPushPolicy(seed=0)
        invalid = 0
        for _ in range(50):
            disc = sample_disc(rng, G, away_from=G.default_goal, min_distance=0.03)
            invalid += run_episode(policy, disc, G.default_goal)[1]
        assert invalid > 0  # random pushes are often invalid, and the episode goes on

    @pytest.mark.parametrize("seed", [-1, 1.5, True, "0"])
    def test_refuses_bad_seed(self, seed):
        with pytest.raises(PushConfigError, match=r"^seed"):
            RandomPushPolicy(seed=seed)
