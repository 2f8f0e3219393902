"""benchmarks/paper_setting.py: one short real run against at-suite's own evaluation, the table, and a
missing model failing before any episode."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def bench():
    spec = importlib.util.spec_from_file_location("paper_setting", ROOT / "benchmarks" / "paper_setting.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_a_short_run_matches_the_evaluation_of_the_same_episodes(bench, tmp_path, capsys):
    from at_suite.agents.evaluation import evaluate
    from at_suite.agents.parallel import EvaluationSpec

    out = tmp_path / "paper.json"
    assert bench.main(["--model", "servo", "--episodes", "2", "--waypoints", "1", "--seeds", "1000",
                       "--workers", "1", "--quiet", "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "| 1 | 1000-1001 |" in text and "orientation not checked" in text
    (row,) = json.loads(out.read_text())["rows"]
    spec = EvaluationSpec.for_task("WaypointReach", policy="servo", horizon=100,
                                   env_kwargs={"n_waypoints": 1, "orientation_tolerance": None})
    env = spec.make_env()
    try:
        policy_for, name = spec.episode_policies(env, seed=1000)
        result = evaluate(env, policy_for, episodes=2, seed=1000, policy_name=name, progress=False)
    finally:
        env.close()
    within = sum(e.final_position_error <= 0.02 and e.final_gripper_error <= 0.01 for e in result.episodes) / 2
    assert row["within_rate"] == within and row["success_rate"] == result.success_rate
    assert row["target_met"] is (within >= bench.TARGET)


def test_a_missing_model_fails_before_any_episode(bench, tmp_path, capsys):
    assert bench.main(["--model", str(tmp_path / "nothing"), "--quiet"]) == bench.EXIT_INVALID
    assert "no such model" in capsys.readouterr().err
