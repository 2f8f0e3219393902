"""Push recovery (at_suite.agents.pushes, push_training): the stuck test, the arms, the value, the policy, a run."""

from __future__ import annotations

import json

import numpy as np
import pytest

from at_suite.agents.policies import PolicyLoadError, load_policy, observation_kwargs
from at_suite.agents.pushes import (PushConfig, PushModelError, PushOutcomes, PushRecoveryPolicy, PushValue,
                                    StuckTrigger, describe_pushes, fit_push_value, load_push_model, push_directions,
                                    push_features, save_push_model)
from at_suite.agents.recovery import StallTest
from at_suite.agents.residual import residual_action
from at_suite.agents.servo import ServoPolicy
from at_suite.errors import ConfigError

LIMITS = ((-1.0,) * 7, (1.0,) * 7)


@pytest.fixture(scope="module")
def spec():
    from at_suite.envs.observation import waypoint_observation_spec

    return waypoint_observation_spec(7)


def _obs(spec, joint0: float, progress: float = 0.0, pos_error=(0.5, 0.0, 0.0)):
    obs = np.zeros(spec.size, dtype=np.float32)
    sl = spec.slices()
    obs[sl["joint_pos"]] = [joint0] + [0.0] * 6
    obs[sl["pos_error"]] = pos_error
    obs[sl["progress"]] = progress
    return obs


def _trigger(spec, patience, steps=2):
    sl = spec.slices()
    return StuckTrigger(StallTest(*LIMITS, 0.01, steps), patience, sl["joint_pos"], sl["progress"])


# ------------------------------------------------------------------------------------------ pure parts

def test_arm_zero_is_no_push_and_the_rest_are_seeded_unit_directions():
    arms = push_directions(5, 3)
    assert arms.shape == (6, 6) and not arms[0].any()
    assert np.allclose(np.linalg.norm(arms[1:], axis=1), 1.0)
    assert np.array_equal(arms, push_directions(5, 3)) and not np.array_equal(arms, push_directions(5, 4))
    assert np.array_equal(push_directions(3, 3)[1:], arms[1:4])  # more directions extend the same draw


def test_the_features_are_the_observation_the_joint_fractions_and_the_limit_flags():
    obs = np.array([[-0.97, 0.0, 0.5, 9.0], [0.99, -0.5, 0.0, 1.0]])
    f = push_features(obs, (-1.0, -1.0), (1.0, 1.0))
    assert f.shape == (2, 4 + 2 + 2 + 2)
    assert np.array_equal(f[:, :4], obs)
    assert np.allclose(f[:, 4:6], [[0.015, 0.5], [0.995, 0.25]])
    assert np.array_equal(f[:, 6:8], [[1, 0], [0, 0]]) and np.array_equal(f[:, 8:], [[0, 0], [1, 0]])


def test_stuck_is_a_stall_then_patience_steps_without_progress(spec):
    trig = _trigger(spec, patience=3)
    free, limit = _obs(spec, 0.0), _obs(spec, 0.995)
    assert not trig.update(free)
    fired = [trig.update(limit) for _ in range(2 + 3)]  # the stall at the 2nd, stuck 3 later
    assert fired == [False, False, False, False, True]
    assert not trig.update(limit)  # quiet until reset
    trig.reset()
    assert [trig.update(limit) for _ in range(5)][-1]


def test_progress_during_the_patience_rearms_and_the_last_waypoint_never_triggers(spec):
    trig = _trigger(spec, patience=3)
    limit = _obs(spec, 0.995)
    assert not any(trig.update(limit) for _ in range(4))  # stalled, 2 steps into the patience
    moved = _obs(spec, 0.995, progress=1 / 3)
    assert not trig.update(moved)  # the waypoint was reached: re-armed, and this step starts a new run
    assert [trig.update(moved) for _ in range(4)] == [False, False, False, True]
    done = _trigger(spec, patience=0)
    assert not any(done.update(_obs(spec, 0.995, progress=1.0)) for _ in range(10))


def test_bad_push_options_name_the_field():
    with pytest.raises(ConfigError, match="push.hold"):
        PushConfig(hold=0)
    with pytest.raises(ConfigError, match="push.scale"):
        PushConfig(scale=-1.0)
    with pytest.raises(ConfigError, match="push.margin"):
        PushConfig(margin=0.0)
    with pytest.raises(ConfigError, match=r"push: unknown field\(s\) \['holds'\]"):
        PushConfig.from_dict({"holds": 3})
    assert PushConfig.from_dict(PushConfig(directions=4).to_dict()) == PushConfig(directions=4)


def _outcomes(n=60, arms=3, seed=0, size=10):
    """Stuck states where arm 1 pays when joint 0 is low and arm 2 when it is high; arm 0 pays a little."""
    rng = np.random.default_rng(seed)
    obs = rng.uniform(-1, 1, size=(n, size))
    ret = np.zeros((n, arms))
    ret[:, 0] = 1.0
    ret[:, 1] = np.where(obs[:, 0] < 0, 5.0, 0.0)
    ret[:, 2] = np.where(obs[:, 0] >= 0, 5.0, 0.0)
    return PushOutcomes(tuple(range(n)), (10,) * n, obs, ret, ret > 2.0, n)


def test_the_value_learns_which_push_pays_where():
    data = _outcomes(300)
    value = fit_push_value(data, (-1.0,) * 7, (1.0,) * 7, hidden=16, members=2, epochs=400)
    test = _outcomes(200, seed=1)
    clear = np.abs(test.observations[:, 0]) > 0.25  # away from the step
    choice = value(test.observations).argmax(axis=1)
    assert np.mean((choice == np.where(test.observations[:, 0] < 0, 1, 2))[clear]) >= 0.95
    again = PushValue.from_dict(json.loads(json.dumps(value.to_dict())))
    assert np.allclose(again(test.observations), value(test.observations))


def test_outcomes_round_trip_and_concatenate():
    a, b = _outcomes(3), _outcomes(2, seed=4)
    both = PushOutcomes.concatenate([a, b], 3, 10)
    assert len(both) == 5 and both.searched == 5
    back = PushOutcomes.from_dict(json.loads(json.dumps(both.to_dict())))
    assert back.seeds == both.seeds and np.array_equal(back.returns, both.returns)
    assert np.array_equal(back.success, both.success) and np.allclose(back.observations, both.observations)
    assert len(PushOutcomes.concatenate([], 3, 10)) == 0
    empty = PushOutcomes.from_dict(PushOutcomes((), (), np.zeros((0, 10)), np.zeros((0, 3)), np.zeros((0, 3), bool),
                                                7).to_dict())
    mixed = PushOutcomes.concatenate([a, empty, b], 3, 10)
    assert mixed.seeds == both.seeds and mixed.searched == 12 and mixed.observations.shape == (5, 10)


def test_too_few_stuck_states_are_refused():
    with pytest.raises(ConfigError, match="1 stuck states to learn from"):
        fit_push_value(_outcomes(1), (-1.0,) * 7, (1.0,) * 7)


class _Prefers:
    """A value that ranks the arms in a fixed order (highest first)."""

    def __init__(self, order, template):
        self.order, self.template = order, template

    def __call__(self, observations):
        v = np.zeros(len(self.order))
        v[list(self.order)] = np.arange(len(self.order), 0, -1)
        return v

    @property
    def arms(self):
        return len(self.order)

    def check_observation(self, size):
        pass

    lower, upper = LIMITS


def test_the_policy_is_the_servo_until_stuck_then_pushes_for_hold_steps(spec):
    config = PushConfig(directions=2, hold=3, patience=1, steps=2, scale=0.5)
    policy = PushRecoveryPolicy(_Prefers([2, 0, 1], None), spec, config)
    arms = push_directions(2, 0)
    servo = ServoPolicy(spec)
    limit = _obs(spec, 0.995)
    base = servo.action(limit).astype(np.float32)
    actions = [policy.predict(limit)[0] for _ in range(5)]
    for a in actions[:2]:  # the stall (2 steps), then one step of patience: stuck at the 3rd
        assert np.array_equal(a, base)
    pushed = residual_action(base, arms[2], 0.5).astype(np.float32)
    for a in actions[2:5]:
        assert np.array_equal(a, pushed)
    assert policy.chosen == [2]
    for _ in range(3):
        assert np.array_equal(policy.predict(limit)[0], base)
    assert policy.chosen == [2, 0]  # stuck again: the next best arm, no push, is a servo phase
    # every arm was tried at this waypoint: the servo alone from now on
    more = [policy.predict(limit)[0] for _ in range(12)]
    assert policy.chosen == [2, 0, 1, -1]
    assert np.array_equal(more[-1], base)
    # each stuck step: the stall (2 steps) and patience (1) after the hold (3) of the last choice
    record = policy.episode_record()
    assert record == {"pushes": [{"step": 2, "arm": 2}, {"step": 7, "arm": 0},
                                 {"step": 12, "arm": 1}, {"step": 17, "arm": -1}]}
    assert describe_pushes(record["pushes"]) == \
        "stuck at step 2 (push 2), 7 (no push), 12 (push 1), 17 (every push tried)"
    policy.start_episode()
    assert policy.episode_record() == {} and policy.chosen == []


def test_reaching_the_waypoint_makes_every_arm_untried_again(spec):
    config = PushConfig(directions=2, hold=1, patience=0, steps=1)
    policy = PushRecoveryPolicy(_Prefers([1, 2, 0], None), spec, config)
    policy.predict(_obs(spec, 0.995))
    assert policy.chosen == [1]
    policy.predict(_obs(spec, 0.995, progress=1 / 3))  # the waypoint changed: re-armed, a new stall at once
    assert policy.chosen == [1, 1]
    policy.start_episode()
    assert policy.chosen == []
    policy.start_at_stall()  # as after the stall detector fired: stuck at the next observation (patience 0)
    policy.predict(_obs(spec, 0.0))
    assert policy.chosen == [1]


def test_the_policy_checks_its_value_against_the_observation_and_config(spec):
    with pytest.raises(ConfigError, match="the value scores 3 arms, the config has 5"):
        PushRecoveryPolicy(_Prefers([0, 1, 2], None), spec, PushConfig(directions=4))
    with pytest.raises(ValueError, match="one observation at a time"):
        PushRecoveryPolicy(_Prefers([0, 1, 2], None), spec, PushConfig(directions=2)).predict(np.zeros((2, spec.size)))


def test_a_model_file_round_trips_and_bad_fields_are_named(tmp_path, spec):
    value = fit_push_value(_outcomes(size=spec.size), *LIMITS, hidden=8, members=1, epochs=5)
    path = tmp_path / "push_model.json"
    save_push_model(path, value, PushConfig(directions=2), {"env": "WaypointReach"})
    got, config, record = load_push_model(path)
    assert config == PushConfig(directions=2) and record == {"env": "WaypointReach"}
    policy, name = load_policy(tmp_path, spec)
    assert isinstance(policy, PushRecoveryPolicy) and name == str(tmp_path)
    assert observation_kwargs(tmp_path, "WaypointReach") == {}
    other = tmp_path / "other.json"
    save_push_model(other, fit_push_value(_outcomes(), *LIMITS, hidden=8, members=1, epochs=5), PushConfig(directions=2),
                    {})
    with pytest.raises(PolicyLoadError, match="reads 10-entry observations, not 43"):
        load_policy(other, spec)
    data = json.loads(path.read_text())
    for change, message in ((lambda d: d.update(kind="sb3"), "kind: expected 'push-recovery'"),
                            (lambda d: d["config"].update(directions=5), "scores 3 arms, config.directions gives 6"),
                            (lambda d: d["config"].update(hold=0), "config.hold"),
                            (lambda d: d.update(learning="rl"), "learning: expected 'rl-push'"),
                            (lambda d: d["value"]["layers"][0][0].pop(), r"value.layers\[0\]\[0\]: expected \[weight, bias\]"),
                            (lambda d: d["value"].update(layers=[]), "value.layers: expected a non-empty list"),
                            (lambda d: d["value"]["layers"][0][-1][1].pop(), r"value.layers\[0\]\[2\]: a weight of shape"),
                            (lambda d: d["value"].update(std=[0.0] * len(d["value"]["std"])), "value.mean/std"),
                            (lambda d: d["value"].pop("target_std"), "value.target_mean/target_std")):
        bad = json.loads(json.dumps(data))
        change(bad)
        path.write_text(json.dumps(bad))
        with pytest.raises(PushModelError, match=message):
            load_push_model(path)
        with pytest.raises(PolicyLoadError, match=message):
            load_policy(path, spec)
    path.write_text("{")
    with pytest.raises(PushModelError, match="cannot read it as JSON"):
        load_push_model(path)


def test_a_folder_named_agent_does_not_shadow_the_shipped_agent(tmp_path, spec, monkeypatch):
    from at_suite.agents.policies import SHIPPED_AGENT, _push_model_path

    (tmp_path / "agent").mkdir()
    save_push_model(tmp_path / "agent" / "push_model.json",
                    fit_push_value(_outcomes(size=spec.size), *LIMITS, hidden=8, members=1, epochs=5),
                    PushConfig(directions=2), {})
    monkeypatch.chdir(tmp_path)
    assert _push_model_path("agent") == SHIPPED_AGENT  # the name: the shipped agent, not the folder
    assert _push_model_path("agent", "Push") is None  # Push's agent is a network zip
    assert isinstance(load_policy("./agent", spec)[0], PushRecoveryPolicy)  # the folder, named as a path


def test_a_push_model_is_refused_where_a_network_is_needed_naming_its_file(tmp_path, spec):
    from at_suite.agents.policies import network_model_path

    save_push_model(tmp_path / "push_model.json",
                    fit_push_value(_outcomes(size=spec.size), *LIMITS, hidden=8, members=1, epochs=5),
                    PushConfig(directions=2), {})
    for given in (tmp_path, str(tmp_path), tmp_path / "push_model.json", "rl-push", "agent"):
        with pytest.raises(PolicyLoadError, match=r"push_model\.json, a push model .* no network weights"):
            network_model_path(given, "WaypointReach")


def test_the_shipped_push_model_loads_by_its_name_on_the_waypoint_envs_only(spec):
    policy, name = load_policy("rl-push", spec, env="WaypointReach")
    assert isinstance(policy, PushRecoveryPolicy) and name == "rl-push" and policy.config == PushConfig()
    assert observation_kwargs("rl-push", "WaypointReach") == {}
    with pytest.raises(PolicyLoadError, match=r"no shipped 'rl-push' model for Push"):
        load_policy("rl-push", spec, env="Push")


def test_saved_chunks_of_other_settings_are_refused_not_overwritten(tmp_path):
    from at_suite.agents.push_training import _resumed, exploration_key

    key = exploration_key("WaypointReach", {}, PushConfig())
    path = tmp_path / "700000.json"
    assert _resumed(path, key, [700000]) is None  # none saved: explore
    path.write_text("{")
    assert _resumed(path, key, [700000]) is None  # unreadable: explore again
    part = _outcomes(size=4)
    path.write_text(json.dumps({"key": key, "seeds": list(part.seeds), "outcomes": part.to_dict()}))
    assert _resumed(path, key, list(part.seeds)).seeds == part.seeds
    for other, fields in ((exploration_key("WaypointReach", {}, PushConfig(hold=10, scale=0.5)), "push.hold, push.scale"),
                          (exploration_key("WaypointDoor", {}, PushConfig()), "env"),
                          (exploration_key("WaypointReach", {"horizon": 200}, PushConfig()), "env_kwargs.horizon")):
        with pytest.raises(ConfigError, match=f"{path.name}: explored with other settings \\(they differ in {fields}\\)"):
            _resumed(path, other, list(part.seeds))


def test_a_rerun_with_other_settings_is_refused_before_any_env_is_built(tmp_path, monkeypatch):
    import at_suite.envs.gymnasium_env as gymnasium_env
    from at_suite.agents.push_training import OUTCOMES_DIR, PushTraining, exploration_key, train_pushes

    training = PushTraining(episodes=5, first_seed=700000, chunk=5)
    part = _outcomes(size=4)
    (tmp_path / OUTCOMES_DIR).mkdir()
    (tmp_path / OUTCOMES_DIR / "700000.json").write_text(json.dumps(
        {"key": exploration_key("WaypointReach", {}, PushConfig(hold=10)), "seeds": list(range(700000, 700005)),
         "outcomes": part.to_dict()}))

    def no_env(*args, **kwargs):
        raise AssertionError("an env was built before the saved chunks were checked")

    monkeypatch.setattr(gymnasium_env, "make_gymnasium_env", no_env)
    with pytest.raises(ConfigError, match=r"700000\.json: explored with other settings \(they differ in push\.hold\)"):
        train_pushes(training, tmp_path, progress=False)


# ------------------------------------------------------------------------------------------ with the simulator

@pytest.mark.slow
def test_a_run_explores_every_arm_from_an_exact_replay_fits_and_resumes(tmp_path):
    from at_suite.agents.push_training import OUTCOMES_DIR, PUSH_MODEL_FILE, PushTraining, train_pushes
    from at_suite.envs.gymnasium_env import make_gymnasium_env

    # of seeds 700010-700029 the servo is stuck in 700010 (at step 140) and 700029 (at 195) only
    training = PushTraining(push=PushConfig(directions=2), episodes=20, first_seed=700010, n_procs=2, chunk=5,
                            members=1, epochs=20)
    path = train_pushes(training, tmp_path, progress=False)
    assert path == tmp_path / PUSH_MODEL_FILE
    chunks = sorted((tmp_path / OUTCOMES_DIR).glob("*.json"))
    assert [c.name for c in chunks] == ["700010.json", "700015.json", "700020.json", "700025.json"]  # 2 empty
    got = PushOutcomes.concatenate([PushOutcomes.from_dict(json.loads(c.read_text())["outcomes"]) for c in chunks],
                                   3, 43)
    assert got.seeds == (700010, 700029) and got.steps == (140, 195)
    # arm 0 is the servo's own episode, from the stuck state on
    env = make_gymnasium_env("WaypointReach")
    try:
        servo = ServoPolicy(env.observation_spec)
        obs, _ = env.reset(seed=700010)
        total, done, t = 0.0, False, 0
        while not done:
            obs, r, term, trunc, info = env.step(servo.action(obs).astype(np.float32))
            total += r if t >= 140 else 0.0
            t += 1
            done = term or trunc
        assert got.returns[0, 0] == pytest.approx(total) and got.success[0, 0] == info["is_success"]
    finally:
        env.close()
    run = json.loads((tmp_path / "run.json").read_text())
    assert run["stuck_states"] == 2 and run["episodes"] == 20
    before = {c.name: c.stat().st_mtime_ns for c in chunks}
    model = json.loads(path.read_text())
    assert train_pushes(training, tmp_path, progress=False) == path
    assert {c.name: c.stat().st_mtime_ns for c in chunks} == before  # the saved chunks were read, not explored
    assert json.loads(path.read_text())["value"] == model["value"]  # the same fit on the same data
    policy, _ = load_policy(tmp_path, env.observation_spec)
    assert isinstance(policy, PushRecoveryPolicy) and policy.config == training.push
