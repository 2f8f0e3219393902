"""Navigation throughput: env steps/s and the cost of each part of a step, the lidar's included.

Configurations, each stepped with the same seeded random actions in [-1, 1]^2 (default arena: 10 m x 10 m,
8 obstacles, 20 rays, control at 10 Hz):

- ``env.step``: the env's step (one ``mj_step`` call of all the control step's physics steps, one
  ``mj_forward``, the scan: one ``mj_ray`` per ray), resets excluded from the time;
- ``env.step + resets``: the same with the resets an episode end needs timed too (what a training sees;
  random actions collide often, so episodes are short);
- ``gymnasium step``: through the gymnasium adapter (``at_suite/Navigation-v0``), resets excluded;
- ``robosuite step loop``: robosuite's ``MujocoEnv.step`` on the same env (a Python loop over the physics
  steps, the command set before each), the path the env's own ``step`` replaces;
- ``physics_timestep=0.005``: the env's step with twice the physics steps.

Repetitions are interleaved (each times every configuration once, in a rotating order) so that load drift
hits all alike; the table gives the median steps/s and the median over repetitions of each configuration's
rate over ``env.step``'s in the same repetition (``vs env.step``). Then the parts of one step, each timed
alone on the env's model in its current state: ``mj_step`` (all physics steps of a control step),
``mj_forward``, the lidar (the env's scan, ``env._scan``: 20 ``mj_ray`` calls with its Python around them;
the 20 ``mj_ray`` calls alone in a loop) and the reset. For comparison, one ``mj_multiRay`` call of the
same 20 rays: the env does not use it, as in the MuJoCo releases robosuite 1.5 runs on (< 3.4) it misses
boxes its rays cross (see the module docstring of ``at_suite/envs/navigation/env.py``).

    python benchmarks/navigation_throughput.py [--steps 2000] [--repeats 5] [--json results.json]
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import time
from pathlib import Path

import numpy as np


def time_env_steps(step, reset, actions: np.ndarray, time_resets: bool) -> float:
    """Seconds to run ``actions`` through ``step`` (returning done), resetting on an episode's end."""
    total = 0.0
    t0 = time.perf_counter()
    for a in actions:
        if step(a):
            if not time_resets:
                total += time.perf_counter() - t0
            reset()
            if not time_resets:
                t0 = time.perf_counter()
    return total + time.perf_counter() - t0


def per_call(fn, n: int, repeats: int = 5) -> float:
    """Median over ``repeats`` of the mean seconds of one ``fn()`` over ``n`` calls."""
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        out.append((time.perf_counter() - t0) / n)
    return statistics.median(out)


def main(argv: list[str] | None = None) -> dict:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--steps", type=int, default=2000, help="env steps per configuration per repetition")
    p.add_argument("--repeats", type=int, default=5, help="interleaved repetitions (median reported)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--json", type=Path, default=None, help="write the results to this JSON file")
    args = p.parse_args(argv)
    if args.steps < 1 or args.repeats < 1:
        p.error("--steps and --repeats must be >= 1")

    import gymnasium
    import mujoco
    import robosuite
    from robosuite.environments.base import MujocoEnv

    from at_suite.envs import Navigation, gym_id

    env = Navigation(seed=args.seed)
    fine = Navigation(seed=args.seed, physics_timestep=0.005)
    robo = Navigation(seed=args.seed)
    gym_env = gymnasium.make(gym_id("Navigation")).unwrapped
    gym_env.reset(seed=args.seed)
    for e in (env, fine, robo):
        e.reset(seed=args.seed)

    def robosuite_step(a):
        robo.check_action(a)
        return MujocoEnv.step(robo, a)[2]

    configs = [
        ("env.step", lambda a: env.step(a)[2], env.reset, False),
        ("env.step + resets", lambda a: env.step(a)[2], env.reset, True),
        ("gymnasium step", lambda a: any(gym_env.step(a)[2:4]), gym_env.reset, False),
        ("robosuite step loop", robosuite_step, robo.reset, False),
        ("physics_timestep=0.005", lambda a: fine.step(a)[2], fine.reset, False),
    ]
    rng = np.random.default_rng(args.seed)
    actions = rng.uniform(-1.0, 1.0, size=(args.repeats, args.steps, 2)).astype(np.float32)
    for _, step, reset, timed in configs:  # warm-up
        time_env_steps(step, reset, actions[0][:100], timed)
    rates: list[list[float]] = [[] for _ in configs]
    for r in range(args.repeats):
        for j in [(r + k) % len(configs) for k in range(len(configs))]:
            _, step, reset, timed = configs[j]
            rates[j].append(args.steps / time_env_steps(step, reset, actions[r], timed))

    # the parts of one step, on the env's model as it stands (mid-episode)
    env.reset(seed=args.seed)
    m, d = env.mj_model, env.mj_data
    n_sub = env._substeps
    d.ctrl[:] = 0.0
    pnt = d.site_xpos[env._lidar_id].copy()
    vec = (env._ray_local @ d.site_xmat[env._lidar_id].reshape(3, 3).T).reshape(-1)
    geomid, dist = np.zeros(env.N_RAYS, dtype=np.int32), np.zeros(env.N_RAYS)
    directions = vec.reshape(env.N_RAYS, 3).copy()
    ray_geom = np.zeros(1, dtype=np.int32)

    def mj_ray_x20() -> None:
        for direction in directions:
            mujoco.mj_ray(m, d, pnt, direction, env._ray_group, 1, -1, ray_geom)

    n = 2000
    parts = {
        "mj_step_per_control_step_us": per_call(lambda: mujoco.mj_step(m, d, n_sub), n) * 1e6,
        "mj_forward_us": per_call(lambda: mujoco.mj_forward(m, d), n) * 1e6,
        "scan_us": per_call(env._scan, n) * 1e6,
        "mj_ray_x20_us": per_call(mj_ray_x20, n) * 1e6,
        "mj_multiRay_per_call_us": per_call(lambda: mujoco.mj_multiRay(m, d, pnt, vec, env._ray_group, 1, -1, geomid,
                                                                     dist, env.N_RAYS, env.config.max_range), n) * 1e6,
        "reset_ms": per_call(env.reset, 200) * 1e3,
    }

    med = [statistics.median(x) for x in rates]
    # each configuration's rate over env.step's (configs[0]) in the same repetition
    ratios = [[x / base for x, base in zip(xs, rates[0])] for xs in rates]
    results = {
        "steps": args.steps, "repeats": args.repeats, "seed": args.seed,
        "settings": {"control_freq": env.control_freq, "physics_timestep": env.physics_timestep,
                     "physics_steps_per_control_step": n_sub, "n_rays": env.N_RAYS,
                     "arena_size": list(env.config.arena_size), "n_obstacles": env.config.n_obstacles},
        "python": sys.version.split()[0], "machine": platform.machine(), "processor": platform.processor(),
        "cpu_count": os.cpu_count(), "load_average_1min_at_end": os.getloadavg()[0],
        "versions": {"robosuite": robosuite.__version__, "mujoco": mujoco.__version__},
        "results": [{"config": label, "steps_per_s_median": mv, "steps_per_s_min": min(x), "steps_per_s_max": max(x),
                     "steps_per_s_all": x, "vs_env_step_median": statistics.median(q), "vs_env_step_all": q}
                    for (label, *_), mv, x, q in zip(configs, med, rates, ratios)],
        "parts": parts,
        "parts_notes": {"scan_us": "the env's lidar scan (env._scan): 20 mj_ray calls with its Python",
                        "mj_ray_x20_us": "the scan's 20 mj_ray calls alone, in a Python loop",
                        "mj_multiRay_per_call_us": "one mj_multiRay call of the same 20 rays, for comparison; not "
                                                   "used: in MuJoCo < 3.4 it misses boxes its rays cross"},
    }
    w = max(len(c[0]) for c in configs)
    print(f"Navigation steps/s: {args.steps} random-action steps x {args.repeats} interleaved repetitions "
          f"(median, min-max); control {env.control_freq:g} Hz, {n_sub} physics steps of {env.physics_timestep:g} s")
    print(f"{'configuration':{w}s}  {'steps/s':>9s}  {'min':>8s}  {'max':>8s}  {'vs env.step':>11s}")
    for row in results["results"]:
        print(f"{row['config']:{w}s}  {row['steps_per_s_median']:9.0f}  {row['steps_per_s_min']:8.0f}  "
              f"{row['steps_per_s_max']:8.0f}  {row['vs_env_step_median']:10.2f}x")
    print(f"(vs env.step: the median over repetitions of the rate over env.step's in the same repetition; "
          f"{os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.1f} at the end: other processes share them)")
    print(f"one step's parts: mj_step x{n_sub} {parts['mj_step_per_control_step_us']:.1f} us, mj_forward "
          f"{parts['mj_forward_us']:.1f} us, the lidar scan {parts['scan_us']:.1f} us (20 mj_ray calls with the "
          f"env's Python; the 20 calls alone {parts['mj_ray_x20_us']:.1f} us); reset {parts['reset_ms']:.2f} ms")
    print(f"for comparison, one mj_multiRay call of the 20 rays: {parts['mj_multiRay_per_call_us']:.2f} us (not used: "
          f"in MuJoCo < 3.4 it misses boxes its rays cross)")
    if args.json is not None:
        from at_suite.outputs import write_json_atomic

        args.json.parent.mkdir(parents=True, exist_ok=True)
        write_json_atomic(args.json, results)
        print(f"wrote {args.json}")
    for e in (env, fine, robo, gym_env):
        e.close()
    return results


if __name__ == "__main__":
    main()
