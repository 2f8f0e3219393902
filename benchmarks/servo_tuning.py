"""The servo's step limits on WaypointReach: success of each (max translation, max rotation) pair side by side.

Runs the scripted servo (:class:`at_suite.agents.servo.ServoPolicy`) on N episodes of WaypointReach (its
defaults: 3 waypoints, 45 deg cone, 2 cm / 5 deg) for each pair of per-step limits, all on the same seeds,
and prints success, waypoints reached and the failing seeds. The servo's defaults are the best pair of
``--seed 5000 --posture start`` (robosuite's null-space posture; docs/results.md).

    python benchmarks/servo_tuning.py --episodes 100 --seed 5000 [--pairs 0.02,0.15 0.05,0.10] [--posture start]
        [--workers 2] [--json FILE]
"""

from __future__ import annotations

import argparse
import sys
from concurrent.futures import ProcessPoolExecutor

import at_suite  # noqa: F401  (registers the envs)
from at_suite.agents.evaluation import evaluate, write_json_atomic
from at_suite.agents.servo import ServoPolicy
from at_suite.envs import NULLSPACE_POSTURES
from at_suite.envs.gymnasium_env import make_gymnasium_env

DEFAULT_PAIRS = ["0.02,0.15", "0.05,0.15", "0.04,0.15", "0.05,0.30", "0.05,0.10", "0.05,0.07", "0.03,0.10"]


def score(pair: tuple[float, float], episodes: int, seed: int, posture: str) -> dict:
    """Success of the servo with these per-step limits (m, rad) on WaypointReach's defaults."""
    env = make_gymnasium_env("WaypointReach", nullspace_posture=posture)
    servo = ServoPolicy(env.observation_spec, max_translation=pair[0], max_rotation=pair[1])
    res = evaluate(env, servo, episodes=episodes, seed=seed, policy_name="servo").to_dict()
    env.close()
    return {"max_translation": pair[0], "max_rotation": pair[1], "success_rate": res["success_rate"],
            "waypoints_reached_mean": res["waypoints_reached_mean"],
            "failed_seeds": [e["seed"] for e in res["per_episode"] if not e["success"]]}


def _pair(text: str) -> tuple[float, float]:
    try:
        t, r = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected MAX_TRANSLATION,MAX_ROTATION (m,rad), got {text!r}") from None
    if t <= 0 or r <= 0:
        raise argparse.ArgumentTypeError(f"limits must be positive, got {text!r}")
    return t, r


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--seed", type=int, default=5000)
    parser.add_argument("--pairs", nargs="+", type=_pair, default=[_pair(p) for p in DEFAULT_PAIRS],
                        help="MAX_TRANSLATION,MAX_ROTATION pairs (m, rad per step)")
    parser.add_argument("--posture", choices=NULLSPACE_POSTURES, default="waypoint",
                        help="OSC null-space target (the env's nullspace_posture; 'start' is robosuite's)")
    parser.add_argument("--workers", type=int, default=2, help="processes (the machine has 2 cores)")
    parser.add_argument("--json", help="write the rows here")
    args = parser.parse_args(argv)

    print(f"WaypointReach, {args.episodes} episodes, seeds {args.seed}..{args.seed + args.episodes - 1}, "
          f"null-space posture '{args.posture}'")
    print("| max translation (m) | max rotation (rad) | success | waypoints reached | failed seeds |")
    print("|---|---|---|---|---|")
    rows = []
    with ProcessPoolExecutor(max_workers=args.workers) as pool:
        futures = [pool.submit(score, p, args.episodes, args.seed, args.posture) for p in args.pairs]
        for fut in futures:
            row = fut.result()
            rows.append(row)
            print(f"| {row['max_translation']:.2f} | {row['max_rotation']:.2f} | {row['success_rate']:.0%} | "
                  f"{row['waypoints_reached_mean']:.2f} / 3 | {' '.join(map(str, row['failed_seeds'])) or '-'} |",
                  flush=True)
    if args.json:
        write_json_atomic(args.json, {"episodes": args.episodes, "seed": args.seed, "posture": args.posture, "rows": rows})
    return 0


if __name__ == "__main__":
    sys.exit(main())
