"""Guided exploration: an off-policy learner's first steps act with the servo, plus noise.

An off-policy algorithm (SAC, TD3) learns from whatever fills its replay buffer. By default the first
``learning_starts`` steps act uniformly at random: on a 7-D pose-reaching task, random actions almost
never hold the end effector within 2 cm and 5 deg of a goal, so the critic sees little of the reward's
sharp peak and the actor is slow to find it. Here the first ``steps`` transitions are chosen by a
*behaviour policy* (the scripted :class:`~at_suite.agents.servo.ServoPolicy`, which reads the same
observation) with Gaussian noise of standard deviation ``noise`` in action units, clipped to [-1, 1].
They are ordinary transitions with the env's own rewards: learning is unchanged (gradient steps
still start at ``learning_starts``), and after ``steps`` the learner's own policy acts. The saved
model is a plain ``cls`` zip; the behaviour policy is not saved with it.
"""

from __future__ import annotations

from typing import Any, Callable

import numpy as np

__all__ = ["guided", "attach_guide"]

BehaviourPolicy = Callable[[np.ndarray], np.ndarray]
"""A batch of observations -> a batch of actions in the action space's units."""


class _GuidedMixin:
    """Off-policy algorithm whose first ``guide_steps`` transitions act with a behaviour policy."""

    guide: BehaviourPolicy | None = None
    guide_steps: int = 0
    guide_noise: float = 0.0
    guide_rng: np.random.Generator | None = None

    def _sample_action(self, learning_starts: int, action_noise: Any = None, n_envs: int = 1):
        if self.guide is None or self.num_timesteps >= self.guide_steps:
            return super()._sample_action(learning_starts, action_noise, n_envs)
        action = np.asarray(self.guide(self._last_obs), dtype=np.float32).reshape(n_envs, -1)
        if self.guide_noise > 0:
            action = action + self.guide_rng.normal(0.0, self.guide_noise, size=action.shape)
        low, high = self.action_space.low, self.action_space.high
        action = np.clip(action, low, high).astype(self.action_space.dtype)
        return action, self.policy.scale_action(action)

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "guide", "guide_steps", "guide_noise", "guide_rng"]


def attach_guide(model: Any, guide: BehaviourPolicy, steps: int, noise: float, seed: int | None) -> None:
    """Make ``model`` (an instance of a :func:`guided` class) act with ``guide`` until ``steps``."""
    model.guide = guide
    model.guide_steps = int(steps)
    model.guide_noise = float(noise)
    model.guide_rng = np.random.default_rng(seed)


_CLASSES: dict[type, type] = {}


def guided(cls: type) -> type:
    """The off-policy algorithm class ``cls`` with guided first steps (:func:`attach_guide`).

    Its saved zips are plain zips of ``cls``'s base algorithm: ``SAC.load`` reads them.
    """
    if cls not in _CLASSES:
        name = f"Guided{cls.__name__}"
        _CLASSES[cls] = type(name, (_GuidedMixin, cls), {"__module__": __name__, "__qualname__": name})
    return _CLASSES[cls]
