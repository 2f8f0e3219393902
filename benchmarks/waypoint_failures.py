"""How a policy fails on a waypoint env: each failed episode's end state, in one of four kinds.

Runs a policy (a model, ``agent``, ``rl``, ``servo``, ...) on N episodes of a waypoint env (by default
WaypointReach at its defaults: the target distribution, 3 waypoints, 45 deg cone; ``--env`` and
``--action`` pick a template's env and action, ``--env-kwarg`` and ``--horizon`` change the env) and,
for every failed episode, reads the last step:

- ``task not done``: every waypoint reached, the env's own success test not met (e.g. the door still
  shut: waypoints that do not check the grip can be reached with the object let go);
- ``not settled``: inside every tolerance of the current waypoint, the arm still moving (joint motion
  over the last step at or above the env's ``settle_tolerance``);
- ``stalled``: outside a tolerance with the arm still: the action asks for motion the arm does not make
  (the arm actuators at their torque limit are listed);
- ``moving``: outside a tolerance with the arm moving (still on its way, or oscillating);
and, per episode, the waypoint it ended on, the final errors, and how the policy acted while inside the
tolerances (the steps there, the mean absolute arm action and its mean change from step to step: a
policy that settles asks for small, steady actions there).

    python benchmarks/waypoint_failures.py --model runs/waypoint_rl_v3/best_model.zip --episodes 100 --seed 1000 [--json FILE]
    python benchmarks/waypoint_failures.py --model rl --env WaypointDoor --episodes 20 --seed 100
"""

from __future__ import annotations

import argparse
import collections
import sys
from dataclasses import asdict, dataclass

import numpy as np

import at_suite  # noqa: F401  (registers the envs)
from at_suite.errors import ATSuiteError
from at_suite.agents.evaluation import start_episode
from at_suite.agents.policies import load_policy, observation_kwargs
from at_suite.cli import env_kwarg
from at_suite.envs.gymnasium_env import make_gymnasium_env
from at_suite.outputs import write_json_atomic
from at_suite.sequencer import WaypointErrors

KINDS = ("task not done", "not settled", "stalled", "moving")


def end_kind(inside: bool, joint_motion: float, settle_tolerance: float, waypoints_done: bool = False) -> str:
    """:data:`KINDS`: what failed, from whether every waypoint was reached, whether the errors were inside
    the last one's tolerances and the last step's joint motion (rad)."""
    if waypoints_done:
        return "task not done"
    if inside:
        return "not settled"
    return "stalled" if joint_motion < settle_tolerance else "moving"


@dataclass(frozen=True)
class EndState:
    """The last step of a failed episode."""

    seed: int
    waypoint: int
    position_error: float
    orientation_error: float
    gripper_error: float
    joint_motion: float
    """Norm of the arm's joint change over the last step (rad)."""
    inside: bool
    """Inside every tolerance of the waypoint it ended on (the sequencer's own check)."""
    waypoints_done: bool
    """Every waypoint was reached (the sequencer is done)."""
    saturated: tuple[int, ...]
    """Arm joints (1-based) whose actuator was at its torque limit at the last step."""
    inside_steps: int
    """Steps of the episode that ended inside every tolerance of their waypoint."""
    action_inside: float
    """Mean absolute arm action (the 6 pose components, action units) over those steps; NaN if none."""
    action_change_inside: float
    """Mean norm of the arm action's change between consecutive such steps; NaN if fewer than two."""


def run_episode(gym_env, policy, seed: int) -> tuple[bool, EndState]:
    """One episode of ``policy``; whether it succeeded and its :class:`EndState`."""
    env = gym_env.unwrapped.robosuite_env
    qpos = env.arm_qpos_indexes
    data, model = env.sim.data._data, env.sim.model._model
    actuators = np.array(env.robots[0]._ref_arm_joint_actuator_indexes)
    obs, info = gym_env.reset(seed=seed)
    start_episode(policy)
    done = False
    inside_actions, changes, previous = [], [], None  # previous: the last inside step's arm action
    while not done:
        q_before = data.qpos[qpos].copy()
        action = np.asarray(policy.predict(obs, deterministic=True)[0], dtype=float)
        obs, _, terminated, truncated, info = gym_env.step(action)
        done = terminated or truncated
        index = min(int(info["waypoint_index"]), len(env.targets) - 1)  # the waypoint the errors are to
        errors = WaypointErrors(float(info["position_error"]), float(info["orientation_error"]),
                                float(info["gripper_error"]))
        inside = env.sequencer.within_tolerance(errors, env.targets[index])
        if inside:
            arm = action[:6]
            inside_actions.append(float(np.abs(arm).mean()))
            if previous is not None:
                changes.append(float(np.linalg.norm(arm - previous)))
            previous = arm
        else:
            previous = None
    lo, hi = model.actuator_ctrlrange[actuators].T
    ctrl = data.ctrl[actuators]
    saturated = tuple(int(i) + 1 for i in np.flatnonzero((ctrl <= lo + 1e-9) | (ctrl >= hi - 1e-9)))
    state = EndState(seed=seed, waypoint=index, position_error=errors.position,  # the last step's
                     orientation_error=errors.orientation, gripper_error=errors.gripper,
                     joint_motion=float(np.linalg.norm(data.qpos[qpos] - q_before)),
                     inside=inside, waypoints_done=bool(env.sequencer.done), saturated=saturated,
                     inside_steps=len(inside_actions),
                     action_inside=float(np.mean(inside_actions)) if inside_actions else float("nan"),
                     action_change_inside=float(np.mean(changes)) if changes else float("nan"))
    return bool(info["is_success"]), state


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", required=True, help="model zip or run directory, 'agent', 'rl', 'servo', ...")
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--seed", type=int, default=1000)
    parser.add_argument("--env", default="WaypointReach", help="a waypoint env (default WaypointReach)")
    parser.add_argument("--action", help="the template action (default: the env's template's first)")
    parser.add_argument("--env-kwarg", dest="env_kwargs", type=env_kwarg, action="append", default=[],
                        metavar="KEY=VALUE", help="an argument of the env, repeatable (values read as YAML)")
    parser.add_argument("--horizon", type=int, help="episode length in steps (default: the env's)")
    parser.add_argument("--json", help="write the failed episodes and the counts here")
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error(f"--episodes: must be >= 1, got {args.episodes}")

    options = {} if args.horizon is None else {"horizon": args.horizon}
    if args.action is not None:
        options["action"] = args.action
    try:
        gym_env = make_gymnasium_env(args.env, **dict(args.env_kwargs), **options,
                                     **observation_kwargs(args.model, args.env))
    except ATSuiteError as e:
        parser.error(str(e))
    if not hasattr(gym_env.unwrapped.robosuite_env, "sequencer"):
        gym_env.close()
        parser.error(f"--env: {args.env} has no waypoints")
    settle_tolerance = gym_env.unwrapped.robosuite_env.settle_tolerance
    policy, name = load_policy(args.model, gym_env.observation_spec, env=gym_env, seed=args.seed)
    print("| seed | waypoint | kind | position error (mm) | orientation error (deg) | gripper error (mm) | "
          "joint motion (rad / step) | joints at torque limit | steps inside | mean abs action inside | "
          "action change inside |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    failures, counts = [], collections.Counter()
    try:
        for seed in range(args.seed, args.seed + args.episodes):
            success, state = run_episode(gym_env, policy, seed)
            if success:
                continue
            kind = end_kind(state.inside, state.joint_motion, settle_tolerance, state.waypoints_done)
            counts[kind] += 1
            failures.append({**asdict(state), "kind": kind})
            print(f"| {seed} | {state.waypoint} | {kind} | {1000 * state.position_error:.1f} | "
                  f"{np.degrees(state.orientation_error):.1f} | {1000 * state.gripper_error:.1f} | "
                  f"{state.joint_motion:.4f} | {', '.join(map(str, state.saturated)) or '-'} | {state.inside_steps} | "
                  f"{state.action_inside:.3f} | {state.action_change_inside:.3f} |", flush=True)
    finally:
        gym_env.close()
    n_fail = len(failures)
    print(f"\n{name}: {args.episodes - n_fail}/{args.episodes} succeeded (seeds {args.seed}-"
          f"{args.seed + args.episodes - 1}); failures: " + (", ".join(f"{k} {counts[k]}" for k in KINDS) or "none"))
    if args.json:
        write_json_atomic(args.json, {"policy": name, "env": args.env, "seed": args.seed, "episodes": args.episodes,
                                      "env_kwargs": {**dict(args.env_kwargs), **options}, "settle_tolerance": settle_tolerance,
                                      "successes": args.episodes - n_fail, "counts": {k: counts[k] for k in KINDS},
                                      "failures": failures})
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
