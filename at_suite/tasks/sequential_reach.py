"""SequentialReach: pure task logic of finding three targets by touch and visiting them in a loop.

The port of an arm exercise (an arm discovers, by touching them, three coloured targets whose positions
it is never told, then keeps visiting them in a fixed loop without touching two obstacles). Everything
here is numpy on points in the **robot base frame** (metres, radians); nothing imports a simulator. The
robosuite environment ``SequentialReach`` (:mod:`at_suite.envs.manipulation.sequential_reach`) builds on
it: it detects touches from MuJoCo contacts and hands each one to a :class:`TouchLoop`.

- The loop: the targets are named by colour and visited in :data:`LOOP` order (green → red → blue →
  green ...); the obstacles are named :data:`OBSTACLES`.
- The reward of a touch (:class:`TouchLoop`, constants in :class:`SequentialReachRewardConfig`): the
  touch position (the hand's, at the first step of a contact) is compared with the remembered touches:
  one at least ``new_target_radius`` from every remembered touch becomes a new remembered target, and is
  rewarded as the next target (discovering a target is always progress). Otherwise touching the
  target that follows the last touched one in the loop is rewarded, any other target penalised. The
  distance to the last two (non-repeated) touch positions then adds terms: a touch near the last one
  (a re-touch) or near the one before is penalised, one far from both is rewarded (the loop's stride),
  a stride in the middle band is rewarded and a very short or very long one penalised. An obstacle touch
  is penalised and never remembered.
- The action: :func:`joint_targets` scales a normalised action in [0, 1] to each joint's range.
- Per-step shaping from the (normalised) distance-sensor readings (:func:`proximity_reward`): a small
  reward for being near a target, a small penalty for being near an obstacle.
- Cycles: a cycle is the target touches green, red, blue, green in a row (the closing green opens the
  next cycle); a cycle with no obstacle contact between its two green touches is *clean*.
- The scene: :class:`PlacementConfig` (regions, sizes, separations) and :func:`sample_layout` (three
  targets, then the obstacles, by rejection sampling from a passed ``numpy.random.Generator`` with a
  bounded number of tries, never overlapping), :func:`fixed_layout` (given positions, checked the same
  way; :data:`DEFAULT_POSITIONS`).
- Evaluation: :func:`episode_metrics`, :func:`summarise_metrics` and :data:`SEQUENTIAL_REACH_METRIC_FORMATS`,
  the env's evaluation hooks.

Argument errors raise :class:`SequentialReachConfigError` (a :class:`~at_suite.errors.ConfigError`: the
message starts with the argument's name); a layout rejection sampling cannot find raises
:class:`SequentialReachSamplingError`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields
from functools import partial
from typing import Any

import numpy as np

from ..checks import integer, non_negative, positive, real
from ..errors import ATSuiteError, ConfigError

__all__ = [
    "DEFAULT_POSITIONS",
    "LAYOUT_RESTARTS",
    "LOOP",
    "OBSTACLES",
    "PlacementConfig",
    "SEQUENTIAL_REACH_METRIC_FORMATS",
    "SequentialReachConfigError",
    "SequentialReachLayout",
    "SequentialReachRewardConfig",
    "SequentialReachSamplingError",
    "TouchEvent",
    "TouchGate",
    "TouchLoop",
    "box_distance",
    "episode_metrics",
    "fixed_layout",
    "joint_targets",
    "proximity_reward",
    "sample_layout",
    "sensor_readings",
    "summarise_metrics",
]

LOOP: tuple[str, ...] = ("green", "red", "blue")
"""The targets, by colour, in the order the loop visits them (after blue comes green again)."""

OBSTACLES: tuple[str, ...] = ("obstacle_0", "obstacle_1")
"""The obstacles' names (both yellow)."""

DEFAULT_POSITIONS: Mapping[str, tuple[float, float]] = {
    "green": (0.38, -0.30), "red": (0.68, 0.00), "blue": (0.38, 0.30),
    "obstacle_0": (0.55, -0.16), "obstacle_1": (0.55, 0.16),
}
"""The fixed layout (base frame, m; the env's ``positions="default"``): the targets 0.42, 0.42 and 0.6 m
apart (every loop stride earns the far-apart bonus), each obstacle half way along the straight path
from green to red and from red to blue, which the hand must go over or around."""

Rect = tuple[tuple[float, float], tuple[float, float]]


class SequentialReachConfigError(ConfigError):
    """An invalid SequentialReach configuration field or function argument (the message starts with its name)."""


class SequentialReachSamplingError(ATSuiteError, RuntimeError):
    """Rejection sampling found no layout (the regions are too small for the objects and separations)."""


_real = partial(real, error=SequentialReachConfigError)
_positive = partial(positive, error=SequentialReachConfigError)
_non_negative = partial(non_negative, error=SequentialReachConfigError)


def _point(name: str, value: Any, n: int = 2) -> np.ndarray:
    try:
        p = np.array(value, dtype=float)
    except (TypeError, ValueError):
        p = None
    if p is None or p.shape != (n,) or not np.all(np.isfinite(p)) or isinstance(value, (str, bytes)):
        raise SequentialReachConfigError(f"{name} must be ({', '.join('xyz'[:n])}) in metres, finite, got {value!r}")
    return p


def _rect(name: str, value: Any) -> Rect:
    try:
        (x_lo, x_hi), (y_lo, y_hi) = value
    except (TypeError, ValueError):
        raise SequentialReachConfigError(f"{name} must be ((x_lo, x_hi), (y_lo, y_hi)) in metres, got {value!r}") from None
    x_lo, x_hi, y_lo, y_hi = (_real(f"{name} {k}", v) for k, v in
                              (("x_lo", x_lo), ("x_hi", x_hi), ("y_lo", y_lo), ("y_hi", y_hi)))
    if not (x_lo < x_hi and y_lo < y_hi):
        raise SequentialReachConfigError(f"{name} must have x_lo < x_hi and y_lo < y_hi, got {value!r}")
    return ((x_lo, x_hi), (y_lo, y_hi))


# --------------------------------------------------------------------------------------------------
# reward


@dataclass(frozen=True)
class SequentialReachRewardConfig:
    """The constants of the touch/loop reward (the original's values; distances in m, rewards unitless).

    Attributes:
        new_target_radius: a target touch at least this far from every remembered touch becomes a new
            remembered target (the original's 0.2 m).
        next_target_reward: reward of touching the next target of the loop (or a new remembered
            target), +15.
        wrong_target_penalty: penalty of touching any other target (including the same one again), 3.
        near_radius: a touch closer than this to the last remembered touch position is a re-touch,
            closer than this to the one before is near it (0.3 m); a touch this close to the last one
            does not replace it.
        retouch_penalty: penalty of a re-touch (near the last touch position), 70: repeating a touch is
            the worst.
        near_previous_penalty: penalty of a touch near the position before the last, 40.
        loop_radius: a touch farther than this from both the last and the one before is a loop
            stride (0.4 m).
        loop_bonus: reward of a loop stride, +100.
        stride_band: ``(low, high)``: a touch whose distance to the last one lies strictly inside is
            rewarded with ``stride_bonus`` ((0.3, 0.5) m).
        stride_bonus: +30.
        far_radius: a touch farther than this from the last one is too long a stride (0.7 m); one
            closer than ``near_radius`` too short.
        stride_penalty: penalty of a too short or too long stride, 7.
        obstacle_penalty: penalty of an obstacle touch, 5.
        proximity_thresholds: normalised sensor readings below each of these earn (targets) or cost
            (obstacles) ``proximity_reward`` once per threshold ((0.3, 0.2)).
        proximity_reward: the per-step shaping term, 0.01.

    ``__post_init__`` checks every field (finite; radii > 0; penalties and rewards >= 0: they are
    magnitudes, each term's sign is fixed) and raises :class:`SequentialReachConfigError` naming it.
    """

    new_target_radius: float = 0.2
    next_target_reward: float = 15.0
    wrong_target_penalty: float = 3.0
    near_radius: float = 0.3
    retouch_penalty: float = 70.0
    near_previous_penalty: float = 40.0
    loop_radius: float = 0.4
    loop_bonus: float = 100.0
    stride_band: tuple[float, float] = (0.3, 0.5)
    stride_bonus: float = 30.0
    far_radius: float = 0.7
    stride_penalty: float = 7.0
    obstacle_penalty: float = 5.0
    proximity_thresholds: tuple[float, ...] = (0.3, 0.2)
    proximity_reward: float = 0.01

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        for name in ("new_target_radius", "near_radius", "loop_radius", "far_radius"):
            set_(self, name, _positive(name, getattr(self, name)))
        for name in ("next_target_reward", "wrong_target_penalty", "retouch_penalty", "near_previous_penalty",
                     "loop_bonus", "stride_bonus", "stride_penalty", "obstacle_penalty", "proximity_reward"):
            set_(self, name, _non_negative(name, getattr(self, name)))
        try:
            low, high = self.stride_band
        except (TypeError, ValueError):
            raise SequentialReachConfigError(f"stride_band must be (low, high) in metres, got {self.stride_band!r}") from None
        low, high = _non_negative("stride_band low", low), _positive("stride_band high", high)
        if low >= high:
            raise SequentialReachConfigError(f"stride_band must have low < high, got {self.stride_band!r}")
        set_(self, "stride_band", (low, high))
        try:
            thresholds = tuple(self.proximity_thresholds)
        except TypeError:
            raise SequentialReachConfigError(f"proximity_thresholds must be a sequence of numbers in (0, 1], "
                                             f"got {self.proximity_thresholds!r}") from None
        for t in thresholds:
            if not 0.0 < _real("proximity_thresholds", t) <= 1.0:
                raise SequentialReachConfigError(f"proximity_thresholds must lie in (0, 1], got {self.proximity_thresholds!r}")
        set_(self, "proximity_thresholds", tuple(float(t) for t in thresholds))

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any] | SequentialReachRewardConfig | None) -> SequentialReachRewardConfig:
        """A config from overrides of the defaults (a mapping of field names), a config, or None (the defaults)."""
        if values is None:
            return cls()
        if isinstance(values, cls):
            return values
        if not isinstance(values, Mapping):
            raise SequentialReachConfigError(f"reward_config must be a mapping of reward constants, got {values!r}")
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(values) - known)
        if unknown:
            raise SequentialReachConfigError(f"reward_config: unknown constant {unknown[0]!r} (known: {', '.join(sorted(known))})")
        return cls(**dict(values))


@dataclass(frozen=True)
class TouchEvent:
    """What one touch was and earned (:meth:`TouchLoop.update`).

    Attributes:
        obj: the touched object's name (a :data:`LOOP` colour or an obstacle's name).
        kind: ``"target"`` or ``"obstacle"``.
        reward: the touch's reward, the sum of ``terms``.
        terms: each reward term that applied, by name (``next_target``, ``wrong_target``, ``retouch``,
            ``near_previous``, ``loop``, ``stride``, ``stride_penalty``, ``obstacle``), signed.
        new_target: the touch became a new remembered target.
        in_order: a target touch rewarded as the next one (the loop's successor of the last target,
            the episode's first target touch, or a new remembered target).
        cycle_completed: the touch closed a green → red → blue → green cycle.
        clean: the closed cycle had no obstacle contact (False when no cycle was closed).
    """

    obj: str
    kind: str
    reward: float
    terms: Mapping[str, float]
    new_target: bool = False
    in_order: bool = False
    cycle_completed: bool = False
    clean: bool = False


class TouchLoop:
    """The touch/loop bookkeeping and reward of one episode (pure; no simulator).

    :meth:`update` takes each touch (the hand's position at the start of a contact, base frame, and the
    object's name) and returns its reward and :class:`TouchEvent`. :meth:`reset` starts a new episode.
    ``loop``: the targets in visiting order (default :data:`LOOP`); ``obstacles``: the obstacles' names
    (default :data:`OBSTACLES`); any other name is an error.
    """

    def __init__(self, config: SequentialReachRewardConfig | None = None, loop: Sequence[str] = LOOP,
                 obstacles: Sequence[str] = OBSTACLES) -> None:
        self.config = SequentialReachRewardConfig.from_mapping(config)
        self.loop = tuple(loop)
        self.obstacles = tuple(obstacles)
        if len(self.loop) < 2 or len(set(self.loop)) != len(self.loop) or set(self.loop) & set(self.obstacles):
            raise SequentialReachConfigError(f"loop must name two or more distinct targets, none an obstacle, got {loop!r}")
        self.reset()

    def reset(self) -> None:
        """Forget every touch: a new episode."""
        self.remembered: list[np.ndarray] = []
        self.sequence: list[str] = []
        self.cycles = 0
        self.clean_cycles = 0
        self.obstacle_contacts = 0
        self._last_pos: np.ndarray | None = None
        self._previous_pos: np.ndarray | None = None
        self._progress: int | None = None  # loop steps since the green that opened the current cycle
        self._obstacle_in_cycle = False

    # -- state -----------------------------------------------------------------------------------
    @property
    def last_target(self) -> str | None:
        """The last target touched (None before the first)."""
        return self.sequence[-1] if self.sequence else None

    @property
    def next_target(self) -> str | None:
        """The loop's successor of the last target touched (None before the first touch)."""
        last = self.last_target
        return None if last is None else self.loop[(self.loop.index(last) + 1) % len(self.loop)]

    @property
    def targets_found(self) -> int:
        """How many distinct targets have been touched."""
        return len(set(self.sequence))

    # -- one touch -------------------------------------------------------------------------------
    def update(self, touch_position: Any, touched_object: str) -> tuple[float, TouchEvent]:
        """The reward and event of a touch of ``touched_object`` with the hand at ``touch_position``."""
        pos = _point("touch_position", touch_position, 3)
        if touched_object in self.obstacles:
            self.obstacle_contacts += 1
            self._obstacle_in_cycle = True
            r = -self.config.obstacle_penalty
            return r, TouchEvent(touched_object, "obstacle", r, {"obstacle": r})
        if touched_object not in self.loop:
            raise SequentialReachConfigError(f"touched_object must be one of {', '.join(self.loop + self.obstacles)}, "
                                             f"got {touched_object!r}")
        c = self.config
        terms: dict[str, float] = {}
        new_target = all(np.linalg.norm(pos - p) >= c.new_target_radius for p in self.remembered)
        if new_target:
            self.remembered.append(pos.copy())
        expected = self.next_target
        in_order = new_target or expected is None or touched_object == expected
        if in_order:
            terms["next_target"] = c.next_target_reward
        else:
            terms["wrong_target"] = -c.wrong_target_penalty
        d_last = None if self._last_pos is None else float(np.linalg.norm(pos - self._last_pos))
        d_prev = None if self._previous_pos is None else float(np.linalg.norm(pos - self._previous_pos))
        if d_last is not None:
            if d_last < c.near_radius:
                terms["retouch"] = -c.retouch_penalty
            if d_last < c.near_radius or d_last > c.far_radius:
                terms["stride_penalty"] = -c.stride_penalty
            if c.stride_band[0] < d_last < c.stride_band[1]:
                terms["stride"] = c.stride_bonus
        if d_prev is not None:
            if d_prev < c.near_radius:
                terms["near_previous"] = -c.near_previous_penalty
            if d_last is not None and d_last > c.loop_radius and d_prev > c.loop_radius:
                terms["loop"] = c.loop_bonus
        if d_last is None or d_last >= c.near_radius:  # a re-touch does not move the remembered stride
            self._previous_pos, self._last_pos = self._last_pos, pos.copy()
        completed, clean = self._advance_cycle(touched_object)
        self.sequence.append(touched_object)
        r = float(sum(terms.values()))
        return r, TouchEvent(touched_object, "target", r, terms, new_target=new_target, in_order=in_order,
                             cycle_completed=completed, clean=clean)

    def _advance_cycle(self, target: str) -> tuple[bool, bool]:
        """Count a green → red → blue → green cycle closed by ``target``: ``(closed, clean)``."""
        strict = self.last_target is not None and target == self.next_target
        completed = clean = False
        if target == self.loop[0]:
            if strict and self._progress == len(self.loop) - 1:
                completed, clean = True, not self._obstacle_in_cycle
                self.cycles += 1
                self.clean_cycles += clean
            self._progress, self._obstacle_in_cycle = 0, False
        elif strict and self._progress is not None:
            self._progress += 1
        else:
            self._progress = None
        return completed, clean


class TouchGate:
    """Which contact starts are touches (pure; no simulator).

    A contact between the hand and an object can break and begin again while the hand rests on it
    (exploration noise, the arm settling): that is the same touch, not a new one. After an object's
    counted touch, the next contact start with it counts only once the hand has been at least
    ``rearm_distance`` (m) from that touch's position; contact starts before that are ignored. A
    deliberate return to the same object (the hand left and came back) counts, and the loop's reward
    scores it as a re-touch. ``rearm_distance`` 0 counts every contact start.

    :meth:`update` takes the hand's position and the objects whose contact began this step, every control
    step (also steps without a contact start: they re-arm), and returns those that count, in order.
    """

    def __init__(self, rearm_distance: float) -> None:
        if isinstance(rearm_distance, bool) or not isinstance(rearm_distance, (int, float)) \
                or not math.isfinite(rearm_distance) or rearm_distance < 0:
            raise SequentialReachConfigError(f"touch_rearm_distance: expected a finite distance >= 0 (m), "
                                             f"got {rearm_distance!r}")
        self.rearm_distance = float(rearm_distance)
        self.reset()

    def reset(self) -> None:
        """Every object armed: a new episode."""
        self._held: dict[str, np.ndarray] = {}  # object -> position of its counted touch, until re-armed

    def update(self, hand: Any, begun: Sequence[str]) -> list[str]:
        """The objects of ``begun`` whose contact start is a touch, given the hand position ``hand``."""
        hand = np.asarray(hand, dtype=float)
        for name in [n for n, pos in self._held.items() if np.linalg.norm(hand - pos) >= self.rearm_distance]:
            del self._held[name]
        counted = [n for n in begun if n not in self._held]
        if self.rearm_distance > 0:
            for name in counted:
                self._held[name] = hand.copy()
        return counted


def proximity_reward(target_readings: Any, obstacle_readings: Any,
                     config: SequentialReachRewardConfig | None = None) -> float:
    """The per-step shaping of the normalised distance readings (each in [0, 1]): ``+proximity_reward``
    for each threshold some target reading is below, ``-proximity_reward`` for each some obstacle
    reading is below (the original's +0.01 / +0.01 below 0.3 / 0.2, and the same penalties)."""
    c = config if config is not None else SequentialReachRewardConfig()
    t = np.asarray(target_readings, dtype=float).reshape(-1)
    o = np.asarray(obstacle_readings, dtype=float).reshape(-1)
    r = 0.0
    for threshold in c.proximity_thresholds:
        r += c.proximity_reward * (bool(np.any(t < threshold)) - bool(np.any(o < threshold)))
    return float(r)


def box_distance(point: Any, centres: Any, yaws: Any, half_sizes: Any) -> np.ndarray:
    """Distance (m) from a 3-D ``point`` to each upright box (0 inside): ``centres`` (n, 3), ``yaws``
    (n,) about z (rad), ``half_sizes`` (n, 3); shape (n,)."""
    p = _point("point", point, 3)
    c = np.asarray(centres, dtype=float).reshape(-1, 3)
    yaw = np.asarray(yaws, dtype=float).reshape(-1)
    h = np.asarray(half_sizes, dtype=float).reshape(-1, 3)
    d = p - c
    cos, sin = np.cos(yaw), np.sin(yaw)
    local = np.stack([cos * d[:, 0] + sin * d[:, 1], -sin * d[:, 0] + cos * d[:, 1], d[:, 2]], axis=-1)
    return np.linalg.norm(np.maximum(np.abs(local) - h, 0.0), axis=-1)


def sensor_readings(distances: Any, sensor_range: float) -> np.ndarray:
    """Normalised distance-sensor readings: ``distances / sensor_range`` clipped to [0, 1] (the original's
    min-max normalisation of its sensors' values; 1 reads nothing within range)."""
    r = _positive("sensor_range", sensor_range)
    return np.clip(np.asarray(distances, dtype=float) / r, 0.0, 1.0)


def joint_targets(action: Any, low: Any, high: Any) -> np.ndarray:
    """Joint position targets (rad) of a normalised action: ``low + a * (high - low)`` per joint, ``a`` in
    [0, 1] (0 the joint's low end, 1 its high end); shapes broadcast. A value outside [0, 1] or a
    non-finite one raises :class:`SequentialReachConfigError`; nothing is clipped."""
    a = np.asarray(action, dtype=float)
    lo, hi = np.asarray(low, dtype=float), np.asarray(high, dtype=float)
    if not np.all(np.isfinite(a)) or np.any(a < 0.0) or np.any(a > 1.0):
        raise SequentialReachConfigError(f"action must lie in [0, 1] per joint, got {np.asarray(action).tolist()!r}")
    return lo + a * (hi - lo)


# --------------------------------------------------------------------------------------------------
# placement


@dataclass(frozen=True)
class PlacementConfig:
    """Where the objects go at reset (robot base frame, m, rad).

    Attributes:
        target_region: ``((x_lo, x_hi), (y_lo, y_hi))`` the targets' centres are drawn in (default: in
            front of the arm, within the Panda's reach at table height).
        obstacle_region: the same for the obstacles' centres.
        target_half_size: half the side of a target cube (5 cm cubes).
        obstacle_half_size: ``(x, y, z)`` half sizes of an obstacle box (default a 5 x 5 x 15 cm column,
            three times a target's height, so the hand has to go around or over it; its top stays
            below the hand's start pose).
        n_obstacles: obstacles placed (0 to 2: stage 1 of the curriculum has none).
        min_target_separation: the smallest distance between two targets' centres (default 0.3 m, the
            reward's ``near_radius``: a touch of another target is never a re-touch).
        min_gap: the smallest gap between the bounding circles of any two objects (no overlap, room for
            the hand between them).
        random_yaw: each object turned by a uniform yaw about z (else aligned with the base).
        max_tries: draws allowed for each object in one layout (:func:`sample_layout`).

    ``__post_init__`` checks every field and raises :class:`SequentialReachConfigError` naming it.
    """

    target_region: Rect = ((0.30, 0.68), (-0.35, 0.35))
    obstacle_region: Rect = ((0.35, 0.65), (-0.30, 0.30))
    target_half_size: float = 0.025
    obstacle_half_size: tuple[float, float, float] = (0.025, 0.025, 0.075)
    n_obstacles: int = 2
    min_target_separation: float = 0.3
    min_gap: float = 0.05
    random_yaw: bool = True
    max_tries: int = 1000

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "target_region", _rect("target_region", self.target_region))
        set_(self, "obstacle_region", _rect("obstacle_region", self.obstacle_region))
        set_(self, "target_half_size", _positive("target_half_size", self.target_half_size))
        set_(self, "obstacle_half_size", tuple(float(_positive("obstacle_half_size", v))
                                               for v in _point("obstacle_half_size", self.obstacle_half_size, 3)))
        set_(self, "n_obstacles", integer("n_obstacles", self.n_obstacles, SequentialReachConfigError, 0,
                                          integral_floats=False))
        if self.n_obstacles > len(OBSTACLES):
            raise SequentialReachConfigError(f"n_obstacles must be 0 to {len(OBSTACLES)}, got {self.n_obstacles!r}")
        set_(self, "min_target_separation", _non_negative("min_target_separation", self.min_target_separation))
        set_(self, "min_gap", _non_negative("min_gap", self.min_gap))
        if not isinstance(self.random_yaw, (bool, np.bool_)):
            raise SequentialReachConfigError(f"random_yaw must be True or False, got {self.random_yaw!r}")
        set_(self, "random_yaw", bool(self.random_yaw))
        set_(self, "max_tries", integer("max_tries", self.max_tries, SequentialReachConfigError, 1,
                                        integral_floats=False))

    @property
    def target_radius(self) -> float:
        """Radius of a target's bounding circle (its footprint at any yaw)."""
        return math.sqrt(2.0) * self.target_half_size

    @property
    def obstacle_radius(self) -> float:
        """Radius of an obstacle's bounding circle."""
        return math.hypot(self.obstacle_half_size[0], self.obstacle_half_size[1])

    @property
    def names(self) -> tuple[str, ...]:
        """Every placed object: the targets in loop order, then the obstacles."""
        return LOOP + OBSTACLES[:self.n_obstacles]


@dataclass(frozen=True, eq=False)
class SequentialReachLayout:
    """One episode's placement (base frame, m, rad); read-only arrays, compared by identity.

    Attributes:
        targets: the targets' centres (x, y) in :data:`LOOP` order, shape (3, 2).
        target_yaws: shape (3,).
        obstacles: the obstacles' centres, shape (n, 2).
        obstacle_yaws: shape (n,).
    """

    targets: np.ndarray
    target_yaws: np.ndarray
    obstacles: np.ndarray
    obstacle_yaws: np.ndarray

    def __post_init__(self) -> None:
        for name in ("targets", "target_yaws", "obstacles", "obstacle_yaws"):
            a = np.array(getattr(self, name), dtype=float)
            a.setflags(write=False)
            object.__setattr__(self, name, a)
        object.__setattr__(self, "targets", self.targets.reshape(-1, 2))
        object.__setattr__(self, "obstacles", self.obstacles.reshape(-1, 2))

    def positions(self) -> dict[str, tuple[float, float]]:
        """Each object's centre by name."""
        names = LOOP + OBSTACLES[:len(self.obstacles)]
        return {n: (float(x), float(y)) for n, (x, y) in zip(names, np.concatenate([self.targets, self.obstacles]))}


def _in_rect(p: np.ndarray, rect: Rect) -> bool:
    (x_lo, x_hi), (y_lo, y_hi) = rect
    return bool(x_lo <= p[0] <= x_hi and y_lo <= p[1] <= y_hi)


def _conflict(p: np.ndarray, radius: float, placed: list[tuple[np.ndarray, float, bool]], target: bool,
              config: PlacementConfig) -> str | None:
    """Why ``p`` (a bounding circle of ``radius``) cannot go among ``placed`` objects, or None."""
    for q, r, q_target in placed:
        d = float(np.linalg.norm(p - q))
        if d < radius + r + config.min_gap:
            return f"within {radius + r + config.min_gap:g} m of another object"
        if target and q_target and d < config.min_target_separation:
            return f"within min_target_separation {config.min_target_separation:g} m of another target"
    return None


LAYOUT_RESTARTS = 20
"""Layouts :func:`sample_layout` starts afresh (from the first target) when an object finds no place."""


def _draw_layout(rng: np.random.Generator, c: PlacementConfig) -> tuple[list, list] | tuple[str, Rect]:
    """One try at every object in turn: ``(centres, yaws)``, or ``(name, region)`` of the first object that
    found no place in ``max_tries`` draws (a ``str`` first)."""
    placed: list[tuple[np.ndarray, float, bool]] = []
    centres, yaws = [], []
    for name in c.names:
        target = name in LOOP
        region, radius = (c.target_region, c.target_radius) if target else (c.obstacle_region, c.obstacle_radius)
        (x_lo, x_hi), (y_lo, y_hi) = region
        for _ in range(c.max_tries):
            yaw = float(rng.uniform(-math.pi, math.pi)) if c.random_yaw else 0.0
            p = rng.uniform((x_lo, y_lo), (x_hi, y_hi))
            if _conflict(p, radius, placed, target, c) is None:
                break
        else:
            return name, region
        placed.append((p, radius, target))
        centres.append(p)
        yaws.append(yaw)
    return centres, yaws


def sample_layout(rng: np.random.Generator, config: PlacementConfig | None = None) -> SequentialReachLayout:
    """One episode's placement by rejection sampling, every draw from ``rng`` (so a seed fixes it).

    The targets first (green, red, blue), uniform in ``target_region``, each at least
    ``min_target_separation`` from the targets before it; then ``n_obstacles`` obstacles, uniform in
    ``obstacle_region``. No two objects' bounding circles come closer than ``min_gap``. Each object gets
    a uniform yaw with ``random_yaw`` (drawn before its position). When ``max_tries`` draws of one object
    are all rejected (the objects before it left no room), the layout starts again from the first target,
    up to :data:`LAYOUT_RESTARTS` times; then :class:`SequentialReachSamplingError`.
    """
    if not isinstance(rng, np.random.Generator):
        raise SequentialReachConfigError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
    c = config if config is not None else PlacementConfig()
    for _ in range(LAYOUT_RESTARTS):
        drawn = _draw_layout(rng, c)
        if not isinstance(drawn[0], str):
            break
    else:
        name, region = drawn
        raise SequentialReachSamplingError(
            f"no place for {name} in {c.max_tries} tries ({LAYOUT_RESTARTS} layouts): region {region}, "
            f"min_target_separation {c.min_target_separation:g} m, min_gap {c.min_gap:g} m; use larger regions "
            f"or smaller separations")
    centres, yaws = drawn
    n = len(LOOP)
    return SequentialReachLayout(targets=np.array(centres[:n]), target_yaws=np.array(yaws[:n]),
                                 obstacles=np.array(centres[n:]).reshape(-1, 2), obstacle_yaws=np.array(yaws[n:]))


def fixed_layout(positions: Mapping[str, Any], config: PlacementConfig | None = None) -> SequentialReachLayout:
    """The layout of given centres (base frame, m): ``positions`` maps every object of ``config.names``
    (the targets and the ``n_obstacles`` obstacles) to ``(x, y)``; yaws are 0. The same rules as
    :func:`sample_layout` (separations, no overlap; not the regions) are checked, and a breach raises
    :class:`SequentialReachConfigError` naming the object."""
    c = config if config is not None else PlacementConfig()
    if not isinstance(positions, Mapping):
        raise SequentialReachConfigError(f"positions must map object names to (x, y), got {positions!r}")
    needed = c.names
    missing = [n for n in needed if n not in positions]
    extra = sorted(set(positions) - set(LOOP + OBSTACLES))
    if missing or extra:
        raise SequentialReachConfigError(f"positions must name exactly {', '.join(needed)} (missing: "
                                         f"{', '.join(missing) or 'none'}; unknown: {', '.join(extra) or 'none'})")
    placed: list[tuple[np.ndarray, float, bool]] = []
    for name in needed:
        p = _point(f"positions[{name!r}]", positions[name])
        target = name in LOOP
        why = _conflict(p, c.target_radius if target else c.obstacle_radius, placed, target, c)
        if why is not None:
            raise SequentialReachConfigError(f"positions[{name!r}]: {tuple(p.tolist())} is {why}")
        placed.append((p, c.target_radius if target else c.obstacle_radius, target))
    n = len(LOOP)
    centres = np.array([p for p, _, _ in placed])
    return SequentialReachLayout(targets=centres[:n], target_yaws=np.zeros(n), obstacles=centres[n:].reshape(-1, 2),
                                 obstacle_yaws=np.zeros(len(centres) - n))


# --------------------------------------------------------------------------------------------------
# evaluation


def episode_metrics(infos: Sequence[Mapping[str, Any]]) -> dict[str, float]:
    """One episode's metrics from its step infos (the env's ``info`` of every step, in order).

    ``cycles`` and ``clean_cycles`` (green → red → blue → green cycles completed, and those without an
    obstacle contact), ``target_touches`` (target touches, in order or not), ``targets_found``
    (distinct targets touched, 0 to 3), ``obstacle_contacts`` (obstacle touches) and ``obstacle_contact``
    (1.0 when there was any), ``steps``. {} unless every step's info has ``cycles``.
    """
    if not infos or not all("cycles" in i for i in infos):
        return {}
    last = infos[-1]
    contacts = float(last["obstacle_contacts"])
    return {"cycles": float(last["cycles"]), "clean_cycles": float(last["clean_cycles"]),
            "target_touches": float(len(last["touch_sequence"])), "targets_found": float(last["targets_found"]),
            "obstacle_contacts": contacts, "obstacle_contact": float(contacts > 0), "steps": float(len(infos))}


def _mean(values: list[float]) -> float:
    return float(np.mean(values)) if values else float("nan")


def summarise_metrics(per_episode: Sequence[Mapping[str, float]], successes: Sequence[bool]) -> dict[str, float]:
    """Metrics over episodes, from :func:`episode_metrics` of each and whether each succeeded ({} when
    no episode has any): ``cycles_mean`` and ``clean_cycles_mean`` (per episode), ``cycle_rate`` (episodes
    with at least one cycle), ``obstacle_contact_rate`` (episodes with an obstacle contact),
    ``obstacle_contacts_mean`` and ``targets_found_mean``. The success rate (a clean cycle) is the
    evaluation's own field; ``successes`` is checked for length only."""
    if len(per_episode) != len(successes):
        raise SequentialReachConfigError(f"successes must have one entry per episode ({len(per_episode)}), "
                                         f"got {len(successes)}")
    eps = [m for m in per_episode if "cycles" in m]
    if not eps:
        return {}
    return {"cycles_mean": _mean([m["cycles"] for m in eps]),
            "clean_cycles_mean": _mean([m["clean_cycles"] for m in eps]),
            "cycle_rate": _mean([float(m["cycles"] > 0) for m in eps]),
            "obstacle_contact_rate": _mean([m["obstacle_contact"] for m in eps]),
            "obstacle_contacts_mean": _mean([m["obstacle_contacts"] for m in eps]),
            "targets_found_mean": _mean([m["targets_found"] for m in eps])}


SEQUENTIAL_REACH_METRIC_FORMATS: dict[str, tuple] = {
    "cycles": ("cycles", ".0f"),
    "clean_cycles": ("clean cycles", ".0f"),
    "target_touches": ("target touches", ".0f"),
    "targets_found": ("targets found", ".0f"),
    "obstacle_contacts": ("obstacle contacts", ".0f"),
    "obstacle_contact": ("obstacle touched", "flag"),
    "steps": ("steps", ".0f"),
    "cycles_mean": ("cycles per episode", ".2f"),
    "clean_cycles_mean": ("clean cycles per episode", ".2f"),
    "cycle_rate": ("episodes with a cycle", ".0%"),
    "obstacle_contact_rate": ("obstacle-contact rate", ".0%"),
    "obstacle_contacts_mean": ("obstacle contacts per episode", ".2f"),
    "targets_found_mean": ("targets found", ".2f"),
}
"""How the metrics of :func:`episode_metrics` and :func:`summarise_metrics` print
(``SequentialReach.metric_formats``): key -> ``(label, format spec[, scale[, unit]])``."""
