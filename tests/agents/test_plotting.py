"""plotting.py: which PNGs a run directory gets, from its evaluations and its workers' monitor files (no training needed)."""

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


def _monitor(run, worker, lengths, success):
    (run / "monitor").mkdir(parents=True, exist_ok=True)
    rows = "".join(f"{float(n)},{n},1.0,{success}\n" for n in lengths)
    (run / "monitor" / f"{worker}.monitor.csv").write_text('#{"t_start": 0}\nr,l,t,is_success\n' + rows)


def test_the_training_curve_leaves_out_the_mix_env_workers(tmp_path):
    from at_suite.agents.plotting import load_monitor

    run = tmp_path / "mix"
    for worker in range(3):
        _monitor(run, worker, [10, 20] if worker < 2 else [500], "True" if worker < 2 else "False")
    steps, returns, success = load_monitor(run)
    assert len(steps) == 5 and list(returns[-1:]) == [500.0]  # no config: every worker
    (run / "config.json").write_text(json.dumps({"env": "WaypointReach", "n_envs": 3,
                                                 "mix_envs": [{"env": "WaypointDoor", "env_kwargs": {}}]}))
    steps, returns, success = load_monitor(run)
    assert list(steps) == [30.0, 30.0, 90.0, 90.0]  # worker steps times the 3 workers in lockstep
    assert list(returns) == [10.0, 10.0, 20.0, 20.0] and success.all()
