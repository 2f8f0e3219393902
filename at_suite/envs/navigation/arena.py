"""The Navigation arena: a walled floor with box obstacles, a goal marker and two cameras.

:class:`NavigationArena` is a robosuite :class:`~robosuite.models.arenas.Arena` built from robosuite's
empty arena (its floor texture, skybox and light), without that arena's decorative walls, cameras and
mocap targets, resized to the task's :class:`~at_suite.tasks.navigation.NavigationConfig`. Walls and
obstacles are static geoms in :data:`SENSED_GROUP` (the lidar's rays see that group only); each obstacle
is a body of its own, moved at every reset by writing its pose into the model. The goal marker is a
flat visual disc (no contacts, not sensed). Cameras: ``topview`` looks straight down on the whole arena
(image right = +x, image up = +y), ``frontview`` looks at it obliquely from the -y side.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

from robosuite.models.arenas import Arena
from robosuite.utils.mjcf_utils import xml_path_completion

from ...tasks.navigation import NavigationConfig

__all__ = ["NavigationArena", "SENSED_GROUP", "WALL_NAMES", "obstacle_body", "GOAL_BODY"]

SENSED_GROUP = 2
"""Geom group of the walls and obstacles: the only group the lidar's rays test."""

WALL_NAMES = ("wall_east", "wall_west", "wall_north", "wall_south")
"""Geom names of the four walls (+x, -x, +y, -y)."""

GOAL_BODY = "goal"
"""Body of the goal marker (moved at every reset)."""

_CAMERA_FOVY = 45.0  # degrees


def obstacle_body(i: int) -> str:
    """Body name of obstacle ``i`` (its box geom is ``obstacle_<i>_geom``)."""
    return f"obstacle_{i}"


def _f(*values: float) -> str:
    return " ".join(f"{v:.6g}" for v in values)


class NavigationArena(Arena):
    """The walled floor of ``config`` with its ``n_obstacles`` boxes (parked outside the arena until the
    first reset places them), the goal marker and the ``topview`` / ``frontview`` cameras."""

    def __init__(self, config: NavigationConfig) -> None:
        super().__init__(xml_path_completion("arenas/empty_arena.xml"))
        self.config = config
        for el in list(self.worldbody):
            name = el.get("name", "")
            if el.tag == "camera" or (el.tag == "geom" and name.startswith("wall_")) or \
                    (el.tag == "body" and name.endswith("_eef_target")):
                self.worldbody.remove(el)
        hx, hy = config.half_extents
        t, h = config.wall_thickness, config.wall_height
        self.floor.set("size", _f(hx + t + 1.0, hy + t + 1.0, 0.125))
        for name, pos, size in (
            ("wall_east", (hx + t / 2, 0, h / 2), (t / 2, hy + t, h / 2)),
            ("wall_west", (-hx - t / 2, 0, h / 2), (t / 2, hy + t, h / 2)),
            ("wall_north", (0, hy + t / 2, h / 2), (hx + t, t / 2, h / 2)),
            ("wall_south", (0, -hy - t / 2, h / 2), (hx + t, t / 2, h / 2)),
        ):
            ET.SubElement(self.worldbody, "geom", name=name, type="box", pos=_f(*pos), size=_f(*size),
                          group=str(SENSED_GROUP), rgba="0.75 0.72 0.68 1")
        oh = config.obstacle_height
        for i, (sx, sy) in enumerate(config.obstacle_half_sizes):
            body = ET.SubElement(self.worldbody, "body", name=obstacle_body(i),
                                 pos=_f(hx + 5.0 + 3.0 * i, hy + 5.0, oh / 2))
            ET.SubElement(body, "geom", name=f"{obstacle_body(i)}_geom", type="box", size=_f(sx, sy, oh / 2),
                          group=str(SENSED_GROUP), rgba="0.55 0.35 0.2 1")
        goal = ET.SubElement(self.worldbody, "body", name=GOAL_BODY, pos="0 0 0")
        ET.SubElement(goal, "geom", name="goal_marker", type="cylinder", size=_f(config.goal_radius, 0.002),
                      pos="0 0 0.002", contype="0", conaffinity="0", group="1", mass="0", rgba="0.1 0.8 0.2 0.6")
        reach = max(hx, hy) + t + 0.3
        top = reach / math.tan(math.radians(_CAMERA_FOVY / 2))
        ET.SubElement(self.worldbody, "camera", name="topview", mode="fixed", pos=_f(0, 0, top),
                      quat="1 0 0 0", fovy=_f(_CAMERA_FOVY))
        ET.SubElement(self.worldbody, "camera", name="frontview", mode="fixed", pos=_f(0, -2.0 * reach, 1.7 * reach),
                      xyaxes=_f(1, 0, 0, 0, 1.7, 2.0), fovy=_f(_CAMERA_FOVY))
        ET.SubElement(self.worldbody, "light", name="top_light", pos=_f(0, 0, 6.0), dir="0 0 -1", directional="true",
                      diffuse="0.5 0.5 0.5", specular="0.1 0.1 0.1", castshadow="false")
