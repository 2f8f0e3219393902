"""The seed paper's reward study: train SAC with each reward variant and compare.

Trains ``configs/paper_reward_study.yaml`` once per variant in ``VARIANTS`` (the reward and the
tolerances that count as success; budget from the config, or ``--steps``), each evaluated on the same
held-out seeds at the end; writes ``benchmarks/results/paper_reward_study.md`` (success rate, median
final position / orientation error, return) and ``benchmarks/results/paper_reward_study.png``
(evaluation success rate and training return vs steps). Run directories go to
``runs/paper_reward_study/<variant>``.

    python benchmarks/paper_reward_study.py [--steps N] [--variants eq10 eq11 ...]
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
        "| config | reward | steps | success rate | median final position error (mm) | "
        "median final orientation error (deg) | return (mean +- std) | wall time (s) |",
        "|---|---|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        e = r["eval"]
        lines.append(
            f"| {r['name']} | {r['reward']} | {r['steps']} | {e['success_rate']:.0%} | "
            f"{1000 * e['final_position_error_median']:.1f} | {math.degrees(e['final_orientation_error_median']):.1f} | "
            f"{e['return_mean']:.1f} +- {e['return_std']:.1f} | {r['wall_time']:.0f} |")
    return "\n".join(lines) + "\n"


def _reward_str(reward: dict) -> str:
    parts = []
    for term, scale in (("position", "position_scale"), ("gripper", "gripper_scale"),
                        ("orientation", "orientation_scale")):
        w = reward[f"{term}_weight"]
        if w:
            parts.append(f"{w:g} {term[:3]} (x{reward[scale]:g})")
    return " + ".join(parts)


def _plot(runs: list[tuple[str, Path]], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from at_suite.agents.plotting import load_evaluations, load_monitor, smooth

    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4))
    for name, run_dir in runs:
        evals = load_evaluations(run_dir)
        if evals:
            a1.plot([e["step"] for e in evals], [e["success_rate"] for e in evals], "o-", label=name)
        steps, returns, _ = load_monitor(run_dir)
        if len(steps):
            a2.plot(steps, smooth(returns, max(1, len(returns) // 20)), label=name)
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
    ap.add_argument("--eval-episodes", type=int, help="final/periodic evaluation episodes (default: the config's)")
    ap.add_argument("--runs", default=str(ROOT / "runs" / "paper_reward_study"), help="run directories root")
    ap.add_argument("--results", default=str(ROOT / "benchmarks" / "results"), help="where the .md and .png go")
    ap.add_argument("--quiet", action="store_true")
    args = ap.parse_args()

    from at_suite.agents.config import EvalConfig
    from at_suite.agents.training import train

    rows, runs = [], []
    for name in args.variants:
        cfg = variant_config(name)
        if args.eval_episodes is not None:
            cfg = cfg.replace(eval=EvalConfig(cfg.eval.every_steps, args.eval_episodes, cfg.eval.seed))
        out = Path(args.runs) / name
        t0 = time.time()
        print(f"[{name}] training {args.steps or cfg.total_steps} steps -> {out}", flush=True)
        train(cfg, out, steps=args.steps, progress=not args.quiet)
        run = json.loads((out / "run.json").read_text())
        e = run["final_evaluation"]
        print(f"[{name}] success {e['success_rate']:.0%}, position error {1000 * e['final_position_error_median']:.1f} mm, "
              f"return {e['return_mean']:.1f} ({time.time() - t0:.0f} s)", flush=True)
        rows.append({"name": name, "reward": _reward_str(run["config"]["reward"]), "steps": run["steps_done"],
                     "eval": e, "wall_time": run["wall_time"]})
        runs.append((name, out))
    results = Path(args.results)
    results.mkdir(parents=True, exist_ok=True)
    md = results / "paper_reward_study.md"
    md.write_text(_table(rows, f"{rows[0]['steps']} steps each" if rows else ""))
    png = results / "paper_reward_study.png"
    _plot(runs, png)
    print(f"wrote {md}\nwrote {png}")


if __name__ == "__main__":
    main()
