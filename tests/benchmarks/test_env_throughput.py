"""benchmarks/env_throughput.py: one short run prints stock Door, each env on both control paths and the
mj_step limit rows, with ratios to stock Door; an unknown env is refused."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def bench():
    spec = importlib.util.spec_from_file_location("env_throughput", ROOT / "benchmarks" / "env_throughput.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.slow
def test_short_run_rows_and_json(bench, tmp_path, capsys):
    out = tmp_path / "throughput.json"
    results = bench.main(["--envs", "WaypointReach", "--steps", "3", "--repeats", "1", "--warmup", "1",
                          "--clock", "cpu", "--json", str(out)])
    rows = [(r["env"], r["kind"]) for r in results["results"]]
    assert rows == [("Door (stock robosuite)", "env"), ("Door mj_step limit", "limit"),
                    ("WaypointReach robosuite control", "env"), ("WaypointReach fast path", "env"),
                    ("WaypointReach mj_step limit", "limit")]
    assert results["results"][0]["ratio_to_stock_door"] == 1.0
    assert results["results"][0]["ratio_to_stock_door_paired"] == 1.0
    assert all(r["steps_per_s_median"] > 0 for r in results["results"])
    written = json.loads(out.read_text())
    assert written["clock"] == "cpu" and written["results"][4]["env"] == "WaypointReach mj_step limit"
    printed = capsys.readouterr().out
    assert "WaypointReach mj_step limit" in printed and "vs Door" in printed


def test_unknown_env_refused(bench):
    with pytest.raises(SystemExit, match="not a waypoint env"):
        bench.main(["--envs", "Nope", "--steps", "1", "--repeats", "1"])
