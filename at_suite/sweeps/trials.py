"""Training trials as Ray Tune trials, each one :func:`at_suite.agents.training.train` run.

Each trial trains into its own run directory ``DIR/trials/<trial name>``: checkpoints, ``run.json``,
``evaluations.json`` and the models exactly as ``at-suite train --out`` writes them. A trial reports to
Tune at every periodic evaluation (an sb3 callback, ``TuneReport``, that sees ``evaluations.json``
grow: the evaluation's numbers and ``steps``) and once at the end with the final evaluation (``done``).
Resume is the package's own, not ``Tuner.restore``: running the sweep again skips the trials whose
``run.json`` says finished and continues every other one from its run directory's newest checkpoint
(``train(..., resume=run_dir)``); a trial whose run directory holds nothing to resume from starts over.
A trial that raises or whose process dies is not retried within the run (``max_failures=0``); its error
is recorded in ``DIR/trials/<name>.error.json``, which the report shows, and the next run tries it again.

Progress: the driver draws one bar over the trials (:class:`TrialProgress`), in training steps (the
trials' summed ``total_steps``), advanced by the ``steps`` each trial reports at its evaluations, with
the trials finished before counted whole and unfinished ones by their steps done from the start, and
prints one line per trial that ends (:func:`trial_line`). Ray Tune's own output stays off, and Ctrl-C
raises ``KeyboardInterrupt`` on the driver (:data:`_TUNE_ENV`).
"""

from __future__ import annotations

import contextlib
import json
import os
from collections.abc import Collection, Mapping, Sequence
from pathlib import Path
from typing import Any

from . import require_ray
from .spec import Trial, TrainSweep

__all__ = ["TRIALS_DIR", "TrialProgress", "run_trials", "trial_dir", "trial_line", "trial_summary", "train_trial"]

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


class TrialProgress:
    """The driver's count over a sweep's trials, for its progress bar.

    ``totals`` maps each trial's name to its ``total_steps`` (None when unknown); ``done`` to the steps it
    had done before this run (an unfinished trial's ``run.json``), ``ended`` names the trials finished
    before. :attr:`unit` is ``step`` when every total is known, else ``trial``; :attr:`total` is the summed
    steps (or the number of trials) and :attr:`position` what is counted so far: a trial counts the
    largest ``steps`` it reported (at most its total), and a trial that ended (finished or failed) its whole
    total (one, by trial).
    """

    def __init__(self, totals: Mapping[str, int | None], done: Mapping[str, int] | None = None,
                 ended: Collection[str] = ()):
        self.totals = dict(totals)
        self.by_steps = all(isinstance(v, int) and v > 0 for v in self.totals.values())
        self.counted = dict.fromkeys(self.totals, 0)
        for name, steps in (done or {}).items():
            self._count(name, steps if self.by_steps else 0)
        for name in ended:
            self.end(name)

    @property
    def unit(self) -> str:
        return "step" if self.by_steps else "trial"

    @property
    def total(self) -> int:
        return sum(self.totals.values()) if self.by_steps else len(self.totals)

    @property
    def position(self) -> int:
        return sum(self.counted.values())

    def _whole(self, name: str) -> int:
        return self.totals[name] if self.by_steps else 1

    def _count(self, name: str, value: int) -> int:
        old = self.counted[name]
        self.counted[name] = max(old, min(int(value), self._whole(name)))
        return self.counted[name] - old

    def report(self, name: str, result: Mapping[str, Any]) -> int:
        """Count a result trial ``name`` reported (its ``steps``; ``done`` ends it); how far :attr:`position`
        moved."""
        if result.get("done"):
            return self.end(name)
        steps = result.get("steps")
        if not self.by_steps or isinstance(steps, bool) or not isinstance(steps, (int, float)):
            return 0
        return self._count(name, int(steps))

    def end(self, name: str) -> int:
        """Count trial ``name`` whole (it ended); how far :attr:`position` moved."""
        return self._count(name, self._whole(name))


def trial_line(entry: Mapping[str, Any]) -> str:
    """One line on a trial from its :func:`trial_summary` entry (printed when it ends)."""
    name, ev = entry["name"], entry.get("evaluation") or {}
    if entry["status"] == "failed":
        return f"{name}: FAILED ({entry.get('error')})"
    if entry["status"] != "ok":
        return f"{name}: {entry['status']} at {entry.get('steps_done', 0)} steps"
    if "success_rate" not in ev or "return_mean" not in ev:
        return f"{name}: done, {entry.get('steps_done', 0)} steps"
    return (f"{name}: success {ev['success_rate']:.0%}, return {ev['return_mean']:.1f} "
            f"+- {ev.get('return_std', 0.0):.1f} ({entry.get('steps_done', 0)} steps)")


def _progress_callback(tune, count: TrialProgress, bar, out: Path, trials: Mapping[str, Trial]):
    """A Tune callback (on the driver) that advances ``bar`` as the trials report and prints a line per
    trial that ends. Tune pickles its callbacks with the experiment's state: the copy has no bar."""
    from tqdm.auto import tqdm

    class Progress(tune.Callback):
        def __init__(self, count, bar, out, trials):
            self.count, self.bar, self.out, self.trials = count, bar, out, trials

        def __getstate__(self):
            return {**self.__dict__, "bar": None}

        def _advance(self, moved: int) -> None:
            if self.bar is not None:
                self.bar.update(moved)

        def on_trial_result(self, iteration, trials, trial, result, **info):
            self._advance(self.count.report(trial.config["trial"], result))

        def on_trial_complete(self, iteration, trials, trial, **info):
            name = trial.config["trial"]
            self._advance(self.count.end(name))
            tqdm.write(trial_line(trial_summary(self.out, self.trials[name])))

        def on_trial_error(self, iteration, trials, trial, **info):
            name = trial.config["trial"]
            self._advance(self.count.end(name))
            text = [line.strip() for line in str(trial.get_error() or "").splitlines() if line.strip()]
            tqdm.write(trial_line({"name": name, "status": "failed", "error": text[-1] if text else "see DIR/tune"}))

    return Progress(count, bar, out, trials)


class _Report:
    """Reports the newest entry of ``evaluations.json`` to Tune whenever the file changes (its numbers,
    and ``steps``: the training steps at that evaluation)."""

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
            from ..agents.evaluation import STEP_KEY

            self.report({**_metrics(evaluations[-1]), "steps": evaluations[-1][STEP_KEY]})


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


def train_trial(trial: Trial, out: str | Path, report=None, imports: Sequence[str] = ()) -> dict[str, Any]:
    """Train (or resume, or read back) ``trial`` in ``DIR/trials/<name>``; its final evaluation.
    ``imports``: modules or ``.py`` files imported first (``--import``: the code that registers a user's env)."""
    from ..agents.training import train
    from ..errors import ConfigError

    if imports:
        from ..cli import _import_user_code

        _import_user_code(imports)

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
    run = _run_record(run_dir) or {}
    final = run.get("final_evaluation") or {}
    if report is not None:
        report({**_metrics(final), "steps": run.get("steps_done", 0), "done": True})
    return final


def _trainable(config: dict[str, Any], trials: dict[str, Trial], out: str, imports: Sequence[str] = ()) -> None:
    """The Tune function trainable: ``config["trial"]`` names the trial of ``trials`` it trains."""
    from ray import tune

    train_trial(trials[config["trial"]], out, report=tune.report, imports=imports)


def run_trials(sweep: TrainSweep, out: str | Path, *, imports: Sequence[str] = (), progress: bool = True,
               callbacks: Collection[Any] = ()) -> int:
    """Run the trials of ``sweep`` not finished in ``out`` as Tune trials (on the Ray this process is
    connected to); the number started. Each trial's failure is written to its ``.error.json``.
    ``progress``: a bar over the trials' steps (on a terminal) and a line per trial that ends.
    ``callbacks``: more Ray Tune callbacks for the driver (tests use one to kill a trial); ``imports``:
    modules or ``.py`` files each trial imports first (``--import``)."""
    from tqdm.auto import tqdm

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
    by_name = {t.name: t for t in todo}
    callbacks = list(callbacks)
    bar = None
    if progress:
        count = TrialProgress({t.name: t.config.get("total_steps") for t in sweep.trials},
                              done={t.name: (_run_record(trial_dir(out, t)) or {}).get("steps_done", 0)
                                    for t in todo},
                              ended=[t.name for t in sweep.trials if t.name not in by_name])
        bar = tqdm(total=count.total, initial=count.position, desc="trials", unit=count.unit, disable=None)
        callbacks.append(_progress_callback(tune, count, bar, out, by_name))
    trainable = tune.with_resources(tune.with_parameters(_trainable, trials=by_name, out=str(out),
                                                         imports=tuple(imports)),
                                    {"cpu": sweep.num_cpus, "gpu": sweep.num_gpus})
    tuner = tune.Tuner(
        trainable,
        param_space={"trial": tune.grid_search([t.name for t in todo])},
        tune_config=tune.TuneConfig(num_samples=1, trial_name_creator=_trial_name,
                                    trial_dirname_creator=_trial_name),
        run_config=tune.RunConfig(name="tune", storage_path=str(out), verbose=0, callbacks=callbacks,
                                  failure_config=tune.FailureConfig(max_failures=0)),
    )
    try:
        with _tune_env():
            results = tuner.fit()
    finally:
        if bar is not None:
            bar.close()
    for result in results:
        trial = by_name[result.config["trial"]]
        if result.error is not None:
            write_json_atomic(_error_path(out, trial), {"error": _one_line(result.error)})
    return len(todo)


_TUNE_ENV = {"RAY_AIR_NEW_OUTPUT": "0", "TUNE_DISABLE_SIGINT_HANDLER": "1"}
"""Tune's settings while our tuner runs: its legacy output engine, which ``verbose=0`` silences whole
(the new one prints a header at every verbosity), and no SIGINT handler of its own, so that Ctrl-C stops
the sweep as it stops the cells (``KeyboardInterrupt``) instead of ending the Tune run normally. Its
run's INFO log lines are held back too (warnings pass)."""


@contextlib.contextmanager
def _tune_env():
    import logging

    before = {k: os.environ.get(k) for k in _TUNE_ENV}
    os.environ.update(_TUNE_ENV)
    log = logging.getLogger("ray.tune.tune")
    level = log.level
    log.setLevel(max(level, logging.WARNING))
    try:
        yield
    finally:
        log.setLevel(level)
        for k, v in before.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def _trial_name(tune_trial) -> str:
    """The Tune trial's name and folder under ``DIR/tune``: the sweep trial's name."""
    return tune_trial.config["trial"]


def _one_line(error: BaseException) -> str:
    cause = getattr(error, "cause", None)
    if isinstance(cause, BaseException):
        error = cause
    lines = str(error).strip().splitlines()
    return f"{type(error).__name__}: {lines[-1] if lines else ''}".strip()
