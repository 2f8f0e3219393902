"""Recovery RL on the servo (``at_suite.agents.recovery``): the stall test, the config's checks, the
training env that starts at the servo's stalls, the policy that hands over at a stall, and a trained
model's meta and loading."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from at_suite.agents.config import load_config
from at_suite.agents.policies import PolicyLoadError, load_policy, meta_path, model_meta
from at_suite.agents.recovery import (RecoveryConfig, RecoveryPolicy, Stall, StallDetector, StallStartEnv,
                                      StallTest, find_stalls, stall_step)
from at_suite.agents.servo import ServoPolicy
from at_suite.errors import ConfigError

LOWER, UPPER = (-1.0, -2.0), (1.0, 2.0)


# ------------------------------------------------------------------------------------------ the stall test (pure)

def _trajectory(at_limit: list[bool]) -> np.ndarray:
    """Two joints; the second sits 0.005 rad from its upper limit where ``at_limit``, else mid-range."""
    return np.array([[0.0, 1.995 if a else 0.0] for a in at_limit])


def test_a_stall_is_the_step_that_completes_the_run_at_a_limit():
    flags = [False, True, True, False, True, True, True, True]
    assert stall_step(_trajectory(flags), LOWER, UPPER, 0.01, 3) == 6
    assert stall_step(_trajectory(flags), LOWER, UPPER, 0.01, 4) == 7
    assert stall_step(_trajectory(flags), LOWER, UPPER, 0.01, 5) is None


def test_both_limits_count_and_the_margin_decides():
    near_lower = np.array([[-0.99, 0.0]] * 3)
    assert stall_step(near_lower, LOWER, UPPER, 0.02, 3) == 2
    assert stall_step(near_lower, LOWER, UPPER, 0.005, 3) is None


@settings(max_examples=60, deadline=None)
@given(st.lists(st.booleans(), min_size=1, max_size=40), st.integers(1, 6))
def test_the_online_detector_fires_at_the_end_of_the_first_run_at_a_limit_and_latches(flags, steps):
    test = StallTest(LOWER, UPPER, 0.01, steps)
    detector = StallDetector(test)
    q = _trajectory(flags)
    fired = [detector.update(row) for row in q]
    # the first t whose last `steps` flags are all at the limit
    expected = next((t for t in range(steps - 1, len(flags)) if all(flags[t + 1 - steps:t + 1])), None)
    assert fired == [expected is not None and t >= expected for t in range(len(flags))]
    assert stall_step(q, LOWER, UPPER, 0.01, steps) == expected
    detector.reset()
    assert not detector.fired


@pytest.mark.parametrize("kwargs, message", [
    ({"lower": (0.0, 1.0), "upper": (1.0, 1.0)}, r"recovery\.lower/upper: expected two equal-length lists with lower < upper"),
    ({"lower": (0.0,), "upper": (1.0, 2.0)}, r"recovery\.lower/upper: expected two equal-length"),
    ({"lower": ("a",), "upper": (1.0,)}, r"recovery\.lower/upper: expected lists of numbers"),
    ({"margin": 0.0}, r"recovery\.margin: expected a number above 0 to 1, got 0\.0"),
    ({"steps": 0}, r"recovery\.steps: must be >= 1, got 0"),
])
def test_a_bad_stall_test_names_the_field(kwargs, message):
    with pytest.raises(ConfigError, match=message):
        StallTest(**{"lower": LOWER, "upper": UPPER, **kwargs})


# ------------------------------------------------------------------------------------------ the config

def _recovery_config(**recovery):
    return load_config("configs/tiny.yaml").replace(recovery={"episodes": 4, **recovery})


def test_a_recovery_config_learns_rl_recovery_and_records_its_section():
    config = _recovery_config(margin=0.5, steps=3)
    assert config.learning == "rl-recovery"
    assert config.to_dict()["recovery"] == {"episodes": 4, "margin": 0.5, "steps": 3}
    assert "recovery" not in load_config("configs/tiny.yaml").to_dict()


def test_a_residual_recovery_config_learns_rl_recovery():
    config = _recovery_config().replace(residual={"scale": 0.5})
    assert config.learning == "rl-recovery" and config.residual.active
    with pytest.raises(ConfigError, match=r"learning: 'rl-residual' does not describe this run's recovery"):
        load_config({**config.to_dict(), "learning": "rl-residual"})


def test_the_shipped_recovery_config_parses():
    config = load_config("configs/waypoint_rl_recovery.yaml")
    assert config.learning == "rl-recovery" and config.recovery.active and config.her is not None


@pytest.mark.parametrize("change, message", [
    ({"recovery": {"episodes": -1}}, r"recovery\.episodes: must be >= 0, got -1"),
    ({"recovery": {"episodes": 4, "margin": 2}}, r"recovery\.margin: expected a number above 0 to 1"),
    ({"recovery": {"episodes": 4, "when": 1}}, r"recovery\.when"),
    ({"recovery": {"episodes": 4}, "guide": {"steps": 100}}, r"guide\.steps: a recovery learner"),
    ({"recovery": {"episodes": 4}, "algorithm": "PPO"}, r"recovery: only for the off-policy algorithms"),
    ({"recovery": {"episodes": 4}, "learning": "rl"}, r"learning: 'rl' does not describe this run's recovery"),
    ({"recovery": {"episodes": 4}, "env": "Push", "env_kwargs": {}}, r"recovery: .*Push has no waypoints"),
    ({"recovery": {"episodes": 4}, "n_envs": 2, "mix_envs": [{"env": "WaypointDoor"}]}, r"mix_envs: not with recovery"),
    ({"recovery": {"episodes": 4, "until": "waypoint"}, "her": {"n_sampled_goal": 4}, "env_kwargs": {"horizon": 50},
      "reward": {"reached_credit": 0.0}}, r"her: not with recovery\.until: waypoint"),
])
def test_bad_recovery_configs_name_the_field(change, message):
    data = {"env": "WaypointReach", "env_kwargs": {"n_waypoints": 1, "horizon": 50}, **change}
    with pytest.raises(ConfigError, match=message):
        load_config(data)


def test_recovery_config_checks_its_own_values():
    assert not RecoveryConfig().active
    with pytest.raises(ConfigError, match=r"recovery\.steps: expected an integer"):
        RecoveryConfig(episodes=2, steps=2.5)


# ------------------------------------------------------------------------------------------ the policy

class _Constant:
    def __init__(self, value):
        self.value = np.asarray(value, dtype=np.float32)
        self.calls = 0

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        self.calls += 1
        return self.value.copy(), state


@pytest.fixture(scope="module")
def spec():
    from at_suite.envs.observation import waypoint_observation_spec

    return waypoint_observation_spec(7)


def _obs(spec, joint_pos):
    obs = np.zeros(spec.size, dtype=np.float32)
    sl = spec.slices()
    obs[sl["joint_pos"]] = joint_pos
    obs[sl["pos_error"]] = [0.5, 0.0, 0.0]
    return obs


def test_the_policy_is_the_servo_until_the_stall_and_the_model_after(spec):
    test = StallTest((-1.0,) * 7, (1.0,) * 7, 0.01, 2)
    model = _Constant([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0])
    policy = RecoveryPolicy(model, spec, test)
    free, at_limit = _obs(spec, np.zeros(7)), _obs(spec, [0.995] + [0.0] * 6)
    servo = ServoPolicy(spec).action(free).astype(np.float32)
    assert np.array_equal(policy.predict(free)[0], servo)
    assert np.array_equal(policy.predict(at_limit)[0], ServoPolicy(spec).action(at_limit).astype(np.float32))
    assert not policy.took_over and model.calls == 0
    assert np.array_equal(policy.predict(at_limit)[0], model.value) and policy.took_over
    assert np.array_equal(policy.predict(free)[0], model.value)  # the model keeps the episode
    policy.start_episode()
    assert np.array_equal(policy.predict(free)[0], servo) and not policy.took_over


def test_the_policy_takes_one_observation_and_the_arm_the_test_has(spec):
    policy = RecoveryPolicy(_Constant(np.zeros(7)), spec, StallTest((-1.0,) * 7, (1.0,) * 7))
    with pytest.raises(ValueError, match="one observation at a time"):
        policy.predict(np.zeros((2, spec.size)))
    with pytest.raises(ConfigError, match="the stall test has 2 joint limits, the observation 7 joints"):
        RecoveryPolicy(_Constant(np.zeros(7)), spec, StallTest(LOWER, UPPER))


# ------------------------------------------------------------------------------------------ the env, training, loading

@pytest.mark.slow
def test_an_episode_starts_at_a_stall_replayed_exactly(reach):
    # joint 4 starts 0.44 rad from its upper limit: a 0.5 rad margin makes every servo episode stall
    stalls = find_stalls(reach, [5, 6], margin=0.5, steps=3)
    assert [s.seed for s in stalls] == [5, 6] and all(s.step >= 2 for s in stalls)
    servo = ServoPolicy(reach.observation_spec)
    obs, _ = reach.reset(seed=stalls[0].seed)
    for _ in range(stalls[0].step):
        obs, *_ = reach.step(servo.predict(obs)[0])
    env = StallStartEnv(reach, stalls[:1], margin=0.5, steps=3)
    start, info = env.reset(seed=0)
    assert np.array_equal(start, obs)
    assert info["stall_seed"] == stalls[0].seed and info["stall_step"] == stalls[0].step
    bad = StallStartEnv(reach, [Stall(stalls[0].seed, stalls[0].step + 5)], margin=0.5, steps=3)
    with pytest.raises(RuntimeError, match="did not stall at step"):
        bad.reset(seed=0)
    with pytest.raises(ConfigError, match="no servo stalls"):
        StallStartEnv(reach, [], margin=0.5, steps=3)


@pytest.mark.slow
def test_the_start_is_drawn_from_the_reset_seed(reach):
    stalls = find_stalls(reach, [5, 6, 7, 8], margin=0.5, steps=3)
    env = StallStartEnv(reach, stalls, margin=0.5, steps=3)
    draws = [env.reset(seed=11)[1]["stall_seed"]] + [env.reset()[1]["stall_seed"] for _ in range(5)]
    again = [env.reset(seed=11)[1]["stall_seed"]] + [env.reset()[1]["stall_seed"] for _ in range(5)]
    assert draws == again and len(set(draws)) > 1


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """A tiny recovery run (every servo episode stalls at a 0.5 rad margin) and its final model."""
    from at_suite.agents.training import train

    out = tmp_path_factory.mktemp("recovery") / "run"
    train(_recovery_config(margin=0.5, steps=3), out, progress=False)
    return out


@pytest.mark.slow
def test_a_recovery_run_searches_its_stalls_once_and_records_its_test(trained, reach):
    from at_suite.agents.training import STALLS_FILE

    saved = json.loads((trained / STALLS_FILE).read_text())
    assert saved["search"]["episodes"] == 4 and len(saved["stalls"]) == 4
    assert all(seed >= 1_000_000 for seed, _ in saved["stalls"])  # training seeds, never evaluation ones
    meta = json.loads(meta_path(trained / "final_model.zip").read_text())
    assert meta["learning"] == "rl-recovery"
    assert meta["recovery"]["margin"] == 0.5 and meta["recovery"]["steps"] == 3 and len(meta["recovery"]["lower"]) == 7
    policy, _ = load_policy(str(trained / "final_model.zip"), reach.observation_spec, env="WaypointReach")
    assert isinstance(policy, RecoveryPolicy) and policy.test == model_meta(trained / "final_model.zip").recovery
    obs, _ = reach.reset(seed=1)
    policy.start_episode()
    assert np.array_equal(policy.predict(obs)[0], ServoPolicy(reach.observation_spec).action(obs).astype(np.float32))


@pytest.mark.slow
def test_a_resumed_recovery_run_reads_its_saved_stalls(trained, tmp_path, monkeypatch):
    from at_suite.agents import training

    config = _recovery_config(margin=0.5, steps=3)
    monkeypatch.setattr(training, "_search_stalls", lambda *a: pytest.fail("searched again"))
    assert training.stall_pool(config, trained, progress=False) == \
        [Stall(a, b) for a, b in json.loads((trained / training.STALLS_FILE).read_text())["stalls"]]


@pytest.mark.slow
@pytest.mark.parametrize("recovery, extra, message", [
    ({"margin": 0.5, "steps": 3}, {}, r"recovery: expected an object with lower, margin, steps, upper"),
    ({"margin": 0.5, "steps": 0, "lower": [0.0], "upper": [1.0]}, {}, r"recovery\.steps: must be >= 1"),
    ({"margin": 0.5, "steps": 3, "lower": [0.0], "upper": [1.0]}, {"learning": "rl"},
     r"learning: a recovery model learned 'rl-recovery'"),
    (None, {}, r"recovery: a model that learned 'rl-recovery' runs with its stall test, and this meta has none"),
])
def test_a_bad_recovery_meta_is_refused(trained, tmp_path, recovery, extra, message):
    import shutil

    copy = tmp_path / "m.zip"
    shutil.copy(trained / "final_model.zip", copy)
    meta = json.loads(meta_path(trained / "final_model.zip").read_text())
    meta_path(copy).write_text(json.dumps({**meta, "recovery": recovery, **extra}))
    with pytest.raises(PolicyLoadError, match=message):
        model_meta(copy)


def test_a_new_episode_also_restarts_the_inner_policy(spec):
    class Held(_Constant):
        started = 0

        def start_episode(self):
            self.started += 1

    inner = Held(np.zeros(7))
    policy = RecoveryPolicy(inner, spec, StallTest((-1.0,) * 7, (1.0,) * 7))
    policy.start_episode()
    assert inner.started == 1


@pytest.mark.slow
def test_a_residual_recovery_run_loads_as_the_servo_then_servo_plus_correction(tmp_path, reach):
    from at_suite.agents.residual import ResidualPolicy
    from at_suite.agents.training import train

    out = tmp_path / "run"
    train(_recovery_config(margin=0.5, steps=3).replace(residual={"scale": 0.5}, critic_warmup_steps=20), out,
          progress=False)
    meta = json.loads(meta_path(out / "final_model.zip").read_text())
    assert meta["learning"] == "rl-recovery" and meta["residual"]["scale"] == 0.5 and meta["recovery"]["steps"] == 3
    policy, _ = load_policy(str(out / "final_model.zip"), reach.observation_spec, env="WaypointReach")
    assert isinstance(policy, RecoveryPolicy) and isinstance(policy.model, ResidualPolicy)
    servo = ServoPolicy(reach.observation_spec)
    obs, _ = reach.reset(seed=2)
    policy.start_episode()
    acted = []
    for _ in range(4):
        action = policy.predict(obs)[0]
        acted.append(np.array_equal(action, servo.action(obs).astype(np.float32)))
        obs, *_ = reach.step(action)
    assert acted[:2] == [True, True] and policy.took_over  # the servo alone until the third step's stall
    assert not all(acted[2:])  # then the servo plus the learned correction


def test_until_waypoint_hands_back_to_the_servo_once_the_stalled_waypoint_is_reached(spec):
    test = StallTest((-1.0,) * 7, (1.0,) * 7, 0.01, 1, until="waypoint")
    model = _Constant(np.full(7, 0.5))
    policy = RecoveryPolicy(model, spec, test)
    progress = spec.slices()["progress"]
    at_limit = _obs(spec, [0.995] + [0.0] * 6)
    free = _obs(spec, np.zeros(7))
    reached = free.copy()
    reached[progress] = 1 / 3
    assert np.array_equal(policy.predict(at_limit)[0], model.value)
    assert np.array_equal(policy.predict(free)[0], model.value)  # the same waypoint: still the model
    servo = ServoPolicy(spec).action(reached).astype(np.float32)
    assert np.array_equal(policy.predict(reached)[0], servo) and not policy.took_over
    stalled_again = at_limit.copy()
    stalled_again[progress] = 1 / 3
    assert np.array_equal(policy.predict(stalled_again)[0], model.value)  # a second stall, the model again


def test_until_is_checked_and_recorded_only_when_not_episode():
    assert "until" not in RecoveryConfig(episodes=2).to_dict()
    assert RecoveryConfig(episodes=2, until="waypoint").to_dict()["until"] == "waypoint"
    assert StallTest(LOWER, UPPER, until="waypoint").to_dict()["until"] == "waypoint"
    with pytest.raises(ConfigError, match=r"recovery\.until: expected one of 'episode', 'waypoint', got 'step'"):
        RecoveryConfig(episodes=2, until="step")


@pytest.mark.slow
@pytest.mark.parametrize("hold", [1, 4])
def test_until_waypoint_ends_at_the_hand_back_with_the_servos_rest_discounted_per_decision(hold):
    from at_suite.envs.gymnasium_env import make_gymnasium_env

    env = make_gymnasium_env("WaypointReach", n_waypoints=2, horizon=120)
    try:
        stall = find_stalls(env, [5], margin=0.5, steps=3)[0]
        servo = ServoPolicy(env.observation_spec)
        obs, _ = env.reset(seed=5)  # the servo's whole episode, its rewards step by step
        rewards, done = [], False
        while not done:
            obs, r, terminated, truncated, _ = env.step(servo.predict(obs)[0])
            rewards.append(float(r))
            done = terminated or truncated
        start = StallStartEnv(env, [stall], margin=0.5, steps=3, until="waypoint", gamma=0.9, hold=hold)
        obs, info = start.reset(seed=0)
        before, done, steps = info["waypoints_reached"], False, 0
        while not done:
            obs, reward, terminated, truncated, info = start.step(servo.predict(obs)[0])
            done, steps = terminated or truncated, steps + 1
        assert terminated and not truncated and info["recovered"] and info["waypoints_reached"] >= before + 1
        handed = stall.step + steps  # the steps before the hand-back's, and the hand-back's own
        assert handed + info["servo_steps"] == 120 == len(rewards)
        # the learner's decisions of `hold` steps start at the stall: the rest of the hand-back's
        # decision counts in full, each later decision's steps at 0.9 per decision
        in_decision = (steps - 1) % hold + 1
        rest = sum(0.9 ** ((in_decision + k) // hold) * r for k, r in enumerate(rewards[handed:]))
        assert reward == pytest.approx(rewards[handed - 1] + rest)
        if hold == 1:
            assert reward == pytest.approx(rewards[handed - 1] + 0.9 * sum(0.9 ** k * r for k, r in
                                                                           enumerate(rewards[handed:])))
    finally:
        env.close()


def test_a_start_at_a_stall_acts_with_the_model_at_once(spec):
    model = _Constant(np.full(7, 0.25))
    policy = RecoveryPolicy(model, spec, StallTest((-1.0,) * 7, (1.0,) * 7, steps=10, until="waypoint"))
    policy.start_at_stall()
    assert np.array_equal(policy.predict(_obs(spec, np.zeros(7)))[0], model.value)


@pytest.mark.slow
def test_a_search_without_stalls_is_refused_before_training(tmp_path):
    from at_suite.agents.training import stall_pool

    config = _recovery_config(margin=0.001, steps=40).replace(recovery={"episodes": 2, "margin": 0.001, "steps": 40})
    with pytest.raises(ConfigError, match=r"recovery\.episodes: the servo did not stall in 2 episodes"):
        stall_pool(config, tmp_path, progress=False)


@pytest.mark.slow
def test_a_stall_after_the_last_waypoint_is_decided_and_left_out_when_asked():
    from at_suite.envs.gymnasium_env import make_gymnasium_env

    env = make_gymnasium_env("WaypointReach", n_waypoints=1, horizon=80)
    try:  # joint 4 stays within 1 rad of its limit: a 50-step test fires only after the waypoint is reached
        late = find_stalls(env, [8], margin=1.0, steps=50)
        assert len(late) == 1 and late[0].decided and find_stalls(env, [8], margin=1.0, steps=50, open_only=True) == []
        early = find_stalls(env, [8], margin=1.0, steps=3)
        assert len(early) == 1 and not early[0].decided
        assert find_stalls(env, [8], margin=1.0, steps=3, open_only=True) == early
    finally:
        env.close()
