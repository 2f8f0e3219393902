"""benchmarks/push_benchmark.py: rows compared with the scripted policy, the Markdown table, one short
real run (JSON and Markdown written), and Ctrl-C writing nothing."""

from __future__ import annotations

import importlib.util
import json
import math
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def bench():
    spec = importlib.util.spec_from_file_location("push_benchmark", ROOT / "benchmarks" / "push_benchmark.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _summary(policy: str, success: float, pushes: float) -> dict:
    return {"policy": policy, "episodes": 100, "max_pushes": 10, "success_rate": success,
            "pushes_to_success_mean": pushes, "invalid_action_rate": 0.0, "final_distance_median": 0.015,
            "final_distance_mean": 0.02, "control_steps_mean": 140.0, "wall_time": 1.0}


def test_models_put_scripted_first_without_repeats(bench):
    assert bench.model_list(["random", "agent", "random"]) == ["scripted", "random", "agent"]
    assert bench.model_list(["agent", "scripted"]) == ["scripted", "agent"]
    assert bench.default_models()[:2] == ["scripted", "random"]


def test_rows_compare_with_scripted_at_the_same_noise(bench):
    rows = bench.make_rows([
        ("scripted", 0.0, _summary("scripted", 0.97, 1.25)), ("random", 0.0, _summary("random", 0.3, 8.0)),
        ("run/best_model.zip", 0.0, _summary("run/best_model.zip", 0.93, 1.5)),
        ("scripted", 0.01, _summary("scripted", 0.9, 2.0)),
        ("run/best_model.zip", 0.01, _summary("run/best_model.zip", 0.8, float("nan")))])
    scripted, random, learned, scripted_noisy, learned_noisy = rows
    assert scripted["success_vs_scripted_points"] == 0 and scripted["pushes_vs_scripted_ratio"] == 1
    assert scripted["meets_target"] is True and scripted_noisy["meets_target"] is None
    assert random["meets_target"] is None
    assert learned["success_vs_scripted_points"] == pytest.approx(-4.0)
    assert learned["pushes_vs_scripted_ratio"] == pytest.approx(1.2)
    assert learned["meets_target"] is True
    assert learned_noisy["success_vs_scripted_points"] == pytest.approx(-10.0)
    assert math.isnan(learned_noisy["pushes_vs_scripted_ratio"]) and learned_noisy["meets_target"] is False


def test_markdown_table_has_a_row_per_evaluation(bench):
    rows = bench.make_rows([("scripted", 0.0, _summary("scripted", 1.0, 1.2)),
                            ("random", 0.0, _summary("random", 0.2, float("nan")))])
    args = bench.build_parser().parse_args(["--episodes", "100"])
    text = bench.markdown_table(rows, args, "python benchmarks/push_benchmark.py")
    lines = text.splitlines()
    table = [line for line in lines if line.startswith("|")]
    assert len(table) == 2 + len(rows)
    assert table[2].startswith("| scripted | 0 cm | 100% | 1.20 | 0.0% | 1.5 / 2.0 cm | 140 | – | – |")
    assert table[3].startswith("| random | 0 cm | 20% | – |") and "-80 pts" in table[3]
    assert "seeds 20000..20099" in lines[0] and "at most 10 pushes" in lines[0]


@pytest.mark.slow
def test_a_short_run_writes_json_and_markdown(bench, tmp_path, capsys):
    out_json, out_md = tmp_path / "push.json", tmp_path / "push.md"
    rc = bench.main(["--models", "random", "--episodes", "1", "--obs-noise", "0", "--quiet",
                     "--json", str(out_json), "--markdown", str(out_md)])
    assert rc == 0
    data = json.loads(out_json.read_text())  # strict JSON: NaN would not parse as a number here
    assert [r["model"] for r in data["rows"]] == ["scripted", "random"]
    assert data["seeds"] == [20000, 20000] and data["robot"] == "UR5e" and data["obs_noise"] == [0.0]
    assert all("per_episode" not in s for s in data["summaries"])
    assert out_md.read_text() in capsys.readouterr().out


def test_ctrl_c_writes_nothing(bench, tmp_path, monkeypatch, capsys):
    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(bench, "evaluate_row", interrupted)
    out_json, out_md = tmp_path / "push.json", tmp_path / "push.md"
    rc = bench.main(["--models", "scripted", "--episodes", "1", "--quiet", "--json", str(out_json),
                     "--markdown", str(out_md)])
    assert rc == bench.EXIT_INTERRUPTED
    assert not out_json.exists() and not out_md.exists() and list(tmp_path.iterdir()) == []
    assert "nothing written" in capsys.readouterr().err


def test_a_missing_model_fails_before_any_episode(bench, tmp_path, monkeypatch, capsys):
    def never(*args, **kwargs):
        raise AssertionError("no evaluation should start")

    monkeypatch.setattr(bench, "evaluate_row", never)
    rc = bench.main(["--models", str(tmp_path / "missing.zip"), "--quiet"])
    assert rc == bench.EXIT_INVALID
    assert "missing.zip" in capsys.readouterr().err
