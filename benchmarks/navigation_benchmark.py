"""Navigation: the random and the learned policies side by side on the same held-out episodes.

Every policy runs the same episodes (seeds ``--seed .. --seed + --episodes - 1``, default from 20000: below
the evaluation-seed limit that training seeds stay above, and away from the training configs' evaluation
seeds) on ``Navigation`` built as ``at-suite evaluate --env Navigation`` builds it (default arena, a model's
observation arguments from its meta). The metrics are the env's evaluation summary
(:func:`at_suite.agents.evaluation.evaluate` with ``Navigation.summarise_metrics``), read as they are:
success rate, collision rate, timeout rate, mean steps to goal and mean path ratio (path length over the
start-goal straight line; both means over the successful episodes), and the mean return. The issue's
targets for a learned policy: >= 90% success and < 5% collisions.

    python benchmarks/navigation_benchmark.py [--models random agent runs/navigation ...]
        [--episodes 100] [--seed 20000] [--json F] [--markdown F] [--quiet]

``--models``: ``random`` (seeded by ``--seed``), ``agent`` (the shipped Navigation agent) or model paths (a
file, or a run directory: its best, final or latest checkpoint model); default ``random``, plus ``agent``
when the shipped Navigation agent exists. ``random`` is always run (first), as the baseline. The table is
printed as Markdown; ``--markdown F`` writes it (for docs/results.md), ``--json F`` writes the rows and
each evaluation's summary as strict JSON. Both are written only after every row has finished: Ctrl-C
stops with exit status 130 and writes nothing.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

if str(Path(__file__).resolve().parent) not in sys.path:  # _compare.py, also when this file is loaded by path
    sys.path.insert(0, str(Path(__file__).resolve().parent))

# the exit statuses are this script's too (main returns them)
from _compare import (EXIT_INTERRUPTED, EXIT_INVALID, add_episode_arguments, add_output_arguments,  # noqa: E402,F401
                      benchmark_main, check_models, evaluate_summary, fmt, run_with_bar, unique_models)

from at_suite.agents.policies import shipped_agent  # noqa: E402

ENV = "Navigation"
DEFAULT_SEED = 20_000
BASELINE = "random"

LEARNED_SUCCESS_TARGET = 0.9
"""A learned policy's success rate must reach this."""
LEARNED_COLLISION_LIMIT = 0.05
"""A learned policy's collision rate must stay below this."""

METRICS = ("success_rate", "collision_rate", "timeout_rate", "mean_steps_to_goal", "mean_path_ratio",
           "return_mean", "return_std")
"""The evaluation summary's fields that make a row (``evaluate``'s and ``Navigation.summarise_metrics``')."""


def default_models() -> list[str]:
    """``random``, and ``agent`` when the shipped Navigation agent exists."""
    return [BASELINE] + (["agent"] if shipped_agent(ENV).is_file() else [])


def model_list(specs: list[str]) -> list[str]:
    """``specs`` without repeats, ``random`` first (the baseline)."""
    return unique_models(BASELINE, specs)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="navigation_benchmark", description=__doc__.splitlines()[0])
    p.add_argument("--models", nargs="+", metavar="MODEL",
                   help="policies: random, agent or model paths (default: random, plus agent when the shipped "
                        "Navigation agent exists); random always runs, as the baseline")
    add_episode_arguments(p, DEFAULT_SEED)
    add_output_arguments(p)
    return p


def _describe(env) -> dict[str, Any]:
    inner = env.unwrapped.robosuite_env
    return {"max_steps": inner.horizon, "arena_size": list(inner.config.arena_size),
            "n_obstacles": inner.config.n_obstacles}


def evaluate_row(spec: str, args: argparse.Namespace, on_episode) -> dict[str, Any]:
    """``spec``'s evaluation summary (``EvaluationResult.to_dict`` without ``per_episode``), the env built
    as ``at-suite evaluate`` builds it, with ``max_steps`` (the env's horizon), ``arena_size`` (m) and
    ``n_obstacles``."""
    return evaluate_summary(ENV, spec, episodes=args.episodes, seed=args.seed, on_episode=on_episode,
                            describe=_describe)


def meets_target(spec: str, summary: dict[str, Any]) -> bool | None:
    """Whether a learned policy meets the issue's targets (None for the random baseline)."""
    if spec == BASELINE:
        return None
    return bool(summary.get("success_rate", 0.0) >= LEARNED_SUCCESS_TARGET
                and summary.get("collision_rate", 1.0) < LEARNED_COLLISION_LIMIT)


def make_rows(summaries: list[tuple[str, dict[str, Any]]]) -> list[dict[str, Any]]:
    """One row per policy: the summary's metrics (NaN where it has none) and whether it meets the targets."""
    return [{"policy": s["policy"], "model": spec, "episodes": s["episodes"], "max_steps": s["max_steps"],
             **{k: s.get(k, float("nan")) for k in METRICS}, "wall_time": s["wall_time"],
             "meets_target": meets_target(spec, s)}
            for spec, s in summaries]


def markdown_table(rows: list[dict[str, Any]], args: argparse.Namespace, command: str,
                   arena: dict[str, Any] | None = None) -> str:
    """The rows as a Markdown table with a caption naming the arena, episodes, seeds and command."""
    last = args.seed + args.episodes - 1
    steps = "/".join(str(n) for n in sorted({r["max_steps"] for r in rows}))
    where = ""
    if arena is not None:
        x, y = arena["arena_size"]
        where = f" ({x:g} m × {y:g} m arena, {arena['n_obstacles']} obstacles)"
    lines = [f"Navigation{where}, {args.episodes} episodes per row on held-out seeds {args.seed}..{last}, "
             f"at most {steps} steps each; `{command}`.", "",
             "| policy | success | collision | timeout | steps to goal | path ratio | return |",
             "|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(
            f"| {r['policy']} | {fmt(r['success_rate'], '.0%')} | {fmt(r['collision_rate'], '.0%')} | "
            f"{fmt(r['timeout_rate'], '.0%')} | {fmt(r['mean_steps_to_goal'], '.1f')} | "
            f"{fmt(r['mean_path_ratio'], '.2f')} | {fmt(r['return_mean'], '.1f')} |")
    lines += ["", "Steps to goal and path ratio (path length over the start-goal straight line) are means over "
                  "the episodes that reached the goal.",
              f"Targets: a learned policy >= {LEARNED_SUCCESS_TARGET:.0%} success and < "
              f"{LEARNED_COLLISION_LIMIT:.0%} collisions."]
    return "\n".join(lines) + "\n"


def run(args: argparse.Namespace) -> tuple[list[dict[str, Any]], list[tuple[str, dict[str, Any]]]]:
    """Every policy's evaluation, one progress bar over all their episodes."""
    specs = model_list(args.models or default_models())
    check_models(specs, ENV)  # a missing model or a bad meta fails before any episode
    jobs = [({"policy": spec}, lambda on_episode, spec=spec: evaluate_row(spec, args, on_episode)) for spec in specs]
    summaries = list(zip(specs, run_with_bar(jobs, episodes=args.episodes, desc=ENV, quiet=args.quiet)))
    return make_rows(summaries), summaries


def _arena(summaries: list[tuple[str, dict[str, Any]]]) -> dict[str, Any] | None:
    first = summaries[0][1] if summaries else {}
    return {k: first[k] for k in ("arena_size", "n_obstacles")} if "arena_size" in first else None


def _table(result, args: argparse.Namespace, command: str) -> str:
    rows, summaries = result
    return markdown_table(rows, args, command, _arena(summaries))


def _payload(result, args: argparse.Namespace, command: str, wall_time: float) -> dict[str, Any]:
    rows, summaries = result
    return {
        "benchmark": "navigation", "env": ENV, **(_arena(summaries) or {}), "episodes": args.episodes,
        "seeds": [args.seed, args.seed + args.episodes - 1], "command": command,
        "targets": {"learned_success": LEARNED_SUCCESS_TARGET, "learned_collision_below": LEARNED_COLLISION_LIMIT},
        "wall_time": wall_time, "rows": rows,
        "summaries": [{"model": spec, **s} for spec, s in summaries]}


def main(argv: list[str] | None = None) -> int:
    return benchmark_main(prog="navigation_benchmark", script="benchmarks/navigation_benchmark.py",
                          parser=build_parser(), argv=argv, run=run, table=_table, payload=_payload)


if __name__ == "__main__":
    sys.exit(main())
