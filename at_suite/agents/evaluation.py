"""Run a policy for N seeded episodes and summarise: the JSON shared by ``at-suite run`` and ``evaluate``.

The env says what task it is: :func:`evaluate` reads the env name (``GymnasiumEnv.env_name``) and the
template and action names (``template_name``, ``action_name`` of the inner robosuite env) from it, and
each :class:`EpisodeResult` carries the labels of its waypoints. A task without waypoints (its ``info``
has no ``waypoints_reached`` or error keys) gets 0 waypoints and non-finite final errors, which the JSON
writes as ``null`` with a note.

Task metrics are the env's (the metrics hook of :class:`~at_suite.envs.core.CoreMixin`): the inner
robosuite env's ``episode_metrics(infos)`` turns an episode's step ``info`` into
:attr:`EpisodeResult.task_metrics`, its ``summarise_metrics(per_episode, successes)`` turns those into
the summary that :meth:`EvaluationResult.to_dict` adds to the top level, and its ``metric_formats`` say
how :func:`format_metrics` prints them. Push records pushes, invalid actions, control steps and the final
distance (:func:`at_suite.tasks.push.push_episode_metrics`); Navigation collisions, timeouts and path
length. A task without metrics (the waypoint envs) has neither in its JSON.

A KeyboardInterrupt (Ctrl-C) during :func:`evaluate` ends it with :class:`EvaluationInterrupted`, a
KeyboardInterrupt that carries the episodes that finished (``result``, marked ``interrupted``), so that
callers that only know KeyboardInterrupt stop as before and those that want the partial result have it.
The JSON is written by :func:`at_suite.outputs.write_json_atomic` (re-exported here).

``evaluate(..., workers=N, spec=...)`` spreads the episodes over processes with the results of one
(:mod:`at_suite.agents.parallel`).
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from ..envs.gymnasium_env import GymnasiumEnv
from ..errors import ATSuiteError
from ..outputs import NON_FINITE_KEY, temporary_sibling, write_json_atomic

if TYPE_CHECKING:
    from .parallel import EvaluationSpec

__all__ = ["Policy", "start_episode", "EpisodeResult", "EvaluationResult", "EvaluationError", "EvaluationInterrupted", "run_episode",
           "evaluate", "format_metrics", "task_summary", "COMMON_SUMMARY_KEYS", "STEP_KEY", "EVAL_WALL_TIME_KEY",
           "WORKERS_KEY", "write_json_atomic"]


def _no_summary(per_episode: list[dict[str, float]], successes: list[bool]) -> dict[str, float]:
    return {}


class EvaluationError(ATSuiteError, ValueError):
    """An evaluation was asked for with invalid arguments (episode count, video without rgb_array rendering)."""


class EvaluationInterrupted(KeyboardInterrupt):
    """Ctrl-C during :func:`evaluate`; ``result`` holds the episodes that finished (``interrupted=True``)."""

    def __init__(self, result: "EvaluationResult"):
        super().__init__(f"evaluation interrupted after {len(result.episodes)} episode(s)")
        self.result = result


class Policy(Protocol):
    """Anything with stable-baselines3's ``predict``. A policy that keeps state within an episode may
    also define ``start_episode()``: :func:`run_episode` calls it after each reset; and
    ``episode_record()``, a JSON-ready dict of what it did in the episode (for
    :attr:`EpisodeResult.policy_record`)."""

    def predict(self, observation: np.ndarray, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]: ...


@dataclass
class EpisodeResult:
    """One episode's outcome.

    The ``final_*_error`` fields are the errors at the last step to the waypoint that was current then:
    the last waypoint after a success, but the not-yet-reached one when the episode ended early
    (truncated), not necessarily the sequence's final waypoint. ``waypoint_labels`` are the episode's
    waypoints' labels (``"#i"`` for an unlabelled one); ``reached_at`` the step at which each was reached.
    ``task_metrics``: the env's ``episode_metrics`` of its steps (written only when there are some).
    ``policy_record``: the policy's ``episode_record()`` (e.g. the pushes of ``rl-push``; written only when
    it has one and it is not empty).
    """

    seed: int
    success: bool
    steps: int
    waypoints_reached: int
    n_waypoints: int
    final_position_error: float
    final_orientation_error: float
    final_gripper_error: float
    wall_time: float
    reached_at: list[int] = field(default_factory=list)
    waypoint_labels: list[str] = field(default_factory=list)
    task_state: dict[str, float] = field(default_factory=dict)
    # "return" is a keyword: stored as episode_return, written as "return"
    episode_return: float = 0.0
    task_metrics: dict[str, float] = field(default_factory=dict)
    policy_record: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["return"] = d.pop("episode_return")
        for optional in ("task_metrics", "policy_record"):
            if not d[optional]:
                del d[optional]
        return d


@dataclass
class EvaluationResult:
    """Summary over episodes, in the documented JSON shape; ``interrupted``: stopped by Ctrl-C, so
    ``episodes`` holds fewer than were asked for. ``summarise_metrics`` and ``metric_formats`` are the
    env's (:func:`evaluate` passes them; by default none). ``success``: the success the episodes were judged
    by, as the env reports it (its ``success_report()``: ``{"source": "template", "success": <as the template
    writes it>}``, or ``{"source": "env"}``, the env's default)."""

    env: str
    template: str | None
    action: str | None
    policy: str
    episodes: list[EpisodeResult]
    interrupted: bool = False
    success: Mapping[str, Any] = field(default_factory=lambda: {"source": "env"})
    summarise_metrics: Callable[[list[dict[str, float]], list[bool]], dict[str, float]] = \
        field(default=_no_summary, repr=False, compare=False)
    metric_formats: Mapping[str, tuple] = field(default_factory=dict, repr=False, compare=False)
    workers: int = field(default=1, compare=False)
    """The processes that ran the episodes (not in :meth:`to_dict`: the episodes do not depend on it)."""

    def metric_summary(self) -> dict[str, float]:
        """The env's summary of the episodes' task metrics ({} without episodes)."""
        if not self.episodes:
            return {}
        return dict(self.summarise_metrics([e.task_metrics for e in self.episodes],
                                           [e.success for e in self.episodes]))

    @property
    def success_rate(self) -> float:
        return float(np.mean([e.success for e in self.episodes])) if self.episodes else 0.0

    def to_dict(self) -> dict[str, Any]:
        returns = np.array([e.episode_return for e in self.episodes], dtype=float)
        per = [e.to_dict() for e in self.episodes]
        return {
            "env": self.env, "template": self.template, "action": self.action, "success": dict(self.success),
            "policy": self.policy,
            "episodes": len(self.episodes), "interrupted": self.interrupted, "success_rate": self.success_rate,
            "return_mean": float(returns.mean()) if len(returns) else 0.0,
            "return_std": float(returns.std()) if len(returns) else 0.0,
            "steps_mean": float(np.mean([e.steps for e in self.episodes])) if per else 0.0,
            "waypoints_reached_mean": float(np.mean([e.waypoints_reached for e in self.episodes])) if per else 0.0,
            "final_position_error_median": _median(e.final_position_error for e in self.episodes),
            "final_orientation_error_median": _median(e.final_orientation_error for e in self.episodes),
            "final_gripper_error_median": _median(e.final_gripper_error for e in self.episodes),
            **self.metric_summary(),
            "wall_time": float(sum(e.wall_time for e in self.episodes)),
            "per_episode": per,
        }


def _median(values) -> float:
    v = list(values)
    return float(np.median(v)) if v else 0.0


def format_metrics(metrics: Mapping[str, float], formats: Mapping[str, tuple] | None = None) -> str:
    """``"label value, ..."`` of ``metrics`` in their order. ``formats`` maps a key to ``(label, format spec[,
    scale[, unit]])``; a key it does not name prints as its name with spaces, a ``*_rate`` as a
    percentage, anything else with 3 significant digits. A non-finite value (or ``None``) prints ``n/a``.
    The format spec ``"flag"`` (a 0/1 outcome) prints the label alone when the value is non-zero and
    nothing when it is 0."""
    parts = []
    for key, value in metrics.items():
        fmt = tuple((formats or {}).get(key, ()))
        label = fmt[0] if fmt else key.replace("_", " ")
        spec = fmt[1] if len(fmt) > 1 else (".0%" if key.endswith("_rate") else ".3g")
        scale = float(fmt[2]) if len(fmt) > 2 else 1.0
        unit = fmt[3] if len(fmt) > 3 else ""
        finite = value is not None and np.isfinite(value)
        if spec == "flag":
            if finite and value:
                parts.append(label)
            continue
        parts.append(f"{label} {format(scale * float(value), spec) + unit if finite else 'n/a'}")
    return ", ".join(parts)


STEP_KEY = "step"
"""The training step of an ``evaluations.json`` entry (an evaluation summary plus this key and
:data:`EVAL_WALL_TIME_KEY`; its ``wall_time`` is the training time so far)."""

EVAL_WALL_TIME_KEY = "eval_wall_time"
"""The evaluation's own duration (s) in an ``evaluations.json`` entry (and in the JSON of ``at-suite run``
and ``evaluate``, whose ``wall_time`` is the sum of the episodes' times, whichever process ran them)."""

WORKERS_KEY = "workers"
"""The number of processes that ran the episodes, in the JSON of ``at-suite run`` and ``evaluate``."""

COMMON_SUMMARY_KEYS = frozenset(EvaluationResult(env="", template=None, action=None, policy="", episodes=[])
                                .to_dict()) | {STEP_KEY, EVAL_WALL_TIME_KEY, WORKERS_KEY, NON_FINITE_KEY}
"""The keys of every evaluation summary (and of an ``evaluations.json`` entry), whatever its env."""


def task_summary(summary: Mapping[str, Any]) -> dict[str, Any]:
    """The env's summary metrics in an evaluation summary (:meth:`EvaluationResult.to_dict`, or an
    ``evaluations.json`` / ``run.json`` entry): every key but :data:`COMMON_SUMMARY_KEYS`."""
    return {k: v for k, v in summary.items() if k not in COMMON_SUMMARY_KEYS}


def _no_metrics(infos: list[dict[str, Any]]) -> dict[str, float]:
    return {}


def start_episode(policy: Policy) -> None:
    """Tell ``policy`` that an episode has begun (its ``start_episode()``, where it has one: a policy
    with state within an episode); call it after each reset."""
    start = getattr(policy, "start_episode", None)
    if start is not None:
        start()


def run_episode(env: GymnasiumEnv, policy: Policy, seed: int, deterministic: bool = True,
                on_frame: Callable[[np.ndarray], None] | None = None, frame_every: int = 2) -> EpisodeResult:
    """One episode from ``reset(seed=seed)`` until terminated or truncated."""
    inner = env.unwrapped.robosuite_env
    t0 = time.perf_counter()
    obs, info = env.reset(seed=seed)
    start_episode(policy)
    if on_frame is not None:
        on_frame(env.render())
        inner.frame_hook = lambda: on_frame(env.render())  # frames inside a long step (Push's push)
    try:
        return _run_steps(env, inner, policy, seed, obs, deterministic, on_frame, frame_every, t0)
    finally:
        inner.frame_hook = None


def _run_steps(env, inner, policy, seed, obs, deterministic, on_frame, frame_every, t0) -> EpisodeResult:
    total, steps, reached_at, infos = 0.0, 0, [], []
    while True:
        action, _ = policy.predict(obs, deterministic=deterministic)
        obs, reward, terminated, truncated, info = env.step(action)
        total += reward
        steps += 1
        infos.append(info)
        reached_at += [steps] * sum(1 for kind, *_ in info.get("events", ()) if kind in ("reached", "loop"))
        if on_frame is not None and steps % frame_every == 0:
            on_frame(env.render())
        if terminated or truncated:
            break
    return EpisodeResult(
        seed=seed, success=bool(info["is_success"]), steps=steps, episode_return=float(total),
        waypoints_reached=int(info.get("waypoints_reached", 0)), n_waypoints=int(info.get("n_waypoints", 0)),
        final_position_error=float(info.get("position_error", np.nan)),
        final_orientation_error=float(info.get("orientation_error", np.nan)),
        final_gripper_error=float(info.get("gripper_error", np.nan)), wall_time=time.perf_counter() - t0,
        reached_at=reached_at,
        waypoint_labels=list(inner.waypoint_labels()),
        task_state={k: float(v) for k, v in inner.task_state().items()},
        task_metrics=dict(getattr(inner, "episode_metrics", _no_metrics)(infos)),
        policy_record=dict(getattr(policy, "episode_record", dict)()),
    )


def evaluate(env: GymnasiumEnv, policy: Policy | Callable[[int], Policy], *, episodes: int, seed: int,
             policy_name: str, progress: bool = True, video: str | Path | None = None, video_episodes: int = 1,
             on_episode: Callable[[int, EpisodeResult], None] | None = None, workers: int = 1,
             spec: "EvaluationSpec | None" = None) -> EvaluationResult:
    """Run ``episodes`` episodes with seeds ``seed, seed + 1, ...``; optionally record the first ones to MP4.

    ``policy`` acts in every episode, or is a function of an episode's seed that returns the episode's
    policy (:meth:`~at_suite.agents.parallel.EvaluationSpec.episode_policies`). ``workers > 1`` runs the
    episodes in this process and ``workers - 1`` worker processes that build the env and policy from
    ``spec`` (see :mod:`at_suite.agents.parallel`): the same episodes as ``workers=1`` when ``policy`` is
    ``spec``'s. The recorded episodes run here, in ``env``. ``on_episode(i, result)`` is called in
    episode order, whichever process finished first.

    The result names the env, template and action as the env reports them (see the module docstring).
    The video is written to a temporary file next to ``video`` and renamed onto it when its last
    episode ends; a Ctrl-C or an error before then removes it (a video is complete or absent).
    Ctrl-C raises :class:`EvaluationInterrupted` with the finished episodes (in seed order).
    """
    from tqdm.auto import tqdm

    if episodes < 1:
        raise EvaluationError(f"episodes: must be >= 1, got {episodes}")
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise EvaluationError(f"workers: must be an integer >= 1, got {workers!r}")
    if workers > 1 and spec is None:
        raise EvaluationError("workers: more than 1 needs spec (the EvaluationSpec the workers build the env "
                              "and policy from)")
    if video is not None and video_episodes < 1:
        raise EvaluationError(f"video_episodes: must be >= 1, got {video_episodes}")
    if video is not None and env.render_mode != "rgb_array":
        raise EvaluationError("video: the environment must be made with render_mode='rgb_array'")
    policy_for = policy if callable(policy) and not hasattr(policy, "predict") else (lambda _seed: policy)
    gym_env = env.unwrapped
    env_name, template, action = (gym_env.env_name, gym_env.robosuite_env.template_name,
                                  gym_env.robosuite_env.action_name)
    writer, video_tmp = None, None
    finished: dict[int, EpisodeResult] = {}
    reported = 0
    interrupted = False

    def finish_video() -> None:
        nonlocal writer, video_tmp
        if writer is not None:
            finished_writer, writer = writer, None
            finished_writer.close()
            os.replace(video_tmp, video)
            video_tmp = None

    def run_own(i: int) -> EpisodeResult:
        """Episode ``i`` in this process (recorded when it is one of the first ``video_episodes``)."""
        record = writer is not None and i < video_episodes
        ep = run_episode(env, policy_for(seed + i), seed + i, on_frame=writer.append_data if record else None)
        if record and i == video_episodes - 1:
            finish_video()  # complete now, whatever happens to the episodes after it
        return ep

    def done(i: int, ep: EpisodeResult) -> None:
        nonlocal reported
        finished[i] = ep
        bar.update(1)
        bar.set_postfix(success=f"{np.mean([r.success for r in finished.values()]):.0%}")
        while reported in finished:  # in episode order
            if on_episode is not None:
                on_episode(reported, finished[reported])
            reported += 1

    try:
        if video is not None:
            import imageio.v2 as imageio

            video = Path(video)
            video.parent.mkdir(parents=True, exist_ok=True)
            video_tmp = temporary_sibling(video, suffix=video.suffix)  # the suffix tells imageio the format
            writer = imageio.get_writer(str(video_tmp), fps=max(1, env.metadata["render_fps"] // 2),
                                        macro_block_size=1)
        own = min(video_episodes, episodes) if writer is not None else 0  # the recorded episodes run here
        workers = min(workers, 1 + episodes - max(own, 1))  # no more workers than episodes to share
        # disable=None: tqdm shows the bar only on a terminal (logs and pipes get the episode lines alone)
        bar = tqdm(total=episodes, desc=f"{env_name}:{action or ''}", unit="ep",
                   disable=None if progress else True, leave=False)
        try:
            if workers == 1:
                for i in range(episodes):
                    done(i, run_own(i))
            else:
                from .parallel import run_parallel

                workers = run_parallel(spec, episodes=episodes, seed=seed, workers=workers, first=own,
                                       run_own=run_own, done=done)
        except KeyboardInterrupt:
            interrupted = True
        finally:
            bar.close()
        if not interrupted:
            finish_video()
    finally:
        if writer is not None:
            writer.close()
        if video_tmp is not None:
            video_tmp.unlink(missing_ok=True)
    inner = gym_env.robosuite_env
    results = [finished[i] for i in sorted(finished)]
    if interrupted and on_episode is not None:  # the episodes that finished after a gap
        for i in sorted(finished):
            if i >= reported:
                on_episode(i, finished[i])
    result = EvaluationResult(env=env_name, template=template, action=action, policy=policy_name,
                              episodes=results, interrupted=interrupted,
                              success=dict(getattr(inner, "success_report", lambda: {"source": "env"})()),
                              summarise_metrics=getattr(inner, "summarise_metrics", _no_summary),
                              metric_formats=dict(getattr(inner, "metric_formats", {})), workers=workers)
    if interrupted:
        raise EvaluationInterrupted(result)
    return result
