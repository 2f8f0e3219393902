"""Training trials as Ray Tune trials, each one :func:`at_suite.agents.training.train` run.

Each trial trains into its own run directory ``DIR/trials/<trial name>``: checkpoints, ``run.json``,
``evaluations.json`` and the models exactly as ``at-suite train --out`` writes them. A trial reports to
Tune at every periodic evaluation (an sb3 callback, :class:`TuneReport`, that sees ``evaluations.json``
grow) and once at the end with the final evaluation. Resume is the package's own: running the sweep
again skips the trials whose ``run.json`` says finished and continues every other one from its run
directory's newest checkpoint (``train(..., resume=run_dir)``); a trial whose run directory holds nothing
to resume from starts over. A trial that raises is recorded in ``DIR/trials/<name>.error.json`` (its
error), which the report shows; the next run tries it again.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from . import require_ray
from .spec import Trial, TrainSweep

__all__ = ["TRIALS_DIR", "run_trials", "trial_dir", "trial_summary", "train_trial"]

TRIALS_DIR = "trials"


def trial_dir(out: str | Path, trial: Trial) -> Path:
    return Path(out).resolve() / TRIALS_DIR / trial.name


def _error_path(out: str | Path, trial: Trial) -> Path:
    return Path(out).resolve() / TRIALS_DIR / f"{trial.name}.error.json"


def _run_record(run_dir: Path) -> dict[str, Any] | None:
    try:
        return json.loads((run_dir / "run.json").read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError):
        return None


def _finished(run_dir: Path, trial: Trial) -> bool:
    run = _run_record(run_dir)
    return bool(run and run.get("finished") and not run.get("interrupted")
                and run.get("steps_done") == trial.config["total_steps"])


def trial_summary(out: str | Path, trial: Trial) -> dict[str, Any]:
    """The trial's entry in ``sweep.json``: its run directory, status (``ok``, ``failed``, ``unfinished``,
    ``pending``), steps done and final (or last) evaluation."""
    run_dir = trial_dir(out, trial)
    run = _run_record(run_dir)
    entry: dict[str, Any] = {"name": trial.name, "seed": trial.seed, "run_dir": str(run_dir),
                             "steps_done": (run or {}).get("steps_done", 0)}
    try:
        error = json.loads(_error_path(out, trial).read_text(encoding="utf-8"))["error"]
    except (OSError, json.JSONDecodeError, KeyError):
        error = None
    if _finished(run_dir, trial):
        entry.update(status="ok", evaluation=run.get("final_evaluation"))
    elif error is not None:
        entry.update(status="failed", error=error, evaluation=(run or {}).get("last_evaluation"))
    else:
        entry.update(status="unfinished" if run else "pending", evaluation=(run or {}).get("last_evaluation"))
    return entry


class _Report:
    """Reports the newest entry of ``evaluations.json`` to Tune whenever the file changes."""

    def __init__(self, run_dir: Path, report):
        self.path = run_dir / "evaluations.json"
        self.report = report
        self.seen: int | None = None

    def poll(self) -> None:
        try:
            stamp = os.stat(self.path).st_mtime_ns
        except OSError:
            return
        if stamp == self.seen:
            return
        self.seen = stamp
        try:
            evaluations = json.loads(self.path.read_text(encoding="utf-8"))
        except (OSError, json.JSONDecodeError):
            return
        if evaluations:
            self.report(_metrics(evaluations[-1]))


def _metrics(summary: dict[str, Any]) -> dict[str, Any]:
    """The numbers of an evaluation summary (Tune takes scalars)."""
    return {k: v for k, v in summary.items() if isinstance(v, (int, float)) and not isinstance(v, bool)}


def tune_callback(run_dir: Path, report):
    """An sb3 callback that calls ``report(metrics)`` after every periodic evaluation of the run in ``run_dir``."""
    from stable_baselines3.common.callbacks import BaseCallback

    class TuneReport(BaseCallback):
        def __init__(self):
            super().__init__()
            self.poller = _Report(run_dir, report)

        def _on_step(self) -> bool:
            self.poller.poll()
            return True

    return TuneReport()


def train_trial(trial: Trial, out: str | Path, report=None) -> dict[str, Any]:
    """Train (or resume, or read back) ``trial`` in ``DIR/trials/<name>``; its final evaluation."""
    from ..agents.training import train
    from ..errors import ConfigError

    run_dir = trial_dir(out, trial)
    callbacks = [tune_callback(run_dir, report)] if report is not None else []
    if not _finished(run_dir, trial):
        if _run_record(run_dir) is not None:
            try:
                train(dict(trial.config), run_dir, resume=run_dir, progress=False, callbacks=callbacks)
            except ConfigError:  # nothing to resume from (no complete checkpoint yet): start over
                train(dict(trial.config), run_dir, restart=True, progress=False, callbacks=callbacks)
        else:
            train(dict(trial.config), run_dir, progress=False, callbacks=callbacks)
    final = (_run_record(run_dir) or {}).get("final_evaluation") or {}
    if report is not None:
        report({**_metrics(final), "done": True})
    return final


def _trainable(config: dict[str, Any], trials: dict[str, Trial], out: str) -> None:
    """The Tune function trainable: ``config["trial"]`` names the trial of ``trials`` it trains."""
    from ray import tune

    train_trial(trials[config["trial"]], out, report=tune.report)


def run_trials(sweep: TrainSweep, out: str | Path, *, progress: bool = True) -> int:
    """Run the trials of ``sweep`` not finished in ``out`` as Tune trials (on the Ray this process is
    connected to); the number started. Each trial's failure is written to its ``.error.json``."""
    from ..outputs import write_json_atomic

    out = Path(out).resolve()
    todo = [t for t in sweep.trials if not _finished(trial_dir(out, t), t)]
    if progress and len(todo) < len(sweep.trials):
        print(f"{len(sweep.trials) - len(todo)}/{len(sweep.trials)} trials finished before: skipped", flush=True)
    if not todo:
        return 0
    tune = require_ray(tune=True)
    (out / TRIALS_DIR).mkdir(parents=True, exist_ok=True)
    for t in todo:
        _error_path(out, t).unlink(missing_ok=True)
    trainable = tune.with_resources(tune.with_parameters(_trainable, trials={t.name: t for t in todo}, out=str(out)),
                                    {"cpu": sweep.num_cpus, "gpu": sweep.num_gpus})
    tuner = tune.Tuner(
        trainable,
        param_space={"trial": tune.grid_search([t.name for t in todo])},
        tune_config=tune.TuneConfig(num_samples=1, trial_name_creator=_trial_name,
                                    trial_dirname_creator=_trial_name),
        run_config=tune.RunConfig(name="tune", storage_path=str(out), verbose=1 if progress else 0,
                                  failure_config=tune.FailureConfig(max_failures=0)),
    )
    results = tuner.fit()
    by_name = {t.name: t for t in todo}
    for result in results:
        trial = by_name[result.config["trial"]]
        if result.error is not None:
            write_json_atomic(_error_path(out, trial), {"error": _one_line(result.error)})
    return len(todo)


def _trial_name(tune_trial) -> str:
    """The Tune trial's name and folder under ``DIR/tune``: the sweep trial's name."""
    return tune_trial.config["trial"]


def _one_line(error: BaseException) -> str:
    cause = getattr(error, "cause", None)
    if isinstance(cause, BaseException):
        error = cause
    lines = str(error).strip().splitlines()
    return f"{type(error).__name__}: {lines[-1] if lines else ''}".strip()
