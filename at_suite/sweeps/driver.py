"""``at-suite sweep SPEC --out DIR [--address ADDR]``: a spec's cells and trials on one Ray, then the report.

:func:`run_sweep` connects to Ray once (a local Ray on every core, or the cluster at ``address``), runs
the evaluation cells (:func:`~.cells.run_cells`), then the training trials (:func:`~.trials.run_trials`),
and writes ``sweep.json`` and ``sweep.md`` (:func:`~.report.write_report`), also after Ctrl-C, so that
the report always shows what has finished. The spec is copied to ``DIR/spec.yaml`` beside them.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from . import require_ray
from .spec import SweepSpec, load_sweep

__all__ = ["SweepResult", "run_sweep"]


@dataclass(frozen=True)
class SweepResult:
    spec: SweepSpec
    json_path: Path
    md_path: Path
    failed: int
    """Cells and trials that failed."""
    tasks: int
    """Ray tasks started for cells (0 when every cell had finished before)."""
    trials_run: int


def run_sweep(spec: SweepSpec | str | Path, out: str | Path, *, address: str | None = None,
              imports: Sequence[str] = (), progress: bool = True,
              ray_options: Mapping[str, Any] | None = None) -> SweepResult:
    """Run ``spec`` (a :class:`SweepSpec` or a spec file) into ``out``; see the module docstring."""
    from ..outputs import check_dir_writable
    from .report import write_report

    if not isinstance(spec, SweepSpec):
        spec = load_sweep(spec)
    out = check_dir_writable(out, "--out")
    if spec.train is not None:
        require_ray(tune=True)
    ray = require_ray()
    out.mkdir(parents=True, exist_ok=True)
    if spec.source is not None:
        source = Path(spec.source)
        if source.resolve() != (out / "spec.yaml").resolve():
            (out / "spec.yaml").write_text(source.read_text(encoding="utf-8"), encoding="utf-8")
    from .cells import ray_init, run_cells

    own = ray_init(address, **dict(ray_options or {}))
    tasks = trials_run = 0
    try:
        if spec.evaluate is not None:
            tasks = run_cells(spec.evaluate, out, imports=imports, progress=progress).tasks
        if spec.train is not None:
            from .trials import run_trials

            trials_run = run_trials(spec.train, out, imports=imports, progress=progress)
    finally:
        json_path, md_path = write_report(spec, out)
        if own:
            ray.shutdown()
    doc_failed = _failed(json_path)
    return SweepResult(spec=spec, json_path=json_path, md_path=md_path, failed=doc_failed, tasks=tasks,
                       trials_run=trials_run)


def _failed(json_path: Path) -> int:
    import json

    doc = json.loads(json_path.read_text(encoding="utf-8"))
    return sum(1 for entry in doc["cells"] + doc["trials"] if entry["status"] == "failed")
