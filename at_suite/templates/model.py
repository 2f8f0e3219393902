"""Affordance template data model: frozen dataclasses, tuples, no numpy except in results.

A template is a tree of *objects* (frames) hanging off the template *root* frame, which the
environment attaches to the simulation body named ``anchor``. Each *action* is a list of
*waypoints*, each expressed in one object's frame. :meth:`Action.waypoints` resolves them to
end-effector targets (:class:`WaypointTarget`) in the robot base frame.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from at_suite.frozen import FrozenDict
from at_suite.geometry import (compose, invert, make_pose, pose_position, pose_quat, quat_to_mat, quat_to_rpy,
                               rpy_to_quat)
from at_suite.templates.errors import TemplateError, UnknownActionError, UnknownObjectError
from at_suite.templates.success import Success

__all__ = [
    "FORMAT_VERSION",
    "GRIPPER_OPEN",
    "GRIPPER_CLOSED",
    "GRIPPER_MAX",
    "DEFAULT_POSITION_TOLERANCE",
    "RUNTIME",
    "Pose",
    "ToleranceSpec",
    "Tolerance",
    "TemplateObject",
    "Waypoint",
    "WaypointTarget",
    "Action",
    "AffordanceTemplate",
]

FORMAT_VERSION = 1
#: Finger opening (metres) that ``"open"`` stands for.
GRIPPER_OPEN = 0.08
#: Finger opening (metres) that ``"closed"`` stands for.
GRIPPER_CLOSED = 0.0
#: Largest finger opening a template may ask for (metres).
GRIPPER_MAX = 0.2
#: Built-in position tolerance (metres) when neither waypoint, action nor template sets one.
DEFAULT_POSITION_TOLERANCE = 0.05
#: What an object's ``origin`` says when the environment gives its pose at run time.
RUNTIME = "runtime"


def _floats(values: Iterable[Any], name: str, n: int | None = None) -> tuple[float, ...]:
    out = tuple(float(v) for v in values)
    if n is not None and len(out) != n:
        raise ValueError(f"{name} needs {n} numbers, got {len(out)}")
    return out


@dataclass(frozen=True)
class Pose:
    """A rigid transform: ``xyz`` (metres) and exactly one of ``quat`` (w, x, y, z) or ``rpy``.

    ``rpy`` is fixed-axis roll, pitch, yaw in radians (R = Rz(yaw) Ry(pitch) Rx(roll)).
    Which of the two was given is kept so that :func:`at_suite.templates.dump` round-trips.
    """

    xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
    quat: tuple[float, float, float, float] | None = None
    rpy: tuple[float, float, float] | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "xyz", _floats(self.xyz, "xyz", 3))
        if self.quat is not None and self.rpy is not None:
            raise ValueError("give exactly one of quat or rpy, not both")
        if self.quat is not None:
            object.__setattr__(self, "quat", _floats(self.quat, "quat", 4))
        if self.rpy is not None:
            object.__setattr__(self, "rpy", _floats(self.rpy, "rpy", 3))
        if self.quat is None and self.rpy is None:
            object.__setattr__(self, "quat", (1.0, 0.0, 0.0, 0.0))

    @classmethod
    def identity(cls) -> "Pose":
        return cls((0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0))

    @classmethod
    def from_matrix(cls, T: np.ndarray, use_rpy: bool = False) -> "Pose":
        """Pose of a 4x4 transform (quaternion with w >= 0, or rpy when ``use_rpy``)."""
        T = np.asarray(T, dtype=float)
        q = pose_quat(T)
        if use_rpy:
            return cls(tuple(pose_position(T)), rpy=tuple(quat_to_rpy(q)))
        return cls(tuple(pose_position(T)), quat=tuple(q))

    @property
    def quat_wxyz(self) -> np.ndarray:
        """The rotation as a unit (w, x, y, z) quaternion (normalised, whichever form was given)."""
        if self.quat is not None:
            q = np.asarray(self.quat, dtype=float)
            return q / np.linalg.norm(q)
        return rpy_to_quat(self.rpy)

    @property
    def matrix(self) -> np.ndarray:
        """The 4x4 homogeneous transform."""
        return make_pose(self.xyz, self.quat_wxyz)


@dataclass(frozen=True)
class ToleranceSpec:
    """Tolerances as written in a file: ``None`` means "not set here, inherit"."""

    position: float | None = None
    orientation: float | None = None
    gripper: float | None = None

    def __post_init__(self) -> None:
        for name in ("position", "orientation", "gripper"):
            v = getattr(self, name)
            if v is not None:
                object.__setattr__(self, name, float(v))


@dataclass(frozen=True)
class Tolerance:
    """Resolved tolerances of one waypoint.

    ``position`` in metres (always checked), ``orientation`` in radians and ``gripper`` in metres;
    ``None`` means that quantity is not checked.
    """

    position: float = DEFAULT_POSITION_TOLERANCE
    orientation: float | None = None
    gripper: float | None = None

    @classmethod
    def resolve(cls, *specs: ToleranceSpec | None) -> "Tolerance":
        """First value set among ``specs`` (most specific first), else the built-in default."""
        values: dict[str, float | None] = {}
        for name in ("position", "orientation", "gripper"):
            for spec in specs:
                if spec is not None and getattr(spec, name) is not None:
                    values[name] = getattr(spec, name)
                    break
        return cls(**values)


@dataclass(frozen=True)
class TemplateObject:
    """A frame of the template: ``origin`` is ``parent_T_object`` (parent ``None`` = template root).

    ``shape`` (display only) is a read-only :class:`~at_suite.frozen.FrozenDict` such as
    ``{"type": "box", "size": (0.1, 0.1, 0.1)}``.

    ``runtime``: the object's ``parent_T_object`` is given by the environment each time an action is
    resolved (``"origin": "runtime"`` in the file; ``runtime_poses`` of :meth:`Action.waypoints`);
    ``origin`` is then the identity, the pose it takes when none is given.

    ``body``: the simulation body this frame stands for (the anchor itself or another body of the scene);
    the env checks at reset that the body's pose relative to the anchor agrees with the frame tree.
    ``track``: the frame (and the frames below it) follows the body every control step, as an attached
    affordance would; untracked frames are placed once, at reset. ``track`` needs a ``body``.
    """

    name: str
    parent: str | None = None
    origin: Pose = field(default_factory=Pose.identity)
    shape: Mapping[str, Any] | None = None
    runtime: bool = False
    body: str | None = None
    track: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "runtime", bool(self.runtime))
        object.__setattr__(self, "track", bool(self.track))
        if self.runtime and not np.allclose(self.origin.matrix, np.eye(4)):
            raise ValueError(f"object {self.name!r}: a runtime object's origin is the identity")
        if self.track and self.body is None:
            raise ValueError(f"object {self.name!r}: track needs a body to follow")
        if self.runtime and self.body is not None:
            raise ValueError(f"object {self.name!r}: a runtime object cannot be bound to a body")
        if self.shape is not None and not isinstance(self.shape, FrozenDict):
            shape = {k: (tuple(float(x) for x in v) if k == "size" else v) for k, v in dict(self.shape).items()}
            object.__setattr__(self, "shape", FrozenDict(shape))


@dataclass(frozen=True)
class Waypoint:
    """One waypoint as written in the file (see :class:`WaypointTarget` for the resolved form).

    ``origin`` is ``frame_T_waypoint``; ``gripper`` is ``"open"``, ``"closed"`` or an opening in
    metres; ``tool_offset`` is ``ee_T_tool`` (the tool point in the end-effector frame).
    """

    frame: str
    origin: Pose
    gripper: str | float = "open"
    tolerance: ToleranceSpec | None = None
    tool_offset: Pose | None = None
    label: str | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.gripper, str):
            object.__setattr__(self, "gripper", float(self.gripper))

    @property
    def gripper_opening(self) -> float:
        """The finger opening in metres that ``gripper`` stands for."""
        if self.gripper == "open":
            return GRIPPER_OPEN
        if self.gripper == "closed":
            return GRIPPER_CLOSED
        return float(self.gripper)

    @property
    def gripper_closed(self) -> bool:
        """True for ``"closed"`` or an opening below half of :data:`GRIPPER_OPEN`."""
        if self.gripper == "closed":
            return True
        if self.gripper == "open":
            return False
        return float(self.gripper) < GRIPPER_OPEN / 2.0


@dataclass(frozen=True, eq=False)
class WaypointTarget:
    """A waypoint resolved to an end-effector target in the robot base frame.

    ``quat`` is (w, x, y, z) with w >= 0. ``gripper`` is the finger opening in metres.
    Arrays are read-only; equality compares them element-wise (exactly).
    """

    index: int
    label: str | None
    position: np.ndarray
    quat: np.ndarray
    gripper: float
    gripper_closed: bool
    tolerance: Tolerance

    def __post_init__(self) -> None:
        for name in ("position", "quat"):
            a = np.array(getattr(self, name), dtype=float)
            a.setflags(write=False)
            object.__setattr__(self, name, a)
        object.__setattr__(self, "gripper", float(self.gripper))
        object.__setattr__(self, "gripper_closed", bool(self.gripper_closed))
        rotation = quat_to_mat(self.quat)  # once per target: env.step reads it every step
        rotation.setflags(write=False)
        object.__setattr__(self, "_rotation", rotation)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, WaypointTarget):
            return NotImplemented
        return (self.index == other.index and self.label == other.label
                and np.array_equal(self.position, other.position) and np.array_equal(self.quat, other.quat)
                and self.gripper == other.gripper and self.gripper_closed == other.gripper_closed
                and self.tolerance == other.tolerance)

    __hash__ = None  # type: ignore[assignment]

    @property
    def rotation(self) -> np.ndarray:
        """Target orientation as a read-only 3x3 rotation matrix (base frame)."""
        return self._rotation

    @property
    def pose(self) -> np.ndarray:
        """``base_T_ee`` target as a 4x4 transform."""
        return make_pose(self.position, self.quat)

    @property
    def vector(self) -> np.ndarray:
        """``[x, y, z, qw, qx, qy, qz, gripper]``."""
        return np.concatenate([self.position, self.quat, [self.gripper]])


def _check_runtime_poses(objects: tuple[TemplateObject, ...],
                         runtime_poses: Mapping[str, Any] | None) -> dict[str, np.ndarray]:
    """``runtime_poses`` as 4x4 float arrays; :class:`TemplateError` for a name that is not a runtime
    object, ValueError for a value that is not a finite 4x4 transform."""
    if not runtime_poses:
        return {}
    runtime = [o.name for o in objects if o.runtime]
    out = {}
    for name, T in runtime_poses.items():
        if name not in runtime:
            raise TemplateError("runtime_poses", f"{name!r} is not a runtime object (runtime objects: "
                                                 f"{', '.join(runtime) or '(none)'})")
        T = np.asarray(T, dtype=float)
        if T.shape != (4, 4) or not np.all(np.isfinite(T)):
            raise ValueError(f"runtime_poses[{name!r}] must be a finite 4x4 transform, got shape {T.shape}")
        out[name] = T
    return out


def _object_pose(objects: tuple[TemplateObject, ...], name: str, template: str | None = None,
                 runtime_poses: Mapping[str, np.ndarray] | None = None) -> np.ndarray:
    runtime_poses = runtime_poses or {}
    by_name = {o.name: o for o in objects}
    if name not in by_name:
        raise UnknownObjectError(name, [o.name for o in objects], template)
    chain = []
    seen: set[str] = set()
    current: str | None = name
    while current is not None:
        if current in seen:
            raise TemplateError("objects", f"cycle in object tree through {current!r}")
        seen.add(current)
        obj = by_name.get(current)
        if obj is None:
            raise TemplateError("objects", f"unknown parent {current!r}")
        chain.append(runtime_poses[current] if current in runtime_poses else obj.origin.matrix)
        current = obj.parent
    return compose(*reversed(chain))


@dataclass(frozen=True)
class Action:
    """A named sequence of waypoints.

    ``waypoints_spec`` holds the waypoints as written; :meth:`waypoints` resolves them. An action
    taken from an :class:`AffordanceTemplate` knows the template's objects and defaults.
    ``success``: what success of the action means (:class:`~at_suite.templates.success.Success`);
    ``None``: the env's default.
    """

    name: str
    waypoints_spec: tuple[Waypoint, ...]
    description: str = ""
    default_tolerance: ToleranceSpec | None = None
    success: Success | None = None
    # Context from the owning template (set by AffordanceTemplate); not part of equality.
    objects: tuple[TemplateObject, ...] = field(default=(), compare=False, repr=False)
    template_tolerance: ToleranceSpec | None = field(default=None, compare=False, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "waypoints_spec", tuple(self.waypoints_spec))
        object.__setattr__(self, "objects", tuple(self.objects))

    def __len__(self) -> int:
        return len(self.waypoints_spec)

    def tolerance(self, index: int) -> Tolerance:
        """Resolved tolerance of waypoint ``index``: waypoint, action, template, built-in."""
        wp = self.waypoints_spec[index]
        return Tolerance.resolve(wp.tolerance, self.default_tolerance, self.template_tolerance)

    def waypoints(self, base_T_root: np.ndarray | None = None,
                  runtime_poses: Mapping[str, Any] | None = None) -> tuple[WaypointTarget, ...]:
        """End-effector targets in the base frame, given the template root pose ``base_T_root``.

        Target = ``base_T_root @ root_T_frame @ frame_T_waypoint @ inv(ee_T_tool)``, so with a
        ``tool_offset`` the tool point (not the end-effector origin) reaches the waypoint.
        ``runtime_poses`` maps runtime objects (``"origin": "runtime"``) to their ``parent_T_object``
        (4x4); one not given sits at its parent's frame (the identity). A name that is not a runtime
        object raises :class:`TemplateError`.
        """
        runtime = _check_runtime_poses(self.objects, runtime_poses)
        if base_T_root is None:
            base_T_root = np.eye(4)
        base_T_root = np.asarray(base_T_root, dtype=float)
        if base_T_root.shape != (4, 4):
            raise ValueError(f"base_T_root must be a 4x4 transform, got shape {base_T_root.shape}")
        frames: dict[str, np.ndarray] = {}
        out = []
        for i, wp in enumerate(self.waypoints_spec):
            if wp.frame not in frames:
                frames[wp.frame] = _object_pose(self.objects, wp.frame, runtime_poses=runtime)
            T = base_T_root @ frames[wp.frame] @ wp.origin.matrix
            if wp.tool_offset is not None:
                T = T @ invert(wp.tool_offset.matrix)
            out.append(WaypointTarget(
                index=i, label=wp.label, position=pose_position(T), quat=pose_quat(T),
                gripper=wp.gripper_opening, gripper_closed=wp.gripper_closed, tolerance=self.tolerance(i)))
        return tuple(out)


@dataclass(frozen=True)
class AffordanceTemplate:
    """A loaded affordance template (see ``docs/template-format.md``)."""

    name: str
    env: str
    anchor: str
    objects: tuple[TemplateObject, ...]
    actions: tuple[Action, ...]
    description: str = ""
    default_tolerance: ToleranceSpec | None = None
    format_version: int = FORMAT_VERSION
    source: str | None = field(default=None, compare=False, repr=False)

    def __post_init__(self) -> None:
        objects = tuple(self.objects)
        object.__setattr__(self, "objects", objects)
        object.__setattr__(self, "actions", tuple(
            replace(a, objects=objects, template_tolerance=self.default_tolerance) for a in self.actions))

    @property
    def action_names(self) -> tuple[str, ...]:
        return tuple(a.name for a in self.actions)

    @property
    def object_names(self) -> tuple[str, ...]:
        return tuple(o.name for o in self.objects)

    def action(self, name: str) -> Action:
        """The action called ``name``; :class:`UnknownActionError` (a KeyError) otherwise."""
        for a in self.actions:
            if a.name == name:
                return a
        raise UnknownActionError(name, self.action_names, self.name, self.source)

    def object(self, name: str) -> TemplateObject:
        for o in self.objects:
            if o.name == name:
                return o
        raise UnknownObjectError(name, self.object_names, self.name, self.source)

    def object_pose(self, name: str, runtime_poses: Mapping[str, Any] | None = None) -> np.ndarray:
        """``root_T_object`` (4x4), composed through the object's parents (``runtime_poses``: as in
        :meth:`Action.waypoints`)."""
        return _object_pose(self.objects, name, self.name, _check_runtime_poses(self.objects, runtime_poses))

    @property
    def runtime_objects(self) -> tuple[str, ...]:
        """Names of the objects whose pose the environment gives at run time, in file order."""
        return tuple(o.name for o in self.objects if o.runtime)

    @property
    def bound_objects(self) -> tuple[TemplateObject, ...]:
        """Objects bound to a simulation body (``body``), in file order."""
        return tuple(o for o in self.objects if o.body is not None)

    @property
    def tracked_objects(self) -> tuple[str, ...]:
        """Names of the objects that follow their body every control step (``track``), in file order."""
        return tuple(o.name for o in self.objects if o.track)

    def tracking_object(self, name: str) -> str | None:
        """The tracked object that frame ``name`` moves with: itself or its nearest tracked ancestor
        (``None``: the frame is placed once, at reset)."""
        by_name = {o.name: o for o in self.objects}
        current: str | None = name
        seen: set[str] = set()
        while current is not None and current not in seen:
            seen.add(current)
            obj = by_name.get(current)
            if obj is None:
                raise UnknownObjectError(current, self.object_names, self.name, self.source)
            if obj.track:
                return obj.name
            current = obj.parent
        return None

    def children(self, name: str | None) -> tuple[TemplateObject, ...]:
        """Objects whose parent is ``name`` (``None``: attached to the root), in file order."""
        return tuple(o for o in self.objects if o.parent == name)
