"""benchmarks/compare_runs.py: evaluations and TensorBoard scalars of run directories, side by side."""

from __future__ import annotations

import json

import pytest


def _run(tmp_path, name, evaluations, scalars=()):
    run = tmp_path / name
    run.mkdir()
    (run / "evaluations.json").write_text(json.dumps(evaluations))
    if scalars:
        from torch.utils.tensorboard import SummaryWriter

        writer = SummaryWriter(str(run / "tb" / "SAC_1"))
        for tag, step, value in scalars:
            writer.add_scalar(tag, value, step)
        writer.close()
    return run


def test_runs_are_tabled_by_step_with_their_scalars_and_plotted(tmp_path, load_benchmark, capsys):
    cmp = load_benchmark("compare_runs")
    a = _run(tmp_path, "a", [{"step": 10, "success_rate": 0.0, "waypoints_reached_mean": 0.5},
                             {"step": 20, "success_rate": 0.25, "waypoints_reached_mean": 1.5}],
             [("train/x", 5, 1.0), ("train/x", 15, 2.0), ("train/x", 20, 3.0)])
    b = _run(tmp_path, "b", [{"step": 10, "success_rate": 0.5}], [("train/x", 10, 7.0), ("train/x", 30, 9.0)])
    assert cmp.read_scalars(a, "train/x") == [(5, 1.0), (15, 2.0), (20, 3.0)]
    assert cmp.value_at([(5, 1.0), (15, 2.0)], 4) is None and cmp.value_at([(5, 1.0), (15, 2.0)], 14) == 1.0
    png = tmp_path / "curves.png"
    assert cmp.main([str(a), str(b), "--column", "waypoints_reached_mean", "--tag", "train/x",
                     "--plot", str(png)]) == 0
    rows = capsys.readouterr().out.splitlines()
    assert rows[0] == ("| step | a success_rate | a waypoints_reached_mean | b success_rate | b waypoints_reached_mean "
                       "| a train/x | b train/x |")
    assert rows[2] == "| 10 | 0% | 0.5 | 50% | - | 1 | 7 |"
    assert rows[3] == "| 20 | 25% | 1.5 | - | - | 3 | - |"  # b was not evaluated at 20: no scalar either
    assert rows[4] == "train/x a: min 1, median 2, max 3 over 3 values (steps 5-20)"
    assert rows[5] == "train/x b: min 7, median 8, max 9 over 2 values (steps 10-30)"
    assert png.stat().st_size > 1000


@pytest.mark.parametrize("content, message", [
    (None, r"evaluations.json: no such file"),
    ("{not json", r"evaluations.json: cannot read"),
    (json.dumps([{"success_rate": 1.0}]), r"expected a list of evaluation records, each with an integer 'step'"),
])
def test_a_directory_without_evaluations_is_named(tmp_path, load_benchmark, capsys, content, message):
    cmp = load_benchmark("compare_runs")
    run = tmp_path / "r"
    run.mkdir()
    if content is not None:
        (run / "evaluations.json").write_text(content)
    assert cmp.main([str(run)]) == cmp.EXIT_INVALID
    assert message in capsys.readouterr().err


def test_a_tag_no_run_logged_is_an_error(tmp_path, load_benchmark, capsys):
    cmp = load_benchmark("compare_runs")
    run = _run(tmp_path, "a", [{"step": 10, "success_rate": 0.0}])
    assert cmp.main([str(run), "--tag", "train/missing"]) == cmp.EXIT_INVALID
    assert "--tag train/missing: no run logged it" in capsys.readouterr().err
