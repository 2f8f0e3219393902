"""Environment throughput (env steps/s): stock robosuite ``Door`` vs every at_suite env, robosuite control vs fast path.

All environments are built in one process with the same settings (Panda, default OSC_POSE controller,
control_freq 20, hard_reset False, no renderer, no camera observations) and stepped with the same seeded
random actions. Repetitions are interleaved (each repetition times every configuration once, in a rotating
order) so that machine-load drift hits all of them alike; the table reports the median over repetitions
and each configuration's ratio to stock ``Door``.

    python benchmarks/env_throughput.py [--steps 300] [--repeats 5] [--warmup 20] [--json results.json]
"""

from __future__ import annotations

import argparse
import platform
import statistics
import sys
import time
from pathlib import Path

import numpy as np

COMMON = dict(has_renderer=False, has_offscreen_renderer=False, use_camera_obs=False, control_freq=20,
              hard_reset=False)


def build_configs(horizon: int, seed: int) -> list[tuple[str, object]]:
    """(label, robosuite env) for stock Door and each waypoint env with fast_control False and True (an env
    step there is one control step, as in Door; a Push step runs a whole primitive)."""
    import robosuite as suite

    from at_suite.envs import ENVS, WaypointEnv

    configs = [("Door (stock robosuite)", suite.make("Door", robots="Panda", horizon=horizon, seed=seed, **COMMON))]
    for name, cls in ENVS.items():
        if not issubclass(cls, WaypointEnv):
            continue
        for fast in (False, True):
            label = f"{name} fast_control={fast}"
            configs.append((label, cls(robots="Panda", fast_control=fast, horizon=horizon, seed=seed, **COMMON)))
    return configs


def time_steps(env, actions: np.ndarray) -> float:
    """Seconds to run ``actions`` (resets on episode end are excluded from the time)."""
    total = 0.0
    i = 0
    n = len(actions)
    while i < n:
        t0 = time.perf_counter()
        while i < n:
            _, _, done, _ = env.step(actions[i])
            i += 1
            if done:
                break
        total += time.perf_counter() - t0
        if i < n and done:
            env.reset()
    return total


def main(argv: list[str] | None = None) -> dict:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--steps", type=int, default=300, help="env steps per configuration per repetition")
    p.add_argument("--repeats", type=int, default=5, help="interleaved repetitions (median reported)")
    p.add_argument("--warmup", type=int, default=20, help="untimed steps per configuration first")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--json", type=Path, default=None, help="write the results to this JSON file")
    args = p.parse_args(argv)
    if args.steps < 1 or args.repeats < 1 or args.warmup < 0:
        p.error("--steps and --repeats must be >= 1, --warmup >= 0")

    # long enough that no episode ends while timing (an end is handled anyway, untimed)
    horizon = args.warmup + args.steps * args.repeats + 10
    t_build = time.perf_counter()
    configs = build_configs(horizon, args.seed)
    t_build = time.perf_counter() - t_build
    envs = [env for _, env in configs]
    labels = [label for label, _ in configs]
    for env in envs:
        env.reset()
    dims = {env.action_dim for env in envs}
    if len(dims) != 1:
        raise SystemExit(f"configurations have different action sizes: {dims}")
    low, high = envs[0].action_spec
    rng = np.random.default_rng(args.seed)
    warm = rng.uniform(low, high, size=(args.warmup, len(low)))
    actions = rng.uniform(low, high, size=(args.repeats, args.steps, len(low)))

    for env in envs:  # warm-up: numba kernels, caches
        time_steps(env, warm)

    rates: list[list[float]] = [[] for _ in envs]
    k = len(envs)
    for r in range(args.repeats):
        order = [(r + j) % k for j in range(k)]  # rotate who goes first
        for j in order:
            rates[j].append(args.steps / time_steps(envs[j], actions[r]))

    med = [statistics.median(x) for x in rates]
    ref = med[0]
    results = {
        "steps": args.steps, "repeats": args.repeats, "warmup": args.warmup, "seed": args.seed,
        "settings": {"robot": "Panda", "controller": "default (OSC_POSE arm)", **COMMON},
        "build_seconds": t_build,
        "python": sys.version.split()[0], "machine": platform.machine(), "processor": platform.processor(),
        "results": [
            {"env": label, "steps_per_s_median": m, "steps_per_s_min": min(x), "steps_per_s_max": max(x),
             "ratio_to_stock_door": m / ref, "steps_per_s_all": x}
            for label, m, x in zip(labels, med, rates)
        ],
    }
    try:
        import mujoco
        import robosuite

        results["versions"] = {"robosuite": robosuite.__version__, "mujoco": mujoco.__version__}
    except Exception:  # pragma: no cover - informational only
        pass

    w = max(len(label) for label in labels)
    print(f"env steps/s: {args.steps} steps x {args.repeats} interleaved repetitions (median, min-max), "
          f"Panda, control_freq 20, no renderer")
    print(f"{'environment':{w}s}  {'steps/s':>9s}  {'min':>8s}  {'max':>8s}  {'vs Door':>7s}")
    for row in results["results"]:
        print(f"{row['env']:{w}s}  {row['steps_per_s_median']:9.1f}  {row['steps_per_s_min']:8.1f}  "
              f"{row['steps_per_s_max']:8.1f}  {row['ratio_to_stock_door']:6.2f}x")
    if args.json is not None:
        from at_suite.outputs import write_json_atomic

        args.json.parent.mkdir(parents=True, exist_ok=True)
        write_json_atomic(args.json, results)
        print(f"wrote {args.json}")
    for env in envs:
        env.close()
    return results


if __name__ == "__main__":
    main()
