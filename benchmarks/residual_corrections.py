"""What a residual model's correction does to the servo's action: its direction against the servo's and its size.

Runs residual models (``residual`` in their meta: :mod:`at_suite.agents.residual`) deterministically on
N episodes of WaypointReach (its defaults: 3 waypoints, 45 deg cone) and prints, per model, the success
rate, the mean cosine between the servo's translation (rotation) input and the correction's (steps where
both are non-zero; -1: the correction opposes the servo) and the mean size of the correction in action
units (``scale`` times its norm; the most it can be is ``scale * sqrt(3)``).

    python benchmarks/residual_corrections.py runs/waypoint_rl_residual/final_model.zip [...] --episodes 8 --seed 10000 [--json FILE]
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

import numpy as np

import at_suite  # noqa: F401  (registers the envs)
from at_suite.agents.policies import load_policy
from at_suite.agents.residual import ResidualPolicy
from at_suite.agents.servo import ServoPolicy
from at_suite.envs.gymnasium_env import make_gymnasium_env
from at_suite.outputs import write_json_atomic

_PARTS = {"translation": slice(0, 3), "rotation": slice(3, 6)}


def correction_stats(servo_actions: np.ndarray, corrections: np.ndarray, scale: float) -> dict[str, Any]:
    """Per part (translation, rotation): the mean cosine between the servo's input and the correction's
    where both are non-zero (NaN where none), and the correction's mean size in action units. Pure."""
    out: dict[str, Any] = {}
    for name, part in _PARTS.items():
        b, c = servo_actions[:, part], corrections[:, part]
        nb, nc = np.linalg.norm(b, axis=1), np.linalg.norm(c, axis=1)
        both = (nb > 1e-3) & (nc > 1e-6)
        cos = np.sum(b[both] * c[both], axis=1) / (nb[both] * nc[both])
        out[name] = {"cosine": float(cos.mean()) if both.any() else float("nan"),
                     "size": float(scale * nc.mean()) if len(nc) else float("nan")}
    return out


def measure(model: str, episodes: int, seed: int) -> dict[str, Any]:
    env = make_gymnasium_env("WaypointReach")
    try:
        policy, _ = load_policy(model, env.observation_spec, env="WaypointReach")
        if not isinstance(policy, ResidualPolicy):
            raise SystemExit(f"{model}: not a residual model (its meta has no 'residual')")
        servo = ServoPolicy(env.observation_spec)
        bases, corrections, successes = [], [], 0
        for s in range(seed, seed + episodes):
            obs, _ = env.reset(seed=s)
            done = False
            while not done:
                bases.append(servo.action(obs))
                corrections.append(policy.model.predict(obs, deterministic=True)[0])
                obs, _, terminated, truncated, info = env.step(policy.predict(obs)[0])
                done = terminated or truncated
            successes += bool(info["is_success"])
    finally:
        env.close()
    stats = correction_stats(np.array(bases), np.array(corrections), policy.scale)
    return {"model": model, "scale": policy.scale, "success": successes / episodes, **stats}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("models", nargs="+", help="residual model zips")
    parser.add_argument("--episodes", type=int, default=8)
    parser.add_argument("--seed", type=int, default=10000)
    parser.add_argument("--json", help="write the rows here")
    args = parser.parse_args(argv)
    print("| model | scale | success | cos(servo, correction) translation | rotation | size translation | rotation |")
    print("|---|---|---|---|---|---|---|")
    rows = []
    for model in args.models:
        row = measure(model, args.episodes, args.seed)
        rows.append(row)
        t, r = row["translation"], row["rotation"]
        print(f"| {model} | {row['scale']} | {100 * row['success']:.0f}% | {t['cosine']:.2f} | {r['cosine']:.2f} | "
              f"{t['size']:.3f} | {r['size']:.3f} |", flush=True)
    if args.json:
        write_json_atomic(args.json, {"episodes": args.episodes, "seed": args.seed, "rows": rows})
    return 0


if __name__ == "__main__":
    sys.exit(main())
