"""Evaluation cells on a local Ray (2 CPUs): a cell equals ``at-suite evaluate`` on the same seeds, a
cell whose policy fails is reported with its error, a rerun skips the finished cells."""

import json

import pytest

pytest.importorskip("ray")

from at_suite.cli import main  # noqa: E402
from at_suite.sweeps.driver import run_sweep  # noqa: E402
from at_suite.sweeps.spec import load_sweep  # noqa: E402

pytestmark = pytest.mark.slow

SPEC = """\
evaluate:
  seeds: {start: 3, episodes: 3}
  chunk: 2
  max_retries: 0
  cells:
    - {env: WaypointReach, horizon: 20, policy: [servo, missing_model.zip, agent]}
"""


@pytest.fixture(scope="module")
def sweep(ray_local, tmp_path_factory):
    base = tmp_path_factory.mktemp("sweep")
    spec = base / "tiny.yaml"
    spec.write_text(SPEC)
    out = base / "out"
    rc = main(["sweep", str(spec), "--out", str(out), "--quiet"])
    return spec, out, rc


def _episodes(record):
    return [{k: v for k, v in e.items() if k != "wall_time"} for e in record["per_episode"]]


def test_a_cell_equals_at_suite_evaluate_on_its_seeds(sweep, tmp_path):
    spec, out, rc = sweep
    doc = json.loads((out / "sweep.json").read_text())
    cell = doc["cells"][0]
    assert cell["status"] == "ok" and cell["tasks"] == 2  # seeds 3, 4 and 5 in two tasks
    single = tmp_path / "evaluate.json"
    assert main(["evaluate", "--env", "WaypointReach", "--horizon", "20", "--model", "servo", "--seed", "3",
                 "--episodes", "3", "--workers", "1", "--quiet", "--json", str(single)]) == 0
    expected = json.loads(single.read_text())
    assert [e["seed"] for e in cell["record"]["per_episode"]] == [3, 4, 5]
    assert [e["return"] for e in cell["record"]["per_episode"]] == [e["return"] for e in expected["per_episode"]]
    assert _episodes(cell["record"]) == _episodes(expected)
    ignore = {"wall_time", "eval_wall_time", "workers", "per_episode"}
    assert {k: v for k, v in cell["record"].items() if k not in ignore} == \
        {k: v for k, v in expected.items() if k not in ignore}


def test_a_model_cell_records_the_file_it_ran(sweep, tmp_path):
    from at_suite.agents.policies import SHIPPED_AGENT

    spec, out, rc = sweep
    cell = json.loads((out / "sweep.json").read_text())["cells"][2]
    single = tmp_path / "evaluate.json"
    assert main(["evaluate", "--env", "WaypointReach", "--horizon", "20", "--model", "agent", "--seed", "3",
                 "--episodes", "1", "--workers", "1", "--quiet", "--json", str(single)]) == 0
    assert cell["status"] == "ok" and cell["record"]["model"] == json.loads(single.read_text())["model"]
    assert cell["record"]["model"]["path"] == str(SHIPPED_AGENT) and cell["record"]["model"]["learning"] == "rl-push"


def test_a_cell_whose_policy_fails_is_reported_with_its_error(sweep):
    spec, out, rc = sweep
    assert rc == 1  # a cell failed
    doc = json.loads((out / "sweep.json").read_text())
    failed = doc["cells"][1]
    assert failed["status"] == "failed" and "no such model file: missing_model.zip" in failed["error"]
    table = (out / "sweep.md").read_text()
    assert "| WaypointReach | missing_model.zip | 3..5 | - | - | failed: " in table
    assert "no such model file: missing_model.zip" in table
    assert "| WaypointReach | servo | 3..5 |" in table and "| ok |" in table


def test_a_rerun_skips_the_finished_cells(sweep):
    spec, out, rc = sweep
    finished = (out / "cells" / f"{load_sweep(spec).evaluate.cells[0].cell_id}.json").read_text()
    result = run_sweep(spec, out, progress=False)
    assert result.tasks == 2  # the failed cell's two chunks only; the finished cell starts none
    assert result.failed == 1
    assert (out / "cells" / f"{load_sweep(spec).evaluate.cells[0].cell_id}.json").read_text() == finished
    json.loads((out / "sweep.json").read_text())


def test_at_suite_plot_draws_a_sweep_directory(sweep):
    spec, out, rc = sweep
    assert main(["plot", str(out)]) == 0
    assert (out / "plots" / "cells.png").stat().st_size > 0
