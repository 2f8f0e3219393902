"""Advance through an action's waypoints: pure logic, no simulator.

A waypoint is reached when the end effector is within the position tolerance (default 5 cm), the
arm has settled (joint change between two updates below 0.005 rad, as in the seed paper), and,
where the waypoint sets them, the orientation and gripper errors are within tolerance.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from .errors import ATSuiteError, ConfigError
from .geometry import mat_to_quat, norm, quat_angle_between
from .rewards import gripper_error

__all__ = ["WaypointLike", "WaypointErrors", "SequencerEvent", "WaypointSequencer", "WaypointIndexError"]


class WaypointIndexError(ATSuiteError, IndexError):
    """A waypoint index outside the action."""


class WaypointLike(Protocol):
    """What the sequencer needs of a waypoint target (see ``at_suite.templates.WaypointTarget``)."""

    position: np.ndarray
    quat: np.ndarray
    gripper: float

    @property
    def tolerance(self): ...  # noqa: D102  (position: float, orientation: float|None, gripper: float|None)


@dataclass(frozen=True)
class WaypointErrors:
    """Errors to one waypoint: position (m), orientation (rad), gripper (m, :func:`~at_suite.rewards.gripper_error`)."""

    position: float
    orientation: float
    gripper: float


@dataclass(frozen=True)
class SequencerEvent:
    """One change of the current waypoint.

    ``kind`` is ``"reached"`` (tolerances met), ``"forward"``/``"back"``/``"jump"``/``"restart"``
    (commanded) or ``"loop"`` (reached the last waypoint in loop mode and wrapped to the first).
    """

    update: int
    kind: str
    from_index: int
    to_index: int | None


class WaypointSequencer:
    """Holds an action's waypoints and the index of the current one.

    Call :meth:`update` once per control step with the end-effector pose, the two finger joint
    positions and the arm joint positions; it advances when the current waypoint is reached.
    """

    def __init__(self, waypoints: Sequence[WaypointLike], *, position_tolerance: float | None = None,
                 settle_tolerance: float = 0.005, loop: bool = False) -> None:
        if len(waypoints) == 0:
            raise ConfigError("waypoints: a sequencer needs at least one waypoint")
        if settle_tolerance < 0 or (position_tolerance is not None and position_tolerance < 0):
            raise ConfigError("tolerances: must be >= 0")
        self._waypoints = tuple(waypoints)
        self.position_tolerance = position_tolerance
        self.settle_tolerance = float(settle_tolerance)
        self.loop = bool(loop)
        self.events: list[SequencerEvent] = []
        self.index = 0
        self.loops = 0
        self._done = False
        self._updates = 0
        self._last_joints: np.ndarray | None = None

    # -- state -------------------------------------------------------------------------------
    @property
    def waypoints(self) -> tuple[WaypointLike, ...]:
        return self._waypoints

    def __len__(self) -> int:
        return len(self._waypoints)

    @property
    def current(self) -> WaypointLike:
        """The waypoint being approached (the last one once done)."""
        return self._waypoints[self.index]

    @property
    def done(self) -> bool:
        """True once the last waypoint was reached (never in loop mode)."""
        return self._done

    @property
    def reached(self) -> int:
        """Number of waypoints reached so far in this pass (all of them once done)."""
        return len(self._waypoints) if self._done else self.index

    @property
    def progress(self) -> float:
        """Fraction of the waypoints reached, in [0, 1]."""
        return self.reached / len(self._waypoints)

    # -- evaluation --------------------------------------------------------------------------
    def errors(self, ee_pos: np.ndarray, ee_quat: np.ndarray, finger_qpos: np.ndarray,
               waypoint: WaypointLike | None = None) -> WaypointErrors:
        """Errors of the given (default: current) waypoint.

        ``ee_quat`` is (w, x, y, z); ``finger_qpos`` the two finger joint positions, compared with the
        waypoint's opening by :func:`~at_suite.rewards.gripper_error`.
        """
        wp = self.current if waypoint is None else waypoint
        pos = norm(np.asarray(ee_pos, dtype=float) - wp.position)
        ori = float(quat_angle_between(ee_quat, wp.quat))
        grip = float(gripper_error(finger_qpos, float(wp.gripper)))
        return WaypointErrors(pos, ori, grip)

    def tolerances(self, waypoint: WaypointLike | None = None) -> tuple[float, float, float]:
        """The position (m), orientation (rad) and gripper (m) tolerances :meth:`within_tolerance` checks
        for ``waypoint`` (the current one by default), ``inf`` for a quantity it does not check."""
        tol = (self.current if waypoint is None else waypoint).tolerance
        pos_tol = self.position_tolerance if self.position_tolerance is not None else tol.position
        return (float(pos_tol), math.inf if tol.orientation is None else float(tol.orientation),
                math.inf if tol.gripper is None else float(tol.gripper))

    def within_tolerance(self, errors: WaypointErrors, waypoint: WaypointLike | None = None) -> bool:
        """Whether the errors meet the waypoint's tolerances (:meth:`tolerances`; settling not included).
        A NaN error never counts as within; a quantity not checked is ignored, NaN or not."""
        pos_tol, ori_tol, grip_tol = self.tolerances(waypoint)
        return bool(errors.position <= pos_tol
                    and (ori_tol == math.inf or errors.orientation <= ori_tol)
                    and (grip_tol == math.inf or errors.gripper <= grip_tol))

    def update(self, ee_pos: np.ndarray, ee_quat: np.ndarray, finger_qpos: np.ndarray,
               joint_pos: np.ndarray) -> bool:
        """Feed one control step's state; returns True when the current waypoint was just reached."""
        if not self._settle(joint_pos):
            return False
        return self._reach(ee_pos, ee_quat, finger_qpos)

    def update_rotation(self, ee_pos: np.ndarray, ee_rot: np.ndarray, finger_qpos: np.ndarray,
                        joint_pos: np.ndarray) -> bool:
        """:meth:`update` with the end effector's rotation matrix in place of its quaternion (converted by
        :func:`~at_suite.geometry.mat_to_quat` only when the errors are checked: the arm settled, not done)."""
        if not self._settle(joint_pos):
            return False
        return self._reach(ee_pos, mat_to_quat(ee_rot), finger_qpos)

    def _settle(self, joint_pos: np.ndarray) -> bool:
        """Count the update and remember the joints; whether the errors are to be checked (settled, not done)."""
        self._updates += 1
        joints = np.asarray(joint_pos, dtype=float).copy()
        settled = (self._last_joints is not None and self._last_joints.shape == joints.shape
                   and norm(joints - self._last_joints) < self.settle_tolerance)
        self._last_joints = joints
        return settled and not self._done

    def _reach(self, ee_pos: np.ndarray, ee_quat: np.ndarray, finger_qpos: np.ndarray) -> bool:
        """Advance when the current waypoint's tolerances are met; whether they were."""
        if not self.within_tolerance(self.errors(ee_pos, ee_quat, finger_qpos)):
            return False
        last = len(self._waypoints) - 1
        if self.index < last:
            self._move(self.index + 1, "reached")
        elif self.loop:
            self.loops += 1
            self._move(0, "loop")
        else:
            self.events.append(SequencerEvent(self._updates, "reached", self.index, None))
            self._done = True
        return True

    def set_waypoints(self, waypoints: Sequence[WaypointLike]) -> None:
        """Replace the waypoints by as many moved ones (a tracked frame's targets, re-resolved); the
        index, events and settle memory stay. :class:`ConfigError` for another number of waypoints."""
        waypoints = tuple(waypoints)
        if len(waypoints) != len(self._waypoints):
            raise ConfigError(f"waypoints: expected {len(self._waypoints)} waypoints, got {len(waypoints)}")
        self._waypoints = waypoints

    # -- commands ----------------------------------------------------------------------------
    def _move(self, to: int, kind: str) -> None:
        self.events.append(SequencerEvent(self._updates, kind, self.index, to))
        self.index = to
        self._done = False

    def forward(self) -> None:
        """Skip to the next waypoint (after the last one: wrap in loop mode, else mark done)."""
        if self.index < len(self._waypoints) - 1:
            self._move(self.index + 1, "forward")
        elif self.loop:
            self.loops += 1
            self._move(0, "loop")
        elif not self._done:
            self.events.append(SequencerEvent(self._updates, "forward", self.index, None))
            self._done = True

    def back(self) -> None:
        """Go back one waypoint (stays at the first)."""
        self._move(max(self.index - 1, 0), "back")

    def jump(self, index: int) -> None:
        """Make waypoint ``index`` current (negative indices count from the end)."""
        n = len(self._waypoints)
        if not -n <= index < n:
            raise WaypointIndexError(f"waypoint index {index} out of range for {n} waypoints")
        self._move(index % n, "jump")

    def restart(self) -> None:
        """Back to the first waypoint, clearing done, the loop count and the settle memory."""
        self._move(0, "restart")
        self.loops = 0
        self._last_joints = None
