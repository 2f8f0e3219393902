"""Arm tasks that follow an affordance template's waypoints (or waypoints of their own).

:class:`WaypointEnv` resolves a template action into base-frame waypoint targets from the pose of the
template's anchor body at reset (re-resolving, every control step, the targets in frames that track a
body: :meth:`WaypointEnv.update_tracked_targets`), runs a :class:`~at_suite.sequencer.WaypointSequencer`
every control step, observes the current target (:func:`~at_suite.envs.observation.waypoint_observation`)
and rewards the agent with :func:`~at_suite.rewards.waypoint_reward` against it.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ... import geometry as geo
from ...rewards import RewardConfig, RewardTerms, action_effort, gripper_error, waypoint_reward
from ...sequencer import WaypointSequencer
from ...templates import AffordanceTemplate, WaypointTarget
from ...templates.loader import dump_success
from ...templates.success import Success
from ..arguments import EnvConfigError, check_choice, check_positive
from ..core import unregister
from ..observation import ObservationSpec, check_observation_options, waypoint_observation, waypoint_observation_spec
from .arm import ArmEnv
from .pose_kernel import finish_angle, finish_rotation_error, pose_errors
from .template_action import (DEFAULT_BODY_TOLERANCE, BodyPoseError, body_pose_error, check_anchor, check_bodies,
                              check_body_tolerance, check_placement_noise, load_template_action, sample_placement_error)

__all__ = ["WaypointEnv", "NULLSPACE_POSTURES"]

NULLSPACE_POSTURES = ("waypoint", "start")
"""OSC null-space targets: the current waypoint's inverse-kinematics solution, or robosuite's (the
configuration at reset)."""


class WaypointEnv(ArmEnv):
    """Base: a robot arm following the waypoints of an affordance-template action.

    Subclasses add their objects (:meth:`_load_objects`, :meth:`_place_objects`), declare their
    ``task_state`` keys (``TASK_STATE_KEYS``), give their default success (:meth:`_default_success`) and,
    when they take no template, give their own targets (:meth:`_task_targets`).

    Success: the template action's ``success`` when it states one (:attr:`success_spec`, checked every
    step against :meth:`task_state` and whether every waypoint is reached; latched or not as it says),
    else the subclass's default, latched. With ``terminate_on_success``, a success held ``at_end`` ends
    the episode only once every waypoint is reached (:meth:`_success_is_final`).

    ``nullspace_posture``: what OSC_POSE's null-space term pulls the arm towards. ``'waypoint'``
    (default): when a waypoint becomes current, the inverse-kinematics solution of its pose nearest the
    arm's configuration (:meth:`~at_suite.envs.manipulation.arm.ArmEnv.set_nullspace_posture`);
    ``'start'``: robosuite's, the configuration at reset, which holds a joint on its limit for tilted
    goals far from the start (docs/results.md). The agent's action is OSC_POSE's either way.

    Live frames: template objects bound to a body (``body``) are checked at every reset: the body's pose
    relative to the anchor must be within ``body_tolerance`` (position m, angle rad; default 1 cm, 3 deg)
    of the object's frame in the template, else :class:`~at_suite.envs.manipulation.template_action.BodyPoseError`
    (a body missing from the scene is a ``BodyBindingError`` when the model is built). The targets of
    waypoints in a tracked object's frame (``track``, or below one) follow its body every control step,
    rigidly attached to it as they were at reset; the others stay where they were resolved at reset.

    The rest: ``template`` and ``action`` (default: :attr:`DEFAULT_TEMPLATE` and its first action; the
    template's anchor must be a body of the env, checked when the model is built),
    ``reward_config`` (:class:`~at_suite.rewards.RewardConfig`), the observation options
    (``orientation_repr``, ``observation``: :mod:`at_suite.envs.observation`), ``placement_noise``
    (an operator's error in placing the template: position m, yaw rad, standard deviations) and the
    sequencer's ``position_tolerance`` (m, > 0, overriding the template's; None keeps them) and
    ``settle_tolerance`` (> 0, the joint motion per step below which the arm counts as settled); then
    :class:`~at_suite.envs.manipulation.arm.ArmEnv`'s, :class:`~at_suite.envs.core.CoreMixin`'s and
    robosuite's.
    """

    DEFAULT_TEMPLATE: str | None = None
    """Builtin template used when ``template`` is not given."""

    POLICY_ARGUMENTS = {"orientation_repr": "rot6d", "observation": "full"}
    TEMPLATE_SUCCESS = True

    def __init__(
        self,
        robots: str | list[str] = "Panda",
        *,
        template: str | Path | Mapping | AffordanceTemplate | None = None,
        action: str | None = None,
        reward_config: RewardConfig | Mapping[str, float] | None = None,
        orientation_repr: str = POLICY_ARGUMENTS["orientation_repr"],
        observation: str = POLICY_ARGUMENTS["observation"],
        placement_noise: tuple[float, float] = (0.0, 0.0),
        position_tolerance: float | None = None,
        settle_tolerance: float = 0.005,
        nullspace_posture: str = "waypoint",
        body_tolerance: tuple[float, float] = DEFAULT_BODY_TOLERANCE,
        **kwargs: Any,
    ) -> None:
        check_observation_options(orientation_repr, observation)
        check_choice("nullspace_posture", nullspace_posture, NULLSPACE_POSTURES)
        self.position_tolerance = check_positive("position_tolerance", position_tolerance, "m",
                                                 none="the template's")
        self.settle_tolerance = check_positive("settle_tolerance", settle_tolerance, "joint motion per step")
        self.placement_noise = check_placement_noise(placement_noise)
        self.body_tolerance = check_body_tolerance(body_tolerance)
        self._tracking: tuple[_TrackedBody, ...] = ()
        self.template, self.action_name = load_template_action(
            type(self).__name__, template if template is not None else self.DEFAULT_TEMPLATE, action)
        self.success_spec: Success | None = (self.template.action(self.action_name).success
                                             if self.template is not None else None)
        if isinstance(reward_config, RewardConfig):
            self.reward_config = reward_config
        elif reward_config is None or isinstance(reward_config, Mapping):
            try:
                self.reward_config = RewardConfig.from_dict(reward_config)
            except ValueError as e:
                raise EnvConfigError(f"reward_config: {e}") from None
        else:
            raise EnvConfigError(f"reward_config: expected a RewardConfig, a mapping of its fields or None, "
                                 f"got {reward_config!r}")
        self.orientation_repr = orientation_repr
        self.observation = observation
        self.nullspace_posture = nullspace_posture
        self._posture_for: int | None = None
        self._obs_spec: ObservationSpec | None = None
        self.sequencer: WaypointSequencer | None = None
        self.targets: tuple[WaypointTarget, ...] = ()
        self._events_seen = 0
        self._step_state: tuple | None = None
        super().__init__(robots, **kwargs)

    # -- task identity --------------------------------------------------------------------------
    @property
    def template_name(self) -> str | None:
        """Name of the template the waypoints come from (None when the env makes its own)."""
        return self.template.name if self.template is not None else None

    def waypoint_labels(self) -> tuple[str, ...]:
        """Labels of this episode's targets, ``"#i"`` for an unlabelled one."""
        return tuple(t.label or f"#{t.index}" for t in self.targets)

    # -- success -------------------------------------------------------------------------------
    @property
    def success_latches(self) -> bool:
        """Whether success, once met, stays: the template's ``hold`` when it states a success, else True."""
        return self.success_spec is None or self.success_spec.latches

    def _check_success(self) -> bool:
        """This step's success check: the template action's success when it states one, else the default."""
        if self.success_spec is None:
            return self._default_success()
        return self.success_spec.holds(self.task_state(), self.sequencer.done)

    def _success_is_final(self) -> bool:
        """A latched success is final at once; one held ``at_end`` only once every waypoint is reached (the
        action is over: the waypoints still to come could undo it), so that ``terminate_on_success`` ends
        the episode at the first step after the action where the condition holds."""
        return self.success_latches or self.sequencer.done

    def _default_success(self) -> bool:
        """The task's own success check (used when the template action states none)."""
        raise NotImplementedError

    def success_report(self) -> dict[str, Any]:
        """``{"source": "template", "success": <as the template writes it>}`` when the template action states
        a success, else ``{"source": "env"}`` (the env's default)."""
        if self.success_spec is None:
            return super().success_report()
        return {"source": "template", "success": dump_success(self.success_spec)}

    # -- hooks for subclasses -------------------------------------------------------------------
    def _task_targets(self) -> tuple[WaypointTarget, ...]:
        """Base-frame waypoint targets for this episode (default: the template action at the anchor)."""
        placement_error = sample_placement_error(self.rng, self.placement_noise)
        base_T_root = geo.compose(self.base_T_world, self.body_pose(self.template.anchor), placement_error)
        return self.template.action(self.action_name).waypoints(base_T_root)

    # -- model -----------------------------------------------------------------------------------
    def _load_model(self) -> None:
        super()._load_model()
        check_anchor(self.template, self.model, type(self).__name__)
        check_bodies(self.template, self.model, type(self).__name__)

    # -- reset -----------------------------------------------------------------------------------
    def _reset_internal(self) -> None:
        super()._reset_internal()
        self._obs_spec = self.observation_spec_flat  # once per reset, not per step
        self.targets = tuple(self._task_targets())
        self._check_body_poses()
        self._tracking = self._tracked_bodies()
        self.sequencer = WaypointSequencer(self.targets, position_tolerance=self.position_tolerance,
                                           settle_tolerance=self.settle_tolerance)
        self._events_seen = 0
        self._step_state = None
        self._posture_for = None
        self._update_posture()

    # -- live frames ----------------------------------------------------------------------------
    def _check_body_poses(self) -> None:
        """:class:`BodyPoseError` for the first bound object whose body, relative to the anchor, is farther
        than ``body_tolerance`` from the object's frame in the template."""
        if self.template is None or not self.template.bound_objects:
            return
        anchor_T_world = geo.invert(self.body_pose(self.template.anchor))
        for obj in self.template.bound_objects:
            distance, angle = body_pose_error(self.template.object_pose(obj.name),
                                              anchor_T_world @ self.body_pose(obj.body))
            if not (distance <= self.body_tolerance[0] and angle <= self.body_tolerance[1]):
                raise BodyPoseError(obj.name, obj.body, self.template.name, distance, angle, self.body_tolerance)

    def _tracked_bodies(self) -> tuple["_TrackedBody", ...]:
        """For each tracked object with waypoints in its frame (or below it): its body and each such
        waypoint's target in the body's frame, as resolved at reset. Empty without tracked objects."""
        if self.template is None or not self.template.tracked_objects:
            return ()
        action = self.template.action(self.action_name)
        groups: dict[str, list[int]] = {}
        for i, wp in enumerate(action.waypoints_spec):
            tracker = self.template.tracking_object(wp.frame)
            if tracker is not None:
                groups.setdefault(tracker, []).append(i)
        out = []
        for name, indexes in groups.items():
            body = self.template.object(name).body
            base_T_body = self.base_T_world @ self.body_pose(body)
            body_T_base = geo.invert(base_T_body)
            out.append(_TrackedBody(body, base_T_body, tuple((i, body_T_base @ self.targets[i].pose) for i in indexes)))
        return tuple(out)

    def update_tracked_targets(self) -> bool:
        """Re-resolve the targets in tracked frames from their bodies' current poses (each control step,
        before the reward and the sequencer read them); True when any moved. Nothing to do, and False,
        without tracked objects."""
        moved = False
        targets = list(self.targets)
        for tracked in self._tracking:
            base_T_body = self.base_T_world @ self.body_pose(tracked.body)
            if np.array_equal(base_T_body, tracked.base_T_body):
                continue
            tracked.base_T_body = base_T_body
            moved = True
            for i, body_T_target in tracked.targets:
                old = targets[i]
                T = base_T_body @ body_T_target
                targets[i] = WaypointTarget(index=old.index, label=old.label, position=geo.pose_position(T),
                                            quat=geo.pose_quat(T), gripper=old.gripper,
                                            gripper_closed=old.gripper_closed, tolerance=old.tolerance)
        if moved:
            self.targets = tuple(targets)
            self.sequencer.set_waypoints(self.targets)
        return moved

    def reset_info(self) -> dict[str, Any]:
        return {"is_success": False, "waypoint_index": 0, "waypoints_reached": 0, "n_waypoints": len(self.sequencer),
                **self.waypoint_errors(), **self.task_state()}

    def _update_posture(self) -> None:
        """With ``nullspace_posture='waypoint'``, once per waypoint: OSC's null-space target becomes the
        inverse-kinematics solution of the current waypoint's pose nearest the arm's configuration
        (kept as it is when none is found)."""
        if self.nullspace_posture != "waypoint" or self.sequencer.done or self.sequencer.index == self._posture_for:
            return
        self._posture_for = self.sequencer.index
        wp = self.sequencer.current
        self.set_nullspace_posture(wp.position, wp.rotation)

    # -- state --------------------------------------------------------------------------------
    def waypoint_errors(self, pose: tuple[np.ndarray, np.ndarray] | None = None,
                        fingers: np.ndarray | None = None) -> dict[str, float]:
        """Position (m), orientation (rad) and gripper (m, both fingers) errors to the current target
        (``pose``: :meth:`eef_pose`, ``fingers``: :meth:`finger_qpos`, read when not given)."""
        pos, rot = self.eef_pose() if pose is None else pose
        fingers = self.finger_qpos() if fingers is None else fingers
        wp = self.sequencer.current
        return {
            "position_error": geo.norm(wp.position - pos),
            "orientation_error": float(geo.angle_between(rot, wp.rotation)),
            "gripper_error": float(gripper_error(fingers, wp.gripper)),
        }

    # -- observation ----------------------------------------------------------------------------
    @property
    def observation_spec_flat(self) -> ObservationSpec:
        """Layout of ``obs[OBS_KEY]``; a policy trained on one layout needs the same layout."""
        return waypoint_observation_spec(len(self._arm_qpos_idx), self.observation, self.orientation_repr)

    def _get_observations(self, force_update: bool = False) -> OrderedDict:
        # the step's end-effector pose and fingers, read once by _step_task (the state is the same), and the
        # rotation error to its target while that is still the current one
        state, self._step_state = self._step_state, None
        target, rot_error = self.sequencer.current, None
        if state is None:
            pos, rot, fingers = (*self.eef_pose(), self.finger_qpos())
        else:
            pos, rot, fingers, state_target, q_error, sin_half = state
            if state_target is target:
                rot_error = finish_rotation_error(q_error, sin_half)
        return waypoint_observation(
            self._obs_spec, joint_pos=self._data_qpos[self._arm_qpos_idx],
            joint_vel=self._data_qvel[self._arm_qvel_idx], eef_pos=pos, eef_rot=rot,
            fingers=fingers, target=target, progress=self.sequencer.progress,
            orientation_repr=self.orientation_repr, rot_error=rot_error)

    # -- reward and info ------------------------------------------------------------------------
    def reward_terms(self, errors: Mapping[str, float] | None = None, effort: float = 0.0,
                     region: tuple[float, float, float] | None = None) -> RewardTerms:
        """The waypoint reward's terms against the current target (``errors``: :meth:`waypoint_errors`,
        computed when not given; ``effort``: the step's :meth:`action_effort`; ``region``:
        :meth:`success_region`, read when not given)."""
        err = self.waypoint_errors() if errors is None else errors
        speed = self.joint_speed() if self.reward_config.settle_weight or self.reward_config.success_bonus else 0.0
        return waypoint_reward(err["position_error"], err["gripper_error"], err["orientation_error"],
                               self.reward_config, reached=self.sequencer.reached, joint_speed=speed, effort=effort,
                               region=self.success_region() if region is None else region)

    def success_region(self) -> tuple[float, float, float] | None:
        """The reward's success region when it is the current waypoint's tolerances
        (``reward.success_at_tolerance``: :meth:`~at_suite.sequencer.WaypointSequencer.tolerances`), else None."""
        return self.sequencer.tolerances() if self.reward_config.success_at_tolerance else None

    def action_effort(self, action: np.ndarray | None) -> float:
        """The effort the reward charges for ``action``: :func:`~at_suite.rewards.action_effort` of its arm
        part; 0 for None and while the action cost is off (not computed then)."""
        if action is None or not self.reward_config.action_weight:
            return 0.0
        start, stop = self.arm_action_slice
        return action_effort(np.asarray(action, dtype=np.float64)[start:stop])

    def joint_speed(self) -> float:
        """The arm's joint speed now (rad/s, the norm over its joints): what the reward's settle term and
        success bonus read."""
        v = self.sim.data.qvel[self._arm_qvel_idx]
        return float(np.sqrt(v.dot(v)))

    def reward(self, action: np.ndarray | None = None) -> float:
        """Tanh waypoint reward against the current target, less the cost of ``action`` (see
        :mod:`at_suite.rewards`)."""
        return self.reward_terms(effort=self.action_effort(action)).total

    def _step_task(self, action: np.ndarray) -> tuple[float, dict[str, Any]]:
        """The reward against the waypoint current during the step, then the sequencer's advance."""
        if self._tracking:
            self.update_tracked_targets()
        # once: the errors, the reward, the sequencer and the observation read the same state
        wp = self.sequencer.current
        pos, rot, position_error, cos_half, q_error, sin_half = pose_errors(
            self._base_R, self._base_p, self._eef_xpos, self._eef_xmat, wp.position, wp.rotation)
        fingers = self.finger_qpos()
        errors = {  # waypoint_errors((pos, rot), fingers), the pose's part compiled (the same values)
            "position_error": position_error,
            "orientation_error": finish_angle(cos_half),
            "gripper_error": float(gripper_error(fingers, wp.gripper)),
        }
        effort = self.action_effort(action)
        region = self.success_region()  # once: the reward and the info read the same
        terms = self.reward_terms(errors, effort, region)
        index_before = self.sequencer.index
        self.sequencer.update_rotation(pos, rot, fingers, self._joint_state())
        self._update_posture()
        self._step_state = (pos, rot, fingers, wp, q_error, sin_half)  # for this step's observation (once)
        new_events = self.sequencer.events[self._events_seen:]
        self._events_seen = len(self.sequencer.events)
        info = {
            "waypoint_index": index_before,
            "waypoints_reached": self.sequencer.reached,
            "n_waypoints": len(self.sequencer),
            **errors,
            "reward_position": terms.position,
            "reward_gripper": terms.gripper,
            "reward_orientation": terms.orientation,
            "reward_reached": terms.reached,
            "reward_settle": terms.settle,
            "reward_success": terms.success,
            "reward_action": terms.action,
            "sequencer_done": self.sequencer.done,
            "events": [(e.kind, e.from_index, e.to_index) for e in new_events],
        }
        if self.reward_config.action_weight:  # what a goal-relabelling buffer charges again
            info["action_effort"] = effort
        if region is not None:  # the region of the waypoint current during the step
            info["success_region"] = region
        return terms.total, info


class _TrackedBody:
    """A tracked body's name, its base-frame pose when its targets were last resolved, and
    ``(waypoint index, body_T_target)`` of the waypoints that follow it."""

    __slots__ = ("body", "base_T_body", "targets")

    def __init__(self, body: str, base_T_body: np.ndarray, targets: tuple[tuple[int, np.ndarray], ...]) -> None:
        self.body, self.base_T_body, self.targets = body, base_T_body, targets


unregister(WaypointEnv)
