"""How often a policy finishes the episode from the servo's stalls, against the servo itself.

Searches ``--episodes`` servo episodes of WaypointReach (its target distribution unless
``--env-kwarg`` says otherwise; seeds ``--seed``, ``--seed + 1``, ...) for stalls
(:func:`at_suite.agents.recovery.find_stalls`: some arm joint within ``--margin`` rad of a limit for
``--steps`` steps). From each stall (replayed exactly) the servo, and then each ``--policies`` entry,
acts to the episode's end; a row counts the episodes that end in success (a stall after the last
waypoint was reached counts too: the line above the table says how many there are). A recovery model
(``rl-recovery``) acts as after its own detector fired there (its learned part, and with ``until:
waypoint`` the servo again once the stalled waypoint is reached; ``--margin`` and ``--steps`` should be
its own, the defaults are the shipped configs'); a push recovery model (``at-suite train-pushes``) too:
the servo for its patience from there, then its push if the servo is stuck. Any other model acts itself.

``--pushes K`` adds a check of how easy the servo's failures are to escape: from each stall the servo
fails, K random pushes (unit directions in the 6 translation and rotation inputs, drawn once with
``--push-seed``) are each added to the servo's action at ``--push-scale`` for ``--push-steps`` steps,
then the servo acts alone; it counts the failures that at least one push turns into a success.

    python benchmarks/recovery_stalls.py --policies rl runs/waypoint_rl_recovery --episodes 1000 --seed 20000 [--json FILE]
    python benchmarks/recovery_stalls.py --pushes 12 --episodes 600 --seed 20000
    python benchmarks/recovery_stalls.py --policies M --stalls EARLIER.json   # the stalls of an earlier --json
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

import at_suite  # noqa: F401  (registers the envs)
from at_suite.agents.evaluation import start_episode
from at_suite.agents.policies import load_policy
from at_suite.agents.pushes import PushRecoveryPolicy, push_directions
from at_suite.agents.recovery import RecoveryPolicy, Stall, StallStartEnv, find_stalls
from at_suite.agents.residual import RESIDUAL_DIMS, residual_action
from at_suite.agents.servo import ServoPolicy
from at_suite.cli import env_kwarg, non_negative_int, positive_int
from at_suite.envs.gymnasium_env import make_gymnasium_env
from at_suite.outputs import write_json_atomic


def finish_from_stall(env, stall, policy, margin: float, steps: int) -> bool:
    """Whether ``policy`` (one observation at a time) ends the episode started at ``stall`` in success."""
    start = StallStartEnv(env, [stall], margin, steps)
    obs, _ = start.reset(seed=0)
    if isinstance(policy, (RecoveryPolicy, PushRecoveryPolicy)):
        policy.start_at_stall()
    else:
        start_episode(policy)  # a held residual forgets its last episode's correction
    done, info = False, {"is_success": False}
    while not done:
        obs, _, terminated, truncated, info = start.step(policy.predict(obs, deterministic=True)[0])
        done = terminated or truncated
    return bool(info["is_success"])


class PushThenServo:
    """The servo plus ``scale * direction`` for the first ``steps`` calls (:func:`residual_action`), then the servo."""

    def __init__(self, servo: ServoPolicy, direction: np.ndarray, scale: float, steps: int) -> None:
        self.servo, self.direction, self.scale, self.steps, self.calls = servo, direction, scale, steps, 0

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        base = self.servo.action(obs).astype(np.float32)
        self.calls += 1
        action = residual_action(base, self.direction, self.scale) if self.calls <= self.steps else base
        return action.astype(np.float32), state


SEARCH = {"episodes": 1000, "seed": 20000, "margin": 0.01, "steps": 10}
"""The stall search's settings and their defaults (``--stalls`` reads them from its file instead)."""


def read_stalls(path: Path) -> dict:
    """The stalls and search settings of an earlier ``--json`` (``stalls`` as :class:`Stall`, with ``decided``
    from its ``sequence_done_at_stall``); SystemExit naming the file and field it cannot use."""
    try:
        record = json.loads(path.read_text())
        out = {k: record[k] for k in ("episodes", "seed", "margin", "steps", "env_kwargs")}
        done = set(record["sequence_done_at_stall"])
        out["stalls"] = [Stall(int(seed), int(step), i in done) for i, (seed, step) in enumerate(record["stalls"])]
    except (OSError, ValueError) as e:
        raise SystemExit(f"recovery_stalls: --stalls {path}: cannot read it as JSON ({e})") from None
    except (KeyError, TypeError) as e:
        raise SystemExit(f"recovery_stalls: --stalls {path}: not a --json of this benchmark (field {e})") from None
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--policies", nargs="*", default=[], help="models (zips, run directories or shipped names)")
    parser.add_argument("--episodes", type=positive_int, help=f"servo episodes searched (default {SEARCH['episodes']})")
    parser.add_argument("--seed", type=non_negative_int, help=f"seed of the first episode (default {SEARCH['seed']})")
    parser.add_argument("--margin", type=float, help=f"rad from a joint limit (default {SEARCH['margin']})")
    parser.add_argument("--steps", type=positive_int, help=f"steps at a limit (default {SEARCH['steps']})")
    parser.add_argument("--horizon", type=positive_int, help="episode length in steps (default: the env's)")
    parser.add_argument("--env-kwarg", type=env_kwarg, action="append", default=[], metavar="KEY=VALUE")
    parser.add_argument("--pushes", type=non_negative_int, default=0, help="random pushes tried from each servo failure")
    parser.add_argument("--push-scale", type=float, default=1.0, help="a push's size in action units (default 1)")
    parser.add_argument("--push-steps", type=positive_int, default=30, help="steps a push lasts (default 30)")
    parser.add_argument("--push-seed", type=non_negative_int, default=0, help="seed of the push directions")
    parser.add_argument("--stalls", type=Path, help="an earlier --json of this benchmark: its stalls, not a new search "
                        "(with its --episodes, --seed, --margin, --steps and env arguments, which cannot be given too)")
    parser.add_argument("--json", help="write the per-stall outcomes here")
    args = parser.parse_args(argv)
    from tqdm.auto import tqdm

    given = [f"--{k}" for k in SEARCH if getattr(args, k) is not None]
    given += ["--horizon"] * (args.horizon is not None) + ["--env-kwarg"] * bool(args.env_kwarg)
    if args.stalls and given:
        parser.error(f"--stalls reuses the search settings its file records; drop {', '.join(given)}")
    env_kwargs = {**dict(args.env_kwarg), **({"horizon": args.horizon} if args.horizon else {})}
    saved = read_stalls(args.stalls) if args.stalls else None
    if saved is not None:
        args.episodes, args.seed, args.margin, args.steps, env_kwargs = (saved[k] for k in (
            "episodes", "seed", "margin", "steps", "env_kwargs"))
    else:
        for k, default in SEARCH.items():
            setattr(args, k, default if getattr(args, k) is None else getattr(args, k))
    env = make_gymnasium_env("WaypointReach", **env_kwargs)
    policies = {}
    for spec in args.policies:  # every model loads before any episode runs
        policy, name = load_policy(spec, env.observation_spec, env=env)
        policies[name] = policy
    if saved is not None:
        stalls = saved["stalls"]
    else:
        with tqdm(total=args.episodes, desc="servo episodes", unit="ep", disable=None) as bar:
            stalls = find_stalls(env, range(args.seed, args.seed + args.episodes), args.margin, args.steps,
                                 progress=bar.update)
    decided = [i for i, stall in enumerate(stalls) if stall.decided]
    rows = {"servo": ServoPolicy(env.observation_spec), **policies}
    outcomes: dict[str, list[bool]] = {}
    with tqdm(total=len(stalls) * len(rows), desc="from the stalls", unit="ep", disable=None) as bar:
        for name, policy in rows.items():
            outcomes[name] = []
            for stall in stalls:
                outcomes[name].append(finish_from_stall(env, stall, policy, args.margin, args.steps))
                bar.update(1)
    pushes: list[list[bool]] = []  # per servo failure, per push: whether it turns the failure into a success
    if args.pushes:
        servo_policy, directions = rows["servo"], push_directions(args.pushes, args.push_seed)[1:]
        failed = [s for s, ok in zip(stalls, outcomes["servo"]) if not ok]
        with tqdm(total=len(failed) * args.pushes, desc="pushes", unit="ep", disable=None) as bar:
            for stall in failed:
                pushes.append([])
                for d in directions:
                    pushes[-1].append(finish_from_stall(env, stall, PushThenServo(servo_policy, d, args.push_scale,
                                                                                  args.push_steps),
                                                        args.margin, args.steps))
                    bar.update(1)
    env.close()
    servo = np.array(outcomes["servo"])
    print(f"\n{len(stalls)} stalls in {args.episodes} servo episodes (seeds {args.seed}-{args.seed + args.episodes - 1}); "
          f"{len(decided)} of them after the last waypoint was reached (their success is decided there)\n")
    print("| from the stall | episodes ending in success | servo failures it solves | servo successes it loses |")
    print("|---|---|---|---|")
    for name, got in outcomes.items():
        got_ = np.array(got)
        print(f"| {name} | {got_.sum()} / {len(stalls)} | {int(np.sum(got_ & ~servo))} of {int(np.sum(~servo))} | "
              f"{int(np.sum(~got_ & servo))} |")
    if args.pushes:
        wins = [sum(p) for p in pushes]
        print(f"\nrandom pushes ({args.pushes} directions, scale {args.push_scale}, {args.push_steps} steps, then "
              f"the servo): {sum(w > 0 for w in wins)} of the servo's {len(wins)} failures escaped by at least "
              f"one; pushes that escape, per failure: {sorted(wins, reverse=True)}")
    if args.json:
        write_json_atomic(args.json, {
            "pushes": {"k": args.pushes, "scale": args.push_scale, "steps": args.push_steps, "seed": args.push_seed,
                       "escapes": pushes},
            "episodes": args.episodes, "seed": args.seed, "margin": args.margin, "steps": args.steps,
            "env_kwargs": env_kwargs, "sequence_done_at_stall": decided, "stalls": [[s.seed, s.step] for s in stalls],
            "success": outcomes})
    return 0


if __name__ == "__main__":
    sys.exit(main())
