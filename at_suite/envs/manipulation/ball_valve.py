"""BallValve: turn a quarter-turn ball valve's lever handle 90 degrees."""

from __future__ import annotations

from typing import Any

import numpy as np
from robosuite.models.objects import MujocoXMLObject

from ... import geometry as geo
from ...templates.success import TaskStateKey
from ..arguments import check_interval, check_range
from ..core import ASSETS
from .waypoint import WaypointEnv

__all__ = ["BallValve", "BallValveObject"]


class BallValveObject(MujocoXMLObject):
    """A valve body fixed on the table with a lever handle on a vertical hinge (``ball_valve.xml``)."""

    def __init__(self, name: str = "valve") -> None:
        super().__init__(str(ASSETS / "ball_valve.xml"), name=name, joints=None, obj_type="all",
                         duplicate_collision_geoms=True)
        self.handle_body = self.naming_prefix + "handle"
        self.hinge_joint = self.naming_prefix + "hinge"


class BallValve(WaypointEnv):
    """Turn a ball valve's lever handle through 90 degrees by following an affordance template.

    **Description.** A valve body stands on the table in front of the arm; its lever handle turns on
    a vertical hinge (range 0-100 deg, damped, with friction so it stays where it is left). Each reset
    places the valve at a random position and yaw. The arm follows the waypoints of the template action
    (``templates/ball_valve.json``: ``grasp_turn`` or ``push_turn``), resolved at the valve's pose.

    **Action.** OSC_POSE deltas (6, in [-1, 1], +-5 cm and +-0.5 rad per step, base frame) and the
    gripper (1: -1 opens, +1 closes).

    **Observation.** ``obs["at-state"]``: proprioception, the current waypoint target, the error to it
    and waypoint progress (see :attr:`observation_spec_flat`). No valve state.

    **Reward.** :func:`at_suite.rewards.waypoint_reward` against the current waypoint.

    **Success.** The handle has turned at least ``success_angle`` (default 90 deg) from its start, unless
    the template action states its own ``success`` (on :attr:`TASK_STATE_KEYS`).

    **Termination / truncation.** Terminates on success only with ``terminate_on_success=True``;
    truncates at ``horizon`` (default 400 steps).

    **Arguments.** ``valve_x_range``, ``valve_y_range`` (m, relative to the table centre) and
    ``valve_yaw_range`` (rad) of the valve's placement; ``success_angle`` (rad); the rest as
    :class:`~at_suite.envs.manipulation.waypoint.WaypointEnv` and robosuite.
    """

    DEFAULT_TEMPLATE = "ball_valve"
    DEFAULT_HORIZON = 400
    TASK_STATE_KEYS = {
        "handle_angle": TaskStateKey("rad", "the lever handle's angle about its hinge: 0 open, pi/2 closed",
                                     0.0, 1.75),
    }
    _start_angle = 0.0

    def __init__(
        self,
        robots: str | list[str] = "Panda",
        *,
        valve_x_range: tuple[float, float] = (-0.06, 0.02),
        valve_y_range: tuple[float, float] = (-0.08, 0.08),
        valve_yaw_range: tuple[float, float] = (-0.35, 0.35),
        success_angle: float = np.pi / 2,
        **kwargs: Any,
    ) -> None:
        self.success_angle = check_interval("success_angle", success_angle, 0.0, np.deg2rad(100), "rad",
                                            low_open=True, bounds="(0, 100 deg]")
        self.valve_x_range = check_range("valve_x_range", valve_x_range)
        self.valve_y_range = check_range("valve_y_range", valve_y_range)
        self.valve_yaw_range = check_range("valve_yaw_range", valve_yaw_range)
        super().__init__(robots, **kwargs)

    def _load_objects(self) -> list:
        self.valve = BallValveObject("valve")
        return [self.valve]

    def _setup_references(self) -> None:
        super()._setup_references()
        self._valve_body_id = self.sim.model.body_name2id(self.valve.root_body)
        self._hinge_qpos = self.sim.model.get_joint_qpos_addr(self.valve.hinge_joint)

    def _place_objects(self) -> None:
        x = self.rng.uniform(*self.valve_x_range)
        y = self.rng.uniform(*self.valve_y_range)
        yaw = self.rng.uniform(*self.valve_yaw_range)
        self.sim.model.body_pos[self._valve_body_id] = np.array(self.TABLE_OFFSET) + [x, y, 0.0]
        self.sim.model.body_quat[self._valve_body_id] = geo.rpy_to_quat([0.0, 0.0, yaw])
        self.sim.data.qpos[self._hinge_qpos] = 0.0
        self._start_angle = 0.0

    @property
    def handle_angle(self) -> float:
        """Handle angle (rad) about the hinge; 0 = open, pi/2 = closed."""
        return float(self.sim.data.qpos[self._hinge_qpos])

    def task_state(self) -> dict[str, float]:
        return {"handle_angle": self.handle_angle}

    def _default_success(self) -> bool:
        return self.handle_angle - self._start_angle >= self.success_angle
