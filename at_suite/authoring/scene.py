"""The frames of an arm env's scene a template author works with: what ``at-suite show --scene ENV``
prints, writes as JSON and draws.

**Which bodies are anchors.** A template's ``anchor`` names a simulation body; the anchors listed here
are the bodies of the task's objects (:func:`~at_suite.envs.manipulation.template_action.object_bodies`:
each object's root body and every body below it, e.g. ``valve_main`` and ``valve_handle``), the bodies
the env places at reset. The robot's, the table's and the arena's bodies are not listed (the anchor
check accepts any body of the model, but those do not move with the task's randomisation). The task
objects' sites are listed too, as reference points on the bodies (a site is not an anchor), without
robosuite's ``<object>_default_site`` marker.

**Frames.** Every pose is given twice: in the robot base frame (the base body's frame, the frame of
waypoint targets, :meth:`~at_suite.envs.manipulation.arm.ArmEnv.eef_pose` and OSC's actions) and in the
MuJoCo world frame. A pose is the position (m) and the axes of the frame (the columns of its rotation
matrix, unit vectors in the frame it is given in), plus the quaternion (w, x, y, z).

**End effector.** The controlled site is the arm controller's reference site (``ref_name``; Panda:
``gripper0_right_grip_site``, between the fingertips). A waypoint's pose is this site's pose: the servo
and the sequencer drive and compare the site's full pose, and know no approach axis of their own. The
approach axis (from the hand out between the fingers) and the axis the fingers close along are measured
at reset from the hand body and the finger pads, in the site's frame.

The poses are those after ``reset(seed=seed)``; an anchor is read once at that moment (a waypoint in a
moving body's frame does not move with the body afterwards).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .. import geometry as geo
from ..errors import ConfigError

__all__ = ["FramePose", "SceneFrame", "EndEffector", "SceneFrames", "SceneError", "arm_envs", "make_scene_env",
           "scene_frames", "render_lines", "axis_segments", "render_scene", "write_png", "AXIS_COLOURS"]

AXIS_COLOURS = ((0.9, 0.1, 0.1, 1.0), (0.1, 0.8, 0.1, 1.0), (0.1, 0.3, 0.95, 1.0))
"""RGBA of the drawn x, y and z axes (red, green, blue)."""

AXIS_NAMES = ("x", "y", "z")


class SceneError(ConfigError):
    """A scene that cannot be listed: an env that is not an arm env, a bad option (names it)."""


# ------------------------------------------------------------------------------------------ records

@dataclasses.dataclass(frozen=True)
class FramePose:
    """A frame's pose in another frame: ``position`` (m), ``axes`` (x, y and z axis: the columns of the
    rotation matrix) and ``quat_wxyz``."""

    position: tuple[float, float, float]
    axes: tuple[tuple[float, float, float], tuple[float, float, float], tuple[float, float, float]]
    quat_wxyz: tuple[float, float, float, float]

    @classmethod
    def from_matrix(cls, position: Any, rotation: Any) -> "FramePose":
        p = np.asarray(position, dtype=float).reshape(3)
        R = np.asarray(rotation, dtype=float).reshape(3, 3)
        return cls(position=tuple(map(float, p)), axes=tuple(tuple(map(float, R[:, i])) for i in range(3)),
                   quat_wxyz=tuple(map(float, geo.mat_to_quat(R))))

    @property
    def rotation(self) -> np.ndarray:
        """The rotation matrix (3x3), axes as columns."""
        return np.array(self.axes, dtype=float).T

    @property
    def matrix(self) -> np.ndarray:
        """The pose as a 4x4 homogeneous matrix."""
        return geo.make_pose(self.position, rotation=self.rotation)

    def to_dict(self) -> dict[str, Any]:
        return {"position": list(self.position), "x_axis": list(self.axes[0]), "y_axis": list(self.axes[1]),
                "z_axis": list(self.axes[2]), "quat_wxyz": list(self.quat_wxyz)}


@dataclasses.dataclass(frozen=True)
class SceneFrame:
    """A body (``kind="body"``, an anchor) or a site (``kind="site"``) of a task object: its ``object``,
    its ``parent`` body (None for an object's root body), the ``joints`` of the body itself (or of the
    site's body) as ``(name, type)``, and its pose in the robot ``base`` and ``world`` frames."""

    name: str
    kind: str
    object: str
    parent: str | None
    joints: tuple[tuple[str, str], ...]
    base: FramePose
    world: FramePose

    def to_dict(self) -> dict[str, Any]:
        return {"name": self.name, "kind": self.kind, "object": self.object, "parent": self.parent,
                "joints": [{"name": n, "type": t} for n, t in self.joints],
                "base": self.base.to_dict(), "world": self.world.to_dict()}


@dataclasses.dataclass(frozen=True)
class EndEffector:
    """The controlled site: its pose, the approach axis (signed, e.g. ``"+z"``), the axis the fingers
    close along (``"x"``) and the gripper opening (m) at reset; ``None`` axes without a gripper."""

    site: str
    base: FramePose
    world: FramePose
    approach_axis: str | None
    closing_axis: str | None
    gripper_opening: float

    def to_dict(self) -> dict[str, Any]:
        return {"site": self.site, "approach_axis": self.approach_axis, "closing_axis": self.closing_axis,
                "gripper_opening": self.gripper_opening, "base": self.base.to_dict(), "world": self.world.to_dict()}


@dataclasses.dataclass(frozen=True)
class SceneFrames:
    """What :func:`scene_frames` reads from an arm env at reset."""

    env: str
    robot: str
    seed: int
    base_body: str
    base_in_world: FramePose
    end_effector: EndEffector
    anchors: tuple[SceneFrame, ...]
    sites: tuple[SceneFrame, ...]
    template: str | None
    template_anchor: str | None

    def anchor(self, name: str) -> SceneFrame:
        """The anchor body ``name``; :class:`SceneError` listing the anchors when there is none."""
        for a in self.anchors:
            if a.name == name:
                return a
        raise SceneError(f"anchor: {name!r} is not an anchor of {self.env}; anchors: "
                         f"{', '.join(a.name for a in self.anchors) or '(none)'}")

    def to_dict(self) -> dict[str, Any]:
        return {
            "env": self.env, "robot": self.robot, "seed": self.seed,
            "frames": {"base": f"robot base body {self.base_body!r}", "world": "MuJoCo world frame",
                       "axes": "columns of the rotation matrix, in the frame named", "quat": "(w, x, y, z)",
                       "units": "m"},
            "base_in_world": self.base_in_world.to_dict(),
            "end_effector": self.end_effector.to_dict(),
            "template": self.template, "template_anchor": self.template_anchor,
            "anchors": [a.to_dict() for a in self.anchors],
            "sites": [s.to_dict() for s in self.sites],
        }


# ------------------------------------------------------------------------------------------ reading

def arm_envs() -> tuple[str, ...]:
    """Registered env names whose scene can be listed (the arm envs), sorted."""
    from ..envs import ENVS, ArmEnv

    return tuple(sorted(name for name, cls in ENVS.items() if issubclass(cls, ArmEnv)))


def make_scene_env(env_name: str, *, seed: int = 0, robot: str | None = None, render: bool = False) -> Any:
    """Build arm env ``env_name`` (``robot``: the env's default when None; an offscreen renderer when
    ``render``) and reset it with ``seed``. :class:`SceneError` for a registered env without an arm,
    :class:`~at_suite.envs.EnvConfigError` for an unknown one."""
    import robosuite

    from ..envs import env_class

    env_class(env_name)  # EnvConfigError naming the registered envs
    if env_name not in arm_envs():
        raise SceneError(f"env: {env_name} has no arm and takes no template; scenes: {', '.join(arm_envs())}")
    kwargs: dict[str, Any] = {"has_renderer": False, "has_offscreen_renderer": render, "use_camera_obs": False}
    if robot is not None:
        kwargs["robots"] = robot
    env = robosuite.make(env_name, **kwargs)
    env.reset(seed=seed)
    return env


def _axis_name(v: np.ndarray, signed: bool) -> str:
    i = int(np.argmax(np.abs(v)))
    return (("+" if v[i] >= 0 else "-") if signed else "") + AXIS_NAMES[i]


def _joints_of_body(model: Any, body_id: int) -> tuple[tuple[str, str], ...]:
    import mujoco

    kinds = {int(mujoco.mjtJoint.mjJNT_FREE): "free", int(mujoco.mjtJoint.mjJNT_BALL): "ball",
             int(mujoco.mjtJoint.mjJNT_SLIDE): "slide", int(mujoco.mjtJoint.mjJNT_HINGE): "hinge"}
    first, n = int(model.body_jntadr[body_id]), int(model.body_jntnum[body_id])
    return tuple((mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j), kinds[int(model.jnt_type[j])])
                 for j in range(first, first + n)) if first >= 0 else ()


def _end_effector(env: Any, to_base) -> EndEffector:
    sim = env.sim
    sid = env.eef_site_id
    p, R = sim.data.site_xpos[sid].copy(), sim.data.site_xmat[sid].reshape(3, 3).copy()
    robot = env.robots[0]
    arm = robot.arms[0]
    gripper = robot.gripper.get(arm) if isinstance(robot.gripper, dict) else robot.gripper
    approach = closing = None
    if gripper is not None:
        pads = gripper.important_geoms
        left = sim.data.geom_xpos[sim.model.geom_name2id(pads["left_fingerpad"][0])]
        right = sim.data.geom_xpos[sim.model.geom_name2id(pads["right_fingerpad"][0])]
        closing = _axis_name(R.T @ (left - right), signed=False)
        eef_name = robot.robot_model.eef_name
        hand = sim.data.xpos[sim.model.body_name2id(eef_name[arm] if isinstance(eef_name, dict) else eef_name)]
        approach = _axis_name(R.T @ (0.5 * (left + right) - hand), signed=True)
    return EndEffector(site=sim.model.site_id2name(sid), base=FramePose.from_matrix(*to_base(p, R)),
                       world=FramePose.from_matrix(p, R), approach_axis=approach, closing_axis=closing,
                       gripper_opening=float(env.gripper_opening()))


def scene_frames(env: Any, seed: int = 0) -> SceneFrames:
    """The frames of arm env ``env`` as they are now (call it right after ``env.reset(seed=seed)``;
    ``seed`` is recorded, not used)."""
    from ..envs.manipulation.template_action import object_body_names

    sim, model = env.sim, env.mj_model
    to_base = env.to_base
    anchors, sites = [], []
    for obj in env.model.mujoco_objects:
        names = set(object_body_names(obj))
        for body in object_body_names(obj):
            bid = sim.model.body_name2id(body)
            parent = sim.model.body_id2name(int(model.body_parentid[bid]))
            p, R = sim.data.xpos[bid].copy(), sim.data.xmat[bid].reshape(3, 3).copy()
            anchors.append(SceneFrame(body, "body", obj.name, parent if parent in names else None,
                                      _joints_of_body(model, bid), FramePose.from_matrix(*to_base(p, R)),
                                      FramePose.from_matrix(p, R)))
        for site_el in obj.get_obj().iter("site"):
            site = site_el.get("name")
            if not site or site.endswith("default_site"):
                continue
            sid = sim.model.site_name2id(site)
            bid = int(model.site_bodyid[sid])
            p, R = sim.data.site_xpos[sid].copy(), sim.data.site_xmat[sid].reshape(3, 3).copy()
            sites.append(SceneFrame(site, "site", obj.name, sim.model.body_id2name(bid),
                                    _joints_of_body(model, bid), FramePose.from_matrix(*to_base(p, R)),
                                    FramePose.from_matrix(p, R)))
    robot = env.robots[0]
    template = getattr(env, "template", None)
    return SceneFrames(
        env=type(env).__name__, robot=robot.name, seed=int(seed), base_body=robot.robot_model.root_body,
        base_in_world=FramePose.from_matrix(env.world_T_base[:3, 3], env.world_T_base[:3, :3]),
        end_effector=_end_effector(env, to_base), anchors=tuple(anchors), sites=tuple(sites),
        template=template.name if template is not None else None,
        template_anchor=template.anchor if template is not None else None)


# ------------------------------------------------------------------------------------------ text

def _vec(values: Iterable[float], digits: int = 3) -> str:
    return "[" + ", ".join(f"{(0.0 if abs(v) < 0.5 * 10 ** -digits else v):.{digits}f}" for v in values) + "]"


def _pose_line(label: str, pose: FramePose) -> str:
    x, y, z = pose.axes
    return (f"{label:<6} xyz {_vec(pose.position)}  x {_vec(x)}  y {_vec(y)}  z {_vec(z)}  "
            f"quat {_vec(pose.quat_wxyz, 4)}")


def render_lines(scene: SceneFrames) -> list[str]:
    """The lines ``at-suite show --scene`` prints."""
    ee = scene.end_effector
    lines = [
        f"scene: {scene.env} (robot {scene.robot}), at reset with seed {scene.seed}",
        f"frames: base = robot base body {scene.base_body!r} (waypoint targets are given in it), world = MuJoCo "
        f"world; xyz in m; x y z = the frame's axes (columns of its rotation) in that frame; quat (w, x, y, z)",
        _pose_line("base", scene.base_in_world) + "   (base in world)",
        f"end effector: site {ee.site} (the controlled site: a waypoint's pose is this site's pose)",
    ]
    if ee.approach_axis is not None:
        lines.append(f"  approach along {ee.approach_axis} (hand -> between the fingers), fingers close along "
                     f"{ee.closing_axis}; gripper opening {ee.gripper_opening:.3f} m")
    lines += ["  " + _pose_line("base", ee.base), "  " + _pose_line("world", ee.world)]
    if scene.template is not None:
        lines.append(f"default template: {scene.template} (anchor {scene.template_anchor})")
    lines.append("anchors (bodies of the task objects; a template's \"anchor\" names one; read once, at reset):")
    if not scene.anchors:
        lines.append(f"  (none: {scene.env} has no task objects)")

    def frame_lines(f: SceneFrame) -> list[str]:
        where = [f"object {f.object}"]
        if f.parent:
            where.append(f"{'child of' if f.kind == 'body' else 'on'} {f.parent}")
        if f.joints:
            where.append("joint " + ", ".join(f"{n} ({t})" for n, t in f.joints))
        return [f"  {f.name}  ({'; '.join(where)})", "    " + _pose_line("base", f.base),
                "    " + _pose_line("world", f.world)]

    for a in scene.anchors:
        lines += frame_lines(a)
    if scene.sites:
        lines.append("sites (on the task objects' bodies, for reference; not anchors):")
        for s in scene.sites:
            lines += frame_lines(s)
    return lines


# ------------------------------------------------------------------------------------------ picture

def axis_segments(frames: Iterable[tuple[Sequence[float], np.ndarray]], length: float = 0.08,
                  width: float = 0.006) -> list[tuple[np.ndarray, np.ndarray, float, tuple[float, ...]]]:
    """Segments (:mod:`at_suite.envs.rendering`) drawing each frame's x, y and z axes (red, green,
    blue; ``length`` m) from ``(world position, world rotation matrix)`` pairs."""
    out = []
    for position, rotation in frames:
        p = np.asarray(position, dtype=float)
        R = np.asarray(rotation, dtype=float).reshape(3, 3)
        for i in range(3):
            out.append((p, p + length * R[:, i], width, AXIS_COLOURS[i]))
    return out


def render_scene(env: Any, scene: SceneFrames, *, width: int = 640, height: int = 480,
                 camera: str = "sideview") -> np.ndarray:
    """RGB frame of ``env`` (built with ``render=True``) from ``camera`` (one of the arena's fixed
    cameras) with the end-effector site's axes (0.12 m, thicker) and each anchor's axes (0.1 m) drawn:
    x red, y green, z blue."""
    from ..envs.rendering import render_with_segments

    ee = scene.end_effector.world
    segments = axis_segments([(ee.position, ee.rotation)], length=0.12, width=0.01)
    segments += axis_segments([(a.world.position, a.world.rotation) for a in scene.anchors], length=0.1)
    try:
        env.sim.model.camera_name2id(camera)
    except ValueError:
        cameras = [env.sim.model.camera_id2name(i) for i in range(env.sim.model.ncam)]
        raise SceneError(f"camera: {camera!r} is not a camera of {scene.env}; cameras: {', '.join(cameras)}") from None
    return render_with_segments(env, width, height, camera, segments)


def write_png(path: str | Path, image: np.ndarray) -> None:
    """Write an RGB image (H, W, 3, uint8) as a PNG file."""
    import imageio.v3 as iio

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    iio.imwrite(path, np.asarray(image, dtype=np.uint8), extension=".png")
