"""Residual RL on the servo: the arm's action is the servo's plus a learned correction.

A residual learner (``residual: {scale: s}`` in a training config) does not output the OSC_POSE action
itself. Its actor outputs a correction ``r`` in [-1, 1]^6 for the translation and rotation inputs,
and the arm receives

    a = clip(servo(obs)[:6] + s * r, -1, 1)  ++  servo(obs)[6:]   (the gripper is the servo's)

(:func:`residual_action`). With ``hold: k`` the learner decides every ``k`` steps: a correction is
held for ``k`` env steps while the servo acts at each, so each decision's effect on the reward is
about ``k`` times one step's. The servo (:class:`~.servo.ServoPolicy`) is a fixed function of the same
observation, never trained; the actor's update comes from SAC's critic of the env's reward alone,
with no cloning term (Silver et al. 2018, "Residual Policy Learning"; Johannink et al. 2019). With
``r = 0`` the agent is the servo: :func:`zero_residual` sets the actor's mean output to 0 at the
start, so training starts at the servo's success rate and the reward moves it from there.

* :class:`ResidualEnv` is the training env: a gymnasium wrapper whose action space is the correction.
* :class:`ResidualPolicy` runs a trained correction model on the plain env (evaluation, ``at-suite run``).

The model's meta records ``residual: {"scale": s}`` (and ``"hold": k`` when k > 1);
:func:`~.policies.load_policy` reads it and wraps the network in :class:`ResidualPolicy`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import gymnasium
import numpy as np

from ..checks import in_interval, integer
from ..errors import ConfigError

__all__ = ["ResidualConfig", "ResidualEnv", "ResidualPolicy", "residual_action", "zero_residual", "RESIDUAL_DIMS"]

RESIDUAL_DIMS = 6
"""The corrected action inputs: OSC_POSE's translation (3) and rotation (3); the gripper stays the servo's."""


@dataclass(frozen=True)
class ResidualConfig:
    """Residual RL's options (``residual`` in a training config).

    :param scale: the correction's size in action units: ``r = +-1`` moves an input by ``scale``
        (0: off). The servo's rotation inputs are at most 0.2 (0.1 rad per step), its translation
        inputs up to 1.
    :param initial_log_std: the bias of SAC's log-std layer at the start (the correction's exploration
        before the tanh; -1: a standard deviation of 0.37, times ``scale`` in action units).
    :param hold: env steps each correction is held (the servo acts at each). One learner transition
        spans them, with their summed reward. So the config's ``gamma`` is per decision, and its step
        counts (``total_steps``, ``learning_starts``, ``train_freq``, the evaluation and checkpoint
        intervals) count decisions: env steps are ``hold`` times as many.
    """

    scale: float = 0.0
    initial_log_std: float = -1.0
    hold: int = 1

    def __post_init__(self) -> None:
        object.__setattr__(self, "scale", in_interval("residual.scale", self.scale, ConfigError, 0.0, 1.0))
        object.__setattr__(self, "initial_log_std", in_interval("residual.initial_log_std", self.initial_log_std,
                                                                ConfigError, -20.0, 2.0))
        object.__setattr__(self, "hold", integer("residual.hold", self.hold, ConfigError, 1))

    @property
    def active(self) -> bool:
        return self.scale > 0

    def to_dict(self) -> dict[str, float]:
        """The fields (``hold`` only when it is not 1, so single-step records read as before)."""
        d: dict[str, float] = {"scale": float(self.scale), "initial_log_std": float(self.initial_log_std)}
        if self.hold != 1:
            d["hold"] = self.hold
        return d


def residual_action(base: np.ndarray, correction: np.ndarray, scale: float) -> np.ndarray:
    """The arm's action for servo actions ``base`` (..., 7) and corrections ``correction`` (..., 6) in
    [-1, 1]: ``base``'s translation and rotation plus ``scale * correction``, clipped to [-1, 1], and
    ``base``'s gripper. Pure and batched."""
    base = np.asarray(base, dtype=np.float64)
    correction = np.clip(np.asarray(correction, dtype=np.float64), -1.0, 1.0)
    if correction.shape[-1] != RESIDUAL_DIMS or base.shape[-1] != RESIDUAL_DIMS + 1:
        raise ValueError(f"residual_action: expected servo actions (..., 7) and corrections (..., 6), "
                         f"got {base.shape} and {correction.shape}")
    moved = np.clip(base[..., :RESIDUAL_DIMS] + scale * correction, -1.0, 1.0)
    return np.concatenate([moved, base[..., RESIDUAL_DIMS:]], axis=-1)


def _active_options(scale: float, hold: int) -> tuple[float, int]:
    """An active residual's ``(scale, hold)``, checked: scale in (0, 1], hold a whole number >= 1."""
    return (in_interval("residual.scale", scale, ConfigError, 0.0, 1.0, low_open=True),
            integer("residual.hold", hold, ConfigError, 1))


def _servo(observation_spec):
    from .servo import ServoPolicy

    return ServoPolicy(observation_spec)


class ResidualEnv(gymnasium.Wrapper):
    """A gymnasium env whose action is the correction of ``env``'s servo action (:func:`residual_action`).

    ``env`` is a :class:`~at_suite.envs.gymnasium_env.GymnasiumEnv` of a waypoint env (flat observation
    with the servo's components); its observations and infos pass through unchanged. Each step holds
    the correction for ``hold`` env steps (fewer when the episode ends first), the servo recomputed at
    each; its reward is their sum, its observation and info the last step's.
    """

    def __init__(self, env: Any, scale: float, hold: int = 1) -> None:
        super().__init__(env)
        self.scale, self.hold = _active_options(scale, hold)
        self.observation_spec = env.observation_spec
        self._servo = _servo(env.observation_spec)
        self.action_space = gymnasium.spaces.Box(-1.0, 1.0, (RESIDUAL_DIMS,), np.float32)
        self._obs: np.ndarray | None = None

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self._obs = obs
        return obs, info

    def step(self, action):
        if self._obs is None:
            raise RuntimeError("ResidualEnv: step() before reset()")
        total = 0.0
        for _ in range(self.hold):
            arm = residual_action(self._servo.action(self._obs), action, self.scale).astype(np.float32)
            obs, reward, terminated, truncated, info = self.env.step(arm)
            self._obs = obs
            total += float(reward)
            if terminated or truncated:
                break
        return obs, total, terminated, truncated, info


@dataclass
class ResidualPolicy:
    """A correction model (anything with sb3's ``predict``) run on the plain env: the servo's action
    plus ``scale`` times the model's (deterministic by default, like evaluation).

    With ``hold`` > 1 it keeps each correction for ``hold`` calls, the servo's action recomputed at each,
    and asks the model again at the first call of each episode: call :meth:`start_episode` after each
    reset (the evaluation loop does), or pass ``episode_start=True`` at the first call. It then takes one
    observation at a time."""

    model: Any
    observation_spec: Any
    scale: float
    hold: int = 1

    def __post_init__(self) -> None:
        self._servo = _servo(self.observation_spec)
        self.scale, self.hold = _active_options(self.scale, self.hold)
        self.start_episode()

    def start_episode(self) -> None:
        """Forget the held correction: the next call asks the model."""
        self._held: np.ndarray | None = None
        self._left = 0

    def correction(self, observation, state: Any = None, episode_start: Any = None, deterministic: bool = True):
        """The model's correction for ``observation`` (the held one within a hold): ``(correction, state)``."""
        if self.hold == 1:
            return self.model.predict(observation, state, episode_start, deterministic)
        if np.ndim(observation) != 1:
            raise ValueError(f"ResidualPolicy: a correction held for {self.hold} steps takes one "
                             f"observation at a time, got shape {np.shape(observation)}")
        if episode_start is not None and np.any(episode_start):
            self.start_episode()
        if self._left == 0:
            self._held, state = self.model.predict(observation, state, episode_start, deterministic)
            self._left = self.hold
        self._left -= 1
        return self._held, state

    def predict(self, observation, state: Any = None, episode_start: Any = None, deterministic: bool = True):
        """stable-baselines3-style ``predict`` (one observation, or a batch when ``hold`` is 1): ``(action, state)``."""
        correction, state = self.correction(observation, state, episode_start, deterministic)
        base = self._servo.action(observation)
        return residual_action(base, correction, self.scale).astype(np.float32), state


def zero_residual(model: Any, initial_log_std: float) -> None:
    """Set a new SAC learner's mean correction to 0 (the actor's last layer, weights and bias) and its
    log-std layer's bias to ``initial_log_std`` (weights 0), for its actor and nothing else."""
    import torch as th

    actor = model.policy.actor
    with th.no_grad():
        actor.mu.weight.zero_()
        actor.mu.bias.zero_()
        actor.log_std.weight.zero_()
        actor.log_std.bias.fill_(float(initial_log_std))
