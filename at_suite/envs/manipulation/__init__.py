"""Arm tasks at a table: :class:`~.arm.ArmEnv` (scene, robot, frames, fast control, null-space posture),
:class:`~.waypoint.WaypointEnv` (template waypoints, sequencer, waypoint observation and reward), and
:mod:`.template_action` (the template chosen for an env, the operator's placement error), and the
registered tasks built on them."""

from .arm import ArmEnv
from .ball_valve import BallValve
from .push import Push
from .sequential_reach import SequentialReach
from .waypoint import NULLSPACE_POSTURES, WaypointEnv
from .waypoint_door import WaypointDoor
from .waypoint_reach import WaypointReach

__all__ = ["ArmEnv", "WaypointEnv", "NULLSPACE_POSTURES", "BallValve", "Push", "SequentialReach", "WaypointDoor", "WaypointReach"]
