"""SlideDrawer: pull a cabinet's drawer open, a task written outside the package on its public base.

Importing this module defines the env (robosuite's metaclass registers it by its class name) and lists it
in ``at_suite.envs.ENVS`` (and gymnasium, as ``at_suite/SlideDrawer-v0``), so that ``robosuite.make``,
the template loader and ``at_suite.cli.main`` find it. Run as a script, it is the ``at-suite`` command
with this env known: ``python examples/drawer/drawer_task.py run examples/drawer/drawer.json --policy servo``.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from robosuite.models.objects import MujocoXMLObject

from at_suite import envs
from at_suite.envs import WaypointEnv
from at_suite.envs.arguments import check_interval, check_range
from at_suite.templates.success import TaskStateKey

HERE = Path(__file__).resolve().parent


class CabinetObject(MujocoXMLObject):
    """``drawer.xml``: a cabinet fixed on the table, its drawer on a slide joint (kept: ``joints=None``)."""

    def __init__(self, name: str = "cabinet") -> None:
        super().__init__(str(HERE / "drawer.xml"), name=name, joints=None, obj_type="all",
                         duplicate_collision_geoms=True)
        self.slide_joint = self.naming_prefix + "slide"


class SlideDrawer(WaypointEnv):
    """Pull a cabinet's drawer open by following ``drawer.json`` (``pull_open``, anchored at the drawer).

    Each reset places the cabinet ``0.2`` m beyond the table centre, at a ``y`` drawn from
    ``cabinet_y_range`` (m), its drawer closed. Default success (when the template states none): the
    drawer pulled out at least ``success_opening`` (m). The rest as :class:`~at_suite.envs.WaypointEnv`.
    """

    DEFAULT_TEMPLATE = str(HERE / "drawer.json")
    DEFAULT_HORIZON = 300
    TASK_STATE_KEYS = {"opening": TaskStateKey("m", "how far the drawer is pulled out: 0 closed", 0.0, 0.14)}

    def __init__(self, robots="Panda", *, cabinet_y_range=(-0.08, 0.08), success_opening=0.06, **kwargs):
        self.cabinet_y_range = check_range("cabinet_y_range", cabinet_y_range, "m")
        self.success_opening = check_interval("success_opening", success_opening, 0.0, 0.14, "m", low_open=True)
        super().__init__(robots, **kwargs)

    def _load_objects(self) -> list:
        self.cabinet = CabinetObject()
        return [self.cabinet]

    def _setup_references(self) -> None:
        super()._setup_references()
        self._cabinet_id = self.sim.model.body_name2id(self.cabinet.root_body)
        self._slide_qpos = self.sim.model.get_joint_qpos_addr(self.cabinet.slide_joint)

    def _place_objects(self) -> None:  # the cabinet on the table, its drawer closed
        y = self.rng.uniform(*self.cabinet_y_range)
        self.sim.model.body_pos[self._cabinet_id] = np.array(self.TABLE_OFFSET) + [0.2, y, 0.0]
        self.sim.data.qpos[self._slide_qpos] = 0.0

    def task_state(self) -> dict[str, float]:
        return {"opening": float(self.sim.data.qpos[self._slide_qpos])}

    def _default_success(self) -> bool:
        return self.task_state()["opening"] >= self.success_opening


envs.ENVS.setdefault("SlideDrawer", SlideDrawer)
envs.register_gymnasium()

if __name__ == "__main__":
    from at_suite.cli import main

    sys.exit(main(sys.argv[1:]))
