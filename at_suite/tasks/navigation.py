"""Navigation: pure task logic of a differential-drive robot driving to a goal among box obstacles.

Everything here is numpy on 2-D points in the **world frame** of the arena (metres, radians; the arena's
centre is the origin, x and y along its walls); nothing imports a simulator. The robosuite environment
``Navigation`` (:mod:`at_suite.envs.navigation`) builds on it.

- The command: an action in [-1, 1]² maps to a forward speed ``v = (a[0] + 1) / 2 * v_max`` (never
  backwards: the lidar sees only the front) and a turn rate ``w = a[1] * w_max``
  (:func:`decode_action`, its inverse :func:`encode_action`); :func:`wheel_speeds` gives the wheel
  rates of that command by differential-drive kinematics.
- The goal in polar coordinates relative to the robot: its distance and the heading difference,
  wrapped to [-π, π] (:func:`goal_polar`, :func:`wrap_angle`).
- The lidar's ray directions (:func:`ray_angles`: index 0 rightmost, the last one leftmost) and the
  collision check on its readings (:func:`range_collision`).
- The reward (:func:`navigation_reward`): ``+GOAL_REWARD`` on reaching the goal, ``-COLLISION_PENALTY``
  on a collision, else ``v/2 - |w|/2 - r3(min_range)/2`` with :func:`r3`.
- The arena and its episode layout: :class:`NavigationConfig` (frozen, checked at construction) and
  :func:`sample_layout` (start pose, goal, then the box obstacles, by rejection sampling from a passed
  ``numpy.random.Generator`` with a bounded number of tries), with :func:`box_distance` (point to
  oriented box).
- Evaluation: :func:`episode_metrics` (one episode's step infos) and :func:`summarise_metrics` (over
  episodes), the Navigation env's evaluation hooks, and how they print (:data:`NAVIGATION_METRIC_FORMATS`).

Argument errors raise :class:`NavigationConfigError` (a :class:`~at_suite.errors.ConfigError`: the
message starts with the argument's name); a layout rejection sampling cannot find raises
:class:`NavigationSamplingError`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import partial
from typing import Any

import numpy as np

from ..checks import finite_array, integer, is_real, non_negative, positive, real
from ..errors import ATSuiteError, ConfigError

__all__ = [
    "COLLISION_PENALTY",
    "GOAL_RADIUS",
    "GOAL_REWARD",
    "PROXIMITY_RANGE",
    "PROXIMITY_WEIGHT",
    "SPEED_WEIGHT",
    "TURN_WEIGHT",
    "NavigationConfig",
    "NavigationConfigError",
    "NavigationLayout",
    "NAVIGATION_METRIC_FORMATS",
    "NavigationSamplingError",
    "box_distance",
    "decode_action",
    "encode_action",
    "episode_metrics",
    "goal_polar",
    "navigation_reward",
    "r3",
    "range_collision",
    "ray_angles",
    "sample_layout",
    "summarise_metrics",
    "wheel_speeds",
    "wrap_angle",
]

GOAL_REWARD = 100.0
"""Reward of the step that reaches the goal (the original's +100)."""

COLLISION_PENALTY = 100.0
"""Penalty of the step that collides: its reward is ``-COLLISION_PENALTY`` (the original's -100)."""

GOAL_RADIUS = 0.3
"""The goal is reached when the robot's centre is closer than this (m; the original's 0.3 m)."""

PROXIMITY_RANGE = 1.0
""":func:`r3` is positive for a minimum range below this (m): ``r3(x) = 1 - x`` for ``x < 1``."""

SPEED_WEIGHT = 0.5
"""Weight of the forward speed ``v`` (m/s) in the step reward (the original's ``v/2``)."""

TURN_WEIGHT = 0.5
"""Weight of the turn rate ``|w|`` (rad/s) in the step reward (the original's ``-|w|/2``)."""

PROXIMITY_WEIGHT = 0.5
"""Weight of :func:`r3` of the minimum range in the step reward (the original's ``-r3/2``)."""


class NavigationConfigError(ConfigError):
    """An invalid Navigation configuration field or function argument (the message starts with its name)."""


class NavigationSamplingError(ATSuiteError, RuntimeError):
    """Rejection sampling found no episode layout (the arena is too crowded for its clearances); a
    :class:`RuntimeError`, as :class:`~at_suite.tasks.push.PushSamplingError`: the arguments are valid, the
    draws all failed."""


# --------------------------------------------------------------------------------------------------
# argument checks


_real = partial(real, error=NavigationConfigError)
_positive = partial(positive, error=NavigationConfigError)
_non_negative = partial(non_negative, error=NavigationConfigError)


def _count(name: str, value: Any, minimum: int) -> int:
    return integer(name, value, NavigationConfigError, minimum, integral_floats=False,
                   message="{name} must be an integer >= {minimum}, got {value!r}")


def _pair(name: str, value: Any, check=_positive) -> tuple[float, float]:
    try:
        a, b = value
    except (TypeError, ValueError):
        raise NavigationConfigError(f"{name} must be a pair (x, y) in metres, got {value!r}") from None
    return check(f"{name} x", a), check(f"{name} y", b)


def _array(name: str, value: Any, last: int | None = None) -> np.ndarray:
    """``value`` as a finite float array (of shape (..., last) when ``last`` is given)."""
    return finite_array(name, value, NavigationConfigError, last)


def _out(a: Any) -> Any:
    """A 0-d result as a Python scalar, anything else as it is."""
    a = np.asarray(a)
    return a.item() if a.ndim == 0 else a


# --------------------------------------------------------------------------------------------------
# command, kinematics, goal


def decode_action(action: Any, v_max: float, w_max: float) -> tuple[Any, Any]:
    """``(v, w)`` of a normalised action in [-1, 1]²: ``v = (a[0] + 1) / 2 * v_max`` (m/s, in
    [0, v_max]) and ``w = a[1] * w_max`` (rad/s, in [-w_max, w_max]).

    ``action`` has shape (2,) (floats returned) or (..., 2) (arrays returned); values outside [-1, 1]
    are clipped into it first (an exploring policy's noise may leave the box). A non-finite entry
    raises :class:`NavigationConfigError`.
    """
    vm, wm = _positive("v_max", v_max), _positive("w_max", w_max)
    if isinstance(action, np.ndarray) and action.shape == (2,) and action.dtype.kind == "f":  # one step's action
        a0, a1 = float(action[0]), float(action[1])
        if math.isfinite(a0) and math.isfinite(a1):
            a0, a1 = min(max(a0, -1.0), 1.0), min(max(a1, -1.0), 1.0)
            return (a0 + 1.0) / 2.0 * vm, a1 * wm
    a = np.clip(_array("action", action, 2), -1.0, 1.0)
    if a.shape == (2,):
        return (float(a[0]) + 1.0) / 2.0 * vm, float(a[1]) * wm
    return (a[..., 0] + 1.0) / 2.0 * vm, a[..., 1] * wm


def encode_action(v: Any, w: Any, v_max: float, w_max: float) -> np.ndarray:
    """The normalised action of the command ``(v, w)``, shape (..., 2): the inverse of
    :func:`decode_action` (``v`` clipped to [0, v_max], ``w`` to [-w_max, w_max])."""
    vm, wm = _positive("v_max", v_max), _positive("w_max", w_max)
    v = np.clip(_array("v", v), 0.0, vm)
    w = np.clip(_array("w", w), -wm, wm)
    v, w = np.broadcast_arrays(v, w)
    return np.stack([2.0 * v / vm - 1.0, w / wm], axis=-1)


def wheel_speeds(v: Any, w: Any, wheel_radius: float, track: float) -> tuple[Any, Any]:
    """``(left, right)`` wheel rates (rad/s) of the command ``(v, w)`` of a differential drive:
    ``(v ∓ w * track / 2) / wheel_radius`` (``track``: the distance between the wheels, m)."""
    r, b = _positive("wheel_radius", wheel_radius), _positive("track", track)
    if is_real(v) and is_real(w):
        v, w = _real("v", v), _real("w", w)
        return (v - w * b / 2.0) / r, (v + w * b / 2.0) / r
    v, w = _array("v", v), _array("w", w)
    return _out((v - w * b / 2.0) / r), _out((v + w * b / 2.0) / r)


def wrap_angle(angle: Any) -> Any:
    """``angle`` (rad) wrapped to [-π, π)."""
    a = _array("angle", angle)
    return _out(np.mod(a + math.pi, 2.0 * math.pi) - math.pi)


def goal_polar(robot_xy: Any, robot_yaw: Any, goal_xy: Any) -> tuple[Any, Any]:
    """The goal relative to the robot, in polar coordinates: ``(distance, heading)``.

    ``distance`` (m) from the robot's centre ``robot_xy`` to ``goal_xy``; ``heading`` (rad, in [-π, π))
    the angle of the goal's direction minus the robot's yaw ``robot_yaw`` (positive: the goal lies to
    the left). Shapes broadcast: points (..., 2) and yaws (...); one robot gives floats.
    """
    if type(robot_yaw) is float and len(robot_xy) == 2 and len(goal_xy) == 2:  # one robot: the env's step
        dx, dy = float(goal_xy[0]) - float(robot_xy[0]), float(goal_xy[1]) - float(robot_xy[1])
        if math.isfinite(dx) and math.isfinite(dy) and math.isfinite(robot_yaw):
            heading = (math.atan2(dy, dx) - robot_yaw + math.pi) % (2.0 * math.pi) - math.pi
            return math.hypot(dx, dy), heading
    p = _array("robot_xy", robot_xy, 2)
    g = _array("goal_xy", goal_xy, 2)
    yaw = _array("robot_yaw", robot_yaw)
    d = g - p
    distance = np.hypot(d[..., 0], d[..., 1])
    heading = wrap_angle(np.arctan2(d[..., 1], d[..., 0]) - yaw)
    return _out(distance), _out(heading)


def ray_angles(n_rays: int, fov: float = math.pi) -> np.ndarray:
    """Directions (rad, robot frame, 0 = straight ahead, positive to the left) of ``n_rays`` rays over
    the front ``fov``: the centres of ``n_rays`` equal sectors, index 0 rightmost (``-fov/2 +
    fov/(2 n)``), the last one leftmost."""
    n = _count("n_rays", n_rays, 1)
    f = _positive("fov", fov)
    return -f / 2.0 + (np.arange(n) + 0.5) * f / n


# --------------------------------------------------------------------------------------------------
# collision and reward


def range_collision(ranges: Any, collision_distance: float) -> Any:
    """Whether the smallest of ``ranges`` (m, last axis) is below ``collision_distance`` (m): a bool
    for one scan (shape (n,)), a bool array for several (shape (..., n))."""
    r = _array("ranges", ranges)
    if r.ndim == 0 or r.shape[-1] == 0:
        raise NavigationConfigError(f"ranges must have shape (..., n) with n >= 1, got shape {r.shape}")
    cd = _non_negative("collision_distance", collision_distance)
    return _out(r.min(axis=-1) < cd)


def r3(min_range: Any, proximity_range: float = PROXIMITY_RANGE) -> Any:
    """The proximity penalty of the step reward: ``proximity_range - x`` for a minimum range ``x``
    below ``proximity_range`` (default 1 m, so ``1 - x``), else 0."""
    x = _array("min_range", min_range)
    near = _positive("proximity_range", proximity_range)
    return _out(np.where(x < near, near - x, 0.0))


def navigation_reward(v: Any, w: Any, min_range: Any, *, reached: Any = False, collided: Any = False,
                      goal_reward: float = GOAL_REWARD, collision_penalty: float = COLLISION_PENALTY,
                      speed_weight: float = SPEED_WEIGHT, turn_weight: float = TURN_WEIGHT,
                      proximity_weight: float = PROXIMITY_WEIGHT,
                      proximity_range: float = PROXIMITY_RANGE) -> Any:
    """The step reward: ``goal_reward`` where ``reached``, else ``-collision_penalty`` where
    ``collided``, else ``speed_weight * v - turn_weight * |w| - proximity_weight * r3(min_range)``.

    ``v`` (m/s) and ``w`` (rad/s) are the step's command, ``min_range`` (m) the smallest lidar reading
    after it. The defaults are the original's: +100, -100 and ``v/2 - |w|/2 - r3(min_range)/2``; reaching
    the goal wins over a collision in the same step, as there. Scalars give a float, arrays (broadcast)
    an array.
    """
    goal = _non_negative("goal_reward", goal_reward)
    penalty = _non_negative("collision_penalty", collision_penalty)
    ks, kt, kp = (_non_negative("speed_weight", speed_weight), _non_negative("turn_weight", turn_weight),
                  _non_negative("proximity_weight", proximity_weight))
    near = _positive("proximity_range", proximity_range)
    flags = all(isinstance(x, (bool, np.bool_)) for x in (reached, collided))
    if flags and all(is_real(x) for x in (v, w, min_range)):
        v, w, x = _real("v", v), _real("w", w), _real("min_range", min_range)  # one step: plain floats
        if reached:
            return goal
        if collided:
            return -penalty
        return ks * v - kt * abs(w) - kp * (near - x if x < near else 0.0)
    v, w = _array("v", v), _array("w", w)
    step = ks * v - kt * np.abs(w) - kp * r3(min_range, near)
    out = np.where(np.asarray(collided, dtype=bool), -penalty, step)
    out = np.where(np.asarray(reached, dtype=bool), goal, out)
    return _out(out)


# --------------------------------------------------------------------------------------------------
# arena and layout


def _sizes(value: Any) -> tuple[tuple[float, float], ...]:
    try:
        items = list(value)
    except TypeError:
        items = None
    if not items:
        raise NavigationConfigError(f"obstacle_sizes must be a non-empty sequence of (x, y) side lengths in "
                                    f"metres, got {value!r}")
    return tuple(_pair(f"obstacle_sizes[{i}]", s) for i, s in enumerate(items))


@dataclass(frozen=True)
class NavigationConfig:
    """The arena, the robot's footprint and sensing, the command limits and the reset sampling (m, rad).

    Attributes:
        arena_size: ``(x, y)`` extents of the walled floor inside the walls (the original's room is
            about 10 m × 10 m); the arena's centre is the world origin.
        wall_thickness, wall_height: the four walls' thickness and height.
        n_obstacles: number of box obstacles, repositioned at every reset (0: an empty room).
        obstacle_sizes: ``(x, y)`` side lengths of the obstacles, used in turn (obstacle ``i`` has size
            ``obstacle_sizes[i % len]``).
        obstacle_height: the obstacles' height (above the lidar, so the rays see them).
        obstacle_gap: the smallest distance between two obstacles' bounding circles and between an
            obstacle's bounding box and a wall, so that there is always a passage (default 0.8 m: more
            than twice ``collision_distance``, 0.6 m: the lidar sits at the robot's centre, so the robot
            in the middle of the narrowest passage reads 0.4 m to each side, no collision, with its rim
            0.22 m from each side).
        random_yaw: obstacles turned by a uniform yaw (else aligned with the walls).
        robot_radius: radius of the robot's round footprint.
        n_rays: lidar rays over the front ``fov`` (:func:`ray_angles`; the original's 20 over 180°).
        fov: the lidar's field of view.
        max_range: the lidar reads at most this (no hit within it reads ``max_range``; the original's
            10 m).
        collision_distance: a collision is a lidar reading below this (and any contact of the robot
            with a wall or an obstacle).
        goal_radius: the goal is reached closer than this (the original's 0.3 m).
        v_max, w_max: the command's largest forward speed (m/s) and turn rate (rad/s); the original's
            1 m/s and 1 rad/s.
        start_clearance: the start position keeps at least this from every wall and obstacle (more
            than ``collision_distance`` and ``robot_radius``, so no episode starts in a collision).
        goal_clearance: the goal keeps at least this from every wall and obstacle.
        min_goal_distance: the goal lies at least this far from the start (more than ``goal_radius``,
            so no episode starts solved).
        max_tries: rejection-sampling draws allowed for each of the start, the goal and every
            obstacle before :class:`NavigationSamplingError`.

    ``__post_init__`` checks every field and raises :class:`NavigationConfigError` naming it; pairs
    are stored as tuples of floats.
    """

    arena_size: tuple[float, float] = (10.0, 10.0)
    wall_thickness: float = 0.1
    wall_height: float = 0.5
    n_obstacles: int = 8
    obstacle_sizes: tuple[tuple[float, float], ...] = ((0.6, 0.6), (1.0, 0.5), (0.8, 0.8), (1.6, 0.3))
    obstacle_height: float = 0.5
    obstacle_gap: float = 0.8
    random_yaw: bool = True
    robot_radius: float = 0.18
    n_rays: int = 20
    fov: float = math.pi
    max_range: float = 10.0
    collision_distance: float = 0.3
    goal_radius: float = GOAL_RADIUS
    v_max: float = 1.0
    w_max: float = 1.0
    start_clearance: float = 0.6
    goal_clearance: float = 0.5
    min_goal_distance: float = 1.0
    max_tries: int = 1000

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "arena_size", _pair("arena_size", self.arena_size))
        for name in ("wall_thickness", "wall_height", "obstacle_height", "robot_radius", "max_range",
                     "goal_radius", "v_max", "w_max", "start_clearance", "goal_clearance", "min_goal_distance"):
            set_(self, name, _positive(name, getattr(self, name)))
        for name in ("obstacle_gap", "collision_distance"):
            set_(self, name, _non_negative(name, getattr(self, name)))
        set_(self, "n_obstacles", _count("n_obstacles", self.n_obstacles, 0))
        set_(self, "n_rays", _count("n_rays", self.n_rays, 1))
        set_(self, "max_tries", _count("max_tries", self.max_tries, 1))
        fov = _positive("fov", self.fov)
        if fov > 2.0 * math.pi:
            raise NavigationConfigError(f"fov must be in (0, 2π] rad, got {self.fov!r}")
        set_(self, "fov", fov)
        if not isinstance(self.random_yaw, (bool, np.bool_)):
            raise NavigationConfigError(f"random_yaw must be True or False, got {self.random_yaw!r}")
        set_(self, "random_yaw", bool(self.random_yaw))
        set_(self, "obstacle_sizes", _sizes(self.obstacle_sizes))
        half = min(self.arena_size) / 2.0
        for i, (sx, sy) in enumerate(self.obstacle_sizes[:self.n_obstacles]):  # the sizes in use
            if math.hypot(sx, sy) / 2.0 + self.obstacle_gap > half:
                raise NavigationConfigError(
                    f"obstacle_sizes[{i}] ({sx:g} x {sy:g} m) with obstacle_gap {self.obstacle_gap:g} m does not "
                    f"fit the arena {self.arena_size[0]:g} x {self.arena_size[1]:g} m")
        if self.max_range <= self.collision_distance:
            raise NavigationConfigError(f"max_range must be > collision_distance ({self.collision_distance:g} m), "
                                        f"got {self.max_range!r}")
        least = max(self.collision_distance, self.robot_radius)
        if self.start_clearance <= least:
            raise NavigationConfigError(f"start_clearance must be > collision_distance and robot_radius "
                                        f"({least:g} m), got {self.start_clearance!r}")
        if self.min_goal_distance <= self.goal_radius:
            raise NavigationConfigError(f"min_goal_distance must be > goal_radius ({self.goal_radius:g} m), "
                                        f"got {self.min_goal_distance!r}")
        for name in ("start_clearance", "goal_clearance"):
            if getattr(self, name) >= half:
                raise NavigationConfigError(f"{name} must be < half the arena's smaller side ({half:g} m), "
                                            f"got {getattr(self, name)!r}")

    @property
    def half_extents(self) -> np.ndarray:
        """Half the arena's ``(x, y)`` extents: the walls' inner faces are at ``±half_extents``."""
        return np.array(self.arena_size) / 2.0

    @property
    def diagonal(self) -> float:
        """The arena's diagonal: the largest distance between two points on its floor."""
        return math.hypot(*self.arena_size)

    @property
    def obstacle_half_sizes(self) -> np.ndarray:
        """Half side lengths of every obstacle, shape (n_obstacles, 2)."""
        sizes = np.array(self.obstacle_sizes)
        return sizes[np.arange(self.n_obstacles) % len(sizes)] / 2.0


@dataclass(frozen=True, eq=False)
class NavigationLayout:
    """One episode's layout (world frame, m, rad); read-only arrays, compared by identity.

    Attributes:
        start: the robot's start position, shape (2,).
        start_yaw: the robot's start heading (rad, [-π, π)).
        goal: the goal, shape (2,).
        obstacle_centres: shape (n, 2).
        obstacle_yaws: shape (n,).
        obstacle_half_sizes: shape (n, 2).
    """

    start: np.ndarray
    start_yaw: float
    goal: np.ndarray
    obstacle_centres: np.ndarray
    obstacle_yaws: np.ndarray
    obstacle_half_sizes: np.ndarray

    def __post_init__(self) -> None:
        for name in ("start", "goal", "obstacle_centres", "obstacle_yaws", "obstacle_half_sizes"):
            a = np.array(getattr(self, name), dtype=float)
            a.setflags(write=False)
            object.__setattr__(self, name, a)
        object.__setattr__(self, "start_yaw", float(self.start_yaw))

    def clearance(self, points: Any) -> Any:
        """Distance of each point (shape (..., 2)) to the nearest obstacle (inf without obstacles)."""
        d = box_distance(points, self.obstacle_centres, self.obstacle_yaws, self.obstacle_half_sizes)
        return _out(d.min(axis=-1) if d.shape[-1] else np.full(d.shape[:-1], np.inf))


def box_distance(points: Any, centres: Any, yaws: Any, half_sizes: Any) -> np.ndarray:
    """Distance (m) of each point to each oriented box (0 inside): shape ``points.shape[:-1] + (n,)``.

    ``points`` (..., 2); the boxes: ``centres`` (n, 2), ``yaws`` (n,) (rad) and ``half_sizes`` (n, 2).
    """
    return _box_distance(_array("points", points, 2), _array("centres", centres).reshape(-1, 2),
                         _array("yaws", yaws).reshape(-1), _array("half_sizes", half_sizes).reshape(-1, 2))


def _box_distance(points: np.ndarray, centres: np.ndarray, yaw: np.ndarray, h: np.ndarray) -> np.ndarray:
    """:func:`box_distance` of checked float arrays: points (..., 2), boxes (n, 2), (n,), (n, 2)."""
    d = points[..., None, :] - centres
    cos, sin = np.cos(yaw), np.sin(yaw)
    local = np.stack([cos * d[..., 0] + sin * d[..., 1], -sin * d[..., 0] + cos * d[..., 1]], axis=-1)
    outside = np.maximum(np.abs(local) - h, 0.0)
    return np.hypot(outside[..., 0], outside[..., 1])


SAMPLE_BATCH = 16
"""Candidates :func:`sample_layout` draws at once (each counts as one try; the first accepted one is kept)."""


def _too_crowded(what: str, config: NavigationConfig, extra: str = "") -> NavigationSamplingError:
    return NavigationSamplingError(
        f"no {what} in {config.max_tries} tries: the arena ({config.arena_size[0]:g} x {config.arena_size[1]:g} m, "
        f"{config.n_obstacles} obstacles{extra}) is too crowded; use fewer or smaller obstacles, a smaller "
        f"obstacle_gap or clearance, or more max_tries")


def _first_accepted(rng: np.random.Generator, config: NavigationConfig, draw, accept, what: str, extra: str = ""):
    """The first candidate of ``draw(rng, k)`` (a batch of ``k``) that ``accept`` (a bool per candidate)
    keeps, within ``config.max_tries`` candidates, else :class:`NavigationSamplingError`."""
    left = config.max_tries
    while left > 0:
        k = min(SAMPLE_BATCH, left)
        batch = draw(rng, k)
        ok = np.flatnonzero(accept(batch))
        if len(ok):
            return tuple(b[ok[0]] for b in batch)
        left -= k
    raise _too_crowded(what, config, extra)


def sample_layout(rng: np.random.Generator, config: NavigationConfig | None = None) -> NavigationLayout:
    """One episode's layout by rejection sampling, every draw from ``rng`` (so a seed fixes it).

    In order: the start position, uniform on the floor at least ``start_clearance`` from the walls,
    and a uniform start yaw; the goal, at least ``goal_clearance`` from the walls and
    ``min_goal_distance`` from the start; then each obstacle (its yaw, uniform with ``random_yaw``, then
    its centre), kept when its bounding box lies ``obstacle_gap`` inside the walls, its bounding circle
    keeps ``obstacle_gap`` from every obstacle placed before, and it keeps ``start_clearance`` from the
    start and ``goal_clearance`` from the goal. Neither the start nor the goal is ever inside or near
    an obstacle.

    Raises :class:`NavigationSamplingError` when ``config.max_tries`` draws of the start, the goal or an
    obstacle are all rejected, naming it and the arena.
    """
    if not isinstance(rng, np.random.Generator):
        raise NavigationConfigError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
    if config is None:
        config = NavigationConfig()
    elif not isinstance(config, NavigationConfig):
        raise NavigationConfigError(f"config must be a NavigationConfig, got {type(config).__name__}")
    half = config.half_extents
    (start,) = _first_accepted(rng, config, lambda g, k: (g.uniform(-half + config.start_clearance,
                                                                     half - config.start_clearance, (k, 2)),),
                               lambda b: np.ones(len(b[0]), dtype=bool), "start position")
    start_yaw = float(rng.uniform(-math.pi, math.pi))
    (goal,) = _first_accepted(rng, config, lambda g, k: (g.uniform(-half + config.goal_clearance,
                                                                    half - config.goal_clearance, (k, 2)),),
                              lambda b: np.hypot(*(b[0] - start).T) >= config.min_goal_distance, "goal")
    halves = config.obstacle_half_sizes
    radii = np.hypot(halves[:, 0], halves[:, 1])
    centres, yaws = np.zeros((config.n_obstacles, 2)), np.zeros(config.n_obstacles)
    keep = np.array([start, goal])
    keep_clear = np.array([config.start_clearance, config.goal_clearance])
    gap = config.obstacle_gap
    for i in range(config.n_obstacles):
        h = halves[i]

        def draw(g: np.random.Generator, k: int, h: np.ndarray = h) -> tuple[np.ndarray, np.ndarray]:
            yaw = g.uniform(-math.pi, math.pi, k) if config.random_yaw else np.zeros(k)
            c, s = np.abs(np.cos(yaw)), np.abs(np.sin(yaw))
            extent = np.stack([c * h[0] + s * h[1], s * h[0] + c * h[1]], axis=-1)  # the turned box's half extents
            return g.uniform(-half + extent + gap, half - extent - gap), yaw

        def accept(batch: tuple[np.ndarray, np.ndarray], i: int = i, h: np.ndarray = h) -> np.ndarray:
            xy, yaw = batch
            ok = np.all(_box_distance(keep, xy, yaw, np.broadcast_to(h, xy.shape)) >= keep_clear[:, None], axis=0)
            if i:
                apart = np.linalg.norm(xy[:, None, :] - centres[None, :i], axis=-1)
                ok &= np.all(apart >= radii[:i] + radii[i] + gap, axis=1)
            return ok

        centres[i], yaws[i] = _first_accepted(rng, config, draw, accept,
                                              f"place for obstacle {i} ({2 * h[0]:g} x {2 * h[1]:g} m)",
                                              f", obstacle_gap {gap:g} m")
    return NavigationLayout(start=start, start_yaw=start_yaw, goal=goal, obstacle_centres=centres,
                            obstacle_yaws=yaws, obstacle_half_sizes=halves)


# --------------------------------------------------------------------------------------------------
# evaluation


def _first(infos: Sequence[Mapping[str, Any]], key: str) -> int | None:
    return next((i for i, info in enumerate(infos) if info.get(key)), None)


def episode_metrics(infos: Sequence[Mapping[str, Any]]) -> dict[str, float]:
    """One episode's metrics from its step infos (the env's ``info`` of every step, in order).

    ``success`` (1.0 when the goal was reached), ``collision`` (1.0 when the robot collided before
    reaching the goal; a collision in the step that reaches the goal counts as success, as in the
    reward), ``timeout`` (1.0 when it did neither), ``steps`` (steps taken), ``path_length`` (m
    driven), ``start_distance`` (m, the start-goal straight line) and ``path_ratio`` (``path_length /
    start_distance``; an episode that succeeds ends within ``goal_radius`` of the goal, so a straight
    drive has a ratio a little below 1). An episode with no step gives zeros and a NaN ratio.
    """
    if not infos:
        return {"success": 0.0, "collision": 0.0, "timeout": 0.0, "steps": 0.0, "path_length": 0.0,
                "start_distance": float("nan"), "path_ratio": float("nan")}
    first_success, first_collision = _first(infos, "is_success"), _first(infos, "collision")
    success = first_success is not None
    collision = first_collision is not None and (first_success is None or first_collision < first_success)
    if collision:
        success = False
    last = infos[-1]
    path, start = float(last.get("path_length", float("nan"))), float(last.get("start_distance", float("nan")))
    return {
        "success": float(success),
        "collision": float(collision),
        "timeout": float(not success and not collision),
        "steps": float(len(infos)),
        "path_length": path,
        "start_distance": start,
        "path_ratio": path / start if start > 0 else float("nan"),
    }


def _mean(values: list[float]) -> float:
    return float(np.mean(values)) if values else float("nan")


def summarise_metrics(per_episode: Sequence[Mapping[str, float]], successes: Sequence[bool]) -> dict[str, float]:
    """Metrics over episodes, from :func:`episode_metrics` of each and whether each succeeded.

    ``collision_rate`` and ``timeout_rate`` (fractions of the episodes), ``mean_steps_to_goal`` and
    ``mean_path_ratio`` (path length over the start-goal straight line) over the successful episodes
    (NaN when none succeeded). No episode gives NaN rates.
    """
    if len(per_episode) != len(successes):
        raise NavigationConfigError(f"successes must have one entry per episode ({len(per_episode)}), "
                                    f"got {len(successes)}")
    n = len(per_episode)
    won = [m for m, s in zip(per_episode, successes) if s]
    return {
        "collision_rate": sum(m["collision"] for m in per_episode) / n if n else float("nan"),
        "timeout_rate": sum(m["timeout"] for m in per_episode) / n if n else float("nan"),
        "mean_steps_to_goal": _mean([m["steps"] for m in won]),
        "mean_path_ratio": _mean([m["path_ratio"] for m in won]),
    }


NAVIGATION_METRIC_FORMATS: dict[str, tuple] = {
    "success": ("goal reached", "flag"),
    "collision": ("collision", "flag"),
    "timeout": ("timeout", "flag"),
    "steps": ("steps", ".0f"),
    "path_length": ("path", ".2f", 1.0, " m"),
    "start_distance": ("straight line", ".2f", 1.0, " m"),
    "path_ratio": ("path ratio", ".2f"),
    "collision_rate": ("collision rate", ".0%"),
    "timeout_rate": ("timeout rate", ".0%"),
    "mean_steps_to_goal": ("steps to goal", ".1f"),
    "mean_path_ratio": ("path ratio", ".2f"),
}
"""How the metrics of :func:`episode_metrics` and :func:`summarise_metrics` print (``Navigation.metric_formats``,
:func:`~at_suite.agents.evaluation.format_metrics`): key -> ``(label, format spec[, scale[, unit]])``; an
episode's outcome (``success``, ``collision``, ``timeout``: 0 or 1) is a ``"flag"``, printed as its label
when it is 1 and left out when 0."""
