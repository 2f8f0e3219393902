"""Training runs side by side: each run's periodic evaluations at the same steps, and any TensorBoard
scalar it logged, read from the run directories (nothing is evaluated or trained).

Prints one Markdown row per evaluation step with each run's success rate (and, with ``--column``, another
field of its ``evaluations.json`` records), then, for each ``--tag``, the scalar's last logged value at or
before each step the run was evaluated at, and its minimum, median and maximum over every value the run
logged. ``--plot FILE`` writes the success rates as curves (PNG).

    python benchmarks/compare_runs.py runs/waypoint_rl_v3 runs/waypoint_rl_v6 [--tag train/ent_coef] [--plot F.png]
"""

from __future__ import annotations

import argparse
import bisect
import json
import math
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path

from at_suite.errors import ATSuiteError

EXIT_INVALID = 2


class RunReadError(ATSuiteError):
    """A run directory without the records this reads (names the file)."""


def read_evaluations(run: Path) -> dict[int, dict]:
    """``step -> record`` of ``run/evaluations.json`` (a resumed run's later record of a step wins)."""
    path = run / "evaluations.json"
    try:
        records = json.loads(path.read_text())
    except FileNotFoundError:
        raise RunReadError(f"{path}: no such file (is {run} a run directory written by at-suite train?)") from None
    except (OSError, json.JSONDecodeError) as e:
        raise RunReadError(f"{path}: cannot read ({e})") from None
    if not isinstance(records, list) or not all(isinstance(r, dict) and isinstance(r.get("step"), int)
                                                for r in records):
        raise RunReadError(f"{path}: expected a list of evaluation records, each with an integer 'step'")
    return {r["step"]: r for r in records}


def read_scalars(run: Path, tag: str) -> list[tuple[int, float]]:
    """``(step, value)`` of TensorBoard scalar ``tag`` over every event file under ``run/tb``, sorted by
    step (a step logged again, by a resumed run, keeps its last value); empty when never logged."""
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    values: dict[int, float] = {}
    for events in sorted((run / "tb").glob("**/events.out.tfevents.*"), key=lambda p: p.stat().st_mtime):
        acc = EventAccumulator(str(events), size_guidance={"scalars": 0})
        acc.Reload()
        if tag in acc.Tags().get("scalars", []):
            values.update((e.step, float(e.value)) for e in acc.Scalars(tag))
    return sorted(values.items())


def value_at(series: Sequence[tuple[int, float]], step: int) -> float | None:
    """The last value logged at or before ``step`` (None before the first)."""
    i = bisect.bisect_right([s for s, _ in series], step)
    return series[i - 1][1] if i else None


def _cell(value, column: str) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-"
    if column.endswith("_rate"):
        return f"{100 * value:.0f}%"
    return f"{value:.4g}" if isinstance(value, float) else str(value)


def table(runs: Mapping[str, Mapping[int, dict]], columns: Sequence[str],
          scalars: Mapping[str, Mapping[str, Sequence[tuple[int, float]]]]) -> str:
    """The Markdown table: a row per evaluation step of any run; per run, each column of its record at
    that step, then each tag's value at that step (``-`` where a run has no evaluation at that step)."""
    steps = sorted({s for records in runs.values() for s in records})
    head = [f"{name} {col}" for name in runs for col in columns]
    head += [f"{name} {tag}" for tag in scalars for name in runs]
    lines = ["| step | " + " | ".join(head) + " |", "|---" * (len(head) + 1) + "|"]
    for step in steps:
        cells = [_cell(runs[name].get(step, {}).get(col), col) for name in runs for col in columns]
        cells += [_cell(value_at(scalars[tag][name], step) if step in runs[name] else None, tag)
                  for tag in scalars for name in runs]
        lines.append(f"| {step} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def scalar_summary(scalars: Mapping[str, Mapping[str, Sequence[tuple[int, float]]]]) -> list[str]:
    """Per tag and run: ``min / median / max`` over every logged value, and how many there were."""
    import numpy as np

    lines = []
    for tag, per_run in scalars.items():
        for name, series in per_run.items():
            if series:
                v = np.array([x for _, x in series])
                lines.append(f"{tag} {name}: min {v.min():.4g}, median {np.median(v):.4g}, max {v.max():.4g} "
                             f"over {len(v)} values (steps {series[0][0]}-{series[-1][0]})")
    return lines


def plot(runs: Mapping[str, Mapping[int, dict]], path: Path) -> None:
    """Each run's evaluation success rate against training steps, one PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    for name, records in runs.items():
        steps = sorted(records)
        ax.plot(steps, [100 * records[s].get("success_rate", math.nan) for s in steps], marker="o", label=name)
    ax.set_xlabel("training steps")
    ax.set_ylabel("evaluation success (%)")
    ax.set_ylim(-2, 102)
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="compare_runs.py", description=__doc__.split("\n\n")[0])
    parser.add_argument("runs", nargs="+", type=Path, help="run directories written by at-suite train")
    parser.add_argument("--column", action="append", default=[],
                        help="another evaluations.json field to print per run (repeatable), e.g. "
                             "waypoints_reached_mean, final_position_error_median")
    parser.add_argument("--tag", action="append", default=[], help="a TensorBoard scalar to print (repeatable)")
    parser.add_argument("--plot", type=Path, help="write the success curves to this PNG")
    args = parser.parse_args(argv)
    names = [r.name for r in args.runs]
    if len(set(names)) != len(names):
        names = [str(r) for r in args.runs]
    try:
        runs = {name: read_evaluations(r) for name, r in zip(names, args.runs)}
        scalars = {tag: {name: read_scalars(r, tag) for name, r in zip(names, args.runs)} for tag in args.tag}
    except ATSuiteError as e:
        print(f"compare_runs.py: {e}", file=sys.stderr)
        return EXIT_INVALID
    for tag, per_run in scalars.items():
        if not any(per_run.values()):
            print(f"compare_runs.py: --tag {tag}: no run logged it", file=sys.stderr)
            return EXIT_INVALID
    print(table(runs, ["success_rate", *args.column], scalars))
    for line in scalar_summary(scalars):
        print(line)
    if args.plot is not None:
        plot(runs, args.plot)
        print(f"wrote {args.plot}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
