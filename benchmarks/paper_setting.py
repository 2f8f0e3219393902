"""The seed paper's setting: a waypoint agent on position and gripper alone, orientation neither rewarded
nor checked, on held-out ``WaypointReach`` seed sets.

Evaluates one policy (``--model``: a model zip or run directory; default ``rl-paper``, the shipped model
trained by ``configs/waypoint_paper.yaml``; or a named policy such as ``servo``) on 100-episode held-out
seed sets (``--seeds``, default 1000 and 2000) with 1 waypoint (a single reach from the start pose, 100
steps: the paper's study and the model's training episodes) and with 3 (300 steps: a chain of reaches),
every episode with ``orientation_tolerance=None``. Per row:

* **within 2 cm**: the episodes whose final position error is at most ``--within`` (default 0.02 m) and
  final gripper error within the waypoint's gripper tolerance (the paper's criterion, measured at the
  episode's last step; for 3 waypoints, to the waypoint that was current then);
* **success**: the sequencer's (every waypoint reached within 2 cm and the gripper tolerance, with the
  arm settled: joint motion below 0.005 rad per step);
* the median final position error and the mean waypoints reached.

    python benchmarks/paper_setting.py [--model rl-paper] [--seeds 1000 2000] [--episodes 100]
        [--waypoints 1 3] [--workers N] [--json FILE] [--markdown FILE]

The target (issue #16): within 2 cm in at least 95% of the episodes on each seed set.
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import sys
from pathlib import Path
from typing import Any

if str(Path(__file__).resolve().parent) not in sys.path:
    sys.path.insert(0, str(Path(__file__).resolve().parent))

from _compare import (EXIT_INTERRUPTED, EXIT_INVALID, add_output_arguments, benchmark_main,  # noqa: E402,F401
                      check_models)

ENV = "WaypointReach"
HORIZON_PER_WAYPOINT = 100
TARGET = 0.95
"""Episodes within 2 cm (and the gripper tolerance) at the end, per seed set."""


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="paper_setting.py", description=__doc__.split("\n\n")[0])
    p.add_argument("--model", default="rl-paper", help="model zip, run directory, shipped model or named policy")
    p.add_argument("--seeds", type=int, nargs="+", default=[1000, 2000], help="first seed of each seed set")
    p.add_argument("--episodes", type=int, default=100, help="episodes per seed set")
    p.add_argument("--waypoints", type=int, nargs="+", default=[1, 3], help="waypoints per episode, per row")
    p.add_argument("--within", type=float, default=0.02, help="final position error that counts (m)")
    p.add_argument("--workers", type=int, default=os.cpu_count() or 1, help="evaluation processes")
    add_output_arguments(p)
    return p


def row(model: str, waypoints: int, seed: int, args: argparse.Namespace) -> dict[str, Any]:
    """One seed set's evaluation, as ``at-suite evaluate`` runs it, and its paper-setting figures."""
    from at_suite.agents.evaluation import evaluate
    from at_suite.agents.parallel import EvaluationSpec

    spec = EvaluationSpec.for_task(ENV, policy=model, horizon=HORIZON_PER_WAYPOINT * waypoints,
                                   env_kwargs={"n_waypoints": waypoints, "orientation_tolerance": None})
    env = spec.make_env()
    try:
        gripper_tolerance = env.robosuite_env.tolerance.gripper
        policy_for, name = spec.episode_policies(env, seed=seed)
        result = evaluate(env, policy_for, episodes=args.episodes, seed=seed, policy_name=name,
                          progress=not args.quiet, workers=args.workers, spec=spec)
    finally:
        env.close()
    episodes = result.episodes
    within = sum(e.final_position_error <= args.within and e.final_gripper_error <= gripper_tolerance
                 for e in episodes) / len(episodes)
    errors = [e.final_position_error for e in episodes if math.isfinite(e.final_position_error)]
    return {"waypoints": waypoints, "seed": seed, "episodes": len(episodes), "within_rate": within,
            "success_rate": result.success_rate,
            "final_position_error_median": statistics.median(errors) if errors else None,
            "waypoints_reached_mean": statistics.fmean(e.waypoints_reached for e in episodes),
            "target_met": within >= TARGET}


def run(args: argparse.Namespace) -> list[dict[str, Any]]:
    check_models([args.model], ENV)  # a missing model or a bad meta fails before any episode
    return [row(args.model, w, s, args) for w in args.waypoints for s in args.seeds]


def table(rows: list[dict[str, Any]], args: argparse.Namespace, command: str) -> str:
    lines = [f"`{command}`", "",
             f"{args.model} on {ENV}, orientation not checked; within {args.within * 100:g} cm: final position "
             f"error <= {args.within * 100:g} cm and gripper within tolerance at the last step", "",
             "| waypoints | seeds | within 2 cm | success (settled) | median final error | waypoints reached | "
             f">= {TARGET:.0%} |",
             "|---|---|---|---|---|---|---|"]
    for r in rows:
        med = "-" if r["final_position_error_median"] is None else f"{r['final_position_error_median'] * 100:.2f} cm"
        lines.append(f"| {r['waypoints']} | {r['seed']}-{r['seed'] + r['episodes'] - 1} | {r['within_rate']:.0%} | "
                     f"{r['success_rate']:.0%} | {med} | {r['waypoints_reached_mean']:.2f} / {r['waypoints']} | "
                     f"{'yes' if r['target_met'] else 'no'} |")
    return "\n".join(lines) + "\n"


def payload(rows: list[dict[str, Any]], args: argparse.Namespace, command: str, wall: float) -> dict[str, Any]:
    return {"command": command, "model": args.model, "within_m": args.within, "target": TARGET, "rows": rows,
            "wall_s": round(wall, 1)}


def main(argv: list[str] | None = None) -> int:
    return benchmark_main(prog="paper_setting.py", script="benchmarks/paper_setting.py", parser=parser(), argv=argv,
                          run=run, table=table, payload=payload)


if __name__ == "__main__":
    sys.exit(main())
