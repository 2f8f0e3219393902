"""An evaluation's episodes spread over worker processes, with the results of one process.

:func:`~at_suite.agents.evaluation.evaluate` with ``workers=N`` (``N > 1``) and an
:class:`EvaluationSpec` runs the episodes in the calling process and ``N - 1`` worker processes at
once. Each worker builds its env once (``spec.make_env()``, without rendering) and its policy once
(:meth:`EvaluationSpec.episode_policies`: a model is loaded from its weights in the worker, nothing is
pickled but the spec), then takes episode indices from a shared counter until none is left and sends
each :class:`~at_suite.agents.evaluation.EpisodeResult` back. Whoever is free takes the next
episode, so a worker that starts late (a few seconds of imports) or a slow episode costs no more than
that. The workers start after the calling process's first episode, and only when the episodes left would
take longer than :data:`MIN_PARALLEL_S` at its pace. The calling process merges the results in seed
order: the episodes, their summary and the JSON are those of ``workers=1``, but for the wall times.

An episode depends on its seed alone: the env is reset with it, and a named policy (``servo``,
``scripted``, ``random``) is made afresh for each episode and seeded with it, so the random policies
draw the same actions whichever process runs the episode.

Workers are started with the ``forkserver`` method (a fresh interpreter, never a fork of a process
that holds MuJoCo or EGL state). They ignore Ctrl-C: the calling process gets it, stops them and keeps
the episodes that finished. An error in a worker is raised in the calling process, with the worker's
traceback as its cause; a worker that dies (a crash, the OOM killer) is an :class:`EvaluationError`.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import pickle
import queue
import signal
import sys
import time
import traceback
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

__all__ = ["EvaluationSpec", "WorkerError", "default_workers", "run_parallel", "START_METHOD", "MIN_PARALLEL_S"]

START_METHOD = "forkserver"
"""The multiprocessing start method of the workers."""

_POLL_S = 0.2
"""How often the calling process, waiting for results, checks that its workers are alive."""

MIN_PARALLEL_S = 10.0
"""Workers start only when the episodes left after the first would take longer than this (s) in one process,
at the first episode's pace: a worker needs seconds to start (imports, its env, its policy), which a short
evaluation does not win back."""


def default_workers() -> int:
    """The cores this process may run on (``os.sched_getaffinity``; ``os.cpu_count()`` where there is none)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not Linux
        return max(1, os.cpu_count() or 1)


@dataclass(frozen=True)
class EvaluationSpec:
    """What a worker process rebuilds an evaluation from; pickled to each worker.

    ``env`` and ``env_kwargs``: ``make_gymnasium_env(env, **env_kwargs)`` (a loaded template may be one
    of them); ``policy``: the policy spec of :func:`~at_suite.agents.policies.load_policy` (a named
    policy, ``"agent"``, or a model file or run directory); ``imports``: modules or ``.py`` files a worker
    imports first (the CLI's ``--import``: the code that registers a user's env).
    """

    env: str
    env_kwargs: Mapping[str, Any] = field(default_factory=dict)
    policy: str = "agent"
    imports: tuple[str, ...] = ()

    @classmethod
    def for_task(cls, env: str, template: Any = None, action: str | None = None, policy: str = "agent", *,
                 horizon: int | None = None, robot: str | None = None, env_kwargs: Mapping[str, Any] | None = None,
                 imports: tuple[str, ...] = ()) -> "EvaluationSpec":
        """The spec of ``at-suite run`` / ``evaluate``: ``env_kwargs`` plus the template (a loaded
        template or a name) and action, ``horizon``, ``robots`` and the observation arguments that
        ``policy`` needs (:func:`~at_suite.agents.policies.observation_kwargs`, which raises
        :class:`~at_suite.agents.policies.PolicyLoadError` for a policy ``env`` cannot take)."""
        from .policies import observation_kwargs

        kwargs = dict(env_kwargs or {})
        if template is not None:
            kwargs.update(template=template, action=action)
        if horizon is not None:
            kwargs["horizon"] = horizon
        if robot is not None:
            kwargs["robots"] = robot
        # a model decides the observation layout it needs; a named policy must be one of env's
        kwargs.update(observation_kwargs(policy, env))
        return cls(env=env, env_kwargs=kwargs, policy=policy, imports=tuple(imports))

    def make_env(self, render_mode: str | None = None):
        """The gymnasium env."""
        from ..envs.gymnasium_env import make_gymnasium_env

        return make_gymnasium_env(self.env, render_mode=render_mode, **dict(self.env_kwargs))

    def episode_policies(self, env, seed: int | None = None) -> tuple[Callable[[int], Any], str]:
        """``(policy_for, name)``: ``policy_for(episode_seed)`` is the episode's policy. A named policy is
        made for each episode, seeded with the episode's seed; a model is loaded once (here, with
        ``seed``) and serves every episode. Loading errors are raised here, before any episode."""
        from . import policies

        policy, name = policies.load_policy(self.policy, env.observation_spec, env=env, seed=seed)
        if isinstance(self.policy, str) and self.policy in policies.POLICY_NAMES:
            def policy_for(episode_seed: int) -> Any:
                return policies.load_policy(self.policy, env.observation_spec, env=env, seed=episode_seed)[0]
        else:
            def policy_for(episode_seed: int) -> Any:
                return policy
        return policy_for, name


class WorkerError(Exception):
    """An error in a worker that could not be sent back as itself: its type, message and traceback."""


class _RemoteTraceback(Exception):
    """A worker's traceback, the cause of the error raised in the calling process."""

    def __str__(self) -> str:
        return str(self.args[0])


def _portable(e: BaseException) -> tuple[BaseException, str]:
    """``(error, traceback text)`` that pickle to the calling process: ``e``, or a :class:`WorkerError`."""
    text = "".join(traceback.format_exception(e))
    try:
        pickle.loads(pickle.dumps(e))
        return e, text
    except Exception:
        return WorkerError(f"{type(e).__name__}: {e}"), text


def _take(counter, episodes: int) -> int | None:
    """The next episode index from the shared counter, or None when every episode is taken."""
    with counter.get_lock():
        i = counter.value
        if i >= episodes:
            return None
        counter.value = i + 1
    return i


def _worker(spec: EvaluationSpec, counter, episodes: int, seed: int, results) -> None:
    """A worker process: build the env and policy, run episodes until none is left."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the calling process's to handle
    server = os.getppid()  # the fork server, which exits with the calling process
    from .evaluation import run_episode

    env = None
    try:
        if spec.imports:
            from ..cli import _import_user_code

            _import_user_code(spec.imports)
        env = spec.make_env()
        policy_for, _ = spec.episode_policies(env, seed=seed)
        if "torch" in sys.modules:  # one thread per process: the processes share the cores
            sys.modules["torch"].set_num_threads(1)
        while (i := _take(counter, episodes)) is not None:
            if os.getppid() != server:  # the calling process is gone: nobody reads the results
                results.cancel_join_thread()
                break
            results.put(("episode", i, run_episode(env, policy_for(seed + i), seed + i)))
    except BaseException as e:  # noqa: BLE001 (everything goes back to the calling process)
        results.put(("error", None, _portable(e)))
    finally:
        if env is not None:
            env.close()


def run_parallel(spec: EvaluationSpec, *, episodes: int, seed: int, workers: int, first: int,
                 run_own: Callable[[int], Any], done: Callable[[int, Any], None],
                 min_parallel_s: float | None = None) -> int:
    """Run episodes ``0 .. episodes - 1`` (seeds ``seed + i``) here and in up to ``workers - 1`` worker
    processes; the number of processes that ran them.

    This process runs episodes ``0 .. first - 1`` itself (the recorded ones), then takes the next free
    index like the workers do; ``run_own(i)`` runs episode ``i`` here and returns its result. The workers
    start after this process's first episode, when the episodes left would take longer than
    ``min_parallel_s`` (default :data:`MIN_PARALLEL_S`) at its pace; otherwise this process runs them all.
    ``done(i, result)`` is called here for each finished episode, in the order they finish. On return
    every episode is done; on an exception (Ctrl-C included) the workers are stopped first.
    """
    min_parallel_s = MIN_PARALLEL_S if min_parallel_s is None else min_parallel_s
    ctx = mp.get_context(START_METHOD)
    counter = ctx.Value("q", max(first, 1))  # episode 0 is this process's, recorded or not
    results = ctx.Queue()
    procs = [ctx.Process(target=_worker, args=(spec, counter, episodes, seed, results), daemon=True,
                         name=f"at-suite-worker-{k + 1}") for k in range(workers - 1)]
    finished = 0

    def receive(timeout: float | None) -> bool:
        nonlocal finished
        try:
            kind, i, payload = results.get(timeout=timeout) if timeout else results.get_nowait()
        except queue.Empty:
            return False
        if kind == "error":
            error, text = payload
            raise error from _RemoteTraceback(f"\n\"\"\"\n{text}\"\"\"")
        finished += 1
        done(i, payload)
        return True

    def check_alive() -> None:
        dead = [p for p in procs if p.exitcode not in (None, 0)]
        if dead and not receive(None):  # an error it sent before it died is the better report
            from .evaluation import EvaluationError

            raise EvaluationError(f"workers: worker process {dead[0].pid} exited with code {dead[0].exitcode} "
                                  f"({finished}/{episodes} episodes finished)")

    try:
        started = time.perf_counter()
        finished += 1
        done(0, run_own(0))
        if (episodes - 1) * (time.perf_counter() - started) <= min_parallel_s:
            procs = []
        for p in procs:
            p.start()
        for i in range(1, first):
            finished += 1
            done(i, run_own(i))
        while (i := _take(counter, episodes)) is not None:
            finished += 1
            done(i, run_own(i))
            while receive(None):
                pass
            check_alive()
        while finished < episodes:
            if receive(_POLL_S):
                continue
            check_alive()
            if all(p.exitcode is not None for p in procs) and not receive(1.0):
                from .evaluation import EvaluationError

                raise EvaluationError(f"workers: the workers ended with {episodes - finished} episode(s) not sent back")
    except KeyboardInterrupt:
        try:  # keep what has arrived
            while receive(None):
                pass
        except Exception:  # noqa: BLE001 (a worker's error after Ctrl-C: the stop is what is reported)
            pass
        raise
    finally:  # every episode is in (or the evaluation stops): a worker still running holds none
        for p in procs:
            if p.is_alive():
                p.terminate()
        for p in procs:
            if p.pid is not None:
                p.join()
        results.close()
        results.cancel_join_thread()
    return 1 + len(procs)
