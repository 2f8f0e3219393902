"""Training trials on Ray Tune: a 200-step run of configs/tiny.yaml as ``at-suite train`` writes it,
reported to Tune at each evaluation under the driver's progress bar, skipped on a rerun; a trial whose
process is killed mid-run is reported failed, and a rerun resumes it from its checkpoint."""

import json
import os
import signal
import sys
from pathlib import Path

import pytest

pytest.importorskip("ray")

from ray import tune  # noqa: E402

from at_suite.sweeps.driver import run_sweep  # noqa: E402
from at_suite.sweeps.spec import load_sweep  # noqa: E402
from at_suite.sweeps.trials import run_trials  # noqa: E402

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[2]


def _spec(tmp_path, steps: int) -> Path:
    spec = tmp_path / "train.yaml"
    spec.write_text(f"""\
train:
  config: {ROOT / 'configs' / 'tiny.yaml'}
  steps: {steps}
  trials:
    - name: tiny
      overrides: {{eval: {{every_steps: 100, episodes: 1}}, env_kwargs: {{horizon: 20}}, checkpoint_every_steps: 100}}
""")
    return spec


def test_a_200_step_trial_trains_reports_to_tune_and_is_skipped_on_a_rerun(ray_local, tmp_path, capsys,
                                                                           monkeypatch):
    spec = _spec(tmp_path, 200)
    out = tmp_path / "out"
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True)  # the bar draws as on a terminal
    result = run_sweep(spec, out, progress=True)
    assert result.failed == 0 and result.trials_run == 1
    run_dir = out / "trials" / "tiny_seed0"
    run = json.loads((run_dir / "run.json").read_text())
    assert run["finished"] and run["steps_done"] == 200 and run["final_evaluation"]
    assert (run_dir / "final_model.zip").is_file() and (run_dir / "checkpoints").is_dir()
    reports = [json.loads(line) for line in (out / "tune" / "tiny_seed0" / "result.json").read_text().splitlines()]
    assert len(reports) == 3  # the evaluations at steps 100 and 200, then the final one
    assert [r["steps"] for r in reports] == [100, 200, 200]
    assert reports[-1]["done"] and reports[-1]["return_mean"] == run["final_evaluation"]["return_mean"]
    printed = capsys.readouterr()
    final = run["final_evaluation"]
    assert f"tiny_seed0: success {final['success_rate']:.0%}, return {final['return_mean']:.1f}" in printed.out
    assert "trials: 100%" in printed.err and "200/200" in printed.err  # the bar, in steps
    assert "Configuration for experiment" not in printed.out + printed.err  # Tune's own output is off
    assert "Trial status" not in printed.out + printed.err
    doc = json.loads((out / "sweep.json").read_text())
    assert [t["status"] for t in doc["trials"]] == ["ok"]
    assert "| tiny_seed0 | 200 |" in (out / "sweep.md").read_text()
    again = run_sweep(spec, out, progress=True)
    assert again.trials_run == 0 and again.failed == 0
    assert "1/1 trials finished before: skipped" in capsys.readouterr().out


class _KillAt(tune.Callback):
    """Kills the trial's training process (SIGKILL, the PID its run directory's lock names) when it
    reports ``steps`` at or past ``at``."""

    def __init__(self, run_dir: Path, at: int):
        self.run_dir, self.at, self.killed = run_dir, at, None

    def on_trial_result(self, iteration, trials, trial, result, **info):
        if self.killed is None and result.get("steps", 0) >= self.at:
            pid = int((self.run_dir / ".lock").read_text())
            assert pid != os.getpid()  # a Ray worker, never this process
            os.kill(pid, signal.SIGKILL)
            self.killed = result["steps"]


def test_a_trial_killed_mid_run_is_reported_and_a_rerun_resumes_it_from_its_checkpoint(ray_local, tmp_path):
    spec = _spec(tmp_path, 500)
    out = tmp_path / "out"
    run_dir = out / "trials" / "tiny_seed0"
    kill = _KillAt(run_dir, 200)
    assert run_trials(load_sweep(spec).train, out, progress=False, callbacks=[kill]) == 1
    assert kill.killed == 200
    killed = json.loads((run_dir / "run.json").read_text())
    assert not killed["finished"] and 100 <= killed["steps_done"] < 500
    assert json.loads((out / "trials" / "tiny_seed0.error.json").read_text())["error"]

    result = run_sweep(spec, out, progress=False)
    assert result.failed == 0 and result.trials_run == 1
    run = json.loads((run_dir / "run.json").read_text())
    assert run["finished"] and run["steps_done"] == 500
    [resume] = run["resumes"]
    assert Path(resume["from"]).parent == run_dir / "checkpoints" and resume["steps"] in (100, 200)
    assert run["steps_before"] == resume["steps"]
    steps = [e["step"] for e in json.loads((run_dir / "evaluations.json").read_text())]
    assert steps == [100, 200, 300, 400, 500]  # continued, not started over
    assert not (out / "trials" / "tiny_seed0.error.json").exists()
    assert [t["status"] for t in json.loads((out / "sweep.json").read_text())["trials"]] == ["ok"]
