"""PNGs of a sweep directory (``at-suite plot DIR`` on a directory with ``sweep.json``).

``cells.png``: the evaluation cells grouped by task (:func:`cell_grid`), one bar colour per policy, success
rate (its value written above) and return mean ± std (a failed or pending cell is a hatched empty bar
labelled with its status); ``trials.png``: each training trial's evaluation
success rate and return against training steps (its run directory's ``evaluations.json``). Reads the
JSON only (no Ray).
"""

from __future__ import annotations

import json
from pathlib import Path

from ..errors import ATSuiteError
from .report import SWEEP_JSON

__all__ = ["plot_sweep", "cell_grid"]


def _task(cell: dict) -> str:
    return f"{cell['template']}:{cell['action']}" if cell.get("template") else cell["env"]


def _setting(cell: dict) -> str:
    """What besides the task tells a cell's group apart: seeds, env arguments, horizon, robot."""
    parts = [f"seeds {cell['seeds']['start']}+{cell['seeds']['episodes']}"] if cell.get("seeds") else []
    parts += [f"{k}={v}" for k, v in sorted((cell.get("env_kwargs") or {}).items())]
    parts += [f"{k}={cell[k]}" for k in ("horizon", "robot") if cell.get(k) is not None]
    return ", ".join(parts)


def cell_grid(cells: list[dict]) -> tuple[list[str], list[str], dict[tuple[int, int], dict]]:
    """``(groups, policies, cells by (group, policy) index)``: the cells grouped by everything but their
    policy (a group is one task at one setting), each in order of first appearance. A group is labelled
    by its task, and by its setting too where two groups share a task; a policy by its spec, a model
    path by its file name unless two paths share one."""
    keys: list[str] = []
    specs: list[str] = []
    grid: dict[tuple[int, int], dict] = {}
    first: dict[str, dict] = {}
    for c in cells:
        cell = c["cell"]
        key = json.dumps({k: v for k, v in cell.items() if k != "policy"}, sort_keys=True)
        if key not in keys:
            keys.append(key)
            first[key] = cell
        if cell["policy"] not in specs:
            specs.append(cell["policy"])
        grid[keys.index(key), specs.index(cell["policy"])] = c
    tasks = [_task(first[k]) for k in keys]
    groups = [t if tasks.count(t) == 1 else f"{t}\n{_setting(first[k])}" for t, k in zip(tasks, keys)]
    names = [Path(p).name for p in specs]  # a model path by its file name, unless two share it
    policies = [n if names.count(n) == 1 else p for n, p in zip(names, specs)]
    return groups, policies, grid


def _plot_cells(cells: list[dict], name: str, path: Path) -> None:
    import matplotlib.pyplot as plt
    import numpy as np

    groups, policies, grid = cell_grid(cells)
    width = 0.8 / len(policies)
    colors = plt.get_cmap("tab10").colors
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(max(8, (0.35 * len(policies) + 0.5) * len(groups) + 4), 4.5))
    for j, policy in enumerate(policies):
        at = [(i, grid[i, j]) for i in range(len(groups)) if (i, j) in grid]
        x = np.array([i for i, _ in at]) - 0.4 + width * (j + 0.5)
        ok = [c["status"] == "ok" for _, c in at]
        success = [c["record"]["success_rate"] if k else 0.0 for (_, c), k in zip(at, ok)]
        ret = [c["record"]["return_mean"] if k else 0.0 for (_, c), k in zip(at, ok)]
        std = [c["record"]["return_std"] if k else 0.0 for (_, c), k in zip(at, ok)]
        color = colors[j % len(colors)]
        for ax, values, err in ((a1, success, None), (a2, ret, std)):
            bars = ax.bar(x, values, width, yerr=err, capsize=2, label=policy,
                          color=[color if k else "none" for k in ok], edgecolor=[color if k else "tab:red" for k in ok])
            for bar, (_, c), k in zip(bars, at, ok):
                if not k:
                    bar.set_hatch("//")
                    ax.annotate(c["status"], (bar.get_x() + bar.get_width() / 2, 0), ha="center", va="bottom",
                                color="tab:red", rotation=90, fontsize=7)
        for xi, v, k in zip(x, success, ok):
            if k:
                a1.annotate(f"{v:.0%}", (xi, v), ha="center", va="bottom", fontsize=6, rotation=90,
                            xytext=(0, 2), textcoords="offset points")
    for ax, ylabel in ((a1, "success rate"), (a2, "return (mean +- std)")):
        ax.set_xticks(np.arange(len(groups)), groups, rotation=30, ha="right", fontsize=8)
        ax.set(ylabel=ylabel)
        ax.grid(alpha=0.3, axis="y")
    a1.set_ylim(0, 1.15)
    a2.legend(fontsize=7, loc="best", title="policy", title_fontsize=7)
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
