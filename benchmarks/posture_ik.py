"""The waypoint null-space posture's inverse kinematics, per waypoint switch: the reference iteration
(MuJoCo's kinematics and Jacobian in Python, every start run to the end: the solver as first written)
against the numba kernel (:class:`at_suite.controllers.PostureSolver`'s default), side by side.

Records the solver's inputs at every waypoint switch (and reset) of servo episodes of ``WaypointReach``
(seeds ``--seed`` and up), then solves each with both, alternating which goes first, and prints the
median and 90th-percentile ms per switch, their ratio, the steps each took, and the largest joint
difference between the two solutions (rad).

    python benchmarks/posture_ik.py [--switches 50] [--seed 1000] [--repeats 3]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import at_suite  # noqa: F401  (registers the envs)
from at_suite.agents.servo import ServoPolicy
from at_suite.controllers import PostureSolver
from at_suite.envs.gymnasium_env import make_gymnasium_env


def record_switches(n: int, seed: int) -> tuple[object, list[tuple]]:
    """The env and the (qpos, arm joints, world position, world rotation) of ``n`` posture solves."""
    gym_env = make_gymnasium_env("WaypointReach")
    env = gym_env.unwrapped.robosuite_env
    servo = ServoPolicy(gym_env.observation_spec)
    calls: list[tuple] = []
    solve = env.posture_solver.nearest

    def recording(qpos, q_start, pos, R, restarts=None):
        calls.append((qpos.copy(), q_start.copy(), pos.copy(), R.copy()))
        return solve(qpos, q_start, pos, R, restarts)

    env.posture_solver.nearest = recording
    episode = seed
    while len(calls) < n:
        obs, _ = gym_env.reset(seed=episode)
        done = False
        while not done and len(calls) < n:
            obs, _, terminated, truncated, _ = gym_env.step(servo.action(obs))
            done = terminated or truncated
        episode += 1
    del env.posture_solver.nearest
    return env, calls[:n]


def timed(solver: PostureSolver, call: tuple, repeats: int) -> tuple[float, float, np.ndarray | None]:
    """Best wall time and best CPU time of this thread (s) of ``repeats`` solves, and the solution."""
    wall = cpu = np.inf
    for _ in range(repeats):
        t, c = time.perf_counter(), time.thread_time()
        q = solver.nearest(*call)
        cpu = min(cpu, time.thread_time() - c)
        wall = min(wall, time.perf_counter() - t)
    return wall, cpu, q


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--switches", type=int, default=50, help="posture solves to record and time")
    parser.add_argument("--seed", type=int, default=1000, help="first episode's seed")
    parser.add_argument("--repeats", type=int, default=3, help="the new solver's best of this many per switch")
    args = parser.parse_args(argv)

    env, calls = record_switches(args.switches, args.seed)
    new = env.make_posture_solver()
    old = PostureSolver(new.model, new.site_id, new.joint_ids, new.qpos_idx, new.dof_idx,
                        restarts=len(new.restarts), backend="reference", stall=None)
    new.nearest(*calls[0])  # the kernel compiled (or loaded from numba's cache)
    times = {"old": [], "new": []}
    diffs, steps = [], []
    for i, call in enumerate(calls):
        order = (("old", old, 1), ("new", new, args.repeats))
        got = {}
        for name, solver, repeats in order if i % 2 == 0 else order[::-1]:
            got[name] = timed(solver, call, repeats)
            times[name].append(got[name][:2])
        steps.append(int(new.last_steps.sum()))
        q_old, q_new = got["old"][2], got["new"][2]
        if (q_old is None) != (q_new is None):
            diffs.append(np.inf)
        elif q_old is not None:
            diffs.append(float(np.max(np.abs(q_old - q_new))))
    t_old, t_new = 1e3 * np.array(times["old"]), 1e3 * np.array(times["new"])  # (switch, wall / cpu) ms
    n_starts = 1 + len(new.restarts)
    print(f"WaypointReach posture IK, {len(calls)} waypoint switches (servo episodes from seed {args.seed}), "
          f"{n_starts} starts of up to {new.iterations} steps each; ms per switch, wall (CPU of the thread)")
    print("| solver | median | p90 | max |")
    print("|---|---|---|---|")
    for name, t in (("reference (MuJoCo in Python, every start to the end)", t_old),
                    (f"kernel (numba, best of {args.repeats}, stall {new.stall:g})", t_new)):
        cells = [f"{np.percentile(t[:, 0], p):.2f} ({np.percentile(t[:, 1], p):.2f})" for p in (50, 90, 100)]
        print(f"| {name} | " + " | ".join(cells) + " |")
    print(f"median ratio per switch, reference / kernel: {np.median(t_old[:, 0] / t_new[:, 0]):.0f}x wall, "
          f"{np.median(t_old[:, 1] / t_new[:, 1]):.0f}x CPU; kernel steps per switch {np.mean(steps):.0f} "
          f"(reference: up to {n_starts * new.iterations})")
    print(f"largest joint difference between the solutions: {max(diffs) if diffs else float('nan'):.1e} rad "
          f"({len(diffs)} switches with a solution)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
