"""How closely the fast OSC_POSE path follows robosuite's controller, per arm.

Two copies of an env (same seed), one on robosuite's controller and one on the fast path, get the
same random action sequence. Prints, per arm, the largest relative difference of the actuator
commands written to ``sim.data.ctrl`` and the largest end-effector position / orientation gap over
the trajectory.

    python benchmarks/controller_equivalence.py [--steps 200] [--robots Panda IIWA UR5e Sawyer] [--env Door]
"""

from __future__ import annotations

import argparse

import numpy as np

import at_suite  # noqa: F401  (quiet robosuite logging)
from at_suite import geometry as geo
from at_suite.controllers import FastArmControl


def make_stock_env(name: str, robot: str, seed: int = 0, **kwargs):
    """A stock robosuite env with the benchmarks' settings: no renderer, no camera observations, 20 Hz."""
    import robosuite

    return robosuite.make(name, robots=robot, has_renderer=False, has_offscreen_renderer=False,
                          use_camera_obs=False, control_freq=20, hard_reset=False, seed=seed, **kwargs)


def compare(env_name: str, robot: str, steps: int, seed: int) -> tuple[float, float, float]:
    stock = make_stock_env(env_name, robot, seed, horizon=steps + 1)
    fast = make_stock_env(env_name, robot, seed, horizon=steps + 1)
    stock.reset()
    fast.reset()
    FastArmControl.install(fast)
    site = stock.robots[0].part_controllers[stock.robots[0].arms[0]].ref_name
    sid = stock.sim.model.site_name2id(site)
    rng = np.random.default_rng(seed)
    low, high = stock.action_spec
    worst_ctrl = worst_pos = worst_rot = 0.0
    for _ in range(steps):
        action = rng.uniform(low, high) * 0.5
        stock.step(action.copy())
        fast.step(action.copy())
        a, b = stock.sim.data.ctrl, fast.sim.data.ctrl
        worst_ctrl = max(worst_ctrl, float(np.max(np.abs(a - b)) / max(np.max(np.abs(a)), 1e-12)))
        worst_pos = max(worst_pos, float(np.linalg.norm(stock.sim.data.site_xpos[sid] - fast.sim.data.site_xpos[sid])))
        Ra, Rb = (e.sim.data.site_xmat[sid].reshape(3, 3) for e in (stock, fast))
        worst_rot = max(worst_rot, float(geo.angle_between(Ra, Rb)))
    return worst_ctrl, worst_pos, worst_rot


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="Door", help="robosuite env (stock Door by default)")
    parser.add_argument("--robots", nargs="+", default=["Panda", "IIWA", "UR5e", "Sawyer", "Jaco"])
    parser.add_argument("--steps", type=int, default=200)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    print(f"{args.env}, {args.steps} steps of random actions (half range), seed {args.seed}")
    print(f"{'robot':8s} {'max rel. ctrl diff':>20s} {'max eef pos diff (m)':>22s} {'max eef rot diff (rad)':>24s}")
    for robot in args.robots:
        c, p, r = compare(args.env, robot, args.steps, args.seed)
        print(f"{robot:8s} {c:20.2e} {p:22.2e} {r:24.2e}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
