"""Warm starts without a simulator (gymnasium's Pendulum): the optimiser states and entropy
coefficient loaded from a zip, the critic-only first gradient steps, and their config checks."""

from __future__ import annotations

import json
import zipfile
from pathlib import Path

import gymnasium
import pytest
import torch

from at_suite.agents.config import ConfigError, load_config
from at_suite.agents.guidance import GuidedSAC, GuidedTD3
from at_suite.agents.warm_start import init_optimizers



def _small(**kwargs):
    """Small learner arguments (a fresh dict each time: sb3 adds to ``policy_kwargs`` in place)."""
    return {"learning_starts": 50, "batch_size": 16, "buffer_size": 1000, "policy_kwargs": {"net_arch": [16]}, **kwargs}


def _sac(**kwargs):
    return GuidedSAC("MlpPolicy", gymnasium.make("Pendulum-v1"), seed=0, device="cpu", verbose=0, **_small(**kwargs))


def _adam_moments(optimizer) -> list[torch.Tensor]:
    return [t.clone() for s in optimizer.state_dict()["state"].values() for k, t in s.items() if k != "step"]


@pytest.fixture(scope="module")
def trained_zip(tmp_path_factory) -> Path:
    model = _sac(learning_rate=3e-3)
    model.learn(120)
    path = tmp_path_factory.mktemp("warm") / "trained.zip"
    model.save(path)
    return path


def test_init_optimizers_loads_adam_moments_and_the_entropy_coefficient(trained_zip):
    source = GuidedSAC.load(trained_zip, device="cpu")
    model = _sac(learning_rate=1e-4)
    model.policy.load_state_dict(source.policy.state_dict())
    assert not _adam_moments(model.critic.optimizer)  # fresh: no moments yet
    init_optimizers(model, trained_zip)
    for name in ("actor", "critic"):
        loaded = _adam_moments(getattr(model, name).optimizer)
        saved = _adam_moments(getattr(source, name).optimizer)
        assert loaded and len(loaded) == len(saved) and all(torch.equal(a, b) for a, b in zip(loaded, saved))
    assert torch.equal(model.log_ent_coef, source.log_ent_coef) and float(source.log_ent_coef.detach()) != 0.0
    # the optimiser still steps the model's own log_ent_coef, and sb3 sets the run's learning rate per update
    assert model.ent_coef_optimizer.param_groups[0]["params"][0] is model.log_ent_coef
    model.learn(60)  # past learning_starts: gradient steps ran
    assert model.actor.optimizer.param_groups[0]["lr"] == pytest.approx(1e-4)


def test_init_optimizers_names_what_the_zip_lacks(trained_zip, tmp_path):
    stripped = tmp_path / "stripped.zip"
    with zipfile.ZipFile(trained_zip) as src, zipfile.ZipFile(stripped, "w") as dst:
        for name in src.namelist():
            if name != "critic.optimizer.pth":
                dst.writestr(name, src.read(name))
    with pytest.raises(ConfigError, match=r"^init_optimizers: .*no critic\.optimizer\.pth in the zip"):
        init_optimizers(_sac(), stripped)
    with pytest.raises(ConfigError, match=r"^init_optimizers: .*not a readable model zip"):
        init_optimizers(_sac(), tmp_path / "missing.zip")


def test_a_fixed_entropy_coefficient_stays_the_runs(trained_zip, tmp_path):
    fixed = _sac(ent_coef=0.05)
    init_optimizers(fixed, trained_zip)  # the auto zip's log_ent_coef is not this run's setting
    assert float(fixed.ent_coef_tensor) == pytest.approx(0.05)
    fixed_zip = tmp_path / "fixed.zip"
    saver = _sac(ent_coef=0.5)
    saver.save(fixed_zip)
    init_optimizers(fixed, fixed_zip)  # fixed into fixed: the run's 0.05, not the zip's 0.5
    assert float(fixed.ent_coef_tensor) == pytest.approx(0.05)
    with pytest.raises(ConfigError, match=r"^init_optimizers: .*no ent_coef_optimizer\.pth .*set differently"):
        init_optimizers(_sac(), fixed_zip)  # an auto run from a fixed zip


def test_critic_warmup_holds_the_actor_and_entropy_coefficient_then_releases_them():
    model = _sac(critic_warmup_steps=30, gradient_steps=10, learning_starts=20)
    model.learn(22)  # collect past learning_starts: a few gradient calls of 10 steps
    actor = [p.clone() for p in model.actor.parameters()]
    critic = [p.clone() for p in model.critic.parameters()]
    alpha = model.log_ent_coef.detach().clone()
    model._n_updates = 0
    model.train(gradient_steps=10, batch_size=16)  # steps 0-9: critic only
    model.train(gradient_steps=10, batch_size=16)  # steps 10-19
    model.train(gradient_steps=10, batch_size=16)  # steps 20-29
    assert all(torch.equal(a, b) for a, b in zip(actor, model.actor.parameters()))
    assert torch.equal(alpha, model.log_ent_coef.detach())
    assert not all(torch.equal(a, b) for a, b in zip(critic, model.critic.parameters()))
    assert not model.warming_critic
    model.train(gradient_steps=10, batch_size=16)  # step 30 on: the actor learns
    assert not all(torch.equal(a, b) for a, b in zip(actor, model.actor.parameters()))
    assert not torch.equal(alpha, model.log_ent_coef.detach())


def test_a_call_across_the_boundary_is_split_there():
    model = _sac(critic_warmup_steps=5, learning_starts=20)
    model.learn(22)
    model._n_updates = 0
    model.train(gradient_steps=4, batch_size=16)  # steps 0-3: held
    actor = [p.clone() for p in model.actor.parameters()]
    model.train(gradient_steps=4, batch_size=16)  # step 4 held, steps 5-7 move the actor
    assert model._n_updates == 8
    assert not all(torch.equal(a, b) for a, b in zip(actor, model.actor.parameters()))
    held = _sac(critic_warmup_steps=8, learning_starts=20)
    held.learn(22)
    held._n_updates = 0
    before = [p.clone() for p in held.actor.parameters()]
    held.train(gradient_steps=8, batch_size=16)  # exactly the warm-up: every step held
    assert all(torch.equal(a, b) for a, b in zip(before, held.actor.parameters()))


def test_critic_warmup_steps_is_not_saved_and_loads_as_an_argument(tmp_path):
    model = _sac(critic_warmup_steps=7)
    model.save(tmp_path / "m.zip")
    with zipfile.ZipFile(tmp_path / "m.zip") as z:
        assert "critic_warmup_steps" not in json.loads(z.read("data"))
    assert GuidedSAC.load(tmp_path / "m.zip", device="cpu").critic_warmup_steps == 0
    assert GuidedSAC.load(tmp_path / "m.zip", device="cpu", critic_warmup_steps=7).critic_warmup_steps == 7


def test_critic_warmup_holds_td3s_actor():
    model = GuidedTD3("MlpPolicy", gymnasium.make("Pendulum-v1"), seed=0, device="cpu", verbose=0,
                      critic_warmup_steps=100, **_small(learning_starts=20))
    model.learn(40)
    actor = [p.clone() for p in model.actor.parameters()]
    critic = [p.clone() for p in model.critic.parameters()]
    model._n_updates = 0
    model.train(gradient_steps=20, batch_size=16)
    assert all(torch.equal(a, b) for a, b in zip(actor, model.actor.parameters()))
    assert not all(torch.equal(a, b) for a, b in zip(critic, model.critic.parameters()))
    model._n_updates = 100
    model.train(gradient_steps=20, batch_size=16)  # released (TD3 steps its actor every policy_delay)
    assert not all(torch.equal(a, b) for a, b in zip(actor, model.actor.parameters()))
    with pytest.raises(ValueError, match="critic_warmup_steps"):
        _sac(critic_warmup_steps=-1)


def test_warm_start_config_fields():
    base = {"env": "WaypointReach", "total_steps": 100}
    c = load_config({**base, "init_from": "runs/x", "init_optimizers": True, "critic_warmup_steps": 500})
    assert c.init_optimizers and c.critic_warmup_steps == 500
    assert c.to_dict()["init_optimizers"] is True and c.to_dict()["critic_warmup_steps"] == 500
    plain = load_config(base).to_dict()
    assert "init_optimizers" not in plain and "critic_warmup_steps" not in plain  # defaults left out
    with pytest.raises(ConfigError, match=r"^init_optimizers: needs init_from"):
        load_config({**base, "init_optimizers": True})
    with pytest.raises(ConfigError, match=r"^init_optimizers: expected true or false"):
        load_config({**base, "init_from": "runs/x", "init_optimizers": "yes"})
    with pytest.raises(ConfigError, match=r"^critic_warmup_steps: only for the off-policy"):
        load_config({**base, "algorithm": "PPO", "critic_warmup_steps": 10})
    with pytest.raises(ConfigError, match=r"^critic_warmup_steps"):
        load_config({**base, "critic_warmup_steps": -3})
    with pytest.raises(ConfigError, match=r"^critic_warmup_steps: not with a guide"):
        load_config({**base, "learning": "clone", "critic_warmup_steps": 10,
                     "guide": {"steps": 5000, "bc_learning_rate": 1e-3}})


def test_init_from_a_push_model_is_refused_naming_init_from():
    from at_suite.agents.warm_start import init_weights

    # the waypoint envs' "agent" is the servo with learned pushes: it holds no network to start from
    with pytest.raises(ConfigError, match=r"^init_from: policy: 'agent' is .*push_model\.json, a push model"):
        init_weights(_sac(), "agent", "WaypointReach")
