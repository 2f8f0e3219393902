"""PNGs of a sweep directory (``at-suite plot DIR`` on a directory with ``sweep.json``).

``cells.png``: one bar per evaluation cell, success rate and return mean ± std (a failed or pending cell
is a hatched empty bar labelled with its status); ``trials.png``: each training trial's evaluation
success rate and return against training steps (its run directory's ``evaluations.json``). Reads the
JSON only (no Ray).
"""

from __future__ import annotations

import json
from pathlib import Path

from ..errors import ATSuiteError
from .report import SWEEP_JSON

__all__ = ["plot_sweep"]


def _cell_label(c: dict) -> str:
    cell = c["cell"]
    task = f"{cell['template']}:{cell['action']}" if cell.get("template") else cell["env"]
    return f"{task}\n{Path(cell['policy']).name}"


def _plot_cells(cells: list[dict], name: str, path: Path) -> None:
    import matplotlib.pyplot as plt
    import numpy as np

    x = np.arange(len(cells))
    ok = [c["status"] == "ok" for c in cells]
    success = [c["record"]["success_rate"] if k else 0.0 for c, k in zip(cells, ok)]
    ret = [c["record"]["return_mean"] if k else 0.0 for c, k in zip(cells, ok)]
    std = [c["record"]["return_std"] if k else 0.0 for c, k in zip(cells, ok)]
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(max(8, 1.2 * len(cells) + 4), 4.5))
    for ax, values, err, ylabel in ((a1, success, None, "success rate"), (a2, ret, std, "return (mean +- std)")):
        bars = ax.bar(x, values, yerr=err, capsize=3, color=["tab:blue" if k else "none" for k in ok],
                      edgecolor=["tab:blue" if k else "tab:red" for k in ok])
        for bar, c, k in zip(bars, cells, ok):
            if not k:
                bar.set_hatch("//")
                ax.annotate(c["status"], (bar.get_x() + bar.get_width() / 2, 0), ha="center", va="bottom",
                            color="tab:red", rotation=90, fontsize=8)
        ax.set_xticks(x, [_cell_label(c) for c in cells], rotation=45, ha="right", fontsize=8)
        ax.set(ylabel=ylabel)
        ax.grid(alpha=0.3, axis="y")
    a1.set_ylim(0, 1.05)
    fig.suptitle(f"{name}: evaluation cells")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _plot_trials(trials: list[dict], name: str, path: Path) -> bool:
    import matplotlib.pyplot as plt

    fig, (a1, a2) = plt.subplots(1, 2, figsize=(12, 4.5))
    drawn = False
    for t in trials:
        try:
            evals = json.loads(Path(t["run_dir"], "evaluations.json").read_text(encoding="utf-8"))
        except (OSError, json.JSONDecodeError):
            continue
        if not evals:
            continue
        steps = [e["step"] for e in evals]
        a1.plot(steps, [e.get("success_rate") for e in evals], "o-", ms=3, label=t["name"])
        a2.plot(steps, [e.get("return_mean") for e in evals], "o-", ms=3, label=t["name"])
        drawn = True
    if drawn:
        a1.set(xlabel="training steps", ylabel="evaluation success rate", ylim=(-0.05, 1.05))
        a2.set(xlabel="training steps", ylabel="evaluation return (mean)")
        for a in (a1, a2):
            a.grid(alpha=0.3)
        a2.legend(fontsize=7, loc="best")
        fig.suptitle(f"{name}: training trials")
        fig.tight_layout()
        fig.savefig(path, dpi=100)
    plt.close(fig)
    return drawn


def plot_sweep(sweep_dir: str | Path, out_dir: str | Path | None = None) -> list[Path]:
    """Write ``cells.png`` and ``trials.png`` (where there is data) to ``DIR/plots`` (or ``out_dir``)."""
    import matplotlib

    matplotlib.use("Agg")
    sweep_dir = Path(sweep_dir)
    try:
        doc = json.loads((sweep_dir / SWEEP_JSON).read_text(encoding="utf-8"))
    except json.JSONDecodeError as e:
        raise ATSuiteError(f"{sweep_dir / SWEEP_JSON}: invalid JSON ({e.msg})") from None
    out = Path(out_dir) if out_dir is not None else sweep_dir / "plots"
    out.mkdir(parents=True, exist_ok=True)
    name = sweep_dir.resolve().name
    written = []
    if doc.get("cells"):
        p = out / "cells.png"
        _plot_cells(doc["cells"], name, p)
        written.append(p)
    if doc.get("trials") and _plot_trials(doc["trials"], name, out / "trials.png"):
        written.append(out / "trials.png")
    if not written:
        raise ATSuiteError(f"{sweep_dir}: nothing to plot (no finished cells or trial evaluations)")
    return written
