"""Environment throughput (env steps/s): stock robosuite ``Door``, at_suite's waypoint envs on robosuite's
control and on the fast path, and each model's limit: raw ``mj_step`` with a constant control.

All environments are built in one process with the same settings (Panda, default OSC_POSE controller,
control_freq 20, hard_reset False, no renderer, no camera observations) and stepped with the same seeded
random actions. A limit row steps a copy of its env's MuJoCo state one step after reset (a zero action:
the controller holding the arm at its start), with ``mj_step`` alone for as many physics substeps per env
step, the control held at that step's value (no controller, no observation, no reward: what the physics
alone costs, the arm clear of contacts). Repetitions are interleaved (each
repetition times every configuration once, in a rotating order) so that machine-load drift hits all of
them alike; the table reports the median over repetitions, each configuration's ratio to stock ``Door`` (the
ratio of the medians, and ``paired``: the median over repetitions of the ratio within a repetition) and
each env row's share of its model's limit (the median over repetitions of the two rates' ratio within a
repetition: on a loaded machine the Python-heavy stock ``Door`` slows more than raw ``mj_step``, so the ratio to
``Door`` rises with load while the share of the limit falls; the share is what is left to gain).

    python benchmarks/env_throughput.py [--envs BallValve WaypointDoor WaypointReach] [--steps 300]
        [--repeats 5] [--warmup 20] [--clock wall|cpu] [--json results.json]

``--clock cpu`` times with this thread's CPU time instead of elapsed time: on a machine shared with other
jobs the rates are then those of the CPU time the benchmark got, steadier than elapsed time.
"""

from __future__ import annotations

import argparse
import copy
import platform
import statistics
import sys
import time
from pathlib import Path

import numpy as np

COMMON = dict(has_renderer=False, has_offscreen_renderer=False, use_camera_obs=False, control_freq=20,
              hard_reset=False)
DEFAULT_ENVS = ("BallValve", "WaypointDoor", "WaypointReach")
CLOCKS = {"wall": time.perf_counter, "cpu": time.thread_time}


class EnvRunner:
    """Times ``env.step`` over a sequence of actions (resets on episode end are not timed)."""

    def __init__(self, env, clock=time.perf_counter) -> None:
        self.env = env
        self.clock = clock

    def __call__(self, actions: np.ndarray) -> float:
        env, total, i, n, clock = self.env, 0.0, 0, len(actions), self.clock
        while i < n:
            t0 = clock()
            while i < n:
                _, _, done, _ = env.step(actions[i])
                i += 1
                if done:
                    break
            total += clock() - t0
            if i < n and done:
                env.reset()
        return total


class LimitRunner:
    """Times raw ``mj_step`` on a copy of an env's MuJoCo state (taken when this is built), the control
    held constant: as many physics substeps per action as the env's step takes, from that state every call."""

    def __init__(self, env, clock=time.perf_counter) -> None:
        import mujoco

        self.clock = clock
        self._mj_step = mujoco.mj_step
        self.model = env.sim.model._model
        self.start = copy.copy(env.sim.data._data)  # state and ctrl now
        self.substeps = int(env.control_timestep / env.model_timestep)

    def __call__(self, actions: np.ndarray) -> float:
        m, d, step, n = self.model, copy.copy(self.start), self._mj_step, len(actions) * self.substeps
        t0 = self.clock()
        for _ in range(n):
            step(m, d)
        return self.clock() - t0


def build_envs(names: list[str], horizon: int, seed: int) -> list[tuple[str, object]]:
    """(label, robosuite env): stock Door, then each named waypoint env with fast_control False and True."""
    import robosuite as suite

    from at_suite.envs import ENVS, WaypointEnv

    for name in names:
        cls = ENVS.get(name)
        if cls is None or not issubclass(cls, WaypointEnv):
            waypoint = sorted(n for n, c in ENVS.items() if issubclass(c, WaypointEnv))
            raise SystemExit(f"--envs: {name!r} is not a waypoint env (one of {', '.join(waypoint)})")
    envs = [("Door (stock robosuite)", suite.make("Door", robots="Panda", horizon=horizon, seed=seed, **COMMON))]
    for name in names:
        cls = ENVS[name]
        for fast in (False, True):
            label = f"{name} {'fast path' if fast else 'robosuite control'}"
            envs.append((label, cls(robots="Panda", fast_control=fast, horizon=horizon, seed=seed, **COMMON)))
    return envs


def main(argv: list[str] | None = None) -> dict:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--envs", nargs="+", default=list(DEFAULT_ENVS), help="waypoint envs to time (with stock Door)")
    p.add_argument("--steps", type=int, default=300, help="env steps per configuration per repetition")
    p.add_argument("--repeats", type=int, default=5, help="interleaved repetitions (median reported)")
    p.add_argument("--warmup", type=int, default=20, help="untimed steps per configuration first")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--clock", choices=CLOCKS, default="wall",
                   help="wall: elapsed time; cpu: this thread's CPU time (steadier on a shared machine)")
    p.add_argument("--json", type=Path, default=None, help="write the results to this JSON file")
    args = p.parse_args(argv)
    clock = CLOCKS[args.clock]
    if args.steps < 1 or args.repeats < 1 or args.warmup < 0:
        p.error("--steps and --repeats must be >= 1, --warmup >= 0")

    # long enough that no episode ends while timing (an end is handled anyway, untimed)
    horizon = args.warmup + args.steps * args.repeats + 10
    t_build = time.perf_counter()
    built = build_envs(args.envs, horizon, args.seed)
    t_build = time.perf_counter() - t_build
    envs = [env for _, env in built]
    for env in envs:
        env.reset()
    dims = {env.action_dim for env in envs}
    if len(dims) != 1:
        raise SystemExit(f"configurations have different action sizes: {dims}")
    low, high = envs[0].action_spec
    rng = np.random.default_rng(args.seed)
    warm = rng.uniform(low, high, size=(args.warmup, len(low)))
    actions = rng.uniform(low, high, size=(args.repeats, args.steps, len(low)))

    for env in envs:  # one step holding the arm where it is: the limit rows' state and control
        env.step(np.zeros(len(low)))
    limits = [LimitRunner(envs[0], clock)] + [LimitRunner(built[2 + 2 * i][1], clock) for i in range(len(args.envs))]
    for env in envs:  # warm-up: numba kernels, caches
        EnvRunner(env)(warm)
    # rows: Door, its limit, then per waypoint env: robosuite control, fast path, limit
    rows: list[tuple[str, object]] = [(built[0][0], EnvRunner(envs[0], clock)), ("Door mj_step limit", limits[0])]
    limit_of = [1, None]  # each env row's limit row
    for i, name in enumerate(args.envs):
        (label_s, env_s), (label_f, env_f) = built[1 + 2 * i], built[2 + 2 * i]
        rows += [(label_s, EnvRunner(env_s, clock)), (label_f, EnvRunner(env_f, clock)),
                 (f"{name} mj_step limit", limits[1 + i])]
        limit_of += [len(rows) - 1, len(rows) - 1, None]
    for _, run in rows:
        if isinstance(run, LimitRunner):
            run(warm)
    labels = [label for label, _ in rows]

    rates: list[list[float]] = [[] for _ in rows]
    k = len(rows)
    for r in range(args.repeats):
        order = [(r + j) % k for j in range(k)]  # rotate who goes first
        for j in order:
            rates[j].append(args.steps / rows[j][1](actions[r]))

    med = [statistics.median(x) for x in rates]
    ref = med[0]
    share = [None if j is None else statistics.median(a / b for a, b in zip(x, rates[j]))
             for x, j in zip(rates, limit_of)]
    paired = [statistics.median(a / b for a, b in zip(x, rates[0])) for x in rates]
    results = {
        "steps": args.steps, "repeats": args.repeats, "warmup": args.warmup, "seed": args.seed, "clock": args.clock,
        "settings": {"robot": "Panda", "controller": "default (OSC_POSE arm)", **COMMON},
        "build_seconds": t_build,
        "python": sys.version.split()[0], "machine": platform.machine(), "processor": platform.processor(),
        "results": [
            {"env": label, "kind": "limit" if isinstance(run, LimitRunner) else "env",
             "steps_per_s_median": m, "steps_per_s_min": min(x), "steps_per_s_max": max(x),
             "ratio_to_stock_door": m / ref, "ratio_to_stock_door_paired": pr, "share_of_limit": f,
             "steps_per_s_all": x}
            for (label, run), m, x, f, pr in zip(rows, med, rates, share, paired)
        ],
    }
    try:
        import mujoco
        import robosuite

        results["versions"] = {"robosuite": robosuite.__version__, "mujoco": mujoco.__version__}
    except Exception:  # pragma: no cover - informational only
        pass

    w = max(len(label) for label in labels)
    print(f"env steps/s ({args.clock} clock): {args.steps} steps x {args.repeats} interleaved repetitions "
          f"(median, min-max), Panda, control_freq 20, no renderer; limit: raw mj_step, constant control")
    print(f"{'configuration':{w}s}  {'steps/s':>9s}  {'min':>8s}  {'max':>8s}  {'vs Door':>7s}  {'paired':>7s}  "
          f"{'of limit':>8s}")
    for row in results["results"]:
        f = row["share_of_limit"]
        print(f"{row['env']:{w}s}  {row['steps_per_s_median']:9.1f}  {row['steps_per_s_min']:8.1f}  "
              f"{row['steps_per_s_max']:8.1f}  {row['ratio_to_stock_door']:6.2f}x  "
              f"{row['ratio_to_stock_door_paired']:6.2f}x  {'' if f is None else f'{f:8.0%}'}")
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
