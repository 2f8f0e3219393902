"""SequentialReach: find three targets by touch and visit them in a loop, around two obstacles.

The port of an arm exercise (a Webots arm touching coloured cubes in sequence, trained with PPO and a
two-stage curriculum). The task's pure logic (the touch/loop reward, the placement, the metrics) is
:mod:`at_suite.tasks.sequential_reach`; this module is its robosuite scene, the joint-position action,
the contact-based touch detection and the observation.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from collections.abc import Mapping, Sequence
from typing import Any

import mujoco
import numpy as np
from robosuite.models.objects import BoxObject

from ... import geometry as geo
from ...tasks.sequential_reach import (DEFAULT_POSITIONS, LOOP, OBSTACLES, SEQUENTIAL_REACH_METRIC_FORMATS,
                                       PlacementConfig, SequentialReachConfigError, SequentialReachLayout,
                                       SequentialReachRewardConfig, TouchGate, TouchLoop, box_distance,
                                       episode_metrics,
                                       fixed_layout, joint_targets, proximity_reward, sample_layout,
                                       sensor_readings, summarise_metrics)
from ...templates.success import TaskStateKey
from ..arguments import EnvConfigError, check_flag, check_positive, check_positive_int
from ..core import ActionError
from ..observation import OBS_KEY, ObservationSpec
from .arm import ArmEnv
from .robot_arguments import check_robot

__all__ = ["SequentialReach", "COLOURS", "HAND_BOUNDS", "WORKSPACE_JOINT_RANGES"]

_PLACEMENT = PlacementConfig()

COLOURS: Mapping[str, tuple[float, float, float, float]] = {
    "green": (0.1, 0.75, 0.2, 1.0), "red": (0.85, 0.1, 0.1, 1.0), "blue": (0.1, 0.25, 0.9, 1.0),
    "obstacle_0": (0.95, 0.85, 0.1, 1.0), "obstacle_1": (0.95, 0.85, 0.1, 1.0),
}
"""RGBA of each object: the three targets by their colour, both obstacles yellow."""

HAND_BOUNDS = (-2.0, 2.0)
"""Bounds (m, base frame) of each hand coordinate, as the gymnasium adapter declares them."""

WORKSPACE_JOINT_RANGES: Mapping[str, tuple[tuple[float, float], ...]] = {
    "Panda": ((-1.0, 1.0), (-0.2, 1.2), (-0.6, 0.6), (-2.8, -1.2), (-0.6, 0.6), (1.4, 3.4), (-0.2, 1.6)),
}
"""Default joint-target ranges (rad) per robot: a box of its joint space, inside the joint limits and around
its start pose, whose hand poses lie in front of the arm over the table. For the Panda about one uniformly
random action in 8 puts the hand within 17 cm of the table top over the target region, against one in 100
over the whole joint limits. A robot not listed uses its joint limits."""


class SequentialReach(ArmEnv):
    """Find three coloured targets by touching them, then visit them in a loop without touching obstacles.

    **Description.** Three target cubes (green, red, blue; 5 cm, static) and two yellow obstacle columns
    (5 x 5 x 15 cm, static) stand on the table in front of the arm. Every reset places them by rejection
    sampling (:func:`~at_suite.tasks.sequential_reach.sample_layout`, from the env's ``rng``): the targets
    in ``target_region``, at least ``min_target_separation`` apart, then the obstacles in
    ``obstacle_region``, no two objects closer than ``min_gap`` (bounding circles), each turned by a
    random yaw (``random_yaw``); or, with ``positions``, at fixed positions. The policy is never told
    where they are: a *touch* is the first control step of a MuJoCo contact between a geom of the robot's
    hand (the gripper's bodies: palm and fingers) and an object's geom, not a distance test, once the hand
    has been ``touch_rearm_distance`` (default 0.3 m, the reward's re-touch radius) from where it last
    touched that object (:class:`~at_suite.tasks.sequential_reach.TouchGate`: a contact that breaks and
    begins again while the hand lingers at an object is the same touch, and only a return from beyond the
    re-touch radius is a re-touch, as when the original's arm went back to its start pose after every
    touch; 0 counts every contact start). The task is
    the loop green → red → blue → green ...; stage 1 of the curriculum has no obstacles
    (``obstacles=False``).

    **Action.** The arm's joint position targets, one value per arm joint in [0, 1] (or in
    ``action_range``, mapped affinely onto [0, 1]: ``(-1, 1)`` puts a zero action at the middle of each
    joint's range, where a learner's initial policy acts), scaled to each
    joint's range (``joint_ranges``; default, for the Panda, a box of its joint space that keeps the hand
    in front of the arm over the table, :data:`WORKSPACE_JOINT_RANGES`; for another robot its joint limits):
    ``target = low + a * (high - low)`` (:func:`~at_suite.tasks.sequential_reach.joint_targets`). They go
    to robosuite's ``JOINT_POSITION`` controller with absolute input (gain ``kp``, critically damped,
    with gravity compensation); the gripper is held closed. A value outside the action range, a non-finite value or
    a wrong size raises :class:`~at_suite.envs.core.ActionError`.

    **Observation.** ``obs["at-state"]``: ``joint_pos`` (the arm's joint positions, rad) and
    ``hand_pos`` (the end-effector site, m, robot base frame). With ``distance_sensors=True`` also the
    original's distance-sensor readings: ``target_readings`` (3, green, red, blue) and
    ``obstacle_readings`` (2), the distance from the hand to each object's box over ``sensor_range``,
    clipped to [0, 1] (1 reads nothing in range, and is every obstacle's reading without obstacles).
    They are **privileged**: they tell the policy where the objects are, which the task means it to
    find out by touch; off by default.

    **Reward.** Each touch is scored by :class:`~at_suite.tasks.sequential_reach.TouchLoop` with the
    constants of :class:`~at_suite.tasks.sequential_reach.SequentialReachRewardConfig` (``reward_config``
    overrides them by name): +15 for the next target of the loop or a target far (>= 0.2 m) from every
    remembered touch (a new one), -3 for another target; -70 for a touch within 0.3 m of the last touch
    position (a re-touch), -40 within 0.3 m of the one before; +100 farther than 0.4 m from both; +30 for
    a stride from the last touch between 0.3 and 0.5 m, -7 below 0.3 or above 0.7 m; -5 per obstacle
    touch. Every step adds the distance-reading shaping
    (:func:`~at_suite.tasks.sequential_reach.proximity_reward`: +0.01 for each of 0.3 and 0.2 some target
    reading is below, -0.01 for each an obstacle reading is below), computed whether or not the readings
    are observed. ``docs/sequential-reach.md`` lists the constants.

    **Success.** A clean cycle: the targets touched green, red, blue, green in a row with no obstacle
    contact between the two green touches. It latches for the episode.

    **Termination / truncation.** Terminates on success only with ``terminate_on_success=True``, and on
    an obstacle touch with ``terminate_on_obstacle=True`` (both default False: the loop goes on);
    truncates after ``max_episode_steps`` control steps (default 250 at ``control_freq`` 20 Hz: 12.5 s;
    robosuite's ``horizon``, accepted in its place). ``info`` of every step: ``is_success``,
    ``touched`` (the objects whose touch began this step, targets in loop order then obstacles),
    ``touch_sequence`` (every target touch of the episode, in order), ``touch_reward`` (this step's
    touch terms), ``obstacle_contact`` (an obstacle touch began this step), and the task state:
    ``cycles``, ``clean_cycles``, ``obstacle_contacts``, ``targets_found``, ``remembered_targets``.
    Evaluation metrics: :meth:`episode_metrics`, :meth:`summarise_metrics` (cycles per episode, the
    obstacle-contact rate, targets found), printed as :attr:`metric_formats` says.

    **Arguments.** ``obstacles`` (place the two obstacles, default True); ``positions``: None (random
    placement, the default), ``"default"`` (:data:`~at_suite.tasks.sequential_reach.DEFAULT_POSITIONS`)
    or a mapping of every placed object to its ``(x, y)`` (base frame, m); the placement's
    ``target_region``, ``obstacle_region``, ``min_target_separation``, ``min_gap``, ``random_yaw`` and
    ``max_tries`` (:class:`~at_suite.tasks.sequential_reach.PlacementConfig`); ``joint_ranges``: one
    ``(low, high)`` per arm joint (rad), inside the joint limits, ``"limits"`` (the joint limits) or None
    (the default: the robot's :data:`WORKSPACE_JOINT_RANGES`, else its joint limits); ``action_range``:
    the ``(low, high)`` interval of each action value (default ``(0, 1)``); ``touch_rearm_distance`` (m,
    >= 0, default 0.3); ``kp``: the joint
    controller's gain (default 150); ``fast_joint_control`` (default True): robosuite's controller sets the
    goal and the gripper's command at each control step's first physics substep and the env computes the
    same torques at the others, with less overhead (False: robosuite's controller at every substep); ``distance_sensors`` and ``sensor_range`` (m, default 0.5);
    ``reward_config``; ``terminate_on_success``, ``terminate_on_obstacle``, ``max_episode_steps``; the rest
    as :class:`~at_suite.envs.manipulation.arm.ArmEnv` and robosuite (``controller_configs`` and
    ``fast_control`` are this env's own and not taken).
    """

    DEFAULT_TEMPLATE = None
    """No affordance template: the task has no waypoints."""
    POLICY_ARGUMENTS = {"distance_sensors": False, "joint_ranges": None, "action_range": [0.0, 1.0],
                        "positions": None}
    """Recorded in a trained model's meta and given back to the env that runs it: the privileged readings
    change the observation layout, the joint ranges and the action range what an action means, and the
    fixed positions the scene the policy learned (the objects are never observed)."""
    template = None
    DEFAULT_HORIZON = 250
    TASK_STATE_KEYS = {
        "cycles": TaskStateKey("count", "green -> red -> blue -> green cycles completed this episode", 0.0),
        "clean_cycles": TaskStateKey("count", "cycles completed without an obstacle contact", 0.0),
        "obstacle_contacts": TaskStateKey("count", "obstacle touches this episode", 0.0),
        "targets_found": TaskStateKey("count", "distinct targets touched this episode", 0.0, 3.0),
        "remembered_targets": TaskStateKey("count", "touches remembered as targets (far from every earlier one)", 0.0),
    }

    def __init__(
        self,
        robots: str | list[str] = "Panda",
        *,
        obstacles: bool = True,
        positions: str | Mapping[str, Sequence[float]] | None = None,
        target_region: Any = _PLACEMENT.target_region,
        obstacle_region: Any = _PLACEMENT.obstacle_region,
        min_target_separation: float = _PLACEMENT.min_target_separation,
        min_gap: float = _PLACEMENT.min_gap,
        random_yaw: bool = _PLACEMENT.random_yaw,
        max_tries: int = _PLACEMENT.max_tries,
        joint_ranges: str | Sequence[Sequence[float]] | None = None,
        action_range: Sequence[float] = (0.0, 1.0),
        touch_rearm_distance: float = 0.3,
        kp: float = 150.0,
        fast_joint_control: bool = True,
        distance_sensors: bool = False,
        sensor_range: float = 0.5,
        reward_config: Mapping[str, Any] | SequentialReachRewardConfig | None = None,
        terminate_on_success: bool = False,
        terminate_on_obstacle: bool = False,
        max_episode_steps: int | None = None,
        **kwargs: Any,
    ) -> None:
        for name in ("controller_configs", "fast_control"):
            if name in kwargs:
                raise EnvConfigError(f"{name}: SequentialReach drives the arm with its own joint-position "
                                     f"controller; it takes no {name}")
        self.obstacles = check_flag("obstacles", obstacles)
        try:
            self.placement = PlacementConfig(
                target_region=target_region, obstacle_region=obstacle_region,
                n_obstacles=len(OBSTACLES) if self.obstacles else 0, min_target_separation=min_target_separation,
                min_gap=min_gap, random_yaw=random_yaw, max_tries=max_tries)
            self.reward_config = SequentialReachRewardConfig.from_mapping(reward_config)
            if positions is None:
                self.fixed: SequentialReachLayout | None = None
            elif isinstance(positions, str) and positions == "default":
                self.fixed = fixed_layout({n: DEFAULT_POSITIONS[n] for n in self.placement.names}, self.placement)
            elif isinstance(positions, Mapping):
                self.fixed = fixed_layout(positions, self.placement)
            else:
                raise EnvConfigError(f"positions: expected None, 'default' or a mapping of object names to (x, y), "
                                     f"got {positions!r}")
        except SequentialReachConfigError as e:
            raise EnvConfigError(str(e)) from None
        if joint_ranges is None:
            joint_ranges = WORKSPACE_JOINT_RANGES.get(check_robot(robots))
        self.joint_ranges = self._check_joint_ranges(joint_ranges)
        self.action_range = self._check_action_range(action_range)
        self.kp = check_positive("kp", kp)
        self.fast_joint_control = check_flag("fast_joint_control", fast_joint_control)
        self.distance_sensors = check_flag("distance_sensors", distance_sensors)
        self.sensor_range = check_positive("sensor_range", sensor_range, "m")
        self.terminate_on_obstacle = check_flag("terminate_on_obstacle", terminate_on_obstacle)
        if max_episode_steps is not None:
            if "horizon" in kwargs:
                raise EnvConfigError("max_episode_steps: give max_episode_steps or horizon, not both")
            kwargs["horizon"] = check_positive_int("max_episode_steps", max_episode_steps, "control steps")
        self.loop = TouchLoop(self.reward_config, LOOP, OBSTACLES)
        try:
            self.touch_gate = TouchGate(touch_rearm_distance)
            self.touch_rearm_distance = self.touch_gate.rearm_distance
        except SequentialReachConfigError as e:
            raise EnvConfigError(str(e)) from None
        self.layout: SequentialReachLayout | None = None
        self._in_contact: frozenset[str] = frozenset()
        self._step_info: dict[str, Any] = {}
        self._robot_action: np.ndarray | None = None
        self._last_reward = 0.0
        self._obs_spec: ObservationSpec | None = None
        controller = {"type": "JOINT_POSITION", "input_type": "absolute", "kp": self.kp, "damping_ratio": 1.0,
                      "impedance_mode": "fixed", "input_max": 1, "input_min": -1, "output_max": 0.05,
                      "output_min": -0.05, "kp_limits": [0, 300], "damping_ratio_limits": [0, 10],
                      "qpos_limits": None, "interpolation": None, "ramp_ratio": 0.2}
        super().__init__(robots, fast_control=False, controller_configs=controller,
                         terminate_on_success=terminate_on_success, **kwargs)

    @staticmethod
    def _check_action_range(action_range: Any) -> tuple[float, float]:
        """``(low, high)``: two finite numbers, low < high."""
        try:
            low, high = (float(v) for v in action_range)
        except (TypeError, ValueError):
            raise EnvConfigError(f"action_range: expected (low, high), got {action_range!r}") from None
        if not (math.isfinite(low) and math.isfinite(high) and low < high):
            raise EnvConfigError(f"action_range: expected finite low < high, got {action_range!r}")
        return low, high

    @staticmethod
    def _check_joint_ranges(joint_ranges: Any) -> np.ndarray | None:
        """The ranges as a read-only (n, 2) array; None for the joint limits."""
        if joint_ranges is None or (isinstance(joint_ranges, str) and joint_ranges == "limits"):
            return None
        try:
            r = np.array(joint_ranges, dtype=float)
        except (TypeError, ValueError):
            r = None
        if r is None or r.ndim != 2 or r.shape[1] != 2 or not np.all(np.isfinite(r)) or np.any(r[:, 0] >= r[:, 1]):
            raise EnvConfigError(f"joint_ranges: expected one finite (low, high) per arm joint with low < high (rad), "
                                 f"'limits' or None, got {joint_ranges!r}")
        r.setflags(write=False)
        return r

    # -- evaluation hooks (pure) ----------------------------------------------------------------
    episode_metrics = staticmethod(episode_metrics)
    summarise_metrics = staticmethod(summarise_metrics)
    metric_formats = SEQUENTIAL_REACH_METRIC_FORMATS

    # -- scene ----------------------------------------------------------------------------------
    def _load_objects(self) -> list:
        t, o = self.placement.target_half_size, self.placement.obstacle_half_size
        self.objects = {name: BoxObject(name, size=[t, t, t] if name in LOOP else list(o), rgba=list(COLOURS[name]),
                                        joints=None, friction=(1.0, 0.005, 0.0001))
                        for name in self.placement.names}
        return list(self.objects.values())

    def _setup_references(self) -> None:
        super()._setup_references()
        m = self.mj_model
        self._object_body_ids = {name: self.sim.model.body_name2id(obj.root_body) for name, obj in self.objects.items()}
        self._object_names = tuple(self.objects)
        geom_object = np.full(m.ngeom, -1, dtype=int)  # geom id -> index into _object_names, -1: none
        for i, name in enumerate(self._object_names):
            geom_object[m.geom_bodyid == self._object_body_ids[name]] = i
        self._geom_object = geom_object
        robot = self.robots[0]
        gripper = robot.gripper[robot.arms[0]] if isinstance(robot.gripper, dict) else robot.gripper
        hand_root = self.sim.model.body_name2id(gripper.root_body)
        in_hand = np.zeros(m.nbody, dtype=bool)
        for b in range(m.nbody):  # a body is in the hand when the gripper's root body is among its ancestors
            a = b
            while a > 0 and a != hand_root:
                a = int(m.body_parentid[a])
            in_hand[b] = a == hand_root
        self._hand_geoms = in_hand[m.geom_bodyid]
        self._half_sizes = np.array([obj.size for obj in self.objects.values()], dtype=float)

    def _arm_ranges(self) -> np.ndarray:
        """``(low, high)`` of each arm joint's target: ``joint_ranges`` checked against the joint limits, or the
        limits."""
        m = self.mj_model
        joints = [self.sim.model.joint_name2id(j) for j in self.robots[0].robot_joints]
        limits = m.jnt_range[joints].copy()
        if self.joint_ranges is None:
            return limits
        r = self.joint_ranges
        if r.shape != limits.shape or np.any(r[:, 0] < limits[:, 0] - 1e-9) or np.any(r[:, 1] > limits[:, 1] + 1e-9):
            raise EnvConfigError(f"joint_ranges: expected {len(limits)} (low, high) pairs inside the joint limits "
                                 f"{np.round(limits, 4).tolist()} rad, got {r.tolist()}")
        return r.copy()

    def _place_objects(self) -> None:
        """The episode's layout (fixed, or sampled from ``self.rng``) into the objects' body poses."""
        self.layout = self.fixed if self.fixed is not None else sample_layout(self.rng, self.placement)
        self.sim.forward()
        base = self.sim.model.body_name2id(self.robots[0].robot_model.root_body)
        world_T_base = geo.make_pose(self.sim.data.xpos[base], rotation=self.sim.data.xmat[base].reshape(3, 3))
        base_yaw = math.atan2(world_T_base[1, 0], world_T_base[0, 0])
        table_z = self.TABLE_OFFSET[2]
        centres = np.concatenate([self.layout.targets, self.layout.obstacles])
        yaws = np.concatenate([self.layout.target_yaws, self.layout.obstacle_yaws])
        m = self.mj_model
        for (name, obj), xy, yaw in zip(self.objects.items(), centres, yaws):
            world = world_T_base @ np.array([xy[0], xy[1], 0.0, 1.0])
            bid = self._object_body_ids[name]
            m.body_pos[bid] = [world[0], world[1], table_z + obj.size[2]]
            half = (base_yaw + yaw) / 2.0
            m.body_quat[bid] = [math.cos(half), 0.0, 0.0, math.sin(half)]

    def _reset_internal(self) -> None:
        super()._reset_internal()
        self._ranges = self._arm_ranges()
        robot = self.robots[0]
        arm = robot.arms[0]
        controller = robot.part_controllers[arm]
        self._gains = (np.array(controller.kp, dtype=float), np.array(controller.kd, dtype=float))
        self._arm_actuators = np.array(robot._ref_actuators_indexes_dict[arm], dtype=int)
        self._torque_limits = self.mj_model.actuator_ctrlrange[self._arm_actuators].copy()
        self._mass_in = np.zeros(self.mj_model.nv)
        self._mass_out = np.zeros(self.mj_model.nv)
        self._goal = self.sim.data.qpos[self.arm_qpos_indexes].copy()
        self.loop.reset()
        self.touch_gate.reset()
        self._in_contact = self.contacts()
        self._step_info = {"touched": (), "touch_sequence": (), "touch_reward": 0.0, "obstacle_contact": False}
        self._robot_action = None
        self._last_reward = 0.0
        mujoco.mj_forward(self.mj_model, self.mj_data)

    # -- touch ----------------------------------------------------------------------------------
    def contacts(self) -> frozenset[str]:
        """The objects a hand geom is in contact with now (MuJoCo's contact list of the current state)."""
        d = self.mj_data
        if not d.ncon:
            return frozenset()
        g = d.contact.geom[:d.ncon]
        obj = self._geom_object
        hand = self._hand_geoms
        touched = np.concatenate([obj[g[hand[g[:, 0]], 1]], obj[g[hand[g[:, 1]], 0]]])
        return frozenset(self._object_names[i] for i in set(touched.tolist()) if i >= 0)

    def hand_position(self) -> np.ndarray:
        """The hand's position (the end-effector site), robot base frame (m)."""
        return self.to_base(self.sim.data.site_xpos[self.eef_site_id])

    def object_distances(self) -> np.ndarray:
        """Distance (m) from the hand to each placed object's box, targets in loop order then obstacles."""
        hand = self.sim.data.site_xpos[self.eef_site_id]
        ids = [self._object_body_ids[n] for n in self._object_names]
        d = self.sim.data
        yaws = np.arctan2(d.xmat[ids, 3], d.xmat[ids, 0])
        return box_distance(hand, d.xpos[ids], yaws, self._half_sizes)

    def readings(self) -> tuple[np.ndarray, np.ndarray]:
        """The normalised distance-sensor readings: targets (3, loop order) and obstacles (2; 1 without them)."""
        r = sensor_readings(self.object_distances(), self.sensor_range)
        n = len(LOOP)
        obstacles = np.ones(len(OBSTACLES))
        obstacles[:len(r) - n] = r[n:]
        return r[:n], obstacles

    # -- observation ----------------------------------------------------------------------------
    @property
    def observation_spec_flat(self) -> ObservationSpec:
        """``joint_pos`` (arm joints), ``hand_pos`` (3); with ``distance_sensors`` also ``target_readings``
        (3) and ``obstacle_readings`` (2)."""
        if self._obs_spec is None:
            components = [("joint_pos", len(self.arm_qpos_indexes)), ("hand_pos", 3)]
            if self.distance_sensors:
                components += [("target_readings", len(LOOP)), ("obstacle_readings", len(OBSTACLES))]
            self._obs_spec = ObservationSpec(tuple(components), bounds_of={
                "hand_pos": HAND_BOUNDS, "target_readings": (0.0, 1.0), "obstacle_readings": (0.0, 1.0)})
        return self._obs_spec

    def _get_observations(self, force_update: bool = False) -> OrderedDict:
        obs = OrderedDict()
        obs["joint_pos"] = self.sim.data.qpos[self.arm_qpos_indexes].copy()
        obs["hand_pos"] = self.hand_position()
        if self.distance_sensors:
            obs["target_readings"], obs["obstacle_readings"] = self.readings()
        obs[OBS_KEY] = np.concatenate([obs[name] for name in self.observation_spec_flat.names])
        return obs

    # -- action ---------------------------------------------------------------------------------
    @property
    def action_spec(self) -> tuple[np.ndarray, np.ndarray]:
        """One value in ``action_range`` (default [0, 1]) per arm joint."""
        n = len(self.robots[0].robot_joints)
        low, high = self.action_range
        return np.full(n, low), np.full(n, high)

    def check_action(self, action: np.ndarray) -> None:
        """:class:`ActionError` unless ``action`` is one finite value in ``action_range`` per arm joint."""
        super().check_action(action)
        a = np.asarray(action, dtype=float)
        low, high = self.action_range
        if np.any(a < low) or np.any(a > high):
            raise ActionError(f"action: expected joint targets in [{low:g}, {high:g}], got {a.tolist()}; "
                              f"the step was not taken")

    def joint_targets(self, action: Any) -> np.ndarray:
        """The joint position targets (rad) of an action: mapped from ``action_range`` to [0, 1], then each
        joint's range scaled."""
        low, high = self.action_range
        unit = np.clip((np.asarray(action, dtype=float) - low) / (high - low), 0.0, 1.0)
        return joint_targets(unit, self._ranges[:, 0], self._ranges[:, 1])

    def _pre_action(self, action: np.ndarray, policy_step: bool = False) -> None:
        """The joint targets of ``action`` and a closed gripper, through robosuite's controllers: at every
        physics substep, or (``fast_joint_control``) at a policy step's first one only, the arm's torques of
        the others from :meth:`_joint_torques`, the same law with less overhead (the gripper's command, a
        constant position target, stays in ``ctrl``)."""
        if policy_step or self._robot_action is None:
            robot = self.robots[0]
            grip = np.ones(robot.gripper[robot.arms[0]].dof if isinstance(robot.gripper, dict) else robot.gripper.dof)
            self._goal = self.joint_targets(action)
            self._robot_action = np.concatenate([self._goal, grip])
            return super()._pre_action(self._robot_action, True)
        if not self.fast_joint_control:
            return super()._pre_action(self._robot_action, policy_step)
        self.mj_data.ctrl[self._arm_actuators] = self._joint_torques()

    def _joint_torques(self) -> np.ndarray:
        """robosuite's ``JOINT_POSITION`` torques for the current goal, clipped to the actuators' ranges:
        ``M (kp (goal - q) - kd dq) + bias`` over the arm's joints (``M`` the arm's block of the mass matrix,
        ``bias`` MuJoCo's gravity and Coriolis forces, both of the state after the substep's first half)."""
        d, c = self.mj_data, self._gains
        x = self._mass_in
        x[self.arm_qvel_indexes] = c[0] * (self._goal - d.qpos[self.arm_qpos_indexes]) - c[1] * d.qvel[self.arm_qvel_indexes]
        mujoco.mj_mulM(self.mj_model, d, self._mass_out, x)
        tau = self._mass_out[self.arm_qvel_indexes] + d.qfrc_bias[self.arm_qvel_indexes]
        return np.clip(tau, self._torque_limits[:, 0], self._torque_limits[:, 1])

    # -- reward and info ------------------------------------------------------------------------
    def _step_task(self, action: np.ndarray) -> tuple[float, dict[str, Any]]:
        now = self.contacts()
        hand = self.hand_position()
        begun = self.touch_gate.update(hand, [n for n in self._object_names if n in now and n not in self._in_contact])
        self._in_contact = now
        touch_reward = 0.0
        for name in begun:
            r, _ = self.loop.update(hand, name)
            touch_reward += r
        targets, obstacles = self.readings()
        reward = touch_reward + proximity_reward(targets, obstacles, self.reward_config)
        self._last_reward = float(reward)
        self._step_info = {"touched": tuple(begun), "touch_sequence": tuple(self.loop.sequence),
                           "touch_reward": float(touch_reward),
                           "obstacle_contact": any(n in OBSTACLES for n in begun)}
        return float(reward), dict(self._step_info)

    def reward(self, action: np.ndarray | None = None) -> float:
        """The last step's reward (a touch is an event of one step, so the reward is computed once, in the
        step; 0 after a reset)."""
        return self._last_reward

    def _check_success(self) -> bool:
        return self.loop.clean_cycles >= 1

    def _post_action(self, action: np.ndarray) -> tuple[float, bool, dict]:
        reward, done, info = super()._post_action(action)
        if info["obstacle_contact"] and self.terminate_on_obstacle and not self.terminated:
            self.terminated = self.done = True
            info["terminated"], info["truncated"] = True, False
        return reward, self.done, info

    def task_state(self) -> dict[str, Any]:
        loop = self.loop
        return {"cycles": loop.cycles, "clean_cycles": loop.clean_cycles, "obstacle_contacts": loop.obstacle_contacts,
                "targets_found": loop.targets_found, "remembered_targets": len(loop.remembered)}

    def reset_info(self) -> dict[str, Any]:
        return {**super().reset_info(), "touched": (), "touch_sequence": ()}
