"""benchmarks/waypoint_failures.py: the end-state kinds (pure), and a short real run whose failures and
successes agree with at-suite's own evaluation of the same episodes."""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def bench():
    spec = importlib.util.spec_from_file_location("waypoint_failures", ROOT / "benchmarks" / "waypoint_failures.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclasses look their module up
    spec.loader.exec_module(module)
    yield module
    sys.modules.pop(spec.name, None)


@pytest.mark.parametrize("errors, motion, kind", [
    ((0.01, 0.05, 0.001), 0.01, "not settled"),   # inside every tolerance, moving
    ((0.023, 0.05, 0.001), 0.0, "stalled"),       # 2.3 cm away, still
    ((0.023, 0.05, 0.001), 0.01, "moving"),
    ((0.01, 0.2, 0.001), 0.0, "stalled"),         # orientation outside
    ((0.01, 0.05, 0.03), 0.0, "stalled"),         # gripper outside
])
def test_end_state_kinds(bench, errors, motion, kind):
    from at_suite.templates import Tolerance

    tolerance = Tolerance(position=0.02, orientation=np.deg2rad(5), gripper=0.01)
    assert bench.classify(*errors, tolerance, motion, settle_tolerance=0.005) == kind


def test_unchecked_tolerances_do_not_count(bench):
    from at_suite.templates import Tolerance

    loose = Tolerance(position=0.02, orientation=None, gripper=None)
    assert bench.classify(0.01, 3.0, 0.05, loose, 0.01, settle_tolerance=0.005) == "not settled"


def test_a_short_run_agrees_with_the_evaluation(bench, tmp_path, capsys):
    from at_suite.agents.evaluation import evaluate
    from at_suite.agents.parallel import EvaluationSpec

    out = tmp_path / "f.json"
    argv = ["--model", "servo", "--episodes", "2", "--seed", "1000", "--horizon", "30", "--json", str(out)]
    assert bench.main(argv) == 0
    data = json.loads(out.read_text())
    spec = EvaluationSpec.for_task("WaypointReach", policy="servo", horizon=30)
    env = spec.make_env()
    try:
        policy, _ = spec.episode_policies(env, seed=1000)
        result = evaluate(env, policy, episodes=2, seed=1000, policy_name="servo", progress=False, workers=1,
                          spec=spec)
    finally:
        env.close()
    failed = [e for e in result.episodes if not e.success]
    assert data["successes"] == 2 - len(failed) and len(data["failures"]) == len(failed) > 0
    for row, episode in zip(data["failures"], failed):
        assert row["seed"] == episode.seed and row["kind"] in bench.KINDS
        assert row["position_error"] == pytest.approx(episode.final_position_error, abs=1e-9)
    assert sum(data["counts"].values()) == len(failed)
    assert f"{2 - len(failed)}/2 succeeded" in capsys.readouterr().out
