"""Stock robosuite OSC_POSE control vs at_suite's FastArmControl on robosuite ``Door`` (Panda).

Both envs (same seed, control_freq 20, hard_reset False, no renderer) are stepped with the same random actions,
interleaved in chunks so machine-load drift hits both equally.  Prints env steps/s for each and the ratio, the
controller-only (``_pre_action``) time per env step and its ratio, the physics and control of one env step three
ways (robosuite's substep loop calling ``FastArmControl.control``, ``FastArmControl.step_physics``'s compiled loop,
raw ``mj_step`` with the control held), and a breakdown of the remaining robosuite ``env.step`` cost for the fast
env.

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


def physics_and_control(env_f, env_c, ctl_c, actions, chunk):
    """Seconds per env step of (robosuite's substep loop with the fast controller installed, the compiled
    ``step_physics`` loop, raw ``mj_step`` on a copy of the state with the control held), interleaved in chunks."""
    import copy

    import mujoco

    m_f, d_f = env_f.sim.model._model, env_f.sim.data._data
    m_c, d_c = env_c.sim.model._model, env_c.sim.data._data
    nsub = int(env_f.control_timestep / env_f.model_timestep)
    raw = copy.copy(d_c)
    ctl_c.step_physics(actions[0], nsub, True)  # warm-up: compiles the loop
    t_loop = t_compiled = t_raw = 0.0
    for i in range(0, len(actions), chunk):
        for a in actions[i:i + chunk]:
            t = time.perf_counter()
            for k in range(nsub):
                mujoco.mj_step1(m_f, d_f)
                env_f._pre_action(a, k == 0)
                mujoco.mj_step2(m_f, d_f)
            t_loop += time.perf_counter() - t
        t = time.perf_counter()
        for a in actions[i:i + chunk]:
            ctl_c.step_physics(a, nsub, True)
        t_compiled += time.perf_counter() - t
        t = time.perf_counter()
        for _ in range(len(actions[i:i + chunk]) * nsub):
            mujoco.mj_step(m_c, raw)
        t_raw += time.perf_counter() - t
    n = len(actions)
    return t_loop / n, t_compiled / n, t_raw / n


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

    # physics and control of an env step: the Python substep loop, the compiled loop, raw mj_step
    env_c = make_env(args.env, args.robot)
    env_c.reset()
    ctl_c = FastArmControl(env_c)
    t_loop, t_compiled, t_raw = physics_and_control(env_f, env_c, ctl_c, actions, args.chunk)

    print(f"{args.env}/{args.robot}: {n} env steps x {nsub} substeps, interleaved in chunks of {args.chunk}")
    print(f"  full env.step   stock: {n / ts:8.1f} steps/s   fast: {n / tf:8.1f} steps/s   ratio: {ts / tf:5.2f}x")
    cs, cf = acc["s"] / n, acc["f"] / n
    print(
        f"  controller only stock: {cs * 1e3:8.3f} ms/step  fast: {cf * 1e3:8.3f} ms/step  "
        f"ratio: {cs / cf:5.1f}x   ({cs / nsub * 1e6:.1f} vs {cf / nsub * 1e6:.1f} us/substep)"
    )
    print(f"  physics + control per env step: substep loop calling control {t_loop * 1e3:.3f} ms, "
          f"compiled step_physics {t_compiled * 1e3:.3f} ms ({t_loop / t_compiled:.2f}x), "
          f"raw mj_step x{nsub} {t_raw * 1e3:.3f} ms ({1 / t_raw:.0f} steps/s upper bound; "
          f"compiled is {t_compiled / t_raw:.2f}x raw)")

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
