"""A template action's success: what it states (frozen dataclasses) and its evaluation (pure functions).

An action may state its own ``success`` (``docs/template-format.md``, "Success"); without one, the env's
default stays. A success is a *condition* and a *hold*:

* conditions: :class:`WaypointsReached` (every waypoint of the action reached), :class:`InRange` (a key of
  the env's ``task_state()`` within ``[min, max]``, either bound optional, both inclusive),
  :class:`AllOf` / :class:`AnyOf` (nestable);
* hold: ``"latched"`` (once the condition holds, the episode has succeeded, as the envs' default
  successes do) or ``"at_end"`` (success is whether the condition holds now; an episode succeeds when it
  holds at its last step).

Each env declares the ``task_state()`` keys a condition may name (``TASK_STATE_KEYS``: key ->
:class:`TaskStateKey`, with its unit, meaning and, where the physics bounds it, its range); the loader
checks a template's success against its env's declaration. Nothing here needs a simulator.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any, Union

__all__ = [
    "HOLDS",
    "LATCHED",
    "AT_END",
    "WAYPOINTS",
    "RESERVED_KEYS",
    "TaskStateKey",
    "WaypointsReached",
    "InRange",
    "AllOf",
    "AnyOf",
    "Condition",
    "Success",
    "condition_keys",
    "next_success",
]

LATCHED = "latched"
AT_END = "at_end"
HOLDS = (LATCHED, AT_END)
"""The values of ``hold``; the first is the default."""
WAYPOINTS = "waypoints"
"""The condition, written as this string, that every waypoint of the action is reached."""
RESERVED_KEYS = ("all", "any", "hold")
"""Keys of a condition object that are not task_state keys (no env may declare a key of these names)."""


def next_success(now: bool, before: bool, latches: bool) -> bool:
    """Success after a step: the condition holds now, or it was met before and success ``latches``
    (the one rule every env's step applies, :class:`~at_suite.envs.core.CoreMixin`)."""
    return bool(now) or (bool(before) and bool(latches))


@dataclass(frozen=True)
class TaskStateKey:
    """One key of an env's ``task_state()``: its ``unit``, its ``meaning`` and, where the physics bounds
    it, its range ``[low, high]`` (``None``: unbounded on that side). A success range with a bound
    outside ``[low, high]`` is refused when the template loads."""

    unit: str
    meaning: str
    low: float | None = None
    high: float | None = None

    def __post_init__(self) -> None:
        for name in ("low", "high"):
            v = getattr(self, name)
            if v is not None:
                v = float(v)
                if not math.isfinite(v):
                    raise ValueError(f"{name}: expected a finite number or None, got {v}")
                object.__setattr__(self, name, v)
        if self.low is not None and self.high is not None and self.low > self.high:
            raise ValueError(f"low {self.low:g} > high {self.high:g}")

    @property
    def bounds(self) -> str:
        """The range as messages write it: ``[0, 1.75] rad``, ``[0, inf) m``."""
        low = "(-inf" if self.low is None else f"[{self.low:g}"
        high = "inf)" if self.high is None else f"{self.high:g}]"
        return f"{low}, {high} {self.unit}"


@dataclass(frozen=True)
class WaypointsReached:
    """Every waypoint of the action reached (the sequencer is done)."""

    def holds(self, task_state: Mapping[str, float], waypoints_done: bool) -> bool:
        return bool(waypoints_done)


@dataclass(frozen=True)
class InRange:
    """``min <= task_state[key] <= max`` (a bound that is ``None`` is not checked; at least one is set)."""

    key: str
    min: float | None = None
    max: float | None = None

    def __post_init__(self) -> None:
        if self.min is None and self.max is None:
            raise ValueError(f"{self.key}: give min, max or both")
        for name in ("min", "max"):
            v = getattr(self, name)
            if v is not None:
                object.__setattr__(self, name, float(v))
        if self.min is not None and self.max is not None and self.min > self.max:
            raise ValueError(f"{self.key}: min {self.min:g} > max {self.max:g}")

    def holds(self, task_state: Mapping[str, float], waypoints_done: bool) -> bool:
        """Whether the key's value is in the range; a ``task_state`` without the key raises KeyError."""
        value = float(task_state[self.key])
        return (self.min is None or value >= self.min) and (self.max is None or value <= self.max)


@dataclass(frozen=True)
class AllOf:
    """Every one of ``conditions`` holds (at least one condition)."""

    conditions: tuple["Condition", ...]

    def __post_init__(self) -> None:
        object.__setattr__(self, "conditions", _conditions(self.conditions, "AllOf"))

    def holds(self, task_state: Mapping[str, float], waypoints_done: bool) -> bool:
        return all(c.holds(task_state, waypoints_done) for c in self.conditions)


@dataclass(frozen=True)
class AnyOf:
    """At least one of ``conditions`` holds (at least one condition)."""

    conditions: tuple["Condition", ...]

    def __post_init__(self) -> None:
        object.__setattr__(self, "conditions", _conditions(self.conditions, "AnyOf"))

    def holds(self, task_state: Mapping[str, float], waypoints_done: bool) -> bool:
        return any(c.holds(task_state, waypoints_done) for c in self.conditions)


Condition = Union[WaypointsReached, InRange, AllOf, AnyOf]
_CONDITION_TYPES = (WaypointsReached, InRange, AllOf, AnyOf)


def _conditions(conditions: Iterable[Any], owner: str) -> tuple:
    out = tuple(conditions)
    if not out:
        raise ValueError(f"{owner} needs at least one condition")
    for c in out:
        if not isinstance(c, _CONDITION_TYPES):
            raise TypeError(f"{owner}: expected conditions, got {type(c).__name__}")
    return out


def condition_keys(condition: Condition) -> tuple[str, ...]:
    """The task_state keys ``condition`` reads, each once, in order of appearance."""
    if isinstance(condition, InRange):
        return (condition.key,)
    if isinstance(condition, (AllOf, AnyOf)):
        keys: dict[str, None] = {}
        for c in condition.conditions:
            keys.update(dict.fromkeys(condition_keys(c)))
        return tuple(keys)
    return ()


@dataclass(frozen=True)
class Success:
    """A template action's success: ``condition`` and ``hold`` (``"latched"`` or ``"at_end"``)."""

    condition: Condition
    hold: str = LATCHED

    def __post_init__(self) -> None:
        if not isinstance(self.condition, _CONDITION_TYPES):
            raise TypeError(f"condition: expected a condition, got {type(self.condition).__name__}")
        if self.hold not in HOLDS:
            raise ValueError(f"hold: expected one of {', '.join(HOLDS)}, got {self.hold!r}")

    @property
    def latches(self) -> bool:
        """Whether success, once met, stays for the rest of the episode."""
        return self.hold == LATCHED

    @property
    def keys(self) -> tuple[str, ...]:
        """The task_state keys the condition reads."""
        return condition_keys(self.condition)

    def holds(self, task_state: Mapping[str, float], waypoints_done: bool) -> bool:
        """Whether the condition holds for this ``task_state`` and whether every waypoint is reached."""
        return bool(self.condition.holds(task_state, waypoints_done))

    def update(self, succeeded: bool, task_state: Mapping[str, float], waypoints_done: bool) -> bool:
        """Success after a step, given success before it (``succeeded``) and the state after it."""
        return next_success(self.holds(task_state, waypoints_done), succeeded, self.latches)

    def episode_success(self, states: Iterable[tuple[Mapping[str, float], bool]]) -> bool:
        """Success of an episode from each step's ``(task_state, waypoints_done)``, in order (False for
        none): with ``latched``, whether the condition held at any step; with ``at_end``, at the last."""
        succeeded = False
        for task_state, waypoints_done in states:
            succeeded = self.update(succeeded, task_state, waypoints_done)
        return succeeded
