"""Residual RL on the servo (``at_suite.agents.residual``): the action map, the config's checks, the
training env, the zero start, and a trained model's meta and loading."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from at_suite.agents.config import load_config
from at_suite.agents.policies import PolicyLoadError, load_policy, meta_path, model_meta
from at_suite.agents.residual import (RESIDUAL_DIMS, ResidualConfig, ResidualEnv, ResidualPolicy, residual_action,
                                      zero_residual)
from at_suite.agents.servo import ServoPolicy
from at_suite.errors import ConfigError

_unit = st.floats(-1.0, 1.0, allow_nan=False, width=32)


# ------------------------------------------------------------------------------------------ the action map

def test_a_zero_correction_is_the_servo_action():
    base = np.array([0.5, -1.0, 0.2, 0.1, -0.2, 0.0, 1.0])
    assert np.array_equal(residual_action(base, np.zeros(6), 0.3), base)


def test_the_correction_moves_translation_and_rotation_by_scale_and_never_the_gripper():
    base = np.array([0.0, 0.0, 0.0, 0.1, 0.0, 0.0, -1.0])
    out = residual_action(base, np.array([1.0, -1.0, 0.5, -1.0, 0.0, 1.0]), 0.3)
    assert np.allclose(out, [0.3, -0.3, 0.15, -0.2, 0.0, 0.3, -1.0])


def test_the_arm_action_is_clipped_and_so_is_the_correction():
    base = np.array([0.9, -0.9, 0.0, 0.0, 0.0, 0.0, 1.0])
    out = residual_action(base, np.array([1.0, -1.0, 5.0, 0.0, 0.0, 0.0]), 0.5)
    assert np.allclose(out, [1.0, -1.0, 0.5, 0.0, 0.0, 0.0, 1.0])


@settings(max_examples=200, deadline=None)
@given(arrays(np.float64, (4, 7), elements=_unit), arrays(np.float64, (4, 6), elements=_unit),
       st.floats(0.0, 1.0))
def test_the_map_is_batched_bounded_and_at_most_scale_from_the_servo(base, correction, scale):
    out = residual_action(base, correction, scale)
    assert out.shape == (4, 7)
    assert np.all(np.abs(out) <= 1.0)
    assert np.array_equal(out[:, 6], base[:, 6])
    assert np.all(np.abs(out[:, :6] - base[:, :6]) <= scale + 1e-12)
    for i in range(4):  # each row as one action alone
        assert np.array_equal(residual_action(base[i], correction[i], scale), out[i])


def test_wrong_shapes_are_refused():
    with pytest.raises(ValueError, match=r"servo actions \(\.\.\., 7\) and corrections \(\.\.\., 6\)"):
        residual_action(np.zeros(7), np.zeros(7), 0.3)


# ------------------------------------------------------------------------------------------ the config

_RESIDUAL = {"env": "WaypointReach", "residual": {"scale": 0.3}}


def test_a_residual_config_learns_rl_residual_and_records_its_section():
    config = load_config(_RESIDUAL)
    assert config.learning == "rl-residual"
    assert config.residual == ResidualConfig(scale=0.3)
    assert config.to_dict()["residual"] == {"scale": 0.3, "initial_log_std": -1.0}
    assert load_config(config.to_dict()) == config


def test_without_residual_the_record_has_no_section():
    config = load_config({"env": "WaypointReach"})
    assert not config.residual.active and "residual" not in config.to_dict() and config.learning == "rl"


def test_the_shipped_residual_config_parses():
    config = load_config("configs/waypoint_rl_residual.yaml")
    assert config.residual.active and config.learning == "rl-residual" and config.guide.steps == 0


@pytest.mark.parametrize("change, message", [
    ({"residual": {"scale": 1.5}}, r"^residual\.scale: expected a number from 0 to 1"),
    ({"residual": {"scale": 0.3, "initial_log_std": 5}}, r"^residual\.initial_log_std: expected a number"),
    ({"residual": {"scale": 0.3, "gain": 1}}, r"^residual\.gain: unknown key"),
    ({"algorithm": "TD3"}, r"^residual: residual RL is built on SAC's actor, got algorithm TD3"),
    ({"guide": {"steps": 1000}}, r"^guide\.steps: a residual learner's servo acts at every step already"),
    ({"her": True, "reward": {"reached_credit": 0.0}}, r"^her: not with residual"),
    ({"learning": "rl"}, r"^learning: 'rl' does not describe this run's residual, which makes it 'rl-residual'"),
    ({"env": "Navigation"}, r"^residual: the servo it corrects is the waypoint envs'; Navigation has no waypoints"),
    ({"residual": {"scale": 0, "hold": 5}}, r"^residual\.hold: only with residual\.scale > 0"),
    ({"residual": {"scale": 0, "initial_log_std": -2}}, r"^residual\.initial_log_std: only with residual\.scale > 0"),
])
def test_bad_residual_configs_name_the_field(change, message):
    with pytest.raises(ConfigError, match=message):
        load_config({**_RESIDUAL, **change})


def test_residual_config_checks_its_own_values():
    with pytest.raises(ConfigError, match=r"^residual\.scale"):
        ResidualConfig(scale=-0.1)
    with pytest.raises(ConfigError, match=r"^residual\.hold: must be >= 1, got 0"):
        ResidualConfig(scale=0.3, hold=0)
    with pytest.raises(ConfigError, match=r"^residual\.hold: expected an integer, got 2\.5"):
        ResidualConfig(scale=0.3, hold=2.5)


def test_a_hold_is_recorded_only_when_it_is_not_one():
    config = load_config({**_RESIDUAL, "residual": {"scale": 0.3, "hold": 5}})
    assert config.residual.hold == 5 and config.to_dict()["residual"]["hold"] == 5
    assert load_config(config.to_dict()) == config
    assert "hold" not in load_config(_RESIDUAL).to_dict()["residual"]


class _Counting:
    """A stand-in correction model: each call returns the next of ``corrections`` and counts the calls."""

    def __init__(self, corrections):
        self.corrections, self.calls = list(corrections), 0

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        self.calls += 1
        return np.asarray(self.corrections[self.calls - 1], dtype=np.float32), state


def _spec():
    from at_suite.envs.observation import waypoint_observation_spec

    return waypoint_observation_spec(7)


def test_a_held_policy_asks_its_model_once_per_hold_and_again_at_each_episode_start():
    spec = _spec()
    obs = np.zeros(spec.size, dtype=np.float32)
    model = _Counting([np.full(6, 0.1), np.full(6, -0.2), np.full(6, 0.3)])
    policy = ResidualPolicy(model, spec, 0.5, hold=3)
    seen = [policy.correction(obs, episode_start=np.array([t == 0]))[0][0] for t in range(4)]
    assert model.calls == 2 and np.allclose(seen, [0.1, 0.1, 0.1, -0.2])
    assert np.isclose(policy.correction(obs, episode_start=np.array([True]))[0][0], 0.3) and model.calls == 3
    base = ServoPolicy(spec).action(obs)
    assert np.allclose(policy.predict(obs)[0], residual_action(base, np.full(6, 0.3), 0.5))  # still held


def test_a_policy_checks_its_scale_and_hold_as_the_env_does():
    spec = _spec()
    with pytest.raises(ConfigError, match=r"^residual\.scale: expected a number above 0 to 1, got 0"):
        ResidualPolicy(_Counting([]), spec, 0.0)
    with pytest.raises(ConfigError, match=r"^residual\.hold: must be >= 1, got 0"):
        ResidualPolicy(_Counting([]), spec, 0.5, hold=0)


def test_a_held_policy_takes_one_observation_at_a_time():
    spec = _spec()
    policy = ResidualPolicy(_Counting([np.zeros(6)]), spec, 0.5, hold=2)
    with pytest.raises(ValueError, match="held for 2 steps takes one observation at a time"):
        policy.predict(np.zeros((2, spec.size), dtype=np.float32))


# ------------------------------------------------------------------------------------------ env, zero start, loading

@pytest.mark.slow
def test_the_residual_env_steps_the_servo_plus_the_correction(reach):
    from at_suite.envs.gymnasium_env import make_gymnasium_env

    residual = ResidualEnv(make_gymnasium_env("WaypointReach", n_waypoints=1, horizon=40), 0.3)
    try:
        assert residual.action_space.shape == (RESIDUAL_DIMS,)
        servo = ServoPolicy(reach.observation_spec)
        obs_a, _ = residual.reset(seed=5)
        obs_b, _ = reach.reset(seed=5)
        g = np.random.default_rng(0)
        for _ in range(10):
            correction = g.uniform(-1, 1, RESIDUAL_DIMS).astype(np.float32)
            arm = residual_action(servo.action(obs_b), correction, 0.3).astype(np.float32)
            obs_a, r_a, *_ = residual.step(correction)
            obs_b, r_b, *_ = reach.step(arm)
            assert np.array_equal(obs_a, obs_b) and r_a == r_b
    finally:
        residual.close()


@pytest.mark.slow
def test_a_held_correction_steps_the_env_hold_times_and_sums_the_reward(reach):
    from at_suite.envs.gymnasium_env import make_gymnasium_env

    residual = ResidualEnv(make_gymnasium_env("WaypointReach", n_waypoints=1, horizon=40), 0.3, hold=3)
    try:
        servo = ServoPolicy(reach.observation_spec)
        residual.reset(seed=5)
        obs_b, _ = reach.reset(seed=5)
        correction = np.linspace(-1, 1, RESIDUAL_DIMS).astype(np.float32)
        decisions = 0
        while True:
            obs_a, r_a, term_a, trunc_a, info_a = residual.step(correction)
            decisions += 1
            total = 0.0
            for _ in range(3):
                obs_b, r_b, term_b, trunc_b, info_b = reach.step(
                    residual_action(servo.action(obs_b), correction, 0.3).astype(np.float32))
                total += r_b
                if term_b or trunc_b:
                    break
            assert np.array_equal(obs_a, obs_b) and r_a == pytest.approx(total)
            assert (term_a, trunc_a, info_a["is_success"]) == (term_b, trunc_b, info_b["is_success"])
            if term_a or trunc_a:
                break
        assert decisions == 14 and trunc_a  # 40 steps: 13 whole holds and one of a single step
    finally:
        residual.close()


@pytest.mark.slow
def test_the_evaluation_loop_starts_each_episode_with_a_fresh_correction(reach):
    from at_suite.agents.evaluation import evaluate

    model = _Counting([np.zeros(6)] * 100)
    evaluate(reach, ResidualPolicy(model, reach.observation_spec, 0.3, hold=3), episodes=2, seed=0,
             policy_name="held", progress=False)
    assert model.calls == 2 * 14  # 40 steps an episode: 14 corrections each (27 if the hold ran across)


@pytest.mark.slow
def test_a_fresh_zeroed_learner_acts_as_the_servo(reach):
    from stable_baselines3 import SAC

    from at_suite.envs.gymnasium_env import make_gymnasium_env

    residual = ResidualEnv(make_gymnasium_env("WaypointReach", n_waypoints=1, horizon=40), 0.3)
    try:
        model = SAC("MlpPolicy", residual, policy_kwargs={"net_arch": [16, 16]}, seed=0, device="cpu")
        zero_residual(model, -2.0)
        obs, _ = reach.reset(seed=3)
        policy = ResidualPolicy(model, reach.observation_spec, 0.3)
        assert np.array_equal(policy.predict(obs)[0], ServoPolicy(reach.observation_spec).predict(obs)[0])
        mean, log_std, _ = model.actor.get_action_dist_params(model.policy.obs_to_tensor(obs)[0])
        assert float(mean.detach().abs().max()) == 0.0 and np.allclose(log_std.detach().numpy(), -2.0)
    finally:
        residual.close()


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """A tiny residual run's final model."""
    from at_suite.agents.training import train

    out = tmp_path_factory.mktemp("residual") / "run"
    config = load_config("configs/tiny.yaml").replace(residual={"scale": 0.3}, critic_warmup_steps=50)
    train(config, out, progress=False)
    return out / "final_model.zip"


@pytest.mark.slow
def test_a_trained_residual_model_records_and_loads_as_servo_plus_correction(trained, reach):
    meta = json.loads(meta_path(trained).read_text())
    assert meta["learning"] == "rl-residual" and meta["residual"]["scale"] == 0.3
    assert model_meta(trained).residual_scale == 0.3
    policy, _ = load_policy(str(trained), reach.observation_spec, env="WaypointReach")
    assert isinstance(policy, ResidualPolicy) and policy.model.action_space.shape == (RESIDUAL_DIMS,)
    obs, _ = reach.reset(seed=1)
    correction = policy.model.predict(obs, deterministic=True)[0]
    expected = residual_action(ServoPolicy(reach.observation_spec).action(obs), correction, 0.3)
    assert np.allclose(policy.predict(obs)[0], expected)
    assert not np.allclose(correction, 0.0)  # the actor moved once the critic warm-up ended


@pytest.mark.slow
@pytest.mark.parametrize("residual, extra, message", [
    ({"scale": 2.0}, {}, r"residual\.scale: expected a number above 0 to 1, got 2\.0"),
    ({"scale": 0}, {}, r"residual\.scale: expected a number above 0 to 1, got 0"),
    (0.3, {}, r"residual: expected an object with the correction's scale, got 0\.3"),
    ({"scale": 0.3}, {"learning": "rl"}, r"learning: a residual model learned 'rl-residual'"),
    ({"scale": 0.3, "hold": 0}, {}, r"residual\.hold: must be >= 1, got 0"),
    ({"scale": 0.3, "hold": 2.0}, {}, r"residual\.hold: expected an integer, got 2\.0"),
])
def test_a_bad_residual_meta_is_refused(trained, tmp_path, residual, extra, message):
    import shutil

    copy = tmp_path / "m.zip"
    shutil.copy(trained, copy)
    meta = json.loads(meta_path(trained).read_text())
    meta_path(copy).write_text(json.dumps({**meta, "residual": residual, **extra}))
    with pytest.raises(PolicyLoadError, match=message):
        model_meta(copy)


@pytest.mark.slow
def test_a_residual_meta_on_a_full_action_network_is_refused(reach, tmp_path):
    from at_suite.agents.policies import SHIPPED_CLONE_WAYPOINT

    import shutil

    copy = tmp_path / "agent.zip"
    shutil.copy(SHIPPED_CLONE_WAYPOINT, copy)
    meta = json.loads(meta_path(SHIPPED_CLONE_WAYPOINT).read_text())
    meta_path(copy).write_text(json.dumps({**meta, "learning": "rl-residual", "residual": {"scale": 0.3}}))
    with pytest.raises(PolicyLoadError, match=r"is a residual model, but its network outputs 7 actions"):
        load_policy(str(copy), reach.observation_spec, env="WaypointReach")


@pytest.mark.slow
def test_a_residual_run_resumes_with_its_wrapper_and_records(tmp_path):
    from at_suite.agents.policies import zip_weights
    from at_suite.agents.training import train

    out = tmp_path / "run"
    config = load_config("configs/tiny.yaml").replace(residual={"scale": 0.3}, critic_warmup_steps=20,
                                                      checkpoint_every_steps=0)
    train(config, out, steps=200, progress=False)
    before = zip_weights(out / "final_model.zip")["actor.mu.weight"]
    assert float(before.abs().max()) > 0  # the actor moved after its warm-up
    train(config, out, resume=out, progress=False)
    meta = json.loads(meta_path(out / "final_model.zip").read_text())
    assert meta["num_timesteps"] == 300 and meta["residual"]["scale"] == 0.3 and meta["learning"] == "rl-residual"


@pytest.mark.slow
def test_a_held_residual_run_records_its_hold_and_loads_held(tmp_path, reach):
    import csv

    from at_suite.agents.training import train

    out = tmp_path / "run"
    config = load_config("configs/tiny.yaml").replace(residual={"scale": 0.3, "hold": 4}, critic_warmup_steps=20,
                                                      checkpoint_every_steps=0)
    train(config, out, steps=100, progress=False)
    meta = json.loads(meta_path(out / "final_model.zip").read_text())
    assert meta["residual"]["hold"] == 4 and model_meta(out / "final_model.zip").residual_hold == 4
    policy, _ = load_policy(str(out / "final_model.zip"), reach.observation_spec, env="WaypointReach")
    assert isinstance(policy, ResidualPolicy) and policy.hold == 4
    assert meta["num_timesteps"] == 100  # decisions
    # the monitor logs decisions: a 50-step episode is 12 holds of 4 steps and one of 2
    rows = [r for f in (out / "monitor").glob("*.csv") for r in list(csv.reader(f.open()))[2:]]
    assert rows and all(int(r[1]) == 13 for r in rows)
