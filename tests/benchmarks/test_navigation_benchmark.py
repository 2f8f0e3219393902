"""benchmarks/navigation_benchmark.py: rows read from the evaluation summaries, the targets, the Markdown table,
one short real run (JSON and Markdown written), Ctrl-C and bad inputs writing nothing; benchmarks/_compare.py's
helpers."""

from __future__ import annotations

import importlib.util
import json
import math
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def _load(name: str):
    spec = importlib.util.spec_from_file_location(name, ROOT / "benchmarks" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def bench():
    return _load("navigation_benchmark")


@pytest.fixture(scope="module")
def compare(bench):  # loaded by the benchmark (it puts benchmarks/ on sys.path)
    import _compare

    return _compare


def _summary(policy: str, success: float, collision: float, steps: float = 60.0, ratio: float = 1.2) -> dict:
    return {"policy": policy, "episodes": 100, "max_steps": 500, "success_rate": success,
            "collision_rate": collision, "timeout_rate": 1.0 - success - collision, "mean_steps_to_goal": steps,
            "mean_path_ratio": ratio, "return_mean": 50.0, "return_std": 40.0, "wall_time": 2.0,
            "arena_size": [10.0, 10.0], "n_obstacles": 8}


def test_models_put_random_first_without_repeats(bench):
    assert bench.model_list(["agent", "random", "agent"]) == ["random", "agent"]
    assert bench.model_list(["run/best_model.zip"]) == ["random", "run/best_model.zip"]
    shipped = bench.shipped_agent("Navigation")
    assert bench.default_models() == ["random"] + (["agent"] if shipped.is_file() else [])


def test_rows_take_the_summary_metrics_as_they_are(bench):
    summaries = [("random", _summary("random", 0.0, 0.97, float("nan"), float("nan"))),
                 ("agent", _summary("agent", 0.93, 0.04, 61.5, 1.17))]
    random, agent = bench.make_rows(summaries)
    for row, (spec, s) in zip((random, agent), summaries):
        assert row["model"] == spec and row["policy"] == s["policy"] and row["max_steps"] == 500
        for key in bench.METRICS:
            assert row[key] == s[key] or (math.isnan(row[key]) and math.isnan(s[key]))
    assert random["meets_target"] is None and agent["meets_target"] is True


@pytest.mark.parametrize("success, collision, meets", [(0.9, 0.0, True), (0.89, 0.0, False), (0.95, 0.05, False),
                                                       (0.95, 0.049, True)])
def test_targets_are_90_percent_success_and_under_5_percent_collisions(bench, success, collision, meets):
    assert bench.meets_target("run/model.zip", _summary("m", success, collision)) is meets
    assert bench.meets_target("random", _summary("random", success, collision)) is None


def test_a_summary_without_a_metric_gives_nan(bench):
    s = _summary("agent", 0.5, 0.1)
    del s["mean_path_ratio"]
    (row,) = bench.make_rows([("agent", s)])
    assert math.isnan(row["mean_path_ratio"])


def test_markdown_table_has_a_row_per_policy(bench):
    rows = bench.make_rows([("random", _summary("random", 0.02, 0.98, 40.0, 1.5)),
                            ("agent", _summary("agent", 0.94, 0.03, 61.54, 1.174))])
    rows[0]["mean_steps_to_goal"] = float("nan")
    args = bench.build_parser().parse_args(["--episodes", "100"])
    text = bench.markdown_table(rows, args, "python benchmarks/navigation_benchmark.py",
                                {"arena_size": [10.0, 10.0], "n_obstacles": 8})
    lines = text.splitlines()
    table = [line for line in lines if line.startswith("|")]
    assert table[0] == "| policy | success | collision | timeout | steps to goal | path ratio | return |"
    assert len(table) == 2 + len(rows)
    assert table[2] == "| random | 2% | 98% | 0% | – | 1.50 | 50.0 |"
    assert table[3] == "| agent | 94% | 3% | 3% | 61.5 | 1.17 | 50.0 |"
    assert "seeds 20000..20099" in lines[0] and "at most 500 steps" in lines[0]
    assert "10 m × 10 m arena, 8 obstacles" in lines[0]
    assert "`python benchmarks/navigation_benchmark.py`" in lines[0]
    assert lines[-1] == "Targets: a learned policy >= 90% success and < 5% collisions."


def test_defaults(bench):
    args = bench.build_parser().parse_args([])
    assert (args.episodes, args.seed, args.models, args.json, args.markdown, args.quiet) == \
        (100, 20000, None, None, None, False)


@pytest.mark.slow
def test_a_short_run_writes_json_and_markdown(bench, tmp_path, capsys):
    out_json, out_md = tmp_path / "nav.json", tmp_path / "out" / "nav.md"
    rc = bench.main(["--models", "random", "--episodes", "1", "--quiet", "--json", str(out_json),
                     "--markdown", str(out_md)])
    assert rc == 0
    data = json.loads(out_json.read_text())  # strict JSON: NaN would not parse as a number here
    assert [r["model"] for r in data["rows"]] == ["random"]
    assert data["seeds"] == [20000, 20000] and data["env"] == "Navigation" and data["episodes"] == 1
    assert data["arena_size"] == [10.0, 10.0] and isinstance(data["n_obstacles"], int)
    (summary,) = data["summaries"]
    assert "per_episode" not in summary and summary["episodes"] == 1
    row = data["rows"][0]
    for key in ("success_rate", "collision_rate", "timeout_rate", "mean_steps_to_goal", "mean_path_ratio",
                "return_mean"):
        assert row[key] == summary[key]
    assert row["success_rate"] + row["collision_rate"] + row["timeout_rate"] == pytest.approx(1.0)
    assert out_md.read_text() in capsys.readouterr().out


def test_ctrl_c_writes_nothing(bench, tmp_path, monkeypatch, capsys):
    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(bench, "evaluate_row", interrupted)
    out_json, out_md = tmp_path / "nav.json", tmp_path / "nav.md"
    rc = bench.main(["--episodes", "1", "--quiet", "--json", str(out_json), "--markdown", str(out_md)])
    assert rc == bench.EXIT_INTERRUPTED == 130
    assert list(tmp_path.iterdir()) == []
    assert "navigation_benchmark: interrupted; nothing written" in capsys.readouterr().err


def test_a_missing_model_fails_before_any_episode(bench, tmp_path, monkeypatch, capsys):
    def never(*args, **kwargs):
        raise AssertionError("no evaluation should start")

    monkeypatch.setattr(bench, "evaluate_row", never)
    rc = bench.main(["--models", str(tmp_path / "missing.zip"), "--quiet"])
    assert rc == bench.EXIT_INVALID == 2
    assert "missing.zip" in capsys.readouterr().err


def test_a_bad_output_fails_before_any_episode(bench, tmp_path, monkeypatch, capsys):
    def never(*args, **kwargs):
        raise AssertionError("no evaluation should start")

    monkeypatch.setattr(bench, "evaluate_row", never)
    rc = bench.main(["--quiet", "--markdown", str(tmp_path)])
    assert rc == bench.EXIT_INVALID
    assert capsys.readouterr().err.startswith("navigation_benchmark: --markdown:")


def test_compare_helpers(compare):
    assert compare.unique_models("random", ["a", "random", "a", "b"]) == ["random", "a", "b"]
    assert compare.fmt(0.125, ".1%") == "12.5%" and compare.fmt(float("nan"), ".2f") == "–"
    assert compare.fmt(None, ".2f") == "–" and compare.fmt(0.015, ".1f", 100, " cm") == "1.5 cm"
    assert compare.ratio(3.0, 2.0) == 1.5 and math.isnan(compare.ratio(1.0, 0.0))
    assert math.isnan(compare.ratio(float("nan"), 1.0))
    assert compare.command_line("benchmarks/x.py", ["--json", "a b.json"]) == "python benchmarks/x.py --json 'a b.json'"
    assert compare.command_line("benchmarks/x.py", []) == "python benchmarks/x.py"


def test_run_with_bar_runs_the_jobs_in_order(compare):
    seen = []

    def job(name):
        def run(on_episode):
            for i in range(2):
                on_episode(i, None)
            seen.append(name)
            return name.upper()
        return run

    out = compare.run_with_bar([({"policy": n}, job(n)) for n in ("a", "b")], episodes=2, desc="x", quiet=True)
    assert out == ["A", "B"] and seen == ["a", "b"]


def test_write_text_atomic_leaves_no_temporary_file(compare, tmp_path):
    target = tmp_path / "sub" / "t.md"
    compare.write_text_atomic(target, "x\n")
    compare.write_text_atomic(target, "y\n")
    assert target.read_text() == "y\n" and [p.name for p in target.parent.iterdir()] == ["t.md"]
