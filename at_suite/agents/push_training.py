"""Train a push recovery agent (:mod:`.pushes`): explore every push at the servo's stuck states, fit the value.

:func:`train_pushes` is the whole run, in order:

1. **Explore.** ``episodes`` servo episodes on training seeds (``first_seed`` on; never an evaluation
   or held-out seed) are searched in ``n_procs`` processes, in chunks of ``chunk`` seeds. From each
   stuck state every arm is tried to the episode's end (:func:`~.pushes.collect_push_outcomes`). Each
   finished chunk is written to ``OUT/outcomes/<first seed>.json`` at once, so an interrupted run
   loses at most the chunks in flight, and a rerun with the same settings only explores the rest (one
   with other push options or another env is refused rather than overwrite them).
2. **Fit.** The value of each arm (:func:`~.pushes.fit_push_value`) on all the chunks.
3. **Save.** ``OUT/push_model.json`` (:func:`~.pushes.save_push_model`), with a record of the env, the
   seeds and the data, and ``OUT/run.json``.

Evaluate the result like any model: ``at-suite evaluate --model OUT`` or the benchmarks
(``episode_outcomes.py``, ``recovery_stalls.py``) read ``OUT`` through :func:`~.policies.load_policy`.
"""

from __future__ import annotations

import json
import multiprocessing
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any


from ..checks import integer, mapping
from ..errors import ConfigError
from ..outputs import write_json_atomic
from .pushes import PushConfig, PushOutcomes, collect_push_outcomes, fit_push_value, save_push_model

__all__ = ["PushTraining", "train_pushes", "exploration_key", "saved_outcomes", "PUSH_MODEL_FILE", "OUTCOMES_DIR",
           "EXPLORATION_VERSION"]

PUSH_MODEL_FILE = "push_model.json"
"""A push run's model, in its run directory."""
OUTCOMES_DIR = "outcomes"
"""A push run's explored chunks (one JSON file per chunk), in its run directory."""


@dataclass(frozen=True)
class PushTraining:
    """A push run's settings (``at-suite train-pushes`` has a flag for each but ``env``, ``learning_rate``,
    ``weight_decay`` and ``fit_seed``).

    :param push: the agent's options (:class:`~.pushes.PushConfig`).
    :param episodes: servo episodes explored.
    :param first_seed: the first episode's reset seed (the rest follow it). The default lies in no
        evaluation range (10000-10099, the held-out 1000-1099 and 2000-2099, the stall benchmark's
        20000-21999).
    :param n_procs: processes that explore.
    :param chunk: seeds per written chunk.
    :param env: the waypoint env.
    :param env_kwargs: its construction arguments.
    :param hidden, members, epochs, learning_rate, weight_decay, fit_seed: the value's fit
        (:func:`~.pushes.fit_push_value`).
    """

    push: PushConfig = field(default_factory=PushConfig)
    episodes: int = 10000
    first_seed: int = 700000
    n_procs: int = 2
    chunk: int = 100
    env: str = "WaypointReach"
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    hidden: int = 64
    members: int = 3
    epochs: int = 300
    learning_rate: float = 1e-3
    weight_decay: float = 1e-2
    fit_seed: int = 0

    def __post_init__(self) -> None:
        for name, minimum in (("episodes", 1), ("first_seed", 0), ("n_procs", 1), ("chunk", 1), ("hidden", 1),
                              ("members", 1), ("epochs", 1), ("fit_seed", 0)):
            object.__setattr__(self, name, integer(name, getattr(self, name), ConfigError, minimum))
        object.__setattr__(self, "env_kwargs", mapping("env_kwargs", self.env_kwargs, ConfigError))

    def exploration_key(self) -> dict[str, Any]:
        """What a chunk's outcomes depend on (:func:`exploration_key`)."""
        return exploration_key(self.env, self.env_kwargs, self.push)


EXPLORATION_VERSION = 1
"""The version of the exploration (the stuck test, the arms, the replay), part of :func:`exploration_key`."""


def exploration_key(env: str, env_kwargs: dict[str, Any], push: PushConfig) -> dict[str, Any]:
    """What an explored chunk's outcomes depend on: :func:`train_pushes` refuses to resume from a saved chunk
    with another key, and :func:`saved_outcomes` leaves such chunks out."""
    return {"env": env, "env_kwargs": env_kwargs, "push": push.to_dict(), "servo_actions": "float32",
            "exploration": EXPLORATION_VERSION}


def _explore(env_name: str, env_kwargs: dict[str, Any], seeds: list[int], push: PushConfig) -> dict[str, Any]:
    from ..envs.gymnasium_env import make_gymnasium_env

    env = make_gymnasium_env(env_name, **env_kwargs)
    try:
        return collect_push_outcomes(env, seeds, push).to_dict()
    finally:
        env.close()


def _chunk(saved: Any, key: dict[str, Any], seeds: list[int]) -> PushOutcomes | None:
    """The outcomes of a parsed chunk file when it was explored with ``key`` on ``seeds``, else None."""
    if not isinstance(saved, dict) or saved.get("key") != key or saved.get("seeds") != seeds:
        return None
    try:
        return PushOutcomes.from_dict(saved["outcomes"])
    except (KeyError, TypeError, ValueError):  # not a chunk this code wrote: explored again
        return None


def _key_differences(saved: dict[str, Any], key: dict[str, Any]) -> list[str]:
    """The fields (``push.hold``, ``env_kwargs.horizon``, ``env``) in which two exploration keys differ."""
    out = []
    for name in sorted(set(saved) | set(key)):
        a, b = saved.get(name), key.get(name)
        if isinstance(a, dict) and isinstance(b, dict):
            out += [f"{name}.{f}" for f in sorted(set(a) | set(b)) if a.get(f) != b.get(f)]
        elif a != b:
            out.append(name)
    return out


def _resumed(path: Path, key: dict[str, Any], seeds: list[int]) -> PushOutcomes | None:
    """The chunk saved at ``path`` when it was explored with ``key`` on ``seeds``; None when there is none
    or it cannot be read (explored again). :class:`~at_suite.errors.ConfigError` when it was explored
    with other settings: a rerun never overwrites another exploration."""
    saved = _read(path)
    if isinstance(saved, dict) and isinstance(saved.get("key"), dict) and saved["key"] != key:
        raise ConfigError(f"{path}: explored with other settings (they differ in "
                          f"{', '.join(_key_differences(saved['key'], key))}); explore into another run "
                          f"directory, or delete {path.parent} to explore again")
    return _chunk(saved, key, seeds)


def _read(path: Path) -> Any:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


def saved_outcomes(out_dir: str | Path, key: dict[str, Any], seeds: range) -> list[PushOutcomes]:
    """The explored chunks saved in ``out_dir`` with exploration ``key`` whose seeds lie in ``seeds``, in seed order."""
    parts = []
    for path in sorted((Path(out_dir) / OUTCOMES_DIR).glob("*.json"), key=lambda p: (len(p.stem), p.stem)):
        saved = _read(path)
        chunk = saved.get("seeds") if isinstance(saved, dict) else None
        if isinstance(chunk, list) and chunk and all(isinstance(s, int) and s in seeds for s in chunk):
            part = _chunk(saved, key, chunk)
            if part is not None:
                parts.append(part)
    return parts


def train_pushes(training: PushTraining, out_dir: str | Path, progress: bool = True) -> Path:
    """Explore, fit and save (the module docstring); returns the model's path."""
    from .recovery import StallTest
    from .training import _START_METHOD, versions
    from ..envs.gymnasium_env import make_gymnasium_env

    out = Path(out_dir)
    (out / OUTCOMES_DIR).mkdir(parents=True, exist_ok=True)
    key = training.exploration_key()
    t0 = time.time()
    seeds = list(range(training.first_seed, training.first_seed + training.episodes))
    chunks = [seeds[i:i + training.chunk] for i in range(0, len(seeds), training.chunk)]
    parts: dict[int, PushOutcomes] = {}
    todo = []
    for chunk in chunks:  # saved chunks of other settings are refused before any env is built
        saved = _resumed(out / OUTCOMES_DIR / f"{chunk[0]}.json", key, chunk)
        if saved is None:
            todo.append(chunk)
        else:
            parts[chunk[0]] = saved
    env = make_gymnasium_env(training.env, **training.env_kwargs)
    try:
        test = StallTest.of_env(env, training.push.margin, training.push.steps)
        size = env.observation_spec.size
        layout = env.observation_spec.to_list()
    finally:
        env.close()
    from tqdm.auto import tqdm

    with tqdm(total=len(seeds), initial=len(seeds) - sum(map(len, todo)), desc="exploring pushes", unit="ep",
              disable=not progress or None) as bar:
        if todo:
            with ProcessPoolExecutor(min(training.n_procs, len(todo)),
                                     mp_context=multiprocessing.get_context(_START_METHOD)) as pool:
                futures = {pool.submit(_explore, training.env, training.env_kwargs, chunk, training.push): chunk
                           for chunk in todo}
                try:
                    for future in as_completed(futures):
                        chunk = futures[future]
                        result = future.result()
                        write_json_atomic(out / OUTCOMES_DIR / f"{chunk[0]}.json",
                                          {"key": key, "seeds": chunk, "outcomes": result})
                        parts[chunk[0]] = PushOutcomes.from_dict(result)
                        bar.update(len(chunk))
                except BaseException:  # Ctrl-C or an error: keep what finished, drop what has not started
                    pool.shutdown(wait=False, cancel_futures=True)
                    for future, chunk in futures.items():
                        if future.done() and not future.cancelled() and future.exception() is None \
                                and chunk[0] not in parts:
                            write_json_atomic(out / OUTCOMES_DIR / f"{chunk[0]}.json",
                                              {"key": key, "seeds": chunk, "outcomes": future.result()})
                    raise
    explored = time.time() - t0
    outcomes = PushOutcomes.concatenate([parts[c[0]] for c in chunks], training.push.arms, size)
    if len(outcomes) < 2:
        raise ConfigError(f"episodes: the servo was stuck in {len(outcomes)} of {training.episodes} episodes; "
                          f"explore more")
    value = fit_push_value(outcomes, test.lower, test.upper, hidden=training.hidden, members=training.members,
                           epochs=training.epochs, learning_rate=training.learning_rate,
                           weight_decay=training.weight_decay, seed=training.fit_seed)
    servo_ok, best = outcomes.success[:, 0], outcomes.success.any(axis=1)
    record = {"env": training.env, "env_kwargs": training.env_kwargs, "observation_layout": layout,
              "first_seed": training.first_seed, "episodes": training.episodes, "chunk": training.chunk,
              "exploration": EXPLORATION_VERSION, "stuck_states": len(outcomes),
              "servo_success_when_stuck": int(servo_ok.sum()), "some_push_succeeds": int(best.sum()),
              "fit": {"hidden": training.hidden, "members": training.members, "epochs": training.epochs,
                      "learning_rate": training.learning_rate, "weight_decay": training.weight_decay,
                      "seed": training.fit_seed},
              "versions": versions()}
    path = out / PUSH_MODEL_FILE
    save_push_model(path, value, training.push, record)
    write_json_atomic(out / "run.json", {"kind": "push-recovery", "model": PUSH_MODEL_FILE, **record,
                                         "exploration_seconds": round(explored, 1),
                                         "wall_time": round(time.time() - t0, 1)})
    if progress:
        print(f"push recovery: stuck in {len(outcomes)} of {training.episodes} episodes; the servo alone succeeded "
              f"from {int(servo_ok.sum())}, some push from {int(best.sum())}", flush=True)
    return path
