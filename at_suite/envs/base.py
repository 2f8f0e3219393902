"""Shared base for environments that execute an affordance template's waypoints.

The base environment resolves a template action into base-frame waypoint targets from the pose of
the template's anchor body at reset, runs a :class:`~at_suite.sequencer.WaypointSequencer` every
control step and rewards the agent with :func:`~at_suite.rewards.waypoint_reward` against the
current target. It is not registered with robosuite itself (see :func:`unregister`).
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from robosuite.controllers import load_composite_controller_config
from robosuite.controllers.parts.arm.osc import OperationalSpaceController
from robosuite.environments.base import REGISTERED_ENVS
from robosuite.environments.manipulation.manipulation_env import ManipulationEnv

from .. import geometry as geo
from ..controllers.posture import PostureSolver
from ..errors import ConfigError
from ..rewards import RewardConfig, gripper_error, waypoint_reward
from ..sequencer import WaypointSequencer
from ..templates import GRIPPER_OPEN, AffordanceTemplate, load

__all__ = ["WaypointEnv", "EnvConfigError", "ObservationSpec", "check_range", "check_observation_options", "unregister",
           "ASSETS", "OBSERVATIONS", "ORIENTATION_REPRS", "NULLSPACE_POSTURES"]

ASSETS = Path(__file__).resolve().parent / "assets"
"""Folder of the environments' MJCF files (package data)."""



NULLSPACE_POSTURES = ("waypoint", "start")
"""OSC null-space targets: the current waypoint's inverse-kinematics solution, or robosuite's (the
configuration at reset)."""


class EnvConfigError(ConfigError):
    """An environment argument is invalid (names the argument)."""


def check_range(name: str, value: Any) -> tuple[float, float]:
    """A finite ``(low, high)`` pair with ``low <= high``, else :class:`EnvConfigError` naming ``name``."""
    try:
        low, high = (float(v) for v in value)
    except (TypeError, ValueError):
        raise EnvConfigError(f"{name}: expected (low, high), got {value!r}") from None
    if not (np.isfinite(low) and np.isfinite(high)) or low > high:
        raise EnvConfigError(f"{name}: expected finite (low, high) with low <= high, got {value!r}")
    return low, high


def _robosuite_arguments() -> set[str]:
    """Keyword arguments robosuite's ManipulationEnv accepts (the ones we forward)."""
    import inspect

    return set(inspect.signature(ManipulationEnv.__init__).parameters) - {"self"}


def unregister(cls: type) -> type:
    """Remove an intermediate base class from robosuite's registry (its metaclass adds every subclass)."""
    REGISTERED_ENVS.pop(cls.__name__, None)
    return cls


@dataclass(frozen=True)
class ObservationSpec:
    """Names and sizes of the flat observation's components, in order."""

    components: tuple[tuple[str, int], ...]

    @property
    def size(self) -> int:
        return sum(n for _, n in self.components)

    def slices(self) -> dict[str, slice]:
        out, start = {}, 0
        for name, n in self.components:
            out[name] = slice(start, start + n)
            start += n
        return out

    def to_list(self) -> list[list[Any]]:
        return [[name, n] for name, n in self.components]

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Low and high bounds of the flat observation (see :data:`OBS_BOUNDS`)."""
        low = np.concatenate([np.full(n, OBS_BOUNDS[_bound_key(name)][0]) for name, n in self.components])
        high = np.concatenate([np.full(n, OBS_BOUNDS[_bound_key(name)][1]) for name, n in self.components])
        return low, high


def _bound_key(name: str) -> str:
    return "target_rot" if name.startswith("target_") and name not in ("target_pos", "target_gripper") else name


OBS_BOUNDS: dict[str, tuple[float, float]] = {
    "joint_pos": (-2 * np.pi, 2 * np.pi), "joint_vel": (-50.0, 50.0), "eef_pos": (-5.0, 5.0),
    "eef_rot6d": (-1.0, 1.0), "gripper_qpos": (-2.0, 2.0), "target_pos": (-5.0, 5.0), "target_rot": (-1.0, 1.0),
    "target_gripper": (-1.0, 1.0), "pos_error": (-50.0, 50.0), "rot_error": (-np.pi, np.pi),
    "gripper_error": (-2.0, 2.0), "progress": (0.0, 1.0),
}
"""Bounds of each observation component; the gymnasium adapter clips into them."""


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
    """Raise :class:`EnvConfigError` naming the argument if either observation option is unknown."""
    if orientation_repr not in ORIENTATION_REPRS:
        raise EnvConfigError(f"orientation_repr: expected one of {', '.join(map(repr, ORIENTATION_REPRS))}, "
                             f"got {orientation_repr!r}")
    if observation not in OBSERVATIONS:
        raise EnvConfigError(f"observation: expected one of {', '.join(map(repr, OBSERVATIONS))}, got {observation!r}")


class WaypointEnv(ManipulationEnv):
    """Base: a robot arm following the waypoints of an affordance-template action.

    Subclasses add their objects to the table scene (:meth:`_load_objects`), place them at reset
    (:meth:`_place_objects`), and report task success (:meth:`_check_success`).

    ``nullspace_posture``: what OSC_POSE's null-space term pulls the arm towards. ``'waypoint'``
    (default): when a waypoint becomes current, the inverse-kinematics solution of its pose nearest the
    arm's configuration (:class:`~at_suite.controllers.PostureSolver`); ``'start'``: robosuite's, the
    configuration at reset, which holds a joint on its limit for tilted goals far from the start
    (docs/results.md). The agent's action is OSC_POSE's either way.
    """

    DEFAULT_TEMPLATE: str | None = None
    """Builtin template used when ``template`` is not given."""
    DEFAULT_HORIZON: int = 500
    TABLE_FULL_SIZE: tuple[float, float, float] = (0.8, 0.8, 0.05)
    """Table size (m); the robot stands at its edge."""
    TABLE_OFFSET: tuple[float, float, float] = (0.0, 0.0, 0.8)
    """Table top centre in the world frame (m)."""

    def __init__(
        self,
        robots: str | list[str] = "Panda",
        *,
        template: str | Path | Mapping | AffordanceTemplate | None = None,
        action: str | None = None,
        reward_config: RewardConfig | Mapping[str, float] | None = None,
        orientation_repr: str = "rot6d",
        observation: str = "full",
        placement_noise: tuple[float, float] = (0.0, 0.0),
        position_tolerance: float | None = None,
        settle_tolerance: float = 0.005,
        terminate_on_success: bool = False,
        fast_control: bool = True,
        nullspace_posture: str = "waypoint",
        horizon: int | None = None,
        controller_configs: dict | None = None,
        hard_reset: bool = False,
        has_renderer: bool = False,
        has_offscreen_renderer: bool = False,
        use_camera_obs: bool = False,
        initialization_noise: str | dict | None = "default",
        **robosuite_kwargs: Any,
    ) -> None:
        check_observation_options(orientation_repr, observation)
        if nullspace_posture not in NULLSPACE_POSTURES:
            raise EnvConfigError(f"nullspace_posture: expected one of {list(NULLSPACE_POSTURES)}, got {nullspace_posture!r}")
        if len(placement_noise) != 2 or not all(np.isfinite(v) and v >= 0 for v in placement_noise):
            raise EnvConfigError(f"placement_noise: expected finite (position m >= 0, yaw rad >= 0), "
                                 f"got {placement_noise!r}")
        unknown = sorted(set(robosuite_kwargs) - _robosuite_arguments())
        if unknown:
            raise EnvConfigError(f"{unknown[0]}: unknown argument of {type(self).__name__}")
        if use_camera_obs:
            raise EnvConfigError("use_camera_obs: camera observations are not supported; render with env.render_frame()")
        template_src = template if template is not None else self.DEFAULT_TEMPLATE
        if template_src is None:
            self.template = None
            self.action_name = action
        else:
            self.template = load(template_src)
            if self.template.env != type(self).__name__ and not self._accepts_template(self.template):
                raise EnvConfigError(
                    f"template: '{self.template.name}' is written for env '{self.template.env}', not '{type(self).__name__}'")
            self.action_name = self.template.action(action if action is not None else self.template.action_names[0]).name
        if isinstance(reward_config, RewardConfig):
            self.reward_config = reward_config
        else:
            try:
                self.reward_config = RewardConfig.from_dict(reward_config)
            except ValueError as e:
                raise EnvConfigError(f"reward_config: {e}") from None
        self.orientation_repr = orientation_repr
        self.observation = observation
        self.placement_noise = (float(placement_noise[0]), float(placement_noise[1]))
        self.position_tolerance = position_tolerance
        self.settle_tolerance = settle_tolerance
        self.terminate_on_success = terminate_on_success
        self.fast_control = fast_control
        self.nullspace_posture = nullspace_posture
        self._fast = None
        self._posture_solver = None
        self._posture_for: int | None = None
        self.sequencer: WaypointSequencer | None = None
        self.targets: tuple = ()
        self.terminated = False
        self._success = False
        self._events_seen = 0
        if controller_configs is None:
            robot_name = robots if isinstance(robots, str) else robots[0]
            controller_configs = load_composite_controller_config(controller=None, robot=robot_name)
        super().__init__(
            robots=robots,
            controller_configs=controller_configs,
            horizon=horizon if horizon is not None else self.DEFAULT_HORIZON,
            hard_reset=hard_reset,
            has_renderer=has_renderer,
            has_offscreen_renderer=has_offscreen_renderer,
            use_camera_obs=False,
            initialization_noise=initialization_noise,
            **robosuite_kwargs,
        )

    # -- hooks for subclasses -------------------------------------------------------------------
    def _accepts_template(self, template: AffordanceTemplate) -> bool:
        """Whether a template written for another env can run here (default: no)."""
        return False

    def _load_objects(self) -> list:
        """The task's MuJoCo objects, placed on the table (none by default)."""
        return []

    def _place_objects(self) -> None:
        """Sample the task objects' poses from ``self.rng`` (called at every reset)."""

    def _task_targets(self) -> tuple:
        """Base-frame waypoint targets for this episode (default: the template action at the anchor)."""
        base_T_root = geo.compose(self.base_T_world, self.anchor_pose(), self._sample_placement_error())
        return self.template.action(self.action_name).waypoints(base_T_root)

    def _check_success(self) -> bool:
        raise NotImplementedError

    def task_state(self) -> dict[str, float]:
        """Task-object state for ``info`` and evaluation (never part of the observation)."""
        return {}

    # -- robosuite model ------------------------------------------------------------------------
    def _load_model(self) -> None:
        super()._load_model()
        from robosuite.models.arenas import TableArena
        from robosuite.models.tasks import ManipulationTask

        robot_model = self.robots[0].robot_model
        robot_model.set_base_xpos(robot_model.base_xpos_offset["table"](self.TABLE_FULL_SIZE[0]))
        arena = TableArena(table_full_size=self.TABLE_FULL_SIZE, table_offset=self.TABLE_OFFSET)
        arena.set_origin([0, 0, 0])
        objects = self._load_objects()
        self.model = ManipulationTask(mujoco_arena=arena, mujoco_robots=[r.robot_model for r in self.robots],
                                      mujoco_objects=objects)

    def _setup_robot_references(self) -> None:
        """Indices of the controlled site and joints, and the base pose (robot controllers must exist)."""
        robot = self.robots[0]
        arm = robot.arms[0]
        self._eef_site_id = self.sim.model.site_name2id(robot.part_controllers[arm].ref_name)
        self._arm_qpos_idx = np.array(robot._ref_joint_pos_indexes)
        self._arm_qvel_idx = np.array(robot._ref_joint_vel_indexes)
        self._grip_qpos_idx = np.array(robot._ref_gripper_joint_pos_indexes.get(arm, []), dtype=int)
        self._pad_geoms = None
        gripper = robot.gripper.get(arm) if isinstance(robot.gripper, dict) else robot.gripper
        joint_types = [self.sim.model.jnt_type[self.sim.model.joint_name2id(j)] for j in getattr(gripper, "joints", [])]
        if gripper is not None and joint_types != [2, 2]:  # not two slide fingers: measure the pad gap instead
            pads = gripper.important_geoms
            ids = [self.sim.model.geom_name2id(pads[side][0]) for side in ("left_fingerpad", "right_fingerpad")]
            half_thickness = sum(float(np.min(self.sim.model.geom_size[i])) for i in ids)
            self._pad_geoms = (ids[0], ids[1], half_thickness)
        base_id = self.sim.model.body_name2id(robot.robot_model.root_body)
        self.world_T_base = geo.make_pose(self.sim.data.xpos[base_id],
                                          rotation=self.sim.data.xmat[base_id].reshape(3, 3))
        self.base_T_world = geo.invert(self.world_T_base)

    def _setup_observables(self) -> OrderedDict:
        """No robosuite observables: observations are computed once per control step instead."""
        return OrderedDict()

    def _update_observables(self, force: bool = False) -> None:
        """Skipped every physics substep; :meth:`_get_observations` computes the observation."""

    def _check_robot_configuration(self, robots: Any) -> None:
        super()._check_robot_configuration(robots)
        if not isinstance(robots, str) and len(robots) != 1:
            raise EnvConfigError(f"robots: one single-arm robot expected, got {robots!r}")

    # -- reset ---------------------------------------------------------------------------------
    def reset(self, seed: int | None = None) -> OrderedDict:
        """Reset; a ``seed`` reseeds ``self.rng`` in place (robot noise and object placement use it)."""
        if seed is not None:
            self.rng.bit_generator.state = np.random.default_rng(seed).bit_generator.state
        return super().reset()

    def _reset_internal(self) -> None:
        super()._reset_internal()
        if not self.deterministic_reset:
            self._place_objects()
        self.sim.forward()
        self._setup_robot_references()
        self._flat_names = tuple(name for name, _ in self.observation_spec_flat.components)  # once, not per step
        self.targets = tuple(self._task_targets())
        self.sequencer = WaypointSequencer(self.targets, position_tolerance=self.position_tolerance,
                                           settle_tolerance=self.settle_tolerance)
        self.terminated = False
        self._success = False
        self._events_seen = 0
        if self.fast_control:
            self._init_fast_control()
        self._posture_for = None
        self._update_posture()

    def _init_fast_control(self) -> None:
        from ..controllers import FastArmControl, supports_fast_control

        if not supports_fast_control(self.robots[0]):
            raise EnvConfigError("fast_control: this robot/controller is not supported by the fast path; "
                                 "pass fast_control=False")
        if self._fast is None:
            self._fast = FastArmControl(self)
        self._fast.reset()

    def _pre_action(self, action: np.ndarray, policy_step: bool = False) -> None:
        if self._fast is None or not self.fast_control:
            return super()._pre_action(action, policy_step)
        if len(action) != self.action_dim:
            raise EnvConfigError(f"action: expected {self.action_dim} values, got {len(action)}")
        self._fast.control(action, policy_step)

    def _update_posture(self) -> None:
        """With ``nullspace_posture='waypoint'``, once per waypoint: OSC's null-space target becomes the
        inverse-kinematics solution of the current waypoint's pose nearest the arm's configuration
        (kept as it is when none is found)."""
        if self.nullspace_posture != "waypoint" or self.sequencer.done or self.sequencer.index == self._posture_for:
            return
        self._posture_for = self.sequencer.index
        robot = self.robots[0]
        controller = robot.part_controllers[robot.arms[0]]
        if not isinstance(controller, OperationalSpaceController):
            return  # only OSC has a null-space target
        if self._posture_solver is None or self._posture_solver.model is not self.sim.model._model:
            self._posture_solver = PostureSolver(self.sim.model._model, self._eef_site_id,
                                                 np.array(robot._ref_joint_indexes), self._arm_qpos_idx,
                                                 self._arm_qvel_idx)
        wp = self.sequencer.current
        R_bw, p_bw = self.base_T_world[:3, :3], self.base_T_world[:3, 3]  # base <- world
        q = self.sim.data.qpos[self._arm_qpos_idx].copy()
        posture = self._posture_solver.nearest(self.sim.data.qpos, q, R_bw.T @ (wp.position - p_bw), R_bw.T @ wp.rotation)
        if posture is None:
            return
        controller.initial_joint = posture.copy()  # robosuite's OSC null-space target
        if self._fast is not None:
            self._fast.set_nullspace_target(posture)

    # -- state --------------------------------------------------------------------------------
    def anchor_pose(self) -> np.ndarray:
        """World pose of the template's anchor body."""
        bid = self.sim.model.body_name2id(self.template.anchor)
        return geo.make_pose(self.sim.data.xpos[bid], rotation=self.sim.data.xmat[bid].reshape(3, 3))

    def _sample_placement_error(self) -> np.ndarray:
        """Operator placement error applied to the template root (identity when the noise is zero)."""
        pos_sigma, yaw_sigma = self.placement_noise
        if pos_sigma == 0 and yaw_sigma == 0:
            return np.eye(4)
        dxy = self.rng.normal(0.0, pos_sigma, size=2)
        yaw = self.rng.normal(0.0, yaw_sigma)
        return geo.make_pose([dxy[0], dxy[1], 0.0], geo.rpy_to_quat([0.0, 0.0, yaw]))

    def eef_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """End-effector (controlled site) position and rotation matrix in the robot base frame."""
        R_wb, p_wb = self.base_T_world[:3, :3], self.base_T_world[:3, 3]
        pos = R_wb @ self.sim.data.site_xpos[self._eef_site_id] + p_wb
        rot = R_wb @ self.sim.data.site_xmat[self._eef_site_id].reshape(3, 3)
        return pos, rot

    def finger_qpos(self) -> np.ndarray:
        """Positions (m) of the two fingers from the gripper's centre line, left positive, right negative.

        The two finger joints for two-slide-joint grippers (Panda, Rethink); for linkage grippers
        (Robotiq) half the gap between the finger pads' surfaces, on either side.
        """
        if self._pad_geoms is not None:
            left, right, half_thickness = self._pad_geoms
            gap = float(np.linalg.norm(self.sim.data.geom_xpos[left] - self.sim.data.geom_xpos[right])) - half_thickness
            return np.array([0.5 * gap, -0.5 * gap])
        return self.sim.data.qpos[self._grip_qpos_idx] if len(self._grip_qpos_idx) else np.zeros(2)

    def gripper_opening(self) -> float:
        """Distance between the fingers (m), from both fingers."""
        return float(np.sum(np.abs(self.finger_qpos())))

    def _joint_state(self) -> np.ndarray:
        """Arm and finger joint positions, the sequencer's settle signal."""
        return np.concatenate([self.sim.data.qpos[self._arm_qpos_idx], self.sim.data.qpos[self._grip_qpos_idx]])

    def waypoint_errors(self) -> dict[str, float]:
        """Position (m), orientation (rad) and gripper (m, both fingers) errors to the current target."""
        pos, rot = self.eef_pose()
        wp = self.sequencer.current
        return {
            "position_error": float(np.linalg.norm(wp.position - pos)),
            "orientation_error": float(geo.angle_between(rot, wp.rotation)),
            "gripper_error": float(gripper_error(self.finger_qpos(), wp.gripper)),
        }

    # -- observation ----------------------------------------------------------------------------
    @property
    def observation_spec_flat(self) -> ObservationSpec:
        """Layout of ``obs["at-state"]``; a policy trained on one layout needs the same layout."""
        n_arm = len(self._arm_qpos_idx)
        if self.observation == "relative":
            return ObservationSpec((
                ("joint_pos", n_arm), ("joint_vel", n_arm), ("gripper_qpos", 2), ("target_gripper", 1),
                ("pos_error", 3), ("rot_error", 3), ("gripper_error", 1), ("progress", 1),
            ))
        rot = 6 if self.orientation_repr == "rot6d" else 4
        return ObservationSpec((
            ("joint_pos", n_arm), ("joint_vel", n_arm), ("eef_pos", 3), ("eef_rot6d", 6), ("gripper_qpos", 2),
            ("target_pos", 3), (f"target_{self.orientation_repr}", rot), ("target_gripper", 1),
            ("pos_error", 3), ("rot_error", 3), ("gripper_error", 1), ("progress", 1),
        ))

    def _rot_obs(self, R: np.ndarray) -> np.ndarray:
        return geo.rot6d(R) if self.orientation_repr == "rot6d" else geo.mat_to_quat(R)

    def _get_observations(self, force_update: bool = False) -> OrderedDict:
        pos, rot = self.eef_pose()
        wp = self.sequencer.current
        R_goal = wp.rotation
        fingers = self.finger_qpos()
        obs = OrderedDict()
        obs["joint_pos"] = self.sim.data.qpos[self._arm_qpos_idx].copy()
        obs["joint_vel"] = self.sim.data.qvel[self._arm_qvel_idx].copy()
        obs["eef_pos"] = pos
        obs["eef_rot6d"] = geo.rot6d(rot)
        obs["gripper_qpos"] = fingers * GRIPPER_SCALE
        obs["target_pos"] = wp.position.copy()
        obs[f"target_{self.orientation_repr}"] = self._rot_obs(R_goal)
        obs["target_gripper"] = np.array([1.0 if wp.gripper_closed else -1.0])
        obs["pos_error"] = (wp.position - pos) * POS_ERROR_SCALE
        obs["rot_error"] = geo.rotation_error_base(rot, R_goal)
        obs["gripper_error"] = np.array([(wp.gripper - np.sum(np.abs(fingers))) * GRIPPER_SCALE])
        obs["progress"] = np.array([self.sequencer.progress])
        obs["at-state"] = np.concatenate([obs[name] for name in self._flat_names])
        return obs

    # -- reward, success, info ------------------------------------------------------------------
    def reward(self, action: np.ndarray | None = None) -> float:
        """Tanh waypoint reward against the current target (see :mod:`at_suite.rewards`)."""
        err = self.waypoint_errors()
        self._last_errors = err
        self._last_terms = waypoint_reward(err["position_error"], err["gripper_error"], err["orientation_error"],
                                           self.reward_config, reached=self.sequencer.reached)
        return self._last_terms.total

    def _post_action(self, action: np.ndarray) -> tuple[float, bool, dict]:
        reward, horizon_done, _ = super()._post_action(action)
        pos, rot = self.eef_pose()
        index_before = self.sequencer.index
        self.sequencer.update(pos, geo.mat_to_quat(rot), self.finger_qpos(), self._joint_state())
        self._update_posture()
        # success latches: once the task is done in an episode it stays done
        self._success = self._success or bool(self._check_success())
        self.terminated = self._success and self.terminate_on_success
        self.done = bool(horizon_done or self.terminated)
        new_events = self.sequencer.events[self._events_seen:]
        self._events_seen = len(self.sequencer.events)
        info = {
            "waypoint_index": index_before,
            "waypoints_reached": self.sequencer.reached,
            "n_waypoints": len(self.sequencer),
            **self._last_errors,
            "reward_position": self._last_terms.position,
            "reward_gripper": self._last_terms.gripper,
            "reward_orientation": self._last_terms.orientation,
            "reward_reached": self._last_terms.reached,
            "sequencer_done": self.sequencer.done,
            "events": [(e.kind, e.from_index, e.to_index) for e in new_events],
            "is_success": self._success,
            "terminated": self.terminated,
            "truncated": bool(horizon_done and not self.terminated),
            **self.task_state(),
        }
        return reward, self.done, info

    # -- rendering ------------------------------------------------------------------------------
    def render_frame(self, width: int = 256, height: int = 256, camera: str = "frontview") -> np.ndarray:
        """RGB frame (H, W, 3, uint8) rendered offscreen; needs ``has_offscreen_renderer=True``."""
        if not self.has_offscreen_renderer:
            raise EnvConfigError("has_offscreen_renderer: pass has_offscreen_renderer=True to render frames")
        img = self.sim.render(width=width, height=height, camera_name=camera)
        return np.ascontiguousarray(img[::-1])


unregister(WaypointEnv)
