"""Scripted executor: a proportional servo on the waypoint error (the classical-control baseline)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..envs import POS_ERROR_SCALE, ObservationSpec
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
    # OSC's full translation range and a slower rotation: a faster rotation drives the wrist into its
    # joint limit first (benchmarks/servo_tuning.py, docs/results.md)
    max_translation: float = 0.05
    max_rotation: float = 0.10

    def __post_init__(self) -> None:
        names = dict(self.spec.components)
        for needed in ("pos_error", "rot_error", "target_gripper"):
            if needed not in names:
                raise ConfigError(f"observation: ServoPolicy needs '{needed}' in the observation, layout has {list(names)}")
        self._slices = self.spec.slices()

    def action(self, obs: np.ndarray) -> np.ndarray:
        """OSC_POSE actions (..., 7) for flat observations (..., n): one or a batch."""
        obs = np.asarray(obs, dtype=float)
        pos_err = obs[..., self._slices["pos_error"]] / POS_ERROR_SCALE
        rot_err = obs[..., self._slices["rot_error"]]
        dpos = _clip_norm(self.position_gain * pos_err, self.max_translation) / OSC_POS_LIMIT
        drot = _clip_norm(self.rotation_gain * rot_err, self.max_rotation) / OSC_ROT_LIMIT
        grip = np.where(obs[..., self._slices["target_gripper"]][..., :1] > 0, 1.0, -1.0)
        return np.concatenate([dpos, drot, grip], axis=-1)

    def predict(self, obs: np.ndarray, state=None, episode_start=None, deterministic: bool = True):
        """stable-baselines3-style ``predict``: batched or single observations."""
        return self.action(obs).astype(np.float32), state


def _clip_norm(v: np.ndarray, limit: float) -> np.ndarray:
    """``v`` scaled down along its last axis where its norm exceeds ``limit``."""
    # a single vector's norm as np.linalg.norm computes it (a dot product): the batched form differs in
    # the last bit, which a contact-rich rollout amplifies
    n = np.linalg.norm(v) if v.ndim == 1 else np.linalg.norm(v, axis=-1, keepdims=True)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(n <= limit, v, v * (limit / n))
