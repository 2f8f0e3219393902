"""Success of the held-out templates (benchmarks/heldout_templates/): scripted servo and the shipped agent.

The held-out templates were written from the documentation alone (docs/template-format.md, README.md and
``at-suite show``): partial valve turns, a tilted grasp, re-opening the valve and the door, a partial door
opening and free-space viewpoints. Each action states its own ``success``, which is the success counted here.
Every action of every template runs N randomised episodes per policy, seeds ``--seed``, ``--seed + 1``, ...

    python benchmarks/heldout_templates.py --episodes 20 --seed 300 [--policies servo agent]
        [--templates FILE ...] [--json FILE]

Prints a Markdown table (template:action, policy, success, waypoints reached) and each policy's success
rate over all episodes.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import at_suite  # noqa: F401  (registers the envs)
from at_suite.agents.evaluation import evaluate
from at_suite.agents.policies import PolicyLoadError, load_policy, observation_kwargs
from at_suite.envs.gymnasium_env import make_gymnasium_env
from at_suite.outputs import write_json_atomic
from at_suite.templates import load

HELDOUT_DIR = Path(__file__).resolve().parent / "heldout_templates"


def heldout_templates(directory: Path = HELDOUT_DIR) -> list[Path]:
    """The held-out template files, sorted by name."""
    return sorted(directory.glob("*.json"))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--seed", type=int, default=300)
    parser.add_argument("--policies", nargs="+", default=["servo", "agent"])
    parser.add_argument("--templates", nargs="+", type=Path, help="template files (default: all held-out ones)")
    parser.add_argument("--json", help="write all results here")
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error(f"--episodes: expected a positive integer, got {args.episodes}")

    rows, results = [], {}
    totals: dict[str, list[int]] = {}
    for path in args.templates or heldout_templates():
        template = load(path)
        stated = json.loads(Path(path).read_text())["actions"]
        for action in template.action_names:
            for spec in args.policies:
                try:
                    obs_kwargs = observation_kwargs(spec)
                except PolicyLoadError as e:
                    print(f"skipping {spec}: {e}", file=sys.stderr)
                    continue
                env = make_gymnasium_env(template.env, template=str(path), action=action, **obs_kwargs)
                try:
                    policy, name = load_policy(spec, env.observation_spec)
                    res = evaluate(env, policy, episodes=args.episodes, seed=args.seed, policy_name=name,
                                   progress=False).to_dict()
                except PolicyLoadError as e:
                    print(f"skipping {spec}: {e}", file=sys.stderr)
                    continue
                finally:
                    env.close()
                key = f"{template.name}:{action}"
                results[f"{key}/{name}"] = {**{k: v for k, v in res.items() if k != "per_episode"},
                                            "success": {"source": "template", "success": stated[action]["success"]}}
                n_success = sum(bool(ep["success"]) for ep in res["per_episode"])
                total = totals.setdefault(name, [0, 0])
                total[0] += n_success
                total[1] += len(res["per_episode"])
                n_wp = res["per_episode"][0]["n_waypoints"]
                rows.append(f"| {key} | {name} | {res['success_rate']:.0%} ({n_success}/{len(res['per_episode'])}) | "
                            f"{res['waypoints_reached_mean']:.2f} / {n_wp} |")
                print(rows[-1], flush=True)
    print()
    print(f"{args.episodes} episodes per row, seeds {args.seed}..{args.seed + args.episodes - 1}; "
          "success as each template's action states it")
    print("| template:action | policy | success | waypoints reached |")
    print("|---|---|---|---|")
    print("\n".join(rows))
    print()
    overall = {name: {"success_rate": s / n, "successes": s, "episodes": n} for name, (s, n) in totals.items()}
    for name, o in overall.items():
        print(f"overall {name}: {o['success_rate']:.1%} ({o['successes']}/{o['episodes']})")
    if args.json:
        write_json_atomic(args.json, {"episodes": args.episodes, "seed": args.seed, "rows": results,
                                      "overall": overall})
    return 0


if __name__ == "__main__":
    sys.exit(main())
