"""benchmarks/heldout_templates/: every held-out template validates against its env, and every action of it
states its own success (the success the benchmark counts)."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

from at_suite.templates import load

ROOT = Path(__file__).resolve().parents[2]
HELDOUT = sorted((ROOT / "benchmarks" / "heldout_templates").glob("*.json"))


def test_the_heldout_set_covers_both_envs():
    assert len(HELDOUT) >= 6
    envs = {json.loads(p.read_text())["env"] for p in HELDOUT}
    assert envs == {"BallValve", "WaypointDoor"}


@pytest.mark.parametrize("path", HELDOUT, ids=[p.stem for p in HELDOUT])
def test_heldout_template_validates_and_states_success(path):
    template = load(path)
    assert template.name == path.stem
    raw = json.loads(path.read_text())
    assert set(raw["actions"]) == set(template.action_names)
    for name in template.action_names:
        assert "success" in raw["actions"][name], f"{path.name}: action {name} states no success"
        assert template.action(name).success is not None


def test_the_benchmark_finds_every_heldout_template():
    spec = importlib.util.spec_from_file_location("heldout_templates", ROOT / "benchmarks" / "heldout_templates.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    assert module.heldout_templates() == HELDOUT
