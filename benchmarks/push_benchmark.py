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
import math
import os
import shlex
import sys
import time
from pathlib import Path
from typing import Any

import at_suite  # noqa: F401  (registers the envs)
from at_suite.agents.evaluation import evaluate
from at_suite.agents.policies import load_policy, observation_kwargs, shipped_agent
from at_suite.cli import non_negative_int, positive_int
from at_suite.envs.gymnasium_env import make_gymnasium_env
from at_suite.errors import ATSuiteError
from at_suite.outputs import check_writable, temporary_sibling, write_json_atomic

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

EXIT_INVALID = 2
EXIT_INTERRUPTED = 130


def default_models() -> list[str]:
    """``scripted``, ``random``, and ``agent`` when the shipped Push agent exists."""
    return ["scripted", "random"] + (["agent"] if shipped_agent(ENV).is_file() else [])


def model_list(specs: list[str]) -> list[str]:
    """``specs`` without repeats, ``scripted`` first (the comparison's baseline)."""
    out = ["scripted"]
    for spec in specs:
        if spec not in out:
            out.append(spec)
    return out


def _non_negative_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(value) or value < 0:
        raise argparse.ArgumentTypeError(f"must be a finite number >= 0, got {text}")
    return value


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="push_benchmark", description=__doc__.splitlines()[0])
    p.add_argument("--models", nargs="+", metavar="MODEL",
                   help="policies: scripted, random, agent or model paths (default: scripted random, plus agent "
                        "when the shipped Push agent exists); scripted always runs, as the baseline")
    p.add_argument("--episodes", type=positive_int, default=100, help="episodes per row (default 100)")
    p.add_argument("--seed", type=non_negative_int, default=DEFAULT_SEED,
                   help=f"seed of the first episode, episode i uses seed + i (default {DEFAULT_SEED})")
    p.add_argument("--obs-noise", type=_non_negative_float, nargs="+", default=list(DEFAULT_NOISE), metavar="M",
                   help="observation-noise standard deviations (m), one set of rows each (default 0 0.01)")
    p.add_argument("--robot", default="UR5e", help="robot arm (default UR5e)")
    p.add_argument("--json", metavar="FILE", help="write the rows and summaries as JSON")
    p.add_argument("--markdown", metavar="FILE", help="write the table as Markdown")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    return p


def evaluate_row(spec: str, noise: float, args: argparse.Namespace, on_episode) -> dict[str, Any]:
    """``spec``'s evaluation summary (``EvaluationResult.to_dict`` without ``per_episode``) at ``noise``,
    the env built as ``at-suite evaluate`` builds it."""
    kwargs: dict[str, Any] = {"robots": args.robot, "obs_noise": noise}
    kwargs.update(observation_kwargs(spec, ENV))  # a model decides the observation layout it needs
    env = make_gymnasium_env(ENV, **kwargs)
    max_pushes = env.unwrapped.robosuite_env.horizon
    try:
        policy, name = load_policy(spec, env.observation_spec, env=env, seed=args.seed)
        result = evaluate(env, policy, episodes=args.episodes, seed=args.seed, policy_name=name, progress=False,
                          on_episode=on_episode)
    finally:
        env.close()
    summary = result.to_dict()
    summary.pop("per_episode")
    summary["max_pushes"] = max_pushes
    return summary


def _ratio(a: float, b: float) -> float:
    return a / b if math.isfinite(a) and math.isfinite(b) and b > 0 else float("nan")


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
               "pushes_vs_scripted_ratio": _ratio(s["pushes_to_success_mean"], base["pushes_to_success_mean"]),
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


def _fmt(value: float, fmt: str, scale: float = 1.0, suffix: str = "") -> str:
    return f"{scale * value:{fmt}}{suffix}" if value is not None and math.isfinite(value) else "–"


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
            f"| {r['policy']} | {100 * r['obs_noise']:g} cm | {_fmt(r['success_rate'], '.0%')} | "
            f"{_fmt(r['pushes_to_success_mean'], '.2f')} | {_fmt(r['invalid_action_rate'], '.1%')} | "
            f"{_fmt(r['final_distance_median'], '.1f', 100)} / {_fmt(r['final_distance_mean'], '.1f', 100)} cm | "
            f"{_fmt(r['control_steps_mean'], '.0f')} | "
            f"{'–' if baseline else _fmt(r['success_vs_scripted_points'], '+.0f', suffix=' pts')} | "
            f"{'–' if baseline else _fmt(r['pushes_vs_scripted_ratio'], '.2f', suffix='×')} |")
    lines += ["", f"Targets: scripted >= {SCRIPTED_SUCCESS_TARGET:.0%} success without noise; a learned policy "
                  f"within {LEARNED_SUCCESS_POINTS:g} points of the scripted success rate and within "
                  f"{LEARNED_PUSHES_RATIO - 1:.0%} of its mean pushes (at the same noise)."]
    return "\n".join(lines) + "\n"


def _write_text_atomic(path: str, text: str) -> None:
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = temporary_sibling(target, suffix=target.suffix)
    try:
        tmp.write_text(text)
        os.replace(tmp, target)
    finally:
        tmp.unlink(missing_ok=True)


def run(args: argparse.Namespace) -> tuple[list[dict[str, Any]], list[tuple[str, float, dict[str, Any]]]]:
    """Every (noise, policy) evaluation, one progress bar over all their episodes."""
    from tqdm.auto import tqdm

    specs = model_list(args.models or default_models())
    for spec in specs:  # a missing model or a bad meta fails before any episode
        observation_kwargs(spec, ENV)
    bar = tqdm(total=len(specs) * len(args.obs_noise) * args.episodes, unit="ep", desc=ENV,
               disable=True if args.quiet else None)
    summaries = []
    try:
        for noise in args.obs_noise:
            for spec in specs:
                bar.set_postfix(policy=spec, noise=f"{100 * noise:g}cm")
                summaries.append((spec, noise, evaluate_row(spec, noise, args, lambda i, ep: bar.update())))
    finally:
        bar.close()
    return make_rows(summaries), summaries


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    command = "python benchmarks/push_benchmark.py " + shlex.join(sys.argv[1:] if argv is None else argv)
    command = command.strip()
    t0 = time.perf_counter()
    try:
        for path, name in ((args.json, "--json"), (args.markdown, "--markdown")):
            if path is not None:
                check_writable(path, name)
        rows, summaries = run(args)
    except KeyboardInterrupt:  # EvaluationInterrupted too: its partial rows are not written
        print("push_benchmark: interrupted; nothing written", file=sys.stderr)
        return EXIT_INTERRUPTED
    except (ATSuiteError, OSError) as e:
        print(f"push_benchmark: {e}", file=sys.stderr)
        return EXIT_INVALID
    table = markdown_table(rows, args, command)
    print(table, end="")
    if args.json:
        write_json_atomic(args.json, {
            "benchmark": "push", "env": ENV, "robot": args.robot, "episodes": args.episodes,
            "seeds": [args.seed, args.seed + args.episodes - 1], "obs_noise": args.obs_noise, "command": command,
            "targets": {"scripted_success": SCRIPTED_SUCCESS_TARGET, "learned_success_points": LEARNED_SUCCESS_POINTS,
                        "learned_pushes_ratio": LEARNED_PUSHES_RATIO},
            "wall_time": time.perf_counter() - t0, "rows": rows,
            "summaries": [{"model": spec, "obs_noise": noise, **s} for spec, noise, s in summaries]})
        print(f"wrote {args.json}")
    if args.markdown:
        _write_text_atomic(args.markdown, table)
        print(f"wrote {args.markdown}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
