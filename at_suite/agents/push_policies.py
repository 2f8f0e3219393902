"""Baseline policies of the Push task: the scripted optimal policy and a seeded random policy.

Both read the Push observation ``[disc_x, disc_y, goal_x, goal_y]`` (robot base frame, metres),
one of shape (4,) or a batch of shape (n, 4), and answer like a stable-baselines3 model:
``predict(obs, deterministic=True) -> (action, None)`` with ``action`` a float32 ``(angle, length)``
in [0, 1]² of shape (2,) or (n, 2), or with ``action_repr="vector"`` the push vector in [-1, 1]² (the
env's ``action_repr``). They are pure numpy (:mod:`at_suite.tasks.push`).
"""

from __future__ import annotations

import numbers
from typing import Any

import numpy as np

from ..tasks.push import ACTION_REPRS, PushConfigError, PushGeometry, action_to_vector, optimal_action

__all__ = ["OBS_SIZE", "RandomPushPolicy", "ScriptedPushPolicy"]

OBS_SIZE = 4
"""Length of a Push observation: ``[disc_x, disc_y, goal_x, goal_y]``."""


def _observation(obs: Any) -> np.ndarray:
    try:
        a = np.asarray(obs, dtype=float)
    except (TypeError, ValueError):
        raise PushConfigError(f"observation must be [disc_x, disc_y, goal_x, goal_y], got {obs!r}") from None
    if a.ndim not in (1, 2) or a.shape[-1] != OBS_SIZE:
        raise PushConfigError(f"observation must have shape (4,) or (n, 4), got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise PushConfigError(f"observation must be finite, got {obs!r}")
    return a


def _action_repr(value: Any) -> str:
    if value not in ACTION_REPRS:
        raise PushConfigError(f"action_repr must be one of {', '.join(map(repr, ACTION_REPRS))}, got {value!r}")
    return value


class ScriptedPushPolicy:
    """The optimal push under perfect observation: straight at the goal, as far as it is.

    The action is :func:`~at_suite.tasks.push.optimal_action` of the observed disc and goal: angle
    ``atan2(goal - disc)`` in [0, 2π) over 2π, length ``|goal - disc| / max_push_distance`` clipped to
    1. It is deterministic; ``deterministic`` is accepted for the sb3 interface and ignored. Noisy
    observations give correspondingly noisy pushes. ``action_repr="vector"`` answers the same push as a
    push vector (:func:`~at_suite.tasks.push.action_to_vector`).
    """

    def __init__(self, geometry: PushGeometry | None = None, action_repr: str = "angle") -> None:
        self.action_repr = _action_repr(action_repr)
        if geometry is None:
            geometry = PushGeometry()
        if not isinstance(geometry, PushGeometry):
            raise PushConfigError(f"geometry must be a PushGeometry, got {type(geometry).__name__}")
        self.geometry = geometry

    def predict(self, observation: Any, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, None]:
        """``(action, None)``: the float32 optimal action(s) for ``observation`` ((4,) or (n, 4))."""
        obs = _observation(observation)
        action = np.clip(optimal_action(obs[..., 0:2], obs[..., 2:4], self.geometry), 0.0, 1.0)
        if self.action_repr == "vector":
            action = np.clip(action_to_vector(action), -1.0, 1.0)
        return action.astype(np.float32), None


class RandomPushPolicy:
    """Uniform random actions in [0, 1]² (``action_repr="vector"``: in [-1, 1]²), from its own generator
    seeded by ``seed``.

    The same seed gives the same sequence of actions (the observation only decides the batch
    shape); ``seed=None`` draws fresh entropy. ``deterministic`` is accepted for the sb3 interface and
    ignored: the policy is random either way. :meth:`reset` restarts the sequence.
    """

    def __init__(self, seed: int | None = None, action_repr: str = "angle") -> None:
        self.action_repr = _action_repr(action_repr)
        if seed is not None and (isinstance(seed, (bool, np.bool_)) or not isinstance(seed, numbers.Integral)
                                 or seed < 0):
            raise PushConfigError(f"seed must be a non-negative integer or None, got {seed!r}")
        self.seed = None if seed is None else int(seed)
        self.rng = np.random.default_rng(self.seed)

    def reset(self) -> None:
        """Restart the action sequence from ``seed`` (fresh entropy when it is None)."""
        self.rng = np.random.default_rng(self.seed)

    def predict(self, observation: Any, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, None]:
        """``(action, None)``: float32 uniform action(s), shape (2,) for a (4,) observation, (n, 2) for
        (n, 4)."""
        obs = _observation(observation)
        shape = (2,) if obs.ndim == 1 else (obs.shape[0], 2)
        low = -1.0 if self.action_repr == "vector" else 0.0
        return self.rng.uniform(low, 1.0, size=shape).astype(np.float32), None
