"""SAC training throughput: at_suite's pipeline vs the naive robosuite pipeline, side by side.

* ours: WaypointReach through at_suite's GymnasiumEnv (fast control path), ``n_envs`` (default 2)
  SubprocVecEnv workers, ``train_freq 1`` per vector step, gradient steps overlapped with the
  workers' env steps (``at_suite.agents.overlap``, as ``at-suite train`` does), and without;
* naive: the same WaypointReach with ``fast_control=False`` wrapped in robosuite's ``GymWrapper``
  (``keys=["at-state"]``), one DummyVecEnv env, ``train_freq 2``.

Both do one gradient step per 2 transitions with the same SAC hyperparameters (configs/waypoint_agent.yaml,
``learning_starts`` overridden); the rate is measured over the ``--steps`` transitions after
``learning_starts`` (the part that dominates a real run). Prints steps/s for each and the ratio.

    python benchmarks/train_throughput.py [--steps 3000] [--learning-starts 500] [--n-envs 2]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _ours(n_envs: int, env_kwargs: dict):
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    from at_suite.envs.gymnasium_env import make_gymnasium_env

    fns = [lambda: make_gymnasium_env("WaypointReach", **env_kwargs) for _ in range(n_envs)]
    return SubprocVecEnv(fns) if n_envs > 1 else DummyVecEnv(fns)


def _naive(env_kwargs: dict):
    from robosuite.wrappers import GymWrapper
    from stable_baselines3.common.vec_env import DummyVecEnv

    from at_suite.envs import WaypointReach

    def make():
        env = WaypointReach("Panda", fast_control=False, has_renderer=False, has_offscreen_renderer=False,
                            **env_kwargs)
        env.reward_scale = 1.0  # GymWrapper reads it for reward_range (stock robosuite envs have one)
        return GymWrapper(env, keys=["at-state"])
    return DummyVecEnv([make])


def measure(venv, hyper: dict, learning_starts: int, steps: int, overlap: bool = False, seed: int = 0) -> float:
    """Transitions per second of ``SAC.learn`` over ``steps`` transitions after ``learning_starts``
    (``overlap``: at_suite's :class:`~at_suite.agents.overlap.OverlappedSAC` with ``overlap=True``)."""
    from stable_baselines3 import SAC
    from stable_baselines3.common.callbacks import BaseCallback

    from at_suite.agents.overlap import OverlappedSAC

    marks: dict[str, float] = {}

    class Clock(BaseCallback):
        def _on_step(self) -> bool:
            if "start" not in marks and self.num_timesteps >= learning_starts:
                marks["start"], marks["n0"] = time.perf_counter(), self.num_timesteps
            return True

    kwargs = {"overlap": True} if overlap else {}
    cls = OverlappedSAC if overlap else SAC
    model = cls("MlpPolicy", venv, seed=seed, device="cpu", verbose=0, **{**hyper, "learning_starts": learning_starts},
                **kwargs)
    model.learn(total_timesteps=learning_starts + steps, callback=Clock())
    elapsed = time.perf_counter() - marks["start"]
    n = model.num_timesteps - marks["n0"]
    venv.close()
    return n / elapsed


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=3000, help="measured transitions after learning_starts")
    ap.add_argument("--learning-starts", type=int, default=500)
    ap.add_argument("--n-envs", type=int, default=2)
    ap.add_argument("--config", default=str(ROOT / "configs" / "waypoint_agent.yaml"))
    ap.add_argument("--threads", type=int, default=1, help="torch threads of the learner, the same for both")
    args = ap.parse_args()

    import torch

    from at_suite.agents.config import load_config

    cfg = load_config(args.config)
    hyper = dict(cfg.hyperparameters)
    env_kwargs = cfg.env_construction_kwargs()
    torch.set_num_threads(args.threads)  # the same for both pipelines

    ours_hyper = {**hyper, "train_freq": max(1, 2 // args.n_envs), "gradient_steps": 1}
    naive_hyper = {**hyper, "train_freq": 2, "gradient_steps": 1}
    fused = {**ours_hyper, "policy_kwargs": {**ours_hyper["policy_kwargs"], "optimizer_kwargs": {"fused": True}}}
    rates = {}
    for name, make, hp, overlap in [
        ("ours (GymnasiumEnv, fast control, SubprocVecEnv, overlapped)", lambda: _ours(args.n_envs, env_kwargs), ours_hyper, True),
        ("ours, same, fused Adam", lambda: _ours(args.n_envs, env_kwargs), fused, True),
        ("ours without overlap", lambda: _ours(args.n_envs, env_kwargs), ours_hyper, False),
        ("naive (GymWrapper, stock control, 1 env)", lambda: _naive(env_kwargs), naive_hyper, False),
    ]:
        rates[name] = measure(make(), hp, args.learning_starts, args.steps, overlap=overlap)
        print(f"{name:64s} {rates[name]:7.1f} steps/s", flush=True)
    naive = rates["naive (GymWrapper, stock control, 1 env)"]
    for name, rate in rates.items():
        print(f"{name:64s} {rate / naive:5.2f}x naive")
    print(f"({args.steps} SAC steps after learning_starts {args.learning_starts}, n_envs {args.n_envs}, "
          f"batch {hyper['batch_size']}, net {hyper['policy_kwargs']['net_arch']}, 1 gradient step per 2 transitions)")


if __name__ == "__main__":
    main()
