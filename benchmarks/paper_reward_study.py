"""The seed paper's reward study: train SAC with each reward variant and compare.

Trains ``configs/paper_reward_study.yaml`` once per variant in ``VARIANTS`` (the reward and the
tolerances that count as success; budget from the config, or ``--steps``), each evaluated on the same
held-out seeds at the end; writes ``benchmarks/results/paper_reward_study.md`` (success rate, median
final position / orientation error, return), ``benchmarks/results/paper_reward_study.png``
(evaluation success rate and training return vs steps, one line per seed) and
``benchmarks/results/paper_reward_study.json`` (the table's rows and the figure's data, :func:`curves`).
Run directories go to ``runs/paper_reward_study/<variant>`` (``<variant>_seed<S>`` for seeds other than the config's); a
variant whose run directory already finished is read back, not trained again, so an interrupted study
goes on where it stopped (an unfinished run resumes from its newest checkpoint). With several seeds the table gives each variant's mean and spread over them.

    python benchmarks/paper_reward_study.py [--steps N] [--variants eq10 eq11 ...] [--seeds 0 1 2]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import time
from pathlib import Path
from typing import Any

from at_suite.rewards import RewardConfig

ROOT = Path(__file__).resolve().parents[1]
BASE_CONFIG = ROOT / "configs" / "paper_reward_study.yaml"

_ONLY = dict(position_weight=0.0, gripper_weight=0.0, orientation_weight=0.0)
VARIANTS: dict[str, tuple[RewardConfig, dict[str, Any]]] = {
    # name: (reward, env tolerances). The paper's rewards are written for one waypoint: no
    # reached-waypoint credit. Success counts only the rewarded terms (10 m: position never blocks).
    "gripper_only": (RewardConfig(**{**_ONLY, "gripper_weight": 1.0}, gripper_scale=75.0, reached_credit=0.0),
                     {"position_tolerance": 10.0, "orientation_tolerance": None}),
    "position_only": (RewardConfig(**{**_ONLY, "position_weight": 1.0}, position_scale=20.0, reached_credit=0.0),
                      {"orientation_tolerance": None, "gripper_tolerance": None}),
    "orientation_only": (RewardConfig(**{**_ONLY, "orientation_weight": 1.0}, orientation_scale=5.0,
                                      reached_credit=0.0),
                         {"position_tolerance": 10.0, "gripper_tolerance": None}),
    "eq10": (dataclasses.replace(RewardConfig.paper_eq10(), reached_credit=0.0), {"orientation_tolerance": None}),
    "eq11": (dataclasses.replace(RewardConfig.paper_eq11(), reached_credit=0.0), {"orientation_tolerance": None}),
}


def variant_config(name: str, base: str | Path = BASE_CONFIG):
    """The training config of one variant: ``base`` with the variant's reward and tolerances."""
    from at_suite.agents.config import load_config

    reward, tolerances = VARIANTS[name]
    cfg = load_config(base)
    return cfg.replace(reward=reward.to_dict(), env_kwargs={**cfg.to_dict()["env_kwargs"], **tolerances})


def _finished_run(out: Path, steps: int) -> dict | None:
    """The run record of ``out`` when it finished ``steps`` steps with a final evaluation, else None."""
    try:
        run = json.loads((out / "run.json").read_text())
    except (OSError, json.JSONDecodeError):
        return None
    done = run.get("finished") and run.get("steps_done") == steps and run.get("final_evaluation")
    return run if done else None


def _train_or_resume(cfg, out: Path, steps: int | None, progress: bool) -> None:
    """Train ``cfg`` into ``out``; an interrupted run there resumes from its newest checkpoint, and one
    with nothing to resume from starts over."""
    from at_suite.agents.config import ConfigError
    from at_suite.agents.training import train

    if (out / "run.json").is_file():
        try:
            train(cfg, out, steps=steps, progress=progress, resume=out)
            return
        except ConfigError as e:
            print(f"[{out.name}] cannot resume ({e}); training it anew", flush=True)
    train(cfg, out, steps=steps, progress=progress, restart=True)


def _row(name: str, runs: list[dict]) -> dict:
    """One variant's table row: its final evaluations' mean over seeds (and spread, with several)."""
    import numpy as np

    evals = [r["final_evaluation"] for r in runs]
    mean = {k: float(np.mean([e[k] for e in evals])) for k in
            ("success_rate", "final_position_error_median", "final_orientation_error_median", "return_mean")}
    spread = {k: float(np.std([e[k] for e in evals])) for k in ("success_rate", "return_mean")}
    return {"name": name, "reward": _reward_str(runs[0]["config"]["reward"]), "steps": runs[0]["steps_done"],
            "seeds": [r["seed"] for r in runs], "eval": {**mean, "return_std": float(np.mean([e["return_std"] for e in evals]))},
            "spread": spread, "wall_time": float(np.mean([r["wall_time"] for r in runs]))}


def _table(rows: list[dict], steps_note: str) -> str:
    lines = [
        "# Seed-paper reward study",
        "",
        f"SAC on WaypointReach, one config per reward variant ({steps_note}); final evaluation on held-out "
        "seeds. Errors are medians over episodes at the last step; return is the mean episode return "
        "(each variant's own reward, so returns are not comparable across rows).",
        "",
        "Success counts only the rewarded terms' tolerances (2 cm, 5 deg, 1 cm gripper; see each config).",
        "",
        "With several seeds, each number is the mean over the seeds' final evaluations; success and return "
        "give the spread over seeds (std) after +-.",
        "",
        "| config | reward | steps | seeds | success rate | median final position error (mm) | "
        "median final orientation error (deg) | return | wall time per seed (s) |",
        "|---|---|---:|---|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        e, spread, several = r["eval"], r["spread"], len(r["seeds"]) > 1
        success = f"{e['success_rate']:.0%}" + (f" +- {spread['success_rate']:.0%}" if several else "")
        ret = f"{e['return_mean']:.1f} +- {spread['return_mean'] if several else e['return_std']:.1f}"
        lines.append(
            f"| {r['name']} | {r['reward']} | {r['steps']} | {', '.join(map(str, r['seeds']))} | {success} | "
            f"{1000 * e['final_position_error_median']:.1f} | {math.degrees(e['final_orientation_error_median']):.1f} | "
            f"{ret} | {r['wall_time']:.0f} |")
    return "\n".join(lines) + "\n"


def _reward_str(reward: dict) -> str:
    parts = []
    for term, scale in (("position", "position_scale"), ("gripper", "gripper_scale"),
                        ("orientation", "orientation_scale")):
        w = reward[f"{term}_weight"]
        if w:
            parts.append(f"{w:g} {term[:3]} (x{reward[scale]:g})")
    return " + ".join(parts)


def curves(runs: list[tuple[str, Path]]) -> dict[str, dict[str, Any]]:
    """The figure's data per run label: its periodic evaluations' success (``evaluations``: step and
    success rate) and its training episodes' returns (``monitor``: steps and returns, in step order)."""
    from at_suite.agents.plotting import load_evaluations, load_monitor

    out = {}
    for label, run_dir in runs:
        steps, returns, _ = load_monitor(run_dir)
        out[label] = {"evaluations": [{"step": e["step"], "success_rate": e["success_rate"]}
                                      for e in load_evaluations(run_dir)],
                      "monitor": {"steps": [int(x) for x in steps], "returns": [float(x) for x in returns]}}
    return out


def plot(data: dict[str, dict[str, Any]], path: Path) -> None:
    """``paper_reward_study.png`` from :func:`curves`' data (as ``paper_reward_study.json`` stores it)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from at_suite.agents.plotting import smooth

    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4))
    # one colour per variant, one line style per seed; the legend names each variant once
    variants = list(dict.fromkeys(name.split("_seed")[0] for name in data))
    styles, seen = ("-", "--", ":", "-."), {}
    for name, run in data.items():
        variant = name.split("_seed")[0]
        color = f"C{variants.index(variant) % 10}"
        style = styles[seen.get(variant, 0) % len(styles)]
        label = variant if variant not in seen else None
        seen[variant] = seen.get(variant, 0) + 1
        evals = run["evaluations"]
        if evals:
            a1.plot([e["step"] for e in evals], [e["success_rate"] for e in evals], marker="o", linestyle=style,
                    color=color, label=label)
        steps, returns = run["monitor"]["steps"], run["monitor"]["returns"]
        if steps:
            a2.plot(steps, smooth(returns, max(1, len(returns) // 20)), linestyle=style, color=color, label=label)
    a1.set(xlabel="training steps", ylabel="success rate (held-out seeds)", ylim=(-0.05, 1.05))
    a2.set(xlabel="training steps", ylabel="training episode return (smoothed, own reward)")
    for a in (a1, a2):
        a.grid(alpha=0.3)
        a.legend(fontsize=8)
    fig.suptitle("Seed-paper reward study (SAC, WaypointReach)")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, help="training steps per variant (default: the config's total_steps)")
    ap.add_argument("--variants", nargs="+", default=list(VARIANTS), choices=list(VARIANTS))
    ap.add_argument("--seeds", nargs="+", type=int, help="training seeds (default: the config's)")
    ap.add_argument("--eval-episodes", type=int, help="final/periodic evaluation episodes (default: the config's)")
    ap.add_argument("--runs", default=str(ROOT / "runs" / "paper_reward_study"), help="run directories root")
    ap.add_argument("--results", default=str(ROOT / "benchmarks" / "results"), help="where the .md and .png go")
    ap.add_argument("--quiet", action="store_true")
    args = ap.parse_args()

    from at_suite.agents.config import EvalConfig
    from at_suite.outputs import write_json_atomic

    rows, runs = [], []
    for name in args.variants:
        base = variant_config(name)
        if args.eval_episodes is not None:
            base = base.replace(eval=EvalConfig(base.eval.every_steps, args.eval_episodes, base.eval.seed))
        per_seed = []
        for seed in args.seeds or [base.seed]:
            cfg = base.replace(seed=seed)
            label = name if seed == base.seed else f"{name}_seed{seed}"
            out = Path(args.runs) / label
            run = _finished_run(out, args.steps or cfg.total_steps)
            if run is None:
                t0 = time.time()
                print(f"[{label}] training {args.steps or cfg.total_steps} steps -> {out}", flush=True)
                _train_or_resume(cfg, out, args.steps, progress=not args.quiet)
                run = json.loads((out / "run.json").read_text())
                e = run["final_evaluation"]
                print(f"[{label}] success {e['success_rate']:.0%}, position error "
                      f"{1000 * e['final_position_error_median']:.1f} mm, return {e['return_mean']:.1f} "
                      f"({time.time() - t0:.0f} s)", flush=True)
            else:
                print(f"[{label}] finished before: read back from {out}", flush=True)
            per_seed.append(run)
            runs.append((label, out))
        rows.append(_row(name, per_seed))
    results = Path(args.results)
    results.mkdir(parents=True, exist_ok=True)
    md = results / "paper_reward_study.md"
    md.write_text(_table(rows, f"{rows[0]['steps']} steps each" if rows else ""))
    data = curves(runs)
    record = results / "paper_reward_study.json"
    write_json_atomic(record, {"rows": rows, "curves": data})
    png = results / "paper_reward_study.png"
    plot(data, png)
    print(f"wrote {md}\nwrote {record}\nwrote {png}")


if __name__ == "__main__":
    main()
