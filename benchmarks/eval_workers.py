"""Evaluation throughput: the same seeded servo evaluation of WaypointReach with 1 and with N worker processes.

Runs ``at_suite.agents.evaluation.evaluate`` as ``at-suite evaluate --model servo --env WaypointReach``
does (an :class:`~at_suite.agents.parallel.EvaluationSpec`), with each ``--workers`` value in turn
(default 1, then 2), each from a freshly built env, and prints the wall time of each (the env's build and
the workers' start-up included), its speed-up over the first, and whether its per-episode results (all but
the wall times) are those of the first. ``--json FILE`` writes the table.

A loaded machine skews the wall-time ratio (the scheduler gives two processes a bigger share of the cores
than one), so it also prints the ratio an idle machine would give at most as CPU times predict it: the
first run's CPU time ``T`` (one process) and the CPU time ``S`` a worker needs to start (a fresh
interpreter that imports at_suite and builds the env and policy), ``2 T / (T + S)`` for 2 workers.

    nice -n 10 python benchmarks/eval_workers.py [--episodes 100] [--seed 0] [--workers 1 2] [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

_STARTUP = """
import resource
from at_suite.agents.parallel import EvaluationSpec
spec = EvaluationSpec(env={env!r}, policy={policy!r})
spec.episode_policies(spec.make_env(), seed=0)
r = resource.getrusage(resource.RUSAGE_SELF)
print(r.ru_utime + r.ru_stime)
"""


def startup_cpu_s(env: str = "WaypointReach", policy: str = "servo") -> float:
    """CPU seconds a fresh interpreter needs to import at_suite and build the env and policy (a worker's start)."""
    out = subprocess.run([sys.executable, "-c", _STARTUP.format(env=env, policy=policy)], check=True,
                         capture_output=True, text=True).stdout
    return float(out.strip().splitlines()[-1])


def _episodes(result) -> list[str]:
    return [json.dumps({k: v for k, v in e.items() if k != "wall_time"}, sort_keys=True)
            for e in result.to_dict()["per_episode"]]


def measure(episodes: int, seed: int, workers: int, env: str = "WaypointReach", policy: str = "servo"):
    """``(wall time s, result)`` of one evaluation with ``workers`` processes (env built inside the timing)."""
    from at_suite.agents.evaluation import evaluate
    from at_suite.agents.parallel import EvaluationSpec

    spec = EvaluationSpec(env=env, policy=policy)
    c0 = time.process_time()
    t0 = time.perf_counter()
    gym_env = spec.make_env()
    try:
        policy_for, name = spec.episode_policies(gym_env, seed=seed)
        result = evaluate(gym_env, policy_for, episodes=episodes, seed=seed, policy_name=name, progress=False,
                          workers=workers, spec=spec)
    finally:
        gym_env.close()
    return time.perf_counter() - t0, time.process_time() - c0, result


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--json", metavar="FILE")
    args = parser.parse_args(argv)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"WaypointReach servo, {args.episodes} episodes from seed {args.seed}; {os.cpu_count()} cores, "
          f"load average {load:.2f} at the start", flush=True)
    rows, first, cpu_one = [], None, None
    for w in args.workers:
        wall, cpu, result = measure(args.episodes, args.seed, w)
        if w == 1:
            cpu_one = cpu
        eps = _episodes(result)
        if first is None:
            first = (wall, eps)
        row = {"workers": w, "processes": result.workers, "wall_s": round(wall, 2),
               "speedup": round(first[0] / wall, 3), "same_episodes": eps == first[1],
               "success_rate": result.success_rate}
        rows.append(row)
        print(f"workers {w} ({result.workers} processes): {wall:7.1f} s  x{row['speedup']:.2f}  "
              f"same episodes as workers {args.workers[0]}: {row['same_episodes']}  "
              f"success {result.success_rate:.0%}", flush=True)
    startup = startup_cpu_s()
    model = {"cpu_s_one_process": cpu_one, "worker_startup_cpu_s": round(startup, 2)}
    if cpu_one is not None:
        model["idle_speedup_2_workers"] = round(2 * cpu_one / (cpu_one + startup), 3)
        print(f"CPU times: one process {cpu_one:.1f} s, a worker's start {startup:.1f} s: on an idle machine "
              f"2 workers give at most x{model['idle_speedup_2_workers']:.2f}")
    load_end = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"load average {load_end:.2f} at the end")
    if args.json:
        from at_suite.outputs import write_json_atomic

        write_json_atomic(args.json, {"episodes": args.episodes, "seed": args.seed, "cores": os.cpu_count(),
                                      "load_average_start": load, "load_average_end": load_end, "rows": rows,
                                      "cpu_model": model})
        print(f"wrote {args.json}")
    return 0 if all(r["same_episodes"] for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
