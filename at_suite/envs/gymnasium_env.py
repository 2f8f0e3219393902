"""Gymnasium adapter for at_suite environments (instead of robosuite's GymWrapper).

Unlike robosuite's GymWrapper: the horizon gives ``truncated`` (never ``terminated``),
``reset(seed=...)`` reseeds the environment's own generator (robot noise and object placement), the
observation is float32 inside the declared space, and ``metadata``/``render_mode`` are set.
"""

from __future__ import annotations

import inspect
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces

from .core import CoreMixin, EnvConfigError
from .observation import OBS_KEY

__all__ = ["GymnasiumEnv", "make_gymnasium_env"]


class GymnasiumEnv(gymnasium.Env):
    """An at_suite env (:class:`~at_suite.envs.core.CoreMixin`) as a ``gymnasium.Env`` with a flat float32
    observation; ``env_name``: the registered name it was built from (default: its class name)."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 20}

    def __init__(self, env: CoreMixin, render_mode: str | None = None, width: int = 256, height: int = 256,
                 camera: str | None = None, env_name: str | None = None) -> None:
        if render_mode not in (None, "rgb_array"):
            raise EnvConfigError(f"render_mode: expected None or 'rgb_array', got {render_mode!r}")
        self._env = env
        self.env_name = env_name if env_name is not None else type(env).__name__
        self.render_mode = render_mode
        self.width, self.height, self.camera = width, height, camera
        self.metadata = {**self.metadata, "render_fps": int(env.control_freq)}
        self.observation_spec = env.observation_spec_flat
        low, high = self.observation_spec.bounds()
        self._obs_low, self._obs_high = low.astype(np.float32), high.astype(np.float32)
        self.observation_space = spaces.Box(self._obs_low, self._obs_high, dtype=np.float32)
        low, high = env.action_spec
        self.action_space = spaces.Box(low.astype(np.float32), high.astype(np.float32), dtype=np.float32)

    @property
    def robosuite_env(self) -> CoreMixin:
        """The robosuite environment inside."""
        return self._env

    def _obs(self, obs: dict) -> np.ndarray:
        # clipped into the declared bounds (reached only in a simulation blow-up)
        return np.clip(np.asarray(obs[OBS_KEY], dtype=np.float32), self._obs_low, self._obs_high)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        obs = self._env.reset(seed=seed)
        return self._obs(obs), self._env.reset_info()

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        # robosuite controllers may write into the array they are given: pass a private copy
        a = np.array(action, dtype=np.float64, copy=True).reshape(-1)
        obs, reward, _, info = self._env.step(a)
        return self._obs(obs), float(reward), bool(info["terminated"]), bool(info["truncated"]), info

    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array":
            return None
        if self.camera is None:  # the env's own view (the arm envs' frontview, Navigation's topview)
            return self._env.render_frame(self.width, self.height)
        return self._env.render_frame(self.width, self.height, self.camera)

    def close(self) -> None:
        self._env.close()


def make_gymnasium_env(env_name: str, render_mode: str | None = None, width: int = 256, height: int = 256,
                       camera: str | None = None, **env_kwargs: Any) -> GymnasiumEnv:
    """Build a registered at_suite env by name and wrap it (gymnasium's entry point)."""
    from . import env_class

    cls = env_class(env_name)
    if "robots" in inspect.signature(cls.__init__).parameters:  # an env with an arm (Navigation has none)
        env_kwargs.setdefault("robots", "Panda")
    if render_mode == "rgb_array":
        env_kwargs["has_offscreen_renderer"] = True
    env = cls(**env_kwargs)
    return GymnasiumEnv(env, render_mode=render_mode, width=width, height=height, camera=camera, env_name=env_name)
