"""Environments, listed in one place: :data:`ENVS` maps each registered name to its class.

Importing this module registers each class with robosuite (by its class name, through robosuite's
metaclass) and, via :func:`register_gymnasium`, with gymnasium as ``at_suite/<Name>-v0``.
"""

from __future__ import annotations

from .ball_valve import BallValve
from .base import (NULLSPACE_POSTURES, OBSERVATIONS, ORIENTATION_REPRS, POS_ERROR_SCALE, EnvConfigError,
                   ObservationSpec, WaypointEnv, check_observation_options)
from .gymnasium_env import OBS_KEY
from .waypoint_door import WaypointDoor
from .waypoint_reach import WaypointReach

ENVS: dict[str, type[WaypointEnv]] = {
    "BallValve": BallValve,
    "WaypointDoor": WaypointDoor,
    "WaypointReach": WaypointReach,
}

__all__ = ["ENVS", "BallValve", "WaypointDoor", "WaypointReach", "WaypointEnv", "EnvConfigError",
           "ObservationSpec", "gym_id", "register_gymnasium", "NULLSPACE_POSTURES", "OBSERVATIONS",
           "ORIENTATION_REPRS", "POS_ERROR_SCALE", "OBS_KEY", "check_observation_options"]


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
