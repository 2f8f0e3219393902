"""The flat observation: its key, layout, bounds and scales, and the waypoint-following layout.

Every at_suite env puts one flat vector under :data:`OBS_KEY` in its observation dict, laid out by an
:class:`ObservationSpec`; the gymnasium adapter declares the spec's :meth:`~ObservationSpec.bounds` as
its observation space. The waypoint layout (:func:`waypoint_observation_spec`,
:func:`waypoint_observation`) is the one the waypoint-following agent is trained on.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np

from .. import geometry as geo
from ..frozen import FrozenDict
from ..templates import GRIPPER_OPEN, WaypointTarget
from .arguments import EnvConfigError, check_choice

__all__ = ["OBS_KEY", "ObservationSpec", "OBS_BOUNDS", "POS_ERROR_SCALE", "GRIPPER_SCALE", "OBSERVATIONS",
           "ORIENTATION_REPRS", "check_observation_options", "waypoint_observation_spec", "waypoint_observation"]

OBS_KEY = "at-state"
"""Key of the flat observation in an at_suite env's observation dict."""


OBS_BOUNDS: dict[str, tuple[float, float]] = {
    "joint_pos": (-2 * np.pi, 2 * np.pi), "joint_vel": (-50.0, 50.0), "eef_pos": (-5.0, 5.0),
    "eef_rot6d": (-1.0, 1.0), "gripper_qpos": (-2.0, 2.0), "target_pos": (-5.0, 5.0), "target_rot": (-1.0, 1.0),
    "target_gripper": (-1.0, 1.0), "pos_error": (-50.0, 50.0), "rot_error": (-np.pi, np.pi),
    "gripper_error": (-2.0, 2.0), "progress": (0.0, 1.0),
}
"""Bounds of the waypoint observation's components (``target_<repr>`` under ``target_rot``); the
gymnasium adapter clips into a spec's bounds."""


def _bound_key(name: str) -> str:
    return "target_rot" if name.startswith("target_") and name not in ("target_pos", "target_gripper") else name


@dataclass(frozen=True)
class ObservationSpec:
    """Names and sizes of the flat observation's components, in order, and each one's bounds.

    ``bounds_of`` maps a component name to its ``(low, high)``; a component it does not name takes its
    bounds from :data:`OBS_BOUNDS` (the waypoint components). A task with components of its own (lidar
    ranges, say) passes their bounds here. Only names and sizes make the layout a policy is trained on
    (:meth:`to_list`, and equality).
    """

    components: tuple[tuple[str, int], ...]
    bounds_of: Mapping[str, tuple[float, float]] = field(default_factory=dict, compare=False)

    def __post_init__(self) -> None:
        missing = [name for name, _ in self.components
                   if name not in self.bounds_of and _bound_key(name) not in OBS_BOUNDS]
        if missing:
            raise EnvConfigError(f"bounds_of: no bounds for the observation component(s) {', '.join(missing)}")
        object.__setattr__(self, "bounds_of", FrozenDict({k: tuple(map(float, v)) for k, v in self.bounds_of.items()}))

    @property
    def size(self) -> int:
        return sum(n for _, n in self.components)

    @cached_property
    def names(self) -> tuple[str, ...]:
        """Component names, in order."""
        return tuple(name for name, _ in self.components)

    def slices(self) -> dict[str, slice]:
        out, start = {}, 0
        for name, n in self.components:
            out[name] = slice(start, start + n)
            start += n
        return out

    def to_list(self) -> list[list[Any]]:
        return [[name, n] for name, n in self.components]

    def component_bounds(self, name: str) -> tuple[float, float]:
        """``(low, high)`` of one component."""
        return self.bounds_of[name] if name in self.bounds_of else OBS_BOUNDS[_bound_key(name)]

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Low and high bounds of the flat observation."""
        low = np.concatenate([np.full(n, self.component_bounds(name)[0]) for name, n in self.components])
        high = np.concatenate([np.full(n, self.component_bounds(name)[1]) for name, n in self.components])
        return low, high


# Observation scaling: errors are small in SI units, so they are given in decimetres / per-unit
# so that a policy network sees values of order one near the goal.
POS_ERROR_SCALE = 10.0  # m -> dm
GRIPPER_SCALE = 1.0 / GRIPPER_OPEN  # m -> fraction of full opening

ORIENTATION_REPRS = ("rot6d", "quat")
"""Target-orientation encodings in the ``full`` observation."""

OBSERVATIONS = ("full", "relative")
"""Flat observation layouts: ``full`` (the default and the shipped agent's: joints, absolute end-effector
and target poses, gripper, and the errors to the target) or ``relative`` (joints, gripper and the errors
only: nothing that moves with where the waypoint is)."""


def check_observation_options(orientation_repr: str = "rot6d", observation: str = "full") -> None:
    """Raise :class:`~at_suite.envs.arguments.EnvConfigError` naming the argument if either option is unknown."""
    check_choice("orientation_repr", orientation_repr, ORIENTATION_REPRS)
    check_choice("observation", observation, OBSERVATIONS)


def waypoint_observation_spec(n_arm: int, observation: str = "full", orientation_repr: str = "rot6d") -> ObservationSpec:
    """Layout of the waypoint-following observation for an arm of ``n_arm`` joints."""
    check_observation_options(orientation_repr, observation)
    if observation == "relative":
        return ObservationSpec((
            ("joint_pos", n_arm), ("joint_vel", n_arm), ("gripper_qpos", 2), ("target_gripper", 1),
            ("pos_error", 3), ("rot_error", 3), ("gripper_error", 1), ("progress", 1),
        ))
    rot = 6 if orientation_repr == "rot6d" else 4
    return ObservationSpec((
        ("joint_pos", n_arm), ("joint_vel", n_arm), ("eef_pos", 3), ("eef_rot6d", 6), ("gripper_qpos", 2),
        ("target_pos", 3), (f"target_{orientation_repr}", rot), ("target_gripper", 1),
        ("pos_error", 3), ("rot_error", 3), ("gripper_error", 1), ("progress", 1),
    ))


def waypoint_observation(spec: ObservationSpec, *, joint_pos: np.ndarray, joint_vel: np.ndarray, eef_pos: np.ndarray,
                         eef_rot: np.ndarray, fingers: np.ndarray, target: WaypointTarget, progress: float,
                         orientation_repr: str = "rot6d", rot_error: np.ndarray | None = None) -> OrderedDict:
    """Every waypoint observation component (base frame), and their concatenation in ``spec``'s order
    under :data:`OBS_KEY`.

    ``fingers``: the two finger positions (m, left positive); ``target``: the current waypoint;
    ``progress``: the fraction of the episode's waypoints reached; ``rot_error``: the rotation error
    ``geometry.rotation_error_base(eef_rot, target.rotation)`` where the caller has it (else computed here).
    """
    R_goal = target.rotation
    obs = OrderedDict()
    obs["joint_pos"] = joint_pos
    obs["joint_vel"] = joint_vel
    obs["eef_pos"] = eef_pos
    obs["eef_rot6d"] = geo.rot6d(eef_rot)
    obs["gripper_qpos"] = fingers * GRIPPER_SCALE
    obs["target_pos"] = target.position.copy()
    obs[f"target_{orientation_repr}"] = geo.rot6d(R_goal) if orientation_repr == "rot6d" else geo.mat_to_quat(R_goal)
    obs["target_gripper"] = np.array([1.0 if target.gripper_closed else -1.0])
    obs["pos_error"] = (target.position - eef_pos) * POS_ERROR_SCALE
    obs["rot_error"] = geo.rotation_error_base(eef_rot, R_goal) if rot_error is None else rot_error
    obs["gripper_error"] = np.array([(target.gripper - np.sum(np.abs(fingers))) * GRIPPER_SCALE])
    obs["progress"] = np.array([progress])
    obs[OBS_KEY] = np.concatenate([obs[name] for name in spec.names])
    return obs
