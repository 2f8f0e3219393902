"""Learning-curve PNGs of a training run directory (``at-suite plot RUN_DIR``).

``training_return.png``: the training episodes' returns (Monitor CSVs); ``evaluation.png``: the periodic
held-out evaluations' success rate, return and (for a task with waypoints) median final errors;
``outcomes.png``, for a run whose evaluations carry ``collision_rate`` (Navigation): the success,
collision and timeout rates over training.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ATSuiteError

__all__ = ["plot_run", "load_monitor", "load_evaluations", "evaluation_series", "smooth"]


def smooth(values: np.ndarray, window: int) -> np.ndarray:
    """Trailing moving average (shorter windows at the start)."""
    values = np.asarray(values, dtype=float)
    if len(values) == 0 or window <= 1:
        return values
    c = np.cumsum(np.insert(values, 0, 0.0))
    idx = np.arange(1, len(values) + 1)
    lo = np.maximum(0, idx - window)
    return (c[idx] - c[lo]) / (idx - lo)


def _read_run_json(path: Path, missing: Any) -> Any:
    """The JSON of a run file, ``missing`` when there is none; :class:`ATSuiteError` when it is not JSON."""
    if not path.is_file():
        return missing
    try:
        return json.loads(path.read_text())
    except json.JSONDecodeError as e:
        raise ATSuiteError(f"{path}: invalid JSON ({e.msg})") from None


def _mix_workers(run_dir: Path) -> int:
    """How many of the run's last workers ran ``mix_envs`` (its ``config.json``; 0 without one)."""
    config = _read_run_json(run_dir / "config.json", {})
    return len(config.get("mix_envs") or ()) if isinstance(config, dict) else 0


def load_monitor(run_dir: str | Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(steps, returns, successes)`` of the training episodes of the run's ``env``, in step order: the
    workers of ``mix_envs`` (the last ones, by the run's ``config.json``) run other envs and are left out.

    The envs of a vector env step in lockstep, so an episode of env ``i`` that ends after env ``i``
    has done ``k`` steps ends near total step ``k * n_envs``.
    """
    # monitor/<i>.monitor.csv in worker order (10 after 9)
    files = sorted(Path(run_dir, "monitor").glob("*.monitor.csv"), key=lambda f: (len(f.name), f.name))
    n_workers = len(files)
    files = files[:n_workers - _mix_workers(Path(run_dir))]
    steps, returns, success = [], [], []
    for f in files:
        rows = [line.split(",") for line in f.read_text().splitlines() if line and not line.startswith("#")]
        if len(rows) < 2:
            continue
        header, data = rows[0], [r for r in rows[1:] if r != rows[0]]
        if not data:
            continue
        col = {name: i for i, name in enumerate(header)}
        r = np.array([float(x[col["r"]]) for x in data])
        ln = np.array([float(x[col["l"]]) for x in data])
        s = np.array([x[col["is_success"]] in ("True", "1", "1.0") for x in data]) if "is_success" in col \
            else np.zeros(len(data), bool)
        steps.append(np.cumsum(ln) * n_workers)
        returns.append(r)
        success.append(s)
    if not steps:
        return np.zeros(0), np.zeros(0), np.zeros(0, bool)
    st, re, su = np.concatenate(steps), np.concatenate(returns), np.concatenate(success)
    order = np.argsort(st, kind="stable")
    return st[order], re[order], su[order]


def load_evaluations(run_dir: str | Path) -> list[dict]:
    return _read_run_json(Path(run_dir, "evaluations.json"), [])


def evaluation_series(evals: list[dict], key: str, scale: float = 1.0) -> np.ndarray:
    """``key`` of every evaluation times ``scale``, NaN where one lacks it (or has ``null``, a non-finite value)."""
    values = [e.get(key) for e in evals]
    return np.array([np.nan if v is None else scale * float(v) for v in values], dtype=float)


def _plot_outcomes(evals: list[dict], name: str, path: Path) -> None:
    """Success, collision and (when recorded) timeout rates of the evaluations against training steps."""
    import matplotlib.pyplot as plt

    x = [e["step"] for e in evals]
    fig, ax = plt.subplots(figsize=(7, 4))
    for key, label, style in (("success_rate", "success", "o-"), ("collision_rate", "collision", "s-"),
                              ("timeout_rate", "timeout", "^-")):
        y = evaluation_series(evals, key)
        if np.isfinite(y).any():
            ax.plot(x, y, style, label=label)
    ax.set(xlabel="training steps", ylabel="fraction of evaluation episodes", ylim=(-0.05, 1.05),
           title=f"{name}: evaluation outcomes")
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def plot_run(run_dir: str | Path, out_dir: str | Path | None = None) -> list[Path]:
    """Write ``training_return.png``, ``evaluation.png`` and, for evaluations with ``collision_rate``,
    ``outcomes.png`` (when there is data) to ``RUN_DIR/plots`` (or ``out_dir``). A sweep directory
    (``at-suite sweep --out``: it holds ``sweep.json``) gets its cells' and trials' plots instead
    (:func:`at_suite.sweeps.plots.plot_sweep`)."""
    from ..sweeps.report import is_sweep_dir

    if is_sweep_dir(run_dir):
        from ..sweeps.plots import plot_sweep

        return plot_sweep(run_dir, out_dir)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise ATSuiteError(f"{run_dir}: no such run directory")
    out = Path(out_dir) if out_dir is not None else run_dir / "plots"
    written: list[Path] = []
    steps, returns, _ = load_monitor(run_dir)
    evals = load_evaluations(run_dir)
    if len(steps) == 0 and not evals:
        raise ATSuiteError(f"{run_dir}: nothing to plot (no monitor/*.monitor.csv episodes, no evaluations.json)")
    out.mkdir(parents=True, exist_ok=True)
    name = run_dir.resolve().name
    if len(steps):
        fig, ax = plt.subplots(figsize=(7, 4))
        window = max(1, len(returns) // 20)
        ax.plot(steps, returns, ".", alpha=0.25, ms=3, color="tab:blue", label="episode")
        ax.plot(steps, smooth(returns, window), color="tab:blue", label=f"moving average ({window})")
        ax.set(xlabel="training steps", ylabel="episode return", title=f"{name}: training episodes")
        ax.grid(alpha=0.3)
        ax.legend()
        fig.tight_layout()
        p = out / "training_return.png"
        fig.savefig(p, dpi=100)
        plt.close(fig)
        written.append(p)
    if evals:
        x = [e["step"] for e in evals]
        position = evaluation_series(evals, "final_position_error_median", 100)
        orientation = np.degrees(evaluation_series(evals, "final_orientation_error_median")) / 10
        errors = np.isfinite(position).any() or np.isfinite(orientation).any()  # a task with waypoints
        fig, axes = plt.subplots(1, 3 if errors else 2, figsize=(15 if errors else 10, 4))
        a1, a2 = axes[0], axes[1]
        a1.plot(x, evaluation_series(evals, "success_rate"), "o-")
        a1.set(xlabel="training steps", ylabel="success rate", ylim=(-0.05, 1.05), title="evaluation: success")
        ret = evaluation_series(evals, "return_mean")
        std = np.nan_to_num(evaluation_series(evals, "return_std"))
        a2.plot(x, ret, "o-")
        a2.fill_between(x, ret - std, ret + std, alpha=0.2)
        a2.set(xlabel="training steps", ylabel="return (mean +- std)", title="evaluation: return")
        if errors:
            a3 = axes[2]
            a3.plot(x, position, "o-", label="position (cm)")
            a3.plot(x, orientation, "s-", label="orientation (10 deg)")
            a3.set(xlabel="training steps", ylabel="median final error", title="evaluation: final errors")
            a3.set_ylim(bottom=0)
            a3.legend()
        for a in axes:
            a.grid(alpha=0.3)
        fig.suptitle(f"{name}: held-out evaluation")
        fig.tight_layout()
        p = out / "evaluation.png"
        fig.savefig(p, dpi=100)
        plt.close(fig)
        written.append(p)
        if any(e.get("collision_rate") is not None for e in evals):
            p = out / "outcomes.png"
            _plot_outcomes(evals, name, p)
            written.append(p)
    return written
