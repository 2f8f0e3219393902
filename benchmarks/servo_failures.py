"""Why the servo fails on WaypointReach: the joint at its limit, and whether the goal is reachable at all.

Runs the scripted servo on N episodes of WaypointReach (its defaults: the target distribution, 3
waypoints, 45 deg cone). For every failed episode it prints the waypoint it stalled on, the final errors,
the arm joint nearest a limit (and its margin, rad), and whether that waypoint's pose has an inverse-
kinematics solution inside the joint limits (:class:`at_suite.controllers.PostureSolver`: damped least
squares from the start configuration and from fixed random ones; self-collisions not checked), with the distance in joint space to the nearest one.

    python benchmarks/servo_failures.py --episodes 100 --seed 1000 [--posture start|waypoint] [--ik-starts 40] [--json FILE]
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

import at_suite  # noqa: F401  (registers the envs)
from at_suite.agents.servo import ServoPolicy
from at_suite.envs import NULLSPACE_POSTURES
from at_suite.envs.gymnasium_env import make_gymnasium_env
from at_suite.outputs import write_json_atomic


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--seed", type=int, default=1000)
    parser.add_argument("--ik-starts", type=int, default=40)
    parser.add_argument("--posture", choices=NULLSPACE_POSTURES, default="waypoint",
                        help="OSC null-space target (the env's nullspace_posture; 'start' is robosuite's)")
    parser.add_argument("--json", help="write the failures here")
    args = parser.parse_args(argv)

    gym_env = make_gymnasium_env("WaypointReach", nullspace_posture=args.posture)
    env = gym_env.unwrapped.robosuite_env
    servo = ServoPolicy(gym_env.observation_spec)
    solver = env.make_posture_solver(restarts=args.ik_starts - 1)
    failures, successes = [], 0
    print("| seed | waypoint | position error (cm) | orientation error (deg) | joint at limit (margin, rad) | "
          "IK inside limits | nearest solution (rad from start) |")
    print("|---|---|---|---|---|---|---|")
    for seed in range(args.seed, args.seed + args.episodes):
        obs, _ = gym_env.reset(seed=seed)
        q_start = env.sim.data.qpos[env.arm_qpos_indexes].copy()
        done = False
        while not done:
            obs, _, terminated, truncated, info = gym_env.step(servo.action(obs))
            done = terminated or truncated
        if info["is_success"]:
            successes += 1
            continue
        q = env.sim.data.qpos[env.arm_qpos_indexes]
        margin = np.minimum(q - solver.lower, solver.upper - q)
        target = env.targets[info["waypoint_index"]]
        sols = solver.solutions(env.sim.data.qpos, q_start, *env.to_world(target.position, target.rotation))
        nearest = min((float(np.linalg.norm(s - q_start)) for s in sols), default=None)
        row = {"seed": seed, "waypoint": int(info["waypoint_index"]), "position_error": info["position_error"],
               "orientation_error": info["orientation_error"], "joint_at_limit": int(np.argmin(margin)) + 1,
               "joint_margin": float(margin.min()), "ik_solutions": len(sols), "ik_nearest": nearest}
        failures.append(row)
        print(f"| {seed} | {row['waypoint']} | {100 * row['position_error']:.1f} | "
              f"{np.rad2deg(row['orientation_error']):.1f} | {row['joint_at_limit']} ({row['joint_margin']:.2f}) | "
              f"{len(sols)} / {args.ik_starts} | {'-' if nearest is None else f'{nearest:.2f}'} |", flush=True)
    gym_env.close()
    at_limit = sum(f["joint_margin"] < 0.01 for f in failures)
    reachable = sum(f["ik_solutions"] > 0 for f in failures)
    print(f"\nservo success {successes}/{args.episodes}; of {len(failures)} failures, {at_limit} end with a joint "
          f"at its limit (margin < 0.01 rad) and {reachable} stall on a pose with an IK solution inside the limits")
    if args.json:
        write_json_atomic(args.json, {"episodes": args.episodes, "seed": args.seed, "posture": args.posture,
                                      "successes": successes, "failures": failures})
    return 0


if __name__ == "__main__":
    sys.exit(main())
