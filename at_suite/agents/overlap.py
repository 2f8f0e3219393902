"""Gradient steps overlapped with environment steps, for off-policy stable-baselines3 algorithms.

stable-baselines3 alternates: choose actions, step the envs, store the transitions, then run the
gradient steps. With subprocess envs the learner sits idle while the workers step, and the workers
sit idle while it learns. With ``overlap=True`` the gradient steps that sb3 would run after a
rollout's last env step run *while* the workers compute that step (between ``step_async`` and
``step_wait``):

* the actions of every step are still chosen by the policy after all earlier updates (no lag);
* the only difference is that those gradient steps sample the replay buffer before the last
  ``n_envs`` transitions are stored (1 in ``buffer size / n_envs`` of the samples would have been one).

The number of gradient steps, their order relative to action selection and every hyperparameter
stay the same. Rollouts counted in episodes, or envs stepped in-process, run in sb3's order.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from stable_baselines3 import SAC, TD3
from stable_baselines3.common.vec_env import SubprocVecEnv, VecEnv, VecEnvWrapper

__all__ = ["OverlapVecEnv", "OverlapMixin", "OverlappedSAC", "OverlappedTD3"]


class OverlapVecEnv(VecEnvWrapper):
    """Runs the attached model's pending gradient steps between ``step_async`` and ``step_wait``.

    An :class:`OverlapMixin` model built with ``overlap=True`` wraps its subprocess env in one itself
    (or attaches itself to one it is given).
    """

    def __init__(self, venv: VecEnv) -> None:
        super().__init__(venv)
        self.model: Any = None

    def attach(self, model: Any) -> None:
        """Run ``model``'s gradient steps ahead (an :class:`OverlapMixin` algorithm)."""
        if not isinstance(model, OverlapMixin):
            raise TypeError(f"attach: {type(model).__name__} is not an overlapped algorithm (see OverlapMixin)")
        self.model = model

    def step_async(self, actions: np.ndarray) -> None:
        self.venv.step_async(actions)
        if self.model is not None:
            self.model._train_ahead()

    def step_wait(self):
        return self.venv.step_wait()

    def reset(self):
        return self.venv.reset()


class OverlapMixin:
    """Mixin for an off-policy sb3 algorithm (listed first among the bases): with ``overlap=True`` its
    gradient steps run during the rollout's last env step.

    Its :meth:`train` is the whole of the class's ``train`` below it in the method order (e.g. with
    the cloning steps of :class:`~at_suite.agents.guidance.GuidedMixin`), run ahead.

    :param overlap: run the gradient steps while the env workers step. Only a ``SubprocVecEnv`` (or
        an :class:`OverlapVecEnv` given as the env) overlaps: the model wraps it in an
        :class:`OverlapVecEnv` attached to itself; in-process envs run in sb3's order. Not saved:
        pass it again to ``load`` (``cls.load(path, env=..., overlap=True)``).
    """

    def __init__(self, *args: Any, overlap: bool = False, **kwargs: Any) -> None:
        self.overlap = bool(overlap)
        self._ahead_done = 0
        self._rollout_steps = 0
        super().__init__(*args, **kwargs)

    def _setup_model(self) -> None:
        super()._setup_model()
        self._attach_to_env()

    def set_env(self, env: Any, force_reset: bool = True) -> None:
        super().set_env(env, force_reset)
        self._attach_to_env()

    def _attach_to_env(self) -> None:
        env = getattr(self, "env", None)
        if not self.overlap or env is None:
            return
        if not isinstance(env, OverlapVecEnv):
            if not isinstance(env, SubprocVecEnv):
                return  # in-process envs: nothing to overlap with
            env = self.env = OverlapVecEnv(env)
        env.attach(self)

    def _can_overlap(self) -> bool:
        from stable_baselines3.common.type_aliases import TrainFrequencyUnit

        env = getattr(self, "env", None)
        return (self.overlap and isinstance(env, OverlapVecEnv) and env.model is self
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

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "overlap", "_ahead_done", "_rollout_steps"]


class OverlappedSAC(OverlapMixin, SAC):
    """SAC with ``overlap`` (:class:`OverlapMixin`); its zips are plain SAC zips."""


class OverlappedTD3(OverlapMixin, TD3):
    """TD3 with ``overlap`` (:class:`OverlapMixin`); its zips are plain TD3 zips."""
