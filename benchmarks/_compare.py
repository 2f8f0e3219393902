"""What the policy-comparison benchmarks (``push_benchmark.py``, ``navigation_benchmark.py``) share.

Each benchmark evaluates a list of policies (named policies, ``agent`` or model paths) on the same held-out
episodes and prints one Markdown table row per evaluation:

* :func:`evaluate_summary` builds the env as ``at-suite evaluate`` builds it (a model's observation
  arguments from its meta, :func:`~at_suite.agents.policies.observation_kwargs`), loads the policy with
  :func:`~at_suite.agents.policies.load_policy` (``env=`` the built env, ``seed=`` the first episode's seed)
  and returns :func:`~at_suite.agents.evaluation.evaluate`'s summary without ``per_episode``.
* :func:`check_models` resolves every policy before any episode runs (a missing model or a bad meta fails
  in a second); :func:`run_with_bar` runs the evaluations under one progress bar over all their episodes.
* :func:`benchmark_main` is the scripts' ``main``: it checks ``--json``/``--markdown`` before any episode,
  prints the table, then writes the JSON (strict, :func:`~at_suite.outputs.write_json_atomic`) and the
  Markdown (atomically), both only after every evaluation has finished. Ctrl-C writes nothing and exits
  with :data:`EXIT_INTERRUPTED`; an :class:`~at_suite.errors.ATSuiteError` or ``OSError`` prints
  ``<prog>: <message>`` and exits with :data:`EXIT_INVALID`.
"""

from __future__ import annotations

import argparse
import math
import os
import shlex
import sys
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any, TypeVar

import at_suite  # noqa: F401  (registers the envs)
from at_suite.agents.evaluation import evaluate
from at_suite.agents.policies import load_policy, observation_kwargs
from at_suite.cli import non_negative_int, positive_int
from at_suite.envs.gymnasium_env import make_gymnasium_env
from at_suite.errors import ATSuiteError
from at_suite.outputs import check_writable, temporary_sibling, write_json_atomic

__all__ = ["EXIT_INVALID", "EXIT_INTERRUPTED", "OnEpisode", "unique_models", "non_negative_float",
           "add_episode_arguments", "add_output_arguments", "check_models", "evaluate_summary", "run_with_bar",
           "fmt", "ratio", "command_line", "write_text_atomic", "benchmark_main"]

EXIT_INVALID = 2
"""Exit status of a bad argument, model or output path."""
EXIT_INTERRUPTED = 130
"""Exit status after Ctrl-C (nothing written)."""

OnEpisode = Callable[[int, Any], None]
"""``evaluate``'s ``on_episode`` callback: ``(episode index, EpisodeResult)``."""

T = TypeVar("T")


def unique_models(first: str, specs: Iterable[str]) -> list[str]:
    """``first`` (the comparison's baseline), then ``specs`` without repeats."""
    out = [first]
    for spec in specs:
        if spec not in out:
            out.append(spec)
    return out


def non_negative_float(text: str) -> float:
    """argparse type: a finite number >= 0."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(value) or value < 0:
        raise argparse.ArgumentTypeError(f"must be a finite number >= 0, got {text}")
    return value


def add_episode_arguments(parser: argparse.ArgumentParser, default_seed: int, default_episodes: int = 100) -> None:
    """``--episodes`` (per row) and ``--seed`` (of the first episode; episode i uses seed + i)."""
    parser.add_argument("--episodes", type=positive_int, default=default_episodes,
                        help=f"episodes per row (default {default_episodes})")
    parser.add_argument("--seed", type=non_negative_int, default=default_seed,
                        help=f"seed of the first episode, episode i uses seed + i (default {default_seed})")


def add_output_arguments(parser: argparse.ArgumentParser) -> None:
    """``--json FILE``, ``--markdown FILE`` and ``--quiet`` (no progress bar)."""
    parser.add_argument("--json", metavar="FILE", help="write the rows and summaries as JSON")
    parser.add_argument("--markdown", metavar="FILE", help="write the table as Markdown")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def check_models(specs: Iterable[str], env_name: str) -> None:
    """Resolve every policy of ``env_name`` (its model file and meta) before any episode: raises
    :class:`~at_suite.agents.policies.PolicyLoadError` for the first that cannot be used."""
    for spec in specs:
        observation_kwargs(spec, env_name)


def evaluate_summary(env_name: str, spec: str, *, episodes: int, seed: int, on_episode: OnEpisode | None = None,
                     env_kwargs: Mapping[str, Any] | None = None,
                     describe: Callable[[Any], Mapping[str, Any]] | None = None) -> dict[str, Any]:
    """``spec``'s evaluation summary (``EvaluationResult.to_dict`` without ``per_episode``) on ``episodes``
    episodes from ``seed``, with the env built as ``at-suite evaluate`` builds it: ``env_kwargs``, then the
    model's observation arguments. ``describe(env)`` adds fields read from the built env (e.g. its horizon)."""
    kwargs: dict[str, Any] = dict(env_kwargs or {})
    kwargs.update(observation_kwargs(spec, env_name))  # a model decides the observation layout it needs
    env = make_gymnasium_env(env_name, **kwargs)
    extra = dict(describe(env)) if describe is not None else {}
    try:
        policy, name = load_policy(spec, env.observation_spec, env=env, seed=seed)
        result = evaluate(env, policy, episodes=episodes, seed=seed, policy_name=name, progress=False,
                          on_episode=on_episode)
    finally:
        env.close()
    summary = result.to_dict()
    summary.pop("per_episode")
    summary.update(extra)
    return summary


def run_with_bar(jobs: Sequence[tuple[Mapping[str, str], Callable[[OnEpisode], T]]], *, episodes: int, desc: str,
                 quiet: bool) -> list[T]:
    """Run each ``(postfix, job)`` in order under one progress bar of ``len(jobs) * episodes`` episodes:
    ``job(on_episode)`` advances the bar once per episode, ``postfix`` labels the bar while it runs.
    ``quiet`` hides the bar; otherwise tqdm shows it only on a terminal."""
    from tqdm.auto import tqdm

    bar = tqdm(total=len(jobs) * episodes, unit="ep", desc=desc, disable=True if quiet else None)
    out = []
    try:
        for postfix, job in jobs:
            bar.set_postfix(**postfix)
            out.append(job(lambda i, ep: bar.update()))
    finally:
        bar.close()
    return out


def fmt(value: float | None, spec: str, scale: float = 1.0, suffix: str = "") -> str:
    """``scale * value`` formatted by ``spec`` plus ``suffix``; ``–`` for None or a non-finite value."""
    return f"{scale * value:{spec}}{suffix}" if value is not None and math.isfinite(value) else "–"


def ratio(a: float, b: float) -> float:
    """``a / b``; NaN unless both are finite and ``b > 0``."""
    return a / b if math.isfinite(a) and math.isfinite(b) and b > 0 else float("nan")


def command_line(script: str, argv: Sequence[str] | None) -> str:
    """``python <script> <arguments>``, the arguments shell-quoted (``sys.argv[1:]`` when ``argv`` is None)."""
    return f"python {script} {shlex.join(sys.argv[1:] if argv is None else argv)}".strip()


def write_text_atomic(path: str | Path, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary sibling and a rename (never a half-written file)."""
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = temporary_sibling(target, suffix=target.suffix)
    try:
        tmp.write_text(text)
        os.replace(tmp, target)
    finally:
        tmp.unlink(missing_ok=True)


def benchmark_main(*, prog: str, script: str, parser: argparse.ArgumentParser, argv: Sequence[str] | None,
                   run: Callable[[argparse.Namespace], T],
                   table: Callable[[T, argparse.Namespace, str], str],
                   payload: Callable[[T, argparse.Namespace, str, float], Mapping[str, Any]]) -> int:
    """A benchmark's ``main``: parse ``argv``, check the outputs, ``run(args)``, print
    ``table(result, args, command)``, then write ``--json`` (``payload(result, args, command, wall_time)``)
    and ``--markdown`` (the table). ``prog`` starts the error messages; ``script`` the command line."""
    args = parser.parse_args(argv)
    command = command_line(script, argv)
    t0 = time.perf_counter()
    try:
        for path, name in ((args.json, "--json"), (args.markdown, "--markdown")):
            if path is not None:
                check_writable(path, name)
        result = run(args)
    except KeyboardInterrupt:  # EvaluationInterrupted too: its partial rows are not written
        print(f"{prog}: interrupted; nothing written", file=sys.stderr)
        return EXIT_INTERRUPTED
    except (ATSuiteError, OSError) as e:
        print(f"{prog}: {e}", file=sys.stderr)
        return EXIT_INVALID
    text = table(result, args, command)
    print(text, end="")
    if args.json:
        write_json_atomic(args.json, payload(result, args, command, time.perf_counter() - t0))
        print(f"wrote {args.json}")
    if args.markdown:
        write_text_atomic(args.markdown, text)
        print(f"wrote {args.markdown}")
    return 0
