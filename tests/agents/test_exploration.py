"""exploration.py: the noise schedule, the near-obstacle holds, the config section, and both in a TD3 learner."""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest

from at_suite.agents.exploration import (DecayingGaussianNoise, ExplorationConfig, Explorer, NearObstacleConfig,
                                         NearObstacleHold, NoiseSchedule, exploration_config, front_ray_indices,
                                         linear_schedule)
from at_suite.envs.observation import ObservationSpec
from at_suite.errors import ConfigError

SPEC = ObservationSpec((("ranges", 20), ("goal_polar", 2), ("last_action", 2)),
                       bounds_of={"ranges": (0.0, 10.0), "goal_polar": (-20.0, 20.0), "last_action": (-2.0, 2.0)})


# ------------------------------------------------------------------------------------------ the schedule

def test_linear_schedule_at_start_middle_end_and_beyond():
    assert linear_schedule(0, 1.0, 0.1, 500_000) == 1.0
    assert linear_schedule(250_000, 1.0, 0.1, 500_000) == pytest.approx(0.55)
    assert linear_schedule(125_000, 1.0, 0.1, 500_000) == pytest.approx(0.775)
    assert linear_schedule(500_000, 1.0, 0.1, 500_000) == pytest.approx(0.1)
    assert linear_schedule(2_000_000, 1.0, 0.1, 500_000) == pytest.approx(0.1)
    assert linear_schedule(-5, 1.0, 0.1, 500_000) == 1.0
    assert linear_schedule(0, 1.0, 0.1, 0) == pytest.approx(0.1), "no decay steps: the end value throughout"


def test_decaying_noise_draws_with_the_scheduled_deviation_per_env():
    noise = DecayingGaussianNoise(NoiseSchedule(1.0, 0.1, 1000), (2, 2), np.random.default_rng(0))
    assert noise().shape == (2, 2)
    noise.step = 500
    draws = np.stack([noise() for _ in range(4000)])
    assert noise.sigma == pytest.approx(0.55) and draws.std() == pytest.approx(0.55, rel=0.05)
    assert abs(draws.mean()) < 0.03
    assert not np.allclose(draws[:, 0], draws[:, 1]), "each env draws its own noise"
    zero = DecayingGaussianNoise(NoiseSchedule(0.0, 0.0, 0), (1, 2), np.random.default_rng(0))
    assert np.array_equal(zero(), np.zeros((1, 2)))


def test_the_noise_is_reproducible_by_seed():
    a = Explorer(ExplorationConfig(noise=NoiseSchedule()), seed=3).noise_at(10, (2, 2))()
    b = Explorer(ExplorationConfig(noise=NoiseSchedule()), seed=3).noise_at(10, (2, 2))()
    c = Explorer(ExplorationConfig(noise=NoiseSchedule()), seed=4).noise_at(10, (2, 2))()
    assert np.array_equal(a, b) and not np.array_equal(a, c)


# ------------------------------------------------------------------------------------------ the holds

def _obs(n_envs: int, front: float, side: float = 5.0) -> np.ndarray:
    obs = np.full((n_envs, SPEC.size), 3.0)
    obs[:, :20] = side
    obs[:, 4:16] = front
    return obs


def test_the_front_rays_are_the_middle_ones_of_the_ranges_component():
    assert front_ray_indices(SPEC, NearObstacleConfig()).tolist() == list(range(4, 16))
    shifted = ObservationSpec((("goal_polar", 2), ("ranges", 20)), bounds_of={"ranges": (0, 10), "goal_polar": (-20, 20)})
    assert front_ray_indices(shifted, NearObstacleConfig(front_rays=4)).tolist() == [10, 11, 12, 13]
    with pytest.raises(ConfigError, match="exploration.random_near_obstacle.component: .* no 'lidar'"):
        front_ray_indices(SPEC, NearObstacleConfig(component="lidar"))
    with pytest.raises(ConfigError, match="exploration.random_near_obstacle.front_rays: 'ranges' has 20 rays"):
        front_ray_indices(SPEC, NearObstacleConfig(front_rays=21))


def _hold(seed=0, **kwargs) -> NearObstacleHold:
    config = NearObstacleConfig(**kwargs)
    return NearObstacleHold(config, front_ray_indices(SPEC, config), np.random.default_rng(seed))


def test_a_hold_starts_only_near_an_obstacle_in_front():
    hold = _hold(probability=1.0)
    policy = np.zeros((1, 2))
    for obs in (_obs(1, front=0.61), _obs(1, front=5.0, side=0.1)):  # far in front; near only at the sides
        for _ in range(50):
            actions, held = hold.apply(obs, policy)
            assert not held.any() and np.array_equal(actions, policy)
    actions, held = hold.apply(_obs(1, front=0.59), policy)
    assert held.all() and hold.started == 1


def test_a_hold_keeps_one_random_rotation_for_8_to_15_steps():
    hold = _hold(seed=1, probability=1.0)
    lengths, run, last = [], 0, None
    near = _obs(1, front=0.3)
    for _ in range(3000):
        actions, held = hold.apply(near, np.zeros((1, 2)))
        assert held.all(), "with probability 1 near an obstacle a new hold starts when one ends"
        if last is not None and np.array_equal(actions, last):
            run += 1
        else:
            if last is not None:
                lengths.append(run)
            run = 1
        last = actions
        assert actions[0, 0] == -1.0 and -1.0 <= actions[0, 1] <= 1.0, "rotate only: no forward speed"
    assert min(lengths) == 8 and max(lengths) == 15, "both bounds are reached, nothing outside"
    assert hold.started == len(lengths) + 1


def test_a_full_random_action_without_rotate_only():
    hold = _hold(seed=2, probability=1.0, rotate_only=False, hold_steps=(3, 3))
    firsts = [hold.apply(_obs(1, 0.1), np.zeros((1, 2)))[0][0, 0] for _ in range(300)]
    assert min(firsts) < -0.5 and max(firsts) > 0.5


def test_the_trigger_probability_is_respected():
    hold = _hold(seed=3, probability=0.15, hold_steps=(1, 1))  # every hold ends after its step
    near = _obs(1, front=0.2)
    n = 20_000
    starts = sum(bool(hold.apply(near, np.zeros((1, 2)))[1][0]) for _ in range(n))
    assert starts / n == pytest.approx(0.15, abs=0.01)  # 5 standard deviations: 0.0025 each


def test_each_env_holds_on_its_own_and_an_episode_end_ends_its_hold():
    hold = _hold(seed=4, probability=1.0, hold_steps=(10, 10))
    obs = _obs(3, front=5.0)
    obs[1, 4:16] = 0.2  # only env 1 is near an obstacle
    actions, held = hold.apply(obs, np.zeros((3, 2)))
    assert held.tolist() == [False, True, False] and np.array_equal(actions[[0, 2]], np.zeros((2, 2)))
    far = _obs(3, front=5.0)
    assert hold.apply(far, np.zeros((3, 2)))[1].tolist() == [False, True, False], "a hold goes on when far again"
    hold.end_episodes(np.array([False, True, False]))
    assert not hold.apply(far, np.zeros((3, 2)))[1].any()


def test_the_holds_are_reproducible_by_seed():
    runs = []
    for _ in range(2):
        ex = Explorer(ExplorationConfig(random_near_obstacle=NearObstacleConfig()), SPEC, seed=7)
        runs.append(np.concatenate([ex.hold.apply(_obs(2, 0.3), np.zeros((2, 2)))[0] for _ in range(100)]))
    assert np.array_equal(*runs)


# ------------------------------------------------------------------------------------------ the config section

def test_the_section_parses_into_frozen_options():
    c = exploration_config({"noise": {"start": 1.0, "end": 0.1, "decay_steps": 500000},
                            "random_near_obstacle": {"probability": 0.15, "distance": 0.6, "hold_steps": [8, 15]}})
    assert c.noise == NoiseSchedule(1.0, 0.1, 500_000)
    assert c.random_near_obstacle == NearObstacleConfig(hold_steps=(8, 15))
    assert c.active and exploration_config(c) == c and exploration_config(c.to_dict()) == c
    assert c.to_dict()["random_near_obstacle"]["hold_steps"] == [8, 15]
    off = exploration_config(None)
    assert off == ExplorationConfig() and not off.active
    assert exploration_config({"noise": {}}).noise == NoiseSchedule(), "every field has a default"
    with pytest.raises(AttributeError):
        c.noise = None
    warm = exploration_config({"warmup": "policy"})
    assert warm == ExplorationConfig(warmup="policy") and warm.active and exploration_config(warm.to_dict()) == warm
    assert exploration_config({"warmup": "random"}) == off


@pytest.mark.parametrize("section, message", [
    ([1], "exploration: expected a mapping"),
    ({"nosie": {}}, "exploration.nosie: unknown key"),
    ({"noise": 0.5}, "exploration.noise: expected a mapping"),
    ({"noise": {"sigma": 1}}, "exploration.noise.sigma: unknown key"),
    ({"noise": {"start": -1}}, "exploration.noise.start: expected a number"),
    ({"noise": {"start": "1"}}, "exploration.noise.start: expected a number"),
    ({"noise": {"start": 0.5, "end": 0.6}}, r"exploration.noise.end: must be <= exploration.noise.start \(0.5\)"),
    ({"noise": {"decay_steps": 1.5}}, "exploration.noise.decay_steps: expected an integer"),
    ({"noise": {"decay_steps": -1}}, "exploration.noise.decay_steps: must be >= 0"),
    ({"random_near_obstacle": {"probability": 1.5}}, "exploration.random_near_obstacle.probability: expected a number"),
    ({"random_near_obstacle": {"distance": 0}}, "exploration.random_near_obstacle.distance: expected a number above 0"),
    ({"random_near_obstacle": {"hold_steps": 8}}, "exploration.random_near_obstacle.hold_steps: expected"),
    ({"random_near_obstacle": {"hold_steps": [8, 15, 20]}}, "exploration.random_near_obstacle.hold_steps: expected"),
    ({"random_near_obstacle": {"hold_steps": [0, 15]}}, r"exploration.random_near_obstacle.hold_steps\[0\]: must be >= 1"),
    ({"random_near_obstacle": {"hold_steps": [9, 8]}}, r"exploration.random_near_obstacle.hold_steps\[1\]: must be >= 9"),
    ({"random_near_obstacle": {"front_rays": 0}}, "exploration.random_near_obstacle.front_rays: must be >= 1"),
    ({"random_near_obstacle": {"rotate_only": "yes"}}, "exploration.random_near_obstacle.rotate_only: expected true"),
    ({"random_near_obstacle": {"component": ""}}, "exploration.random_near_obstacle.component: expected"),
    ({"warmup": "servo"}, "exploration.warmup: expected one of random, policy, got 'servo'"),
])
def test_a_bad_section_names_the_field(section, message):
    with pytest.raises(ConfigError, match=message):
        exploration_config(section)


# ------------------------------------------------------------------------------------------ in a learner

class _Corridor(gymnasium.Env):
    """A 24-D navigation-shaped observation whose front rays read 0.3 m (near) on every step."""

    observation_space = gymnasium.spaces.Box(-20.0, 20.0, (SPEC.size,), np.float32)
    action_space = gymnasium.spaces.Box(-1.0, 1.0, (2,), np.float32)

    def reset(self, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        return _obs(1, front=0.3)[0].astype(np.float32), {}

    def step(self, action):
        self.t += 1
        return _obs(1, front=0.3)[0].astype(np.float32), 0.0, False, self.t >= 40, {}


def _learner(exploration, n_envs=2, seed=0):
    from stable_baselines3.common.vec_env import DummyVecEnv

    from at_suite.agents.guidance import GuidedTD3

    venv = DummyVecEnv([_Corridor] * n_envs)
    # no gradient steps: the test is about what the learner stores, not what it learns
    return GuidedTD3("MlpPolicy", venv, learning_starts=50, buffer_size=1000, batch_size=16, train_freq=1,
                     gradient_steps=0, policy_kwargs={"net_arch": [8]}, seed=seed, device="cpu", exploration=exploration,
                     exploration_seed=seed, observation_spec=SPEC)


def test_a_td3_learner_stores_the_held_actions_and_its_own_in_between():
    model = _learner(ExplorationConfig(noise=NoiseSchedule(0.3, 0.0, 1000),
                                       random_near_obstacle=NearObstacleConfig(probability=0.15)))
    model.learn(200)
    actions = model.replay_buffer.actions[:100]  # (rows, envs, 2)
    held = actions[..., 0] == -1.0
    assert 0.3 < held.mean() < 0.95, "holds start often near an obstacle, but not always"
    assert model.explorer.hold.started > 4
    for env in range(2):  # a held action repeats: a run of equal rows
        rows = actions[:, env]
        repeats = np.all(rows[1:] == rows[:-1], axis=1) & held[1:, env]
        assert repeats.sum() >= 7
    assert model.explorer.noise.step == model.num_timesteps - 2


def test_a_learner_without_the_options_explores_as_sb3_does():
    model = _learner(None)
    model.learn(100)
    assert model.explorer is None and not (model.replay_buffer.actions[:50, :, 0] == -1.0).any()


def test_a_policy_warm_up_stores_the_policys_own_actions_before_learning_starts():
    # TD3 without action noise acts deterministically, and the corridor's observation never changes:
    # the policy's warm-up actions are one action repeated, the uniform ones are not
    policy = _learner(ExplorationConfig(warmup="policy"))
    policy.learn(40)
    stored = policy.replay_buffer.actions[:20]  # (rows, envs, 2), all before learning_starts (50)
    obs = _obs(1, front=0.3).astype(np.float32)
    expected = policy.policy.scale_action(policy.predict(obs, deterministic=True)[0])
    np.testing.assert_allclose(stored, np.broadcast_to(expected, stored.shape), atol=1e-6)
    uniform = _learner(None)
    uniform.learn(40)
    assert np.ptp(uniform.replay_buffer.actions[:20], axis=0).min() > 0.5


def test_a_saved_learner_is_a_plain_td3_zip_and_loads_with_the_options_again(tmp_path):
    from stable_baselines3 import TD3

    from at_suite.agents.guidance import GuidedTD3

    config = ExplorationConfig(random_near_obstacle=NearObstacleConfig())
    model = _learner(config)
    model.learn(60)
    model.save(tmp_path / "m.zip")
    TD3.load(tmp_path / "m.zip", device="cpu")
    again = GuidedTD3.load(tmp_path / "m.zip", env=model.get_env(), device="cpu", exploration=config,
                           exploration_seed=1, observation_spec=SPEC)
    assert again.explorer is not None and again.explorer.hold.started == 0 and again.num_timesteps == 60


# ------------------------------------------------------------------------------------------ in a training config

def _config(**changes):
    from at_suite.agents.config import load_config

    return load_config({"env": "Navigation", "algorithm": "TD3", **changes})


def test_a_training_config_carries_the_section_and_names_a_bad_field():
    from pathlib import Path

    from at_suite.agents.config import load_config

    nav = load_config(Path(__file__).resolve().parents[2] / "configs" / "navigation.yaml")
    assert nav.exploration.noise == NoiseSchedule(1.0, 0.1, 150_000)
    assert nav.exploration.random_near_obstacle == NearObstacleConfig(probability=0.15, distance=0.6, hold_steps=(8, 15))
    assert nav.to_dict()["exploration"]["random_near_obstacle"]["hold_steps"] == [8, 15]
    assert nav.replace(total_steps=10).exploration == nav.exploration
    assert "exploration" not in _config().to_dict(), "left out when off"
    with pytest.raises(ConfigError, match=r"exploration.random_near_obstacle.hold_steps\[1\]: must be >= 8"):
        _config(exploration={"random_near_obstacle": {"hold_steps": [8, 2]}})
    with pytest.raises(ConfigError, match="exploration: the exploration options need an off-policy algorithm"):
        _config(algorithm="PPO", exploration={"noise": {}})


@pytest.mark.slow
def test_td3_trains_on_navigation_with_both_features_and_resumes(tmp_path):
    import json

    from at_suite.agents.training import train

    config = {"env": "Navigation", "env_kwargs": {"horizon": 40}, "algorithm": "TD3", "total_steps": 200,
              "n_envs": 1, "seed": 0, "checkpoint_every_steps": 100, "eval": {"every_steps": 100, "episodes": 2},
              "hyperparameters": {"learning_starts": 50, "batch_size": 16, "buffer_size": 1000,
                                  "policy_kwargs": {"net_arch": [16, 16]}},
              "exploration": {"noise": {"start": 1.0, "end": 0.1, "decay_steps": 200},
                              "random_near_obstacle": {"probability": 0.5}}}
    out = tmp_path / "run"
    train(config, out, progress=False)
    train(config, out, steps=300, resume=out, progress=False)
    run = json.loads((out / "run.json").read_text())
    evals = json.loads((out / "evaluations.json").read_text())
    assert run["finished"] and run["steps_done"] == 300 and run["resumes"][-1]["steps"] == 200
    assert run["config"]["exploration"]["noise"]["decay_steps"] == 200
    assert [e["step"] for e in evals] == [100, 200, 300]
    for summary in (*evals, run["final_evaluation"]):  # average return and collision rate at every evaluation
        assert {"return_mean", "collision_rate", "timeout_rate", "success_rate"} <= set(summary)
