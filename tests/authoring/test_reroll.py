"""examples/viewpoints/reroll.py: a template's viewpoints given look_at's roll, positions and viewing axes kept."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from at_suite import geometry as geo
from at_suite.templates import from_dict, load

ROOT = Path(__file__).resolve().parents[2]
HELDOUT = ROOT / "benchmarks" / "heldout_templates" / "door_viewpoints.json"


def _reroll():
    spec = importlib.util.spec_from_file_location("reroll_example", ROOT / "examples" / "viewpoints" / "reroll.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.reroll


@pytest.mark.parametrize("up, roll", [((0, 0, 1), np.pi), ((0, 0, -1), 0.0)])
def test_reroll_keeps_each_views_position_and_axis_and_sets_look_ats_roll(up, roll):
    before = load(HELDOUT).action("inspect_handle").waypoints()
    rerolled = from_dict(_reroll()(HELDOUT, "inspect_handle", up=up))
    assert rerolled.name == "door_viewpoints_rerolled"
    for a, b in zip(before, rerolled.action("inspect_handle").waypoints()):
        np.testing.assert_allclose(b.position, a.position, atol=1e-6)
        np.testing.assert_allclose(b.rotation[:, 2], a.rotation[:, 2], atol=1e-5)  # the same viewing axis
        assert abs(b.rotation[2, 0]) < 1e-5, "x level, as look_at makes it"
        assert geo.angle_between(a.rotation, b.rotation) == pytest.approx(roll, abs=1e-4)
