"""Evaluation cells as Ray tasks, one per cell or seed chunk, each cell's record written when it ends.

:func:`run_cells` submits one task per chunk of a cell's seeds (:attr:`EvalSweep.chunk` episodes; a
whole cell by default) with :attr:`EvalSweep.num_cpus` CPUs and :attr:`EvalSweep.max_retries` retries.
A task runs :func:`at_suite.agents.evaluation.evaluate` on the env and policy that ``at-suite evaluate``
builds (:meth:`~at_suite.agents.parallel.EvaluationSpec.for_task`; the policy is loaded with the cell's
first seed, as ``evaluate --seed`` does), so a cell's episodes equal ``at-suite evaluate`` on the same
seeds. A Ray worker process keeps the env and policy of its last task and reuses them when its next task
is another chunk of the same task and policy.

A task that raises an :class:`~at_suite.errors.ATSuiteError` (a policy that does not load, a bad env
argument: the same on every try) is recorded as failed at once; any other error or a crashed worker is
retried by Ray, and recorded as failed with its error when the retries are spent. Nothing is dropped:
every cell ends with a record in ``DIR/cells/<cell id>.json``, written atomically
(:func:`~at_suite.agents.evaluation.write_json_atomic`): ``status`` ``ok`` with the ``evaluate`` record,
or ``failed`` with ``error``. A rerun skips the cells whose record says ``ok`` and runs the rest again.
"""

from __future__ import annotations

import dataclasses
import json
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..errors import ATSuiteError
from . import require_ray
from .spec import EvalCell, EvalSweep, SeedRange

__all__ = ["CELLS_DIR", "CellOutcome", "SweepRun", "cell_path", "read_cell", "run_cells", "run_chunk",
           "ray_init", "model_mismatch"]

CELLS_DIR = "cells"
"""The folder of the per-cell records inside a sweep's output directory."""

STATUS_OK, STATUS_FAILED = "ok", "failed"


def cell_path(out: str | Path, cell: EvalCell) -> Path:
    return Path(out) / CELLS_DIR / f"{cell.cell_id}.json"


def read_cell(out: str | Path, cell: EvalCell) -> dict[str, Any] | None:
    """The cell's record in ``out`` (None when there is none or it cannot be read)."""
    try:
        return json.loads(cell_path(out, cell).read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError):
        return None


@dataclass(frozen=True)
class CellOutcome:
    cell: EvalCell
    status: str
    record: Mapping[str, Any] | None = None
    error: str | None = None


@dataclass(frozen=True)
class SweepRun:
    """What :func:`run_cells` did: the cells it skipped (finished before), ran, and the tasks it started."""

    skipped: int
    ran: tuple[CellOutcome, ...]
    tasks: int
    wall_time: float


# ------------------------------------------------------------------------------------------ worker side

_worker_cache: dict[str, Any] = {}


def _task_key(cell: EvalCell, imports: Sequence[str]) -> str:
    d = cell.to_dict()
    del d["seeds"]
    return json.dumps({**d, "policy_seed": cell.seeds.start, "imports": list(imports)}, sort_keys=True)


def _worker_env(cell: EvalCell, imports: Sequence[str]):
    """``(env, policy_for, policy_name, model)`` of ``cell``, built once per worker process and task
    (``model``: the loaded file's :func:`~at_suite.agents.policies.model_record`)."""
    key = _task_key(cell, imports)
    if _worker_cache.get("key") == key:
        return _worker_cache["value"]
    old = _worker_cache.pop("value", None)
    _worker_cache.pop("key", None)
    if old is not None:
        old[0].close()
    from ..agents.parallel import EvaluationSpec
    from ..agents.policies import model_record

    if imports:
        from ..cli import _import_user_code

        _import_user_code(imports)
    template = cell.template
    if template is not None:
        from ..templates import load

        template = load(template)
    spec = EvaluationSpec.for_task(cell.env, template, cell.action, cell.policy, horizon=cell.horizon,
                                   robot=cell.robot, env_kwargs=cell.env_kwargs, imports=tuple(imports))
    env = spec.make_env()
    try:
        policy_for, name = spec.episode_policies(env, seed=cell.seeds.start)
        model = model_record(cell.policy, cell.env)  # the file this worker loaded, as at-suite evaluate records it
    except BaseException:
        env.close()
        raise
    _worker_cache.update(key=key, value=(env, policy_for, name, model))
    return env, policy_for, name, model


def run_chunk(cell: EvalCell, chunk: SeedRange, imports: Sequence[str] = (), threads: int = 1) -> dict[str, Any]:
    """Episodes ``chunk`` of ``cell`` (in this process): ``{"status": "ok", "result": EvaluationResult,
    "model": its record (:func:`~at_suite.agents.policies.model_record`), "wall_time": s}``, or
    ``{"status": "failed", "error": ...}`` for an :class:`ATSuiteError`."""
    import sys

    from ..agents.evaluation import evaluate

    started = time.perf_counter()
    try:
        env, policy_for, name, model = _worker_env(cell, imports)
        if "torch" in sys.modules:  # the task's CPUs, not every core of the machine
            sys.modules["torch"].set_num_threads(max(1, threads))
        result = evaluate(env, policy_for, episodes=chunk.episodes, seed=chunk.start, policy_name=name,
                          progress=False)
    except ATSuiteError as e:  # the same on every try: not retried
        return {"status": STATUS_FAILED, "error": f"{type(e).__name__}: {e}"}
    return {"status": STATUS_OK, "result": result, "model": model, "wall_time": time.perf_counter() - started}


# ------------------------------------------------------------------------------------------ driver side

def ray_init(address: str | None = None, **kwargs: Any) -> bool:
    """Connect to Ray unless connected already: a new local Ray on every core (``address`` None; ``kwargs``
    such as ``num_cpus`` go to ``ray.init``), or the cluster at ``address`` (``auto``, ``ray://host:port``,
    ``host:port``). True when it connected here (the caller then shuts it down)."""
    ray = require_ray()
    if ray.is_initialized():
        return False
    if address is not None:  # the cluster's own settings hold: only what the caller asks for
        ray.init(address=address, **{k: v for k, v in kwargs.items() if k != "num_cpus"})
    else:
        # "local": a new Ray here, never one a `ray start` on this machine left running (or its stale address)
        ray.init(**{"address": "local", "include_dashboard": False, **kwargs})
    return True


def _error_text(e: BaseException) -> str:
    """One line: the error a task raised (Ray's wrapper unwrapped), or what happened to its worker."""
    cause = getattr(e, "cause", None)
    if isinstance(cause, BaseException):
        e = cause
    text = str(e).strip().splitlines()
    return f"{type(e).__name__}: {text[-1] if text else ''}".strip()


def model_mismatch(parts: list[dict[str, Any]]) -> str | None:
    """The error of a cell whose finished chunks ran different model files (workers on machines with
    different copies): one cell must be one model. None when they agree."""
    digests = list(dict.fromkeys((p["model"] or {}).get("sha256") for p in parts))
    if len(digests) < 2:
        return None
    paths = list(dict.fromkeys((p["model"] or {}).get("path") for p in parts))
    return (f"its chunks ran {len(digests)} different model files (sha256 "
            f"{', '.join(str(d)[:12] for d in digests)}; {', '.join(map(str, paths))}); "
            f"give every worker the same model")


def _merge(cell: EvalCell, parts: list[dict[str, Any]]) -> dict[str, Any]:
    """The cell's record from its chunks' results (in seed order)."""
    from ..agents.evaluation import EVAL_WALL_TIME_KEY, WORKERS_KEY

    results = [p["result"] for p in parts]
    episodes = [e for r in results for e in r.episodes]
    merged = dataclasses.replace(results[0], episodes=episodes, workers=len(results))
    record = merged.to_dict()
    return {"model": parts[0]["model"], **record, WORKERS_KEY: len(results),
            EVAL_WALL_TIME_KEY: sum(p["wall_time"] for p in parts)}


def _write(out: Path, outcome: CellOutcome, tasks: int) -> None:
    from ..agents.evaluation import write_json_atomic

    data: dict[str, Any] = {"id": outcome.cell.cell_id, "label": outcome.cell.label, "cell": outcome.cell.to_dict(),
                            "status": outcome.status, "tasks": tasks}
    if outcome.record is not None:
        data["record"] = dict(outcome.record)
    if outcome.error is not None:
        data["error"] = outcome.error
    write_json_atomic(cell_path(out, outcome.cell), data)


def _summary(outcome: CellOutcome) -> str:
    if outcome.status != STATUS_OK:
        return f"{outcome.cell.label}: FAILED ({outcome.error})"
    r = outcome.record
    return (f"{outcome.cell.label}: success {r['success_rate']:.0%}, return {r['return_mean']:.1f} "
            f"+- {r['return_std']:.1f}")


def run_cells(sweep: EvalSweep, out: str | Path, *, address: str | None = None, imports: Sequence[str] = (),
              progress: bool = True, on_cell: Callable[[CellOutcome], None] | None = None,
              ray_options: Mapping[str, Any] | None = None) -> SweepRun:
    """Run the cells of ``sweep`` that ``out`` has no finished record of; write each cell's record as it
    ends. ``address``: see :func:`ray_init` (``ray_options`` go to ``ray.init``); ``imports``: modules
    or ``.py`` files each task imports first (``--import``). ``progress``: a bar over the cells (on a
    terminal) and a line per finished cell. Ray started here is shut down on return."""
    from tqdm.auto import tqdm

    out = Path(out)
    started = time.perf_counter()
    todo = [c for c in sweep.cells if (read_cell(out, c) or {}).get("status") != STATUS_OK]
    skipped = len(sweep.cells) - len(todo)
    if progress and skipped:
        print(f"{skipped}/{len(sweep.cells)} cells finished before: skipped", flush=True)
    if not todo:
        return SweepRun(skipped=skipped, ran=(), tasks=0, wall_time=time.perf_counter() - started)
    (out / CELLS_DIR).mkdir(parents=True, exist_ok=True)
    ray = require_ray()
    own = ray_init(address, **dict(ray_options or {}))
    outcomes: list[CellOutcome] = []
    try:
        threads = max(1, int(sweep.num_cpus))
        task = ray.remote(num_cpus=sweep.num_cpus, max_retries=sweep.max_retries, retry_exceptions=True)(run_chunk)
        imports = tuple(imports)
        refs: dict[Any, tuple[int, int]] = {}  # ref -> (cell index, chunk index)
        parts: list[list[dict[str, Any] | None]] = []
        for i, cell in enumerate(todo):
            chunks = cell.seeds.chunks(sweep.chunk)
            parts.append([None] * len(chunks))
            for k, chunk in enumerate(chunks):
                refs[task.remote(cell, chunk, imports, threads)] = (i, k)
        n_tasks = len(refs)
        bar = tqdm(total=len(todo), desc="sweep", unit="cell", disable=None if progress else True)
        pending = list(refs)
        try:
            while pending:
                ready, pending = ray.wait(pending, num_returns=1)
                for ref in ready:
                    i, k = refs[ref]
                    try:
                        part = ray.get(ref)
                    except Exception as e:  # noqa: BLE001 (a task whose retries are spent, a dead worker)
                        part = {"status": STATUS_FAILED, "error": _error_text(e)}
                    chunk = todo[i].seeds.chunks(sweep.chunk)[k]
                    if part["status"] != STATUS_OK and len(parts[i]) > 1:
                        part = {**part, "error": f"seeds {chunk.start}..{chunk.start + chunk.episodes - 1}: "
                                                 f"{part['error']}"}
                    parts[i][k] = part
                    if any(p is None for p in parts[i]):
                        continue
                    failed = [p for p in parts[i] if p["status"] != STATUS_OK]
                    error = failed[0]["error"] if failed else model_mismatch(parts[i])
                    outcome = (CellOutcome(todo[i], STATUS_FAILED, error=error) if error else
                               CellOutcome(todo[i], STATUS_OK, record=_merge(todo[i], parts[i])))
                    _write(out, outcome, len(parts[i]))
                    parts[i] = []  # the results are in the record now
                    outcomes.append(outcome)
                    bar.update(1)
                    if progress:
                        tqdm.write(_summary(outcome))
                    if on_cell is not None:
                        on_cell(outcome)
        except KeyboardInterrupt:
            for ref in pending:
                ray.cancel(ref, force=True)
            raise
        finally:
            bar.close()
    finally:
        if own:
            ray.shutdown()
    return SweepRun(skipped=skipped, ran=tuple(outcomes), tasks=n_tasks, wall_time=time.perf_counter() - started)
