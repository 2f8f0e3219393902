"""An arm at a table: the scene, the robot's references and frames, the fast control path and the
null-space posture, shared by every arm task (with a template or without).

No template, no sequencer: :class:`~at_suite.envs.manipulation.waypoint.WaypointEnv` adds those.
"""

from __future__ import annotations

from collections import OrderedDict
from typing import Any

import numpy as np
from robosuite.controllers.parts.arm.osc import OperationalSpaceController
from robosuite.environments.manipulation.manipulation_env import ManipulationEnv

from ... import geometry as geo
from ...controllers import FastArmControl, PostureSolver, supports_fast_control
from ..arguments import check_flag
from ..core import CoreMixin, EnvConfigError, unregister
from .robot_arguments import check_initialization_noise, check_robot, controller_config

__all__ = ["ArmEnv"]


def _read_only(a: np.ndarray) -> np.ndarray:
    a.flags.writeable = False
    return a


class ArmEnv(CoreMixin, ManipulationEnv):
    """Base: one single-arm robot standing at the edge of a table.

    Subclasses add their objects to the table scene (:meth:`_load_objects`), place them at reset
    (:meth:`_place_objects`), and provide what :class:`~at_suite.envs.core.CoreMixin` asks for.

    Frames: the arm's poses are given in its base frame (:meth:`eef_pose`); :meth:`to_base` and
    :meth:`to_world` convert. Raw MuJoCo access for tools and tests: :attr:`mj_model`, :attr:`mj_data`,
    :attr:`eef_site_id`, :attr:`arm_qpos_indexes`, :attr:`arm_qvel_indexes`.

    ``robots``: the name of a single-arm robot robosuite can build (or a list of one).
    ``controller_configs``: None (the robot's default), a controller's name or robosuite's controller
    configuration (:func:`~.robot_arguments.controller_config`). ``initialization_noise``: robosuite's.
    ``fast_control``: run OSC_POSE through :class:`~at_suite.controllers.FastArmControl`, robosuite's
    control law with less overhead per physics substep (same torques). Subclasses may set OSC's
    null-space target from a pose with :meth:`set_nullspace_posture`.
    """

    TABLE_FULL_SIZE: tuple[float, float, float] = (0.8, 0.8, 0.05)
    """Table size (m); the robot stands at its edge."""
    TABLE_OFFSET: tuple[float, float, float] = (0.0, 0.0, 0.8)
    """Table top centre in the world frame (m)."""

    def __init__(
        self,
        robots: str | list[str] = "Panda",
        *,
        fast_control: bool = True,
        controller_configs: dict | None = None,
        hard_reset: bool = False,
        has_renderer: bool = False,
        has_offscreen_renderer: bool = False,
        initialization_noise: str | dict | None = "default",
        **kwargs: Any,
    ) -> None:
        robot_name = check_robot(robots)
        self.fast_control = check_flag("fast_control", fast_control)
        self._fast: FastArmControl | None = None
        self._posture_solver: PostureSolver | None = None
        controller_configs = controller_config(controller_configs, robot_name,
                                               gripper=kwargs.get("gripper_types", "default") is not None)
        check_initialization_noise(initialization_noise)
        super().__init__(robots=robots, controller_configs=controller_configs, hard_reset=hard_reset,
                         has_renderer=has_renderer, has_offscreen_renderer=has_offscreen_renderer,
                         initialization_noise=initialization_noise, **kwargs)

    # -- hooks for subclasses -------------------------------------------------------------------
    def _load_objects(self) -> list:
        """The task's MuJoCo objects, placed on the table (none by default)."""
        return []

    def _place_objects(self) -> None:
        """Sample the task objects' poses from ``self.rng`` (called at every reset)."""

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
        self._arm_qpos_idx = _read_only(np.array(robot._ref_joint_pos_indexes))
        self._arm_qvel_idx = _read_only(np.array(robot._ref_joint_vel_indexes))
        self._grip_qpos_idx = _read_only(np.array(robot._ref_gripper_joint_pos_indexes.get(arm, []), dtype=int))
        self._joint_qpos_idx = _read_only(np.concatenate([self._arm_qpos_idx, self._grip_qpos_idx]))
        self._arm_action = tuple(int(i) for i in robot.composite_controller._action_split_indexes[arm])
        # views into this simulation's MjData (stable while it lives; set again at every reset)
        data = self.sim.data._data
        self._data_qpos, self._data_qvel = data.qpos, data.qvel
        self._eef_xpos = data.site_xpos[self._eef_site_id]
        self._eef_xmat = data.site_xmat[self._eef_site_id].reshape(3, 3)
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
        # the same, contiguous, for the compiled pose errors (pose_kernel.pose_errors)
        self._base_R = np.ascontiguousarray(self.base_T_world[:3, :3])
        self._base_p = self.base_T_world[:3, 3].copy()

    # -- reset and control ----------------------------------------------------------------------
    def _reset_internal(self) -> None:
        super()._reset_internal()
        if not self.deterministic_reset:
            self._place_objects()
        self.sim.forward()
        self._setup_robot_references()
        if self.fast_control:
            self._init_fast_control()

    def _init_fast_control(self) -> None:
        if not supports_fast_control(self.robots[0]):
            raise EnvConfigError("fast_control: this robot/controller is not supported by the fast path; "
                                 "pass fast_control=False")
        if self._fast is None:
            self._fast = FastArmControl(self)
        self._fast.reset()

    def _pre_action(self, action: np.ndarray, policy_step: bool = False) -> None:
        if self._fast is None or not self.fast_control:
            return super()._pre_action(action, policy_step)
        self._fast.control(action, policy_step)

    def step(self, action: np.ndarray) -> tuple[OrderedDict, float, bool, dict]:
        """One control step. With the fast path (and no viewer), robosuite's ``step`` as it is, its physics
        substeps run by :meth:`FastArmControl.step_physics <at_suite.controllers.FastArmControl.step_physics>`
        in one compiled loop; otherwise robosuite's own."""
        fast = self._fast
        if fast is None or not self.fast_control or self.has_renderer or self.viewer is not None \
                or self.viewer_get_obs or not self._plain_substeps():
            return super().step(action)
        self.check_action(action)
        if self.done:
            raise ValueError("executing action in terminated episode")
        self.timestep += 1
        fast.step_physics(action, int(self.control_timestep / self.model_timestep), self.lite_physics)
        self.cur_time += self.control_timestep
        reward, done, info = self._post_action(action)
        return self._get_observations(), reward, done, info

    @classmethod
    def _plain_substeps(cls) -> bool:
        """Whether a substep of robosuite's step loop is this class's fast control and nothing else (no
        subclass adds to ``_pre_action`` or updates observables per substep)."""
        return cls._pre_action is ArmEnv._pre_action and cls._update_observables is CoreMixin._update_observables

    @property
    def fast_arm_control(self) -> FastArmControl | None:
        """The fast control path in use (None with ``fast_control=False``)."""
        return self._fast

    # -- null-space posture ---------------------------------------------------------------------
    @property
    def posture_solver(self) -> PostureSolver:
        """The solver :meth:`set_nullspace_posture` uses (built once per MuJoCo model)."""
        if self._posture_solver is None or self._posture_solver.model is not self.mj_model:
            self._posture_solver = self.make_posture_solver()
        return self._posture_solver

    def make_posture_solver(self, restarts: int | None = None, tolerance: float | None = None) -> PostureSolver:
        """A new :class:`~at_suite.controllers.PostureSolver` for this arm's controlled site
        (``restarts``: random restarts, ``tolerance``: its convergence threshold, m and rad; the
        solver's defaults when None)."""
        options = {} if restarts is None else {"restarts": restarts}
        if tolerance is not None:
            options["tolerance"] = tolerance
        return PostureSolver(self.mj_model, self.eef_site_id, np.array(self.robots[0]._ref_joint_indexes),
                             self.arm_qpos_indexes, self.arm_qvel_indexes, **options)

    def set_nullspace_posture(self, pos: np.ndarray, rot: np.ndarray) -> np.ndarray | None:
        """Make OSC's null-space target the inverse-kinematics solution of the base-frame pose
        (``pos``, rotation matrix ``rot``) nearest the arm's configuration, and return it.

        None, with the target kept as it is, when no solution is found or the arm controller is not
        OSC (the only one with a null-space target).
        """
        robot = self.robots[0]
        controller = robot.part_controllers[robot.arms[0]]
        if not isinstance(controller, OperationalSpaceController):
            return None
        world_pos, world_rot = self.to_world(pos, rot)
        q = self.sim.data.qpos[self._arm_qpos_idx].copy()
        posture = self.posture_solver.nearest(self.sim.data.qpos, q, world_pos, world_rot)
        if posture is None:
            return None
        controller.initial_joint = posture.copy()  # robosuite's OSC null-space target
        if self._fast is not None:
            self._fast.set_nullspace_target(posture)
        return posture

    # -- frames and raw access ------------------------------------------------------------------
    @property
    def eef_site_id(self) -> int:
        """MuJoCo id of the controlled end-effector site."""
        return self._eef_site_id

    @property
    def arm_qpos_indexes(self) -> np.ndarray:
        """``qpos`` indexes of the arm joints (read-only)."""
        return self._arm_qpos_idx

    @property
    def arm_qvel_indexes(self) -> np.ndarray:
        """``qvel`` indexes of the arm joints (read-only)."""
        return self._arm_qvel_idx

    @property
    def arm_action_slice(self) -> tuple[int, int]:
        """``(start, stop)`` of the arm's part of the action (the gripper's is not in it)."""
        return self._arm_action

    @property
    def gripper_qpos_indexes(self) -> np.ndarray:
        """``qpos`` indexes of the gripper joints (read-only; empty without a gripper)."""
        return self._grip_qpos_idx

    def to_base(self, pos: np.ndarray, rot: np.ndarray | None = None):
        """A world-frame position (and rotation matrix) in the robot base frame."""
        R, p = self.base_T_world[:3, :3], self.base_T_world[:3, 3]
        base_pos = R @ pos + p
        return base_pos if rot is None else (base_pos, R @ rot)

    def to_world(self, pos: np.ndarray, rot: np.ndarray | None = None):
        """A base-frame position (and rotation matrix) in the world frame."""
        R, p = self.base_T_world[:3, :3], self.base_T_world[:3, 3]  # base <- world
        world_pos = R.T @ (pos - p)
        return world_pos if rot is None else (world_pos, R.T @ rot)

    def body_pose(self, body: str) -> np.ndarray:
        """World pose (4x4) of a MuJoCo body, by name."""
        bid = self.sim.model.body_name2id(body)
        return geo.make_pose(self.sim.data.xpos[bid], rotation=self.sim.data.xmat[bid].reshape(3, 3))

    def eef_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """End-effector (controlled site) position and rotation matrix in the robot base frame."""
        return self.to_base(self._eef_xpos, self._eef_xmat)

    def finger_qpos(self) -> np.ndarray:
        """Positions (m) of the two fingers from the gripper's centre line, left positive, right negative.

        The two finger joints for two-slide-joint grippers (Panda, Rethink); for linkage grippers
        (Robotiq) half the gap between the finger pads' surfaces, on either side.
        """
        if self._pad_geoms is not None:
            left, right, half_thickness = self._pad_geoms
            gap = float(np.linalg.norm(self.sim.data.geom_xpos[left] - self.sim.data.geom_xpos[right])) - half_thickness
            return np.array([0.5 * gap, -0.5 * gap])
        return self._data_qpos[self._grip_qpos_idx] if len(self._grip_qpos_idx) else np.zeros(2)

    def gripper_opening(self) -> float:
        """Distance between the fingers (m), from both fingers."""
        return float(np.sum(np.abs(self.finger_qpos())))

    def _joint_state(self) -> np.ndarray:
        """Arm and finger joint positions."""
        return self._data_qpos[self._joint_qpos_idx]


unregister(ArmEnv)
