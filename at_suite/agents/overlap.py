"""Gradient steps overlapped with environment steps, for off-policy stable-baselines3 algorithms.

stable-baselines3 alternates: choose actions, step the envs, store the transitions, then run the
gradient steps. With subprocess envs the learner sits idle while the workers step, and the workers
sit idle while it learns. Here the gradient steps that sb3 would run after a rollout's last env step
run *while* the workers compute that step (between ``step_async`` and ``step_wait``):

* the actions of every step are still chosen by the policy after all earlier updates (no lag);
* the only difference is that those gradient steps sample the replay buffer before the last
  ``n_envs`` transitions are stored (1 in ``buffer size / n_envs`` of the samples would have been one).

The number of gradient steps, their order relative to action selection and every hyperparameter
stay the same. Rollouts counted in episodes, or envs stepped in-process, fall back to sb3's order.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from stable_baselines3.common.vec_env import SubprocVecEnv, VecEnv, VecEnvWrapper

__all__ = ["OverlapVecEnv", "overlapped", "wrap_for_overlap"]


class OverlapVecEnv(VecEnvWrapper):
    """Runs the attached model's pending gradient steps between ``step_async`` and ``step_wait``."""

    def __init__(self, venv: VecEnv) -> None:
        super().__init__(venv)
        self.model: Any = None

    def attach(self, model: Any) -> None:
        """Run ``model``'s gradient steps ahead (an instance of an :func:`overlapped` class)."""
        if not isinstance(model, _OverlapMixin):
            raise TypeError(f"attach: {type(model).__name__} is not an overlapped algorithm (see overlapped())")
        self.model = model

    def step_async(self, actions: np.ndarray) -> None:
        self.venv.step_async(actions)
        if self.model is not None:
            self.model._train_ahead()

    def step_wait(self):
        return self.venv.step_wait()

    def reset(self):
        return self.venv.reset()


class _OverlapMixin:
    """Off-policy algorithm whose gradient steps run ahead, during the rollout's last env step."""

    _ahead_done = 0
    _rollout_steps = 0

    def _can_overlap(self) -> bool:
        from stable_baselines3.common.type_aliases import TrainFrequencyUnit

        env = getattr(self, "env", None)
        return (isinstance(env, OverlapVecEnv) and env.model is self
                and self.train_freq.unit == TrainFrequencyUnit.STEP)

    def collect_rollouts(self, *args: Any, **kwargs: Any):
        self._rollout_steps = 0
        return super().collect_rollouts(*args, **kwargs)

    def _train_ahead(self) -> None:
        """Called by :class:`OverlapVecEnv` once the workers have the actions."""
        self._rollout_steps += 1
        if not self._can_overlap() or self._rollout_steps != self.train_freq.frequency:
            return
        n_envs = self.env.num_envs
        # sb3 trains after the rollout if num_timesteps (counted after this step) exceeds learning_starts
        if self.num_timesteps + n_envs <= self.learning_starts or self.replay_buffer.size() == 0:
            return
        steps = self.gradient_steps if self.gradient_steps >= 0 else self.train_freq.frequency * n_envs
        if steps > 0:
            super().train(batch_size=self.batch_size, gradient_steps=steps)
        self._ahead_done = steps

    def train(self, gradient_steps: int, batch_size: int = 100) -> None:
        if self._ahead_done:
            self._ahead_done = 0  # already run during the last env step
            return
        super().train(gradient_steps=gradient_steps, batch_size=batch_size)


_CLASSES: dict[type, type] = {}


def overlapped(cls: type) -> type:
    """The off-policy algorithm class ``cls`` (e.g. SAC) with overlapped gradient steps.

    Its saved zips are plain ``cls`` zips: ``cls.load`` reads them.
    """
    if cls not in _CLASSES:
        name = f"Overlapped{cls.__name__}"
        _CLASSES[cls] = type(name, (_OverlapMixin, cls), {"__module__": __name__, "__qualname__": name})
    return _CLASSES[cls]


def wrap_for_overlap(venv: VecEnv) -> VecEnv:
    """``venv`` wrapped for overlap when its envs run in subprocesses, else ``venv`` unchanged."""
    return OverlapVecEnv(venv) if isinstance(venv, SubprocVecEnv) else venv
