"""Push: the scripted, random and learned policies side by side, with and without observation noise.

Every policy runs the same held-out episodes (seeds ``--seed .. --seed + --episodes - 1``, default from
20000: below the evaluation-seed limit that training seeds stay above, and away from the training
configs' evaluation seeds) at each observation-noise level (``--obs-noise``, m; default 0 and 0.01), on
``Push`` built for ``--robot`` as ``at-suite evaluate --env Push`` builds it (a model's observation
arguments from its meta). The metrics are :func:`at_suite.agents.evaluation.evaluate`'s: success rate,
mean pushes to success, invalid-action rate, final distance (median, mean), control steps per executed
push. Each policy's row also compares it with the scripted policy at the same noise level: the success
difference in percentage points and the ratio of mean pushes to success (the issue's targets: scripted
>= 95% without noise; a learned policy within 5 points and within 20% of the scripted one).

    python benchmarks/push_benchmark.py [--models scripted random agent run/best_model.zip ...]
        [--episodes 100] [--seed 20000] [--obs-noise 0 0.01] [--robot UR5e]
        [--json F] [--markdown F] [--quiet]

``--models``: named Push policies (``scripted``, ``random``: seeded by ``--seed``), ``agent`` (the shipped
Push agent) or model paths; default ``scripted random``, plus ``agent`` when the shipped Push agent
exists. ``scripted`` is always run (first), as the baseline of the comparison. The table is printed as
Markdown; ``--markdown F`` writes it (for docs/results.md), ``--json F`` writes the rows and each
evaluation's summary as strict JSON. Both are written only after every row has finished: Ctrl-C stops
with exit status 130 and writes nothing.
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
                      benchmark_main, check_models, evaluate_summary, fmt, non_negative_float, ratio, run_with_bar,
                      unique_models)

from at_suite.agents.policies import shipped_agent  # noqa: E402

ENV = "Push"
DEFAULT_SEED = 20_000
DEFAULT_NOISE = (0.0, 0.01)

SCRIPTED_SUCCESS_TARGET = 0.95
"""The scripted policy's success rate without observation noise must reach this."""
LEARNED_SUCCESS_POINTS = 5.0
"""A learned policy's success rate must be within this many percentage points of the scripted one's."""
LEARNED_PUSHES_RATIO = 1.2
"""A learned policy's mean pushes to success must be within this factor of the scripted one's."""

METRICS = ("success_rate", "pushes_to_success_mean", "invalid_action_rate", "final_distance_median",
           "final_distance_mean", "control_steps_mean")
"""The evaluation summary's fields that make a row (see ``at_suite.agents.evaluation``)."""


def default_models() -> list[str]:
    """``scripted``, ``random``, and ``agent`` when the shipped Push agent exists."""
    return ["scripted", "random"] + (["agent"] if shipped_agent(ENV).is_file() else [])


def model_list(specs: list[str]) -> list[str]:
    """``specs`` without repeats, ``scripted`` first (the comparison's baseline)."""
    return unique_models("scripted", specs)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="push_benchmark", description=__doc__.splitlines()[0])
    p.add_argument("--models", nargs="+", metavar="MODEL",
                   help="policies: scripted, random, agent or model paths (default: scripted random, plus agent "
                        "when the shipped Push agent exists); scripted always runs, as the baseline")
    add_episode_arguments(p, DEFAULT_SEED)
    p.add_argument("--obs-noise", type=non_negative_float, nargs="+", default=list(DEFAULT_NOISE), metavar="M",
                   help="observation-noise standard deviations (m), one set of rows each (default 0 0.01)")
    p.add_argument("--robot", default="UR5e", help="robot arm (default UR5e)")
    add_output_arguments(p)
    return p


def evaluate_row(spec: str, noise: float, args: argparse.Namespace, on_episode) -> dict[str, Any]:
    """``spec``'s evaluation summary (``EvaluationResult.to_dict`` without ``per_episode``) at ``noise``,
    the env built as ``at-suite evaluate`` builds it, with ``max_pushes`` (the env's horizon)."""
    return evaluate_summary(ENV, spec, episodes=args.episodes, seed=args.seed, on_episode=on_episode,
                            env_kwargs={"robots": args.robot, "obs_noise": noise},
                            describe=lambda env: {"max_pushes": env.unwrapped.robosuite_env.horizon})


def make_rows(summaries: list[tuple[str, float, dict[str, Any]]]) -> list[dict[str, Any]]:
    """One row per (policy, noise): its metrics and its comparison with ``scripted`` at that noise."""
    baseline = {noise: s for spec, noise, s in summaries if spec == "scripted"}
    rows = []
    for spec, noise, s in summaries:
        base = baseline[noise]
        row = {"policy": s["policy"], "model": spec, "obs_noise": noise, "episodes": s["episodes"],
               "max_pushes": s["max_pushes"],
               **{k: s.get(k, float("nan")) for k in METRICS},
               "success_vs_scripted_points": 100.0 * (s["success_rate"] - base["success_rate"]),
               "pushes_vs_scripted_ratio": ratio(s["pushes_to_success_mean"], base["pushes_to_success_mean"]),
               "wall_time": s["wall_time"]}
        if spec == "scripted":
            row["meets_target"] = (s["success_rate"] >= SCRIPTED_SUCCESS_TARGET) if noise == 0 else None
        elif spec == "random":
            row["meets_target"] = None
        else:  # a learned policy
            row["meets_target"] = bool(abs(row["success_vs_scripted_points"]) <= LEARNED_SUCCESS_POINTS
                                       and row["pushes_vs_scripted_ratio"] <= LEARNED_PUSHES_RATIO)
        rows.append(row)
    return rows


def markdown_table(rows: list[dict[str, Any]], args: argparse.Namespace, command: str) -> str:
    """The rows as a Markdown table with a caption naming the episodes, seeds, robot and command."""
    last = args.seed + args.episodes - 1
    pushes = "/".join(str(n) for n in sorted({r["max_pushes"] for r in rows}))
    lines = [f"Push ({args.robot}), {args.episodes} episodes per row on held-out seeds {args.seed}..{last}, "
             f"at most {pushes} pushes each; `{command}`.", "",
             "| policy | obs noise | success | pushes to success | invalid actions | final distance median / mean "
             "| control steps per push | success vs scripted | pushes vs scripted |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        baseline = r["model"] == "scripted"
        lines.append(
            f"| {r['policy']} | {100 * r['obs_noise']:g} cm | {fmt(r['success_rate'], '.0%')} | "
            f"{fmt(r['pushes_to_success_mean'], '.2f')} | {fmt(r['invalid_action_rate'], '.1%')} | "
            f"{fmt(r['final_distance_median'], '.1f', 100)} / {fmt(r['final_distance_mean'], '.1f', 100)} cm | "
            f"{fmt(r['control_steps_mean'], '.0f')} | "
            f"{'–' if baseline else fmt(r['success_vs_scripted_points'], '+.0f', suffix=' pts')} | "
            f"{'–' if baseline else fmt(r['pushes_vs_scripted_ratio'], '.2f', suffix='×')} |")
    lines += ["", f"Targets: scripted >= {SCRIPTED_SUCCESS_TARGET:.0%} success without noise; a learned policy "
                  f"within {LEARNED_SUCCESS_POINTS:g} points of the scripted success rate and within "
                  f"{LEARNED_PUSHES_RATIO - 1:.0%} of its mean pushes (at the same noise)."]
    return "\n".join(lines) + "\n"


def run(args: argparse.Namespace) -> tuple[list[dict[str, Any]], list[tuple[str, float, dict[str, Any]]]]:
    """Every (noise, policy) evaluation, one progress bar over all their episodes."""
    specs = model_list(args.models or default_models())
    check_models(specs, ENV)  # a missing model or a bad meta fails before any episode
    cells = [(spec, noise) for noise in args.obs_noise for spec in specs]
    jobs = [({"policy": spec, "noise": f"{100 * noise:g}cm"},
             lambda on_episode, spec=spec, noise=noise: evaluate_row(spec, noise, args, on_episode))
            for spec, noise in cells]
    summaries = [(spec, noise, s) for (spec, noise), s in
                 zip(cells, run_with_bar(jobs, episodes=args.episodes, desc=ENV, quiet=args.quiet))]
    return make_rows(summaries), summaries


def _table(result, args: argparse.Namespace, command: str) -> str:
    return markdown_table(result[0], args, command)


def _payload(result, args: argparse.Namespace, command: str, wall_time: float) -> dict[str, Any]:
    rows, summaries = result
    return {
        "benchmark": "push", "env": ENV, "robot": args.robot, "episodes": args.episodes,
        "seeds": [args.seed, args.seed + args.episodes - 1], "obs_noise": args.obs_noise, "command": command,
        "targets": {"scripted_success": SCRIPTED_SUCCESS_TARGET, "learned_success_points": LEARNED_SUCCESS_POINTS,
                    "learned_pushes_ratio": LEARNED_PUSHES_RATIO},
        "wall_time": wall_time, "rows": rows,
        "summaries": [{"model": spec, "obs_noise": noise, **s} for spec, noise, s in summaries]}


def main(argv: list[str] | None = None) -> int:
    return benchmark_main(prog="push_benchmark", script="benchmarks/push_benchmark.py", parser=build_parser(),
                          argv=argv, run=run, table=_table, payload=_payload)


if __name__ == "__main__":
    sys.exit(main())
