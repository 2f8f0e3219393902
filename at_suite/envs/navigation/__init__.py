"""Navigation: a differential-drive robot driving to goals among box obstacles, from a 20-ray lidar.

- :mod:`.robot`: the robot (:class:`DiffDriveBase`, MJCF of a round two-wheeled base with casters).
- :mod:`.arena`: the walled floor, the obstacles, the goal marker and the cameras (:class:`NavigationArena`).
- :mod:`.env`: the registered environment :class:`Navigation` on ``(CoreMixin, MujocoEnv)``.

The task's pure logic is :mod:`at_suite.tasks.navigation`.
"""

from .arena import SENSED_GROUP, NavigationArena
from .env import Navigation
from .robot import DiffDriveBase

__all__ = ["Navigation", "NavigationArena", "DiffDriveBase", "SENSED_GROUP"]
