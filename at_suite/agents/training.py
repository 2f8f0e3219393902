"""Train a waypoint agent with stable-baselines3: ``at-suite train --config FILE``.

A run directory holds::

    run.json                      command, resolved config, versions, seed, steps, wall time, resumes, final evaluation
    config.json                   the resolved config (what --resume reads and compares against)
    final_model.zip (+ .meta.json, + .manifest.json, + .replay_buffer.pkl for off-policy algorithms)
    best_model.zip  (+ .meta.json, + .manifest.json) best periodic evaluation on held-out seeds
    checkpoints/step_<N>.zip (+ .meta.json, + .manifest.json; the latest also has step_<N>.replay_buffer.pkl)
    evaluations.json              one entry per periodic evaluation (step, success rate, return, errors)
    monitor/<i>.monitor.csv       per-env training episodes (sb3 Monitor)
    tb/                           TensorBoard logs
    .lock                         while a process trains in it (holds its PID; :mod:`.run_dir`)

Each model is saved as one unit (:func:`~.checkpoints.save_unit`): its manifest, written last, lists
the zip's and the replay buffer's sizes and SHA-256. A resume continues from the newest complete
unit, checked against its manifest first; a damaged file is reported by name with the newest intact
checkpoint. A KeyboardInterrupt (Ctrl-C, SIGINT, SIGTERM) stops training, saves a usable
``final_model.zip`` (and the replay buffer), records ``"interrupted": true`` in ``run.json`` and
returns normally; a SIGKILL leaves the last checkpoint, from which ``--resume`` goes on (dropping the
Monitor rows and evaluations past it).

Training into a directory that already holds a run (``run.json`` or a model zip) is refused unless
it is the directory being resumed, or ``restart`` clears it first. A resume may change only
:data:`~.run_dir.RESUMABLE_FIELDS` of the config; each resume is recorded under ``resumes`` in ``run.json``.

Seeds: evaluation uses ``eval.seed, eval.seed + 1, ...`` (kept below :data:`EVAL_SEED_LIMIT`); training
env ``i`` of a run seeded ``s`` starts from ``TRAIN_SEED_STRIDE * (s + 1) + steps_before + i``, so the
two never overlap.
"""

from __future__ import annotations

import contextlib
import json
import os
import platform
import signal
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..envs import ObservationSpec, env_class
from ..envs.goal import GoalConditionedPolicy, goal_layout
from ..errors import ConfigError
from ..interrupts import stop_signals_interrupt
from .algorithms import algorithm_class
from .checkpoints import (CheckpointDamaged, Unit, checkpoint_path, complete_units, drop_replay_buffer,
                          has_manifests, latest_model, manifest_path, model_num_timesteps,
                          replay_buffer_path, save_unit)
from .config import EVAL_SEED_LIMIT, TrainConfig, load_config
from .her import GoalReplayBuffer, HerConfig
from .evaluation import EVAL_WALL_TIME_KEY, STEP_KEY, evaluate, task_summary, write_json_atomic
from .policies import meta_path
from .recovery import RecoveryConfig, RecoveryPolicy, Stall, StallStartEnv, StallTest, find_stalls
from .residual import ResidualConfig, ResidualEnv, ResidualPolicy, zero_residual
from .run_dir import RESUMABLE_FIELDS, RUN_FILES, clear_run, config_changes, locked, remove_orphans, truncate_monitors
from .servo import ServoPolicy
from .warm_start import init_optimizers, init_weights

__all__ = ["train", "learner_class", "RunState", "ResumePoint", "versions", "save_model_atomic", "train_seed",
           "check_mix_observations", "TRAIN_SEED_STRIDE", "RUN_FORMAT"]

RUN_FORMAT = 2
"""``run.json``'s ``run_format``: 2, models saved as units with manifests (:mod:`.checkpoints`)."""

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

def save_model_atomic(model, path: Path, meta: dict[str, Any] | None = None, replay_buffer: bool = False,
                      record: dict[str, Any] | None = None) -> Unit:
    """Save ``model`` to ``path`` (a ``.zip``) as one unit with its sidecar meta and, optionally, its
    replay buffer: :func:`~.checkpoints.save_unit` (the manifest, written last, marks it complete).
    The meta gains the network's description (:func:`network_meta`), so that
    :func:`~.policies.load_policy` rebuilds the network from the meta alone."""
    meta = {**network_meta(model), **meta} if meta is not None else None
    return save_unit(model, path, meta, replay_buffer=replay_buffer, record=record)


def network_meta(model) -> dict[str, Any]:
    """The action space's bounds and, when they are plain JSON, the policy's ``policy_kwargs``."""
    space = model.action_space
    out: dict[str, Any] = {"action_space": {"low": space.low.tolist(), "high": space.high.tolist()}}
    try:
        kwargs = json.loads(json.dumps(model.policy_kwargs, allow_nan=False))
    except (TypeError, ValueError):  # e.g. an activation class: the zip's own JSON is read instead
        return out
    return {**out, "policy_kwargs": kwargs}


# ------------------------------------------------------------------------------------------ the run

def _read_json(path: Path) -> tuple[Any, str | None]:
    """``(content, None)``, ``(None, None)`` for a missing file, or ``(None, why)`` for a damaged one."""
    if not path.is_file():
        return None, None
    try:
        return json.loads(path.read_text()), None
    except json.JSONDecodeError as e:
        return None, f"invalid JSON: {e.msg}, line {e.lineno} column {e.colno}"
    except (OSError, UnicodeDecodeError) as e:
        return None, f"unreadable: {e}"


def _listing(fields: dict[str, list], limit: int = 4) -> str:
    items = [f"{k} {json.dumps(old)} -> {json.dumps(new)}" for k, (old, new) in fields.items()]
    more = f" and {len(items) - limit} more" if len(items) > limit else ""
    return ", ".join(items[:limit]) + more


@dataclass(frozen=True)
class ResumePoint:
    """Where a run starts: from scratch (the defaults), or from a resumed run's newest complete model."""

    model: Path | None = None
    """The model zip to continue (``None``: a new model)."""
    steps: int = 0
    """The model zip's own step count (its manifest's; never its sidecar meta's)."""
    wall_time: float = 0.0
    """Training wall time before this run (when the model was saved)."""
    evaluations: tuple[dict[str, Any], ...] = ()
    """The resumed run's periodic evaluations up to ``steps`` (``evaluations.json``)."""
    replay_buffer: Path | None = None
    """The replay buffer to load (``None``: none; for an off-policy run, a warning says so)."""
    resumes: tuple[dict[str, Any], ...] = ()
    """The resumed run's earlier resumes (its ``run.json``'s ``resumes``)."""
    changes: dict[str, list] = field(default_factory=dict)
    """The config fields this resume changes (only :data:`~.run_dir.RESUMABLE_FIELDS`), as ``[old, new]``."""
    warnings: tuple[str, ...] = ()
    best: tuple[float, float] | None = None
    """The score of the resumed run's ``best_model.zip`` (from its meta), if it has one."""

    @classmethod
    def of_run(cls, run_dir: str | Path, config: TrainConfig) -> ResumePoint:
        """The newest complete model of ``run_dir`` (final or checkpoint), checked against its manifest,
        and the run's records, checked before anything is written. :class:`ConfigError` when a file is
        damaged (naming it and the newest intact checkpoint), when there is nothing to resume, when the
        model already has ``config.total_steps`` (unless ``run.json`` says the run did not finish: the
        resume then only finishes it), or when ``config`` changes what defines the run."""
        run_dir = Path(run_dir)
        record, record_damage = _read_json(run_dir / "run.json")
        if record is not None and not isinstance(record, dict):
            record, record_damage = None, "not a JSON object"
        unit, model, steps, buffer = None, None, 0, None
        if has_manifests(run_dir) or (record or {}).get("run_format", 0) >= RUN_FORMAT:
            unit = _newest_intact_unit(run_dir)
            model, steps, buffer = unit.model, unit.steps, unit.replay_buffer
        else:  # a run directory written before manifests
            model = latest_model(run_dir)
            if model is None:
                raise ConfigError(f"resume: nothing to resume in {run_dir} (no final_model.zip or "
                                  f"checkpoints/step_*.zip); pass --restart to start it over")
            steps = model_num_timesteps(model)
            buffer = replay_buffer_path(model) if replay_buffer_path(model).is_file() else None
        intact = f"the newest intact checkpoint is {model} ({steps} steps)"
        evaluations, eval_damage = _read_json(run_dir / "evaluations.json")
        if eval_damage is None and evaluations is not None and not isinstance(evaluations, list):
            eval_damage = "not a JSON list"
        for name, damage in (("run.json", record_damage), ("evaluations.json", eval_damage)):
            if damage is not None:
                raise ConfigError(f"resume: {run_dir / name} is damaged ({damage}); {intact}: "
                                  f"move {name} aside to resume from it")
        unfinished = record is not None and record.get("finished") is False
        if steps > config.total_steps or (steps == config.total_steps and not unfinished):
            raise ConfigError(f"resume: {model} already has {steps} steps; pass a total --steps above it")
        changes = _resume_changes(run_dir, config)
        warnings = []
        if config.off_policy and buffer is None:
            warnings.append(f"{model} has no replay buffer: training goes on with an empty one")
        wall_time = unit.wall_time if unit is not None else float((record or {}).get("wall_time", 0.0))
        best_meta, _ = _read_json(meta_path(run_dir / "best_model.zip"))
        best_eval = (best_meta or {}).get("evaluation") if isinstance(best_meta, dict) else None
        best = _score(best_eval) if isinstance(best_eval, dict) and {"success_rate", "return_mean"} <= set(best_eval) \
            else None
        return cls(model=model, steps=steps, wall_time=wall_time,
                   evaluations=tuple(e for e in (evaluations or ())
                                     if isinstance(e, dict) and e.get(STEP_KEY, 0) <= steps),
                   replay_buffer=buffer, resumes=tuple((record or {}).get("resumes", ())), changes=changes,
                   warnings=tuple(warnings), best=best)


def _newest_intact_unit(run_dir: Path) -> Unit:
    """The newest complete unit of ``run_dir`` whose files match its manifest; :class:`ConfigError`
    naming the damaged file (and the newest intact unit) when the newest is damaged, or when there is none."""
    units = complete_units(run_dir)
    if not units:
        raise ConfigError(f"resume: nothing to resume in {run_dir} (no complete checkpoint: the run stopped "
                          f"before its first); pass --restart to start it over")
    damage: CheckpointDamaged | None = None
    for path, unit in units:
        try:
            if isinstance(unit, CheckpointDamaged):
                raise unit
            unit.verify()
        except CheckpointDamaged as e:
            damage = damage or e
            continue
        if damage is None:
            return unit
        stem = damage.unit.name[:-4]
        raise ConfigError(f"resume: {damage}; the newest intact checkpoint is {unit.model} ({unit.steps} steps): "
                          f"move {damage.unit.parent / stem}.* aside to resume from it") from None
    raise ConfigError(f"resume: {damage}; no intact checkpoint remains: pass --restart to start the run over") \
        from None


def _resume_changes(run_dir: Path, config: TrainConfig) -> dict[str, list]:
    """The resumable fields ``config`` changes in ``run_dir``'s own config (``config.json``);
    :class:`ConfigError` naming the others."""
    saved_file = run_dir / "config.json"
    saved, damage = _read_json(saved_file)
    if saved is None:
        raise ConfigError(f"resume: {saved_file} is {'damaged (' + damage + ')' if damage else 'missing'}; "
                          "it defines the run that --resume continues")
    try:
        saved = load_config(saved).to_dict()
    except ConfigError as e:
        raise ConfigError(f"resume: {saved_file}: {e}") from None
    allowed, refused = config_changes(saved, config.to_dict())
    if refused:
        raise ConfigError(f"resume: the config changes what defines the run in {run_dir}: {_listing(refused)}; "
                          f"a resume may change only {', '.join(RESUMABLE_FIELDS)} (train anew with another --out)")
    return allowed


def _score(summary: dict[str, Any]) -> tuple[float, float]:
    return (summary["success_rate"], summary["return_mean"])


@dataclass
class RunState:
    """A training run's progress and its records: ``run.json``, ``evaluations.json`` and the models' meta.

    ``wall_time()`` counts from ``t0`` plus ``wall_before`` (a resumed run's time). Every write is atomic.
    """

    out_dir: Path
    config: TrainConfig
    layout: list
    """The observation layout (``ObservationSpec.to_list()``) recorded with every model."""
    record: dict[str, Any]
    """The content of ``run.json``."""
    wall_before: float = 0.0
    evaluations: list[dict[str, Any]] = field(default_factory=list)
    best: tuple[float, float] | None = None
    """The best ``(success rate, mean return)`` so far, the one ``best_model.zip`` has."""
    t0: float = field(default_factory=time.time)
    stall_test: StallTest | None = None
    """A recovery run's stall test (the arm's joint limits and the detector), recorded in every model's meta."""

    @classmethod
    def start(cls, out_dir: Path, config: TrainConfig, layout: list, start: ResumePoint,
              command: Sequence[str] | None = None) -> RunState:
        """A run's state at its start; writes ``config.json`` and the first ``run.json``."""
        command = list(command) if command is not None else list(sys.argv)
        resumes = [dict(r) for r in start.resumes]
        if start.model is not None:
            resumes.append({"command": command, "from": str(start.model), "steps": start.steps,
                            "time": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()), "changed": start.changes})
        record = {
            "command": command,
            "run_format": RUN_FORMAT,
            "config": config.to_dict(),
            "versions": versions(),
            "seed": config.seed,
            "algorithm": config.algorithm,
            "observation_layout": layout,
            "resumed_from": str(start.model) if start.model is not None else None,
            "steps_before": start.steps,
            "steps_done": start.steps,
            "total_steps": config.total_steps,
            "wall_time": start.wall_time,
            "finished": False,
            "interrupted": False,
            "final_evaluation": None,
            "resumes": resumes,
        }
        if start.model is not None and config.off_policy:
            record["replay_buffer_loaded"] = start.replay_buffer is not None
        if start.warnings:
            record["warnings"] = list(start.warnings)
        evaluations = [dict(e) for e in start.evaluations]
        scores = [_score(e) for e in evaluations]
        if start.best is not None and (out_dir / "best_model.zip").is_file():  # resumed in place
            scores.append(start.best)
        run = cls(out_dir=out_dir, config=config, layout=layout, record=record, wall_before=start.wall_time,
                  evaluations=evaluations, best=max(scores, default=None))
        write_json_atomic(out_dir / "config.json", config.to_dict())
        run.write()
        return run

    def wall_time(self) -> float:
        """Training wall time so far, the resumed run's included."""
        return self.wall_before + time.time() - self.t0

    def write(self) -> None:
        write_json_atomic(self.out_dir / "run.json", self.record)

    def meta(self, num_timesteps: int) -> dict[str, Any]:
        """The sidecar meta of a model saved at ``num_timesteps``."""
        config = self.config
        return {
            "algorithm": config.algorithm,
            "env": config.env,
            "observation_layout": self.layout,
            "observation_kwargs": {k: config.env_kwargs.get(k, default)
                                   for k, default in env_class(config.env).POLICY_ARGUMENTS.items()},
            "num_timesteps": int(num_timesteps),
            "env_kwargs": config.to_dict()["env_kwargs"],
            "reward": None if config.reward is None else config.reward.to_dict(),
            "learning": config.learning,
            "goal_conditioned": config.her is not None,
            **({"goal_layout": goal_layout()} if config.her is not None else {}),
            **({"residual": config.residual.to_dict()} if config.residual.active else {}),
            **({"recovery": self.stall_test.to_dict()} if self.stall_test is not None else {}),
        }

    def record_progress(self, steps: int) -> None:
        """Steps and wall time so far into run.json, so that a killed run (no Ctrl-C) resumes with its totals."""
        self.record["steps_done"] = int(steps)
        self.record["wall_time"] = self.wall_time()
        self.write()

    def add_evaluation(self, step: int, summary: dict[str, Any]) -> bool:
        """Append an evaluation at ``step`` to ``evaluations.json``; whether it is the best so far.

        Its ``wall_time`` is the training time so far; the evaluation's own duration is ``eval_wall_time``.
        """
        entry = {STEP_KEY: int(step), **summary, EVAL_WALL_TIME_KEY: summary["wall_time"],
                 "wall_time": self.wall_time()}
        self.evaluations.append(entry)
        write_json_atomic(self.out_dir / "evaluations.json", self.evaluations)
        if self.best is not None and _score(summary) <= self.best:
            return False
        self.best = _score(summary)
        return True

    def evaluation_at(self, step: int) -> dict[str, Any] | None:
        """The summary of the latest evaluation if it was at ``step`` (without its step and training time)."""
        if not self.evaluations or self.evaluations[-1][STEP_KEY] != step:
            return None
        return {k: v for k, v in self.evaluations[-1].items() if k not in (STEP_KEY, "wall_time")}

    def finish(self, steps: int, interrupted: bool) -> None:
        """The final ``run.json``: steps, wall time, whether the run finished or was interrupted."""
        self.record["steps_done"] = int(steps)
        self.record["wall_time"] = self.wall_time()
        self.record["interrupted"] = interrupted
        self.record["finished"] = not interrupted and steps >= self.config.total_steps
        if self.record["final_evaluation"] is None and self.evaluations:
            self.record["last_evaluation"] = self.evaluations[-1]
        self.write()


# ------------------------------------------------------------------------------------------ envs

def _env_factory(env_name: str, env_kwargs: dict[str, Any], monitor_file: str | None, append: bool,
                 in_subprocess: bool, her: HerConfig | None = None, residual: ResidualConfig = ResidualConfig(),
                 recovery: RecoveryConfig = RecoveryConfig(), stalls: Sequence[Stall] = (), gamma: float = 0.99
                 ) -> Callable[[], Any]:
    """A worker's env constructor: the env, then (innermost first) the stall starts, goal relabelling,
    the residual, the monitor. ``gamma`` is the learner's (per decision), for the stall starts' hand-back."""
    def make():
        if in_subprocess:  # Ctrl-C goes to the trainer only; it closes the workers
            signal.signal(signal.SIGINT, signal.SIG_IGN)
        from stable_baselines3.common.monitor import Monitor

        from ..envs.gymnasium_env import make_gymnasium_env

        env = make_gymnasium_env(env_name, **env_kwargs)
        if recovery.active:
            env = StallStartEnv(env, stalls, recovery.margin, recovery.steps, recovery.until, gamma,
                                residual.hold if residual.active else 1)
        if her is not None:
            from ..envs.goal import GoalWaypointEnv

            env = GoalWaypointEnv(env, goal_episodes=her.goal_episodes)
        if residual.active:
            env = ResidualEnv(env, residual.scale, residual.hold)
        keep = append and monitor_file is not None and os.path.isfile(f"{monitor_file}.{Monitor.EXT}")
        return Monitor(env, filename=monitor_file, info_keywords=("is_success",), override_existing=not keep)
    return make


def check_mix_observations(config: TrainConfig, main_env) -> None:
    """:class:`ConfigError` naming the ``mix_envs`` entry whose observation (layout and bounds) is not
    ``main_env``'s (a gymnasium adapter of the config's ``env``): the learner reads one observation
    space. Builds each entry's env once."""
    from ..envs.gymnasium_env import make_gymnasium_env

    ours = main_env.observation_spec.components
    for i, (name, kwargs) in enumerate(config.worker_envs()[config.n_envs - len(config.mix_envs):]):
        env = make_gymnasium_env(name, **kwargs)
        try:
            theirs, same_space = env.observation_spec.components, env.observation_space == main_env.observation_space
        finally:
            env.close()
        if theirs != ours or not same_space:
            differ = list(dict.fromkeys(name for name, _ in set(theirs) ^ set(ours)))
            more = f" and {len(differ) - 4} more" if len(differ) > 4 else ""
            what = f"parts {', '.join(differ[:4])}{more} differ" if differ else \
                "the parts' order differs" if theirs != ours else "the bounds differ"
            raise ConfigError(f"mix_envs[{i}].env: {name}'s observation is not {config.env}'s ({what}); give it "
                              f"env_kwargs that make the same observation")


_START_METHOD = "forkserver" if sys.platform != "win32" else "spawn"
"""How worker processes (env workers, the stall search) start."""


STALLS_FILE = "stalls.json"
"""A recovery run's servo stalls (its training starts), in its run directory."""


def _search_stalls(env_name: str, env_kwargs: dict[str, Any], seeds: list[int], margin: float, steps: int
                   ) -> list[tuple[int, int]]:
    from ..envs.gymnasium_env import make_gymnasium_env

    env = make_gymnasium_env(env_name, **env_kwargs)
    try:
        return [(s.seed, s.step) for s in find_stalls(env, seeds, margin, steps, open_only=True)]
    finally:
        env.close()


def stall_pool(config: TrainConfig, out_dir: Path, progress: bool = True) -> list[Stall]:
    """A recovery run's servo stalls: read from ``out_dir``'s :data:`STALLS_FILE` when it was searched
    with the same env and detector, else searched on ``recovery.episodes`` training seeds (in
    ``n_envs`` processes) and written there. Only stalls before the last waypoint is reached
    (``find_stalls(open_only=True)``): after it, the episode is already won."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    rec = config.recovery
    kwargs = config.env_construction_kwargs()
    first = train_seed(config.seed) + TRAIN_SEED_STRIDE // 2  # training seeds that no worker resets with
    key = {"env": config.env, "env_kwargs": config.to_dict()["env_kwargs"], "reward": kwargs.get("reward_config"),
           "first_seed": first, "episodes": rec.episodes, "margin": float(rec.margin), "steps": rec.steps,
           "servo_actions": "float32", "open_only": True}
    path = out_dir / STALLS_FILE
    if path.is_file():
        try:
            saved = json.loads(path.read_text())
        except (OSError, ValueError):
            saved = None
        if isinstance(saved, dict) and saved.get("search") == key:
            return [Stall(int(a), int(b)) for a, b in saved["stalls"]]
    seeds = list(range(first, first + rec.episodes))
    chunks = [seeds[i::config.n_envs] for i in range(config.n_envs)]
    t0 = time.time()
    if progress:
        print(f"recovery: searching {rec.episodes} servo episodes for stalls ({config.n_envs} processes)", flush=True)
    with ProcessPoolExecutor(config.n_envs, mp_context=multiprocessing.get_context(_START_METHOD)) as pool:
        found = sorted(x for part in pool.map(_search_stalls, [config.env] * len(chunks), [kwargs] * len(chunks),
                                              chunks, [rec.margin] * len(chunks), [rec.steps] * len(chunks))
                       for x in part)
    if progress:
        print(f"recovery: {len(found)} stalls in {rec.episodes} episodes ({time.time() - t0:.0f} s)", flush=True)
    if not found:
        raise ConfigError(f"recovery.episodes: the servo did not stall in {rec.episodes} episodes; search more "
                          f"(or loosen recovery.margin / recovery.steps)")
    write_json_atomic(path, {"search": key, "stalls": [list(x) for x in found]})
    return [Stall(a, b) for a, b in found]


def _make_vec_env(config: TrainConfig, out_dir: Path, seed: int, append: bool, stalls: Sequence[Stall] = ()):
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    (out_dir / "monitor").mkdir(parents=True, exist_ok=True)
    sub = config.n_envs > 1
    fns = [_env_factory(name, kwargs, str(out_dir / "monitor" / str(i)), append, sub, config.her, config.residual,
                        config.recovery, stalls, float(config.hyperparameters.get("gamma", 0.99)))
           for i, (name, kwargs) in enumerate(config.worker_envs())]
    venv = SubprocVecEnv(fns, start_method=_START_METHOD) if sub \
        else DummyVecEnv(fns)
    venv.seed(seed)
    return venv


# ------------------------------------------------------------------------------------------ the learner

def learner_class(algorithm: str) -> type:
    """The class ``train`` builds for ``algorithm``: :class:`~.guidance.GuidedSAC` /
    :class:`~.guidance.GuidedTD3` for the off-policy ones (guide and overlap options), else the sb3 class."""
    from .guidance import GuidedSAC, GuidedTD3

    return {"SAC": GuidedSAC, "TD3": GuidedTD3}.get(algorithm.upper()) or algorithm_class(algorithm)


def _learner_options(config: TrainConfig, observation_spec: ObservationSpec, guide_seed: int) -> dict[str, Any]:
    """The constructor (and ``load``) arguments of :func:`learner_class`'s class beyond sb3's own."""
    if not config.off_policy:
        return {}
    options: dict[str, Any] = {"overlap": config.overlap, "critic_warmup_steps": config.critic_warmup_steps}
    if config.guide.steps:
        servo = ServoPolicy(observation_spec)
        options.update(guide=config.guide, behaviour_policy=lambda obs: servo.predict(obs)[0], guide_seed=guide_seed)
    if config.exploration.active:  # seeded like the guide: a resumed run draws afresh
        options.update(exploration=config.exploration, exploration_seed=guide_seed, observation_spec=observation_spec)
    return options


def _make_learner(config: TrainConfig, out_dir: Path, venv, start: ResumePoint, options: dict[str, Any]):
    """A new model, or the resumed one with its replay buffer (:class:`ConfigError` naming a file sb3
    cannot load)."""
    cls = learner_class(config.algorithm)
    common = {"device": "cpu", "tensorboard_log": str(out_dir / "tb"), **options}
    if start.model is None:
        hyper = config.to_dict()["hyperparameters"]
        policy = "MlpPolicy"
        if config.her is not None:
            policy = "MultiInputPolicy"
            hyper.update(replay_buffer_class=GoalReplayBuffer, replay_buffer_kwargs={
                "n_sampled_goal": config.her.n_sampled_goal,
                "goal_selection_strategy": config.her.goal_selection_strategy, "reward": config.reward.to_dict()})
        model = cls(policy, venv, seed=config.seed, verbose=0, **common, **hyper)
        if config.init_from is not None:
            path = init_weights(model, config.init_from, config.env)
            if config.init_optimizers:
                init_optimizers(model, path)
        elif config.residual.active:  # a fresh residual learner starts as the servo
            zero_residual(model, config.residual.initial_log_std)
        return model
    try:
        model = cls.load(str(start.model), env=venv, **common)
    except Exception as e:  # sb3 raises assorted errors for a corrupt zip
        raise ConfigError(f"resume: cannot load {start.model} ({type(e).__name__}: {e})") from None
    if config.off_policy and start.replay_buffer is not None:
        try:
            model.load_replay_buffer(str(start.replay_buffer))
        except Exception as e:  # a truncated or foreign pickle
            raise ConfigError(f"resume: cannot load {start.replay_buffer} ({type(e).__name__}: {e}); "
                              f"move it aside to resume with an empty replay buffer") from None
    return model


# ------------------------------------------------------------------------------------------ evaluations, checkpoints

def _evaluate(model, eval_env, run: RunState, logger=None) -> dict[str, Any]:
    """Evaluate ``model`` on the held-out seeds, record it, and save it as ``best_model.zip`` if best."""
    n = int(model.num_timesteps)
    config = run.config
    policy = GoalConditionedPolicy(model, eval_env.observation_spec) if config.her is not None else \
        ResidualPolicy(model, eval_env.observation_spec, config.residual.scale, config.residual.hold) \
        if config.residual.active else model
    if config.recovery.active:
        policy = RecoveryPolicy(policy, eval_env.observation_spec, run.stall_test)
    result = evaluate(eval_env, policy, episodes=config.eval.episodes, seed=config.eval.seed,
                      policy_name=f"step_{n}", progress=False)
    d = result.to_dict()
    d.pop("per_episode")
    if logger is not None:
        for key in ("success_rate", "return_mean", "final_position_error_median", "final_orientation_error_median"):
            logger.record(f"eval/{key}", d[key])
        for key, value in task_summary(d).items():  # the env's summary metrics (collision rate, ...)
            logger.record(f"eval/{key}", value)
    if run.add_evaluation(n, d):
        save_model_atomic(model, run.out_dir / "best_model.zip", {**run.meta(n), "evaluation": d},
                          record={"wall_time": run.wall_time()})
    return d


def _checkpoint(model, run: RunState) -> None:
    n = int(model.num_timesteps)
    path = checkpoint_path(run.out_dir, n)
    save_model_atomic(model, path, run.meta(n), replay_buffer=run.config.off_policy,
                      record={"wall_time": run.wall_time()})
    # keep only the latest checkpoint's replay buffer (each can be hundreds of MB)
    for other, unit in complete_units(run.out_dir):
        if isinstance(unit, Unit) and not unit.is_final and other != path:
            drop_replay_buffer(unit)
    for old in path.parent.glob("step_*.replay_buffer.pkl"):
        if old != replay_buffer_path(path):
            old.unlink(missing_ok=True)
    run.record_progress(n)


def _periodic(run: RunState, eval_env):
    """The sb3 callback that evaluates (``eval.every_steps``) and checkpoints (``checkpoint_every_steps``)
    on step-count crossings (an off-policy checkpoint at the end of the rollout that crosses)."""
    from stable_baselines3.common.callbacks import BaseCallback

    every_eval, every_ckpt = run.config.eval.every_steps, run.config.checkpoint_every_steps

    def next_crossing(n: int, every: int) -> int | None:
        return (n // every + 1) * every if every > 0 else None

    # sb3's off-policy loop calls on_step before it stores the step's transition: an off-policy
    # checkpoint waits for the rollout's end, when the replay buffer holds every counted step
    off_policy = run.config.off_policy

    class Periodic(BaseCallback):
        checkpoint_due = False

        def _init_callback(self) -> None:
            self.next_eval = next_crossing(self.model.num_timesteps, every_eval)
            self.next_ckpt = next_crossing(self.model.num_timesteps, every_ckpt)

        def _on_step(self) -> bool:
            n = self.model.num_timesteps
            if self.next_eval is not None and n >= self.next_eval:
                self.next_eval = next_crossing(n, every_eval)
                _evaluate(self.model, eval_env, run, logger=self.logger)
            if self.next_ckpt is not None and n >= self.next_ckpt:
                self.next_ckpt = next_crossing(n, every_ckpt)
                if off_policy:
                    self.checkpoint_due = True
                else:
                    _checkpoint(self.model, run)
            return True

        def _on_rollout_end(self) -> None:
            if self.checkpoint_due:
                self.checkpoint_due = False
                _checkpoint(self.model, run)

    return Periodic()


# ------------------------------------------------------------------------------------------ train

def _holds_run(d: Path) -> bool:
    """Whether ``d`` holds a training run's records or models (not merely any zip a user left there)."""
    if not d.is_dir():
        return False
    return any((d / name).exists() for name in (*RUN_FILES, "final_model.zip", "best_model.zip")) \
        or any((d / "checkpoints").glob("step_*.zip"))


def _check_out_dir(out_dir: Path, resume: str | Path | None) -> None:
    """Refuse to mix a new run's best/checkpoint files with an old run's."""
    if not _holds_run(out_dir):
        return
    if resume is not None and Path(resume).resolve() == out_dir.resolve():
        return
    if resume is None and not complete_units(out_dir) and latest_model(out_dir) is None:
        hint = "it has no checkpoint to continue from: pass --restart to discard it, or a new --out directory"
    elif resume is None:
        hint = f"pass --resume {out_dir} to continue it, --restart to discard it, or a new --out directory"
    else:
        hint = f"pass a new --out directory (or --out {resume} to continue the resumed run in place)"
    raise ConfigError(f"out: {out_dir} already holds a training run (its records or model zips); {hint}")


def _set_threads(n_envs: int) -> None:
    import torch

    # one core per env (each env is a process, or the trainer's own with one env): torch's threads
    # spin-waiting on a core an env needs cost far more than they save on small networks
    cores = os.cpu_count() or 1
    torch.set_num_threads(max(1, cores - n_envs))


def _learn(model, total_steps: int, callbacks: list, progress: bool, fresh: bool) -> bool:
    """``model.learn`` up to ``total_steps``; whether it was interrupted (Ctrl-C, SIGINT, SIGTERM)."""
    try:
        with stop_signals_interrupt():
            model.learn(total_timesteps=total_steps - model.num_timesteps, callback=callbacks,
                        reset_num_timesteps=fresh, progress_bar=progress, tb_log_name="run")
    except KeyboardInterrupt:
        return True
    return False


def _close(*envs) -> None:
    for env in envs:
        try:
            env.close()
        except Exception:  # workers may already be gone after Ctrl-C
            pass


def _repair_for_resume(out_dir: Path, start: ResumePoint, n_envs: int) -> None:
    """Before a run continues in its own directory from ``start``: remove the temporaries and the
    incomplete units an interrupted save left, and the Monitor rows past ``start.steps``."""
    remove_orphans(out_dir)
    if has_manifests(out_dir):
        for zip_path in [*(out_dir / "checkpoints").glob("step_*.zip"), out_dir / "final_model.zip"]:
            if zip_path.is_file() and not manifest_path(zip_path).is_file():  # an interrupted save
                for p in (zip_path, meta_path(zip_path), replay_buffer_path(zip_path)):
                    p.unlink(missing_ok=True)
    truncate_monitors(out_dir, start.steps // max(1, n_envs))


def _warn(message: str) -> None:
    print(f"at-suite train: warning: {message}", file=sys.stderr, flush=True)


def train(config: TrainConfig | str | Path | dict, out_dir: str | Path, steps: int | None = None,
          seed: int | None = None, resume: str | Path | None = None, progress: bool = True,
          callbacks: Sequence[Any] = (), command: Sequence[str] | None = None, restart: bool = False) -> Path:
    """Train per ``config`` into ``out_dir``; returns ``out_dir``.

    ``steps`` overrides ``total_steps`` (the total, counting resumed steps); ``seed`` overrides the
    config's seed. ``resume`` is a run directory: its newest complete model (final or checkpoint,
    checked against its manifest) and replay buffer are loaded and training continues to the total;
    ``config`` may differ from the resumed run's ``config.json`` only in
    :data:`~.run_dir.RESUMABLE_FIELDS`. The resumed step count is the model zip's own
    ``num_timesteps``, never the sidecar meta's. ``restart`` clears a run directory ``out_dir``
    (:func:`~.run_dir.clear_run`) and starts afresh. ``callbacks`` are extra sb3 callbacks (tests use
    one to simulate Ctrl-C).

    ``out_dir`` (and ``resume``) are locked for the run's lifetime (:func:`~.run_dir.locked`).
    Everything a resume needs is checked before anything is written. Raises :class:`ConfigError` when
    ``out_dir`` already holds a run and is not the directory being resumed (pass ``resume``,
    ``restart`` or a new ``out_dir``), or when the resume is refused (the message says why).
    """
    config = load_config(config)
    if steps is not None:
        config = config.replace(total_steps=int(steps))
    if seed is not None:
        config = config.replace(seed=int(seed))
    if restart and resume is not None:
        raise ConfigError("restart: not with resume (restart discards the run, resume continues it)")
    out_dir = Path(out_dir)
    created = not out_dir.exists()
    out_dir.mkdir(parents=True, exist_ok=True)
    try:
        with contextlib.ExitStack() as locks:
            in_place = resume is not None and Path(resume).resolve() == out_dir.resolve()
            locks.enter_context(locked(out_dir, "resume" if in_place else "out"))  # named as the user gave it
            if resume is not None and not in_place:
                locks.enter_context(locked(Path(resume), "resume"))
            if restart and _holds_run(out_dir):  # decided before anything is removed
                clear_run(out_dir)
            _check_out_dir(out_dir, resume)
            start = ResumePoint.of_run(resume, config) if resume is not None else ResumePoint()
            created = False  # from here on the directory is the run's
            _train(config, out_dir, start, in_place, progress, callbacks, command)
    except BaseException:
        if created:
            with contextlib.suppress(OSError):
                out_dir.rmdir()
        raise
    return out_dir


def _train(config: TrainConfig, out_dir: Path, start: ResumePoint, in_place: bool, progress: bool,
           callbacks: Sequence[Any], command: Sequence[str] | None) -> None:
    from ..envs.gymnasium_env import make_gymnasium_env

    for message in start.warnings:
        _warn(message)
    base_seed = train_seed(config.seed, start.steps)  # a resumed run does not replay its episodes
    _set_threads(config.n_envs)
    eval_env = make_gymnasium_env(config.env, **config.eval_env_kwargs())
    venv = run = model = None
    interrupted = False
    try:
        check_mix_observations(config, eval_env)  # before anything is written
        if in_place:
            _repair_for_resume(out_dir, start, config.n_envs)
        stalls = stall_pool(config, out_dir, progress) if config.recovery.active else ()
        venv = _make_vec_env(config, out_dir, base_seed, append=in_place, stalls=stalls)
        model = _make_learner(config, out_dir, venv, start,
                              _learner_options(config, eval_env.observation_spec, base_seed))
        run = RunState.start(out_dir, config, eval_env.observation_spec.to_list(), start, command)
        if config.recovery.active:
            run.stall_test = StallTest.of_env(eval_env, config.recovery.margin, config.recovery.steps,
                                              config.recovery.until)
        # sb3 seeds the VecEnv with the model's seed (seed + i) when it builds or loads a model: seed it
        # again so that training episodes use the seeds disjoint from evaluation's
        venv.seed(base_seed)
        if model.num_timesteps < config.total_steps:  # else a run stopped after its last step: finish it
            interrupted = _learn(model, config.total_steps, [_periodic(run, eval_env), *callbacks], progress,
                                 fresh=start.model is None)
        n = int(model.num_timesteps)
        save_model_atomic(model, out_dir / "final_model.zip", run.meta(n), replay_buffer=config.off_policy,
                          record={"wall_time": run.wall_time()})
        if not interrupted:
            run.record["final_evaluation"] = run.evaluation_at(n) or _evaluate(model, eval_env, run)
    finally:
        _close(*(e for e in (venv, eval_env) if e is not None))
        if run is not None:
            run.finish(model.num_timesteps if model is not None else start.steps, interrupted)
