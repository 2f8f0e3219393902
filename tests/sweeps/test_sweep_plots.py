"""The sweep plot's grouping of evaluation cells (pure: no Ray, no figure)."""

from __future__ import annotations

import json

from at_suite.sweeps.cells import model_mismatch
from at_suite.sweeps.plots import cell_grid, plot_sweep


def _cell(policy: str, env: str = "WaypointReach", template=None, action=None, start: int = 100,
          env_kwargs=None, status: str = "ok") -> dict:
    cell = {"env": env, "template": template, "action": action, "policy": policy,
            "seeds": {"start": start, "episodes": 10}, "env_kwargs": env_kwargs or {}, "horizon": None, "robot": None}
    record = {"success_rate": 0.5, "return_mean": 1.0, "return_std": 0.1} if status == "ok" else None
    return {"cell": cell, "status": status, "record": record}


def test_cells_are_grouped_by_task_with_one_slot_per_policy():
    cells = [_cell("servo"), _cell("runs/x/best_model.zip"), _cell("servo", "BallValve", "ball_valve", "push_turn"),
             _cell("agent", "BallValve", "ball_valve", "push_turn", status="failed")]
    groups, policies, grid = cell_grid(cells)
    assert groups == ["WaypointReach", "ball_valve:push_turn"]
    assert policies == ["servo", "best_model.zip", "agent"]  # a model path by its file name
    assert grid[0, 0] is cells[0] and grid[0, 1] is cells[1] and grid[1, 0] is cells[2] and grid[1, 2] is cells[3]
    assert (1, 1) not in grid and (0, 2) not in grid  # no such cell: a gap, not a zero


def test_groups_of_one_task_are_told_apart_by_their_setting():
    cells = [_cell("servo", env_kwargs={"n_waypoints": 1}), _cell("servo", env_kwargs={"n_waypoints": 3}),
             _cell("servo", start=200, env_kwargs={"n_waypoints": 3})]
    groups, policies, _ = cell_grid(cells)
    assert groups == ["WaypointReach\nseeds 100+10, n_waypoints=1", "WaypointReach\nseeds 100+10, n_waypoints=3",
                      "WaypointReach\nseeds 200+10, n_waypoints=3"]
    assert policies == ["servo"]


def test_a_sweep_with_a_failed_cell_is_drawn(tmp_path):
    doc = {"cells": [_cell("servo"), _cell("agent", status="failed")], "trials": []}
    (tmp_path / "sweep.json").write_text(json.dumps(doc))
    (path,) = plot_sweep(tmp_path)
    assert path == tmp_path / "plots" / "cells.png" and path.stat().st_size > 0


def test_two_models_of_one_file_name_keep_their_own_slots():
    cells = [_cell("runs/a/best_model.zip"), _cell("runs/b/best_model.zip"), _cell("runs/c/final.zip")]
    groups, policies, grid = cell_grid(cells)
    assert policies == ["runs/a/best_model.zip", "runs/b/best_model.zip", "final.zip"]
    assert [grid[0, j] for j in range(3)] == cells


def test_a_cell_whose_chunks_ran_different_model_files_is_named():
    record = {"path": "/a/m.zip", "sha256": "1" * 64, "learning": "rl"}
    assert model_mismatch([{"model": record}, {"model": dict(record)}]) is None
    assert model_mismatch([{"model": None}, {"model": None}]) is None  # a named policy
    error = model_mismatch([{"model": record}, {"model": {**record, "path": "/b/m.zip", "sha256": "2" * 64}}])
    assert error.startswith("its chunks ran 2 different model files (sha256 111111111111, 222222222222; /a/m.zip, /b/m.zip)")
