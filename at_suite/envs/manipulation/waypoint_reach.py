"""WaypointReach: the training environment of the general waypoint-following agent."""

from __future__ import annotations

from typing import Any

import numpy as np

from ... import geometry as geo
from ...templates import GRIPPER_OPEN, Tolerance, WaypointTarget
from ..arguments import EnvConfigError, check_box, check_interval, check_positive, check_positive_int
from .waypoint import WaypointEnv

__all__ = ["WaypointReach", "PAPER_WORKSPACE"]

PAPER_WORKSPACE = ((-0.14, 0.03), (-0.25, 0.10), (0.88, 1.16))
"""The seed paper's goal box (world frame, m): X, Y, Z ranges."""

DEFAULT_WORKSPACE = ((-0.20, 0.12), (-0.30, 0.20), (0.88, 1.12))
"""Default goal box (world frame, m): the valve and door waypoints with margin, and the paper's box up to
z 1.12 m, without the unreachable corners of a box reaching z 1.20 m and x -0.25 m (servo success
with 45 deg orientation goals: docs/experiments.md)."""


class WaypointReach(WaypointEnv):
    """Reach a sequence of random waypoints: position, orientation and gripper goals.

    **Description.** Each episode samples ``n_waypoints`` targets: a position uniform in the
    ``workspace`` box (world frame), an orientation within ``orientation_cone`` (rad) of the start
    orientation (uniform angle, uniform axis), and the gripper open or closed with equal chance. The
    sequencer advances through them exactly as in the task environments, so an agent trained here
    runs every template unchanged. The table stays, as an obstacle, below the box.

    **Action.** OSC_POSE deltas (6, in [-1, 1]) and the gripper (1: -1 opens, +1 closes).

    **Observation.** Same layout as every :class:`~at_suite.envs.manipulation.waypoint.WaypointEnv`.

    **Reward.** :func:`at_suite.rewards.waypoint_reward` against the current waypoint.

    **Success.** Every waypoint reached: within ``position_tolerance`` (default 2 cm),
    ``orientation_tolerance`` (default 5 deg) and ``gripper_tolerance``, with the arm settled.

    **Termination / truncation.** Terminates on success only with ``terminate_on_success=True``;
    truncates at ``horizon`` (default 100 steps per waypoint).

    **Arguments.** ``n_waypoints``, ``workspace`` ((x_lo, x_hi), (y_lo, y_hi), (z_lo, z_hi)),
    ``orientation_cone``, ``position_tolerance``, ``orientation_tolerance``, ``gripper_tolerance``;
    the rest as :class:`~at_suite.envs.manipulation.waypoint.WaypointEnv` and robosuite.
    """

    DEFAULT_TEMPLATE = None
    TASK_STATE_KEYS = {}  # no task objects: success is every waypoint reached

    def __init__(
        self,
        robots: str | list[str] = "Panda",
        *,
        n_waypoints: int = 3,
        workspace: tuple[tuple[float, float], ...] = DEFAULT_WORKSPACE,
        orientation_cone: float = np.deg2rad(45),
        position_tolerance: float = 0.02,
        orientation_tolerance: float | None = np.deg2rad(5),
        gripper_tolerance: float | None = 0.01,
        horizon: int | None = None,
        **kwargs: Any,
    ) -> None:
        if "template" in kwargs or "action" in kwargs:
            raise EnvConfigError("template: WaypointReach samples its own waypoints; it takes no template")
        self.n_waypoints = check_positive_int("n_waypoints", n_waypoints)
        self.workspace = check_box("workspace", workspace, unit="world frame, m")
        self.orientation_cone = check_interval("orientation_cone", orientation_cone, 0.0, np.pi, "rad",
                                               bounds="[0, pi]")
        self.tolerance = Tolerance(
            position=check_positive("position_tolerance", position_tolerance, "m"),
            orientation=check_positive("orientation_tolerance", orientation_tolerance, "rad", none="not checked"),
            gripper=check_positive("gripper_tolerance", gripper_tolerance, "m", none="not checked"))
        super().__init__(robots, horizon=horizon if horizon is not None else 100 * self.n_waypoints, **kwargs)

    def _task_targets(self) -> tuple[WaypointTarget, ...]:
        _, R_start = self.eef_pose()
        targets = []
        for i in range(self.n_waypoints):
            world_pos = self.rng.uniform(self.workspace[:, 0], self.workspace[:, 1])
            pos = self.to_base(world_pos)
            axis = self.rng.normal(size=3)
            axis /= np.linalg.norm(axis)
            angle = self.rng.uniform(0.0, self.orientation_cone)
            R = geo.axis_angle_to_mat(axis * angle) @ R_start
            closed = bool(self.rng.integers(2))
            targets.append(WaypointTarget(index=i, label=f"random {i}", position=pos, quat=geo.mat_to_quat(R),
                                          gripper=0.0 if closed else GRIPPER_OPEN, gripper_closed=closed,
                                          tolerance=self.tolerance))
        return tuple(targets)

    def _default_success(self) -> bool:
        return self.sequencer.done
