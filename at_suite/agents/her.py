"""Hindsight experience replay for the waypoint task: stable-baselines3's ``HerReplayBuffer`` with the
relabelled rewards computed in the learner's own process.

sb3's buffer asks the first training env for ``compute_reward`` (``env_method``): an inter-process round
trip per batch with subprocess envs, and a wrong answer when the overlapped learner
(:mod:`.overlap`) samples while a worker is mid-step. :class:`GoalReplayBuffer` computes it here instead,
with :func:`at_suite.envs.goal.goal_reward` of the run's reward config: the same function the env
(:class:`~at_suite.envs.goal.GoalWaypointEnv`) pays its rewards with. A relabelled goal asks for a still
arm (joint speed 0), as every real goal does. With an action cost (``reward.action_weight``), the buffer keeps
each transition's action effort as the env reported it (``info["action_effort"]``): the cost is a
function of the action alone, the same whichever goal the transition is given. With a success region
at the waypoint's tolerances (``reward.success_at_tolerance``) it keeps each transition's
``info["success_region"]`` the same way: a relabelled goal is judged by the tolerances of the waypoint
the step was asked for.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from stable_baselines3 import HerReplayBuffer

from ..checks import integer, known_keys, mapping
from ..errors import ConfigError
from ..rewards import RewardConfig

__all__ = ["HerConfig", "her_config", "GoalReplayBuffer", "GOAL_STRATEGIES"]

GOAL_STRATEGIES = ("future", "final", "episode")
"""sb3's goal-selection strategies for relabelling."""


@dataclass(frozen=True)
class HerConfig:
    """Goal relabelling (``her`` in a training config).

    ``n_sampled_goal``: relabelled goals per real one (sb3's: a batch is ``n / (n + 1)`` relabelled);
    ``goal_selection_strategy``: where a relabelled goal comes from (``future``: a goal achieved later in
    the same goal episode); ``goal_episodes``: each waypoint its own episode
    (:class:`~at_suite.envs.goal.GoalWaypointEnv`).
    """

    n_sampled_goal: int = 4
    goal_selection_strategy: str = "future"
    goal_episodes: bool = True

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def her_config(value: Any) -> HerConfig | None:
    """``her`` of a config: false/absent (None), true (the defaults) or a mapping of :class:`HerConfig`'s
    fields; :class:`ConfigError` naming the key otherwise."""
    if value is None or value is False:
        return None
    if value is True:
        return HerConfig()
    if isinstance(value, HerConfig):
        return value
    d = mapping("her", value, ConfigError)
    known_keys("her.", d, {"n_sampled_goal", "goal_selection_strategy", "goal_episodes"}, ConfigError)
    n = integer("her.n_sampled_goal", d.get("n_sampled_goal", HerConfig.n_sampled_goal), ConfigError, 1)
    strategy = d.get("goal_selection_strategy", HerConfig.goal_selection_strategy)
    if strategy not in GOAL_STRATEGIES:
        raise ConfigError(f"her.goal_selection_strategy: expected one of {', '.join(map(repr, GOAL_STRATEGIES))}, "
                          f"got {strategy!r}")
    episodes = d.get("goal_episodes", HerConfig.goal_episodes)
    if not isinstance(episodes, bool):
        raise ConfigError(f"her.goal_episodes: expected true or false, got {episodes!r}")
    return HerConfig(n_sampled_goal=n, goal_selection_strategy=strategy, goal_episodes=episodes)


class _LocalRewards:
    """Stands in for the VecEnv that sb3's buffer calls ``env_method("compute_reward", ...)`` on."""

    def __init__(self, config: RewardConfig) -> None:
        self.config = config
        # each kept field's batch values (the action efforts, the success regions), set by the buffer
        # around each relabelling call and reset after it
        self.effort: float | np.ndarray
        self.region: np.ndarray | None
        for field in _KEPT_FIELDS:
            setattr(self, field.local, field.reset)

    def env_method(self, method_name: str, achieved_goal: np.ndarray, desired_goal: np.ndarray, infos: Any,
                   indices: Any = None) -> list[np.ndarray]:
        from ..envs.goal import goal_reward

        if method_name != "compute_reward":
            raise AttributeError(f"GoalReplayBuffer: only compute_reward is computed locally, not {method_name}")
        return [np.asarray(goal_reward(achieved_goal, desired_goal, self.config, self.effort, self.region),
                           dtype=np.float32)]


@dataclass(frozen=True)
class _KeptField:
    """A per-transition step-info value the buffer keeps beside each transition, because the relabelled
    reward needs it whatever goal the transition is given."""

    attribute: str
    """The buffer's array, ``(buffer_size, n_envs, *shape)`` (a pickled buffer's state key)."""
    info_key: str
    """Where the env's step info reports it."""
    shape: tuple[int, ...]
    """Its shape per transition (``()``: a number)."""
    local: str
    """The :class:`_LocalRewards` attribute it is handed to while a batch is relabelled."""
    reset: Any
    """That attribute's value between batches."""
    needed: Callable[[RewardConfig], bool]
    """Whether a reward config needs it kept."""
    why: str
    """What the reward does with it (the error when the info lacks it)."""


_KEPT_FIELDS = (
    _KeptField("efforts", "action_effort", (), "effort", 0.0, lambda c: bool(c.action_weight),
               "reward.action_weight > 0 charges each step's action"),
    _KeptField("regions", "success_region", (3,), "region", None, lambda c: bool(c.success_at_tolerance),
               "reward.success_at_tolerance judges each step by its waypoint's tolerances"),
)


class GoalReplayBuffer(HerReplayBuffer):
    """``HerReplayBuffer`` whose relabelled rewards are :func:`~at_suite.envs.goal.goal_reward` under
    ``reward`` (a :class:`~at_suite.rewards.RewardConfig`'s fields), computed in this process.

    ``env`` (which sb3 passes) is not called; the reward config is pickled with the buffer, so a resumed
    run relabels with the same reward. With an action cost, each transition's ``info["action_effort"]``
    (what the env charged) is kept beside it and charged again whatever goal it is given; with
    ``success_at_tolerance``, its ``info["success_region"]`` likewise (:data:`_KEPT_FIELDS`).
    """

    def __init__(self, *args: Any, reward: dict[str, Any] | None = None, **kwargs: Any) -> None:
        kwargs["env"] = None
        super().__init__(*args, **kwargs)
        self.reward = dict(reward or {})
        config = RewardConfig.from_dict(self.reward)
        for field in _KEPT_FIELDS:
            value = np.zeros((self.buffer_size, self.n_envs, *field.shape), dtype=np.float64) \
                if field.needed(config) else None
            setattr(self, field.attribute, value)
        self.env = _LocalRewards(config)

    def __setstate__(self, state: dict[str, Any]) -> None:
        super().__setstate__(state)
        self.env = _LocalRewards(RewardConfig.from_dict(self.reward))
        for field in _KEPT_FIELDS:
            if field.attribute not in state:  # pickled before the buffer kept it
                if field.needed(self.env.config):
                    raise ConfigError(f"GoalReplayBuffer: this pickled buffer's reward needs each transition's "
                                      f"{field.attribute}, which it did not keep; move it aside to resume with an "
                                      f"empty buffer")
                setattr(self, field.attribute, None)

    def add(self, obs: dict[str, np.ndarray], next_obs: dict[str, np.ndarray], action: np.ndarray,
            reward: np.ndarray, done: np.ndarray, infos: list[dict[str, Any]]) -> None:
        for field in _KEPT_FIELDS:
            kept = getattr(self, field.attribute)
            if kept is not None:
                try:
                    values = [float(info[field.info_key]) if not field.shape else info[field.info_key]
                              for info in infos]
                    kept[self.pos] = values
                except (KeyError, TypeError, ValueError):
                    raise ConfigError(f"GoalReplayBuffer: {field.why}; the env's step info must report "
                                      f"{field.info_key!r}") from None
        super().add(obs, next_obs, action, reward, done, infos)

    def set_env(self, env: Any) -> None:
        """Kept: the rewards never come from ``env``."""

    def _get_virtual_samples(self, batch_indices: np.ndarray, env_indices: np.ndarray, env: Any = None):
        local = self.env
        for field in _KEPT_FIELDS:
            kept = getattr(self, field.attribute)
            if kept is not None:
                setattr(local, field.local, kept[batch_indices, env_indices])
        try:
            return super()._get_virtual_samples(batch_indices, env_indices, env)
        finally:
            for field in _KEPT_FIELDS:
                setattr(local, field.local, field.reset)

    def _sample_goals(self, batch_indices: np.ndarray, env_indices: np.ndarray) -> np.ndarray:
        """sb3's relabelled goals (achieved goals of the same episode), asking for a still arm as every
        goal does: the joint speed of an achieved goal is not a goal."""
        from ..envs.goal import SPEED_INDEX

        goals = super()._sample_goals(batch_indices, env_indices)
        goals[..., SPEED_INDEX] = 0.0
        return goals
