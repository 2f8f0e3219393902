"""What a residual model's correction does to the servo's action: its direction against the servo's and its size.

Runs residual models (``residual`` in their meta: :mod:`at_suite.agents.residual`) deterministically on
N episodes of WaypointReach (its defaults: 3 waypoints, 45 deg cone) and prints, per model, the success
rate, the mean cosine between the servo's translation (rotation) input and the correction's (steps where
both are non-zero; -1: the correction opposes the servo) and the mean size of the correction in action
units (``scale`` times its norm; the most it can be is ``scale * sqrt(3)``).

``--critic`` also runs each model on its training distribution and reward (its meta's ``env_kwargs``
and ``reward``) and prints its critics' value of each episode's first state and action (the minimum
over the critics, as SAC's target takes it), how far that is above their value of the same state with
no correction (the servo's action), and the discounted return the episode then earned: a value above
the return is the critics' over-estimate.

``--damping K [K ...]`` runs the servo with a fixed correction instead, ``-K`` along the servo's own
translation and rotation inputs (``K`` 0 is the servo), at ``--scale`` (the config's
``residual.scale`` when not given), on the training distribution
and reward of ``--config``: whether slowing the servo down earns more reward.

``--one-step`` measures what a critic has to resolve. On the training distribution of ``--config``,
the servo runs to each of ``--times`` steps of each episode; there, one decision of a correction of
size ``--scale`` (the config's ``residual.scale`` when not given) along (``+``) or against (``-``)
the servo's translation (``t``) or rotation (``r``) input is added to the servo's action (for the
config's ``residual.hold`` steps, 1 without one), and the servo acts alone after it (each variant
replayed from the episode's reset). It prints, per variant, the mean change against the servo's own
action of the decision's reward and of the return over ``--horizon`` env steps, discounted by the
config's ``gamma`` per decision as the learner's target is (the servo's true Q, cut at the horizon),
and, for each model given (trained at that scale and hold), its critics' change (the minimum over
them); then, per input, how often each ranks ``+`` above ``-``.

``--fit BUFFER`` asks whether the step's reward can be fitted well enough to rank corrections, without
RL: a network of SAC's critic's shape (two hidden layers of 256) and one whose output is linear in the
correction (``v(s) + w(s) . r``) are fitted by regression to the reward of the first ``--transitions``
transitions of a residual run's replay buffer (80% to fit, 20% to test; a run with gamma 0 makes that
reward the critic's whole target). It prints their test RMSE, and at every stored state how often each
ranks a unit correction along the servo's translation (rotation) above the one against it.

    python benchmarks/residual_corrections.py runs/waypoint_rl_residual/final_model.zip [...] --episodes 8 --seed 10000 [--critic] [--json FILE]
    python benchmarks/residual_corrections.py --damping 0 0.5 1 --config configs/waypoint_rl_residual_small.yaml --episodes 16 --seed 20000
    python benchmarks/residual_corrections.py --one-step [models ...] --config configs/waypoint_rl_residual_small.yaml --episodes 4 --seed 20000
    python benchmarks/residual_corrections.py --fit runs/waypoint_rl_residual_bandit/final_model.replay_buffer.pkl --transitions 8200
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

import numpy as np

import at_suite  # noqa: F401  (registers the envs)
from at_suite.agents.policies import load_policy
from at_suite.agents.residual import ResidualPolicy, residual_action
from at_suite.agents.servo import ServoPolicy
from at_suite.checks import in_interval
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


def _episodes(env, act, episodes: int, seed: int, gamma: float, hold: int = 1) -> list[tuple[bool, float, float]]:
    """``(success, return, discounted return)`` of each episode of ``act(obs, t)`` on seeds ``seed``...;
    ``gamma`` is per decision of ``hold`` env steps, whose rewards it sums undiscounted (as a held
    learner's transition does)."""
    rows = []
    for s in range(seed, seed + episodes):
        obs, _ = env.reset(seed=s)
        done, t, ret, disc = False, 0, 0.0, 0.0
        while not done:
            obs, reward, terminated, truncated, info = env.step(act(obs, t))
            done = terminated or truncated
            ret += reward
            disc += gamma ** (t // hold) * reward
            t += 1
        rows.append((bool(info["is_success"]), ret, disc))
    return rows


def _min_q(critic, obs: np.ndarray, correction: np.ndarray) -> float:
    """The minimum over ``critic``'s (SAC's critics) values of one observation and correction."""
    import torch as th

    with th.no_grad():
        q = critic(th.as_tensor(obs[None], dtype=th.float32), th.as_tensor(correction[None], dtype=th.float32))
    return float(th.cat(q, dim=1).min())


def _residual_model(model: str, env) -> ResidualPolicy:
    policy, _ = load_policy(model, env.observation_spec, env=env.unwrapped.env_name)
    if not isinstance(policy, ResidualPolicy):
        raise SystemExit(f"{model}: not a residual model (its meta has no 'residual')")
    return policy


def _act(policy: ResidualPolicy, servo: ServoPolicy, record):
    """The residual policy's action, each step's servo action and correction handed to ``record(obs, t,
    servo_action, correction)`` (the network runs once per step)."""
    def act(obs, t):
        base = servo.action(obs)
        correction = policy.correction(obs, episode_start=np.array([t == 0]))[0]
        record(obs, t, base, correction)
        return residual_action(base, correction, policy.scale).astype(np.float32)
    return act


def measure(model: str, episodes: int, seed: int) -> dict[str, Any]:
    env = make_gymnasium_env("WaypointReach")
    bases, corrections = [], []
    try:
        policy = _residual_model(model, env)
        servo = ServoPolicy(env.observation_spec)
        rows = _episodes(env, _act(policy, servo, lambda obs, t, b, c: (bases.append(b), corrections.append(c))),
                         episodes, seed, gamma=1.0)
    finally:
        env.close()
    stats = correction_stats(np.array(bases), np.array(corrections), policy.scale)
    return {"model": model, "scale": policy.scale, "success": float(np.mean([r[0] for r in rows])), **stats}


def opposing_correction(servo_action: np.ndarray, k: float) -> np.ndarray:
    """The correction ``-k`` times the unit direction of the servo's translation and of its rotation
    input (0 where the servo's input is 0), for actions (..., 7). Pure."""
    return sum(part_correction(servo_action, part, -k) for part in _PARTS)


def part_correction(servo_action: np.ndarray, part: str, k: float) -> np.ndarray:
    """The correction ``k`` times the unit direction of the servo's ``part`` input (``translation`` or
    ``rotation``), 0 elsewhere (and 0 where that input is 0), for actions (..., 7). Pure."""
    b = np.asarray(servo_action, dtype=np.float64)
    out = np.zeros((*b.shape[:-1], 6))
    s = _PARTS[part]
    n = np.linalg.norm(b[..., s], axis=-1, keepdims=True)
    out[..., s] = np.where(n > 1e-9, k * b[..., s] / np.maximum(n, 1e-9), 0.0)
    return out


VARIANTS = {"+t": ("translation", 1.0), "-t": ("translation", -1.0), "+r": ("rotation", 1.0), "-r": ("rotation", -1.0)}
"""``--one-step``'s deviations: a unit correction along (+) or against (-) the servo's translation or rotation."""


def ranking_summary(rows: list[dict[str, Any]], models: list[str]) -> dict[str, Any]:
    """From ``--one-step``'s rows (each ``{"seed", "t", "variant", "reward", "return", "critic": {model:
    change}}``, one per state ``(seed, t)`` and variant, the changes against the servo's action), per
    variant the mean changes, and per input (``t``, ``r``) the fraction of states where each measure
    ranks ``+`` above ``-``. Every variant must have a row at every state. Pure."""
    by_state: dict[str, dict[tuple, dict[str, Any]]] = {v: {} for v in VARIANTS}
    for r in rows:
        by_state[r["variant"]][(r["seed"], r["t"])] = r
    states = set(by_state["+t"])
    for v, got in by_state.items():
        if set(got) != states or not got:
            raise ValueError(f"ranking_summary: the '{v}' rows are not at the states of the '+t' rows")
    order = sorted(states)
    out: dict[str, Any] = {"variants": {}, "ranking": {}}
    for v, got in by_state.items():
        sel = [got[k] for k in order]
        out["variants"][v] = {"reward": float(np.mean([r["reward"] for r in sel])),
                              "return": float(np.mean([r["return"] for r in sel])),
                              "critic": {m: float(np.mean([r["critic"][m] for r in sel])) for m in models}}
    for part in ("t", "r"):
        plus, minus = by_state[f"+{part}"], by_state[f"-{part}"]

        def frac(get):
            return float(np.mean([get(plus[k]) > get(minus[k]) for k in order]))
        out["ranking"][part] = {"reward": frac(lambda r: r["reward"]), "return": frac(lambda r: r["return"]),
                                "critic": {m: frac(lambda r, m=m: r["critic"][m]) for m in models}}
    return out


def one_step(config: str, models: list[str], scale: float | None, episodes: int, seed: int, times: list[int],
             horizon: int) -> dict[str, Any]:
    from at_suite.agents.config import load_config

    cfg = load_config(config)
    hold = cfg.residual.hold
    if scale is None:
        scale = cfg.residual.scale
    scale = in_interval("--scale", scale, SystemExit, 0.0, 1.0)
    gamma = float(cfg.hyperparameters["gamma"])  # per decision of `hold` env steps
    env = make_gymnasium_env(cfg.env, **cfg.env_construction_kwargs())
    servo = ServoPolicy(env.observation_spec)
    rows: list[dict[str, Any]] = []
    try:
        critics = {}
        for m in models:
            policy = _residual_model(m, env)
            if (policy.scale, policy.hold) != (scale, hold):
                raise SystemExit(f"{m}: its critics value corrections of scale {policy.scale} held "
                                 f"{policy.hold} step(s); this replay applies scale {scale} held {hold}")
            critics[m] = policy.model.policy.critic

        def run(s: int, t0: int, variant: str | None):
            """``(state, correction, the decision's reward, discounted return over horizon)``."""
            obs, _ = env.reset(seed=s)
            for _ in range(t0):
                obs, _, terminated, truncated, _ = env.step(servo.action(obs).astype(np.float32))
                if terminated or truncated:
                    raise SystemExit(f"--times: seed {s}'s episode ended before step {t0}")
            state, base = obs, servo.action(obs)
            c = np.zeros(6) if variant is None else part_correction(base, *VARIANTS[variant])
            first, ret, k, over = 0.0, 0.0, 0, False
            while k < horizon and not over:  # the correction for `hold` steps, then the servo alone
                arm = residual_action(servo.action(obs), c if k < hold else np.zeros(6), scale)
                obs, reward, terminated, truncated, _ = env.step(arm.astype(np.float32))
                over = terminated or truncated
                first += reward if k < hold else 0.0
                ret += gamma ** (k // hold) * reward  # a decision's rewards summed, as the learner's
                k += 1
            return state, c, first, ret

        from tqdm.auto import tqdm
        for s, t0 in tqdm([(s, t) for s in range(seed, seed + episodes) for t in times], desc="one-step"):
            state, zero, r0, g0 = run(s, t0, None)
            q0 = {m: _min_q(net, state, zero) for m, net in critics.items()}
            for v in VARIANTS:
                _, c, r, g = run(s, t0, v)
                rows.append({"seed": s, "t": t0, "variant": v, "reward": r - r0, "return": g - g0,
                             "critic": {m: _min_q(net, state, c) - q0[m] for m, net in critics.items()}})
    finally:
        env.close()
    return {"config": config, "scale": scale, "episodes": episodes, "seed": seed, "times": times,
            "horizon": horizon, "hold": hold, "gamma": gamma, "models": models, **ranking_summary(rows, models),
            "rows": rows}


def buffer_transitions(buf, transitions: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The first ``transitions`` stored in an sb3 replay buffer ``buf`` (its arrays are ``(steps,
    n_envs, ...)``; a full buffer has wrapped at ``pos``), oldest first, the envs of one step side by
    side: ``(observations, actions, rewards)`` as float32. Pure."""
    steps = np.arange(buf.buffer_size if buf.full else buf.pos)
    if buf.full:
        steps = np.roll(steps, -buf.pos)

    def first(a):
        return a[steps].reshape(len(steps) * buf.n_envs, *a.shape[2:])[:transitions].astype(np.float32)
    return first(buf.observations), first(buf.actions), first(buf.rewards)


def fit_reward(buffer_path: str, transitions: int, steps: int = 10_000, seed: int = 0) -> list[dict[str, Any]]:
    """``--fit``: the two regressions of the step's reward on (observation, correction); their test RMSE
    and rankings (see the module's docstring)."""
    import pickle

    import torch as th

    from at_suite.envs.observation import waypoint_observation_spec

    with open(buffer_path, "rb") as f:  # a run's own buffer (a pickle: only open your own files)
        buf = pickle.load(f)
    obs, act, rew = buffer_transitions(buf, transitions)
    if act.shape[-1] != 6:
        raise SystemExit(f"{buffer_path}: expected a residual run's buffer (6-D corrections), got actions of "
                         f"shape {act.shape[1:]}")
    if len(obs) < 10:
        raise SystemExit(f"{buffer_path}: {len(obs)} transitions stored; --fit needs at least 10")
    spec = waypoint_observation_spec(7, observation="full", orientation_repr="rot6d")
    if obs.shape[1] != spec.size:
        raise SystemExit(f"{buffer_path}: observations of size {obs.shape[1]}; --fit reads WaypointReach's "
                         f"full rot6d observation ({spec.size})")
    base = ServoPolicy(spec).action(obs)
    g = np.random.default_rng(seed)
    th.manual_seed(seed)
    order = g.permutation(len(obs))
    fit, test = order[: int(0.8 * len(order))], order[int(0.8 * len(order)):]
    o, a, r = th.as_tensor(obs), th.as_tensor(act), th.as_tensor(rew)

    def body(n_in):
        return th.nn.Sequential(th.nn.Linear(n_in, 256), th.nn.ReLU(), th.nn.Linear(256, 256), th.nn.ReLU())

    class Plain(th.nn.Module):
        def __init__(self):
            super().__init__()
            self.net = th.nn.Sequential(body(obs.shape[1] + 6), th.nn.Linear(256, 1))

        def forward(self, o, a):
            return self.net(th.cat([o, a], 1))[:, 0]

    class LinearInCorrection(th.nn.Module):
        def __init__(self):
            super().__init__()
            self.body, self.v, self.w = body(obs.shape[1]), th.nn.Linear(256, 1), th.nn.Linear(256, 6)

        def forward(self, o, a):
            h = self.body(o)
            return self.v(h)[:, 0] + (self.w(h) * a).sum(1)

    rows = []
    for name, net in (("critic-shaped", Plain()), ("linear in the correction", LinearInCorrection())):
        opt = th.optim.Adam(net.parameters(), lr=3e-4)
        for _ in range(steps):
            i = th.as_tensor(g.choice(fit, 256))
            loss = ((net(o[i], a[i]) - r[i]) ** 2).mean()
            opt.zero_grad()
            loss.backward()
            opt.step()
        row: dict[str, Any] = {"model": name}
        with th.no_grad():
            t = th.as_tensor(test)
            row["test_rmse"] = float(((net(o[t], a[t]) - r[t]) ** 2).mean().sqrt())
            for part in _PARTS:
                unit = part_correction(base, part, 1.0).astype(np.float32)
                has = np.abs(unit).sum(1) > 0
                d = (net(o, th.as_tensor(unit)) - net(o, th.as_tensor(-unit))).numpy()[has]
                row[part] = {"plus_above_minus": float(np.mean(d > 0)) if has.any() else float("nan"),
                             "mean_difference": float(d.mean()) if has.any() else float("nan")}
        rows.append(row)
    return rows


def damping(config: str, ks: list[float], scale: float | None, episodes: int, seed: int) -> list[dict[str, Any]]:
    from at_suite.agents.config import load_config

    cfg = load_config(config)
    scale = cfg.residual.scale if scale is None else scale
    env = make_gymnasium_env(cfg.env, **cfg.env_construction_kwargs())
    servo = ServoPolicy(env.observation_spec)
    gamma = float(cfg.hyperparameters["gamma"])
    out = []
    try:
        for k in ks:
            def act(obs, _t, k=k):
                b = servo.action(obs)
                return residual_action(b, opposing_correction(b, k), scale).astype(np.float32)
            rows = _episodes(env, act, episodes, seed, gamma, cfg.residual.hold)
            out.append({"k": k, "scale": scale, "success": float(np.mean([r[0] for r in rows])),
                        "return": float(np.mean([r[1] for r in rows])),
                        "discounted_return": float(np.mean([r[2] for r in rows]))})
    finally:
        env.close()
    return out


def critic_values(model: str, episodes: int, seed: int) -> dict[str, Any]:
    from at_suite.agents.checkpoints import model_data
    from at_suite.agents.policies import read_meta

    meta = read_meta(model)
    env = make_gymnasium_env(meta["env"], **meta["env_kwargs"], reward_config=meta["reward"])
    values: list[float] = []
    gains: list[float] = []
    try:
        policy = _residual_model(model, env)
        net = policy.model.policy

        def record(obs, t, _base, correction):
            if t:
                return
            q = _min_q(net.critic, obs, np.asarray(correction))
            values.append(q)
            gains.append(q - _min_q(net.critic, obs, np.zeros(len(correction))))

        rows = _episodes(env, _act(policy, ServoPolicy(env.observation_spec), record), episodes, seed,
                         gamma=float(model_data(model)["gamma"]), hold=policy.hold)
    finally:
        env.close()
    return {"value": float(np.mean(values)), "gain_over_servo": float(np.mean(gains)),
            "discounted_return": float(np.mean([r[2] for r in rows])),
            "success": float(np.mean([r[0] for r in rows]))}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("models", nargs="*", help="residual model zips")
    parser.add_argument("--episodes", type=int, default=8)
    parser.add_argument("--seed", type=int, default=10000)
    parser.add_argument("--critic", action="store_true", help="also the critics' value against the return")
    parser.add_argument("--damping", type=float, nargs="+", help="the servo with a fixed opposing correction")
    parser.add_argument("--config", default="configs/waypoint_rl_residual_small.yaml",
                        help="with --damping or --one-step: the training config whose env, reward, gamma, "
                             "scale and hold to use")
    parser.add_argument("--scale", type=float, default=None,
                        help="with --damping or --one-step: the correction's scale (default: the config's)")
    parser.add_argument("--one-step", action="store_true",
                        help="one decision of a correction along or against the servo: its true effect and "
                             "the critics' ranking")
    parser.add_argument("--times", type=int, nargs="+", default=[3, 10, 25, 60, 120],
                        help="with --one-step: the steps of each episode where the correction is applied")
    parser.add_argument("--horizon", type=int, default=60, help="with --one-step: the return's steps")
    parser.add_argument("--fit", metavar="BUFFER", help="regressions of the step's reward on a residual run's buffer")
    parser.add_argument("--transitions", type=int, default=8200, help="with --fit: the first N transitions")
    parser.add_argument("--json", help="write the rows here")
    args = parser.parse_args(argv)
    if args.fit:
        rows = fit_reward(args.fit, args.transitions)
        print("| regression | test RMSE | translation: + above - | mean (+) - (-) | rotation: + above - | mean (+) - (-) |")
        print("|---|---|---|---|---|---|")
        for row in rows:
            t, r = row["translation"], row["rotation"]
            print(f"| {row['model']} | {row['test_rmse']:.3f} | {100 * t['plus_above_minus']:.0f}% | "
                  f"{t['mean_difference']:+.4f} | {100 * r['plus_above_minus']:.0f}% | {r['mean_difference']:+.4f} |")
        if args.json:
            write_json_atomic(args.json, {"buffer": args.fit, "transitions": args.transitions, "rows": rows})
        return 0
    if args.one_step:
        result = one_step(args.config, args.models, args.scale, args.episodes, args.seed, args.times, args.horizon)
        names = [f"critics of {m}" for m in args.models]
        print(f"| variant | the decision's reward ({result['hold']} step(s)) | return over {args.horizon} steps "
              f"(gamma {result['gamma']} per decision) | "
              + " | ".join(names) + " |")
        print("|---|---|---|" + "---|" * len(names))
        for v, row in result["variants"].items():
            print(f"| {v} | {row['reward']:+.4f} | {row['return']:+.3f} | "
                  + " | ".join(f"{row['critic'][m]:+.3f}" for m in args.models) + " |")
        print("\n| input | + above -: the decision's reward | return | " + " | ".join(names) + " |")
        print("|---|---|---|" + "---|" * len(names))
        for part, row in result["ranking"].items():
            print(f"| {part} | {100 * row['reward']:.0f}% | {100 * row['return']:.0f}% | "
                  + " | ".join(f"{100 * row['critic'][m]:.0f}%" for m in args.models) + " |")
        if args.json:
            write_json_atomic(args.json, result)
        return 0
    if args.damping:
        print("| K (correction -K along the servo's inputs) | success | return | discounted return |")
        print("|---|---|---|---|")
        rows = damping(args.config, args.damping, args.scale, args.episodes, args.seed)
        for row in rows:
            print(f"| {row['k']} | {100 * row['success']:.0f}% | {row['return']:.0f} | {row['discounted_return']:.1f} |")
        if args.json:
            write_json_atomic(args.json, {"config": args.config, "episodes": args.episodes, "seed": args.seed,
                                          "damping": rows})
        return 0
    if not args.models:
        parser.error("give residual model zips, or --damping, --one-step or --fit")
    print("| model | scale | success | cos(servo, correction) translation | rotation | size translation | rotation |")
    print("|---|---|---|---|---|---|---|")
    rows = []
    for model in args.models:
        row = measure(model, args.episodes, args.seed)
        rows.append(row)
        t, r = row["translation"], row["rotation"]
        print(f"| {model} | {row['scale']} | {100 * row['success']:.0f}% | {t['cosine']:.2f} | {r['cosine']:.2f} | "
              f"{t['size']:.3f} | {r['size']:.3f} |", flush=True)
    if args.critic:
        print("\n| model | critics' value of the first state (min) | its value above the servo's (correction 0) | "
              "discounted return earned | success (training distribution) |")
        print("|---|---|---|---|---|")
        for row in rows:
            row["critic"] = critic_values(row["model"], args.episodes, args.seed)
            c = row["critic"]
            print(f"| {row['model']} | {c['value']:.1f} | {c['gain_over_servo']:+.1f} | {c['discounted_return']:.1f} | "
                  f"{100 * c['success']:.0f}% |", flush=True)
    if args.json:
        write_json_atomic(args.json, {"episodes": args.episodes, "seed": args.seed, "rows": rows})
    return 0


if __name__ == "__main__":
    sys.exit(main())
