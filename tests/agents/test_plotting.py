"""plotting.py: which PNGs a run directory gets, from its evaluations (no training needed)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from at_suite.agents.plotting import evaluation_series, plot_run
from at_suite.cli import main
from at_suite.errors import ATSuiteError


def _write(run, evals):
    run.mkdir(exist_ok=True)
    (run / "evaluations.json").write_text(json.dumps(evals))


def _eval(step, **extra):
    return {"step": step, "success_rate": 0.5, "return_mean": 1.0, "return_std": 0.5, **extra}


def test_a_run_that_records_collisions_gets_the_outcomes_plot(tmp_path, capsys):
    run = tmp_path / "nav"
    _write(run, [_eval(1000, collision_rate=0.4, timeout_rate=0.1, final_position_error_median=None),
                 _eval(2000, collision_rate=0.1, timeout_rate=0.0, final_position_error_median=None)])
    assert main(["plot", str(run)]) == 0
    assert sorted(p.name for p in (run / "plots").iterdir()) == ["evaluation.png", "outcomes.png"]
    assert "outcomes.png" in capsys.readouterr().out


def test_a_waypoint_run_has_no_outcomes_plot(tmp_path):
    run = tmp_path / "wp"
    _write(run, [_eval(1000, final_position_error_median=0.01, final_orientation_error_median=0.1)])
    assert [p.name for p in plot_run(run)] == ["evaluation.png"]


def test_series_read_null_and_missing_values_as_nan():
    s = evaluation_series([{"x": 0.5}, {"x": None}, {}], "x", scale=2)
    assert s[0] == 1.0 and np.isnan(s[1:]).all()


def test_an_empty_run_directory_is_an_error(tmp_path):
    with pytest.raises(ATSuiteError, match="nothing to plot"):
        plot_run(tmp_path)
