"""A training trial on Ray Tune: a 200-step run of configs/tiny.yaml as ``at-suite train`` writes it,
reported to Tune at each evaluation; a rerun skips it."""

import json
from pathlib import Path

import pytest

pytest.importorskip("ray")

from at_suite.sweeps.driver import run_sweep  # noqa: E402

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[2]


def test_a_200_step_trial_trains_reports_to_tune_and_is_skipped_on_a_rerun(ray_local, tmp_path):
    spec = tmp_path / "train.yaml"
    spec.write_text(f"""\
train:
  config: {ROOT / 'configs' / 'tiny.yaml'}
  steps: 200
  trials:
    - name: tiny
      overrides: {{eval: {{every_steps: 100, episodes: 1}}, env_kwargs: {{horizon: 20}}, checkpoint_every_steps: 100}}
""")
    out = tmp_path / "out"
    result = run_sweep(spec, out, progress=False)
    assert result.failed == 0 and result.trials_run == 1
    run_dir = out / "trials" / "tiny_seed0"
    run = json.loads((run_dir / "run.json").read_text())
    assert run["finished"] and run["steps_done"] == 200 and run["final_evaluation"]
    assert (run_dir / "final_model.zip").is_file() and (run_dir / "checkpoints").is_dir()
    reports = [json.loads(line) for line in (out / "tune" / "tiny_seed0" / "result.json").read_text().splitlines()]
    assert len(reports) == 3  # the evaluations at steps 100 and 200, then the final one
    assert reports[-1]["done"] and reports[-1]["return_mean"] == run["final_evaluation"]["return_mean"]
    doc = json.loads((out / "sweep.json").read_text())
    assert [t["status"] for t in doc["trials"]] == ["ok"]
    assert "| tiny_seed0 | 200 |" in (out / "sweep.md").read_text()
    again = run_sweep(spec, out, progress=False)
    assert again.trials_run == 0 and again.failed == 0
