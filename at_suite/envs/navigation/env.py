"""The ``Navigation`` environment: a differential-drive robot drives to a goal among box obstacles.

The port of a TD3 navigation tutorial (a Pioneer P3DX in Gazebo with a laser scanner). The task's pure
logic (command mapping, polar goal, reward, collision by range, layout sampling, metrics) is
:mod:`at_suite.tasks.navigation`; this module is its simulation: the robot of :mod:`.robot` in the arena
of :mod:`.arena`, the lidar and the contacts.

The lidar casts one ``mujoco.mj_ray`` per ray, restricted to the sensed geom group (walls and
obstacles, not the robot). It does not use ``mujoco.mj_multiRay``: in the MuJoCo releases robosuite
1.5 runs on (< 3.4), that call misses boxes its rays cross (about a third of the rays read too long
among the arena's obstacles; ``tests/envs/test_navigation_env.py`` checks the scan against an
independent 2-D ray-box computation of the layout).
"""

from __future__ import annotations

import dataclasses
import math
from collections import OrderedDict
from collections.abc import Sequence
from typing import Any

import mujoco
import numpy as np
from robosuite.environments.base import MujocoEnv
from robosuite.models.tasks import Task
from robosuite.utils.mjcf_utils import find_elements

from ...tasks.navigation import (COLLISION_PENALTY, GOAL_REWARD, NAVIGATION_METRIC_FORMATS, PROXIMITY_RANGE,
                                 PROXIMITY_WEIGHT, SPEED_WEIGHT, TURN_WEIGHT, NavigationConfig, NavigationConfigError,
                                 NavigationLayout, decode_action, episode_metrics, goal_polar, navigation_reward,
                                 range_collision, ray_angles, sample_layout, summarise_metrics, wheel_speeds)
from ..arguments import EnvConfigError, check_flag, check_non_negative, check_positive, check_positive_int
from ...templates.success import TaskStateKey
from ..core import CoreMixin
from ..observation import OBS_KEY, ObservationSpec
from ..rendering import render_with_segments
from .arena import GOAL_BODY, SENSED_GROUP, NavigationArena, obstacle_body
from .robot import DiffDriveBase

__all__ = ["Navigation"]

_DEFAULTS = NavigationConfig()


class Navigation(CoreMixin, MujocoEnv):
    """Drive a differential-drive robot to a goal in a walled room with box obstacles, from a lidar.

    **Description.** A round differential-drive base of our own (:class:`~.robot.DiffDriveBase`: radius
    0.18 m, two velocity-actuated wheels 0.24 m apart and two frictionless casters, on a free joint)
    drives on the floor of a walled arena (``arena_size``, default 10 m × 10 m, like the original's room)
    with ``n_obstacles`` box obstacles (default 8, of ``obstacle_sizes``). The motion is physical: the
    command sets the wheels' speeds and the base moves by their contacts with the floor; walls and
    obstacles are rigid. robosuite's own mobile bases are not used: they are holonomic (an omnidirectional
    base) and always carry an arm; a differential drive commanded by ``(v, w)``, as the original's P3DX, is
    the task's robot. Every reset
    draws a new layout (:func:`~at_suite.tasks.navigation.sample_layout`, from the env's ``rng``): a start
    pose and a goal, then the obstacles, each by rejection sampling with a bounded number of tries
    (``max_tries``), never inside or near the start (``start_clearance``) or the goal
    (``goal_clearance``); a too crowded arena raises
    :class:`~at_suite.tasks.navigation.NavigationSamplingError`.

    **Action.** ``a`` in [-1, 1]^2 (values outside are clipped): forward speed ``v = (a[0] + 1) / 2 *
    v_max`` (m/s, never backwards: the lidar sees only the front) and turn rate ``w = a[1] * w_max``
    (rad/s, positive to the left); defaults 1 m/s and 1 rad/s as in the original. The wheels' velocity
    actuators are set to the differential-drive wheel rates of ``(v, w)``
    (:func:`~at_suite.tasks.navigation.wheel_speeds`) for one control step (``control_freq``, default
    10 Hz: the original's 0.1 s step). A non-finite value or a wrong size raises
    :class:`~at_suite.envs.core.ActionError`.

    **Observation.** ``obs["at-state"]`` (24 values with the defaults), laid out by
    :attr:`observation_spec_flat`: ``ranges`` (``n_rays`` = 20 lidar readings in m over the front
    ``fov``, default 180°, index 0 rightmost, the last leftmost, clipped at ``max_range``; the rays start
    at the lidar on top of the robot and see walls and obstacles only, never the robot itself),
    ``goal_polar`` (distance to
    the goal, m, and heading difference, rad in [-pi, pi], positive: goal to the left) and
    ``last_action`` (the previous step's command ``(v, w)`` in m/s and rad/s; zeros after a reset).

    **Reward.** :func:`~at_suite.tasks.navigation.navigation_reward`: ``goal_reward`` (+100) when the goal
    is reached, else ``-collision_penalty`` (-100) on a collision, else ``speed_weight * v - turn_weight *
    |w| - proximity_weight * r3(min_range)`` with ``r3(x) = proximity_range - x`` below
    ``proximity_range``, else 0 (``min_range``: the smallest reading after the step); the defaults are
    the original's ``v/2 - |w|/2 - r3(min_range)/2`` with ``r3(x) = 1 - x`` below 1 m.

    **Success.** The robot's centre is closer than ``goal_radius`` (0.3 m) to the goal. A collision is
    any contact of a robot geom with a wall or an obstacle, or a reading below ``collision_distance``
    (0.3 m).

    **Termination / truncation.** Terminates on success (``terminate_on_success``, default True) and on a
    collision (``terminate_on_collision``, default True); truncates after ``max_episode_steps`` control
    steps (default 500; robosuite's ``horizon``, accepted in its place). ``info`` of every step (and of
    the reset, from :meth:`reset_info`): ``is_success``, ``collision`` (bool, this step), ``min_range``
    (m), ``distance`` (m, centre to goal), ``path_length`` (m driven this episode, summed per control
    step), ``start_distance`` (m, the start-goal straight line); a step's also ``terminated`` and
    ``truncated``. Evaluation metrics: :meth:`episode_metrics` and :meth:`summarise_metrics`, printed as
    :attr:`metric_formats` says.

    **Arguments.** The arena and its sampling (:class:`~at_suite.tasks.navigation.NavigationConfig`, every
    field documented there): ``arena_size``, ``wall_thickness``, ``wall_height``, ``n_obstacles``,
    ``obstacle_sizes``, ``obstacle_height``, ``obstacle_gap``, ``random_yaw``, ``fov`` (rad, default π:
    the lidar's field of view, its rays spread over it as :func:`~at_suite.tasks.navigation.ray_angles`
    says), ``max_range``, ``collision_distance``, ``goal_radius``, ``v_max``, ``w_max``,
    ``start_clearance``, ``goal_clearance``, ``min_goal_distance``, ``max_tries``; ``robot``: a
    :class:`~.robot.DiffDriveBase` (default: the one described above; its ``radius`` is the task's
    robot radius); the reward's (see **Reward**, each >= 0): ``goal_reward`` (default 100),
    ``collision_penalty`` (100), ``speed_weight`` (0.5, per m/s), ``turn_weight`` (0.5, per rad/s),
    ``proximity_weight`` (0.5) and ``proximity_range`` (m, > 0, default 1); ``physics_timestep`` (s,
    default 0.01: ten physics steps a control step, the control period must be a whole number of them; MuJoCo's default
    contact time constant, 0.02 s, spans two of them, and the wheels follow a command as closely as at
    0.005 s, which costs throughput: ``benchmarks/navigation_throughput.py`` prints both);
    ``terminate_on_success``, ``terminate_on_collision``, ``max_episode_steps``; the rest go to
    robosuite's ``MujocoEnv`` (``control_freq``, ``has_offscreen_renderer`` for :meth:`render_frame` with
    the cameras ``frontview`` and ``topview``, ``seed``, ...). The number of rays is fixed at 20, the
    observation's layout.

    Speed: one :meth:`step` is one ``mujoco.mj_step`` call of all the control step's physics steps (the
    command is constant over them), one ``mj_forward`` and 20 ``mj_ray`` calls, without robosuite's
    per-physics-step Python loop (``benchmarks/navigation_throughput.py`` measures it).
    """

    DEFAULT_HORIZON = 500
    DEFAULT_TEMPLATE = None
    """No affordance template: the task has no waypoints."""
    template = None
    N_RAYS = 20
    """Lidar rays (the observation's ``ranges``; the original's 20)."""
    TASK_STATE_KEYS = {
        "collision": TaskStateKey("bool", "the robot touches an obstacle or a wall, or a ray is below "
                                          "collision_distance", 0.0, 1.0),
        "min_range": TaskStateKey("m", "the shortest lidar range of the last scan", 0.0),
        "distance": TaskStateKey("m", "from the robot to the goal", 0.0),
        "path_length": TaskStateKey("m", "driven so far this episode", 0.0),
        "start_distance": TaskStateKey("m", "straight line from the start to the goal", 0.0),
    }

    def __init__(
        self,
        *,
        arena_size: Sequence[float] = _DEFAULTS.arena_size,
        wall_thickness: float = _DEFAULTS.wall_thickness,
        wall_height: float = _DEFAULTS.wall_height,
        n_obstacles: int = _DEFAULTS.n_obstacles,
        obstacle_sizes: Sequence[Sequence[float]] = _DEFAULTS.obstacle_sizes,
        obstacle_height: float = _DEFAULTS.obstacle_height,
        obstacle_gap: float = _DEFAULTS.obstacle_gap,
        random_yaw: bool = _DEFAULTS.random_yaw,
        fov: float = _DEFAULTS.fov,
        max_range: float = _DEFAULTS.max_range,
        collision_distance: float = _DEFAULTS.collision_distance,
        goal_radius: float = _DEFAULTS.goal_radius,
        v_max: float = _DEFAULTS.v_max,
        w_max: float = _DEFAULTS.w_max,
        start_clearance: float = _DEFAULTS.start_clearance,
        goal_clearance: float = _DEFAULTS.goal_clearance,
        min_goal_distance: float = _DEFAULTS.min_goal_distance,
        max_tries: int = _DEFAULTS.max_tries,
        robot: DiffDriveBase | None = None,
        goal_reward: float = GOAL_REWARD,
        collision_penalty: float = COLLISION_PENALTY,
        speed_weight: float = SPEED_WEIGHT,
        turn_weight: float = TURN_WEIGHT,
        proximity_weight: float = PROXIMITY_WEIGHT,
        proximity_range: float = PROXIMITY_RANGE,
        physics_timestep: float = 0.01,
        control_freq: float = 10.0,
        max_episode_steps: int | None = None,
        terminate_on_success: bool = True,
        terminate_on_collision: bool = True,
        has_offscreen_renderer: bool = False,
        hard_reset: bool = False,
        **kwargs: Any,
    ) -> None:
        if robot is None:
            robot = DiffDriveBase()
        elif not isinstance(robot, DiffDriveBase):
            raise EnvConfigError(f"robot: expected a DiffDriveBase, got {type(robot).__name__}")
        self.robot = robot
        try:
            self.config = NavigationConfig(
                arena_size=arena_size, wall_thickness=wall_thickness, wall_height=wall_height,
                n_obstacles=n_obstacles, obstacle_sizes=obstacle_sizes, obstacle_height=obstacle_height,
                obstacle_gap=obstacle_gap, random_yaw=random_yaw, robot_radius=robot.radius, n_rays=self.N_RAYS,
                fov=fov, max_range=max_range, collision_distance=collision_distance, goal_radius=goal_radius,
                v_max=v_max, w_max=w_max, start_clearance=start_clearance, goal_clearance=goal_clearance,
                min_goal_distance=min_goal_distance, max_tries=max_tries)
        except NavigationConfigError as e:
            raise EnvConfigError(str(e)) from None
        for name in ("wall_height", "obstacle_height"):
            if getattr(self.config, name) <= robot.lidar_height:
                raise EnvConfigError(f"{name}: expected more than the lidar's height ({robot.lidar_height:g} m; the "
                                     f"rays must see walls and obstacles), got {getattr(self.config, name)!r}")
        self.goal_reward = check_non_negative("goal_reward", goal_reward)
        self.collision_penalty = check_non_negative("collision_penalty", collision_penalty)
        self.speed_weight = check_non_negative("speed_weight", speed_weight)
        self.turn_weight = check_non_negative("turn_weight", turn_weight)
        self.proximity_weight = check_non_negative("proximity_weight", proximity_weight)
        self.proximity_range = check_positive("proximity_range", proximity_range, "m")
        self.terminate_on_collision = check_flag("terminate_on_collision", terminate_on_collision)
        self.physics_timestep = check_positive("physics_timestep", physics_timestep, "s")
        control_freq = check_positive("control_freq", control_freq, "Hz")
        substeps = 1.0 / (control_freq * self.physics_timestep)
        if abs(substeps - round(substeps)) > 1e-6 or round(substeps) < 1:
            raise EnvConfigError(f"physics_timestep: the control period 1/control_freq ({1 / control_freq:g} s) "
                                 f"must be a whole number of physics steps, got {physics_timestep!r} s")
        self._substeps = int(round(substeps))
        if max_episode_steps is not None:
            if "horizon" in kwargs:
                raise EnvConfigError("max_episode_steps: give max_episode_steps or horizon, not both")
            kwargs["horizon"] = check_positive_int("max_episode_steps", max_episode_steps, "control steps")
        c = self.config
        bound = max(c.diagonal, math.pi)
        command = max(c.v_max, c.w_max)
        self._obs_spec = ObservationSpec(
            (("ranges", c.n_rays), ("goal_polar", 2), ("last_action", 2)),
            bounds_of={"ranges": (0.0, c.max_range), "goal_polar": (-bound, bound), "last_action": (-command, command)})
        angles = ray_angles(c.n_rays, c.fov)
        self._ray_local = np.stack([np.cos(angles), np.sin(angles), np.zeros_like(angles)], axis=-1)
        self._ray_group = np.zeros(6, dtype=np.uint8)
        self._ray_group[SENSED_GROUP] = 1
        self._ray_geom = np.zeros(1, dtype=np.int32)
        self._ray_dist = np.zeros(c.n_rays)
        self._ray_dirs = np.zeros((c.n_rays, 3))
        self.layout: NavigationLayout | None = None
        self._command = np.zeros(2)
        self._ranges = np.full(c.n_rays, c.max_range)
        self._state: dict[str, Any] = {}
        self._reached = False
        self._collided = False
        super().__init__(terminate_on_success=terminate_on_success, control_freq=control_freq,
                         has_offscreen_renderer=has_offscreen_renderer, hard_reset=hard_reset, **kwargs)

    # -- evaluation hooks (pure) ----------------------------------------------------------------
    episode_metrics = staticmethod(episode_metrics)
    summarise_metrics = staticmethod(summarise_metrics)
    metric_formats = NAVIGATION_METRIC_FORMATS

    # -- scene ----------------------------------------------------------------------------------
    def _load_model(self) -> None:
        super()._load_model()
        arena = NavigationArena(self.config)
        arena.worldbody.append(self.robot.body())
        for actuator in self.robot.actuators():
            arena.actuator.append(actuator)
        self.model = Task(mujoco_arena=arena, mujoco_robots=[], mujoco_objects=[])
        option = find_elements(root=self.model.root, tags="option", return_first=True)
        option.set("timestep", f"{self.physics_timestep:.9g}")
        option.set("integrator", "implicitfast")
        # no air: robosuite's base model sets air density and viscosity, whose fluid forces (and their
        # derivatives for the implicit integrator) would cost more than the rest of the physics
        option.set("density", "0")
        option.set("viscosity", "0")

    def initialize_time(self, control_freq: float) -> None:
        """robosuite's, with this env's ``physics_timestep`` in place of robosuite's global one."""
        super().initialize_time(control_freq)
        self.model_timestep = self.physics_timestep

    def _setup_references(self) -> None:
        m = self.mj_model
        if getattr(self, "_references_of", None) is m:  # the same model (a soft reset): nothing changed
            return
        super()._setup_references()
        self._references_of = m
        name2id = mujoco.mj_name2id
        self._base_id = name2id(m, mujoco.mjtObj.mjOBJ_BODY, self.robot.base_body)
        root = int(m.body_jntadr[self._base_id])
        self._qpos_adr, self._qvel_adr = int(m.jnt_qposadr[root]), int(m.jnt_dofadr[root])
        self._lidar_id = name2id(m, mujoco.mjtObj.mjOBJ_SITE, self.robot.lidar_site)
        self._motor_ids = np.array([name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, n)
                                    for n in (self.robot.left_motor, self.robot.right_motor)])
        self._obstacle_ids = np.array([name2id(m, mujoco.mjtObj.mjOBJ_BODY, obstacle_body(i))
                                       for i in range(self.config.n_obstacles)], dtype=int)
        self._goal_id = name2id(m, mujoco.mjtObj.mjOBJ_BODY, GOAL_BODY)
        self._robot_geoms = m.body_rootid[m.geom_bodyid] == self._base_id
        self._sensed_geoms = (m.geom_group == SENSED_GROUP) & ~self._robot_geoms

    # -- reset ----------------------------------------------------------------------------------
    def _reset_internal(self) -> None:
        super()._reset_internal()
        c, m, d = self.config, self.mj_model, self.mj_data
        layout = sample_layout(self.rng, c)
        self.layout = layout
        ids = self._obstacle_ids
        if len(ids):
            m.body_pos[ids, :2] = layout.obstacle_centres
            m.body_pos[ids, 2] = c.obstacle_height / 2.0
            half = layout.obstacle_yaws / 2.0
            m.body_quat[ids] = np.stack([np.cos(half), np.zeros_like(half), np.zeros_like(half), np.sin(half)], axis=-1)
        m.body_pos[self._goal_id, :2] = layout.goal
        a = self._qpos_adr
        yaw = layout.start_yaw
        d.qpos[a:a + 7] = [layout.start[0], layout.start[1], 0.0, math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]
        d.qvel[:] = 0.0
        d.ctrl[:] = 0.0
        self._command = np.zeros(2)
        self._prev_xy = layout.start.copy()
        self._path = [tuple(layout.start)]
        self._path_length = 0.0
        self._start_distance = float(np.hypot(*(layout.goal - layout.start)))
        self._reached = False
        self._collided = False
        mujoco.mj_forward(m, d)
        self._sense()

    # -- step -----------------------------------------------------------------------------------
    @property
    def action_spec(self) -> tuple[np.ndarray, np.ndarray]:
        return -np.ones(2), np.ones(2)

    def _pre_action(self, action: np.ndarray, policy_step: bool = False) -> None:
        """The command ``(v, w)`` of ``action`` and its wheel rates into the motors."""
        c = self.config
        v, w = decode_action(action, c.v_max, c.w_max)
        self._command = np.array([v, w])
        left, right = wheel_speeds(v, w, self.robot.wheel_radius, self.robot.track)
        self.mj_data.ctrl[self._motor_ids] = (left, right)

    def step(self, action: np.ndarray) -> tuple[OrderedDict, float, bool, dict]:
        """One control step: the action's command held over ``control_freq``'s physics steps in one
        ``mj_step`` call, then the kinematics, contacts and lidar of the new state."""
        self.check_action(action)
        if self.done:
            raise ValueError("executing action in terminated episode")
        self.timestep += 1
        self._pre_action(np.asarray(action, dtype=float), policy_step=True)
        m, d = self.mj_model, self.mj_data
        mujoco.mj_step(m, d, self._substeps)
        mujoco.mj_forward(m, d)
        self.cur_time += self.control_timestep
        reward, done, info = self._post_action(action)
        if self.viewer is not None and self.renderer != "mujoco":
            self.viewer.update()
        elif self.has_renderer and self.renderer == "mjviewer" and self.viewer is None:
            self.initialize_renderer()
            self.viewer.update()
        return self._get_observations(), reward, done, info

    def _step_task(self, action: np.ndarray) -> tuple[float, dict[str, Any]]:
        self._sense()
        xy = self.mj_data.qpos[self._qpos_adr:self._qpos_adr + 2]
        self._path_length += float(math.hypot(xy[0] - self._prev_xy[0], xy[1] - self._prev_xy[1]))
        self._prev_xy = xy.copy()
        self._path.append((float(xy[0]), float(xy[1])))
        self._state["path_length"] = self._path_length
        v, w = self._command
        reward = navigation_reward(v, w, self._state["min_range"], reached=self._reached, collided=self._collided,
                                   goal_reward=self.goal_reward, collision_penalty=self.collision_penalty,
                                   speed_weight=self.speed_weight, turn_weight=self.turn_weight,
                                   proximity_weight=self.proximity_weight, proximity_range=self.proximity_range)
        return float(reward), {}

    def _check_success(self) -> bool:
        return self._reached

    def _post_action(self, action: np.ndarray) -> tuple[float, bool, dict]:
        reward, done, info = super()._post_action(action)
        if self._collided and self.terminate_on_collision and not self.terminated:
            self.terminated = self.done = True
            info["terminated"], info["truncated"] = True, False
        return reward, self.done, info

    # -- sensing ---------------------------------------------------------------------------------
    def set_robot_pose(self, x: float, y: float, yaw: float) -> OrderedDict:
        """Put the robot, at rest, at ``(x, y)`` heading ``yaw`` (world frame; for tests and demos) and
        return the observation there; the episode's counters (steps, path length) are left as they are."""
        d = self.mj_data
        a = self._qpos_adr
        d.qpos[a:a + 7] = [x, y, 0.0, math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]
        d.qvel[:] = 0.0
        mujoco.mj_forward(self.mj_model, d)
        self._prev_xy = np.array([x, y], dtype=float)
        return self._get_observations(force_update=True)

    def set_goal(self, x: float, y: float) -> OrderedDict:
        """Move this episode's goal (and its marker) to ``(x, y)`` (world frame; for tests and demos) and
        return the observation; ``start_distance`` is measured from the robot's position now."""
        goal = np.array([x, y], dtype=float)
        self.layout = dataclasses.replace(self.layout, goal=goal)
        self.mj_model.body_pos[self._goal_id, :2] = goal
        mujoco.mj_forward(self.mj_model, self.mj_data)
        rx, ry, _ = self.robot_pose()
        self._start_distance = float(math.hypot(x - rx, y - ry))
        return self._get_observations(force_update=True)

    def robot_pose(self) -> tuple[float, float, float]:
        """The robot's ``(x, y, yaw)`` (m, rad; world frame) from its free joint."""
        q = self.mj_data.qpos[self._qpos_adr:self._qpos_adr + 7]
        yaw = math.atan2(2.0 * (q[3] * q[6] + q[4] * q[5]), 1.0 - 2.0 * (q[5] ** 2 + q[6] ** 2))
        return float(q[0]), float(q[1]), yaw

    def ray_segments(self) -> tuple[np.ndarray, np.ndarray]:
        """The last scan's rays in the world frame: the lidar's position, shape (3,), and each ray's end
        point (its hit, or ``max_range`` away), shape (n_rays, 3), for drawing."""
        d = self.mj_data
        origin = d.site_xpos[self._lidar_id].copy()
        directions = self._ray_local @ d.site_xmat[self._lidar_id].reshape(3, 3).T
        return origin, origin + directions * self._ranges[:, None]

    def _scan(self) -> np.ndarray:
        """One lidar scan of the current kinematics: ``n_rays`` ranges (m), clipped at ``max_range``."""
        d, c, i = self.mj_data, self.config, self._lidar_id
        np.dot(self._ray_local, d.site_xmat[i].reshape(3, 3).T, out=self._ray_dirs)  # robot frame -> world
        dist, m, origin, group, geom = self._ray_dist, self.mj_model, d.site_xpos[i], self._ray_group, self._ray_geom
        for k, direction in enumerate(self._ray_dirs):  # mj_ray, not mj_multiRay: see the module docstring
            dist[k] = mujoco.mj_ray(m, d, origin, direction, group, 1, -1, geom)
        out = np.minimum(dist, c.max_range)
        out[dist < 0.0] = c.max_range  # no hit within max_range
        return out

    def _touching(self) -> bool:
        """Whether a robot geom is in contact with a wall or an obstacle."""
        d = self.mj_data
        if not d.ncon:
            return False
        g = d.contact.geom
        sensed = self._sensed_geoms
        if not sensed[g].any():  # the usual case: the wheels and casters on the floor only
            return False
        robot = self._robot_geoms
        return bool(np.any((robot[g[:, 0]] & sensed[g[:, 1]]) | (robot[g[:, 1]] & sensed[g[:, 0]])))

    def _sense(self) -> None:
        """Lidar, contacts and the goal of the current state into the cached observation and ``info``."""
        c = self.config
        self._ranges = self._scan()
        min_range = float(self._ranges.min())
        x, y, yaw = self.robot_pose()
        distance, heading = goal_polar((x, y), yaw, self.layout.goal)
        self._polar = np.array([distance, heading])
        self._reached = distance < c.goal_radius
        self._collided = bool(range_collision(self._ranges, c.collision_distance)) or self._touching()
        self._state = {"collision": self._collided, "min_range": min_range, "distance": distance,
                       "path_length": self._path_length, "start_distance": self._start_distance}

    # -- observation and info -------------------------------------------------------------------
    @property
    def observation_spec_flat(self) -> ObservationSpec:
        return self._obs_spec

    def _get_observations(self, force_update: bool = False) -> OrderedDict:
        if force_update:
            self._sense()
        obs = OrderedDict()
        obs["ranges"] = self._ranges.copy()
        obs["goal_polar"] = self._polar.copy()
        obs["last_action"] = self._command.copy()
        obs[OBS_KEY] = np.concatenate([obs["ranges"], obs["goal_polar"], obs["last_action"]])
        return obs

    def task_state(self) -> dict[str, Any]:
        return dict(self._state)

    # -- rendering -------------------------------------------------------------------------------
    def render_frame(self, width: int = 256, height: int = 256, camera: str = "topview", *, rays: bool = True,
                     path: bool = True) -> np.ndarray:
        """RGB frame (H, W, 3, uint8) from ``camera`` (``topview``: straight down on the arena; or
        ``frontview``), with the last scan's rays (red, :meth:`ray_segments`) and this episode's path
        (the robot's position after every control step, blue) drawn in; needs
        ``has_offscreen_renderer=True``."""
        if not (rays or path):
            return super().render_frame(width, height, camera)
        if not self.has_offscreen_renderer:
            raise EnvConfigError("has_offscreen_renderer: pass has_offscreen_renderer=True to render frames")
        segments = []
        if rays:
            origin, ends = self.ray_segments()
            segments += [(origin, end, 0.03, (0.9, 0.1, 0.1, 0.8)) for end in ends]
        if path and len(self._path) > 1:
            z = 0.01
            points = [np.array([x, y, z]) for x, y in self._path]
            segments += [(a, b, 0.05, (0.1, 0.3, 0.9, 0.9)) for a, b in zip(points[:-1], points[1:])]
        return render_with_segments(self, width, height, camera, segments)
