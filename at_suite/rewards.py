"""Tanh-shaped waypoint rewards: pure, vectorised, no simulator.

Each term is ``weight * (1 - tanh(scale * error))``. The defaults are the seed paper's working
reward (its Eq. 11), ``0.25 (1 - tanh(75 e_grip)) + (1 - tanh(10 e_pos))``, plus an orientation term
``w_ori (1 - tanh(gamma theta))``. The paper's first attempt (Eq. 10, equal weights halved, beta = 20)
is :meth:`RewardConfig.paper_eq10`.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields
from typing import Any

import numpy as np

from .errors import ConfigError

__all__ = ["tanh_reward", "gripper_error", "action_effort", "RewardConfig", "RewardTerms", "waypoint_reward",
           "in_success_region"]


def tanh_reward(error: float | np.ndarray, scale: float) -> float | np.ndarray:
    """``1 - tanh(scale * error)``: 1 at zero error, falling towards 0; ``error`` must be >= 0."""
    return 1.0 - np.tanh(scale * np.asarray(error, dtype=float))


def gripper_error(finger_qpos: np.ndarray, goal_opening: float | np.ndarray) -> float | np.ndarray:
    """Error between the finger opening and the goal, using both fingers.

    ``finger_qpos`` holds the two finger joint positions (``...x2``, Panda convention: left finger
    positive, right finger negative when opening). Each finger should sit at half the goal opening
    from the centre; the error is the sum of both fingers' deviations (metres).
    """
    q = np.asarray(finger_qpos, dtype=float)
    if q.shape == (2,) and isinstance(goal_opening, (float, int)):  # one state: the same operations on floats
        left, right = q.tolist()
        half = 0.5 * float(goal_opening)
        return np.float64(abs(abs(left) - half) + abs(abs(right) - half))
    half = 0.5 * np.asarray(goal_opening, dtype=float)
    return np.abs(np.abs(q[..., 0]) - half) + np.abs(np.abs(q[..., 1]) - half)


def action_effort(arm_action: np.ndarray) -> float | np.ndarray:
    """The mean over the last axis of the squared arm action, each component clipped to [-1, 1] (the
    controller's input range): 0 for a zero action, 1 for a saturated one. Vectorised over leading axes."""
    a = np.clip(np.asarray(arm_action, dtype=np.float64), -1.0, 1.0)
    effort = np.mean(a * a, axis=-1)
    return float(effort) if np.ndim(effort) == 0 else effort


@dataclass(frozen=True)
class RewardConfig:
    """Scales and weights of the terms; a weight of 0 removes a term.

    Position and orientation may each add a *coarse* tanh term (a small scale): ``1 - tanh(10 e)`` is
    flat beyond ~30 cm and ``1 - tanh(5 theta)`` beyond ~35 deg, so far from the goal a policy sees
    no slope; a coarse term keeps one there. Off by default (weight 0).

    ``settle``: ``settle_weight (1 - tanh(settle_scale * joint_speed))``, the arm's joint speed (rad/s,
    the norm over the arm's joints) at the end of the step. The sequencer counts a waypoint reached only
    with the arm settled; without this term nothing in the reward tells a learner to stop at the goal,
    and a policy that dithers around it (an oscillation of a few mm) scores as well as one that holds
    still. Off by default (weight 0). ``settle_gate_scale`` > 0 multiplies it by ``1 - tanh(settle_gate_scale
    * position_error)``: stillness then pays near the goal only. Ungated (0, the default), a learner that
    stalls a few cm away collects the whole settle term there.

    ``reached_credit``: in a multi-waypoint episode each waypoint already reached adds
    ``reached_credit * max_reward`` per step. Without it, reaching a waypoint *lowers* the reward (the
    next target is farther away), so a learner is taught to hover just outside the tolerance; with it
    (1, the default) advancing never costs reward and finishing pays the most.

    ``success_bonus``: paid per step while the state is in the success region, errors within
    ``success_position`` (m), ``success_orientation`` (rad) and ``success_gripper`` (m) and the joint
    speed at the end of the step under ``success_speed`` (rad/s). It stands in for the sequencer's
    reaching test (tolerances, joint motion over the step under the settle tolerance) as a function of
    the state alone, so a goal-relabelled reward pays it too; the two can differ for an arm that is
    slowing down. The defaults are WaypointReach's default tolerances and its settle tolerance (0.005
    rad per step) at 20 control steps per second. The region is one for all waypoints unless
    ``success_at_tolerance`` is true: then it is each waypoint's own position, orientation and gripper
    tolerances (those its sequencer checks; a quantity the waypoint does not check is unbounded), given
    to the reward as ``region``, and only ``success_speed`` is read from here. Off by default (0).

    ``action_weight``: a cost ``action_weight * effort`` per step, ``effort`` the step's
    :func:`action_effort` (the mean squared arm action; the gripper's action is not charged). It is a
    function of the action alone, so a relabelled transition keeps it: the env reports the effort in
    ``info["action_effort"]`` (while the cost is on) and a goal-relabelling buffer keeps it with the
    transition. Off by default (0).
    """

    position_scale: float = 10.0
    position_weight: float = 1.0
    gripper_scale: float = 75.0
    gripper_weight: float = 0.25
    orientation_scale: float = 5.0
    orientation_weight: float = 0.5
    position_coarse_scale: float = 2.0
    position_coarse_weight: float = 0.0
    orientation_coarse_scale: float = 1.0
    orientation_coarse_weight: float = 0.0
    settle_scale: float = 5.0
    settle_weight: float = 0.0
    settle_gate_scale: float = 0.0
    reached_credit: float = 1.0
    success_bonus: float = 0.0
    success_position: float = 0.02
    success_orientation: float = float(np.deg2rad(5.0))
    success_gripper: float = 0.01
    success_speed: float = 0.1
    action_weight: float = 0.0
    success_at_tolerance: bool = False
    """The success region is the current waypoint's tolerances (``region`` of :func:`waypoint_reward`),
    not ``success_position`` / ``success_orientation`` / ``success_gripper``."""

    def __post_init__(self) -> None:
        if not isinstance(self.success_at_tolerance, (bool, np.bool_)):
            raise ConfigError(f"reward.success_at_tolerance: expected true or false, got {self.success_at_tolerance!r}")
        object.__setattr__(self, "success_at_tolerance", bool(self.success_at_tolerance))
        for f in fields(self):
            if f.name == "success_at_tolerance":
                continue
            value = getattr(self, f.name)
            if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)) \
                    or not np.isfinite(value):
                raise ConfigError(f"reward.{f.name}: expected a finite number, got {value!r}")
            if value < 0:
                raise ConfigError(f"reward.{f.name}: must be >= 0, got {value}")

    @property
    def max_reward(self) -> float:
        """Per-step reward at zero error to the current waypoint and a zero action (the reached-waypoint
        credit excluded)."""
        return (self.position_weight + self.position_coarse_weight + self.gripper_weight
                + self.orientation_weight + self.orientation_coarse_weight + self.settle_weight + self.success_bonus)

    @classmethod
    def paper_eq10(cls) -> "RewardConfig":
        """The seed paper's first combined reward: ``((1 - tanh(75 e_g)) + (1 - tanh(20 e_p))) / 2``."""
        return cls(position_scale=20.0, position_weight=0.5, gripper_scale=75.0, gripper_weight=0.5,
                   orientation_weight=0.0)

    @classmethod
    def paper_eq11(cls) -> "RewardConfig":
        """The seed paper's working reward, without orientation."""
        return cls(orientation_weight=0.0)

    @classmethod
    def from_dict(cls, data: dict[str, Any] | None) -> "RewardConfig":
        """Build from a mapping; unknown keys are rejected with the key named."""
        data = dict(data or {})
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise ConfigError(f"reward.{unknown[0]}: unknown key (known: {', '.join(sorted(known))})")
        return cls(**data)

    def to_dict(self) -> dict[str, float | bool]:
        """The fields as a dict; the settle term's are left out while it is off at its default scale, and
        the success bonus's while it is off with its region at the defaults (so the records of configs
        without them are unchanged), the action cost's while it is off, and ``success_at_tolerance``
        while false."""
        d = asdict(self)
        if not self.success_at_tolerance:
            del d["success_at_tolerance"]
        if not self.settle_weight and self.settle_scale == RewardConfig.settle_scale:
            del d["settle_weight"], d["settle_scale"]
        if not self.settle_gate_scale:
            del d["settle_gate_scale"]
        if not self.success_bonus and all(getattr(self, k) == getattr(RewardConfig, k) for k in _SUCCESS_REGION):
            del d["success_bonus"]
            for k in _SUCCESS_REGION:
                del d[k]
        if not self.action_weight:
            del d["action_weight"]
        return d


_SUCCESS_REGION = ("success_position", "success_orientation", "success_gripper", "success_speed")


# A waypoint's success region for waypoint_reward: its (position, orientation, gripper) tolerances,
# floats or arrays shaped like the errors, inf where unchecked
Region = tuple


@dataclass(frozen=True)
class RewardTerms:
    """The total reward and each weighted component."""

    total: float | np.ndarray
    position: float | np.ndarray
    gripper: float | np.ndarray
    orientation: float | np.ndarray
    reached: float | np.ndarray = 0.0
    settle: float | np.ndarray = 0.0
    success: float | np.ndarray = 0.0
    action: float | np.ndarray = 0.0
    """The action cost, ``-action_weight * effort`` (<= 0)."""


def waypoint_reward(position_error: float | np.ndarray, gripper_err: float | np.ndarray,
                    orientation_error: float | np.ndarray, config: RewardConfig = RewardConfig(),
                    reached: int | np.ndarray = 0, joint_speed: float | np.ndarray = 0.0,
                    effort: float | np.ndarray = 0.0, region: Region | None = None) -> RewardTerms:
    """Weighted sum of tanh rewards for position (m), gripper (m) and orientation (rad) errors, and the
    arm's joint speed (rad/s; read only when ``config.settle_weight`` or ``config.success_bonus`` > 0);
    plus the success bonus inside the success region, less the action cost of ``effort``
    (:func:`action_effort`; read only when ``config.action_weight`` > 0). ``region``: the waypoint's
    position, orientation and gripper tolerances (each a float or an array like the errors), the success
    region when ``config.success_at_tolerance`` (:func:`in_success_region`).

    ``position`` and ``orientation`` in the result include their coarse terms; ``reached`` (the
    number of waypoints already reached) adds the credit term (see :class:`RewardConfig`).
    """
    if all(isinstance(v, (float, int))
           for v in (position_error, gripper_err, orientation_error, reached, joint_speed, effort)) \
            and (region is None or all(isinstance(v, (float, int)) for v in region)):
        return _waypoint_reward_one(float(position_error), float(gripper_err), float(orientation_error), config,
                                    float(reached), float(joint_speed), float(effort), region)
    pos = (config.position_weight * tanh_reward(position_error, config.position_scale)
           + config.position_coarse_weight * tanh_reward(position_error, config.position_coarse_scale))
    grip = config.gripper_weight * tanh_reward(gripper_err, config.gripper_scale)
    ori = (config.orientation_weight * tanh_reward(orientation_error, config.orientation_scale)
           + config.orientation_coarse_weight * tanh_reward(orientation_error, config.orientation_coarse_scale))
    credit = config.reached_credit * config.max_reward * np.asarray(reached, dtype=float)
    settle = config.settle_weight * tanh_reward(joint_speed, config.settle_scale) if config.settle_weight \
        else np.zeros_like(np.asarray(pos, dtype=float))
    if config.settle_weight and config.settle_gate_scale:
        settle = settle * tanh_reward(position_error, config.settle_gate_scale)
    success = config.success_bonus * np.asarray(in_success_region(
        np.asarray(position_error), np.asarray(orientation_error), np.asarray(gripper_err), np.asarray(joint_speed),
        config, region), dtype=float) if config.success_bonus else np.zeros_like(np.asarray(pos, dtype=float))
    cost = -config.action_weight * np.asarray(effort, dtype=float) if config.action_weight \
        else np.zeros_like(np.asarray(pos, dtype=float))
    total = pos + grip + ori + credit + settle + success + cost
    if np.ndim(total) == 0:
        return RewardTerms(float(total), float(pos), float(grip), float(ori), float(credit), float(settle),
                           float(success), float(cost))
    return RewardTerms(total, pos, grip, ori, credit, settle, success, cost)


def in_success_region(position_error: float | np.ndarray, orientation_error: float | np.ndarray,
                      gripper_err: float | np.ndarray, joint_speed: float | np.ndarray,
                      config: RewardConfig, region: Region | None = None) -> bool | np.ndarray:
    """Whether every error is within the success region and the joint speed under ``config``'s
    ``success_speed``: a bool for floats, a bool array for arrays (a NaN error is outside: every
    comparison is ``<=`` or ``<``, as in :meth:`~at_suite.sequencer.WaypointSequencer.within_tolerance`).
    The region is ``region`` (position, orientation, gripper; ``inf`` where unchecked) when
    ``config.success_at_tolerance``, else ``config``'s ``success_position`` / ``_orientation`` /
    ``_gripper``."""
    c = config
    if c.success_at_tolerance:
        if region is None:
            raise ConfigError("reward.success_at_tolerance: the success region is the waypoint's tolerances; "
                              "pass them as region")
        pos_tol, ori_tol, grip_tol = region
    else:
        pos_tol, ori_tol, grip_tol = c.success_position, c.success_orientation, c.success_gripper
    return ((position_error <= pos_tol) & (orientation_error <= ori_tol)
            & (gripper_err <= grip_tol) & (joint_speed < c.success_speed))


def _waypoint_reward_one(position_error: float, gripper_err: float, orientation_error: float, config: RewardConfig,
                         reached: float, joint_speed: float = 0.0, effort: float = 0.0,
                         region: Region | None = None) -> RewardTerms:
    """:func:`waypoint_reward` of one state: the same operations in the same order on floats, the five
    tanh in one ``np.tanh`` call (numpy's, elementwise the same as one value at a time)."""
    c = config
    t_pos, t_pos_coarse, t_grip, t_ori, t_ori_coarse = np.tanh(np.array([
        c.position_scale * position_error, c.position_coarse_scale * position_error, c.gripper_scale * gripper_err,
        c.orientation_scale * orientation_error, c.orientation_coarse_scale * orientation_error])).tolist()
    pos = c.position_weight * (1.0 - t_pos) + c.position_coarse_weight * (1.0 - t_pos_coarse)
    grip = c.gripper_weight * (1.0 - t_grip)
    ori = c.orientation_weight * (1.0 - t_ori) + c.orientation_coarse_weight * (1.0 - t_ori_coarse)
    credit = c.reached_credit * c.max_reward * reached
    if not c.settle_weight and not c.success_bonus and not c.action_weight:
        return RewardTerms(pos + grip + ori + credit, pos, grip, ori, credit)
    settle = 0.0
    if c.settle_weight:
        settle = c.settle_weight * (1.0 - float(np.tanh(c.settle_scale * joint_speed)))
        if c.settle_gate_scale:
            settle = settle * (1.0 - float(np.tanh(c.settle_gate_scale * position_error)))
    success = c.success_bonus if c.success_bonus and in_success_region(
        position_error, orientation_error, gripper_err, joint_speed, c, region) else 0.0
    cost = -c.action_weight * effort if c.action_weight else 0.0
    return RewardTerms(pos + grip + ori + credit + settle + success + cost, pos, grip, ori, credit, settle, success,
                       cost)
