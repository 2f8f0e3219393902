"""Train a waypoint agent with stable-baselines3: ``at-suite train --config FILE``.

A run directory holds::

    run.json                      command, resolved config, versions, seed, steps, wall time, final evaluation
    config.json                   the resolved config (what --resume reads)
    final_model.zip (+ .meta.json, + .replay_buffer.pkl for off-policy algorithms)
    best_model.zip  (+ .meta.json) best periodic evaluation on held-out seeds
    checkpoints/step_<N>.zip (+ .meta.json; the latest also has step_<N>.replay_buffer.pkl)
    evaluations.json              one entry per periodic evaluation (step, success rate, return, errors)
    monitor/<i>.monitor.csv       per-env training episodes (sb3 Monitor)
    tb/                           TensorBoard logs

Every model file is written to a temporary name in its folder and renamed into place (the zip, then
the replay buffer, then the sidecar meta: each is atomic, the three together are not, so resume reads
the step count from the zip itself). A
KeyboardInterrupt (Ctrl-C) stops training, saves a usable ``final_model.zip`` (and the replay
buffer), records ``"interrupted": true`` in ``run.json`` and returns normally.

Training into a directory that already holds a run (``run.json`` or a model zip) is refused unless
it is the directory being resumed.

Seeds: evaluation uses ``eval.seed, eval.seed + 1, ...`` (kept below :data:`EVAL_SEED_LIMIT`); training
env ``i`` of a run seeded ``s`` starts from ``TRAIN_SEED_STRIDE * (s + 1) + steps_before + i``, so the
two never overlap.
"""

from __future__ import annotations

import contextlib
import os
import platform
import re
import signal
import sys
import time
import zipfile
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from ..envs import OBSERVATIONS
from .config import EVAL_SEED_LIMIT, ConfigError, TrainConfig, load_config
from .evaluation import evaluate, write_json_atomic
from .algorithms import algorithm_class
from .policies import meta_path
from .servo import ServoPolicy

__all__ = ["train", "latest_model", "versions", "save_model_atomic", "train_seed", "model_num_timesteps",
           "TRAIN_SEED_STRIDE"]

TRAIN_SEED_STRIDE = EVAL_SEED_LIMIT
"""Env ``i`` of a run seeded ``s`` resumed at step ``n`` starts from seed ``TRAIN_SEED_STRIDE * (s + 1) + n + i``:
at or above ``TRAIN_SEED_STRIDE``, where evaluation seeds (``< EVAL_SEED_LIMIT``) never are."""


def train_seed(seed: int, steps_before: int = 0) -> int:
    """Base seed of a run's training envs (env ``i`` gets ``+ i``); disjoint from every evaluation seed."""
    return TRAIN_SEED_STRIDE * (int(seed) + 1) + int(steps_before)

_VERSION_PACKAGES = ("at_suite", "robosuite", "mujoco", "stable_baselines3", "torch", "numpy", "gymnasium")


def versions() -> dict[str, str | None]:
    """Versions of the packages a run depends on, and Python's."""
    from importlib.metadata import PackageNotFoundError, version

    out: dict[str, str | None] = {}
    for name in _VERSION_PACKAGES:
        try:
            out[name] = version(name.replace("_", "-")) if name != "at_suite" else version("at_suite")
        except PackageNotFoundError:
            try:
                out[name] = version(name)
            except PackageNotFoundError:
                out[name] = None
    out["python"] = platform.python_version()
    return out


# ------------------------------------------------------------------------------------------ saving

def _meta(config: TrainConfig, layout: list, num_timesteps: int) -> dict[str, Any]:
    return {
        "algorithm": config.algorithm,
        "env": config.env,
        "observation_layout": layout,
        "observation_kwargs": {"orientation_repr": config.env_kwargs.get("orientation_repr", "rot6d"),
                               "observation": config.env_kwargs.get("observation", OBSERVATIONS[0])},
        "num_timesteps": int(num_timesteps),
        "env_kwargs": config.to_dict()["env_kwargs"],
        "reward": config.reward.to_dict(),
    }


def _write_then_rename(write: Callable[[str], None], path: Path, tmp: Path) -> None:
    """``write(tmp)`` then rename onto ``path``: readers see the old file or the new one, never half."""
    try:
        write(str(tmp))
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def save_model_atomic(model, path: Path, meta: dict[str, Any] | None = None, replay_buffer: bool = False) -> None:
    """Save ``model`` to ``path`` (a ``.zip``) through a temporary file; optionally its sidecar and replay buffer.

    The zip, the replay buffer and the meta are each replaced atomically, in that order, but not
    together: after an interruption between them the meta (or buffer) may be one save behind the zip.
    Readers that need the step count use :func:`model_num_timesteps` (the zip's own), not the meta.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    stem = path.name[:-4] if path.name.endswith(".zip") else path.name
    _write_then_rename(model.save, path, path.with_name(f".{stem}.tmp.zip"))
    if replay_buffer and getattr(model, "replay_buffer", None) is not None:
        _write_then_rename(model.save_replay_buffer, path.with_name(f"{stem}.replay_buffer.pkl"),
                           path.with_name(f".{stem}.tmp.pkl"))
    if meta is not None:
        write_json_atomic(meta_path(path), meta)


def _replay_buffer_path(model_path: Path) -> Path:
    return model_path.with_name(model_path.name[:-4] + ".replay_buffer.pkl")


def model_num_timesteps(model_path: str | Path) -> int:
    """The ``num_timesteps`` stored in an sb3 model zip itself (what ``cls.load(...).num_timesteps`` gives),
    read without loading the networks. Raises :class:`ConfigError` for a file that is not an sb3 zip."""
    import json

    try:
        with zipfile.ZipFile(model_path) as z:
            data = json.loads(z.read("data"))
        return int(data["num_timesteps"])
    except (OSError, KeyError, ValueError, TypeError, zipfile.BadZipFile) as e:
        raise ConfigError(f"resume: {model_path} is not a readable stable-baselines3 model ({e})") from None


def latest_model(run_dir: str | Path) -> Path | None:
    """The model of ``run_dir`` with the most timesteps: ``final_model.zip`` or a checkpoint (the final
    model's step count is read from its zip, not its possibly stale sidecar meta)."""
    run_dir = Path(run_dir)
    candidates = []
    final = run_dir / "final_model.zip"
    if final.is_file():
        candidates.append((model_num_timesteps(final), 1, final))
    for p in (run_dir / "checkpoints").glob("step_*.zip"):
        m = re.fullmatch(r"step_(\d+)\.zip", p.name)
        if m:
            candidates.append((int(m.group(1)), 0, p))
    if not candidates:
        return None
    return max(candidates)[2]


# ------------------------------------------------------------------------------------------ envs

def _env_factory(env_name: str, env_kwargs: dict[str, Any], monitor_file: str | None, append: bool,
                 in_subprocess: bool) -> Callable[[], Any]:
    def make():
        if in_subprocess:  # Ctrl-C goes to the trainer only; it closes the workers
            signal.signal(signal.SIGINT, signal.SIG_IGN)
        from stable_baselines3.common.monitor import Monitor

        from ..envs.gymnasium_env import make_gymnasium_env

        env = make_gymnasium_env(env_name, **env_kwargs)
        keep = append and monitor_file is not None and os.path.isfile(f"{monitor_file}.{Monitor.EXT}")
        return Monitor(env, filename=monitor_file, info_keywords=("is_success",), override_existing=not keep)
    return make


def _make_vec_env(config: TrainConfig, out_dir: Path, seed: int, append: bool):
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    (out_dir / "monitor").mkdir(parents=True, exist_ok=True)
    sub = config.n_envs > 1
    fns = [_env_factory(config.env, config.env_construction_kwargs(), str(out_dir / "monitor" / str(i)), append, sub)
           for i in range(config.n_envs)]
    venv = SubprocVecEnv(fns, start_method="forkserver" if sys.platform != "win32" else "spawn") if sub \
        else DummyVecEnv(fns)
    venv.seed(seed)
    return venv


# ------------------------------------------------------------------------------------------ callbacks

def _callbacks(config: TrainConfig, out_dir: Path, eval_env, layout: list, evaluations: list, state: dict):
    from stable_baselines3.common.callbacks import BaseCallback

    class Periodic(BaseCallback):
        """Evaluation on held-out seeds (best_model.zip) and checkpoints, on step-count crossings."""

        def _init_callback(self) -> None:
            n = self.model.num_timesteps
            ev, ck = config.eval.every_steps, config.checkpoint_every_steps
            self.next_eval = (n // ev + 1) * ev if ev > 0 else None
            self.next_ckpt = (n // ck + 1) * ck if ck > 0 else None

        def _on_step(self) -> bool:
            n = self.model.num_timesteps
            state["steps"] = n
            if self.next_eval is not None and n >= self.next_eval:
                self.next_eval = (n // config.eval.every_steps + 1) * config.eval.every_steps
                _evaluate_and_record(self.model, config, out_dir, eval_env, layout, evaluations, state,
                                     logger=self.logger)
            if self.next_ckpt is not None and n >= self.next_ckpt:
                self.next_ckpt = (n // config.checkpoint_every_steps + 1) * config.checkpoint_every_steps
                _checkpoint(self.model, config, out_dir, layout)
                _record_progress(out_dir, state)
            return True

    return Periodic()


def _score(summary: dict[str, Any]) -> tuple[float, float]:
    return (summary["success_rate"], summary["return_mean"])


def _evaluate_and_record(model, config: TrainConfig, out_dir: Path, eval_env, layout: list, evaluations: list,
                         state: dict, logger=None) -> dict[str, Any]:
    n = int(model.num_timesteps)
    result = evaluate(eval_env, model, episodes=config.eval.episodes, seed=config.eval.seed, env_name=config.env,
                      policy_name=f"step_{n}", progress=False)
    d = result.to_dict()
    d.pop("per_episode")
    # "wall_time": training time so far; the evaluation's own duration is "eval_wall_time"
    entry = {"step": n, **d, "eval_wall_time": d["wall_time"],
             "wall_time": time.time() - state["t0"] + state.get("wall_before", 0.0)}
    evaluations.append(entry)
    write_json_atomic(out_dir / "evaluations.json", evaluations)
    if logger is not None:
        logger.record("eval/success_rate", d["success_rate"])
        logger.record("eval/return_mean", d["return_mean"])
        logger.record("eval/final_position_error_median", d["final_position_error_median"])
        logger.record("eval/final_orientation_error_median", d["final_orientation_error_median"])
    best = state.get("best")
    if best is None or _score(d) > best:
        state["best"] = _score(d)
        save_model_atomic(model, out_dir / "best_model.zip", {**_meta(config, layout, n), "evaluation": d})
    return d


def _record_progress(out_dir: Path, state: dict) -> None:
    """Steps and wall time so far into run.json, so that a killed run (no Ctrl-C) resumes with its totals."""
    run = state.get("run")
    if run is not None:
        run["steps_done"] = int(state["steps"])
        run["wall_time"] = state["wall_before"] + time.time() - state["t0"]
        write_json_atomic(out_dir / "run.json", run)


def _checkpoint(model, config: TrainConfig, out_dir: Path, layout: list) -> None:
    n = int(model.num_timesteps)
    path = out_dir / "checkpoints" / f"step_{n}.zip"
    save_model_atomic(model, path, _meta(config, layout, n), replay_buffer=config.off_policy)
    # keep only the latest checkpoint's replay buffer (each can be hundreds of MB)
    for old in (out_dir / "checkpoints").glob("step_*.replay_buffer.pkl"):
        if old.name != f"step_{n}.replay_buffer.pkl":
            old.unlink(missing_ok=True)


# ------------------------------------------------------------------------------------------ train

def _holds_run(d: Path) -> bool:
    if not d.is_dir():
        return False
    return (d / "run.json").exists() or any(d.glob("*.zip")) or any((d / "checkpoints").glob("*.zip"))


def _check_out_dir(out_dir: Path, resume: str | Path | None) -> None:
    """Refuse to mix a new run's best/checkpoint files with an old run's."""
    if not _holds_run(out_dir):
        return
    if resume is not None and Path(resume).resolve() == out_dir.resolve():
        return
    if resume is None:
        hint = f"pass --resume {out_dir} to continue it, or a new --out directory"
    else:
        hint = f"pass a new --out directory (or --out {resume} to continue the resumed run in place)"
    raise ConfigError(f"out: {out_dir} already holds a training run (run.json or model zips); {hint}")


@contextlib.contextmanager
def _stop_signals_interrupt():
    """SIGINT and SIGTERM stop training like Ctrl-C (final model saved), also for background jobs.

    A shell starts background jobs with SIGINT ignored, and Python then never raises
    KeyboardInterrupt; schedulers stop jobs with SIGTERM. Only in the main thread (signals need it).
    """
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def stop(signum, frame):
        raise KeyboardInterrupt(signal.Signals(signum).name)

    previous = {s: signal.signal(s, stop) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)


def _set_threads(n_envs: int) -> None:
    import torch

    cores = os.cpu_count() or 1
    if n_envs > 1:
        torch.set_num_threads(max(1, cores - n_envs))


def train(config: TrainConfig | str | Path | dict, out_dir: str | Path, steps: int | None = None,
          seed: int | None = None, resume: str | Path | None = None, progress: bool = True,
          callbacks: Sequence[Any] = (), command: Sequence[str] | None = None) -> Path:
    """Train per ``config`` into ``out_dir``; returns ``out_dir``.

    ``steps`` overrides ``total_steps`` (the total, counting resumed steps); ``seed`` overrides the
    config's seed. ``resume`` is a run directory: its latest model (final or checkpoint) and replay
    buffer are loaded and training continues to the total. The resumed step count is the model
    zip's own ``num_timesteps`` (sb3's ``model.num_timesteps`` after loading), never the sidecar meta,
    which an interruption during :func:`save_model_atomic` can leave one save behind. ``callbacks``
    are extra sb3 callbacks (tests use one to simulate Ctrl-C).

    Raises :class:`ConfigError` when ``out_dir`` already holds a run (``run.json`` or a model zip)
    and is not the directory being resumed: pass ``resume`` or a new ``out_dir``.
    """
    config = load_config(config)
    if steps is not None:
        config = config.replace(total_steps=int(steps))
    if seed is not None:
        config = config.replace(seed=int(seed))
    out_dir = Path(out_dir)
    _check_out_dir(out_dir, resume)
    out_dir.mkdir(parents=True, exist_ok=True)

    from .guidance import attach_guide, guided
    from .overlap import OverlapVecEnv, overlapped, wrap_for_overlap

    cls = algorithm_class(config.algorithm)
    if config.guide.steps:
        cls = guided(cls)
    overlap = config.overlap and config.off_policy and config.n_envs > 1
    if overlap:  # outermost, so that the gradient steps it runs ahead include the cloning steps
        cls = overlapped(cls)
    resume_from = None
    done_before = 0
    wall_before = 0.0
    evaluations: list[dict[str, Any]] = []
    if resume is not None:
        resume = Path(resume)
        resume_from = latest_model(resume)
        if resume_from is None:
            raise ConfigError(f"resume: no final_model.zip or checkpoints/step_*.zip in {resume}")
        done_before = model_num_timesteps(resume_from)  # the zip's own count: the meta may be stale
        if done_before >= config.total_steps:
            raise ConfigError(f"resume: {resume_from} already has {done_before} steps; pass a total --steps above it")
        import json

        if (resume / "evaluations.json").is_file():
            evaluations = json.loads((resume / "evaluations.json").read_text())
        if (resume / "run.json").is_file():
            wall_before = float(json.loads((resume / "run.json").read_text()).get("wall_time", 0.0))

    from ..envs.gymnasium_env import make_gymnasium_env

    _set_threads(config.n_envs)
    eval_env = make_gymnasium_env(config.env, **config.env_construction_kwargs())
    layout = eval_env.observation_spec.to_list()
    state: dict[str, Any] = {"t0": time.time(), "steps": done_before, "wall_before": wall_before}
    if evaluations:
        state["best"] = max(_score(e) for e in evaluations)
    base_seed = train_seed(config.seed, done_before)  # a resumed run does not replay its episodes
    run = {
        "command": list(command) if command is not None else list(sys.argv),
        "config": config.to_dict(),
        "versions": versions(),
        "seed": config.seed,
        "algorithm": config.algorithm,
        "observation_layout": layout,
        "resumed_from": str(resume_from) if resume_from is not None else None,
        "steps_before": done_before,
        "steps_done": done_before,
        "total_steps": config.total_steps,
        "wall_time": wall_before,
        "finished": False,
        "interrupted": False,
        "final_evaluation": None,
    }
    write_json_atomic(out_dir / "config.json", config.to_dict())
    write_json_atomic(out_dir / "run.json", run)
    state["run"] = run

    venv = _make_vec_env(config, out_dir, base_seed, append=resume is not None and Path(resume) == out_dir)
    if overlap:
        venv = wrap_for_overlap(venv)
    interrupted = False
    model = None
    try:
        if resume_from is not None:
            model = cls.load(str(resume_from), env=venv, device="cpu", tensorboard_log=str(out_dir / "tb"))
            if int(model.num_timesteps) != done_before:  # cannot happen for an sb3 zip; be safe anyway
                done_before = run["steps_before"] = int(model.num_timesteps)
                base_seed = train_seed(config.seed, done_before)
            rb = _replay_buffer_path(resume_from)
            if config.off_policy:
                if rb.is_file():
                    model.load_replay_buffer(str(rb))
                    run["replay_buffer_loaded"] = True
                else:
                    run["replay_buffer_loaded"] = False
        else:
            model = cls("MlpPolicy", venv, seed=config.seed, device="cpu", verbose=0,
                        tensorboard_log=str(out_dir / "tb"), **config.to_dict()["hyperparameters"])
        if isinstance(venv, OverlapVecEnv):
            venv.attach(model)
        if config.guide.steps:
            servo = ServoPolicy(eval_env.observation_spec)
            attach_guide(model, lambda obs: servo.predict(obs)[0], config.guide.steps, config.guide.noise, base_seed,
                         bc_learning_rate=config.guide.bc_learning_rate,
                         advantage_beta=config.guide.advantage_beta, bc_alpha=config.guide.bc_alpha,
                         labels=config.guide.labels, after=config.guide.after,
                         actor_learning_rate=config.guide.actor_learning_rate)
        # sb3 seeds the VecEnv with the model's seed (seed + i) when it builds or loads a model: seed it
        # again so that training episodes use the seeds disjoint from evaluation's
        venv.seed(base_seed)
        cb = [_callbacks(config, out_dir, eval_env, layout, evaluations, state), *callbacks]
        try:
            with _stop_signals_interrupt():
                model.learn(total_timesteps=config.total_steps - model.num_timesteps, callback=cb,
                            reset_num_timesteps=resume_from is None, progress_bar=progress, tb_log_name="run")
        except KeyboardInterrupt:
            interrupted = True
        save_model_atomic(model, out_dir / "final_model.zip", _meta(config, layout, model.num_timesteps),
                          replay_buffer=config.off_policy)
        if not interrupted:
            if evaluations and evaluations[-1]["step"] == model.num_timesteps:
                d = {k: v for k, v in evaluations[-1].items() if k not in ("step", "wall_time")}
            else:
                d = _evaluate_and_record(model, config, out_dir, eval_env, layout, evaluations, state)
            run["final_evaluation"] = d
    finally:
        try:
            venv.close()
        except Exception:  # workers may already be gone after Ctrl-C
            pass
        eval_env.close()
        run["steps_done"] = int(model.num_timesteps) if model is not None else done_before
        run["wall_time"] = wall_before + time.time() - state["t0"]
        run["interrupted"] = interrupted
        run["finished"] = model is not None and not interrupted and model.num_timesteps >= config.total_steps
        if run["final_evaluation"] is None and evaluations:
            run["last_evaluation"] = evaluations[-1]
        write_json_atomic(out_dir / "run.json", run)
    return out_dir
