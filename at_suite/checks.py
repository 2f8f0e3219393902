"""Argument checks shared by every module: real numbers, signs, intervals, integers, finite arrays, mappings.

Each check takes the argument's name, its value and the exception class to raise (a
:class:`~at_suite.errors.ConfigError` subclass of the caller's), and returns the value in the form the
caller stores (``float``, ``int``, a float array, a ``dict``). Numbers are real numbers (not ``bool``,
not numpy's ``bool_``, not strings).

Every message starts with the argument's name and shows the value given. Each check has its default
messages (below); ``message``, where a check takes it, replaces them all by one :meth:`str.format`
template with the fields ``name`` and ``value`` (and the check's bounds: ``minimum``, ``low``, ``high``),
e.g. ``"{name}: expected a finite number > 0, got {value!r}"``. The template is only formatted on failure.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np

__all__ = ["finite_array", "in_interval", "integer", "is_real", "known_keys", "mapping", "non_negative",
           "positive", "real"]


def _fail(error: type[Exception], message: str | None, default: str, **fields: Any) -> Exception:
    return error(default if message is None else message.format(**fields))


def is_real(value: Any) -> bool:
    """Whether ``value`` is a real number (``bool`` and numpy's ``bool_`` are not); finite or not."""
    return type(value) is float or isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))


def real(name: str, value: Any, error: type[Exception], message: str | None = None) -> float:
    """``value`` as a ``float`` when it is a finite real number, else ``error``:
    ``{name} must be a real number, got {value!r}`` / ``{name} must be finite, got {value!r}``."""
    if type(value) is float and math.isfinite(value):  # the common case, without the ABC checks below
        return value
    if not is_real(value):
        raise _fail(error, message, f"{name} must be a real number, got {value!r}", name=name, value=value)
    v = float(value)
    if not math.isfinite(v):
        raise _fail(error, message, f"{name} must be finite, got {value!r}", name=name, value=value)
    return v


def positive(name: str, value: Any, error: type[Exception], message: str | None = None) -> float:
    """A finite real number > 0 (:func:`real`), else ``error``: ``{name} must be > 0, got {value!r}``."""
    v = real(name, value, error, message)
    if v <= 0.0:
        raise _fail(error, message, f"{name} must be > 0, got {value!r}", name=name, value=value)
    return v


def non_negative(name: str, value: Any, error: type[Exception], message: str | None = None) -> float:
    """A finite real number >= 0 (:func:`real`), else ``error``: ``{name} must be >= 0, got {value!r}``."""
    v = real(name, value, error, message)
    if v < 0.0:
        raise _fail(error, message, f"{name} must be >= 0, got {value!r}", name=name, value=value)
    return v


def in_interval(name: str, value: Any, error: type[Exception], low: float, high: float, *,
                low_open: bool = False, message: str | None = None) -> float:
    """A finite real number in ``[low, high]`` (``(low, high]`` with ``low_open``; ``high`` may be
    ``inf``), else ``error``: ``{name}: expected a number from|above {low:g} to {high:g}|and up, got {value!r}``."""
    v = float(value) if is_real(value) else math.nan
    if math.isfinite(v) and (low < v if low_open else low <= v) and v <= high:
        return v
    default = (f"{name}: expected a number {'above' if low_open else 'from'} {low:g} "
               f"{'and up' if high == math.inf else f'to {high:g}'}, got {value!r}")
    raise _fail(error, message, default, name=name, value=value, low=low, high=high)


def integer(name: str, value: Any, error: type[Exception], minimum: int | None = None, *,
            integral_floats: bool = True, message: str | None = None) -> int:
    """``value`` as an ``int`` when it is an integer (numpy's too; with ``integral_floats`` also a float
    such as ``3.0``) and at least ``minimum`` (when given), else ``error``:
    ``{name}: expected an integer, got {value!r}`` / ``{name}: must be >= {minimum}, got {value}``."""
    v = value
    if integral_floats and is_real(v) and not isinstance(v, numbers.Integral):
        f = float(v)
        if math.isfinite(f) and f.is_integer():
            v = int(f)
    if isinstance(v, (bool, np.bool_)) or not isinstance(v, numbers.Integral):
        raise _fail(error, message, f"{name}: expected an integer, got {value!r}",
                    name=name, value=value, minimum=minimum)
    v = int(v)
    if minimum is not None and v < minimum:
        raise _fail(error, message, f"{name}: must be >= {minimum}, got {v}", name=name, value=value, minimum=minimum)
    return v


def finite_array(name: str, value: Any, error: type[Exception], last: int | None = None,
                 what: str = "a number or an array of numbers") -> np.ndarray:
    """``value`` as a float array with finite entries (of shape (..., last) when ``last`` is given), else
    ``error``: ``{name} must be {what}, got {value!r}`` / ``{name} must have shape (..., {last}), got shape
    {shape}`` / ``{name} must be finite, got {value!r}``."""
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise error(f"{name} must be {what}, got {value!r}") from None
    if last is not None and (a.ndim == 0 or a.shape[-1] != last):
        raise error(f"{name} must have shape (..., {last}), got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise error(f"{name} must be finite, got {value!r}")
    return a


def mapping(name: str, value: Any, error: type[Exception]) -> dict[str, Any]:
    """A copy of ``value`` when it is a mapping with string keys, else ``error``:
    ``{name}: expected a mapping, got {type}`` / ``{name}.{key}: keys must be strings``."""
    if not isinstance(value, Mapping):
        raise error(f"{name}: expected a mapping, got {type(value).__name__}")
    for k in value:
        if not isinstance(k, str):
            raise error(f"{name}.{k}: keys must be strings")
    return dict(value)


def known_keys(prefix: str, data: Iterable[str], known: Iterable[str], error: type[Exception]) -> None:
    """``error`` for the first key of ``data`` not in ``known``:
    ``{prefix}{key}: unknown key (known: {sorted known})`` (``prefix``: e.g. ``"eval."``)."""
    known = set(known)
    for k in data:
        if k not in known:
            raise error(f"{prefix}{k}: unknown key (known: {', '.join(sorted(known))})")
