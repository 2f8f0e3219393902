"""Overlapped gradient steps: same number of updates as sb3's order, run while the workers step."""

from __future__ import annotations

import gymnasium as gym
import pytest
from stable_baselines3 import SAC, TD3
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

from at_suite.agents.config import ConfigError, load_config
from at_suite.agents.overlap import OverlappedSAC, OverlappedTD3, OverlapVecEnv

OVERLAPPED = {SAC: OverlappedSAC, TD3: OverlappedTD3}


class _Spy(OverlapVecEnv):
    """Counts the gradient steps run inside ``step_async`` (while the workers compute)."""

    during_step = 0

    def step_async(self, actions):
        before = self.model._n_updates
        super().step_async(actions)
        self.during_step += self.model._n_updates - before


def _pendulums(n: int = 2) -> SubprocVecEnv:
    return SubprocVecEnv([lambda: gym.make("Pendulum-v1") for _ in range(n)])


def _learn(cls, venv, steps: int = 240, **hyper):
    model = cls("MlpPolicy", venv, learning_starts=40, batch_size=16, policy_kwargs={"net_arch": [16]},
                seed=0, device="cpu", **hyper)
    model.learn(steps)
    venv.close()
    return model


@pytest.mark.slow
@pytest.mark.parametrize("algo,train_freq,gradient_steps", [(SAC, 1, 1), (SAC, 2, 3), (SAC, 1, -1), (TD3, 1, 1)])
def test_same_number_of_updates_all_run_during_env_steps(algo, train_freq, gradient_steps):
    hyper = {"train_freq": train_freq, "gradient_steps": gradient_steps}
    plain = _learn(algo, _pendulums(), **hyper)
    spy = _Spy(_pendulums())
    fast = _learn(OVERLAPPED[algo], spy, overlap=True, **hyper)
    assert fast.get_env() is spy and spy.model is fast
    assert plain._n_updates > 0
    assert fast._n_updates == plain._n_updates
    assert spy.during_step == fast._n_updates
    assert fast.num_timesteps == plain.num_timesteps


@pytest.mark.slow
def test_episode_rollouts_fall_back_to_sb3_order():
    spy = _Spy(_pendulums(1))  # sb3 allows episode rollouts with one env only
    model = _learn(OverlappedSAC, spy, steps=500, overlap=True, train_freq=(1, "episode"), gradient_steps=2)
    assert model._n_updates > 0 and spy.during_step == 0


def test_in_process_envs_are_not_wrapped():
    venv = DummyVecEnv([lambda: gym.make("Pendulum-v1")])
    assert OverlappedSAC("MlpPolicy", venv, overlap=True, device="cpu").get_env() is venv


@pytest.mark.slow
def test_subprocess_envs_are_wrapped_only_with_overlap():
    venv = _pendulums()
    try:
        model = OverlappedSAC("MlpPolicy", venv, overlap=True, device="cpu")
        assert isinstance(model.get_env(), OverlapVecEnv) and model.get_env().venv is venv
        assert model.get_env().model is model
        assert OverlappedSAC("MlpPolicy", venv, device="cpu").get_env() is venv
    finally:
        venv.close()


@pytest.mark.slow
def test_overlapped_model_saves_as_a_plain_model_and_loads_overlapped(tmp_path):
    model = _learn(OverlappedSAC, _pendulums(), steps=100, overlap=True)
    model.save(tmp_path / "m.zip")
    plain = SAC.load(tmp_path / "m.zip", device="cpu")
    assert type(plain) is SAC and plain.num_timesteps == 100 and not hasattr(plain, "overlap")
    venv = _pendulums()
    try:
        resumed = OverlappedSAC.load(tmp_path / "m.zip", env=venv, device="cpu", overlap=True)
        assert resumed.overlap and isinstance(resumed.get_env(), OverlapVecEnv)
        assert resumed.get_env().model is resumed
    finally:
        venv.close()


def test_overlap_flag_parses():
    assert load_config({}).overlap is True
    assert load_config({"overlap": False}).overlap is False
    with pytest.raises(ConfigError, match="overlap"):
        load_config({"overlap": "yes"})


def test_attach_needs_an_overlapped_model():
    venv = OverlapVecEnv(DummyVecEnv([lambda: gym.make("Pendulum-v1")]))
    with pytest.raises(TypeError, match="not an overlapped algorithm"):
        venv.attach(SAC("MlpPolicy", venv, device="cpu"))
