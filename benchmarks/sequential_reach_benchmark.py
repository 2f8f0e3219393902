"""SequentialReach: the curriculum's agent, its stage-1 model and a random policy in the obstacle scene.

The issue's target table. Every row runs the same held-out episodes (seeds ``--seed .. --seed + --episodes
- 1``, default 50 from 20000: below the evaluation-seed limit that training seeds stay above, and away from
the stage configs' evaluation seeds, 10000 on) on ``SequentialReach`` in the curriculum's scene: the Panda,
the original's fixed positions (``positions="default"``, :data:`~at_suite.tasks.sequential_reach.DEFAULT_POSITIONS`)
with both obstacles on the table (:data:`SCENE`). The rows:

* ``agent``: the model after both stages (``--agent``, a model zip or a run directory; default the shipped
  SequentialReach agent, :data:`DEFAULT_AGENT`);
* ``stage 1``: the stage-1 model, trained without obstacles (``--stage1``; default :data:`DEFAULT_STAGE1`);
* ``random``: uniform random joint targets, the policy ``at-suite evaluate --model random`` runs (made
  afresh for each episode, seeded with the episode's seed).

The env and each policy are built as ``at-suite evaluate --env SequentialReach`` builds them
(:meth:`~at_suite.agents.parallel.EvaluationSpec.for_task`: a model's meta gives its joint ranges and
distance sensors), then :data:`SCENE` is set, and the episodes run through
:func:`~at_suite.agents.evaluation.evaluate` (``--workers`` processes, the results of one). The metrics
are the env's (``SequentialReach.summarise_metrics``, labelled as its ``metric_formats`` label them and
``at-suite evaluate`` prints them): success (at least one clean green → red → blue → green cycle), cycles
and clean cycles per episode, the obstacle-contact rate (episodes with any obstacle touch) and targets
found. The issue's target: the agent succeeds in >= 80% of the episodes.

    python benchmarks/sequential_reach_benchmark.py [--agent PATH] [--stage1 PATH] [--episodes 50]
        [--seed 20000] [--workers N] [--out benchmarks/results] [--quiet]

The table is printed as Markdown and written, with every row's evaluation summary as strict JSON, to
``--out``/sequential_reach.md and .json, both only after every row has finished: Ctrl-C stops with exit
status 130 and writes nothing. A missing model, a model that does not fit the env or an output directory
that cannot be written fails before any episode, with one line naming it (exit status 2).
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from pathlib import Path
from typing import Any

if str(Path(__file__).resolve().parent) not in sys.path:  # _compare.py, also when this file is loaded by path
    sys.path.insert(0, str(Path(__file__).resolve().parent))

# the exit statuses are this script's too (main returns them)
from _compare import (EXIT_INTERRUPTED, EXIT_INVALID, add_episode_arguments, benchmark_main, fmt,  # noqa: E402,F401
                      run_with_bar)

from at_suite.agents.evaluation import EVAL_WALL_TIME_KEY, WORKERS_KEY, evaluate  # noqa: E402
from at_suite.agents.parallel import EvaluationSpec, default_workers  # noqa: E402
from at_suite.agents.policies import PolicyLoadError, resolve_model_path  # noqa: E402
from at_suite.cli import positive_int  # noqa: E402
from at_suite.errors import ATSuiteError  # noqa: E402
from at_suite.outputs import OutputError, check_dir_writable  # noqa: E402
from at_suite.tasks.sequential_reach import SEQUENTIAL_REACH_METRIC_FORMATS  # noqa: E402

ENV = "SequentialReach"
ROOT = Path(__file__).resolve().parents[1]
DEFAULT_SEED = 20_000
DEFAULT_EPISODES = 50
DEFAULT_OUT = ROOT / "benchmarks" / "results"
OUT_NAME = "sequential_reach"
"""The files written to ``--out``: ``sequential_reach.md`` and ``sequential_reach.json``."""

SHIPPED = Path("at_suite") / "agents" / "shipped" / "sequential_reach"
DEFAULT_AGENT = SHIPPED / "sequential_reach_agent.zip"
"""The shipped SequentialReach agent (after both stages), relative to the repository root."""
DEFAULT_STAGE1 = SHIPPED / "stage1" / "stage1_model.zip"
"""The shipped stage-1 model, relative to the repository root."""

SCENE: dict[str, Any] = {"robots": "Panda", "obstacles": True, "positions": "default"}
"""The env arguments of every row: the curriculum's robot and fixed scene, with the obstacles."""

SUCCESS_TARGET = 0.8
"""The agent's success rate (episodes with a clean cycle) must reach this."""

ROWS = (("agent", "agent"), ("stage1", "stage 1"), ("random", "random"))
"""``(row, label)`` of the table's rows, in order."""

METRICS = ("cycles_mean", "clean_cycles_mean", "cycle_rate", "obstacle_contact_rate", "obstacle_contacts_mean",
           "targets_found_mean")
"""The env's summary metrics (``SequentialReach.summarise_metrics``) a row keeps."""

COLUMNS = ("cycles_mean", "clean_cycles_mean", "obstacle_contact_rate", "targets_found_mean")
"""The metrics of the table's columns after success, headed and formatted as the env's ``metric_formats``."""


class MissingModelError(ATSuiteError):
    """A row's model file or run directory does not exist."""


class _Parser(argparse.ArgumentParser):
    """``parse_args`` checks ``--out`` and names the files :func:`~_compare.benchmark_main` writes (``json``,
    ``markdown``) in it."""

    def parse_args(self, args=None, namespace=None):  # noqa: D102 (argparse's)
        ns = super().parse_args(args, namespace)
        try:
            out = check_dir_writable(ns.out, "--out")
        except OutputError as e:
            self.error(str(e))
        ns.json, ns.markdown = str(out / f"{OUT_NAME}.json"), str(out / f"{OUT_NAME}.md")
        return ns


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="sequential_reach_benchmark", description=__doc__.splitlines()[0])
    p.add_argument("--agent", default=str(DEFAULT_AGENT), metavar="PATH",
                   help=f"the model after both stages: a model .zip or a run directory (default {DEFAULT_AGENT})")
    p.add_argument("--stage1", default=str(DEFAULT_STAGE1), metavar="PATH",
                   help=f"the stage-1 model: a model .zip or a run directory (default {DEFAULT_STAGE1})")
    add_episode_arguments(p, DEFAULT_SEED, DEFAULT_EPISODES)
    p.add_argument("--workers", type=positive_int, metavar="N",
                   help="processes that run each row's episodes at once, as at-suite evaluate (default: the number "
                        "of cores); the results are those of --workers 1")
    p.add_argument("--out", default=str(DEFAULT_OUT), metavar="DIR",
                   help=f"directory of {OUT_NAME}.md and {OUT_NAME}.json "
                        "(default: the repository's benchmarks/results)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    return p


def _model(path: str) -> str:
    """A model path as given, or, for a relative path that does not exist here, the repository's (the
    defaults are relative to the repository root, wherever the script runs)."""
    p = Path(path)
    return str(ROOT / p) if not p.is_absolute() and not p.exists() and (ROOT / p).exists() else path


def model_specs(args: argparse.Namespace) -> dict[str, str]:
    """Each row's policy spec: the ``--agent`` and ``--stage1`` models, ``"random"``; raises
    :class:`MissingModelError` naming the option and the path of a model that does not exist."""
    specs = {}
    for row, option, default, stage in (("agent", "--agent", DEFAULT_AGENT, 2),
                                        ("stage1", "--stage1", DEFAULT_STAGE1, 1)):
        given = getattr(args, row)
        path = _model(given)
        if not Path(path).exists():
            hint = (f"; train it with configs/sequential_reach_stage{stage}.yaml and pass "
                    f"{option} runs/sequential_reach_stage{stage}" if given == str(default) else "")
            raise MissingModelError(f"{option}: no model at {given}{hint}")
        specs[row] = path
    specs["random"] = "random"
    return specs


def scene_spec(policy: str) -> EvaluationSpec:
    """The :class:`EvaluationSpec` of ``at-suite evaluate --env SequentialReach --model <policy>`` with the
    env arguments of :data:`SCENE` (the scene is the benchmark's, whatever scene a model was trained in)."""
    spec = EvaluationSpec.for_task(ENV, policy=policy, env_kwargs=SCENE)
    return dataclasses.replace(spec, env_kwargs={**spec.env_kwargs, **SCENE})


class Row:
    """One row's env and policy, built (and the policy loaded) before any episode runs."""

    def __init__(self, row: str, option: str, policy: str, seed: int) -> None:
        self.row, self.policy = row, policy
        try:
            self.model_file = None if policy == "random" else str(resolve_model_path(policy, ENV))
            self.spec = scene_spec(policy)
            self.env = self.spec.make_env()
        except PolicyLoadError as e:
            raise PolicyLoadError(f"{option}: {e}") from None
        try:
            self.policy_for, self.name = self.spec.episode_policies(self.env, seed=seed)
        except PolicyLoadError as e:
            self.env.close()
            raise PolicyLoadError(f"{option}: {e}") from None

    def evaluate(self, args: argparse.Namespace, on_episode) -> dict[str, Any]:
        """The evaluation summary (``EvaluationResult.to_dict`` without ``per_episode``) with the processes
        that ran it, its duration, the env's horizon (``max_steps``) and the env arguments."""
        t0 = time.perf_counter()
        result = evaluate(self.env, self.policy_for, episodes=args.episodes, seed=args.seed, policy_name=self.name,
                          progress=False, on_episode=on_episode, workers=args.workers or default_workers(),
                          spec=self.spec)
        summary = result.to_dict()
        summary.pop("per_episode")
        summary.update({WORKERS_KEY: result.workers, EVAL_WALL_TIME_KEY: time.perf_counter() - t0,
                        "max_steps": self.env.unwrapped.robosuite_env.horizon,
                        "env_kwargs": dict(self.spec.env_kwargs)})
        return summary

    def close(self) -> None:
        self.env.close()


def meets_target(row: str, summary: dict[str, Any]) -> bool | None:
    """Whether the agent meets the issue's target (None for the stage-1 and random rows)."""
    return bool(summary.get("success_rate", 0.0) >= SUCCESS_TARGET) if row == "agent" else None


def make_rows(summaries: list[tuple[str, str, dict[str, Any]]]) -> list[dict[str, Any]]:
    """One table row per ``(row, model, summary)``: the summary's success rate and metrics (NaN where it has
    none) as they are, and whether it meets the target."""
    labels = dict(ROWS)
    return [{"row": row, "policy": labels[row], "model": model, "episodes": s["episodes"], "max_steps": s["max_steps"],
             "success_rate": s["success_rate"], **{k: s.get(k, float("nan")) for k in METRICS},
             "return_mean": s["return_mean"], "wall_time": s["wall_time"], "meets_target": meets_target(row, s)}
            for row, model, s in summaries]


def _column(key: str) -> tuple[str, str]:
    label, spec = SEQUENTIAL_REACH_METRIC_FORMATS[key][:2]
    return label, spec


def markdown_table(rows: list[dict[str, Any]], args: argparse.Namespace, command: str) -> str:
    """The rows as a Markdown table with a caption naming the scene, episodes, seeds and command."""
    last = args.seed + args.episodes - 1
    steps = "/".join(str(n) for n in sorted({r["max_steps"] for r in rows}))
    headers = ["policy", "model", "success"] + [_column(k)[0] for k in COLUMNS] + [f">= {SUCCESS_TARGET:.0%}"]
    lines = [f"SequentialReach ({SCENE['robots']}), the fixed scene with both obstacles, {args.episodes} episodes "
             f"per row on held-out seeds {args.seed}..{last}, {steps} steps each; `{command}`.", "",
             "| " + " | ".join(headers) + " |", "|" + "---|" * len(headers)]
    for r in rows:
        target = {True: "yes", False: "no", None: "–"}[r["meets_target"]]
        model = "–" if r["model"] == "random" else f"`{_shown(r['model'])}`"
        cells = [r["policy"], model, fmt(r["success_rate"], ".0%")] + \
            [fmt(r[k], _column(k)[1]) for k in COLUMNS] + [target]
        lines.append("| " + " | ".join(cells) + " |")
    lines += ["", "Success: at least one green → red → blue → green cycle without an obstacle touch; "
                  "obstacle-contact rate: episodes with any obstacle touch; targets found: distinct targets touched "
                  "(0 to 3), per episode.",
              f"Target: the agent (after both stages) succeeds in >= {SUCCESS_TARGET:.0%} of the episodes."]
    return "\n".join(lines) + "\n"


def _shown(path: str) -> str:
    """``path`` relative to the repository root when it is inside it."""
    p = Path(path)
    try:
        return str(p.resolve().relative_to(ROOT))
    except ValueError:
        return path


def run(args: argparse.Namespace) -> tuple[list[dict[str, Any]], list[tuple[str, str, dict[str, Any]]]]:
    """Every row's evaluation, one progress bar over all their episodes; every model is checked and loaded
    before the first episode."""
    specs = model_specs(args)
    options = {"agent": "--agent", "stage1": "--stage1", "random": "random"}
    built: list[Row] = []
    try:
        for row, _ in ROWS:
            built.append(Row(row, options[row], specs[row], args.seed))
        jobs = [({"policy": b.row}, lambda on_episode, b=b: b.evaluate(args, on_episode)) for b in built]
        results = run_with_bar(jobs, episodes=args.episodes, desc=ENV, quiet=args.quiet)
    finally:
        for b in built:
            b.close()
    summaries = [(b.row, b.policy if b.model_file is None else _shown(b.model_file), s)
                 for b, s in zip(built, results)]
    return make_rows(summaries), summaries


def _table(result, args: argparse.Namespace, command: str) -> str:
    return markdown_table(result[0], args, command)


def _payload(result, args: argparse.Namespace, command: str, wall_time: float) -> dict[str, Any]:
    rows, summaries = result
    return {
        "benchmark": "sequential_reach", "env": ENV, "scene": SCENE, "episodes": args.episodes,
        "seeds": [args.seed, args.seed + args.episodes - 1], "command": command,
        "targets": {"agent_success": SUCCESS_TARGET}, "wall_time": wall_time, "rows": rows,
        "summaries": [{"row": row, "model": model, **s} for row, model, s in summaries]}


def main(argv: list[str] | None = None) -> int:
    return benchmark_main(prog="sequential_reach_benchmark", script="benchmarks/sequential_reach_benchmark.py",
                          parser=build_parser(), argv=argv, run=run, table=_table, payload=_payload)


if __name__ == "__main__":
    sys.exit(main())
