"""Tests for at_suite.frozen (read-only mappings)."""

from __future__ import annotations

import copy
import pickle

import pytest

from at_suite.frozen import FrozenDict, freeze, thaw


def test_reads_are_copies_and_writes_fail():
    src = {"policy_kwargs": {"net_arch": [32, 32]}, "size": (0.1, 0.2)}
    d = FrozenDict(src)
    src["policy_kwargs"]["net_arch"].append(1)  # a private copy: the source does not reach it
    d["policy_kwargs"]["net_arch"].append(8)  # a read is a copy
    assert d["policy_kwargs"] == {"net_arch": [32, 32]}
    with pytest.raises(TypeError):
        d["size"] = 1  # type: ignore[index]
    with pytest.raises(AttributeError):
        d.update(size=1)  # type: ignore[attr-defined]
    with pytest.raises(TypeError):
        d._data = {}  # type: ignore[misc]
    assert type(dict(d)["policy_kwargs"]) is dict and type(d.to_dict()["policy_kwargs"]["net_arch"]) is list


def test_equality_hash_copy_and_pickle():
    d = FrozenDict({"type": "box", "size": (0.1, 0.2), "extra": {"a": [1, 2]}})
    assert d == {"type": "box", "size": (0.1, 0.2), "extra": {"a": [1, 2]}}
    assert hash(d) == hash(FrozenDict(thaw(d)))
    assert copy.copy(d) is d and copy.deepcopy(d) is d
    back = pickle.loads(pickle.dumps(d))
    assert type(back) is FrozenDict and back == d
    assert freeze(d) is d and type(freeze({"a": 1})) is FrozenDict


def test_thaw_gives_plain_values():
    out = thaw(FrozenDict({"a": [1, {"b": (2, 3)}]}))
    assert out == {"a": [1, {"b": (2, 3)}]} and type(out) is dict and type(out["a"][1]) is dict
