"""Record a template action by moving the arm: :class:`TemplateRecorder`.

The recorder drives a built arm env (robosuite's, or the gymnasium adapter around one) and stores
end-effector poses as waypoints in one object frame of the env's template:

>>> rec = TemplateRecorder(env, frame="handle")                      # doctest: +SKIP
>>> rec.move_to(Pose((0.1, 0.0, 0.1), rpy=(np.pi, 0.0, np.pi / 2)))  # in the handle frame
>>> rec.add("above handle", position_tolerance=0.03)
>>> rec.save("my_valve.json")

Frames are where the env puts them: ``base_T_root`` is the anchor body's pose when the recorder starts
(the env's placement error left out), and an untracked frame stays where the frame tree puts it then, as
the env resolves it at reset. A tracked frame (an object with ``track``, or one below it) follows its body
from where the body was when the recorder started, as the env's tracked targets follow it from reset, so
a waypoint recorded on a moved body (a turned handle) is stored relative to the body as it is now; the
recorder refuses a template with tracked frames when the env has stepped since its reset (a tracked body
may have moved from where the env puts its frame). :meth:`TemplateRecorder.move_to`
drives the arm with the servo's control law (:class:`~at_suite.agents.servo.ServoPolicy`) until a
:class:`~at_suite.sequencer.WaypointSequencer` says the pose is reached, as a servo run of the env does;
:meth:`TemplateRecorder.move_joints` servos to the forward kinematics of joint targets with those
targets as OSC's null-space posture.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .. import geometry as geo
from ..errors import ConfigError
from ..templates import (GRIPPER_MAX, GRIPPER_OPEN, Action, AffordanceTemplate, Pose, Tolerance, ToleranceSpec, Waypoint,
                         WaypointTarget)
from ..templates.loader import dump, dumps, from_dict

__all__ = ["TemplateRecorder", "RecorderError", "RecordedWaypoint", "BASE_FRAME", "EMPTY_GRIP", "HOLD_TOLERANCE",
           "TELEOP_KEYS", "display_missing", "teleop"]

BASE_FRAME = "base"
"""The name :meth:`TemplateRecorder.move_to` takes for the robot base frame."""

EMPTY_GRIP = 0.005
"""Fingers closed to at most this opening (m) hold nothing (:meth:`TemplateRecorder.close`)."""

HOLD_TOLERANCE = 0.01
"""The gripper tolerance (m) of a waypoint recorded while the fingers hold an object
(:meth:`TemplateRecorder.close`): the held object meets it, open or empty fingers do not."""


class RecorderError(ConfigError):
    """A recorder given an env, a frame, a pose or a path it cannot use, or a motion that failed."""


@dataclass(frozen=True)
class RecordedWaypoint:
    """One added waypoint: as the template writes it, and its end-effector target in the base frame as the env
    resolves the saved template at reset (:meth:`TemplateRecorder.targets`)."""

    waypoint: Waypoint
    target: WaypointTarget


def _robosuite_env(env: Any) -> Any:
    """The robosuite env of ``env``: itself, or the one inside a gymnasium adapter (wrapped or not)."""
    inner = getattr(getattr(env, "unwrapped", env), "robosuite_env", None)
    return inner if inner is not None else env


def _as_matrix(pose: Any, name: str) -> np.ndarray:
    """A :class:`Pose`, a 4x4 transform or ``(xyz, quat wxyz)`` as a 4x4 float array."""
    if isinstance(pose, Pose):
        return pose.matrix
    try:
        if isinstance(pose, (tuple, list)) and len(pose) == 2 and np.size(pose[0]) == 3:
            T = geo.make_pose(np.asarray(pose[0], dtype=float), np.asarray(pose[1], dtype=float))
        else:
            T = np.asarray(pose, dtype=float)
    except (TypeError, ValueError):
        raise RecorderError(f"{name}: expected a Pose, a 4x4 transform or (xyz, quat), got {pose!r}") from None
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise RecorderError(f"{name}: expected a finite 4x4 transform, got shape {T.shape}")
    return T


class TemplateRecorder:
    """Moves the arm of ``env`` and records waypoints in the template object ``frame``.

    ``env``: a built, reset at_suite arm env with a template (robosuite's or gymnasium-wrapped); the
    recorder steps it (an episode that ends, at its horizon, stops a motion with :class:`RecorderError`:
    build the env with a longer ``horizon`` to record long actions).
    ``frame``: an object of the env's template; waypoints are stored in it.
    ``action``: the name of the recorded action in the saved template (not one of the template's own).
    ``keep_actions``: whether the saved template keeps the template's own actions beside the recorded one.
    ``name`` / ``description``: the saved template's name (default: the env template's) and the recorded
    action's description. ``success``: the action's ``success`` as a template writes it (None: the env's
    default), checked when saving.
    ``position_tolerance`` (m) / ``orientation_tolerance`` (rad): when a motion counts as reached;
    ``max_steps``: control steps a motion may take before it fails; ``gripper_steps``: control steps
    a gripper change is given to settle. ``position_gain``, ``rotation_gain``, ``max_translation``,
    ``max_rotation``: the servo's (:class:`~at_suite.agents.servo.ServoPolicy`).
    """

    def __init__(self, env: Any, frame: str, *, action: str = "recorded", keep_actions: bool = True,
                 name: str | None = None, description: str = "", success: Any = None,
                 position_tolerance: float = 0.005, orientation_tolerance: float = 0.05,
                 max_steps: int = 300, gripper_steps: int = 25,
                 position_gain: float = 1.0, rotation_gain: float = 1.0,
                 max_translation: float = 0.05, max_rotation: float = 0.10) -> None:
        from ..agents.servo import ServoPolicy
        from ..envs.observation import ObservationSpec

        self.env = _robosuite_env(env)
        template = getattr(self.env, "template", None)
        if not isinstance(template, AffordanceTemplate) or not hasattr(self.env, "eef_pose"):
            raise RecorderError(f"env: expected an at_suite arm env with a template, got {type(env).__name__}")
        if getattr(self.env, "sequencer", None) is None:
            raise RecorderError("env: reset the env before recording")
        if frame not in template.object_names:
            raise RecorderError(f"frame: {frame!r} is not an object of template '{template.name}'; its objects: "
                                f"{', '.join(template.object_names)}")
        if action in template.action_names and keep_actions:
            raise RecorderError(f"action: {action!r} is already an action of template '{template.name}'; "
                                "give another name or keep_actions=False")
        for knob, value in (("position_tolerance", position_tolerance), ("orientation_tolerance", orientation_tolerance)):
            if isinstance(value, bool) or not isinstance(value, (int, float, np.number)) or not (
                    np.isfinite(value) and value > 0):
                raise RecorderError(f"{knob}: expected a finite number > 0, got {value!r}")
        for knob, value in (("max_steps", max_steps), ("gripper_steps", gripper_steps)):
            if not isinstance(value, (int, np.integer)) or value < 1:
                raise RecorderError(f"{knob}: expected an integer >= 1, got {value!r}")
        self.template = template
        self.frame = frame
        self.action = action
        self.keep_actions = bool(keep_actions)
        self.name = name if name is not None else template.name
        self.description = description
        self.success = success
        self.position_tolerance = float(position_tolerance)
        self.orientation_tolerance = float(orientation_tolerance)
        self.max_steps = int(max_steps)
        self.gripper_steps = int(gripper_steps)
        self._holding = False  # the commanded opening is where the fingers stopped on an object (close())
        self._spec = ObservationSpec((("pos_error", 3), ("rot_error", 3), ("target_gripper", 1)))
        self._servo = ServoPolicy(self._spec, position_gain=position_gain, rotation_gain=rotation_gain,
                                  max_translation=max_translation, max_rotation=max_rotation)
        if template.tracked_objects and getattr(self.env, "timestep", 0) != 0:
            raise RecorderError(f"env: template '{template.name}' has tracked frames "
                                f"({', '.join(template.tracked_objects)}), which follow their bodies from where "
                                f"they are at reset, and the env has taken {self.env.timestep} steps since its "
                                "reset; start the recorder right after reset()")
        self.base_T_root = geo.compose(self.env.base_T_world, self.env.body_pose(template.anchor))
        # each tracked object's body where it is now: its frame (and those below it) follow the body from here
        self._bodies_at_start = {name: self._base_T_body(name) for name in template.tracked_objects}
        self.gripper: str | float = "open"
        self.waypoints: list[RecordedWaypoint] = []

    # -- state ------------------------------------------------------------------------------------
    def eef_pose(self, frame: str | None = None) -> np.ndarray:
        """The end-effector pose (4x4) now, in ``frame`` (default: the recorder's; :data:`BASE_FRAME`)."""
        pos, rot = self.env.eef_pose()
        base_T_ee = geo.make_pose(pos, rotation=rot)
        return base_T_ee if frame == BASE_FRAME else geo.invert(self._base_T(frame)) @ base_T_ee

    @property
    def base_T_frame(self) -> np.ndarray:
        """The recorder's frame in the base frame now (4x4): where the frame tree put it when the recorder
        started, moved with its body since then when the frame is tracked."""
        return self._base_T(self.frame)

    def _base_T_body(self, tracked: str) -> np.ndarray:
        """The base-frame pose now of the body that tracked object ``tracked`` follows."""
        return geo.compose(self.env.base_T_world, self.env.body_pose(self.template.object(tracked).body))

    def _base_T(self, frame: str | None) -> np.ndarray:
        if frame == BASE_FRAME:
            return np.eye(4)
        name = self.frame if frame is None else frame
        if name not in self.template.object_names:
            raise RecorderError(f"frame: {name!r} is neither {BASE_FRAME!r} nor an object of template "
                                f"'{self.template.name}'; its objects: {', '.join(self.template.object_names)}")
        base_T_frame = self.base_T_root @ self.template.object_pose(name)
        tracked = self.template.tracking_object(name)
        if tracked is None:
            return base_T_frame
        # moved rigidly with the body since the recorder started (the env's rule for a tracked target)
        return self._base_T_body(tracked) @ geo.invert(self._bodies_at_start[tracked]) @ base_T_frame

    # -- motion -----------------------------------------------------------------------------------
    def move_to(self, pose: Any, *, frame: str | None = None, gripper: str | float | None = None) -> int:
        """Servo the end effector to ``pose`` (a :class:`Pose`, a 4x4 transform or ``(xyz, quat wxyz)``)
        in ``frame`` (default: the recorder's; :data:`BASE_FRAME` or another template object), with the
        gripper commanded as ``gripper`` (default: as it is). Returns the control steps taken;
        :class:`RecorderError` when the pose is not reached within ``max_steps``."""
        T = self._base_T(frame) @ _as_matrix(pose, "pose")
        if gripper is not None:
            self.gripper = self._check_gripper(gripper)
            self._holding = False
        self.env.set_nullspace_posture(geo.pose_position(T), T[:3, :3])
        return self._servo_to(T, "move_to")

    def move_joints(self, q: Sequence[float]) -> int:
        """Move the arm to the joint positions ``q`` (rad, one per arm joint, within the joint limits):
        the servo to their forward kinematics, with ``q`` as OSC's null-space posture. Returns the
        control steps taken; :class:`RecorderError` for a bad ``q`` or a target not reached."""
        import mujoco

        q = np.asarray(q, dtype=float)
        idx = self.env.arm_qpos_indexes
        if q.shape != (len(idx),) or not np.all(np.isfinite(q)):
            raise RecorderError(f"q: expected {len(idx)} finite joint positions, got {np.shape(q)}")
        model, data = self.env.mj_model, self.env.mj_data
        joints = np.array(self.env.robots[0]._ref_joint_indexes)
        low, high = model.jnt_range[joints, 0], model.jnt_range[joints, 1]
        limited = model.jnt_limited[joints].astype(bool)
        outside = np.flatnonzero(limited & ((q < low) | (q > high)))
        if len(outside):
            i = int(outside[0])
            raise RecorderError(f"q: joint {i} at {q[i]:.4f} rad is outside its limits [{low[i]:.4f}, {high[i]:.4f}]")
        scratch = mujoco.MjData(model)
        scratch.qpos[:] = data.qpos
        scratch.qpos[idx] = q
        mujoco.mj_kinematics(model, scratch)
        site = self.env.eef_site_id
        pos, rot = self.env.to_base(scratch.site_xpos[site].copy(), scratch.site_xmat[site].reshape(3, 3).copy())
        robot = self.env.robots[0]
        controller = robot.part_controllers[robot.arms[0]]
        if hasattr(controller, "initial_joint"):
            controller.initial_joint = q.copy()
        if self.env.fast_arm_control is not None:
            self.env.fast_arm_control.set_nullspace_target(q.copy())
        return self._servo_to(geo.make_pose(pos, rotation=rot), "move_joints")

    def grip(self, gripper: str | float) -> int:
        """Command the gripper (``"open"``, ``"closed"`` or an opening in m) holding the pose, for
        ``gripper_steps`` control steps. Returns the steps taken."""
        self.gripper = self._check_gripper(gripper)
        self._holding = False
        target = self._target(self.eef_pose(BASE_FRAME))
        for _ in range(self.gripper_steps):
            self._step(target)
        return self.gripper_steps

    def close(self) -> str | float:
        """Close the gripper (:meth:`grip`). When the fingers stop on an object (more than
        :data:`EMPTY_GRIP` apart, and closed: under half of ``"open"``), the opening they stopped at
        becomes the commanded gripper, and each waypoint :meth:`add` records while it holds asks for it
        within :data:`HOLD_TOLERANCE` (docs/template-format.md: a waypoint that holds an object asks for
        the opening it leaves the fingers). Returns the gripper as commanded now."""
        self.grip("closed")
        opening = float(self.env.gripper_opening())
        if EMPTY_GRIP < opening < GRIPPER_OPEN / 2.0:
            self.gripper = round(opening, 4)
            self._holding = True
        return self.gripper

    def _check_gripper(self, gripper: Any) -> str | float:
        """``"open"``, ``"closed"`` or an opening in [0, GRIPPER_MAX] m, else :class:`RecorderError`."""
        if gripper in ("open", "closed"):
            return gripper
        if not isinstance(gripper, str):
            try:
                opening = float(gripper)
            except (TypeError, ValueError):
                opening = float("nan")
            if 0.0 <= opening <= GRIPPER_MAX:
                return opening
        raise RecorderError(f"gripper: expected 'open', 'closed' or an opening in [0, {GRIPPER_MAX}] m, "
                            f"got {gripper!r}")

    def _target(self, base_T_ee: np.ndarray) -> WaypointTarget:
        wp = Waypoint(frame=self.frame, origin=Pose.identity(), gripper=self.gripper)
        return WaypointTarget(index=0, label=None, position=geo.pose_position(base_T_ee),
                              quat=geo.pose_quat(base_T_ee), gripper=wp.gripper_opening,
                              gripper_closed=wp.gripper_closed,
                              tolerance=Tolerance(self.position_tolerance, self.orientation_tolerance, None))

    def _step(self, target: WaypointTarget) -> None:
        from ..envs.observation import OBS_KEY, waypoint_observation

        if self.env.done:
            raise RecorderError(f"env: its episode ended (horizon {self.env.horizon} steps); build it with a "
                                "longer horizon to record this action")
        pos, rot = self.env.eef_pose()
        obs = waypoint_observation(self._spec, joint_pos=np.zeros(0), joint_vel=np.zeros(0), eef_pos=pos,
                                   eef_rot=rot, fingers=self.env.finger_qpos(), target=target, progress=0.0)
        self.env.step(self._servo.action(obs[OBS_KEY]))

    def _servo_to(self, base_T_ee: np.ndarray, what: str) -> int:
        from ..sequencer import WaypointSequencer

        target = self._target(base_T_ee)
        sequencer = WaypointSequencer((target,), settle_tolerance=self.env.settle_tolerance)
        for step in range(1, self.max_steps + 1):
            self._step(target)
            pos, rot = self.env.eef_pose()
            sequencer.update(pos, geo.mat_to_quat(rot), self.env.finger_qpos(), self.env._joint_state())
            if sequencer.done:
                return step
        pos, rot = self.env.eef_pose()
        raise RecorderError(f"{what}: the pose was not reached in {self.max_steps} steps (position error "
                            f"{np.linalg.norm(target.position - pos):.4f} m, orientation error "
                            f"{geo.angle_between(rot, target.rotation):.3f} rad)")

    # -- recording --------------------------------------------------------------------------------
    def add(self, label: str | None = None, *, gripper: str | float | None = None,
            position_tolerance: float | None = None, orientation_tolerance: float | None = None,
            gripper_tolerance: float | None = None) -> RecordedWaypoint:
        """Store the end-effector pose now as a waypoint in the recorder's frame as it is now (a tracked frame
        where its body is now), labelled ``label``,
        with ``gripper`` (default: the gripper as commanded now) and its tolerances (m, rad, m; None:
        inherited from the template). A ``gripper`` other than the one commanded is then actuated
        (:meth:`grip`), so the motions that follow hold it."""
        command = self.gripper if gripper is None else self._check_gripper(gripper)
        if gripper_tolerance is None and self._holding and command == self.gripper:
            gripper_tolerance = HOLD_TOLERANCE
        tolerance = None
        if any(v is not None for v in (position_tolerance, orientation_tolerance, gripper_tolerance)):
            tolerance = ToleranceSpec(position_tolerance, orientation_tolerance, gripper_tolerance)
        frame_T_ee = self.eef_pose()
        wp = Waypoint(frame=self.frame, origin=Pose.from_matrix(frame_T_ee), gripper=command,
                      tolerance=tolerance, label=label)
        self.waypoints.append(RecordedWaypoint(wp, self._resolved(wp, len(self.waypoints))))
        if command != self.gripper:
            self.grip(command)
        return self.waypoints[-1]

    def _resolved(self, wp: Waypoint, index: int) -> WaypointTarget:
        action = Action(name=self.action, waypoints_spec=(wp,), objects=self.template.objects,
                        template_tolerance=self.template.default_tolerance)
        t = action.waypoints(self.base_T_root)[0]
        return WaypointTarget(index=index, label=t.label, position=t.position, quat=t.quat, gripper=t.gripper,
                              gripper_closed=t.gripper_closed, tolerance=t.tolerance)

    def targets(self) -> tuple[WaypointTarget, ...]:
        """The recorded waypoints' end-effector targets in the base frame, with the frames where they were when
        the recorder started (as the env resolves the saved template at reset; a waypoint in a tracked frame
        then follows its body)."""
        return tuple(r.target for r in self.waypoints)

    def recorded_action(self) -> Action:
        """The recorded action (:class:`RecorderError` before any :meth:`add`)."""
        if not self.waypoints:
            raise RecorderError("add: no waypoint recorded yet; add() one before saving")
        return Action(name=self.action, waypoints_spec=tuple(r.waypoint for r in self.waypoints),
                      description=self.description)

    def template_dict(self) -> dict[str, Any]:
        """The template the recorder saves, as a JSON-serialisable dict (validated by the loader)."""
        action = self.recorded_action()
        base = AffordanceTemplate(name=self.name, env=self.template.env, anchor=self.template.anchor,
                                  objects=self.template.objects,
                                  actions=(self.template.actions if self.keep_actions else ()) + (action,),
                                  description=self.template.description,
                                  default_tolerance=self.template.default_tolerance)
        data = dump(base)
        if self.success is not None:
            data["actions"][self.action]["success"] = self.success
            from_dict(data)  # the success checked against the env's task_state keys
        return data

    def save(self, path: str | Path) -> Path:
        """Write the template (:meth:`template_dict`) as JSON to ``path`` and return it;
        :class:`RecorderError` when the file cannot be written."""
        import os

        from ..outputs import temporary_sibling

        p = Path(path)
        text = dumps(from_dict(self.template_dict()))
        tmp = None
        try:  # through a temporary file and a rename: never a half-written template
            tmp = temporary_sibling(p)
            tmp.write_text(text, encoding="utf-8")
            os.replace(tmp, p)
        except OSError as e:
            if tmp is not None:
                tmp.unlink(missing_ok=True)
            raise RecorderError(f"save: cannot write {p}: {e.strerror or e}") from None
        return p


# -- teleoperation (needs a display) ------------------------------------------------------------------

#: Keys of :func:`teleop` (GLFW key codes as ``mujoco.viewer`` passes them) -> base-frame step direction.
TELEOP_KEYS: dict[str, tuple[float, float, float]] = {
    "I": (1.0, 0.0, 0.0), "K": (-1.0, 0.0, 0.0), "J": (0.0, 1.0, 0.0), "L": (0.0, -1.0, 0.0),
    "U": (0.0, 0.0, 1.0), "O": (0.0, 0.0, -1.0),
}
_KEY_ENTER, _KEY_GRIPPER = 257, ord("G")


def display_missing() -> str | None:
    """Why no window can open here (None when a display is set: ``DISPLAY`` or ``WAYLAND_DISPLAY``, or
    not Linux)."""
    import os
    import sys

    if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        return "no display (DISPLAY is not set)"
    return None


def teleop(rec: TemplateRecorder, path: str | Path, *, step: float = 0.01) -> Path:
    """Record by keyboard in a ``mujoco.viewer`` window: I/K, J/L, U/O move the end effector by ``step``
    (m) along base x, y, z; G closes the gripper (:meth:`TemplateRecorder.close`: on an object, the
    opening it stopped at) or opens it; Enter adds a waypoint; closing the window saves the
    template to ``path`` (when a waypoint was added). :class:`RecorderError` without a display."""
    why = display_missing()
    if why is not None:
        raise RecorderError(f"teleop: {why}; record headless from Python with "
                            "at_suite.authoring.recorder.TemplateRecorder")
    import mujoco.viewer

    pending: list[int] = []
    codes = {ord(k): np.array(v) * step for k, v in TELEOP_KEYS.items()}
    with mujoco.viewer.launch_passive(rec.env.mj_model, rec.env.mj_data, key_callback=pending.append) as viewer:
        while viewer.is_running():
            while pending:
                key = pending.pop(0)
                if key in codes:
                    T = rec.eef_pose(BASE_FRAME)
                    T[:3, 3] += codes[key]
                    try:
                        rec.move_to(T, frame=BASE_FRAME)
                    except RecorderError as e:
                        print(e)
                elif key == _KEY_GRIPPER:
                    if rec.gripper == "open":
                        print(f"gripper: {rec.close()}")
                    else:
                        rec.grip("open")
                elif key == _KEY_ENTER:
                    wp = rec.add(f"#{len(rec.waypoints)}").waypoint
                    print(f"added waypoint {wp.label}: xyz {np.round(wp.origin.xyz, 4).tolist()} in {rec.frame}, "
                          f"gripper {wp.gripper}")
            viewer.sync()
    return rec.save(path) if rec.waypoints else Path(path)
