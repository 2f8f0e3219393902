"""Checks of environment arguments: one checker per kind of argument, shared by every env.

Each checker returns the value in the form the env stores (``float``, ``int``, a tuple) or raises
:class:`EnvConfigError` whose message starts with the argument's name, says what is expected and
shows what was given. Numbers must be real numbers (not ``bool``, not strings) and finite.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any

import numpy as np

from ..checks import in_interval, integer, is_real, non_negative, positive
from ..errors import ConfigError

__all__ = ["EnvConfigError", "check_choice", "check_flag", "check_positive_int", "check_positive",
           "check_non_negative", "check_interval", "check_range", "check_box"]


class EnvConfigError(ConfigError):
    """An environment argument is invalid (names the argument)."""


def _unit(unit: str) -> str:
    return f" ({unit})" if unit else ""


def _expected(what: str) -> str:
    """The :mod:`at_suite.checks` message template ``{name}: expected <what>, got {value!r}``."""
    return "{name}: expected " + what.replace("{", "{{").replace("}", "}}") + ", got {value!r}"


def _real(value: Any) -> float | None:
    """``value`` as a float when it is a real number (``bool`` is not), else None."""
    return float(value) if is_real(value) else None


def check_choice(name: str, value: Any, choices: Iterable[Any]) -> Any:
    """``value`` when it is one of ``choices``, else an error listing them."""
    choices = tuple(choices)
    try:
        if value in choices:
            return value
    except TypeError:  # an unhashable value against a mapping's keys
        pass
    raise EnvConfigError(f"{name}: expected one of {', '.join(map(repr, choices))}, got {value!r}")


def check_flag(name: str, value: Any) -> bool:
    """``True`` or ``False`` (also numpy's), else an error (a string such as ``'false'`` is not a flag)."""
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    raise EnvConfigError(f"{name}: expected True or False, got {value!r}")


def check_positive_int(name: str, value: Any, unit: str = "") -> int:
    """A whole number >= 1 (an integral float such as ``3.0`` counts), else an error."""
    return integer(name, value, EnvConfigError, 1, message=_expected(f"a positive integer{_unit(unit)}"))


def check_positive(name: str, value: Any, unit: str = "", *, none: str | None = None) -> float | None:
    """A finite number > 0, else an error; ``none``: what ``None`` means, when it is allowed."""
    if value is None and none is not None:
        return None
    also = f" or None ({none})" if none is not None else ""
    return positive(name, value, EnvConfigError, _expected(f"a finite number > 0{_unit(unit)}{also}"))


def check_non_negative(name: str, value: Any, unit: str = "") -> float:
    """A finite number >= 0, else an error."""
    return non_negative(name, value, EnvConfigError, _expected(f"a finite number >= 0{_unit(unit)}"))


def check_interval(name: str, value: Any, low: float, high: float, unit: str = "", *,
                   low_open: bool = False, bounds: str | None = None) -> float:
    """A finite number in ``[low, high]`` (``(low, high]`` with ``low_open``), else an error;
    ``bounds``: how the message writes the interval (default: from ``low`` and ``high``)."""
    written = bounds if bounds is not None else f"{'(' if low_open else '['}{low:g}, {high:g}]"
    return in_interval(name, value, EnvConfigError, low, high, low_open=low_open,
                       message=_expected(f"a number in {written}{_unit(unit)}"))


def check_range(name: str, value: Any, unit: str = "") -> tuple[float, float]:
    """A finite ``(low, high)`` pair with ``low <= high``, else an error."""
    try:
        low, high = (_real(v) for v in value)
    except (TypeError, ValueError):
        raise EnvConfigError(f"{name}: expected (low, high){_unit(unit)}, got {value!r}") from None
    if low is None or high is None or not (math.isfinite(low) and math.isfinite(high)) or low > high:
        raise EnvConfigError(f"{name}: expected finite (low, high) with low <= high{_unit(unit)}, got {value!r}")
    return low, high


def check_box(name: str, value: Any, axes: tuple[str, ...] = ("x", "y", "z"), unit: str = "") -> np.ndarray:
    """One finite ``(low, high)`` range per axis, as an array of shape ``(len(axes), 2)``, else an error."""
    written = ", ".join(f"({a}_lo, {a}_hi)" for a in axes)
    try:
        ranges = list(value)
    except TypeError:
        ranges = None
    if ranges is None or len(ranges) != len(axes):
        raise EnvConfigError(f"{name}: expected ({written}){_unit(unit)}, got {value!r}")
    for axis, r in zip(axes, ranges):
        try:
            check_range(f"{name}", r)
        except EnvConfigError:
            raise EnvConfigError(f"{name}: expected ({written}){_unit(unit)} with finite {axis}_lo <= {axis}_hi, "
                                 f"got {value!r}") from None
    return np.array(ranges, dtype=float)
