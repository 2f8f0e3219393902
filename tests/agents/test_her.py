"""Goal relabelling in training: the replay buffer's relabelled rewards, the pure-RL config checks, and a
tiny goal-conditioned run whose model loads from weights and runs on the flat env."""

from __future__ import annotations

import io
import pickle
import zipfile
from pathlib import Path

import numpy as np
import pytest

from at_suite.agents.config import EVAL_SEED_LIMIT, ConfigError, MixEnv, TrainConfig, learning_of, load_config
from at_suite.agents.her import GoalReplayBuffer, HerConfig
from at_suite.agents.policies import load_policy, model_meta
from at_suite.agents.training import train
from at_suite.envs.goal import GOAL_SIZE, SPEED_INDEX, GoalConditionedPolicy, goal_reward
from at_suite.envs.gymnasium_env import make_gymnasium_env
from at_suite.rewards import RewardConfig, action_effort

ROOT = Path(__file__).resolve().parents[2]
REWARD = {"reached_credit": 0.0, "position_scale": 30.0, "settle_weight": 0.5}


def _spaces():
    from gymnasium import spaces

    box = lambda n: spaces.Box(-5.0, 5.0, (n,), np.float32)  # noqa: E731
    return spaces.Dict({"observation": box(4), "achieved_goal": box(GOAL_SIZE), "desired_goal": box(GOAL_SIZE)}), \
        spaces.Box(-1.0, 1.0, (2,), np.float32)


def _filled_buffer(rng, reward=REWARD, episodes=3, length=12, regions=None):
    """A buffer of random goal episodes whose stored rewards are the env's: the goal reward, less the
    action cost of the effort each step's info reports (the first action component's, as an env whose arm
    is that component reports it); with ``regions`` (one per episode), each step's info reports its
    episode's success region."""
    obs_space, act_space = _spaces()
    buf = GoalReplayBuffer(500, obs_space, act_space, env=None, n_envs=1, n_sampled_goal=4,
                           goal_selection_strategy="future", reward=reward)
    config = RewardConfig.from_dict(reward)
    for e in range(episodes):
        region = None if regions is None else np.asarray(regions[e], dtype=np.float64)
        desired = rng.uniform(-1, 1, GOAL_SIZE).astype(np.float32)
        achieved = rng.uniform(-1, 1, GOAL_SIZE).astype(np.float32)
        for t in range(length):
            nxt = rng.uniform(-1, 1, GOAL_SIZE).astype(np.float32)
            nxt[-1] = 0.0 if t % 2 else abs(nxt[-1])  # the joint speed: still at every other step
            obs = {"observation": rng.normal(size=(1, 4)).astype(np.float32), "achieved_goal": achieved[None],
                   "desired_goal": desired[None]}
            next_obs = {"observation": rng.normal(size=(1, 4)).astype(np.float32), "achieved_goal": nxt[None],
                        "desired_goal": desired[None]}
            action = rng.uniform(-1, 1, (1, 2)).astype(np.float32)
            effort = action_effort(action[0, :1].astype(np.float64))
            r = np.array([goal_reward(nxt, desired, config, effort, region)], np.float32)
            done = np.array([t == length - 1])
            info = {"TimeLimit.truncated": bool(done[0]), "action_effort": effort}
            if region is not None:
                info["success_region"] = tuple(region)
            buf.add(obs, next_obs, action, r, done, [info])
            achieved = nxt
    return buf, config


def test_relabelled_transitions_carry_the_recomputed_reward():
    rng = np.random.default_rng(0)
    buf, config = _filled_buffer(rng)
    batch = buf.sample(256)
    achieved = batch.next_observations["achieved_goal"].numpy()
    desired = batch.observations["desired_goal"].numpy()
    np.testing.assert_array_equal(batch.next_observations["desired_goal"].numpy(), desired)
    expected = goal_reward(achieved, desired, config)
    np.testing.assert_allclose(batch.rewards.numpy()[:, 0], expected, atol=1e-5)
    # most of the batch is relabelled (n_sampled_goal 4: 80%), and some relabelled goals were reached exactly
    assert np.isclose(batch.rewards.numpy(), config.max_reward, atol=1e-5).any()


def test_relabelled_transitions_carry_the_action_cost_the_env_reported():
    rng = np.random.default_rng(3)
    reward = {**REWARD, "action_weight": 3.0}
    buf, config = _filled_buffer(rng, reward=reward)
    batch = buf.sample(256)
    achieved = batch.next_observations["achieved_goal"].numpy()
    desired = batch.observations["desired_goal"].numpy()
    effort = action_effort(batch.actions.numpy()[:, :1].astype(np.float64))  # what the infos reported
    assert effort.min() < 0.05 and effort.max() > 0.5
    expected = goal_reward(achieved, desired, config, effort).astype(np.float32)
    np.testing.assert_array_equal(batch.rewards.numpy()[:, 0], expected)  # real and relabelled alike
    free = goal_reward(achieved, desired, RewardConfig.from_dict(REWARD))
    assert np.abs(batch.rewards.numpy()[:, 0] - free).max() > 1.0
    assert np.asarray(buf.env.effort).shape == ()  # no batch's efforts left behind
    np.testing.assert_array_equal(pickle.loads(pickle.dumps(buf)).efforts, buf.efforts)


def test_relabelled_transitions_are_judged_by_the_tolerances_of_the_steps_waypoint():
    rng = np.random.default_rng(5)
    reward = {**REWARD, "success_bonus": 1.0, "success_at_tolerance": True, "success_speed": 10.0}
    # goals in [-1, 1]: a 5 m region pays the bonus to every transition of its episode; a 0 m one only to
    # a goal relabelled with the transition's own achieved goal (zero errors)
    regions = [(5.0, np.inf, np.inf), (0.0, 0.0, 0.0), (5.0, np.inf, np.inf)]
    buf, config = _filled_buffer(rng, reward=reward, episodes=3, regions=regions)
    np.testing.assert_array_equal(buf.regions[:12, 0], np.broadcast_to(regions[0], (12, 3)))
    np.testing.assert_array_equal(buf.regions[12:24, 0], np.broadcast_to(regions[1], (12, 3)))
    batch_indices = np.arange(36)
    env_indices = np.zeros(36, dtype=int)
    samples = buf._get_virtual_samples(batch_indices, env_indices)  # every one relabelled
    achieved = samples.next_observations["achieved_goal"].numpy()
    desired = samples.observations["desired_goal"].numpy()
    free = goal_reward(achieved, desired, RewardConfig.from_dict({**REWARD, "success_bonus": 0.0}))
    bonus = samples.rewards.numpy()[:, 0] - free
    np.testing.assert_allclose(bonus[:12], 1.0, atol=1e-5)
    np.testing.assert_allclose(bonus[24:], 1.0, atol=1e-5)
    exact = np.all(achieved[12:24, :SPEED_INDEX] == desired[12:24, :SPEED_INDEX], axis=1)
    np.testing.assert_allclose(bonus[12:24], exact.astype(float), atol=1e-5)
    assert not exact.all()
    assert buf.env.region is None  # no batch's regions left behind
    np.testing.assert_array_equal(pickle.loads(pickle.dumps(buf)).regions, buf.regions)
    obs_space, act_space = _spaces()
    strict = GoalReplayBuffer(50, obs_space, act_space, env=None, n_envs=1, reward=reward)
    o = {k: np.zeros((1, *space.shape), np.float32) for k, space in obs_space.spaces.items()}
    with pytest.raises(ConfigError, match=r"the env's step info must report 'success_region'"):
        strict.add(o, o, np.zeros((1, 2), np.float32), np.zeros(1, np.float32), np.array([False]), [{}])
    assert GoalReplayBuffer(50, obs_space, act_space, env=None, n_envs=1, reward=REWARD).regions is None


def test_a_buffer_pickled_without_the_efforts_its_reward_needs_is_refused():
    rng = np.random.default_rng(4)
    buf, _ = _filled_buffer(rng, reward={**REWARD, "action_weight": 1.0})
    state = buf.__getstate__()
    state.pop("efforts")
    with pytest.raises(ConfigError, match=r"^GoalReplayBuffer: this pickled buffer's reward needs each transition's "
                                          r"efforts, which it did not keep"):
        GoalReplayBuffer.__new__(GoalReplayBuffer).__setstate__(state)
    free, _ = _filled_buffer(rng)  # no cost: nothing to keep
    state = free.__getstate__()
    state.pop("efforts"), state.pop("regions")
    old = GoalReplayBuffer.__new__(GoalReplayBuffer)
    old.__setstate__(state)
    assert old.efforts is None and old.regions is None


def test_a_step_without_its_effort_is_refused_by_a_buffer_with_an_action_cost():
    obs_space, act_space = _spaces()
    buf = GoalReplayBuffer(50, obs_space, act_space, env=None, n_envs=1, reward={**REWARD, "action_weight": 1.0})
    o = {k: np.zeros((1, *space.shape), np.float32) for k, space in obs_space.spaces.items()}
    for info in ({}, {"action_effort": None}):  # missing, or not a number
        with pytest.raises(ConfigError, match=r"the env's step info must report 'action_effort'"):
            buf.add(o, o, np.zeros((1, 2), np.float32), np.zeros(1, np.float32), np.array([False]), [info])
    assert GoalReplayBuffer(50, obs_space, act_space, env=None, n_envs=1, reward=REWARD).efforts is None


def test_relabelled_goals_ask_for_a_still_arm():
    from at_suite.envs.goal import SPEED_INDEX

    rng = np.random.default_rng(2)
    buf, _ = _filled_buffer(rng)
    goals = buf._sample_goals(np.arange(20), np.zeros(20, dtype=int))
    assert np.all(goals[:, SPEED_INDEX] == 0.0)
    assert buf.next_observations["achieved_goal"][:36, 0, SPEED_INDEX].any()  # some achieved speeds were not 0


def test_the_buffer_relabels_with_its_reward_after_pickling():
    rng = np.random.default_rng(1)
    buf, config = _filled_buffer(rng, reward={"reached_credit": 0.0, "position_scale": 5.0})
    buf = pickle.loads(pickle.dumps(buf))
    buf.set_env(object())  # what sb3 does after loading; the rewards never come from it
    batch = buf.sample(64)
    expected = goal_reward(batch.next_observations["achieved_goal"].numpy(),
                           batch.observations["desired_goal"].numpy(), config)
    np.testing.assert_allclose(batch.rewards.numpy()[:, 0], expected, atol=1e-5)


def _config(**changes):
    base = {"env": "WaypointReach", "env_kwargs": {"n_waypoints": 3, "horizon": 60}, "reward": REWARD, "her": True,
            "learning": "rl", "total_steps": 400, "n_envs": 2,
            "hyperparameters": {"learning_starts": 200, "batch_size": 32, "buffer_size": 2000,
                                "policy_kwargs": {"net_arch": [32, 32]}},
            "eval": {"every_steps": 400, "episodes": 1, "seed": 10000}, "checkpoint_every_steps": 200}
    base.update(changes)
    return base


def test_a_her_config_loads_with_its_options():
    c = load_config(_config(her={"n_sampled_goal": 2, "goal_selection_strategy": "final"}))
    assert c.her == HerConfig(n_sampled_goal=2, goal_selection_strategy="final")
    assert c.learning == "rl"
    assert c.to_dict()["her"] == {"n_sampled_goal": 2, "goal_selection_strategy": "final", "goal_episodes": True}
    assert "learning" not in c.to_dict() and "init_from" not in c.to_dict()  # derived / not set
    assert load_config(_config(init_from="runs/x")).to_dict()["init_from"] == "runs/x"
    assert load_config(c.to_dict()) == c
    assert load_config(_config(her=False, reward={})).to_dict()["her"] is False


@pytest.mark.parametrize("changes, message", [
    ({"reward": {}}, r"^reward.reached_credit: with her, the reward must be a function of the goals alone"),
    ({"algorithm": "PPO", "hyperparameters": {}}, r"^her: goal relabelling needs an off-policy algorithm"),
    ({"guide": {"steps": 300}, "learning": None}, r"^guide.steps: her trains from the reward alone"),
    ({"env_kwargs": {"observation": "relative"}}, r"^env_kwargs.observation: with her, goals are read"),
    ({"her": {"n_sampled_goal": 0}}, r"^her.n_sampled_goal: "),
    ({"her": {"goal_selection_strategy": "nearest"}}, r"^her.goal_selection_strategy: expected one of"),
    ({"her": {"relabel": 4}}, r"^her.relabel: unknown key"),
    ({"her": "yes"}, r"^her: "),
    ({"env": "Push", "env_kwargs": {}, "reward": None}, r"^her: goal relabelling is for the waypoint envs"),
])
def test_her_config_errors_name_the_field(changes, message):
    with pytest.raises(ConfigError, match=message):
        load_config(_config(**changes))


def test_a_pure_rl_config_rejects_any_guide_or_cloning_option():
    guided = {"her": False, "reward": {}, "learning": "rl"}
    with pytest.raises(ConfigError, match=r"^guide.steps: a pure-RL run \(learning: rl\) takes no guide or cloning"):
        load_config(_config(**guided, guide={"steps": 300}))
    with pytest.raises(ConfigError, match=r"^guide.steps: a pure-RL run"):
        load_config(_config(**guided, guide={"steps": 300, "bc_learning_rate": 1e-3}))
    with pytest.raises(ConfigError, match=r"^learning: 'clone' does not describe this run's guide, which makes it 'rl'"):
        load_config(_config(learning="clone"))
    with pytest.raises(ConfigError, match=r"^learning: expected one of"):
        load_config(_config(learning="supervised"))


def test_learning_is_derived_from_the_guide():
    assert load_config(ROOT / "configs" / "waypoint_agent.yaml").learning == "clone"
    assert load_config(ROOT / "configs" / "waypoint_rl.yaml").learning == "rl"
    assert load_config(ROOT / "configs" / "push.yaml").learning == "rl"
    cfg = load_config(_config(her=False, reward={}, learning=None, total_steps=1000,
                              guide={"steps": 500, "bc_learning_rate": 1e-3}))
    assert cfg.learning == "rl-from-demos"
    assert learning_of(cfg.guide, 400) == "clone"


@pytest.fixture(scope="module")
def her_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("her") / "run"
    train(_config(), out, progress=False)
    return out


@pytest.mark.slow
def test_a_her_run_saves_a_goal_conditioned_pure_rl_model(her_run):
    meta = model_meta(her_run / "final_model.zip")
    assert meta.goal_conditioned and meta.learning == "rl"
    env = make_gymnasium_env("WaypointReach", reward_config=REWARD, horizon=20)
    policy, _ = load_policy(her_run / "final_model.zip", env.observation_spec, env=env)
    assert isinstance(policy, GoalConditionedPolicy)
    obs, _ = env.reset(seed=0)
    action, _ = policy.predict(obs, deterministic=True)
    assert action.shape == (7,) and np.all(np.abs(action) <= 1)
    env.close()


@pytest.mark.slow
def test_a_her_run_with_an_action_cost_stores_the_rewards_it_relabels_with(tmp_path):
    """End to end: the rewards the env paid (stored with each real transition) are the buffer's own
    recomputation from the stored goals and action, so relabelled rewards are the env's."""
    out = tmp_path / "cost"
    reward = {**REWARD, "action_weight": 0.5}
    train(_config(total_steps=300, reward=reward), out, progress=False)
    buf = pickle.loads((out / "final_model.replay_buffer.pkl").read_bytes())
    assert buf.env.config.action_weight == 0.5
    n = buf.pos
    index, envs = np.repeat(np.arange(n), 2), np.tile([0, 1], n)
    effort = buf.efforts[index, envs]
    low, high = buf.action_space.low, buf.action_space.high
    stepped = low + (0.5 * (buf.actions[index, envs] + 1.0) * (high - low))  # sb3's unscale_action
    np.testing.assert_array_equal(effort, action_effort(stepped[:, :6].astype(np.float64)))  # the arm's 6 only
    assert effort.max() > 0.05
    # the goals are float32 (the env's reward is of the float64 state): equal to float32 rounding
    recomputed = goal_reward(buf.next_observations["achieved_goal"][index, envs],
                             buf.observations["desired_goal"][index, envs], RewardConfig.from_dict(reward), effort)
    np.testing.assert_allclose(buf.rewards[index, envs], recomputed, rtol=0, atol=2e-5)


@pytest.mark.slow
def test_a_her_run_resumes_with_its_replay_buffer(her_run):
    train(_config(total_steps=600), her_run, resume=her_run, progress=False)
    from at_suite.agents.checkpoints import model_num_timesteps

    assert model_num_timesteps(her_run / "final_model.zip") == 600


@pytest.mark.slow
def test_init_from_starts_a_run_from_a_models_weights(her_run, tmp_path):
    import torch

    from at_suite.agents.policies import zip_weights

    out = tmp_path / "init"
    train(_config(total_steps=1, init_from=str(her_run / "final_model.zip"),
                  hyperparameters={"learning_starts": 200, "batch_size": 32, "buffer_size": 2000,
                                   "policy_kwargs": {"net_arch": [32, 32]}}), out, progress=False)
    before, after = zip_weights(her_run / "final_model.zip"), zip_weights(out / "final_model.zip")
    assert set(before) == set(after)
    assert all(torch.equal(before[k], after[k]) for k in before)  # 1 step, before learning starts: unchanged
    with_optimizers = tmp_path / "init_optimizers"
    train(_config(total_steps=1, init_from=str(her_run / "final_model.zip"), init_optimizers=True,
                  hyperparameters={"learning_starts": 200, "batch_size": 32, "buffer_size": 2000,
                                   "policy_kwargs": {"net_arch": [32, 32]}}), with_optimizers, progress=False)

    def critic_moments(path):
        with zipfile.ZipFile(path) as z:
            state = torch.load(io.BytesIO(z.read("critic.optimizer.pth")), weights_only=True)["state"]
        return [t for s in state.values() for k, t in s.items() if k != "step"]

    loaded, source = critic_moments(with_optimizers / "final_model.zip"), critic_moments(her_run / "final_model.zip")
    assert loaded and len(loaded) == len(source) and all(torch.equal(a, b) for a, b in zip(loaded, source))
    assert not critic_moments(out / "final_model.zip")  # without init_optimizers: fresh Adam
    held = tmp_path / "critic_warmup"
    train(_config(total_steps=300, init_from=str(her_run / "final_model.zip"), critic_warmup_steps=10_000,
                  hyperparameters={"learning_starts": 200, "batch_size": 32, "buffer_size": 2000,
                                   "policy_kwargs": {"net_arch": [32, 32]}}), held, progress=False)
    after = zip_weights(held / "final_model.zip")
    actor = [k for k in before if k.startswith("actor.")]
    critic = [k for k in before if k.startswith("critic.")]
    assert actor and critic
    assert all(torch.equal(before[k], after[k]) for k in actor)  # gradient steps ran, the actor held
    assert not all(torch.equal(before[k], after[k]) for k in critic)
    with pytest.raises(ConfigError, match=r"^init_from: policy: no such model file"):
        train(_config(init_from=str(tmp_path / "missing.zip")), tmp_path / "x", progress=False)
    with pytest.raises(ConfigError, match=r"^init_from: .*does not fit this run's"):
        train(_config(init_from=str(her_run / "final_model.zip"),
                      hyperparameters={"learning_starts": 200, "policy_kwargs": {"net_arch": [16]}}),
              tmp_path / "y", progress=False)


@pytest.mark.slow
def test_a_model_trained_on_other_goals_is_refused_naming_both(her_run, tmp_path):
    import json
    import shutil

    from at_suite.agents.policies import PolicyLoadError, meta_path

    model = tmp_path / "m.zip"
    shutil.copy(her_run / "final_model.zip", model)
    meta = json.loads(meta_path(her_run / "final_model.zip").read_text())
    assert meta["goal_layout"][-1] == ["joint_speed", 1]
    meta["goal_layout"] = [["position", 3], ["rot6d", 6], ["fingers", 2]]
    meta_path(model).write_text(json.dumps(meta))
    env = make_gymnasium_env("WaypointReach", reward_config=REWARD, horizon=20)
    with pytest.raises(PolicyLoadError, match=r"trained on goals \[position:3, rot6d:6, fingers:2\], but at_suite's "
                                              r"goals are \[position:3, rot6d:6, fingers:2, joint_speed:1\]"):
        load_policy(model, env.observation_spec, env=env)
    env.close()


# -------------------------------------------------------------------------- workers that run another env

DOOR = {"env": "WaypointDoor", "env_kwargs": {"horizon": 60}}


def test_mix_envs_give_the_last_workers_their_env_and_the_configs_reward():
    c = load_config(_config(n_envs=3, mix_envs=[DOOR]))
    workers = c.worker_envs()
    assert [name for name, _ in workers] == ["WaypointReach", "WaypointReach", "WaypointDoor"]
    assert workers[2][1] == {"horizon": 60, "reward_config": c.reward.to_dict()}
    assert workers[0][1] == c.env_construction_kwargs()
    assert c.to_dict()["mix_envs"] == [DOOR]
    assert load_config(c.to_dict()) == c
    assert "mix_envs" not in load_config(_config()).to_dict()  # records of runs without it are unchanged
    with pytest.raises(ConfigError, match=r"^mix_envs: 1 entry takes 1 of the 1 workers \(n_envs\)"):
        c.replace(n_envs=1, mix_envs=[DOOR])
    assert TrainConfig(mix_envs=[DOOR]).mix_envs == (MixEnv("WaypointDoor", {"horizon": 60}),)  # mappings become MixEnv
    with pytest.raises(ConfigError, match=r"^mix_envs: 2 entries take 2 of the 2 workers"):
        TrainConfig(mix_envs=(MixEnv("WaypointDoor"), MixEnv("WaypointDoor")))


@pytest.mark.parametrize("mix, message", [
    ("WaypointDoor", r"^mix_envs: expected a list of \{env, env_kwargs\} mappings, got str"),
    ([DOOR, DOOR], r"^mix_envs: 2 entries take 2 of the 2 workers \(n_envs\); at least one must run env WaypointReach"),
    ([{"env_kwargs": {}}], r"^mix_envs\[0\].env: missing"),
    ([{"env": "Doorway"}], r"^mix_envs\[0\].env: unknown"),
    ([{"env": "WaypointDoor", "kwargs": {}}], r"^mix_envs\[0\].kwargs: unknown key"),
    ([{"env": "WaypointDoor", "env_kwargs": {"template": "door"}}], r"^mix_envs\[0\].env_kwargs.template: not allowed"),
    ([{"env": "WaypointDoor", "env_kwargs": {"horizon": 0}}], r"^mix_envs\[0\].env_kwargs.horizon"),
    ([{"env": "WaypointDoor", "env_kwargs": {"observation": "relative"}}],
     r"^mix_envs\[0\].env_kwargs.observation: with her, goals are read from the 'full' observation"),
    ([{"env": "Push"}], r"^mix_envs\[0\].env: Push does not take WaypointReach's reward"),
])
def test_mix_env_errors_name_the_entry_and_field(mix, message):
    with pytest.raises(ConfigError, match=message):
        load_config(_config(mix_envs=mix))


@pytest.mark.slow
def test_a_mixed_run_builds_each_worker_in_its_env_and_trains(tmp_path):
    from at_suite.agents.training import _make_vec_env, check_mix_observations

    config = load_config(_config(mix_envs=[DOOR]))
    venv = _make_vec_env(config, tmp_path, seed=EVAL_SEED_LIMIT, append=False)
    try:
        assert venv.get_attr("env_name") == ["WaypointReach", "WaypointDoor"]
    finally:
        venv.close()
    out = tmp_path / "run"
    train(config, out, progress=False)
    assert model_meta(out / "final_model.zip").learning == "rl"
    main = make_gymnasium_env("WaypointReach", **config.env_construction_kwargs())
    try:
        check_mix_observations(config, main)  # the door's full layout is WaypointReach's
        other = config.replace(her=False, reward={}, env_kwargs={"n_waypoints": 3, "horizon": 60, "observation": "relative"},
                               learning="rl")
        relative = make_gymnasium_env("WaypointReach", **other.env_construction_kwargs())
        try:
            with pytest.raises(ConfigError, match=r"^mix_envs\[0\].env: WaypointDoor's observation is not WaypointReach's"):
                check_mix_observations(other, relative)
        finally:
            relative.close()
    finally:
        main.close()
