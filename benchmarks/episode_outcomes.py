"""Which episodes each policy succeeds on, against a baseline's: the failures it solves and those it adds.

Evaluates the baseline (``--baseline``, default the servo) and each ``--policies`` entry on the same
held-out episodes of one env (WaypointReach by default, its target distribution) and prints one row per
seed that any of them failed, then, for each policy, how many of the baseline's failures it solves and
how many episodes it fails that the baseline solved (with their seeds).

    python benchmarks/episode_outcomes.py --policies clone runs/waypoint_rfd_a025/best_model.zip --episodes 100 --seed 1000 [--json FILE]
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

if str(Path(__file__).resolve().parent) not in sys.path:  # _compare.py, also when this file is loaded by path
    sys.path.insert(0, str(Path(__file__).resolve().parent))

from at_suite.cli import env_kwarg  # noqa: E402

from _compare import (add_episode_arguments, add_output_arguments, benchmark_main, check_models,  # noqa: E402
                      evaluate_summary, run_with_bar, unique_models)


@dataclass(frozen=True)
class OutcomeDiff:
    """One policy's episodes against the baseline's, as sorted seed tuples."""

    solved: tuple[int, ...]
    """Seeds the baseline failed and the policy succeeded on."""
    lost: tuple[int, ...]
    """Seeds the baseline succeeded on and the policy failed."""
    both_failed: tuple[int, ...]


def outcome_diff(baseline: Mapping[int, bool], other: Mapping[int, bool]) -> OutcomeDiff:
    """Compare per-seed successes; both must cover the same seeds."""
    if set(baseline) != set(other):
        raise ValueError("outcome_diff: the two policies were evaluated on different seeds")
    seeds = sorted(baseline)
    return OutcomeDiff(solved=tuple(s for s in seeds if not baseline[s] and other[s]),
                       lost=tuple(s for s in seeds if baseline[s] and not other[s]),
                       both_failed=tuple(s for s in seeds if not baseline[s] and not other[s]))


def _run(args: argparse.Namespace) -> list[dict[str, Any]]:
    specs = unique_models(args.baseline, args.policies)
    check_models(specs, args.env)

    def job(spec: str):
        def run(on_episode):
            outcomes: dict[int, bool] = {}

            def record(i: int, episode: Any) -> None:
                outcomes[int(episode.seed)] = bool(episode.success)
                on_episode(i, episode)

            summary = evaluate_summary(args.env, spec, episodes=args.episodes, seed=args.seed, on_episode=record,
                                       env_kwargs=dict(args.env_kwargs))
            if len(outcomes) != args.episodes:
                raise RuntimeError(f"episode_outcomes: {spec} reported {len(outcomes)} of {args.episodes} episodes")
            return {"spec": spec, "policy": summary["policy"], "success_rate": summary["success_rate"],
                    "outcomes": outcomes}
        return run

    return run_with_bar([({"policy": spec}, job(spec)) for spec in specs], episodes=args.episodes,
                        desc="episodes", quiet=args.quiet)


def _diffs(rows: Sequence[Mapping[str, Any]]) -> list[OutcomeDiff]:
    return [outcome_diff(rows[0]["outcomes"], row["outcomes"]) for row in rows[1:]]


def _seeds(seeds: Sequence[int]) -> str:
    return ", ".join(map(str, seeds)) or "none"


def _table(rows: list[dict[str, Any]], args: argparse.Namespace, command: str) -> str:
    names = [row["policy"] for row in rows]
    failed = sorted({s for row in rows for s, ok in row["outcomes"].items() if not ok})
    lines = [f"`{command}`", "", "| seed | " + " | ".join(names) + " |", "|---|" + "---|" * len(names)]
    for seed in failed:
        lines.append(f"| {seed} | " + " | ".join("ok" if row["outcomes"][seed] else "**fail**" for row in rows) + " |")
    lines.append("")
    base = rows[0]
    n_base = sum(not ok for ok in base["outcomes"].values())
    lines.append(f"{base['policy']} (baseline): {100 * base['success_rate']:.0f}% on seeds {args.seed}-"
                 f"{args.seed + args.episodes - 1}, {n_base} failures")
    for row, diff in zip(rows[1:], _diffs(rows)):
        lines.append(f"{row['policy']}: {100 * row['success_rate']:.0f}%; solves {len(diff.solved)} of the "
                     f"baseline's {n_base} failures ({_seeds(diff.solved)}); fails {len(diff.lost)} it solved "
                     f"({_seeds(diff.lost)})")
    return "\n".join(lines) + "\n"


def _payload(rows: list[dict[str, Any]], args: argparse.Namespace, command: str, wall_time: float) -> dict[str, Any]:
    return {"command": command, "env": args.env, "env_kwargs": dict(args.env_kwargs), "seed": args.seed,
            "episodes": args.episodes,
            "baseline": rows[0]["policy"], "wall_time": wall_time,
            "policies": [{"spec": row["spec"], "policy": row["policy"], "success_rate": row["success_rate"],
                          "failed_seeds": sorted(s for s, ok in row["outcomes"].items() if not ok)} for row in rows],
            "against_baseline": [{"policy": row["policy"], "solved": list(d.solved), "lost": list(d.lost),
                                  "both_failed": list(d.both_failed)} for row, d in zip(rows[1:], _diffs(rows))]}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--policies", nargs="+", required=True, metavar="POLICY",
                        help="named policies ('clone', 'rl', ...) or model paths compared with the baseline")
    parser.add_argument("--baseline", default="servo", help="the policy compared against (default servo)")
    parser.add_argument("--env", default="WaypointReach", help="registered env (default WaypointReach)")
    parser.add_argument("--env-kwarg", dest="env_kwargs", type=env_kwarg, action="append", default=[],
                        metavar="KEY=VALUE", help="an argument of the env, repeatable (values read as YAML)")
    add_episode_arguments(parser, default_seed=1000)
    add_output_arguments(parser)
    return benchmark_main(prog="episode_outcomes", script="benchmarks/episode_outcomes.py", parser=parser,
                          argv=argv, run=_run, table=_table, payload=_payload)


if __name__ == "__main__":
    sys.exit(main())
