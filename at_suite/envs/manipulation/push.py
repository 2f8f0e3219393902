"""Push: push a disc to a goal on the table with one (theta, l) push primitive per step.

The port of a real-robot task (a UR3e pushing a 5 cm disc to a target). The task's pure logic (geometry,
validity, reward, reset sampling, the optimal action) is :mod:`at_suite.tasks.push`; this module is its
robosuite scene and the primitive's execution: the waypoints of the template action ``push``
(``templates/push.json``), carried out inside one :meth:`Push.step` by a
:class:`~at_suite.sequencer.WaypointSequencer` and the :class:`~at_suite.agents.servo.ServoPolicy` law
through OSC.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from robosuite.models.objects import CylinderObject

from ... import geometry as geo
from ...sequencer import WaypointSequencer
from ...tasks.push import (ACTION_REPRS, PushConfigError, PushGeometry, PushPlan, in_rect, plan_push, push_reward,
                           reached, sample_disc, vector_to_action)
from ...tasks.push import PUSH_METRIC_FORMATS, push_episode_metrics, summarise_push_metrics
from ...templates import AffordanceTemplate, WaypointTarget
from ...templates.success import TaskStateKey
from ..arguments import EnvConfigError, check_choice, check_flag, check_non_negative, check_positive, check_positive_int
from ..core import ActionError
from ..observation import OBS_KEY, ObservationSpec, waypoint_observation, waypoint_observation_spec
from .arm import ArmEnv
from .template_action import check_anchor, load_template_action

__all__ = ["Push", "DISC_HALF_HEIGHT", "OBSERVATION_BOUNDS"]

DISC_HALF_HEIGHT = 0.02
"""Half the disc's height (m): the disc is 4 cm high."""

OBSERVATION_BOUNDS = (-2.0, 2.0)
"""Bounds (m, base frame) of each observed coordinate, as the gymnasium adapter declares them."""

_RUNTIME_FRAMES = ("push_start", "push_end", "home")


class Push(ArmEnv):
    """Push a disc to a goal on the table, one whole push primitive per step.

    **Description.** A disc (radius ``disc_radius``, default 5 cm; 4 cm high; free joint) lies on the
    table in front of the arm. Each step is one push along a direction theta over a length l: the arm,
    gripper closed as a pusher, goes above the start point behind the disc, down to push height, along
    theta to the end point, up, and to a home pose out of the way. Those five poses are the waypoints of
    the template action ``push`` (``templates/push.json``, anchored to the disc body): its root sits at
    the disc's centre with axes parallel to the robot base, and the env gives the poses of its runtime
    frames ``push_start``, ``push_end`` (from theta and l, :func:`~at_suite.tasks.push.push_points`) and
    ``home`` at every step (the approach and retreat height above push height, 5 cm, and the tool's
    orientation, vertical, are the template's waypoints). A :class:`~at_suite.sequencer.WaypointSequencer` and the
    :class:`~at_suite.agents.servo.ServoPolicy` law carry them out through OSC, one robosuite control
    step (``control_freq``) at a time, at most ``control_budget`` control steps per push.

    **Action.** ``(angle, length)`` in [0, 1]^2: theta = angle * 2 pi (base frame, from +x), l = length *
    ``max_push_distance``. With ``action_repr="vector"`` the action is the push vector ``(dx, dy) /
    max_push_distance`` in [-1, 1]^2 instead (its norm, clipped to 1, is the length;
    :func:`~at_suite.tasks.push.vector_to_action`): the same pushes, written so that the action changes
    continuously with the direction, which a policy network can follow (the angle jumps from 1 to 0 at
    +x). An action whose pusher start point lies outside ``workspace`` or whose disc
    end point lies outside ``object_space`` is not executed (the arm does not move); the episode goes on
    and ``info["invalid_action"]`` names the reason (None for an executed push). A value outside
    the action space, a non-finite value or a wrong size raises :class:`~at_suite.envs.core.ActionError`.

    **Observation.** ``obs["at-state"]`` = ``[disc_x, disc_y, goal_x, goal_y]`` (m, robot base frame),
    the disc's position with Gaussian noise of standard deviation ``obs_noise`` per axis (drawn from the
    env's ``rng`` once per reset and per step; none by default). The push is planned from the observed
    position, as the original planned from its camera estimate. The true position is in ``info``
    (``disc_x``, ``disc_y``).

    **Reward.** ``-distance / max_distance`` after the step (:func:`~at_suite.tasks.push.push_reward`):
    distance from the disc's true centre to the goal, over the diagonal of the object space; minus
    ``invalid_penalty`` (default 0, as in the original) for an action that was not executed.

    **Success.** The distance is below ``goal_margin`` (default 3 cm).

    **Termination / truncation.** Terminates on success (``terminate_on_success``, default True);
    truncates after ``max_episode_steps`` pushes (default 10; it is robosuite's ``horizon``, which here
    counts pushes, and ``horizon=`` is accepted in its place). ``info`` of every step: ``is_success``,
    ``invalid_action``, ``angle`` (rad), ``length`` (m), ``control_steps`` (control steps the push took; 0
    when not executed), ``push_completed`` (every waypoint reached), ``budget_exhausted`` (the push was
    cut off at ``control_budget``), ``waypoints_reached``, ``disc_outside_object_space`` (the disc's true
    centre has left the object space: reported, the env stays usable; the next push starting from there
    is usually invalid), ``disc_x``, ``disc_y``, ``goal_x``, ``goal_y``, ``distance``.

    **Arguments.** ``goal``: the goal (x, y) in the base frame, inside ``object_space`` (default: its
    centre, the original's fixed goal); ``random_goal``: draw the goal uniformly in the object space at
    every reset instead. ``workspace``, ``object_space`` (``((x_lo, x_hi), (y_lo, y_hi))``, m, base
    frame), ``disc_radius``, ``flange_radius`` (the pusher's radius), ``margin`` (clearance behind the
    disc at the start), ``push_height`` (z of the pushing tool point, base frame) and
    ``max_push_distance``: the task's :class:`~at_suite.tasks.push.PushGeometry` (its defaults: a Panda
    or UR5e reaches all of it with a vertical tool). ``home_position``: base-frame (x, y, z) of the home
    pose (default 0.25 m in front of the base, 0.35 m above the table). ``goal_margin`` (m),
    ``max_episode_steps`` (pushes), ``control_budget`` (control steps per push, default 400),
    ``obs_noise`` (m), ``invalid_penalty``, ``action_repr`` (``"angle"``, default, or ``"vector"``); ``template`` / ``action``: another template for ``Push``
    with the same runtime frames; the rest as :class:`~at_suite.envs.manipulation.arm.ArmEnv` and
    robosuite. Reset places the disc uniformly in the object space by rejection sampling
    (:func:`~at_suite.tasks.push.sample_disc`, ``1.1 * (disc_radius + flange_radius + margin)`` from the
    workspace border), at least ``goal_margin`` from the goal, from the env's ``rng``.
    """

    DEFAULT_TEMPLATE = "push"
    POLICY_ARGUMENTS = {"action_repr": "angle"}
    DEFAULT_HORIZON = 10
    DEFAULT_HOME = (0.25, 0.0, 0.24)
    """Home pose position (base frame, m): clear of the object space, 35 cm above the table top."""
    TASK_STATE_KEYS = {
        "disc_x": TaskStateKey("m", "the disc's true centre, x (robot base frame)"),
        "disc_y": TaskStateKey("m", "the disc's true centre, y (robot base frame)"),
        "goal_x": TaskStateKey("m", "the goal, x (robot base frame)"),
        "goal_y": TaskStateKey("m", "the goal, y (robot base frame)"),
        "distance": TaskStateKey("m", "from the disc's true centre to the goal", 0.0),
    }

    def __init__(
        self,
        robots: str | list[str] = "Panda",
        *,
        goal: Sequence[float] | None = None,
        random_goal: bool = False,
        workspace: Any = PushGeometry.workspace,
        object_space: Any = PushGeometry.object_space,
        disc_radius: float = PushGeometry.disc_radius,
        flange_radius: float = PushGeometry.flange_radius,
        margin: float = PushGeometry.margin,
        push_height: float = PushGeometry.push_height,
        max_push_distance: float = PushGeometry.max_push_distance,
        home_position: Sequence[float] = DEFAULT_HOME,
        goal_margin: float = 0.03,
        max_episode_steps: int | None = None,
        control_budget: int = 400,
        obs_noise: float = 0.0,
        invalid_penalty: float = 0.0,
        action_repr: str = "angle",
        template: str | Path | AffordanceTemplate | None = None,
        action: str | None = None,
        terminate_on_success: bool = True,
        **kwargs: Any,
    ) -> None:
        try:
            self.geometry = PushGeometry(disc_radius=disc_radius, flange_radius=flange_radius, margin=margin,
                                         push_height=push_height, max_push_distance=max_push_distance,
                                         workspace=workspace, object_space=object_space)
        except PushConfigError as e:
            raise EnvConfigError(str(e)) from None
        self.random_goal = check_flag("random_goal", random_goal)
        self.fixed_goal = self._check_point("goal", goal, 2) if goal is not None else self.geometry.default_goal
        if not in_rect(self.fixed_goal, self.geometry.object_space):
            raise EnvConfigError(f"goal: expected a point inside object_space {self.geometry.object_space}, "
                                 f"got {tuple(self.fixed_goal)}")
        self.home_position = self._check_point("home_position", home_position, 3)
        self.goal_margin = check_positive("goal_margin", goal_margin, "m")
        self.control_budget = check_positive_int("control_budget", control_budget, "control steps")
        self.obs_noise = check_non_negative("obs_noise", obs_noise, "m")
        self.invalid_penalty = check_non_negative("invalid_penalty", invalid_penalty)
        self.action_repr = check_choice("action_repr", action_repr, ACTION_REPRS)
        if max_episode_steps is not None:
            if "horizon" in kwargs:
                raise EnvConfigError("max_episode_steps: give max_episode_steps or horizon, not both")
            kwargs["horizon"] = check_positive_int("max_episode_steps", max_episode_steps, "pushes")
        self.template, self.action_name = load_template_action(
            type(self).__name__, template if template is not None else self.DEFAULT_TEMPLATE, action)
        missing = [f for f in _RUNTIME_FRAMES if f not in self.template.runtime_objects]
        if missing:
            raise EnvConfigError(f"template: '{self.template.name}' has no runtime object(s) {', '.join(missing)} "
                                 f"(Push poses push_start, push_end and home at every step)")
        self.goal = self.fixed_goal.copy()
        self._disc_seen = np.zeros(2)
        self._obs_spec = ObservationSpec((("disc_pos", 2), ("goal_pos", 2)),
                                         bounds_of={"disc_pos": OBSERVATION_BOUNDS, "goal_pos": OBSERVATION_BOUNDS})
        self.targets: tuple[WaypointTarget, ...] = ()
        self._last: dict[str, Any] = {}
        self._servo: tuple[ObservationSpec, Any] | None = None  # (spec, ServoPolicy), built at the first push
        super().__init__(robots, terminate_on_success=terminate_on_success, **kwargs)

    @staticmethod
    def _check_point(name: str, value: Any, n: int) -> np.ndarray:
        try:
            p = np.array(value, dtype=float)
        except (TypeError, ValueError):
            p = None
        if p is None or p.shape != (n,) or not np.all(np.isfinite(p)) or isinstance(value, (str, bytes)):
            axes = ", ".join("xyz"[:n])
            raise EnvConfigError(f"{name}: expected ({axes}) in metres, finite, got {value!r}")
        return p

    # -- scene ----------------------------------------------------------------------------------
    def _load_objects(self) -> list:
        self.disc = CylinderObject("disc", size=[self.geometry.disc_radius, DISC_HALF_HEIGHT],
                                   rgba=[0.85, 0.25, 0.2, 1.0], density=500.0, friction=(1.0, 0.005, 0.0001))
        return [self.disc]

    def _load_model(self) -> None:
        super()._load_model()
        check_anchor(self.template, self.model, type(self).__name__)

    def _setup_references(self) -> None:
        super()._setup_references()
        self._disc_body_id = self.sim.model.body_name2id(self.template.anchor)
        self._disc_joint = self.disc.joints[0]

    def _place_objects(self) -> None:
        """The goal (with ``random_goal``), then the disc, from ``self.rng``."""
        g = self.geometry
        self.goal = sample_disc(self.rng, g) if self.random_goal else self.fixed_goal.copy()
        xy = sample_disc(self.rng, g, away_from=self.goal, min_distance=self.goal_margin)
        # the base frame is known only after this reset's references: read the base body directly
        self.sim.forward()
        base = self.sim.model.body_name2id(self.robots[0].robot_model.root_body)
        world_T_base = geo.make_pose(self.sim.data.xpos[base], rotation=self.sim.data.xmat[base].reshape(3, 3))
        table_z = world_T_base[:3, :3].T @ (np.array([0.0, 0.0, self.TABLE_OFFSET[2]]) - world_T_base[:3, 3])
        pos = world_T_base @ np.array([xy[0], xy[1], table_z[2] + DISC_HALF_HEIGHT, 1.0])
        self.sim.data.set_joint_qpos(self._disc_joint, np.concatenate([pos[:3], [1.0, 0.0, 0.0, 0.0]]))
        self.sim.data.set_joint_qvel(self._disc_joint, np.zeros(6))

    def _reset_internal(self) -> None:
        super()._reset_internal()
        self.targets = ()
        self._last = {"invalid_action": None, "angle": 0.0, "length": 0.0, "control_steps": 0,
                      "push_completed": False, "budget_exhausted": False, "waypoints_reached": 0}
        self._observe()

    # -- task identity --------------------------------------------------------------------------
    episode_metrics = staticmethod(push_episode_metrics)
    summarise_metrics = staticmethod(summarise_push_metrics)
    metric_formats = PUSH_METRIC_FORMATS

    @property
    def template_name(self) -> str:
        """Name of the template whose action the pushes carry out (``push`` by default)."""
        return self.template.name

    # -- state ----------------------------------------------------------------------------------
    def disc_position(self) -> np.ndarray:
        """The disc's true centre (x, y) in the robot base frame (m)."""
        return self.to_base(self.sim.data.xpos[self._disc_body_id])[:2]

    def distance(self) -> float:
        """Distance (m) from the disc's true centre to the goal."""
        return float(np.linalg.norm(self.disc_position() - self.goal))

    def _observe(self) -> None:
        """The observed disc position: the true one plus ``obs_noise`` (drawn only when > 0)."""
        self._disc_seen = self.disc_position().copy()
        if self.obs_noise > 0:
            self._disc_seen += self.rng.normal(0.0, self.obs_noise, size=2)

    def task_state(self) -> dict[str, float]:
        disc = self.disc_position()
        return {"disc_x": float(disc[0]), "disc_y": float(disc[1]), "goal_x": float(self.goal[0]),
                "goal_y": float(self.goal[1]), "distance": self.distance()}

    def reset_info(self) -> dict[str, Any]:
        return {**super().reset_info(), "disc_outside_object_space": self.disc_outside_object_space()}

    def disc_outside_object_space(self) -> bool:
        """Whether the disc's true centre lies outside the object space."""
        return not in_rect(self.disc_position(), self.geometry.object_space)

    # -- observation ----------------------------------------------------------------------------
    @property
    def observation_spec_flat(self) -> ObservationSpec:
        """``disc_pos`` (2, observed) and ``goal_pos`` (2), base frame."""
        return self._obs_spec

    def _get_observations(self, force_update: bool = False) -> OrderedDict:
        obs = OrderedDict()
        obs["disc_pos"] = self._disc_seen.copy()
        obs["goal_pos"] = self.goal.copy()
        obs[OBS_KEY] = np.concatenate([obs["disc_pos"], obs["goal_pos"]])
        return obs

    # -- action ---------------------------------------------------------------------------------
    @property
    def action_spec(self) -> tuple[np.ndarray, np.ndarray]:
        """``(angle, length)``, each in [0, 1]; ``(dx, dy)`` in [-1, 1] with ``action_repr="vector"``."""
        if self.action_repr == "vector":
            return -np.ones(2), np.ones(2)
        return np.zeros(2), np.ones(2)

    def check_action(self, action: np.ndarray) -> None:
        """:class:`ActionError` unless ``action`` is two finite values in the action space."""
        super().check_action(action)
        a = np.asarray(action, dtype=float)
        low, high = self.action_spec
        if np.any(a < low) or np.any(a > high):
            what = "(dx, dy) in [-1, 1]" if self.action_repr == "vector" else "(angle, length) in [0, 1]"
            raise ActionError(f"action: expected {what}, got {a.tolist()}; the step was not taken")

    def normalised_action(self, action: Any) -> np.ndarray:
        """The ``(angle, length)`` in [0, 1]^2 of a (checked) action of this env's ``action_repr``."""
        a = np.array(action, dtype=float).reshape(-1)
        return vector_to_action(a) if self.action_repr == "vector" else a

    def step(self, action: np.ndarray) -> tuple[OrderedDict, float, bool, dict]:
        """One push: plan it from the observed disc position, execute it when valid, observe."""
        self.check_action(action)
        if self.done:
            raise ValueError("executing action in terminated episode")
        self.timestep += 1
        a = np.array(action, dtype=float).reshape(-1)
        plan = plan_push(self._disc_seen, self.normalised_action(a), self.geometry)
        self._last = {"invalid_action": plan.invalid_reason, "angle": plan.angle, "length": plan.length,
                      "control_steps": 0, "push_completed": False, "budget_exhausted": False,
                      "waypoints_reached": 0}
        if plan.valid:
            self._execute(plan)
        self._observe()
        reward, done, info = self._post_action(a)
        return self._get_observations(), reward, done, info

    def push_targets(self, plan: PushPlan) -> tuple[WaypointTarget, ...]:
        """The template action's waypoints for ``plan`` (base frame): the root at the disc body's centre,
        axes parallel to the base; ``push_start`` / ``push_end`` at the plan's pusher points at
        ``push_height``, ``home`` at ``home_position``."""
        disc = self.to_base(self.sim.data.xpos[self._disc_body_id])

        def at(x: float, y: float, z: float) -> np.ndarray:  # root_T_frame (the disc object is the root's)
            return geo.make_pose([x - disc[0], y - disc[1], z - disc[2]])

        h = self.geometry.push_height
        runtime = {"push_start": at(*plan.start, h), "push_end": at(*plan.end, h), "home": at(*self.home_position)}
        return self.template.action(self.action_name).waypoints(geo.make_pose(disc), runtime)

    def _execute(self, plan: PushPlan) -> None:
        """Carry the push's waypoints out, one control step at a time, within ``control_budget``."""
        from ...agents.servo import ServoPolicy  # agents import the envs package: import on use

        self.targets = self.push_targets(plan)
        sequencer = WaypointSequencer(self.targets)
        if self._servo is None:  # the arm's size is known once the robot is loaded
            spec = waypoint_observation_spec(len(self._arm_qpos_idx), "relative")
            self._servo = (spec, ServoPolicy(spec))
        spec, servo = self._servo
        steps = 0
        pos, rot = self.eef_pose()
        fingers = self.finger_qpos()
        while not sequencer.done and steps < self.control_budget:
            obs = waypoint_observation(spec, joint_pos=self.sim.data.qpos[self._arm_qpos_idx].copy(),
                                       joint_vel=self.sim.data.qvel[self._arm_qvel_idx].copy(), eef_pos=pos,
                                       eef_rot=rot, fingers=fingers, target=sequencer.current,
                                       progress=sequencer.progress)
            self._control_step(servo.action(obs[OBS_KEY]))
            steps += 1
            if self.frame_hook is not None and steps % self.frame_hook_every == 0:
                self.frame_hook()
            pos, rot = self.eef_pose()  # the next step's observation too: the state does not change between
            fingers = self.finger_qpos()
            sequencer.update(pos, geo.mat_to_quat(rot), fingers, self._joint_state())
        self._last.update(control_steps=steps, push_completed=sequencer.done,
                          budget_exhausted=not sequencer.done, waypoints_reached=sequencer.reached)

    def _control_step(self, arm_action: np.ndarray) -> None:
        """One robosuite control step of the arm (OSC_POSE deltas and the gripper), as robosuite's
        ``step`` runs its physics substeps, without its episode bookkeeping."""
        policy_step = True
        for _ in range(int(self.control_timestep / self.model_timestep)):
            if self.lite_physics:
                self.sim.step1()
            else:
                self.sim.forward()
            self._pre_action(arm_action, policy_step)
            if self.lite_physics:
                self.sim.step2()
            else:
                self.sim.step()
            policy_step = False
        self.cur_time += self.control_timestep
        if self.viewer is not None and self.renderer != "mujoco":
            self.viewer.update()

    # -- reward ---------------------------------------------------------------------------------
    def reward(self, action: np.ndarray | None = None) -> float:
        """``-distance / max_distance`` (minus ``invalid_penalty`` after an action not executed)."""
        return float(push_reward(self.distance(), self.geometry.max_distance,
                                 self._last.get("invalid_action") is not None, self.invalid_penalty))

    def _step_task(self, action: np.ndarray) -> tuple[float, dict[str, Any]]:
        return self.reward(action), {**self._last, "disc_outside_object_space": self.disc_outside_object_space()}

    def _check_success(self) -> bool:
        return bool(reached(self.distance(), self.goal_margin))
