"""Environments, listed in one place: :data:`ENVS` maps each registered name to its class.

Layout:

- :mod:`.core`: what every env shares, with an arm or without (:class:`~.core.CoreMixin`: argument
  checks, ``reset(seed=...)``, the action check, success latching, ``terminated`` / ``truncated``,
  ``info["is_success"]``, rendering; :class:`ActionError`).
- :mod:`.arguments`: one checker per kind of argument (a choice, a flag, a positive integer, a
  tolerance, an interval, a range, a box), used by every env; :class:`EnvConfigError`.
- :mod:`.observation`: the flat observation (:data:`OBS_KEY`, :class:`ObservationSpec`, bounds, scales)
  and the waypoint-following layout.
- :mod:`.manipulation`: arm tasks at a table. :class:`~.manipulation.arm.ArmEnv` (scene, robot
  references, base/world frames, fast OSC control, null-space posture) and
  :class:`~.manipulation.waypoint.WaypointEnv` (template waypoints, sequencer, waypoint observation and
  reward) under the registered :class:`BallValve`, :class:`WaypointDoor` and :class:`WaypointReach`;
  the registered :class:`Push` (``manipulation/push.py``, on :class:`~.manipulation.arm.ArmEnv`: a whole
  push primitive, the waypoints of its template action, inside one ``step``);
  :mod:`.manipulation.template_action` (a template chosen for an env, the placement error);
  :mod:`.manipulation.robot_arguments` (the robot, controller and initial-noise checks).
- :mod:`.navigation`: the registered :class:`Navigation` (no arm, on ``(CoreMixin, MujocoEnv)``,
  robosuite's base env): a differential-drive base of our own (:mod:`.navigation.robot`) drives to a goal
  in a walled arena with box obstacles (:mod:`.navigation.arena`), from a 20-ray lidar
  (``mj_multiRay``); its pure task logic is :mod:`at_suite.tasks.navigation`.
- :mod:`.manipulation` also holds the registered :class:`SequentialReach` (``manipulation/sequential_reach.py``, on
  :class:`~.manipulation.arm.ArmEnv` with robosuite's joint-position controller, ``fast_control=False``:
  the fast path is OSC only): touch three targets in a loop around two obstacles, touches from MuJoCo
  contacts; its pure task logic is :mod:`at_suite.tasks.sequential_reach`.
- :mod:`.gymnasium_env`: the gymnasium adapter.
- :mod:`.goal`: a waypoint env as a goal-conditioned gymnasium env (the goal dict read from the flat
  observation, the waypoint reward of two goals, each waypoint a goal episode), for goal relabelling.

A new env is listed in :data:`ENVS`; a base class that is not a task calls :func:`~.core.unregister`
(robosuite's metaclass registers every subclass by its bare class name, so no class may share a stock
robosuite env's name).

Importing this module registers each class with robosuite (by its class name, through robosuite's
metaclass) and, via :func:`register_gymnasium`, with gymnasium as ``at_suite/<Name>-v0``.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from .core import ActionError, CoreMixin, EnvConfigError
from .manipulation import (NULLSPACE_POSTURES, ArmEnv, BallValve, Push, SequentialReach, WaypointDoor, WaypointEnv,
                           WaypointReach)
from .navigation import Navigation
from .observation import (OBS_KEY, OBSERVATIONS, ORIENTATION_REPRS, POS_ERROR_SCALE, ObservationSpec,
                          check_observation_options)

ENVS: dict[str, type[CoreMixin]] = {
    "BallValve": BallValve,
    "Navigation": Navigation,
    "Push": Push,
    "SequentialReach": SequentialReach,
    "WaypointDoor": WaypointDoor,
    "WaypointReach": WaypointReach,
}

__all__ = ["ENVS", "env_class", "check_env_kwargs", "BallValve", "Navigation", "Push", "SequentialReach", "WaypointDoor",
           "WaypointReach", "ArmEnv",
           "WaypointEnv", "CoreMixin", "EnvConfigError", "ActionError", "ObservationSpec", "gym_id",
           "register_gymnasium", "NULLSPACE_POSTURES", "OBSERVATIONS", "ORIENTATION_REPRS", "POS_ERROR_SCALE",
           "OBS_KEY", "check_observation_options"]


def env_class(name: str) -> type[CoreMixin]:
    """The class registered as ``name`` in :data:`ENVS`, else :class:`EnvConfigError`."""
    try:
        return ENVS[name]
    except (KeyError, TypeError):
        raise EnvConfigError(f"env: unknown environment {name!r}; registered: {', '.join(ENVS)}") from None


def check_env_kwargs(name: str, kwargs: Mapping[str, Any]) -> None:
    """Run env ``name``'s own argument checks on ``kwargs`` without building a simulation.

    Raises what ``env_class(name)(**kwargs)`` would: :class:`EnvConfigError` whose message starts with
    the argument's name, or the template loader's error for a bad ``template`` / ``action``. Only what
    needs the MuJoCo model is left to the constructor (a template's anchor must be a body of it).
    """
    env_class(name).check_arguments(kwargs)


def gym_id(name: str) -> str:
    """The gymnasium id of a registered env name."""
    return f"at_suite/{name}-v0"


def register_gymnasium() -> None:
    """Register every env in :data:`ENVS` with gymnasium (idempotent)."""
    import gymnasium

    for name in ENVS:
        if gym_id(name) not in gymnasium.registry:
            gymnasium.register(id=gym_id(name), entry_point="at_suite.envs.gymnasium_env:make_gymnasium_env",
                               kwargs={"env_name": name})
