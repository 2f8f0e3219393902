"""Scripted executor: a proportional servo on the waypoint error (the classical-control baseline)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..envs.base import POS_ERROR_SCALE, ObservationSpec
from ..errors import ConfigError

__all__ = ["ServoPolicy"]

OSC_POS_LIMIT = 0.05
"""Metres per step that an OSC_POSE translation input of 1 commands."""
OSC_ROT_LIMIT = 0.5
"""Radians per step that an OSC_POSE rotation input of 1 commands."""


@dataclass
class ServoPolicy:
    """Maps the observed error to the current waypoint into OSC_POSE delta actions.

    Translation and rotation commands are the error times a gain, clipped to ``max_translation``
    (m per step) and ``max_rotation`` (rad per step); the gripper action is the waypoint's gripper
    goal (+1 close, -1 open). Reads only the observation, like a learned policy.
    """

    spec: ObservationSpec
    position_gain: float = 1.0
    rotation_gain: float = 1.0
    max_translation: float = 0.02
    max_rotation: float = 0.15

    def __post_init__(self) -> None:
        names = dict(self.spec.components)
        for needed in ("pos_error", "rot_error", "target_gripper"):
            if needed not in names:
                raise ConfigError(f"observation: ServoPolicy needs '{needed}' in the observation, layout has {list(names)}")
        self._slices = self.spec.slices()

    def action(self, obs: np.ndarray) -> np.ndarray:
        """OSC_POSE action (7) for one flat observation."""
        obs = np.asarray(obs, dtype=float)
        pos_err = obs[self._slices["pos_error"]] / POS_ERROR_SCALE
        rot_err = obs[self._slices["rot_error"]]
        dpos = _clip_norm(self.position_gain * pos_err, self.max_translation) / OSC_POS_LIMIT
        drot = _clip_norm(self.rotation_gain * rot_err, self.max_rotation) / OSC_ROT_LIMIT
        grip = 1.0 if obs[self._slices["target_gripper"]][0] > 0 else -1.0
        return np.concatenate([dpos, drot, [grip]])

    def predict(self, obs: np.ndarray, state=None, episode_start=None, deterministic: bool = True):
        """stable-baselines3-style ``predict``: batched or single observations."""
        obs = np.asarray(obs)
        if obs.ndim == 1:
            return self.action(obs).astype(np.float32), state
        return np.stack([self.action(o) for o in obs]).astype(np.float32), state


def _clip_norm(v: np.ndarray, limit: float) -> np.ndarray:
    n = float(np.linalg.norm(v))
    return v if n <= limit else v * (limit / n)
