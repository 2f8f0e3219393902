"""Reachability of a template's waypoints: inverse kinematics over the env's own randomisation.

:func:`check_reach` builds the template's env once and resets it ``samples`` times (``reset(seed=seed + i)``:
the env's object placement, the robot's initial joint noise and any placement noise of the template, as an
episode would get them). At each placement it resolves every waypoint of every action where the env
resolved its own action at reset, and solves inverse kinematics for the waypoint's pose with the env's
:class:`~at_suite.controllers.PostureSolver` (the one the ``'waypoint'`` null-space posture uses), from
the previous waypoint's solution (the reset configuration for the first), then from the solver's
restarts. No physics is stepped beyond what ``reset`` does.

A waypoint is reachable at a placement when some arm configuration inside the joint limits puts the
end-effector site on it as the env's sequencer judges a waypoint reached
(:meth:`~at_suite.sequencer.WaypointSequencer.within_tolerance`): the position within its position
tolerance (or the env's ``position_tolerance``) and, only where the waypoint sets one, the orientation
within its orientation tolerance; the gripper is not the arm's to reach. The configuration is the
posture solver's exact solution (its own tolerance, 1e-3 m and rad) when there is one, else a solution
of the waypoint's tolerances (:class:`_ToleranceSolver`: the position solved exactly, the orientation only
where it is more than half its tolerance off, or left free where the waypoint sets none), checked with the
sequencer's rule. Its margin there is the smallest distance (rad) of a joint of that solution from its
limits. Self-collisions and collisions with the scene are not checked; a tracked waypoint is checked where
it is at reset.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .. import checks
from .. import geometry as geo
from ..errors import ConfigError
from ..sequencer import WaypointErrors
from ..templates import AffordanceTemplate, WaypointTarget, load

__all__ = ["ReachError", "WaypointReachResult", "ReachReport", "check_reach", "format_report",
           "DEFAULT_SAMPLES", "DEFAULT_MAX_UNREACHABLE"]

DEFAULT_SAMPLES = 20
"""Placements :func:`check_reach` draws when not told."""
DEFAULT_MAX_UNREACHABLE = 0.1
"""Fraction of placements in which a waypoint may be unreachable before the check fails."""


class ReachError(ConfigError):
    """A bad argument of :func:`check_reach`, or a template whose env has no waypoints to check."""


@dataclass(frozen=True)
class WaypointReachResult:
    """One waypoint over the placements: how often it was reachable and how close to the joint limits.

    ``min_margin``: the smallest joint-limit margin (rad) of its solutions over the placements where it
    was reachable (None where it never was; ``inf`` for an arm without joint limits).
    ``unreachable_seeds``: the reset seeds of the placements where it was not reachable.
    """

    action: str
    index: int
    label: str
    frame: str
    samples: int
    reachable: int
    min_margin: float | None
    unreachable_seeds: tuple[int, ...]

    @property
    def fraction(self) -> float:
        """Fraction of the placements in which the waypoint was reachable."""
        return self.reachable / self.samples

    @property
    def unreachable_fraction(self) -> float:
        """Fraction of the placements in which it was not."""
        return (self.samples - self.reachable) / self.samples

    @property
    def name(self) -> str:
        """``action 'label'``, as reports name it."""
        return f"{self.action} {self.label!r}"

    def to_dict(self) -> dict[str, Any]:
        return {"action": self.action, "index": self.index, "label": self.label, "frame": self.frame,
                "samples": self.samples, "reachable": self.reachable, "fraction": self.fraction,
                "min_margin": self.min_margin, "unreachable_seeds": list(self.unreachable_seeds)}


@dataclass(frozen=True)
class ReachReport:
    """:func:`check_reach`'s result for one template: every waypoint of every action, in order.

    The check fails (``not ok``) when a waypoint is unreachable in more than ``max_unreachable`` of the
    ``samples`` placements (reset seeds ``seed`` to ``seed + samples - 1``).
    """

    template: str
    env: str
    samples: int
    seed: int
    max_unreachable: float
    waypoints: tuple[WaypointReachResult, ...]

    @property
    def failing(self) -> tuple[WaypointReachResult, ...]:
        """The waypoints unreachable in more than ``max_unreachable`` of the placements."""
        return tuple(w for w in self.waypoints if w.unreachable_fraction > self.max_unreachable + 1e-12)

    @property
    def ok(self) -> bool:
        """Whether no waypoint fails the check."""
        return not self.failing

    def to_dict(self) -> dict[str, Any]:
        return {"template": self.template, "env": self.env, "samples": self.samples, "seed": self.seed,
                "max_unreachable": self.max_unreachable, "ok": self.ok,
                "failing": [w.name for w in self.failing],
                "waypoints": [w.to_dict() for w in self.waypoints]}


def _margin(q: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> float:
    """Smallest distance (rad) of a joint of ``q`` from its limits (``inf`` without limits)."""
    return float(np.min(np.minimum(q - lower, upper - q)))


class _ToleranceSolver:
    """Damped least squares to a waypoint's tolerances: the position error is solved to zero, the
    orientation error only beyond half the orientation tolerance (not at all when the waypoint sets none);
    it stops at the first configuration the sequencer's rule ``accept(position error, orientation error)``
    takes. Joints are clipped to their limits after every step, as the posture solver's are."""

    def __init__(self, env: Any, lower: np.ndarray, upper: np.ndarray, iterations: int = 300,
                 damping: float = 1e-4) -> None:
        import mujoco

        self._mujoco = mujoco
        self.model = env.mj_model
        self.site_id = int(env.eef_site_id)
        self.qpos_idx = np.asarray(env.arm_qpos_indexes, dtype=int)
        self.dof_idx = np.asarray(env.arm_qvel_indexes, dtype=int)
        self.lower, self.upper = lower, upper
        self.iterations, self.damping = int(iterations), float(damping)
        self._data = mujoco.MjData(self.model)
        self._jacp = np.zeros((3, self.model.nv))
        self._jacr = np.zeros((3, self.model.nv))

    def solve(self, qpos: np.ndarray, q_start: np.ndarray, world_pos: np.ndarray, world_R: np.ndarray,
              orientation_tolerance: float | None, accept: Any) -> np.ndarray | None:
        mj, m, d = self._mujoco, self.model, self._data
        d.qpos[:] = qpos
        d.qpos[self.qpos_idx] = np.clip(q_start, self.lower, self.upper)
        for _ in range(self.iterations):
            mj.mj_kinematics(m, d)
            mj.mj_comPos(m, d)
            R = d.site_xmat[self.site_id].reshape(3, 3)
            e_pos = world_pos - d.site_xpos[self.site_id]
            e_rot = geo.axis_angle(world_R @ R.T)
            angle = float(np.linalg.norm(e_rot))
            if accept(float(np.linalg.norm(e_pos)), angle):
                return d.qpos[self.qpos_idx].copy()
            mj.mj_jacSite(m, d, self._jacp, self._jacr, self.site_id)
            if orientation_tolerance is None:
                J, e = self._jacp[:, self.dof_idx], e_pos
            else:
                beyond = max(0.0, angle - 0.5 * orientation_tolerance)
                e = np.concatenate([e_pos, e_rot * (beyond / angle) if angle > 0.0 else e_rot])
                J = np.vstack([self._jacp[:, self.dof_idx], self._jacr[:, self.dof_idx]])
            step = J.T @ np.linalg.solve(J @ J.T + self.damping * np.eye(len(e)), e)
            d.qpos[self.qpos_idx] = np.clip(d.qpos[self.qpos_idx] + 0.5 * step, self.lower, self.upper)
        return None


class _Solver:
    """The env's posture solver (exact poses), then :class:`_ToleranceSolver` (the waypoint's tolerances,
    judged by the env's sequencer)."""

    def __init__(self, env: Any) -> None:
        self.env = env
        self.exact = env.make_posture_solver()
        self.tolerant = _ToleranceSolver(env, self.exact.lower, self.exact.upper)

    def solve(self, qpos: np.ndarray, q_start: np.ndarray, target: WaypointTarget) -> np.ndarray | None:
        """The first solution from ``q_start``, then from each restart, exact first; None when there is none."""
        world_pos, world_rot = self.env.to_world(target.position, target.rotation)
        q = self.exact.first(qpos, q_start, world_pos, world_rot)
        if q is not None:
            return q
        sequencer = self.env.sequencer

        def accept(position_error: float, orientation_error: float) -> bool:
            return sequencer.within_tolerance(WaypointErrors(position_error, orientation_error, 0.0), target)

        for start in (q_start, *self.exact.restarts):
            q = self.tolerant.solve(qpos, start, world_pos, world_rot, target.tolerance.orientation, accept)
            if q is not None:
                return q
        return None


def _build_env(template: AffordanceTemplate, env_kwargs: Mapping[str, Any]) -> Any:
    from ..envs import WaypointEnv, env_class

    cls = env_class(template.env)
    if not issubclass(cls, WaypointEnv):
        raise ReachError(f"template: '{template.name}' is written for env {template.env}, which poses its "
                         f"waypoints while it runs; only the templates of waypoint envs can be checked for reach")
    if "template" in env_kwargs:
        raise ReachError("env_kwargs: 'template' is the template checked; give it as check_reach's first argument")
    return cls(template=template, **env_kwargs)


def check_reach(template: str | Path | Mapping | AffordanceTemplate, *, samples: int = DEFAULT_SAMPLES,
                seed: int = 0, max_unreachable: float = DEFAULT_MAX_UNREACHABLE,
                env_kwargs: Mapping[str, Any] | None = None, progress: bool = False) -> ReachReport:
    """Check that every waypoint of every action of ``template`` is reachable (see the module's docstring).

    ``template``: a file, a builtin name, a mapping or a loaded template, for a waypoint env
    (:class:`~at_suite.envs.manipulation.waypoint.WaypointEnv`). ``samples`` (>= 1) placements, reset
    seeds ``seed`` (>= 0) and up; ``max_unreachable``: the fraction in [0, 1] of the placements in
    which a waypoint may be unreachable (the report's ``ok``); ``env_kwargs``: more arguments of the env
    (a robot, its initialization noise, ``placement_noise``); ``progress``: a progress bar over the
    placements on a terminal. Raises :class:`ReachError` for a bad argument or an env that poses its
    waypoints while it runs, and the loader's and env's errors for a bad template.
    """
    samples = checks.integer("samples", samples, ReachError, minimum=1)
    seed = checks.integer("seed", seed, ReachError, minimum=0)
    max_unreachable = checks.in_interval("max_unreachable", max_unreachable, ReachError, 0.0, 1.0)
    env_kwargs = {} if env_kwargs is None else checks.mapping("env_kwargs", env_kwargs, ReachError)
    loaded = load(template)
    env = _build_env(loaded, env_kwargs)
    try:
        found = _placements(env, loaded, samples, seed, progress)
    finally:
        env.close()
    rows = []
    for (action, index), results in found.items():
        spec = loaded.action(action).waypoints_spec[index]
        margins = [m for _, m in results if m is not None]
        rows.append(WaypointReachResult(
            action=action, index=index, label=spec.label or f"#{index}", frame=spec.frame, samples=samples,
            reachable=len(margins), min_margin=min(margins) if margins else None,
            unreachable_seeds=tuple(s for s, m in results if m is None)))
    return ReachReport(template=loaded.name, env=loaded.env, samples=samples, seed=seed,
                       max_unreachable=max_unreachable, waypoints=tuple(rows))


def _placements(env: Any, template: AffordanceTemplate, samples: int, seed: int,
                progress: bool) -> dict[tuple[str, int], list[tuple[int, float | None]]]:
    """Per (action, waypoint index): (reset seed, margin or None when unreachable) of every placement."""
    from tqdm.auto import tqdm

    solver = _Solver(env)
    lower, upper = solver.exact.lower, solver.exact.upper
    found: dict[tuple[str, int], list[tuple[int, float | None]]] = {
        (a.name, i): [] for a in template.actions for i in range(len(a))}
    own = template.action(env.action_name)
    root_T_first = own.waypoints()[0].pose
    # disable=None: the bar only on a terminal
    for s in tqdm(range(seed, seed + samples), desc=f"reach {template.name}", unit="placement",
                  disable=None if progress else True, leave=False):
        env.reset(seed=s)
        qpos = env.sim.data.qpos.copy()
        q_reset = qpos[env.arm_qpos_indexes].copy()
        # the root where the env resolved its own action at this reset (anchor, placement error and all)
        base_T_root = geo.compose(env.targets[0].pose, geo.invert(root_T_first))
        for action in template.actions:
            q_start = q_reset
            solved: dict[bytes, np.ndarray | None] = {}  # waypoints at the same pose (a gripper step) once
            for target in action.waypoints(base_T_root):
                key = target.pose.tobytes() + repr(target.tolerance).encode()
                if key not in solved:
                    solved[key] = solver.solve(qpos, q_start, target)
                q = solved[key]
                found[(action.name, target.index)].append((s, None if q is None else _margin(q, lower, upper)))
                if q is not None:
                    q_start = q
    return found


def _fmt_margin(m: float | None) -> str:
    if m is None:
        return "-"
    return "inf" if math.isinf(m) else f"{m:.3f}"


def format_report(report: ReachReport, indent: str = "  ") -> list[str]:
    """The lines ``at-suite validate --reach`` prints: a heading, one row per waypoint (failing ones
    marked ``UNREACHABLE``), and a verdict naming the failing waypoints."""
    last = report.seed + report.samples - 1
    seeds = f"seed {report.seed}" if report.samples == 1 else f"seeds {report.seed}-{last}"
    lines = [f"reach over {report.samples} placement{'s' if report.samples != 1 else ''} of {report.env} "
             f"({seeds}), at most {report.max_unreachable:.0%} unreachable:"]
    rows = [["action", "#", "label", "reachable", "min margin (rad)", ""]]
    failing = set(report.failing)
    for w in report.waypoints:
        rows.append([w.action, str(w.index), w.label, f"{w.fraction:.0%} ({w.reachable}/{w.samples})",
                     _fmt_margin(w.min_margin), "UNREACHABLE" if w in failing else ""])
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    lines.extend(indent + "  ".join(c.ljust(wd) for c, wd in zip(r, widths)).rstrip() for r in rows)
    if report.ok:
        lines.append("reach: OK")
    else:
        worst = ", ".join(f"{w.name} ({w.unreachable_fraction:.0%} unreachable)" for w in report.failing)
        lines.append(f"reach: unreachable: {worst}")
    return lines
