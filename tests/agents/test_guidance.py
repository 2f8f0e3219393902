"""Guided exploration: the first steps act with the behaviour policy, then the learner's own policy."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3 import SAC, TD3
from stable_baselines3.common.vec_env import DummyVecEnv

from at_suite.agents.config import ConfigError, GuideConfig, load_config
from at_suite.agents.guidance import GuidedSAC, GuidedTD3

GUIDED = {SAC: GuidedSAC, TD3: GuidedTD3}


def _venv(n_envs: int = 1) -> DummyVecEnv:
    return DummyVecEnv([lambda: gym.make("Pendulum-v1") for _ in range(n_envs)])


def _model(algo=SAC, guide=None, *, steps, noise, seed, n_envs: int = 1, hyper=None, **options):
    """A guided ``algo`` on Pendulum acting with ``guide`` for ``steps``; ``options``: the rest of GuideConfig."""
    return GUIDED[algo]("MlpPolicy", _venv(n_envs), learning_starts=20, batch_size=16,
                        policy_kwargs={"net_arch": [16]}, seed=0, device="cpu", buffer_size=1000,
                        guide=GuideConfig(steps=steps, noise=noise, **options), behaviour_policy=guide,
                        guide_seed=seed, **(hyper or {}))


def _stored_actions(model) -> np.ndarray:
    rb = model.replay_buffer
    return rb.actions[: rb.pos].reshape(-1, model.action_space.shape[0])


@pytest.mark.slow
@pytest.mark.parametrize("algo", [SAC, TD3])
def test_first_steps_act_with_the_guide_then_the_policy(algo):
    seen = []

    def guide(obs):
        seen.append(obs.shape)
        return np.full((len(obs), 1), 0.5)  # Pendulum torque in [-2, 2]: 0.5 is 0.25 in [-1, 1]

    model = _model(algo, guide, steps=40, noise=0.0, seed=0, n_envs=2)
    model.learn(100)
    actions = _stored_actions(model)
    # the buffer holds the scaled action ([-1, 1]); 40 guided transitions = 20 steps of 2 envs
    np.testing.assert_allclose(actions[:40], 0.25, atol=1e-6)
    assert not np.allclose(actions[40:], 0.25)
    assert seen and all(shape == (2, 3) for shape in seen)


def test_guide_noise_is_seeded_and_actions_clipped():
    runs = []
    for _ in range(2):
        model = _model(SAC, lambda obs: np.full((len(obs), 1), 1.9), steps=30, noise=0.5, seed=3)
        model.learn(30)
        runs.append(_stored_actions(model)[:30].copy())
    np.testing.assert_array_equal(runs[0], runs[1])
    assert runs[0].max() == pytest.approx(1.0) and runs[0].std() > 0.01  # clipped at the bound, noisy below it


def test_guided_model_saves_as_a_plain_model_without_the_guide(tmp_path):
    model = _model(SAC, lambda obs: np.zeros((len(obs), 1)), steps=30, noise=0.1, seed=0)
    model.learn(40)
    model.save(tmp_path / "m.zip")
    loaded = SAC.load(tmp_path / "m.zip", device="cpu")
    assert loaded.num_timesteps == 40
    assert type(loaded) is SAC and not hasattr(loaded, "guide_rng")


def test_guide_config_parses_and_rejects_bad_values():
    assert load_config({}).guide == GuideConfig()
    cfg = load_config({"guide": {"steps": 500, "noise": 0.1}})
    assert cfg.guide == GuideConfig(steps=500, noise=0.1)
    assert cfg.to_dict()["guide"] == {"steps": 500, "noise": 0.1, "bc_learning_rate": 0.0, "advantage_beta": 0.0, "bc_alpha": 2.5, "actor_learning_rate": 0.0, "labels": "stored", "after": "rl"}
    assert load_config(cfg.to_dict()).guide == cfg.guide
    with pytest.raises(ConfigError, match=r"guide\.stpes: unknown key"):
        load_config({"guide": {"stpes": 10}})
    with pytest.raises(ConfigError, match=r"guide\.noise"):
        load_config({"guide": {"steps": 10, "noise": -1}})
    with pytest.raises(ConfigError, match=r"guide\.steps"):
        load_config({"guide": {"steps": -5}})
    with pytest.raises(ConfigError, match="guide.steps: guided exploration needs an off-policy algorithm"):
        load_config({"algorithm": "PPO", "guide": {"steps": 10}})


@pytest.mark.slow
@pytest.mark.parametrize("algo", [SAC, TD3])
def test_cloning_pulls_the_policy_onto_the_guided_actions(algo):
    errors = {}
    for bc in (0.0, 1e-2):
        model = _model(algo, lambda obs: np.full((len(obs), 1), 1.0), steps=300, noise=0.1, seed=0,
                       bc_learning_rate=bc)
        model.learn(300)
        obs = model.replay_buffer.observations[:200, 0]
        action, _ = model.predict(obs, deterministic=True)
        errors[bc] = float(np.abs(action - 1.0).mean())
    assert errors[1e-2] < 0.1 < errors[0.0]


@pytest.mark.slow
def test_with_cloning_the_actor_follows_the_critic_only_after_the_guide():
    model = _model(SAC, lambda obs: np.zeros((len(obs), 1)), steps=100, noise=0.1, seed=0, bc_learning_rate=1e-3,
                   hyper={"learning_rate": 1e-3})
    model.learn(60)
    assert model.actor.optimizer.param_groups[0]["lr"] == 0.0
    assert model.ent_coef_optimizer.param_groups[0]["lr"] == 0.0
    assert model.critic.optimizer.param_groups[0]["lr"] == 1e-3
    ent_coef = float(model.log_ent_coef.detach().exp())
    assert ent_coef == pytest.approx(1.0)  # the entropy tuner has not moved it
    model.learn(100, reset_num_timesteps=False)
    assert model.actor.optimizer.param_groups[0]["lr"] == 1e-3
    assert model.ent_coef_optimizer.param_groups[0]["lr"] == 0.0  # held at the value the actor cloned with
    assert float(model.log_ent_coef.detach().exp()) == pytest.approx(1.0)


def test_advantage_weights_favour_actions_the_critic_rates_higher():
    import torch as th

    model = _model(SAC, lambda obs: np.zeros((len(obs), 1)), steps=30, noise=0.1, seed=0, bc_learning_rate=1e-3,
                   advantage_beta=1.0)
    model.learn(40)
    model.critic.forward = lambda obs, act: (-(act - 0.5).abs(), -(act - 0.5).abs())  # best action: 0.5
    obs = th.zeros((3, 3))
    weights = model.guidance.advantage_weights(obs, th.tensor([[0.5], [0.0], [-0.9]])).numpy()
    assert weights[0] > weights[1] > weights[2] > 0 and weights.max() <= 20.0


def test_advantage_weighting_needs_cloning():
    with pytest.raises(ConfigError, match="advantage_beta.*bc_learning_rate"):
        load_config({"guide": {"steps": 10, "advantage_beta": 1.0}})


@pytest.mark.slow
def test_after_the_guide_the_actor_step_carries_the_td3bc_term_and_saves_plainly(tmp_path):
    model = _model(SAC, lambda obs: np.zeros((len(obs), 1)), steps=60, noise=0.1, seed=0, bc_learning_rate=1e-3)
    calls = []
    model.guidance.td3bc_gradient = lambda batch_size: calls.append(batch_size)
    model.learn(50)
    assert calls == []  # guided: cloning steps only
    model.learn(40, reset_num_timesteps=False)
    assert len(calls) == model.num_timesteps - 60 + 1 and set(calls) == {16}  # from the step the guide stops
    assert model.actor.optimizer.param_groups[0]["lr"] == model.critic.optimizer.param_groups[0]["lr"] > 0  # SAC loss ...
    assert model.ent_coef_optimizer.param_groups[0]["lr"] == 0.0  # ... at the entropy coefficient it cloned with
    model.save(tmp_path / "m.zip")
    assert type(SAC.load(tmp_path / "m.zip", device="cpu").actor.optimizer).__name__ == "Adam"
    before = len(calls)
    model.learn(10, reset_num_timesteps=False)
    assert len(calls) == before + 10  # saving leaves the term in place


def test_cloning_config_must_have_guided_rows_to_read():
    with pytest.raises(ConfigError, match=r"^guide\.bc_learning_rate: cloning needs guided transitions"):
        load_config({"guide": {"steps": 0, "bc_learning_rate": 1e-3}})
    with pytest.raises(ConfigError, match=r"^guide\.steps: cloning needs guided steps after learning starts"):
        load_config({"guide": {"steps": 1000, "bc_learning_rate": 1e-3}})  # learning_starts 3300
    with pytest.raises(ConfigError, match=r"^hyperparameters\.buffer_size: .* must hold guide\.steps \(50000\)"):
        load_config({"guide": {"steps": 50_000, "bc_learning_rate": 1e-3}, "hyperparameters": {"buffer_size": 10_000}})
    with pytest.raises(ConfigError, match="advantage_beta"):  # a GuideConfig given as such is checked too
        load_config({"guide": GuideConfig(steps=10, advantage_beta=1.0)})


def _resumed(path, steps: int = 100):
    """``GuidedSAC.load`` of ``path`` with a guide until ``steps``, as ``train`` resumes a run."""
    guide = GuideConfig(steps=steps, noise=0.0, bc_learning_rate=1e-3)
    return GuidedSAC.load(path, env=_venv(), device="cpu", guide=guide,
                          behaviour_policy=lambda obs: np.zeros((len(obs), 1)), guide_seed=0)


@pytest.mark.slow
def test_a_buffer_started_afresh_counts_guided_rows_from_its_own_origin(tmp_path):
    first = _model(SAC, lambda obs: np.zeros((len(obs), 1)), steps=100, noise=0.0, seed=0, bc_learning_rate=1e-3)
    first.learn(40)
    first.save(tmp_path / "m.zip")
    model = _resumed(tmp_path / "m.zip")  # resumed at step 40 without the replay buffer
    assert model.num_timesteps == 40 and model.guidance.buffer_origin == 40
    model.learn(100, reset_num_timesteps=False)
    assert model.guidance.clone_rows() == 60  # steps 40..99, not 100 rows


@pytest.mark.slow
def test_a_resumed_replay_buffer_counts_guided_rows_from_the_first_step(tmp_path):
    first = _model(SAC, lambda obs: np.zeros((len(obs), 1)), steps=100, noise=0.0, seed=0, bc_learning_rate=1e-3)
    first.learn(40)
    first.save(tmp_path / "m.zip")
    first.save_replay_buffer(tmp_path / "m.pkl")
    model = _resumed(tmp_path / "m.zip")
    model.load_replay_buffer(tmp_path / "m.pkl")
    assert model.guidance.buffer_origin == 0
    model.learn(100, reset_num_timesteps=False)
    assert model.guidance.clone_rows() == 100


@pytest.mark.slow
def test_the_actor_optimizer_carrying_the_td3bc_term_is_a_plain_adam_that_copies():
    import copy

    import torch as th

    model = _model(SAC, lambda obs: np.zeros((len(obs), 1)), steps=30, noise=0.1, seed=0, bc_learning_rate=1e-3)
    model.learn(50)  # past the guide: the actor's step carries the TD3+BC term
    opt = model.actor.optimizer
    assert type(opt) is th.optim.Adam
    assert copy.deepcopy(opt).param_groups[0]["lr"] == opt.param_groups[0]["lr"]


@pytest.mark.slow
def test_guide_labels_relabel_every_stored_observation_with_the_guides_action():
    # a state-dependent guide (Pendulum obs: cos, sin, velocity): torque = 2 * cos(theta), in [-2, 2]
    model = _model(SAC, lambda obs: 2.0 * np.asarray(obs)[:, :1], steps=30, noise=0.5, seed=0,
                   bc_learning_rate=1e-3, labels="guide")
    model.learn(80)
    assert model.guidance.clone_rows() == 80  # the learner's own rows too, not just the 30 guided ones
    obs, target = model.guidance.batch(80, 64)
    np.testing.assert_allclose(target.numpy(), obs.numpy()[:, :1], atol=1e-6)  # scaled: 2 cos / 2, noise-free


@pytest.mark.slow
def test_after_clone_keeps_the_actor_cloning_once_the_learner_acts():
    model = _model(SAC, lambda obs: np.zeros((len(obs), 1)), steps=30, noise=0.1, seed=0, bc_learning_rate=1e-3,
                   labels="guide", after="clone")
    clones = []
    clone_step = model.guidance.clone_step
    model.guidance.clone_step = lambda batch_size: (clones.append(model.num_timesteps), clone_step(batch_size))
    model.learn(80)
    assert max(clones) == 80 and model.actor.optimizer.param_groups[0]["lr"] == 0.0  # DAgger: clone only
    assert not np.allclose(_stored_actions(model)[30:], _stored_actions(model)[30])  # the learner acted


def test_cloning_options_are_checked():
    with pytest.raises(ConfigError, match=r"^guide\.labels: expected one of 'stored', 'guide', got 'servo'"):
        load_config({"guide": {"steps": 5000, "bc_learning_rate": 1e-3, "labels": "servo"}})
    with pytest.raises(ConfigError, match=r"^guide\.after: 'clone' is a cloning option"):
        load_config({"guide": {"steps": 5000, "after": "clone"}})
    with pytest.raises(ConfigError, match=r"^guide\.actor_learning_rate: 1e-05 is a cloning option"):
        load_config({"guide": {"steps": 5000, "actor_learning_rate": 1e-5}})
    cfg = load_config({"guide": {"steps": 5000, "bc_learning_rate": 1e-3, "labels": "guide", "after": "clone"}})
    assert (cfg.guide.labels, cfg.guide.after) == ("guide", "clone")


@pytest.mark.slow
def test_actor_learning_rate_applies_once_the_learner_acts():
    model = _model(SAC, lambda obs: np.zeros((len(obs), 1)), steps=40, noise=0.1, seed=0, bc_learning_rate=1e-3,
                   actor_learning_rate=1e-5, hyper={"learning_rate": 1e-3})
    model.learn(35)
    assert model.actor.optimizer.param_groups[0]["lr"] == 0.0  # cloning only
    model.learn(20, reset_num_timesteps=False)
    assert model.actor.optimizer.param_groups[0]["lr"] == 1e-5 and model.critic.optimizer.param_groups[0]["lr"] == 1e-3


def test_q_filter_mask_keeps_the_samples_where_the_guide_is_valued_higher():
    import torch as th

    from at_suite.agents.guidance import q_filter_mask

    mask = q_filter_mask(th.tensor([1.0, 0.0, 2.0, -1.0]), th.tensor([0.5, 0.0, 3.0, -2.0]))
    assert mask.tolist() == [1.0, 0.0, 0.0, 1.0]  # a tie counts as the actor's


def test_q_filter_is_a_td3bc_option_recorded_only_when_on():
    cloning = {"steps": 5000, "bc_learning_rate": 1e-3}
    assert "q_filter" not in load_config({"guide": cloning}).to_dict()["guide"]
    cfg = load_config({"guide": {**cloning, "q_filter": True}})
    assert cfg.guide.q_filter is True and cfg.to_dict()["guide"]["q_filter"] is True
    assert load_config(cfg.to_dict()).guide == cfg.guide
    with pytest.raises(ConfigError, match=r"^guide\.q_filter: expected true or false, got 'yes'"):
        load_config({"guide": {**cloning, "q_filter": "yes"}})
    with pytest.raises(ConfigError, match=r"^guide\.q_filter: True is a cloning option"):
        load_config({"guide": {"steps": 5000, "q_filter": True}})
    for other in ({"after": "clone"}, {"advantage_beta": 1.0}):
        with pytest.raises(ConfigError, match=r"^guide\.q_filter: it filters the TD3\+BC term"):
            load_config({"guide": {**cloning, **other, "q_filter": True}})


@pytest.mark.parametrize("guide_action, pulled", [(2.0, True), (-2.0, False)])  # Pendulum's action bounds
def test_the_q_filtered_td3bc_term_pulls_only_where_the_critic_prefers_the_guide(guide_action, pulled):
    import torch as th

    model = _model(SAC, lambda obs: np.zeros((len(obs), 1)), steps=30, noise=0.1, seed=0, bc_learning_rate=1e-3,
                   labels="guide", q_filter=True)
    model.learn(40)
    model.critic.forward = lambda obs, act: (act.sum(dim=1, keepdim=True) + 10.0,) * 2  # larger actions are better
    model.guidance.behaviour_policy = lambda obs: np.full((len(obs), 1), guide_action)  # scaled: +-1, past any tanh
    for store in (model.logger.name_to_value, model.logger.name_to_count):  # the means of the run's own calls
        store.pop("train/q_filter_kept", None)
    model.actor.optimizer.zero_grad()
    model.guidance.td3bc_gradient(16)
    grad = sum(float(p.grad.abs().sum()) for p in model.actor.parameters() if p.grad is not None)
    assert (grad > 0) is pulled
    kept = model.logger.name_to_value["train/q_filter_kept"]
    assert kept == (1.0 if pulled else 0.0)
