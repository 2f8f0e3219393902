"""A sweep's cells one after another vs the same cells on a local Ray, and Ray's per-task overhead.

Runs the evaluation cells of a sweep spec (default ``sweeps/templates.yaml``; ``--episodes`` and
``--cells`` shrink it) twice in one run: one after another in this process (each cell as one
:func:`at_suite.sweeps.cells.run_chunk`, the code a Ray task runs) and as a local Ray sweep
(:func:`at_suite.sweeps.cells.run_cells` on ``ray.init(num_cpus=--cpus)``, Ray's start-up timed apart),
and prints both wall times and their ratio (and the share of a core the sequential run got: on a
shared machine it is below 100%, and a parallel run finds no idle core to win time on). Ray's overhead per task is the wall time of ``--empty``
empty tasks on the warm Ray divided by their number, set beside the mean time of a cell (a sweep on N
machines scales by N while that overhead stays a small part of a cell). The load average is printed
with the numbers: on a loaded machine both sides slow down.

    python benchmarks/sweep_speed.py [--spec sweeps/templates.yaml] [--episodes 4] [--cells 4] [--chunk 2]
        [--cpus N] [--empty 200] [--json FILE]
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _cells(args):
    from at_suite.sweeps.spec import SeedRange, load_sweep

    sweep = load_sweep(args.spec).evaluate
    cells = list(sweep.cells[: args.cells] if args.cells else sweep.cells)
    if args.episodes:
        cells = [dataclasses.replace(c, seeds=SeedRange(c.seeds.start, args.episodes)) for c in cells]
    return dataclasses.replace(sweep, cells=tuple(cells), chunk=args.chunk or sweep.chunk)


def sequential(sweep) -> tuple[float, list[float], float]:
    """Wall time of the cells one after another here, each cell's, and the CPU time this process got."""
    from at_suite.sweeps.cells import run_chunk

    per_cell = []
    cpu = time.process_time()
    started = time.perf_counter()
    for cell in sweep.cells:
        t0 = time.perf_counter()
        part = run_chunk(cell, cell.seeds)
        if part["status"] != "ok":
            raise SystemExit(f"{cell.label}: {part['error']}")
        per_cell.append(time.perf_counter() - t0)
    return time.perf_counter() - started, per_cell, time.process_time() - cpu


def empty_task_overhead(ray, n: int) -> float:
    """Seconds per empty task on the warm Ray (submitted together, as a sweep submits its cells)."""
    @ray.remote(num_cpus=1)
    def empty():
        return None

    ray.get([empty.remote() for _ in range(8)])  # warm the workers
    t0 = time.perf_counter()
    ray.get([empty.remote() for _ in range(n)])
    return (time.perf_counter() - t0) / n


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--spec", default=str(ROOT / "sweeps" / "templates.yaml"))
    parser.add_argument("--episodes", type=int, default=4, help="episodes per cell (0: the spec's)")
    parser.add_argument("--cells", type=int, default=0, help="only the first N cells (0: all)")
    parser.add_argument("--chunk", type=int, default=0, help="episodes per Ray task (0: the spec's)")
    parser.add_argument("--cpus", type=int, default=os.cpu_count(), help="CPUs of the local Ray")
    parser.add_argument("--empty", type=int, default=200, help="empty tasks timed for the overhead")
    parser.add_argument("--json", help="write the numbers here")
    args = parser.parse_args(argv)

    import ray

    from at_suite.sweeps.cells import run_cells

    sweep = _cells(args)
    episodes = sum(c.seeds.episodes for c in sweep.cells)
    print(f"{len(sweep.cells)} cells, {episodes} episodes, chunk {sweep.chunk}; load average "
          f"{os.getloadavg()[0]:.1f} on {os.cpu_count()} cores", flush=True)
    seq, per_cell, seq_cpu = sequential(sweep)
    print(f"one after another: {seq:.1f} s (this process got {seq_cpu / seq:.0%} of a core)", flush=True)
    t0 = time.perf_counter()
    ray.init(address="local", num_cpus=args.cpus, include_dashboard=False, log_to_driver=False)
    init = time.perf_counter() - t0
    try:
        with tempfile.TemporaryDirectory() as out:
            run = run_cells(sweep, out, progress=False)
        failed = [o for o in run.ran if o.status != "ok"]
        if failed:
            raise SystemExit(f"{failed[0].cell.label}: {failed[0].error}")
        overhead = empty_task_overhead(ray, args.empty)
    finally:
        ray.shutdown()
    cell_mean = sum(per_cell) / len(per_cell)
    task_mean = cell_mean * len(sweep.cells) / run.tasks
    numbers = {"cells": len(sweep.cells), "episodes": episodes, "tasks": run.tasks, "cpus": args.cpus,
               "load_average": os.getloadavg()[0], "sequential_s": seq, "sequential_cpu_s": seq_cpu, "ray_sweep_s": run.wall_time,
               "ray_init_s": init, "speedup": seq / run.wall_time, "cell_mean_s": cell_mean,
               "task_overhead_s": overhead, "overhead_fraction_of_task": overhead / task_mean}
    print(f"local Ray ({args.cpus} CPUs, {run.tasks} tasks): {run.wall_time:.1f} s (+ {init:.1f} s ray.init)")
    print(f"speed-up: {numbers['speedup']:.2f}x")
    print(f"Ray per-task overhead: {1000 * overhead:.1f} ms = {100 * numbers['overhead_fraction_of_task']:.2f}% "
          f"of a task ({task_mean:.1f} s; a cell {cell_mean:.1f} s one after another)")
    print(f"load average at the end: {numbers['load_average']:.1f}")
    if args.json:
        from at_suite.outputs import write_json_atomic

        write_json_atomic(args.json, numbers)
    return 0


if __name__ == "__main__":
    sys.exit(main())
