"""WaypointDoor: robosuite's latched door, opened from template waypoints alone."""

from __future__ import annotations

from typing import Any

import numpy as np
from robosuite.models.objects import DoorObject

from ... import geometry as geo
from ...templates.success import TaskStateKey
from ..arguments import check_interval, check_range
from .waypoint import WaypointEnv

__all__ = ["WaypointDoor"]


class WaypointDoor(WaypointEnv):
    """Unlock and open robosuite's latched door (``door_lock.xml``) by following template waypoints.

    **Description.** The door of robosuite's ``Door`` task, with the latch: the handle must be turned
    down to unlock before the door swings on its hinge. Each reset places the door at a random
    position and yaw (robosuite's ranges by default). The arm follows ``templates/door.json``
    (``unlock_and_open``), resolved at the door frame's pose. No door-specific observations.

    **Action.** OSC_POSE deltas (6, in [-1, 1]) and the gripper (1: -1 opens, +1 closes).

    **Observation.** Same layout as every :class:`~at_suite.envs.manipulation.waypoint.WaypointEnv`; no hinge angle,
    no handle position.

    **Reward.** :func:`at_suite.rewards.waypoint_reward` against the current waypoint.

    **Success.** The door hinge open past ``success_angle`` (default 0.3 rad, as robosuite's Door), unless
    the template action states its own ``success`` (on :attr:`TASK_STATE_KEYS`).

    **Termination / truncation.** Terminates on success only with ``terminate_on_success=True``;
    truncates at ``horizon`` (default 500 steps).

    **Arguments.** ``door_x_range``, ``door_y_range`` (m, from the table reference point),
    ``door_yaw_range`` (rad), ``success_angle`` (rad); the rest as
    :class:`~at_suite.envs.manipulation.waypoint.WaypointEnv` and robosuite.
    """

    DEFAULT_TEMPLATE = "door"
    DEFAULT_HORIZON = 500
    TABLE_FULL_SIZE = (0.8, 0.3, 0.05)
    TABLE_OFFSET = (-0.2, -0.35, 0.8)
    TASK_STATE_KEYS = {
        "hinge_angle": TaskStateKey("rad", "the door's hinge angle: 0 closed", 0.0, 0.4),
        "latch_angle": TaskStateKey("rad", "the handle (latch) angle: 0 at rest, turned to unlock", -1.57, 1.57),
    }

    def __init__(
        self,
        robots: str | list[str] = "Panda",
        *,
        door_x_range: tuple[float, float] = (0.07, 0.09),
        door_y_range: tuple[float, float] = (-0.01, 0.01),
        door_yaw_range: tuple[float, float] = (-np.pi / 2 - 0.25, -np.pi / 2),
        success_angle: float = 0.3,
        **kwargs: Any,
    ) -> None:
        self.success_angle = check_interval("success_angle", success_angle, 0.0, 0.4, "rad, the hinge's range",
                                            low_open=True)
        self.door_x_range = check_range("door_x_range", door_x_range)
        self.door_y_range = check_range("door_y_range", door_y_range)
        self.door_yaw_range = check_range("door_yaw_range", door_yaw_range)
        super().__init__(robots, **kwargs)

    def _load_objects(self) -> list:
        self.door = DoorObject(name="Door", friction=0.0, damping=0.1, lock=True)
        return [self.door]

    def _setup_references(self) -> None:
        super()._setup_references()
        self._door_root_id = self.sim.model.body_name2id(self.door.root_body)
        self._hinge_qpos = self.sim.model.get_joint_qpos_addr(self.door.joints[0])
        self._latch_qpos = self.sim.model.get_joint_qpos_addr(self.door.joints[1])

    def _place_objects(self) -> None:
        # the object's bottom sits on the table top, as robosuite's placement sampler puts it
        x = self.rng.uniform(*self.door_x_range)
        y = self.rng.uniform(*self.door_y_range)
        yaw = self.rng.uniform(*self.door_yaw_range)
        z = -self.door.bottom_offset[2]
        self.sim.model.body_pos[self._door_root_id] = np.array(self.TABLE_OFFSET) + [x, y, z]
        self.sim.model.body_quat[self._door_root_id] = geo.rpy_to_quat([0.0, 0.0, yaw])

    @property
    def hinge_angle(self) -> float:
        """Door hinge angle (rad); 0 = closed."""
        return float(self.sim.data.qpos[self._hinge_qpos])

    @property
    def latch_angle(self) -> float:
        """Handle (latch) angle (rad)."""
        return float(self.sim.data.qpos[self._latch_qpos])

    def task_state(self) -> dict[str, float]:
        return {"hinge_angle": self.hinge_angle, "latch_angle": self.latch_angle}

    def _default_success(self) -> bool:
        return self.hinge_angle > self.success_angle
