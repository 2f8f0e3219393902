"""Exploration options of an off-policy learner (TD3, SAC): decaying Gaussian action noise and
"random near obstacle" holds, the two exploration features of the TD3 navigation recipe.

* **Decaying noise** (:class:`NoiseSchedule`): Gaussian noise added to the policy's action (in the
  normalised [-1, 1] action units, then clipped to them) whose standard deviation falls linearly from
  ``start`` to ``end`` over the first ``decay_steps`` training steps and stays at ``end`` after
  (:func:`linear_schedule`). It is drawn by :class:`DecayingGaussianNoise`, which has the interface of
  stable-baselines3's ``ActionNoise`` (``noise()``, ``noise.reset()``) and one value per env of a
  vector env. It replaces the algorithm's own ``action_noise``; it is not added to the uniformly
  random warm-up actions (before ``learning_starts``).
* **Policy warm-up** (``warmup: policy``): the steps before ``learning_starts`` act with the policy's
  own stochastic actions instead of uniformly random ones. With ``init_from`` this fills a fine-tuning
  run's fresh replay buffer with the loaded agent's behaviour before the first gradient step, so the
  critic's first targets come from the states that agent visits (random actions on a 7-D pose task
  visit almost none of them). The actions are the learner's own: a pure-RL run may use it. They are
  sampled as after the warm-up (SAC's stochastic policy; TD3's deterministic one plus its action noise
  or the decaying noise, which applies from step 0 then).
* **Random near obstacle** (:class:`NearObstacleConfig`): zero-mean noise averages out over a few
  steps, which does not get a robot that faces an obstacle out of it. When the nearest reading of the
  front rays is below ``distance``, with probability ``probability`` per step the env holds one
  uniformly random action for a number of steps drawn uniformly from ``hold_steps`` (both bounds
  included); with ``rotate_only`` its first component (the forward speed) is -1, i.e. the robot turns
  on the spot. The front rays are the middle ``front_rays`` of the observation's ``component``
  (``ranges``), found through the env's :class:`~at_suite.envs.observation.ObservationSpec`. A held
  action replaces the policy's (noise included) and is stored in the replay buffer as taken. Each env
  of a vector env holds on its own (:class:`NearObstacleHold`); an episode's end ends its env's hold.

:class:`ExplorationMixin` puts both into an sb3 off-policy algorithm (``GuidedSAC`` and ``GuidedTD3``
of :mod:`.guidance` include it). Randomness comes from its own generators, seeded from
``exploration_seed`` (the trainer passes the run's training seed, which counts the steps a resumed run
starts from, so a resume draws fresh values), never from the global ``np.random``. Nothing of it is
saved with a model: on a resume the schedule continues from the model's step count, the holds start
cleared (the envs start new episodes) and the generators are seeded again; pass ``exploration``,
``exploration_seed`` and ``observation_spec`` to ``load`` as to the constructor.

The options come from a training config's ``exploration`` section (:func:`exploration_config`)::

    exploration:
      noise: {start: 1.0, end: 0.1, decay_steps: 500000}
      random_near_obstacle: {probability: 0.15, distance: 0.6, hold_steps: [8, 15]}
      warmup: policy

A missing (or null) ``noise`` or ``random_near_obstacle`` turns that feature off; ``warmup`` is
``random`` (sb3's, the default) or ``policy``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass, fields
from typing import Any

import numpy as np

from ..checks import in_interval, integer, known_keys, mapping
from ..errors import ConfigError

__all__ = ["NoiseSchedule", "NearObstacleConfig", "ExplorationConfig", "exploration_config", "check_exploration",
           "linear_schedule", "front_ray_indices", "DecayingGaussianNoise", "NearObstacleHold", "Explorer",
           "ExplorationMixin"]


# ------------------------------------------------------------------------------------------ options

@dataclass(frozen=True)
class NoiseSchedule:
    """Gaussian action noise whose standard deviation (normalised action units) decays linearly."""

    start: float = 1.0
    """Standard deviation at step 0."""
    end: float = 0.1
    """Standard deviation from ``decay_steps`` on (at most ``start``)."""
    decay_steps: int = 500_000
    """Training steps (all envs together) over which it falls from ``start`` to ``end`` (0: ``end`` throughout)."""


@dataclass(frozen=True)
class NearObstacleConfig:
    """Hold one random action for a while when an obstacle is near the front rays."""

    probability: float = 0.15
    """Chance per step, while near an obstacle and not holding, that a hold starts."""
    distance: float = 0.6
    """An obstacle is near when the smallest front-ray reading is below this (the observation's units, m)."""
    hold_steps: tuple[int, int] = (8, 15)
    """Smallest and largest number of steps a hold lasts (drawn uniformly, both included)."""
    front_rays: int = 12
    """How many of the component's rays, the middle ones, count as the front (12 of 20 over 180 deg: the
    front 108 deg)."""
    rotate_only: bool = True
    """The held action's first component (forward speed) is -1 (no forward motion): it only turns."""
    component: str = "ranges"
    """The observation component that holds the range readings."""


@dataclass(frozen=True)
class ExplorationConfig:
    """A training config's ``exploration`` section; each feature is off when ``None`` (the default)."""

    noise: NoiseSchedule | None = None
    random_near_obstacle: NearObstacleConfig | None = None
    warmup: str = "random"
    """What acts before ``learning_starts``: ``random`` (uniform actions) or ``policy`` (the policy's
    stochastic actions)."""

    @property
    def active(self) -> bool:
        return self.noise is not None or self.random_near_obstacle is not None or self.warmup != "random"

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-ready values (``hold_steps`` as a list; ``warmup`` left out while ``random``, so the
        records of configs without it are unchanged)."""
        d = asdict(self)
        if self.warmup == "random":
            del d["warmup"]
        if d["random_near_obstacle"] is not None:
            d["random_near_obstacle"]["hold_steps"] = list(d["random_near_obstacle"]["hold_steps"])
        return d


# ------------------------------------------------------------------------------------------ parsing

WARMUPS = ("random", "policy")

def _known(d: Mapping[str, Any], cls: type, key: str) -> None:
    known_keys(f"{key}.", d, (f.name for f in fields(cls)), ConfigError)


def _noise(src: Any, key: str) -> NoiseSchedule:
    d = mapping(key, src, ConfigError)
    _known(d, NoiseSchedule, key)
    start = in_interval(f"{key}.start", d.get("start", NoiseSchedule.start), ConfigError, 0.0, math.inf)
    end = in_interval(f"{key}.end", d.get("end", NoiseSchedule.end), ConfigError, 0.0, math.inf)
    if end > start:
        raise ConfigError(f"{key}.end: must be <= {key}.start ({start:g}), got {end:g}")
    return NoiseSchedule(start=start, end=end,
                         decay_steps=integer(f"{key}.decay_steps", d.get("decay_steps", NoiseSchedule.decay_steps),
                                             ConfigError, 0))


def _near_obstacle(src: Any, key: str) -> NearObstacleConfig:
    d = mapping(key, src, ConfigError)
    _known(d, NearObstacleConfig, key)
    hold = d.get("hold_steps", NearObstacleConfig.hold_steps)
    if isinstance(hold, (str, bytes)) or not hasattr(hold, "__len__") or len(hold) != 2:
        raise ConfigError(f"{key}.hold_steps: expected [smallest, largest] step counts, got {hold!r}")
    lo = integer(f"{key}.hold_steps[0]", hold[0], ConfigError, 1)
    hi = integer(f"{key}.hold_steps[1]", hold[1], ConfigError, lo)
    rotate_only = d.get("rotate_only", NearObstacleConfig.rotate_only)
    if not isinstance(rotate_only, bool):
        raise ConfigError(f"{key}.rotate_only: expected true or false, got {rotate_only!r}")
    component = d.get("component", NearObstacleConfig.component)
    if not isinstance(component, str) or not component:
        raise ConfigError(f"{key}.component: expected an observation component's name, got {component!r}")
    return NearObstacleConfig(
        probability=in_interval(f"{key}.probability", d.get("probability", NearObstacleConfig.probability),
                                ConfigError, 0.0, 1.0),
        distance=in_interval(f"{key}.distance", d.get("distance", NearObstacleConfig.distance), ConfigError,
                             0.0, math.inf, low_open=True),
        hold_steps=(lo, hi),
        front_rays=integer(f"{key}.front_rays", d.get("front_rays", NearObstacleConfig.front_rays), ConfigError, 1),
        rotate_only=rotate_only, component=component)


def exploration_config(source: Any, key: str = "exploration") -> ExplorationConfig:
    """The :class:`ExplorationConfig` of a config's ``exploration`` section (a mapping, ``None`` for
    none, or an :class:`ExplorationConfig`, checked again). :class:`ConfigError` names the field
    (``exploration.noise.end: ...``)."""
    if isinstance(source, ExplorationConfig):
        source = source.to_dict()
    if source is None:
        return ExplorationConfig()
    d = mapping(key, source, ConfigError)
    _known(d, ExplorationConfig, key)
    noise, near = d.get("noise"), d.get("random_near_obstacle")
    warmup = d.get("warmup", ExplorationConfig.warmup)
    if warmup not in WARMUPS:
        raise ConfigError(f"{key}.warmup: expected one of {', '.join(WARMUPS)}, got {warmup!r}")
    return ExplorationConfig(noise=None if noise is None else _noise(noise, f"{key}.noise"),
                             random_near_obstacle=None if near is None else
                             _near_obstacle(near, f"{key}.random_near_obstacle"), warmup=warmup)


def check_exploration(exploration: ExplorationConfig, algorithm: str, off_policy: bool) -> None:
    """:class:`ConfigError` when ``exploration`` is on for an algorithm that is not off-policy."""
    if exploration.active and not off_policy:
        raise ConfigError(f"exploration: the exploration options need an off-policy algorithm (SAC, TD3), "
                          f"got {algorithm}")


# ------------------------------------------------------------------------------------------ the pieces

def linear_schedule(step: float, start: float, end: float, decay_steps: int) -> float:
    """``start`` at step 0, falling linearly to ``end`` at ``decay_steps``, ``end`` from then on (and
    throughout when ``decay_steps`` is 0); ``start`` for a negative step."""
    if decay_steps <= 0 or step >= decay_steps:
        return float(end)
    return float(start + (end - start) * max(float(step), 0.0) / decay_steps)


def front_ray_indices(observation_spec: Any, config: NearObstacleConfig) -> np.ndarray:
    """Indexes into the flat observation of the middle ``config.front_rays`` readings of
    ``config.component``; :class:`ConfigError` when the observation has no such component or fewer rays."""
    slices = observation_spec.slices()
    key = "exploration.random_near_obstacle"
    if config.component not in slices:
        raise ConfigError(f"{key}.component: the observation has no {config.component!r} component "
                          f"(it has {', '.join(slices)})")
    s = slices[config.component]
    n = s.stop - s.start
    if config.front_rays > n:
        raise ConfigError(f"{key}.front_rays: {config.component!r} has {n} rays, got {config.front_rays}")
    first = s.start + (n - config.front_rays) // 2
    return np.arange(first, first + config.front_rays)


class DecayingGaussianNoise:
    """Gaussian noise of standard deviation :func:`linear_schedule` at :attr:`step` (set by the learner
    before each draw), one row of ``shape`` per call; sb3's ``ActionNoise`` interface.

    :param schedule: the standard deviation's schedule
    :param shape: shape of one draw (``(n_envs, action_dim)``)
    :param rng: the generator it draws from
    """

    def __init__(self, schedule: NoiseSchedule, shape: tuple[int, ...], rng: np.random.Generator) -> None:
        self.schedule = schedule
        self.shape = tuple(shape)
        self.rng = rng
        self.step = 0

    @property
    def sigma(self) -> float:
        s = self.schedule
        return linear_schedule(self.step, s.start, s.end, s.decay_steps)

    def __call__(self) -> np.ndarray:
        sigma = self.sigma
        if sigma == 0:
            return np.zeros(self.shape)
        return self.rng.normal(0.0, sigma, size=self.shape)

    def reset(self, **kwargs: Any) -> None:
        """Nothing to reset between episodes (the noise is uncorrelated)."""


class NearObstacleHold:
    """The per-env state of "random near obstacle": which envs hold which action, for how many steps more.

    :param config: the options
    :param front: indexes of the front rays in the flat observation (:func:`front_ray_indices`)
    :param rng: the generator of the trigger draws, the hold lengths and the held actions
    """

    def __init__(self, config: NearObstacleConfig, front: np.ndarray, rng: np.random.Generator) -> None:
        self.config = config
        self.front = np.asarray(front)
        self.rng = rng
        self.remaining = np.zeros(0, dtype=int)
        """Steps each env still holds its action for (0: not holding)."""
        self.actions = np.zeros((0, 0))
        """Each env's held action (normalised units)."""
        self.started = 0
        """Holds started so far."""

    def near(self, obs: np.ndarray) -> np.ndarray:
        """Per env (rows of ``obs``): whether the nearest front reading is below ``distance``."""
        return np.asarray(obs, dtype=float)[:, self.front].min(axis=1) < self.config.distance

    def apply(self, obs: np.ndarray, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The actions (normalised, one row per env) after holds: a hold may start in an env near an
        obstacle that holds nothing; a holding env's row is its held action. Returns the actions and
        which envs hold this step. One trigger draw per env per step, whether near or not."""
        actions = np.array(actions, dtype=float, copy=True)
        n, dim = actions.shape
        if self.remaining.shape != (n,) or self.actions.shape != (n, dim):
            self.remaining, self.actions = np.zeros(n, dtype=int), np.zeros((n, dim))
        c = self.config
        draws = self.rng.random(n)
        start = (self.remaining == 0) & self.near(obs) & (draws < c.probability)
        for i in np.flatnonzero(start):
            self.remaining[i] = self.rng.integers(c.hold_steps[0], c.hold_steps[1] + 1)
            self.actions[i] = self.rng.uniform(-1.0, 1.0, size=dim)
            if c.rotate_only:
                self.actions[i, 0] = -1.0
        self.started += int(start.sum())
        held = self.remaining > 0
        actions[held] = self.actions[held]
        self.remaining[held] -= 1
        return actions, held

    def end_episodes(self, dones: np.ndarray) -> None:
        """End the holds of the envs whose episode ended."""
        if self.remaining.size:
            self.remaining[np.asarray(dones, dtype=bool)] = 0


class Explorer:
    """Both features for one learner: the noise and the holds, each ``None`` when off.

    :param config: the options (``config.active``)
    :param observation_spec: the env's observation layout (needed with ``random_near_obstacle``)
    :param seed: seeds the two generators (noise, holds), drawn apart by ``np.random.SeedSequence``
    """

    def __init__(self, config: ExplorationConfig, observation_spec: Any = None, seed: int | None = None) -> None:
        self.config = config
        noise_rng, hold_rng = (np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(2))
        self.noise_rng = noise_rng
        self.noise: DecayingGaussianNoise | None = None
        self.hold: NearObstacleHold | None = None
        if config.random_near_obstacle is not None:
            if observation_spec is None:
                raise ConfigError("exploration.random_near_obstacle: needs the env's observation spec")
            front = front_ray_indices(observation_spec, config.random_near_obstacle)
            self.hold = NearObstacleHold(config.random_near_obstacle, front, hold_rng)

    def noise_at(self, step: int, shape: tuple[int, ...]) -> DecayingGaussianNoise | None:
        """The noise source for a draw of ``shape`` at training step ``step`` (``None`` when off)."""
        if self.config.noise is None:
            return None
        if self.noise is None or self.noise.shape != tuple(shape):
            self.noise = DecayingGaussianNoise(self.config.noise, shape, self.noise_rng)
        self.noise.step = int(step)
        return self.noise


class ExplorationMixin:
    """Mixin for an off-policy sb3 algorithm: the exploration options of :class:`ExplorationConfig`
    (the module docstring), placed before the algorithm among the bases.

    :param exploration: the options; ``None`` or nothing active: the algorithm's own exploration
    :param exploration_seed: seed of the noise and of the holds
    :param observation_spec: the env's observation layout (finds the front rays)

    None of them is saved; ``cls.load(path, env=..., exploration=..., exploration_seed=...,
    observation_spec=...)`` sets them again. The state (:attr:`explorer`, an :class:`Explorer` or
    ``None``) is built in ``_setup_model``, which construction and ``load`` both run.
    """

    def __init__(self, *args: Any, exploration: ExplorationConfig | None = None, exploration_seed: int | None = None,
                 observation_spec: Any = None, **kwargs: Any) -> None:
        self.exploration = exploration
        self.exploration_seed = exploration_seed
        self.observation_spec = observation_spec
        self.explorer: Explorer | None = None
        super().__init__(*args, **kwargs)

    def _setup_model(self) -> None:
        super()._setup_model()
        self.explorer = None
        if self.exploration is not None and self.exploration.active:
            self.explorer = Explorer(self.exploration, self.observation_spec, self.exploration_seed)

    def _sample_action(self, learning_starts: int, action_noise: Any = None, n_envs: int = 1):
        explorer = self.explorer
        if explorer is None:
            return super()._sample_action(learning_starts, action_noise, n_envs)
        if explorer.config.warmup == "policy":
            learning_starts = 0  # sb3 acts at random only while num_timesteps < learning_starts
        warm = self.num_timesteps < learning_starts  # the policy's warm-up actions get the noise too
        if explorer.config.noise is not None:  # in place of the algorithm's own, after the warm-up
            action_noise = None if warm else explorer.noise_at(self.num_timesteps, (n_envs, self.action_space.shape[0]))
            if action_noise is not None:
                self.logger.record("rollout/exploration_noise", action_noise.sigma)
        action, buffer_action = super()._sample_action(learning_starts, action_noise, n_envs)
        if explorer.hold is None:
            return action, buffer_action
        obs = self._last_original_obs if self._vec_normalize_env is not None else self._last_obs
        held_action, held = explorer.hold.apply(obs, buffer_action)
        if held.any():
            buffer_action = held_action.astype(buffer_action.dtype)
            action = self.policy.unscale_action(buffer_action)
        self.logger.record("rollout/exploration_holds", explorer.hold.started)
        return action, buffer_action

    def _store_transition(self, replay_buffer: Any, buffer_action: np.ndarray, new_obs: Any, reward: np.ndarray,
                          dones: np.ndarray, infos: list[dict[str, Any]]) -> None:
        super()._store_transition(replay_buffer, buffer_action, new_obs, reward, dones, infos)
        if self.explorer is not None and self.explorer.hold is not None:
            self.explorer.hold.end_episodes(dones)

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "exploration", "exploration_seed", "observation_spec", "explorer"]
