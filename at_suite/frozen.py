"""Read-only mappings: :class:`FrozenDict`, with :func:`freeze` and :func:`thaw`.

Used wherever a frozen dataclass holds a mapping: a template object's ``shape``, a training
config's ``env_kwargs`` and ``hyperparameters``.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping
from typing import Any

__all__ = ["FrozenDict", "freeze", "thaw"]


class FrozenDict(Mapping):
    """A read-only, hashable mapping over a private deep copy; every read hands out a deep copy.

    Nothing reached through it can change it: ``d[k] = v`` raises ``TypeError``, and mutating a value
    read from it (``d["policy_kwargs"]["net_arch"].append(8)``) changes only that copy. The copies are
    plain dicts and lists, so ``dict(d)``/``**d`` give what a consumer that updates them in place
    expects (stable-baselines3 updates ``policy_kwargs``). It equals any mapping with equal items, its
    hash follows its contents (lists and dicts hashed as tuples), and copying or unpickling gives a
    ``FrozenDict`` again.
    """

    __slots__ = ("_data",)

    def __init__(self, data: Mapping[str, Any] | None = None) -> None:
        object.__setattr__(self, "_data", thaw(data) if data is not None else {})

    def __getitem__(self, key: str) -> Any:
        return copy.deepcopy(self._data[key])

    def __iter__(self):
        return iter(self._data)

    def __len__(self) -> int:
        return len(self._data)

    def __setattr__(self, name: str, value: Any) -> None:
        raise TypeError("FrozenDict is read-only")

    def __hash__(self) -> int:
        return hash(_hashable(self._data))

    def __copy__(self) -> "FrozenDict":
        return self

    def __deepcopy__(self, memo: dict) -> "FrozenDict":
        return self

    def __reduce__(self):
        return FrozenDict, (self._data,)

    def __repr__(self) -> str:
        return f"FrozenDict({self._data!r})"

    def to_dict(self) -> dict[str, Any]:
        """A plain, mutable deep copy."""
        return copy.deepcopy(self._data)


def freeze(value: Mapping[str, Any]) -> FrozenDict:
    """A read-only deep copy of a mapping (a :class:`FrozenDict` is returned as it is)."""
    return value if isinstance(value, FrozenDict) else FrozenDict(value)


def thaw(value: Any) -> Any:
    """A plain deep copy (mappings -> dict, lists -> list; tuples stay tuples), e.g. for JSON."""
    if isinstance(value, FrozenDict):
        return value.to_dict()
    if isinstance(value, Mapping):
        return {k: thaw(v) for k, v in value.items()}
    if isinstance(value, list):
        return [thaw(v) for v in value]
    if isinstance(value, tuple):
        return tuple(thaw(v) for v in value)
    return copy.deepcopy(value)


def _hashable(value: Any) -> Any:
    if isinstance(value, Mapping):
        return tuple(sorted((k, _hashable(v)) for k, v in value.items()))
    if isinstance(value, (list, tuple)):
        return tuple(_hashable(v) for v in value)
    return value
