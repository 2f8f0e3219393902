"""Success of each shipped template action: scripted servo and the shipped agent, side by side.

Runs N randomised episodes (valve and door placement randomised by the seed) per action and policy
and prints a markdown table beside the seed paper's returns (obtained without orientation control).
The first row is the agent's training task itself: WaypointReach on its defaults (3 held-out random
waypoints, orientation goals within 45 deg, 2 cm / 5 deg / gripper tolerances).

    python benchmarks/template_success.py --episodes 20 --seed 100 [--policies servo agent] [--tasks ...]
        [--reach-waypoints N] [--reward env|paper] [--json FILE]

``--reward paper`` scores every episode with the seed paper's reward instead of the env's: its Eq. 11,
``0.25 (1 - tanh(75 e_grip)) + (1 - tanh(10 e_pos))`` per step, no orientation term and no
reached-waypoint credit (the policies act the same; only the returns change). The paper's returns
beside them come from its own horizons, which it does not state; ours are 400 steps (valve) and 500
(door), and its training divided the reward by its 3 waypoints, which the evaluation here does not.

``--tasks`` picks rows by name (``WaypointReach``, ``push_turn``, ``grasp_turn``, ``unlock_and_open``);
``--reach-waypoints`` sets the WaypointReach row's waypoints per episode (default 3; 1 is a single reach
from the start pose, 100 steps).
"""

from __future__ import annotations

import argparse
import sys

import at_suite  # noqa: F401  (registers the envs)
from at_suite.agents.evaluation import evaluate, write_json_atomic
from at_suite.agents.policies import PolicyLoadError, load_policy, observation_kwargs
from at_suite.envs.gymnasium_env import make_gymnasium_env
from at_suite.rewards import RewardConfig

TASKS = [(None, "WaypointReach", None), ("ball_valve", "BallValve", "push_turn"), ("ball_valve", "BallValve", "grasp_turn"),
         ("door", "WaypointDoor", "unlock_and_open")]
PAPER_REWARD = {**RewardConfig.paper_eq11().to_dict(), "reached_credit": 0.0}
"""The seed paper's Eq. 11 reward, without the reached-waypoint credit (``--reward paper``)."""
PAPER_RETURNS = {None: "-", "push_turn": "168.4 ± 11.8", "grasp_turn": "32.7 ± 9.7", "unlock_and_open": "116.5 ± 20.4"}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--seed", type=int, default=100)
    parser.add_argument("--policies", nargs="+", default=["servo", "agent"])
    parser.add_argument("--tasks", nargs="+", choices=[action or env for _, env, action in TASKS],
                        help="only these rows (default: all)")
    parser.add_argument("--reach-waypoints", type=int, default=3, help="waypoints per WaypointReach episode")
    parser.add_argument("--reward", choices=("env", "paper"), default="env",
                        help="score episodes with the env's reward (default) or the paper's Eq. 11 without credit")
    parser.add_argument("--json", help="write all results here")
    args = parser.parse_args(argv)
    if args.reach_waypoints < 1:
        parser.error(f"--reach-waypoints: expected a positive integer, got {args.reach_waypoints}")

    rows, results = [], {}
    for template, env_name, action in TASKS:
        if args.tasks and (action or env_name) not in args.tasks:
            continue
        for spec in args.policies:
            task = {"template": template, "action": action} if template else {"n_waypoints": args.reach_waypoints}
            try:
                obs_kwargs = observation_kwargs(spec)  # a missing model or a bad meta is skipped
            except PolicyLoadError as e:
                print(f"skipping {spec}: {e}", file=sys.stderr)
                continue
            reward = {"reward_config": PAPER_REWARD} if args.reward == "paper" else {}
            env = make_gymnasium_env(env_name, **task, **obs_kwargs, **reward)
            try:
                policy, name = load_policy(spec, env.observation_spec)
            except PolicyLoadError as e:
                print(f"skipping {spec}: {e}", file=sys.stderr)
                env.close()
                continue
            res = evaluate(env, policy, episodes=args.episodes, seed=args.seed, policy_name=name).to_dict()
            env.close()
            results[f"{action or env_name}/{name}"] = res
            n_wp = res["per_episode"][0]["n_waypoints"]
            rows.append(f"| {f'{template}:{action}' if template else env_name} | {name} | {res['success_rate']:.0%} | "
                        f"{res['return_mean']:.1f} ± {res['return_std']:.1f} | "
                        f"{res['waypoints_reached_mean']:.2f} / {n_wp} | "
                        f"{res['steps_mean']:.0f} | {PAPER_RETURNS[action]} |")
            print(rows[-1], flush=True)
    print()
    scored = "the paper's Eq. 11 reward (no orientation term, no credit)" if args.reward == "paper" else "the env's reward"
    print(f"{args.episodes} episodes per row, seeds {args.seed}..{args.seed + args.episodes - 1}; returns with {scored}")
    print("| action | policy | success | return (mean ± std) | waypoints reached | steps | paper return |")
    print("|---|---|---|---|---|---|---|")
    print("\n".join(rows))
    if args.json:
        write_json_atomic(args.json, {k: {kk: vv for kk, vv in v.items() if kk != "per_episode"}
                                      for k, v in results.items()})
    return 0


if __name__ == "__main__":
    sys.exit(main())
