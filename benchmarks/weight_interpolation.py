"""Weight interpolation between a model and its fine-tune: success on each task along the line.

For each ``--alphas`` value, writes the model ``(1 - alpha) * BASE + alpha * TUNED``
(:mod:`at_suite.agents.interpolation`, as ``at-suite interpolate`` does) and evaluates it on
``WaypointReach`` (the target distribution: 3 waypoints, 45 deg cone, 2 cm / 5 deg / gripper) and on
``WaypointDoor`` (the door template's ``unlock_and_open``), each on its own seeds. alpha 0 is BASE's
weights and 1 is TUNED's. The defaults are *validation* seeds (reach 10000.., the training runs'
periodic evaluations; door 300..), kept apart from the seeds results are reported on (1000..,
2000.., templates 100..): pick alpha here, confirm it there.

    python benchmarks/weight_interpolation.py --tuned runs/R/checkpoints/step_12000.zip [--base BASE]
        [--alphas 0 0.25 0.5 0.75 1] [--reach-episodes 100] [--reach-seed 10000] [--door-episodes 40]
        [--door-seed 300] [--keep DIR] [--workers N] [--plot FILE] [--json FILE] [--markdown FILE]
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from pathlib import Path
from typing import Any

if str(Path(__file__).resolve().parent) not in sys.path:
    sys.path.insert(0, str(Path(__file__).resolve().parent))

from _compare import (EXIT_INTERRUPTED, EXIT_INVALID, add_output_arguments, benchmark_main,  # noqa: E402,F401
                      check_models)

from at_suite.agents.policies import SHIPPED_RL_WAYPOINT_BASE  # noqa: E402
from at_suite.cli import fraction, non_negative_int, positive_int  # noqa: E402

TASKS = ("WaypointReach", "WaypointDoor")


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="weight_interpolation.py", description=__doc__.split("\n\n")[0])
    p.add_argument("--base", default=str(SHIPPED_RL_WAYPOINT_BASE),
                   help="model fine-tuned from: zip or run directory (default: the shipped pure-RL base, "
                        "at_suite/agents/shipped/waypoint_rl/)")
    p.add_argument("--tuned", required=True, help="the fine-tuned model: zip or run directory")
    p.add_argument("--alphas", type=fraction, nargs="+", default=[0.0, 0.25, 0.5, 0.75, 1.0],
                   help="interpolation weights of TUNED (default 0 0.25 0.5 0.75 1)")
    p.add_argument("--reach-episodes", type=positive_int, default=100)
    p.add_argument("--reach-seed", type=non_negative_int, default=10000)
    p.add_argument("--door-episodes", type=positive_int, default=40)
    p.add_argument("--door-seed", type=non_negative_int, default=300)
    p.add_argument("--keep", metavar="DIR", help="write the interpolated models here (default: a temporary folder)")
    p.add_argument("--workers", type=positive_int, default=os.cpu_count() or 1, help="evaluation processes")
    p.add_argument("--plot", metavar="FILE", help="write success against alpha as a PNG")
    add_output_arguments(p)
    return p


def _evaluate(env_name: str, model: str, episodes: int, seed: int, args: argparse.Namespace) -> dict[str, Any]:
    from at_suite.agents.evaluation import evaluate
    from at_suite.agents.parallel import EvaluationSpec

    spec = EvaluationSpec.for_task(env_name, policy=model)
    env = spec.make_env()
    try:
        policy_for, name = spec.episode_policies(env, seed=seed)
        result = evaluate(env, policy_for, episodes=episodes, seed=seed, policy_name=name,
                          progress=not args.quiet, workers=args.workers, spec=spec)
    finally:
        env.close()
    failed = [e.seed for e in result.episodes if not e.success]
    return {"env": env_name, "seed": seed, "episodes": episodes, "success_rate": result.success_rate,
            "waypoints_reached_mean": sum(e.waypoints_reached for e in result.episodes) / episodes,
            "n_waypoints": result.episodes[0].n_waypoints,
            "failed_seeds": failed}


def run(args: argparse.Namespace) -> list[dict[str, Any]]:
    from at_suite.agents.interpolation import interpolate_models

    check_models([args.base, args.tuned], "WaypointReach")
    with tempfile.TemporaryDirectory(prefix="at_suite_interp_") as scratch:
        folder = Path(args.keep) if args.keep else Path(scratch)
        rows = []
        for alpha in args.alphas:
            model = interpolate_models(args.base, args.tuned, alpha, folder / f"alpha_{alpha:g}.zip",
                                       overwrite=True)
            row: dict[str, Any] = {"alpha": alpha, "model": str(model) if args.keep else None}
            row["reach"] = _evaluate("WaypointReach", str(model), args.reach_episodes, args.reach_seed, args)
            row["door"] = _evaluate("WaypointDoor", str(model), args.door_episodes, args.door_seed, args)
            print(f"alpha {alpha:g}: WaypointReach {row['reach']['success_rate']:.0%}, "
                  f"WaypointDoor {row['door']['success_rate']:.0%}", file=sys.stderr)
            rows.append(row)
    if args.plot:
        _plot(rows, args)
    return rows


def _plot(rows: list[dict[str, Any]], args: argparse.Namespace) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5, 3.5))
    alphas = [r["alpha"] for r in rows]
    for key, label in (("reach", f"WaypointReach, seeds {args.reach_seed}.. ({args.reach_episodes})"),
                       ("door", f"WaypointDoor, seeds {args.door_seed}.. ({args.door_episodes})")):
        ax.plot(alphas, [100 * r[key]["success_rate"] for r in rows], marker="o", label=label)
    ax.set_xlabel("alpha (0: base, 1: fine-tuned)")
    ax.set_ylabel("success (%)")
    ax.set_ylim(0, 102)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="lower left")
    fig.tight_layout()
    fig.savefig(args.plot, dpi=120)
    plt.close(fig)
    print(f"wrote {args.plot}", file=sys.stderr)


def table(rows: list[dict[str, Any]], args: argparse.Namespace, command: str) -> str:
    lines = [f"`{command}`", "", f"base {args.base}, tuned {args.tuned}; weights (1 - alpha) base + alpha tuned", "",
             f"| alpha | WaypointReach, seeds {args.reach_seed}-{args.reach_seed + args.reach_episodes - 1} | "
             f"WaypointDoor, seeds {args.door_seed}-{args.door_seed + args.door_episodes - 1} |",
             "|---|---|---|"]
    for r in rows:
        reach, door = r["reach"], r["door"]
        lines.append(f"| {r['alpha']:g} | {reach['success_rate']:.0%} ({reach['waypoints_reached_mean']:.2f} / "
                     f"{reach['n_waypoints']}) | {door['success_rate']:.0%} ({door['waypoints_reached_mean']:.2f} / "
                     f"{door['n_waypoints']}) |")
    return "\n".join(lines) + "\n"


def payload(rows: list[dict[str, Any]], args: argparse.Namespace, command: str, wall: float) -> dict[str, Any]:
    return {"command": command, "base": args.base, "tuned": args.tuned, "rows": rows, "wall_s": round(wall, 1)}


def main(argv: list[str] | None = None) -> int:
    return benchmark_main(prog="weight_interpolation.py", script="benchmarks/weight_interpolation.py",
                          parser=parser(), argv=argv, run=run, table=table, payload=payload)


if __name__ == "__main__":
    sys.exit(main())
