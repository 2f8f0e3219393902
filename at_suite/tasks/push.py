"""Push: pure task logic of pushing a disc to a target with a (θ, l) push primitive.

Everything here is numpy on 2-D points in the **robot base frame** (metres, radians); nothing imports
a simulator. The robosuite environment ``Push`` builds on it, and so do the scripted and random
policies (:mod:`at_suite.agents.push_policies`) and their tests.

The primitive. An action is a pair ``(angle, length)`` normalised to [0, 1]²
(:func:`decode_action`: ``angle * 2π`` rad, ``length * max_push_distance`` m). With the push
direction ``d = (cos θ, sin θ)`` and the disc centre ``c`` (:func:`push_points`):

- the pusher starts at ``c - d * (disc_radius + flange_radius + margin)`` (clear of the disc while
  it moves down),
- the disc ends at ``c + d * l`` (:func:`disc_end_point`), so
- the pusher ends at ``c + d * l - d * (disc_radius + flange_radius)``, touching the disc there.

An action is invalid (:func:`invalid_reason`) when the pusher's start point lies outside the
workspace (:data:`START_OUTSIDE`) or the disc's end point lies outside the object space
(:data:`DISC_END_OUTSIDE`); an invalid action is not executed. :func:`plan_push` does all of it at
once.

The action has a second form, the push **vector** (:data:`ACTION_REPRS`): ``(dx, dy) /
max_push_distance`` in [-1, 1]², its norm clipped to 1 (:func:`vector_to_action`,
:func:`action_to_vector`). It names the same pushes; unlike the angle, which jumps from 1 back to 0
as the direction turns past +x, it changes continuously with the direction, so a policy network can
follow the optimal push (linear in the disc-goal vector) everywhere.

The reward is ``-distance / max_distance`` (:func:`push_reward`), the goal is reached below
``goal_margin`` (:func:`reached`), the disc is reset by rejection sampling (:func:`sample_disc`),
and the optimal action points the disc straight at the goal (:func:`optimal_action`).

A point lies in a rectangle ``((x_lo, x_hi), (y_lo, y_hi))`` when ``x_lo <= x <= x_hi`` and
``y_lo <= y <= y_hi`` (:func:`in_rect`; borders included).

Argument errors raise :class:`PushConfigError` (geometry and numbers) or :class:`PushActionError`
(an action), both :class:`~at_suite.errors.ConfigError`: their message starts with the argument's
name. A reset region that rejection sampling cannot hit raises :class:`PushSamplingError`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import partial
from typing import Any

import numpy as np

from ..checks import finite_array, integer, non_negative, positive, real
from ..errors import ATSuiteError, ConfigError

__all__ = [
    "ACTION_REPRS",
    "DISC_END_OUTSIDE",
    "START_OUTSIDE",
    "action_to_vector",
    "PushActionError",
    "PushConfigError",
    "PushGeometry",
    "PushPlan",
    "PushSamplingError",
    "decode_action",
    "disc_end_point",
    "encode_action",
    "in_rect",
    "invalid_reason",
    "optimal_action",
    "plan_push",
    "PUSH_METRIC_FORMATS",
    "push_episode_metrics",
    "push_points",
    "push_reward",
    "reached",
    "sample_disc",
    "summarise_push_metrics",
    "vector_to_action",
]

START_OUTSIDE = "start outside the workspace"
""":func:`invalid_reason` of an action whose pusher start point lies outside the workspace."""

DISC_END_OUTSIDE = "disc end outside the object space"
""":func:`invalid_reason` of an action whose disc end point lies outside the object space."""

RESET_MARGIN_FACTOR = 1.1
"""Reset samples keep ``1.1 * (disc_radius + flange_radius + margin)`` from the workspace border."""

TWO_PI = 2.0 * math.pi

ACTION_REPRS = ("angle", "vector")
"""The forms of a Push action: ``angle``, ``(angle, length)`` in [0, 1]² (the task's own); ``vector``,
the push vector over ``max_push_distance`` in [-1, 1]² (:func:`vector_to_action`)."""

Rect = tuple[tuple[float, float], tuple[float, float]]


class PushConfigError(ConfigError):
    """An invalid Push geometry field or function argument (the message starts with its name)."""


class PushActionError(PushConfigError):
    """An action that is not a finite pair in [0, 1]² (the message starts with ``action``)."""


class PushSamplingError(ATSuiteError, RuntimeError):
    """Rejection sampling found no reset position (empty region, or every try rejected)."""


# --------------------------------------------------------------------------------------------------
# argument checks


_real = partial(real, error=PushConfigError)
_positive = partial(positive, error=PushConfigError)
_non_negative = partial(non_negative, error=PushConfigError)
_finite_array = partial(finite_array, error=PushConfigError)


def _rect(name: str, value: Any) -> Rect:
    try:
        (x_lo, x_hi), (y_lo, y_hi) = value
    except (TypeError, ValueError):
        raise PushConfigError(
            f"{name} must be ((x_lo, x_hi), (y_lo, y_hi)) in metres, got {value!r}") from None
    x_lo, x_hi = _real(f"{name} x_lo", x_lo), _real(f"{name} x_hi", x_hi)
    y_lo, y_hi = _real(f"{name} y_lo", y_lo), _real(f"{name} y_hi", y_hi)
    if not (x_lo < x_hi and y_lo < y_hi):
        raise PushConfigError(f"{name} must have x_lo < x_hi and y_lo < y_hi, got {value!r}")
    return ((x_lo, x_hi), (y_lo, y_hi))


def _points(name: str, value: Any, what: str = "an (x, y) point or an array of them",
            error: type[PushConfigError] = PushConfigError) -> np.ndarray:
    """``value`` as a float array of shape (..., 2) with finite entries, else ``error`` naming ``name``."""
    return finite_array(name, value, error, 2, what)


def _out(a: np.ndarray) -> Any:
    """A 0-d result as a Python scalar, anything else as it is."""
    return a.item() if isinstance(a, np.ndarray) and a.ndim == 0 else a


# --------------------------------------------------------------------------------------------------
# geometry


@dataclass(frozen=True)
class PushGeometry:
    """Sizes and regions of the Push task, all in the **robot base frame** (metres).

    The defaults fit a Panda or a UR5e at robosuite's table (base at the table edge, 0.912 m world z;
    table top at 0.8 m world z, so -0.112 m in the base frame) pushing with a vertical tool.

    Attributes:
        disc_radius: radius of the pushed disc (the original's 5 cm disc).
        flange_radius: radius of the pusher (the original UR3e flange: 3 cm).
        margin: clearance between pusher and disc at the start point, so the pusher moves down beside
            the disc, not onto it (the original's 2 cm).
        push_height: z of the pusher's tool point while it pushes: 2 cm above the table top, as
            in the original.
        lift: height above ``push_height`` of the approach and retreat poses (the original's 5 cm).
        max_push_distance: disc travel of a full-length action (``length = 1``).
        workspace: ``((x_lo, x_hi), (y_lo, y_hi))``; the pusher's start point must lie inside.
            Default x 0.35-0.75 m in front of the base, y within ±0.25 m: reachable at table height
            with a vertical tool, and clear of the base.
        object_space: ``((x_lo, x_hi), (y_lo, y_hi))`` inside the workspace; the disc's end point must
            lie inside. The default is the workspace shrunk by ``disc_radius + flange_radius +
            margin`` on every side (0.1 m), as in the original, so a disc anywhere in it can be
            approached from every direction.

    ``__post_init__`` checks every field (finite, radii and distances positive, ``margin`` >= 0,
    rectangles ordered, object space inside the workspace) and raises :class:`PushConfigError`
    naming the field. Rectangles given as lists are stored as tuples of floats.
    """

    disc_radius: float = 0.05
    flange_radius: float = 0.03
    margin: float = 0.02
    push_height: float = -0.092
    lift: float = 0.05
    max_push_distance: float = 0.25
    workspace: Rect = ((0.35, 0.75), (-0.25, 0.25))
    object_space: Rect = ((0.45, 0.65), (-0.15, 0.15))

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        for name in ("disc_radius", "flange_radius", "lift", "max_push_distance"):
            set_(self, name, _positive(name, getattr(self, name)))
        set_(self, "margin", _non_negative("margin", self.margin))
        set_(self, "push_height", _real("push_height", self.push_height))
        workspace = _rect("workspace", self.workspace)
        object_space = _rect("object_space", self.object_space)
        (wx_lo, wx_hi), (wy_lo, wy_hi) = workspace
        (ox_lo, ox_hi), (oy_lo, oy_hi) = object_space
        if not (wx_lo <= ox_lo and ox_hi <= wx_hi and wy_lo <= oy_lo and oy_hi <= wy_hi):
            raise PushConfigError(
                f"object_space must lie inside the workspace {workspace}, got {object_space}")
        set_(self, "workspace", workspace)
        set_(self, "object_space", object_space)

    @property
    def max_distance(self) -> float:
        """Diagonal of the object space: the largest disc-goal distance, the reward's scale."""
        (x_lo, x_hi), (y_lo, y_hi) = self.object_space
        return math.hypot(x_hi - x_lo, y_hi - y_lo)

    @property
    def contact_offset(self) -> float:
        """Centre distance of pusher and disc in contact: ``disc_radius + flange_radius``."""
        return self.disc_radius + self.flange_radius

    @property
    def approach_offset(self) -> float:
        """Distance of the pusher's start point behind the disc centre: ``contact_offset + margin``."""
        return self.disc_radius + self.flange_radius + self.margin

    @property
    def reset_margin(self) -> float:
        """Distance a reset sample keeps from the workspace border: ``1.1 * approach_offset``."""
        return RESET_MARGIN_FACTOR * self.approach_offset

    @property
    def default_goal(self) -> np.ndarray:
        """Centre of the object space, shape (2,): the fixed goal (the original's sat at the centre
        of its workspace)."""
        (x_lo, x_hi), (y_lo, y_hi) = self.object_space
        return np.array([(x_lo + x_hi) / 2.0, (y_lo + y_hi) / 2.0])


def _geometry(geometry: PushGeometry | None) -> PushGeometry:
    if geometry is None:
        return PushGeometry()
    if not isinstance(geometry, PushGeometry):
        raise PushConfigError(f"geometry must be a PushGeometry, got {type(geometry).__name__}")
    return geometry


def in_rect(points: Any, rect: Rect, margin: float = 0.0) -> Any:
    """Whether each (x, y) of ``points`` (shape (..., 2)) lies in ``rect`` shrunk by ``margin``
    on every side, borders included: a bool for one point, a bool array for several."""
    p = _points("points", points)
    (x_lo, x_hi), (y_lo, y_hi) = _rect("rect", rect)
    m = _real("margin", margin)
    x, y = p[..., 0], p[..., 1]
    inside = (x >= x_lo + m) & (x <= x_hi - m) & (y >= y_lo + m) & (y <= y_hi - m)
    return _out(np.asarray(inside))


# --------------------------------------------------------------------------------------------------
# actions


def decode_action(action01: Any, geometry: PushGeometry | None = None) -> tuple[Any, Any]:
    """``(angle_rad, length_m)`` of a normalised action ``(angle, length)`` in [0, 1]²:
    ``angle * 2π`` and ``length * geometry.max_push_distance``.

    ``action01`` has shape (2,) (floats returned) or (..., 2) (arrays returned). A non-finite entry
    or one outside [0, 1] raises :class:`PushActionError`; nothing is clipped.
    """
    g = _geometry(geometry)
    a = _points("action", action01, "(angle, length) in [0, 1]²", PushActionError)
    if np.any(a < 0.0) or np.any(a > 1.0):
        raise PushActionError(f"action must lie in [0, 1]², got {action01!r}")
    return _out(a[..., 0] * TWO_PI), _out(a[..., 1] * g.max_push_distance)


def encode_action(angle: Any, length: Any, geometry: PushGeometry | None = None) -> np.ndarray:
    """The normalised action of a push ``angle`` (rad, any value: wrapped to [0, 2π)) over
    ``length`` (m, in [0, max_push_distance]): shape (..., 2), the inverse of :func:`decode_action`.

    A non-finite angle or a length outside [0, max_push_distance] raises :class:`PushConfigError`.
    """
    g = _geometry(geometry)
    th = _finite_array("angle", angle)
    ln = _finite_array("length", length)
    if np.any(ln < 0.0) or np.any(ln > g.max_push_distance):
        raise PushConfigError(f"length must lie in [0, {g.max_push_distance}] m, got {length!r}")
    frac = np.mod(th, TWO_PI) / TWO_PI
    frac = np.where(frac >= 1.0, 0.0, frac)  # np.mod of a tiny negative angle can round to 2π
    th_b, ln_b = np.broadcast_arrays(frac, ln / g.max_push_distance)
    return np.stack([th_b, ln_b], axis=-1)


def vector_to_action(vector: Any) -> np.ndarray:
    """The normalised ``(angle, length)`` of a push vector ``(dx, dy) / max_push_distance`` in [-1, 1]²:
    angle ``atan2(dy, dx)`` in [0, 2π) over 2π, length its norm clipped to 1. ``(0, 0)`` gives ``(0, 0)``.

    Shapes (2,) or (..., 2). A non-finite entry or one outside [-1, 1] raises :class:`PushActionError`.
    """
    v = _points("action", vector, "a push vector (dx, dy) in [-1, 1]²", PushActionError)
    if np.any(np.abs(v) > 1.0):
        raise PushActionError(f"action must lie in [-1, 1]², got {vector!r}")
    frac = np.mod(np.arctan2(v[..., 1], v[..., 0]), TWO_PI) / TWO_PI
    frac = np.where(frac >= 1.0, 0.0, frac)
    return np.stack([frac, np.minimum(np.hypot(v[..., 0], v[..., 1]), 1.0)], axis=-1)


def action_to_vector(action01: Any) -> np.ndarray:
    """The push vector ``length * (cos 2π angle, sin 2π angle)`` of a normalised ``(angle, length)``:
    the inverse of :func:`vector_to_action` (up to the clipping of a norm above 1). Shapes (..., 2);
    an entry outside [0, 1] raises :class:`PushActionError`."""
    a = _points("action", action01, "(angle, length) in [0, 1]²", PushActionError)
    if np.any(a < 0.0) or np.any(a > 1.0):
        raise PushActionError(f"action must lie in [0, 1]², got {action01!r}")
    th = a[..., 0] * TWO_PI
    return np.stack([a[..., 1] * np.cos(th), a[..., 1] * np.sin(th)], axis=-1)


def _direction(angle: Any) -> np.ndarray:
    th = _finite_array("angle", angle)
    return np.stack([np.cos(th), np.sin(th)], axis=-1)


def disc_end_point(disc_xy: Any, angle: Any, length: Any) -> np.ndarray:
    """Where the disc ends when pushed from ``disc_xy`` along ``angle`` (rad) over ``length`` (m):
    ``disc + d * length`` with ``d = (cos, sin)``; shapes broadcast to (..., 2)."""
    c = _points("disc_xy", disc_xy)
    ln = _finite_array("length", length)
    return c + _direction(angle) * ln[..., None]


def push_points(disc_xy: Any, angle: Any, length: Any,
                geometry: PushGeometry | None = None) -> tuple[np.ndarray, np.ndarray]:
    """``(start_xy, end_xy)`` of the pusher for a push of the disc at ``disc_xy`` along ``angle``
    (rad) over ``length`` (m), with ``d = (cos, sin)``:

    - ``start = disc - d * (disc_radius + flange_radius + margin)``;
    - ``end = disc + d * length - d * (disc_radius + flange_radius)`` (touching the disc at its end
      point, :func:`disc_end_point`).

    Shapes broadcast: one disc and one angle give (2,) points, arrays give (..., 2).
    """
    g = _geometry(geometry)
    c = _points("disc_xy", disc_xy)
    ln = _finite_array("length", length)
    d = _direction(angle)
    start = c - d * g.approach_offset
    end = c + d * (ln[..., None] - g.contact_offset)
    start, end = np.broadcast_arrays(start, end)
    return start.copy(), end.copy()


def invalid_reason(start_xy: Any, disc_end_xy: Any, geometry: PushGeometry | None = None) -> str | None:
    """Why a push is not executed, or None when it is valid.

    :data:`START_OUTSIDE` (``"start outside the workspace"``) when the pusher's ``start_xy`` lies
    outside ``geometry.workspace``; else :data:`DISC_END_OUTSIDE` (``"disc end outside the object
    space"``) when ``disc_end_xy`` lies outside ``geometry.object_space``; borders count as inside.
    Both points have shape (2,).
    """
    g = _geometry(geometry)
    s = _points("start_xy", start_xy)
    e = _points("disc_end_xy", disc_end_xy)
    if s.shape != (2,):
        raise PushConfigError(f"start_xy must have shape (2,), got shape {s.shape}")
    if e.shape != (2,):
        raise PushConfigError(f"disc_end_xy must have shape (2,), got shape {e.shape}")
    if not in_rect(s, g.workspace):
        return START_OUTSIDE
    if not in_rect(e, g.object_space):
        return DISC_END_OUTSIDE
    return None


@dataclass(frozen=True, eq=False)
class PushPlan:
    """One push of the disc, decoded and checked (:func:`plan_push`); base frame, metres.

    Its arrays are read-only; plans compare by identity (they hold arrays).

    Attributes:
        angle: push direction (rad, [0, 2π]).
        length: disc travel (m).
        disc_start: disc centre before the push, shape (2,).
        start: the pusher's start point, shape (2,).
        end: the pusher's end point, shape (2,).
        disc_end: the disc centre after the push, shape (2,).
        invalid_reason: None for a valid push, else :data:`START_OUTSIDE` or :data:`DISC_END_OUTSIDE`.
    """

    angle: float
    length: float
    disc_start: np.ndarray
    start: np.ndarray
    end: np.ndarray
    disc_end: np.ndarray
    invalid_reason: str | None

    @property
    def valid(self) -> bool:
        """Whether the push is executed (``invalid_reason is None``)."""
        return self.invalid_reason is None


def plan_push(disc_xy: Any, action01: Any, geometry: PushGeometry | None = None) -> PushPlan:
    """The push of a normalised ``action01`` (shape (2,)) on the disc at ``disc_xy`` (shape (2,)):
    :func:`decode_action`, :func:`push_points`, :func:`disc_end_point` and :func:`invalid_reason`."""
    g = _geometry(geometry)
    c = _points("disc_xy", disc_xy)
    if c.shape != (2,):
        raise PushConfigError(f"disc_xy must have shape (2,), got shape {c.shape}")
    angle, length = decode_action(action01, g)
    if not isinstance(angle, float):
        raise PushActionError(f"action must have shape (2,) (angle, length), got {action01!r}")
    start, end = push_points(c, angle, length, g)
    disc_end = disc_end_point(c, angle, length)
    c = c.copy()
    for a in (c, start, end, disc_end):
        a.setflags(write=False)
    return PushPlan(angle=float(angle), length=float(length), disc_start=c, start=start,
                    end=end, disc_end=disc_end, invalid_reason=invalid_reason(start, disc_end, g))


def optimal_action(disc_xy: Any, goal_xy: Any, geometry: PushGeometry | None = None) -> np.ndarray:
    """The normalised action that pushes the disc at ``disc_xy`` straight at ``goal_xy``.

    ``angle = atan2(goal - disc)`` wrapped to [0, 2π), divided by 2π; ``length = |goal - disc| /
    max_push_distance`` clipped to 1 (a far goal takes several pushes). A disc on the goal gives
    ``(0, 0)``. Shapes broadcast to (..., 2); the result lies in [0, 1]².
    """
    g = _geometry(geometry)
    v = _points("goal_xy", goal_xy) - _points("disc_xy", disc_xy)
    th = np.arctan2(v[..., 1], v[..., 0])
    frac = np.mod(th, TWO_PI) / TWO_PI
    frac = np.where(frac >= 1.0, 0.0, frac)
    ln = np.minimum(np.hypot(v[..., 0], v[..., 1]) / g.max_push_distance, 1.0)
    return np.stack([frac, ln], axis=-1)


# --------------------------------------------------------------------------------------------------
# reward, success, reset


def push_reward(distance: Any, max_distance: float, invalid: Any = False,
                invalid_penalty: float = 0.0) -> Any:
    """``-distance / max_distance``, minus ``invalid_penalty`` where ``invalid`` is true.

    ``distance`` is the disc-goal distance after the step (m, >= 0) and ``max_distance`` the object
    space's diagonal (:attr:`PushGeometry.max_distance`). ``invalid_penalty`` (>= 0) defaults to 0: as
    in the original, an invalid action costs only the step's distance reward. Scalars give a float,
    arrays (broadcast with ``invalid``) an array.
    """
    d = _finite_array("distance", distance)
    if np.any(d < 0.0):
        raise PushConfigError(f"distance must be >= 0, got {distance!r}")
    md = _positive("max_distance", max_distance)
    pen = _non_negative("invalid_penalty", invalid_penalty)
    bad = np.asarray(invalid, dtype=bool)
    return _out(np.asarray(-d / md - pen * bad))


def reached(distance: Any, goal_margin: float = 0.03) -> Any:
    """Whether the disc-goal ``distance`` (m) is below ``goal_margin`` (m, > 0; default 3 cm):
    a bool for a scalar, a bool array for an array."""
    d = _finite_array("distance", distance)
    gm = _positive("goal_margin", goal_margin)
    return _out(np.asarray(d < gm))


def sample_disc(rng: np.random.Generator, geometry: PushGeometry | None = None, *,
                away_from: Any = None, min_distance: float = 0.0, max_tries: int = 10_000) -> np.ndarray:
    """A reset position of the disc, shape (2,): uniform in the object space, by rejection sampling.

    A sample is kept when it lies at least ``geometry.reset_margin`` (``1.1 * (disc_radius +
    flange_radius + margin)``) inside the workspace border, and, with ``away_from`` given, at least
    ``min_distance`` (m) from it (e.g. the goal, so an episode does not start solved). Draws come from
    ``rng`` alone (a ``numpy.random.Generator``), so a seed fixes the sequence. It also draws a random
    goal.

    Raises :class:`PushSamplingError` at once when the object space and the shrunk workspace do not
    overlap, and after ``max_tries`` rejected draws otherwise.
    """
    if not isinstance(rng, np.random.Generator):
        raise PushConfigError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
    g = _geometry(geometry)
    md = _non_negative("min_distance", min_distance)
    max_tries = integer("max_tries", max_tries, PushConfigError, 1, integral_floats=False,
                        message="{name} must be a positive integer, got {value!r}")
    avoid = None
    if away_from is not None:
        avoid = _points("away_from", away_from)
        if avoid.shape != (2,):
            raise PushConfigError(f"away_from must have shape (2,), got shape {avoid.shape}")
    (ox_lo, ox_hi), (oy_lo, oy_hi) = g.object_space
    (wx_lo, wx_hi), (wy_lo, wy_hi) = g.workspace
    m = g.reset_margin
    if max(ox_lo, wx_lo + m) > min(ox_hi, wx_hi - m) or max(oy_lo, wy_lo + m) > min(oy_hi, wy_hi - m):
        raise PushSamplingError(
            f"no reset position: the object space {g.object_space} has no point {m:.4g} m inside "
            f"the workspace {g.workspace}")
    lo, hi = np.array([ox_lo, oy_lo]), np.array([ox_hi, oy_hi])
    for _ in range(int(max_tries)):
        p = rng.uniform(lo, hi)
        if not in_rect(p, g.workspace, m):
            continue
        if avoid is not None and float(np.hypot(*(p - avoid))) < md:
            continue
        return p
    raise PushSamplingError(
        f"no reset position in {max_tries} tries: object space {g.object_space}, {m:.4g} m inside the "
        f"workspace {g.workspace}" + (f", {md} m from {avoid.tolist()}" if avoid is not None else ""))


# ------------------------------------------------------------------------------------------ episode metrics

def push_episode_metrics(infos: list[dict[str, Any]]) -> dict[str, float]:
    """An episode's Push metrics from its steps' ``info`` (``Push.episode_metrics``): ``pushes`` (steps),
    ``invalid_actions`` (steps whose ``invalid_action`` is not None), ``control_steps`` (their sum) and
    ``final_distance`` (the last step's ``distance``, m). {} unless every step's info has
    ``invalid_action`` and ``control_steps``."""
    if not infos or not all("invalid_action" in i and "control_steps" in i for i in infos):
        return {}
    return {"pushes": float(len(infos)),
            "invalid_actions": float(sum(i["invalid_action"] is not None for i in infos)),
            "control_steps": float(sum(i["control_steps"] for i in infos)),
            "final_distance": float(infos[-1].get("distance", np.nan))}


def summarise_push_metrics(per_episode: list[dict[str, float]], successes: list[bool]) -> dict[str, float]:
    """The summary of episodes' :func:`push_episode_metrics` (``Push.summarise_metrics``; {} when none has
    any): ``pushes_to_success_mean`` (over the successful episodes; NaN when none succeeded),
    ``invalid_action_rate`` (over all pushes), ``final_distance_median`` / ``final_distance_mean`` (m) and
    ``control_steps_mean`` (control steps per executed push; NaN when none was executed)."""
    eps = [(m, bool(s)) for m, s in zip(per_episode, successes) if "pushes" in m]
    if not eps:
        return {}
    m = {k: np.array([e[k] for e, _ in eps]) for k in ("pushes", "invalid_actions", "control_steps",
                                                         "final_distance")}
    to_success = [e["pushes"] for e, success in eps if success]
    executed = m["pushes"].sum() - m["invalid_actions"].sum()
    return {"pushes_to_success_mean": float(np.mean(to_success)) if to_success else float("nan"),
            "invalid_action_rate": float(m["invalid_actions"].sum() / m["pushes"].sum()),
            "final_distance_median": float(np.median(m["final_distance"])),
            "final_distance_mean": float(np.mean(m["final_distance"])),
            "control_steps_mean": float(m["control_steps"].sum() / executed) if executed else float("nan")}


PUSH_METRIC_FORMATS: dict[str, tuple] = {
    "pushes": ("pushes", ".0f"),
    "invalid_actions": ("invalid", ".0f"),
    "control_steps": ("control steps", ".0f"),
    "final_distance": ("final distance", ".1f", 100.0, " cm"),
    "pushes_to_success_mean": ("pushes to success", ".1f"),
    "invalid_action_rate": ("invalid actions", ".0%"),
    "final_distance_median": ("final distance median", ".1f", 100.0, " cm"),
    "final_distance_mean": ("final distance mean", ".1f", 100.0, " cm"),
    "control_steps_mean": ("control steps per push", ".0f"),
}
"""How the Push metrics print (``Push.metric_formats``): key -> ``(label, format spec[, scale[, unit]])``."""
