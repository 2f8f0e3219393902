"""A sweep directory's merged results: ``sweep.json`` (every cell's record) and ``sweep.md`` (a table).

``sweep.json``: ``{"kind": "at_suite.sweep", "spec": <spec file or null>, "cells": [...], "trials": [...]}``;
each cell entry is its record from ``cells/<id>.json`` (``status`` ``ok`` with the ``evaluate`` record
under ``record``, ``failed`` with ``error``) or ``{"status": "pending"}`` for a cell not run yet; each
trial entry names its run directory, its status and its final evaluation. ``sweep.md`` has one row per
cell (success rate, return mean ± std; a failed cell shows ``failed`` and its error) and one per trial.
No Ray is needed to write or read them.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from .spec import SweepSpec

__all__ = ["SWEEP_JSON", "SWEEP_MD", "SWEEP_KIND", "collect", "write_report", "markdown_table", "is_sweep_dir"]

SWEEP_JSON = "sweep.json"
SWEEP_MD = "sweep.md"
SWEEP_KIND = "at_suite.sweep"
"""The ``kind`` of ``sweep.json`` (how ``at-suite plot`` tells a sweep directory from a run directory)."""


def is_sweep_dir(path: str | Path) -> bool:
    """Whether ``path`` holds a ``sweep.json`` written by :func:`write_report`."""
    try:
        return json.loads(Path(path, SWEEP_JSON).read_text(encoding="utf-8")).get("kind") == SWEEP_KIND
    except (OSError, json.JSONDecodeError, AttributeError):
        return False


def collect(spec: SweepSpec, out: str | Path) -> dict[str, Any]:
    """The merged document of ``spec``'s cells and trials as ``out`` holds them now."""
    from .cells import read_cell

    out = Path(out)
    cells = []
    for cell in spec.evaluate.cells if spec.evaluate else ():
        record = read_cell(out, cell)
        cells.append(record if record is not None else
                     {"id": cell.cell_id, "label": cell.label, "cell": cell.to_dict(), "status": "pending"})
    trials = []
    if spec.train is not None:
        from .trials import trial_summary

        trials = [trial_summary(out, t) for t in spec.train.trials]
    return {"kind": SWEEP_KIND, "spec": spec.source, "cells": cells, "trials": trials}


def _fmt(value: Any, spec: str) -> str:
    return "n/a" if value is None else format(value, spec)


def markdown_table(doc: dict[str, Any]) -> str:
    """``sweep.md``'s text."""
    lines = []
    if doc["cells"]:
        lines += ["| cell | policy | seeds | success | return (mean ± std) | status |", "|---|---|---|---|---|---|"]
        for c in doc["cells"]:
            cell = c["cell"]
            task = f"{cell['template']}:{cell['action']}" if cell.get("template") else cell["env"]
            seeds = f"{cell['seeds']['start']}..{cell['seeds']['start'] + cell['seeds']['episodes'] - 1}"
            if c["status"] == "ok":
                r = c["record"]
                lines.append(f"| {task} | {cell['policy']} | {seeds} | {r['success_rate']:.0%} | "
                             f"{r['return_mean']:.1f} ± {r['return_std']:.1f} | ok |")
            else:
                error = str(c.get("error", "")).replace("|", "\\|")
                lines.append(f"| {task} | {cell['policy']} | {seeds} | - | - | {c['status']}"
                             f"{': ' + error if error else ''} |")
    if doc["trials"]:
        if lines:
            lines.append("")
        lines += ["| trial | steps | success | return (mean ± std) | status |", "|---|---|---|---|---|"]
        for t in doc["trials"]:
            ev = t.get("evaluation") or {}
            ret = (f"{_fmt(ev.get('return_mean'), '.1f')} ± {_fmt(ev.get('return_std'), '.1f')}" if ev else "-")
            success = _fmt(ev.get("success_rate"), ".0%") if ev else "-"
            error = f": {t['error']}" if t.get("error") else ""
            lines.append(f"| {t['name']} | {t.get('steps_done', 0)} | {success} | {ret} | {t['status']}{error} |")
    return "\n".join(lines) + "\n"


def write_report(spec: SweepSpec, out: str | Path) -> tuple[Path, Path]:
    """Write ``sweep.json`` and ``sweep.md`` in ``out`` (atomically); their paths."""
    from ..outputs import write_json_atomic

    out = Path(out)
    doc = collect(spec, out)
    write_json_atomic(out / SWEEP_JSON, doc)
    md = out / SWEEP_MD
    tmp = md.with_name(f".{md.name}.tmp")
    tmp.write_text(markdown_table(doc), encoding="utf-8")
    tmp.replace(md)
    return out / SWEEP_JSON, md
