"""The waypoint task as a goal-conditioned env, for goal relabelling (hindsight experience replay).

A waypoint env's flat observation (the ``full`` layout, ``rot6d`` targets) already holds the pose the
hand reached and the waypoint it is asked for. :func:`split_observation` cuts it into gymnasium's goal
dict, a pure view of the flat vector (so a policy trained on the dict runs on the flat env through
:class:`GoalConditionedPolicy`):

- ``observation``: the arm's joint positions and velocities and the finger positions;
- ``achieved_goal``: the hand's position (m, base frame), its rotation as rot6d, each finger's
  distance from the centre as a fraction of half the full opening, and the arm's joint speed (rad/s)
  (:data:`GOAL_COMPONENTS`);
- ``desired_goal``: the current waypoint's position, rot6d and each finger's goal (half the waypoint's
  opening, as the same fraction), and joint speed 0: every goal asks for the arm to be still there, as
  the sequencer does (the reward's settle term; a relabelled goal asks for it too).

:func:`goal_reward` is the env's waypoint reward (:func:`at_suite.rewards.waypoint_reward`) of the errors
between an achieved and a desired goal, vectorised. It equals the env's reward exactly when the reward has
no reached-waypoint credit (``reached_credit = 0``: the credit counts waypoints, which no goal shows), so
:class:`GoalWaypointEnv` refuses a reward with credit: a relabelled transition carries the reward the env
would have paid for that goal. A reward with an action cost (``action_weight``) also charges the step's
action, which no goal shows: :meth:`GoalWaypointEnv.compute_reward` reads its effort from the step's
``info`` (``action_effort``), and the same for every goal the transition is given. A reward whose success
region is the waypoint's tolerances (``success_at_tolerance``) reads them from ``info``
(``success_region``) in the same way: a relabelled goal keeps the tolerances of the waypoint the step
was asked for.

:class:`GoalWaypointEnv` wraps the gymnasium adapter of a :class:`~.manipulation.waypoint.WaypointEnv`.
With ``goal_episodes=True`` (the default) each waypoint is its own episode: when the sequencer reaches
a waypoint the goal episode is truncated (its final observation still shows the reached goal, so the
learner bootstraps towards the goal it had, and reaching a goal never lowers the value), and the next
``reset()`` without a seed continues the same simulation episode with the next waypoint as the goal.
``reset(seed=...)``, the end of the simulation episode or its last waypoint reset the simulation.
"""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces

from .. import geometry as geo
from ..rewards import RewardConfig, waypoint_reward
from ..templates import GRIPPER_OPEN
from .arguments import EnvConfigError
from .gymnasium_env import GymnasiumEnv
from .observation import OBS_BOUNDS, ObservationSpec

__all__ = ["GOAL_COMPONENTS", "GOAL_SIZE", "goal_layout", "OBSERVATION_COMPONENTS", "GoalLayoutError", "check_goal_layout",
           "SPEED_INDEX", "split_observation", "goal_errors", "goal_reward", "info_effort", "info_region", "goal_observation_space", "GoalWaypointEnv",
           "GoalConditionedPolicy"]

GOAL_COMPONENTS = (("position", 3), ("rot6d", 6), ("fingers", 2), ("joint_speed", 1))
"""The parts of an achieved or desired goal, in order: position (m, base frame), rotation (rot6d),
each finger's distance from the centre in units of ``GRIPPER_OPEN / 2`` (0 closed, 1 fully open) and
the arm's joint speed (rad/s; 0 in every desired goal)."""

GOAL_SIZE = sum(n for _, n in GOAL_COMPONENTS)
SPEED_INDEX = GOAL_SIZE - 1
"""Index of the joint speed in a goal vector."""


def goal_layout() -> list[list[Any]]:
    """:data:`GOAL_COMPONENTS` as JSON (``[[name, size], ...]``): what a goal-conditioned model's meta records."""
    return [[name, n] for name, n in GOAL_COMPONENTS]

OBSERVATION_COMPONENTS = ("joint_pos", "joint_vel", "gripper_qpos")
"""The flat observation's components that make the goal dict's ``observation``."""

_REQUIRED = ("joint_vel", "eef_pos", "eef_rot6d", "gripper_qpos", "target_pos", "target_rot6d", "gripper_error")
_HALF_OPEN = GRIPPER_OPEN / 2
_FINGER_BOUND = 5.0  # goal units; the flat observation's clip bounds give at most 4
_SPEED_BOUND = 200.0  # rad/s; the flat observation's joint velocities are clipped to +-50 each


class GoalLayoutError(EnvConfigError):
    """The env's observation or reward cannot be read as goals (names what is missing)."""


def check_goal_layout(spec: ObservationSpec) -> None:
    """:class:`GoalLayoutError` unless ``spec`` has the components the goals are read from (the ``full``
    layout with ``rot6d`` targets: ``observation='full'``, ``orientation_repr='rot6d'``)."""
    missing = [name for name in (*OBSERVATION_COMPONENTS, *_REQUIRED) if name not in spec.names]
    if missing:
        raise GoalLayoutError(f"observation: goals need the 'full' layout with rot6d targets "
                              f"(observation='full', orientation_repr='rot6d'); missing {', '.join(missing)}")


def split_observation(flat: np.ndarray, spec: ObservationSpec) -> dict[str, np.ndarray]:
    """The goal dict of flat observation(s) ``flat`` (shape ``(..., spec.size)``), float32.

    The desired fingers come from the waypoint's opening, recovered exactly from the flat vector's
    ``gripper_error`` (the opening minus both fingers' distances, in full openings) and ``gripper_qpos``.
    """
    flat = np.asarray(flat, dtype=np.float32)
    s = spec.slices()
    fingers = np.abs(flat[..., s["gripper_qpos"]])  # full openings
    opening = flat[..., s["gripper_error"]][..., 0] + fingers.sum(axis=-1)  # the waypoint's, full openings
    v = flat[..., s["joint_vel"]].astype(np.float64)
    speed = np.sqrt(np.sum(v * v, axis=-1, keepdims=True))
    achieved = np.concatenate([flat[..., s["eef_pos"]], flat[..., s["eef_rot6d"]],
                               np.clip(2.0 * fingers, -_FINGER_BOUND, _FINGER_BOUND), speed], axis=-1)
    goal_fingers = np.clip(np.repeat(opening[..., None], 2, axis=-1), -_FINGER_BOUND, _FINGER_BOUND)
    desired = np.concatenate([flat[..., s["target_pos"]], flat[..., s["target_rot6d"]], goal_fingers,
                              np.zeros_like(speed)], axis=-1)
    observation = np.concatenate([flat[..., s[name]] for name in OBSERVATION_COMPONENTS], axis=-1)
    return {"observation": observation.astype(np.float32), "achieved_goal": achieved.astype(np.float32),
            "desired_goal": desired.astype(np.float32)}


def goal_errors(achieved: np.ndarray, desired: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Position (m), orientation (rad) and gripper (m, both fingers) errors between goals, vectorised
    (the joint speed is the achieved goal's own: :func:`goal_reward`).

    The gripper error is :func:`~at_suite.rewards.gripper_error`'s: each finger's distance from half the
    opening, summed. The angle is ``2 asin(|R_a - R_d|_F / sqrt 8)``, exact for rotation matrices and
    precise near zero (where ``acos`` of the trace loses half the digits).
    """
    a = np.asarray(achieved, dtype=np.float64)
    d = np.asarray(desired, dtype=np.float64)
    position = np.linalg.norm(a[..., 0:3] - d[..., 0:3], axis=-1)
    diff = geo.rot6d_to_mat(a[..., 3:9]) - geo.rot6d_to_mat(d[..., 3:9])
    chord = np.sqrt(np.sum(diff * diff, axis=(-2, -1))) / np.sqrt(8.0)
    orientation = 2.0 * np.arcsin(np.clip(chord, 0.0, 1.0))
    gripper = _HALF_OPEN * np.sum(np.abs(a[..., 9:11] - d[..., 9:11]), axis=-1)
    return position, orientation, gripper


def goal_reward(achieved: np.ndarray, desired: np.ndarray, config: RewardConfig,
                effort: float | np.ndarray = 0.0, region: np.ndarray | None = None) -> np.ndarray | float:
    """The waypoint reward (:func:`~at_suite.rewards.waypoint_reward`, no reached credit) of reaching
    ``achieved`` when ``desired`` is asked for, with the step's action ``effort``
    (:func:`~at_suite.rewards.action_effort`, for the action cost) and, with
    ``config.success_at_tolerance``, the waypoint's tolerances ``region`` (shape ``(..., 3)``: position,
    orientation, gripper); vectorised over leading dimensions.
    The settle term reads the achieved joint speed (every goal asks for 0)."""
    position, orientation, gripper = goal_errors(achieved, desired)
    speed = np.asarray(achieved, dtype=np.float64)[..., SPEED_INDEX]
    bounds = None
    if region is not None:
        r = np.asarray(region, dtype=np.float64)
        bounds = (r[..., 0], r[..., 1], r[..., 2])
    return waypoint_reward(position, gripper, orientation, config, reached=0, joint_speed=speed,
                           effort=effort, region=bounds).total


def info_effort(info: Any, config: RewardConfig, n: int | None = None) -> float | np.ndarray:
    """The action effort a step's ``info`` reports (``info["action_effort"]``; one dict's effort is charged
    to every goal it comes with), or each of a sequence of infos (an array of ``n``, one per goal); 0 while
    ``config`` has no action cost. :class:`GoalLayoutError` when the
    cost is on and an info lacks it."""
    if not config.action_weight:
        return 0.0
    one = isinstance(info, dict)
    try:
        efforts = [float(i["action_effort"]) for i in ([info] if one else info)]
    except (KeyError, TypeError):  # no info, or one without the effort
        raise GoalLayoutError("compute_reward: reward.action_weight > 0 charges the step's action; pass the "
                              "step's info (with 'action_effort') as info") from None
    if one:
        return efforts[0]
    if n is not None and len(efforts) != n:
        raise GoalLayoutError(f"compute_reward: {len(efforts)} infos for {n} goals")
    return np.asarray(efforts, dtype=np.float64)


def info_region(info: Any, config: RewardConfig, n: int | None = None) -> np.ndarray | None:
    """The success region a step's ``info`` reports (``info["success_region"]``, shape ``(3,)``), or each
    of a sequence of infos (shape ``(n, 3)``); None unless ``config.success_at_tolerance``.
    :class:`GoalLayoutError` when it is on and an info lacks it."""
    if not config.success_at_tolerance:
        return None
    one = isinstance(info, dict)
    try:
        regions = np.asarray([np.asarray(i["success_region"], dtype=np.float64) for i in ([info] if one else info)])
    except (KeyError, TypeError, ValueError):
        raise GoalLayoutError("compute_reward: reward.success_at_tolerance reads the waypoint's tolerances; pass "
                              "the step's info (with 'success_region', 3 numbers) as info") from None
    if regions.ndim != 2 or regions.shape[1] != 3:
        raise GoalLayoutError(f"compute_reward: info['success_region'] must hold 3 tolerances, got shape "
                              f"{regions.shape[1:]}")
    if one:
        return regions[0]
    if n is not None and len(regions) != n:
        raise GoalLayoutError(f"compute_reward: {len(regions)} infos for {n} goals")
    return regions


def goal_observation_space(spec: ObservationSpec) -> spaces.Dict:
    """The goal dict's space for a flat layout ``spec`` (keys sorted, as gymnasium sorts a dict's)."""
    check_goal_layout(spec)
    low = np.concatenate([np.full(n, spec.component_bounds(name)[0]) for name, n in spec.components
                          if name in OBSERVATION_COMPONENTS]).astype(np.float32)
    high = np.concatenate([np.full(n, spec.component_bounds(name)[1]) for name, n in spec.components
                           if name in OBSERVATION_COMPONENTS]).astype(np.float32)
    bound = {"position": OBS_BOUNDS["eef_pos"], "rot6d": OBS_BOUNDS["eef_rot6d"],
             "fingers": (-_FINGER_BOUND, _FINGER_BOUND), "joint_speed": (0.0, _SPEED_BOUND)}
    g_low = np.concatenate([np.full(n, bound[name][0]) for name, n in GOAL_COMPONENTS]).astype(np.float32)
    g_high = np.concatenate([np.full(n, bound[name][1]) for name, n in GOAL_COMPONENTS]).astype(np.float32)
    return spaces.Dict({"observation": spaces.Box(low, high, dtype=np.float32),
                        "achieved_goal": spaces.Box(g_low, g_high, dtype=np.float32),
                        "desired_goal": spaces.Box(g_low.copy(), g_high.copy(), dtype=np.float32)})


class GoalWaypointEnv(gymnasium.Wrapper):
    """A waypoint env's gymnasium adapter as a goal-conditioned env (see the module docstring).

    ``env``: a :class:`~.gymnasium_env.GymnasiumEnv` of a waypoint env whose observation is the ``full``
    layout with rot6d targets and whose reward has ``reached_credit = 0``; :class:`GoalLayoutError`
    otherwise. ``goal_episodes``: each waypoint an episode (True, the default) or each simulation episode
    one (False; the desired goal then changes inside an episode when a waypoint is reached).

    The reward of a step is :meth:`compute_reward` of the goal reached after it and the goal asked for
    during it. ``info["is_success"]``: the goal of the step was reached (the sequencer's test: within
    the waypoint's tolerances, arm settled); with ``goal_episodes=False``, the simulation episode's success.
    ``info["task_success"]`` is the simulation episode's success either way.
    """

    def __init__(self, env: GymnasiumEnv, goal_episodes: bool = True) -> None:
        super().__init__(env)
        from .manipulation.waypoint import WaypointEnv

        inner = env.robosuite_env
        if not isinstance(inner, WaypointEnv):
            raise GoalLayoutError(f"env: goals are waypoints; {type(inner).__name__} is not a waypoint env")
        if inner.reward_config.reached_credit != 0:
            raise GoalLayoutError(f"reward.reached_credit: a goal's reward cannot count reached waypoints; "
                                  f"set reached_credit: 0 (got {inner.reward_config.reached_credit})")
        if not isinstance(goal_episodes, bool):
            raise GoalLayoutError(f"goal_episodes: expected true or false, got {goal_episodes!r}")
        self.spec_flat: ObservationSpec = env.observation_spec
        self.observation_space = goal_observation_space(self.spec_flat)
        self.reward_config: RewardConfig = inner.reward_config
        self.goal_episodes = goal_episodes
        self._obs: dict[str, np.ndarray] | None = None
        self._continue = False

    def compute_reward(self, achieved_goal: np.ndarray, desired_goal: np.ndarray, info: Any = None) -> np.ndarray:
        """:func:`goal_reward` under this env's reward config (the signature gymnasium-robotics and
        stable-baselines3's ``HerReplayBuffer`` call). With an action cost, ``info`` is the step's info
        (or a sequence of them, one per goal): the effort it reports is charged (:func:`info_effort`);
        with ``success_at_tolerance`` its ``success_region`` is the region (:func:`info_region`)."""
        n = None if np.ndim(achieved_goal) < 2 else int(np.prod(np.shape(achieved_goal)[:-1]))
        lead = np.shape(achieved_goal)[:-1]
        effort = info_effort(info, self.reward_config, n)
        if n is not None and np.ndim(effort):
            effort = np.reshape(effort, lead)
        region = info_region(info, self.reward_config, n)
        if n is not None and region is not None and region.ndim == 2:
            region = np.reshape(region, (*lead, 3))
        return np.asarray(goal_reward(achieved_goal, desired_goal, self.reward_config, effort, region),
                          dtype=np.float64)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        if seed is None and options is None and self._continue and self._obs is not None:
            self._continue = False
            inner = self.env.unwrapped.robosuite_env
            return {k: v.copy() for k, v in self._obs.items()}, {**inner.reset_info(), "is_success": False,
                                                                  "continued": True}
        self._continue = False
        flat, info = self.env.reset(seed=seed, options=options)
        self._obs = split_observation(flat, self.spec_flat)
        return {k: v.copy() for k, v in self._obs.items()}, {**info, "continued": False}

    def step(self, action: np.ndarray):
        asked = self._obs["desired_goal"]
        reached_before = self.env.unwrapped.robosuite_env.sequencer.reached
        flat, _, terminated, truncated, info = self.env.step(action)
        obs = split_observation(flat, self.spec_flat)
        self._obs = obs
        reward = float(self.compute_reward(obs["achieved_goal"], asked, info))
        reached = info["waypoints_reached"] > reached_before
        info = {**info, "task_success": info["is_success"]}
        if not self.goal_episodes:
            return {k: v.copy() for k, v in obs.items()}, reward, terminated, truncated, info
        info["is_success"] = bool(reached)
        out = {k: v.copy() for k, v in obs.items()}
        if reached:
            out["desired_goal"] = asked.copy()
            sequence_over = info.get("sequencer_done", False) or terminated or truncated
            self._continue = not sequence_over
            return out, reward, terminated, True, info
        return out, reward, terminated, truncated, info


class GoalConditionedPolicy:
    """A policy trained on the goal dict, run on the flat waypoint observation: ``predict`` splits the
    flat observation(s) (:func:`split_observation`) and calls the goal policy's ``predict``."""

    def __init__(self, policy: Any, spec: ObservationSpec) -> None:
        check_goal_layout(spec)
        self.policy, self.spec = policy, spec

    def predict(self, observation: np.ndarray, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        return self.policy.predict(split_observation(observation, self.spec), state, episode_start, deterministic)

    def __getattr__(self, name: str) -> Any:  # algorithm, path, action_space... of the wrapped policy
        if name in ("policy", "spec"):
            raise AttributeError(name)
        return getattr(self.policy, name)
