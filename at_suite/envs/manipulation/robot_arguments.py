"""Checks of an arm env's robot arguments against what robosuite has registered: the robot
(``robots``), its controller (``controller_configs``) and its initial joint noise
(``initialization_noise``). Each raises :class:`~at_suite.envs.arguments.EnvConfigError` naming the
argument and, where there are choices, listing them, before robosuite builds anything.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from robosuite.controllers import ALL_COMPOSITE_CONTROLLERS, ALL_PART_CONTROLLERS, load_composite_controller_config
from robosuite.controllers.composite.composite_controller_factory import refactor_composite_controller_config
from robosuite.controllers.parts.controller_factory import load_part_controller_config
from robosuite.models.robots.robot_model import REGISTERED_ROBOTS
from robosuite.robots import ROBOT_CLASS_MAPPING

from ..arguments import EnvConfigError, check_choice, check_non_negative

__all__ = ["single_arm_robots", "check_robot", "controller_config", "check_initialization_noise",
           "INITIALIZATION_NOISE_TYPES"]

INITIALIZATION_NOISE_TYPES = ("gaussian", "uniform")
"""robosuite's distributions of the initial joint noise."""


def _arms(name: str) -> int | None:
    arms = getattr(REGISTERED_ROBOTS.get(name), "arms", None)
    return len(arms) if isinstance(arms, (list, tuple)) else None


def single_arm_robots() -> tuple[str, ...]:
    """Names of the robots robosuite can build that have one arm (robosuite's order)."""
    return tuple(name for name in ROBOT_CLASS_MAPPING if _arms(name) in (1, None))


def check_robot(robots: Any) -> str:
    """The robot's name from ``robots`` (a name, or a list of one), else an error listing the
    single-arm robots robosuite can build."""
    if isinstance(robots, (list, tuple)):
        if len(robots) != 1:
            raise EnvConfigError(f"robots: one single-arm robot expected, got {robots!r}")
        name = robots[0]
    else:
        name = robots
    choices = ", ".join(single_arm_robots())
    if not isinstance(name, str):
        raise EnvConfigError(f"robots: expected a robot name, got {robots!r}; single-arm robots: {choices}")
    if name not in ROBOT_CLASS_MAPPING:
        raise EnvConfigError(f"robots: unknown robot {name!r}; single-arm robots: {choices}")
    n_arms = _arms(name)
    if n_arms not in (1, None):
        raise EnvConfigError(f"robots: {name!r} has {n_arms} arms, one expected; single-arm robots: {choices}")
    return name


def _controller_choices() -> str:
    return (f"composite controllers: {', '.join(ALL_COMPOSITE_CONTROLLERS)}; "
            f"arm controllers: {', '.join(ALL_PART_CONTROLLERS)}")


def controller_config(controller_configs: Any, robot: str, *, gripper: bool = True) -> dict:
    """robosuite's composite controller configuration for ``robot`` from ``controller_configs``.

    - None: the robot's default (robosuite's ``load_composite_controller_config(robot=...)``);
    - the name of a composite controller (``'BASIC'``, ...): its default configuration;
    - the name of an arm controller (``'OSC_POSE'``, ``'JOINT_POSITION'``, ...): the robot's default
      with that controller on the arm (robosuite's conversion of an arm-only configuration);
    - a mapping: a composite configuration (``type``, ``body_parts``), used as it is, or an arm-only
      one (its ``type`` an arm controller), converted as above.

    The arm's part (``body_parts['right']``) must name an arm controller and, with ``gripper``, hold
    the gripper's (``'gripper'``). Anything else is an error listing the controllers.
    """
    if controller_configs is None:
        return load_composite_controller_config(controller=None, robot=robot)
    if isinstance(controller_configs, str):
        if controller_configs in ALL_COMPOSITE_CONTROLLERS:
            return load_composite_controller_config(controller=controller_configs, robot=robot)
        if controller_configs in ALL_PART_CONTROLLERS:
            part = load_part_controller_config(default_controller=controller_configs)
            return refactor_composite_controller_config(part, robot, ["right"])
        raise EnvConfigError(f"controller_configs: unknown controller {controller_configs!r}; {_controller_choices()}")
    if not isinstance(controller_configs, Mapping):
        raise EnvConfigError(f"controller_configs: expected None, a controller name or a controller configuration "
                             f"(dict), got {controller_configs!r}; {_controller_choices()}")
    kind = controller_configs.get("type")
    if "body_parts" not in controller_configs and kind in ALL_PART_CONTROLLERS:
        return refactor_composite_controller_config(dict(controller_configs), robot, ["right"])
    if kind not in ALL_COMPOSITE_CONTROLLERS:
        raise EnvConfigError(f"controller_configs: 'type' {kind!r} is not a controller; {_controller_choices()}")
    parts = controller_configs.get("body_parts")
    arm = parts.get("right") if isinstance(parts, Mapping) else None
    if not isinstance(arm, Mapping):
        raise EnvConfigError("controller_configs: expected the arm's controller under body_parts['right'], "
                             f"got body_parts={parts!r}")
    if arm.get("type") not in ALL_PART_CONTROLLERS:
        raise EnvConfigError(f"controller_configs: body_parts['right'] 'type' {arm.get('type')!r} is not an arm "
                             f"controller; arm controllers: {', '.join(ALL_PART_CONTROLLERS)}")
    if gripper and not isinstance(arm.get("gripper"), Mapping):
        raise EnvConfigError("controller_configs: body_parts['right'] has no 'gripper' controller "
                             "(robosuite's: {'type': 'GRIP'})")
    return controller_configs


def check_initialization_noise(initialization_noise: Any) -> None:
    """``'default'``, None (no noise) or ``{'magnitude': finite >= 0, 'type': 'gaussian' | 'uniform'}``."""
    if initialization_noise is None or (isinstance(initialization_noise, str) and initialization_noise == "default"):
        return
    if not isinstance(initialization_noise, Mapping) or set(initialization_noise) != {"magnitude", "type"}:
        raise EnvConfigError("initialization_noise: expected 'default', None or {'magnitude': ..., 'type': ...}, "
                             f"got {initialization_noise!r}")
    if initialization_noise["magnitude"] is not None:  # robosuite reads None as 0
        check_non_negative("initialization_noise: magnitude", initialization_noise["magnitude"], "rad")
    check_choice("initialization_noise: type", initialization_noise["type"], INITIALIZATION_NOISE_TYPES)
