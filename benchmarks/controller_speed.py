"""Stock robosuite OSC_POSE control vs at_suite's FastArmControl on robosuite ``Door`` (Panda).

Both envs (same seed, control_freq 20, hard_reset False, no renderer) are stepped with the same random actions,
interleaved in chunks so machine-load drift hits both equally.  Prints env steps/s for each and the ratio, the
controller-only (``_pre_action``) time per env step and its ratio, and a breakdown of the remaining robosuite
``env.step`` cost for the fast env.

    python benchmarks/controller_speed.py [--steps 400] [--chunk 50] [--env Door] [--robot Panda]
"""

from __future__ import annotations

import argparse
import time
from collections import defaultdict

import numpy as np


def make_env(name: str, robot: str, seed: int = 0, **kwargs):
    """A stock robosuite env with the benchmarks' settings: no renderer, no camera observations, 20 Hz."""
    import robosuite

    return robosuite.make(name, robots=robot, has_renderer=False, has_offscreen_renderer=False,
                          use_camera_obs=False, control_freq=20, hard_reset=False, seed=seed, **kwargs)


def _timed(obj, attr, acc, key):
    """Wrap obj.attr (bound method or function) to accumulate its wall time in acc[key]."""
    f = getattr(obj, attr)

    def w(*a, **k):
        t = time.perf_counter()
        r = f(*a, **k)
        acc[key] += time.perf_counter() - t
        return r

    setattr(obj, attr, w)


def run_interleaved(env_s, env_f, actions, chunk):
    ts = tf = 0.0
    i = 0
    n = len(actions)
    while i < n:
        j = min(n, i + chunk)
        for who in ("s", "f") if (i // chunk) % 2 == 0 else ("f", "s"):
            env = env_s if who == "s" else env_f
            t = time.perf_counter()
            for a in actions[i:j]:
                env.step(a)
            dt = time.perf_counter() - t
            if who == "s":
                ts += dt
            else:
                tf += dt
        i = j
    return ts, tf


def breakdown(env, actions):
    """Per env-step time of the pieces of robosuite's MujocoEnv.step (timers add a little overhead)."""
    acc = defaultdict(float)
    sim = env.sim
    _timed(sim, "step1", acc, "mj_step1")
    _timed(sim, "step2", acc, "mj_step2")
    _timed(env, "_pre_action", acc, "_pre_action (control)")
    _timed(env, "_update_observables", acc, "_update_observables (x substeps)")
    _timed(env, "_post_action", acc, "_post_action (reward, done)")
    _timed(env, "_get_observations", acc, "_get_observations")
    t = time.perf_counter()
    for a in actions:
        env.step(a)
    total = time.perf_counter() - t
    # restore
    for o, a in ((sim, "step1"), (sim, "step2")):
        o.__dict__.pop(a, None)
    for a in ("_pre_action", "_update_observables", "_post_action", "_get_observations"):
        env.__dict__.pop(a, None)
    return total, acc


def main(argv=None):
    p = argparse.ArgumentParser()
    p.add_argument("--steps", type=int, default=400)
    p.add_argument("--chunk", type=int, default=50)
    p.add_argument("--env", default="Door")
    p.add_argument("--robot", default="Panda")
    p.add_argument("--no-breakdown", action="store_true")
    args = p.parse_args(argv)

    import mujoco

    from at_suite.controllers import FastArmControl

    env_s = make_env(args.env, args.robot)
    env_f = make_env(args.env, args.robot)
    env_s.reset()
    env_f.reset()
    FastArmControl.install(env_f)
    nsub = int(round(env_s.control_timestep / env_s.model_timestep))
    low, high = env_s.action_spec
    rng = np.random.default_rng(0)
    actions = rng.uniform(low, high, size=(args.steps, len(low)))

    # warm-up (numba kernel load/compile, caches)
    for a in actions[:10]:
        env_s.step(a)
        env_f.step(a)

    # controller-only: time _pre_action in both envs (same wrapper overhead on both)
    acc = defaultdict(float)
    pre_f = env_f._pre_action
    _timed(env_s, "_pre_action", acc, "s")
    _timed(env_f, "_pre_action", acc, "f")
    ts, tf = run_interleaved(env_s, env_f, actions, args.chunk)
    env_s.__dict__.pop("_pre_action", None)
    env_f._pre_action = pre_f
    n = len(actions)

    # raw physics reference
    m, d = env_f.sim.model._model, env_f.sim.data._data
    t = time.perf_counter()
    for _ in range(n * nsub // 4):
        mujoco.mj_step(m, d)
    t_raw = (time.perf_counter() - t) * 4 / n  # per env step

    print(f"{args.env}/{args.robot}: {n} env steps x {nsub} substeps, interleaved in chunks of {args.chunk}")
    print(f"  full env.step   stock: {n / ts:8.1f} steps/s   fast: {n / tf:8.1f} steps/s   ratio: {ts / tf:5.2f}x")
    cs, cf = acc["s"] / n, acc["f"] / n
    print(
        f"  controller only stock: {cs * 1e3:8.3f} ms/step  fast: {cf * 1e3:8.3f} ms/step  "
        f"ratio: {cs / cf:5.1f}x   ({cs / nsub * 1e6:.1f} vs {cf / nsub * 1e6:.1f} us/substep)"
    )
    print(f"  raw mj_step x{nsub}: {t_raw * 1e3:.3f} ms/step ({1 / t_raw:.0f} steps/s upper bound)")

    if not args.no_breakdown:
        total, parts = breakdown(env_f, actions[: max(50, n // 4)])
        k = max(50, n // 4)
        print(f"  breakdown of fast env.step ({k} steps, {total / k * 1e3:.3f} ms/step incl. timer overhead):")
        other = total
        for name, v in sorted(parts.items(), key=lambda kv: -kv[1]):
            other -= v
            print(f"    {name:34s} {v / k * 1e3:7.3f} ms/step  {100 * v / total:5.1f}%")
        print(f"    {'rest of MujocoEnv.step':34s} {other / k * 1e3:7.3f} ms/step  {100 * other / total:5.1f}%")
    return ts / tf


if __name__ == "__main__":
    main()
