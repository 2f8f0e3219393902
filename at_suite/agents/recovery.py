"""Recovery RL on the servo: the servo acts until it stalls at a joint limit, then a learned policy acts.

The servo (:class:`~.servo.ServoPolicy`) fails WaypointReach only by stalling with an arm joint on its
limit (docs/results.md). A recovery agent keeps the servo wherever it works and hands the episode to
a learned policy once the servo has stalled:

* :func:`stall_step` (pure): the first step at which some arm joint has been within ``margin`` rad of
  a limit for ``steps`` consecutive steps. :class:`StallDetector` is the same test, one step at a time.
* :func:`find_stalls`: the servo's stalls on a set of episodes (seed and step), the training starts.
* :class:`StallStartEnv` (training): each episode starts at one of those stalls. It resets the env
  with the stall's seed and replays the servo up to the stall, so the learner only sees the states
  where the servo failed or nearly failed.
* :class:`RecoveryPolicy` (running): the servo, then the learned policy from the detector's firing to
  the episode's end (``until: episode``), or until the stalled waypoint is reached (``until:
  waypoint``), after which the servo acts again and the detector watches for the next stall.

The learner is ordinary SAC (with goal relabelling when the config asks for it), or a residual learner
(:mod:`.residual`: after the stall the servo still acts, plus the learned correction). Its actor's
update comes from the env's reward alone; the servo chooses where its episodes start (and, with a
residual, is what the correction corrects). The model's meta records ``recovery`` (the
:class:`StallTest`: the detector and the arm's joint limits); :func:`~.policies.load_policy` reads it
and wraps the network in :class:`RecoveryPolicy`.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import gymnasium
import numpy as np

from ..checks import in_interval, integer
from ..errors import ConfigError

UNTIL = ("episode", "waypoint")
"""How long the learned policy acts after a stall: to the episode's end, or until the stalled waypoint is reached."""

__all__ = ["UNTIL", "RecoveryConfig", "Stall", "StallTest", "StallDetector", "StallStartEnv", "RecoveryPolicy",
           "stall_step", "find_stalls", "arm_joint_limits"]


@dataclass(frozen=True)
class RecoveryConfig:
    """Recovery RL's options (``recovery`` in a training config).

    :param episodes: servo episodes searched for stalls before training (0: off). They use training
        seeds (from the run's training seed range), never evaluation ones.
    :param margin: rad from a joint limit that counts as at the limit.
    :param steps: consecutive steps at a limit that make a stall.
    :param until: ``episode``: the learned policy acts from the stall to the episode's end; ``waypoint``:
        until the stalled waypoint is reached. A training episode then ends there, its last step
        carrying the servo's discounted return over the rest of the episode (:class:`StallStartEnv`).
    """

    episodes: int = 0
    margin: float = 0.01
    steps: int = 10
    until: str = "episode"

    def __post_init__(self) -> None:
        object.__setattr__(self, "episodes", integer("recovery.episodes", self.episodes, ConfigError, 0))
        object.__setattr__(self, "margin", in_interval("recovery.margin", self.margin, ConfigError, 0.0, 1.0,
                                                       low_open=True))
        object.__setattr__(self, "steps", integer("recovery.steps", self.steps, ConfigError, 1))
        _check_until(self.until)

    @property
    def active(self) -> bool:
        return self.episodes > 0

    def to_dict(self) -> dict[str, Any]:
        """The fields (``until`` only when it is not ``episode``, so earlier records read as before)."""
        d: dict[str, Any] = {"episodes": self.episodes, "margin": float(self.margin), "steps": self.steps}
        if self.until != "episode":
            d["until"] = self.until
        return d


def _check_until(until: Any) -> None:
    if until not in UNTIL:
        raise ConfigError(f"recovery.until: expected one of {', '.join(map(repr, UNTIL))}, got {until!r}")


@dataclass(frozen=True)
class Stall:
    """Where the servo stalled: the episode's reset seed and the step (actions taken) at the stall.
    ``decided``: every waypoint was reached before it, so the episode's success is decided there
    (:func:`find_stalls` sets it; a run's saved pool holds only undecided stalls)."""

    seed: int
    step: int
    decided: bool = False


def arm_joint_limits(env: Any) -> tuple[np.ndarray, np.ndarray]:
    """``(lower, upper)`` of a waypoint env's arm joints (rad); ``env`` is the gymnasium adapter."""
    solver = env.unwrapped.robosuite_env.make_posture_solver(restarts=0)
    return np.asarray(solver.lower, dtype=float).copy(), np.asarray(solver.upper, dtype=float).copy()


def _at_limit(joint_pos: np.ndarray, lower: np.ndarray, upper: np.ndarray, margin: float) -> np.ndarray:
    q = np.asarray(joint_pos, dtype=float)
    return np.any(np.minimum(q - lower, upper - q) < margin, axis=-1)


@dataclass(frozen=True)
class StallTest:
    """The stall test of one arm: its joint limits (rad) and :func:`stall_step`'s ``margin`` and ``steps``.
    :class:`~at_suite.errors.ConfigError` names the field that is wrong."""

    lower: tuple[float, ...]
    upper: tuple[float, ...]
    margin: float = 0.01
    steps: int = 10
    until: str = "episode"
    """:class:`RecoveryConfig`'s ``until``: how long the learned policy acts after a stall."""

    def __post_init__(self) -> None:
        _check_until(self.until)
        try:
            lower, upper = (tuple(float(x) for x in v) for v in (self.lower, self.upper))
        except (TypeError, ValueError):
            raise ConfigError(f"recovery.lower/upper: expected lists of numbers, got {self.lower!r} and "
                              f"{self.upper!r}") from None
        if not lower or len(lower) != len(upper) or any(not lo < hi for lo, hi in zip(lower, upper)):
            raise ConfigError(f"recovery.lower/upper: expected two equal-length lists with lower < upper, got "
                              f"{list(lower)} and {list(upper)}")
        object.__setattr__(self, "lower", lower)
        object.__setattr__(self, "upper", upper)
        object.__setattr__(self, "margin", in_interval("recovery.margin", self.margin, ConfigError, 0.0, 1.0,
                                                       low_open=True))
        object.__setattr__(self, "steps", integer("recovery.steps", self.steps, ConfigError, 1))

    @classmethod
    def of_env(cls, env: Any, margin: float = 0.01, steps: int = 10, until: str = "episode") -> StallTest:
        """The test for the arm of ``env`` (a waypoint env's gymnasium adapter)."""
        lower, upper = arm_joint_limits(env)
        return cls(tuple(lower), tuple(upper), margin, steps, until)

    def to_dict(self) -> dict[str, Any]:
        d = {"margin": self.margin, "steps": self.steps, "lower": list(self.lower), "upper": list(self.upper)}
        if self.until != "episode":
            d["until"] = self.until
        return d


class StallDetector:
    """The stall test, online: :meth:`update` with each observation's joint positions; it returns True
    from the stall on (it latches until :meth:`reset`). :func:`stall_step` runs it over a trajectory."""

    def __init__(self, test: StallTest) -> None:
        self.test = test
        self._lower, self._upper = np.asarray(test.lower), np.asarray(test.upper)
        self.reset()

    def reset(self) -> None:
        self._run = 0
        self.fired = False

    def update(self, joint_pos: np.ndarray) -> bool:
        if not self.fired:
            at = _at_limit(joint_pos, self._lower, self._upper, self.test.margin)
            self._run = self._run + 1 if at else 0
            self.fired = self._run >= self.test.steps
        return self.fired


def stall_step(joint_pos: np.ndarray, lower: Sequence[float], upper: Sequence[float], margin: float,
               steps: int) -> int | None:
    """The first index ``t`` of a joint trajectory ``joint_pos`` (T, n) at which some joint has been
    within ``margin`` of ``lower``/``upper`` at ``t`` and at the ``steps - 1`` indices before it
    (None: never): :class:`StallDetector` run over the trajectory. Pure; :class:`StallTest` checks the
    arguments (:class:`~at_suite.errors.ConfigError` naming the field)."""
    detector = StallDetector(StallTest(tuple(lower), tuple(upper), margin, steps))
    for t, q in enumerate(np.atleast_2d(joint_pos)):
        if detector.update(q):
            return t
    return None


def _joint_slice(observation_spec) -> slice:
    slices = observation_spec.slices()
    if "joint_pos" not in slices:
        raise ConfigError(f"observation: a stall detector reads 'joint_pos', layout has {list(observation_spec.names)}")
    return slices["joint_pos"]


def _servo_action(servo: Any, obs: np.ndarray) -> np.ndarray:
    """The servo's action as a running policy sends it (float32, as evaluation and the learners do): the
    adapter's float64 copy of a float64 action differs in the last bits, which a rollout amplifies."""
    return servo.action(obs).astype(np.float32)


def _servo_until_stall(env: Any, servo: Any, detector: StallDetector, seed: int, stop_at: int | None = None):
    """Reset ``env`` with ``seed`` and run the servo until ``detector`` fires (or ``stop_at`` actions, or
    the episode's end). ``(observation, its info, actions taken, fired, episode over)``: the info is
    the last step's (the reset's when none was taken)."""
    joints = _joint_slice(env.observation_spec)
    obs, info = env.reset(seed=seed)
    detector.reset()
    step, over = 0, False
    while not detector.update(obs[joints]) and not over and (stop_at is None or step < stop_at):
        obs, _, terminated, truncated, info = env.step(_servo_action(servo, obs))
        step += 1
        over = terminated or truncated
    return obs, info, step, detector.fired, over


def find_stalls(env: Any, seeds: Iterable[int], margin: float = 0.01, steps: int = 10,
                progress: Callable[[int], None] | None = None, open_only: bool = False) -> list[Stall]:
    """The servo's stalls (:func:`stall_step`) on ``env`` (a waypoint env's gymnasium adapter), one
    episode per seed; episodes without a stall give none. Each stall says whether it is ``decided``;
    ``open_only`` leaves the decided ones out. ``progress(1)`` after each episode."""
    from .servo import ServoPolicy

    servo = ServoPolicy(env.observation_spec)
    detector = StallDetector(StallTest.of_env(env, margin, steps))
    out = []
    for seed in seeds:
        _, info, step, fired, over = _servo_until_stall(env, servo, detector, int(seed))
        decided = info["waypoints_reached"] >= info["n_waypoints"]
        if fired and not over and not (open_only and decided):
            out.append(Stall(int(seed), step, bool(decided)))
        if progress is not None:
            progress(1)
    return out


class StallStartEnv(gymnasium.Wrapper):
    """``env`` (a waypoint env's gymnasium adapter) with every episode started at one of ``stalls``.

    ``reset(seed=s)`` seeds the choice of stall; the stall's own seed resets ``env`` and the servo is
    replayed to the stall's step (a deterministic replay: the servo and the simulation are). The
    reset's info is the replay's last step's, with ``stall_seed`` and ``stall_step``. Steps then pass
    through unchanged; the episode ends where ``env``'s would (its horizon counts the replayed steps).

    With ``until="waypoint"`` it also ends when the stalled waypoint is reached, as the agent hands back
    to the servo there: the servo runs the rest of the episode inside that step, and the step returns
    its reward plus the servo's rewards from there, discounted as the learner discounts them:
    ``gamma`` per decision of ``hold`` env steps (a residual's hold; the rest of the current decision
    undiscounted, as :class:`~.residual.ResidualEnv` sums it). The step is ``terminated``, with
    ``info["recovered"]`` (``info["servo_steps"]``: the steps the servo took). So the learner's target
    at the hand-back is the servo's return to the episode's end (its horizon included), not
    bootstrapped from a state it never trains on. Later stalls in that rest are the servo's own (the
    running agent would take over again).
    """

    def __init__(self, env: Any, stalls: Sequence[Stall], margin: float = 0.01, steps: int = 10,
                 until: str = "episode", gamma: float = 0.99, hold: int = 1) -> None:
        super().__init__(env)
        from .servo import ServoPolicy

        if not stalls:
            raise ConfigError("recovery: no servo stalls to start episodes from; search more episodes "
                              "(recovery.episodes)")
        self.stalls = tuple(stalls)
        self.observation_spec = env.observation_spec
        self._servo = ServoPolicy(env.observation_spec)
        self._detector = StallDetector(StallTest.of_env(env, margin, steps))
        self._rng = np.random.default_rng()
        _check_until(until)
        self.until = until
        self.gamma = in_interval("gamma", gamma, ConfigError, 0.0, 1.0)
        self.hold = integer("residual.hold", hold, ConfigError, 1)
        self._reached_at_start: int | None = None
        self._steps = 0

    @property
    def robosuite_env(self):
        return self.env.unwrapped.robosuite_env

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        if seed is not None:
            self._rng = np.random.default_rng(seed)
        stall = self.stalls[int(self._rng.integers(len(self.stalls)))]
        obs, info, step, fired, over = _servo_until_stall(self.env, self._servo, self._detector, stall.seed,
                                                          stop_at=stall.step)
        if over or step != stall.step or not fired:
            raise RuntimeError(f"StallStartEnv: replaying seed {stall.seed} did not stall at step {stall.step} "
                               f"(stopped at {step}, stalled: {fired}); the env differs from the one searched")
        info = {**info, "stall_seed": stall.seed, "stall_step": stall.step}
        self._reached_at_start = int(info["waypoints_reached"])
        self._steps = 0
        return obs, info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        self._steps += 1
        if self.until != "waypoint" or int(info["waypoints_reached"]) <= self._reached_at_start:
            return obs, reward, terminated, truncated, info
        done, n, last = terminated or truncated, 0, info
        in_decision = (self._steps - 1) % self.hold + 1  # env steps of the current decision, this one included
        total = float(reward)
        while not done:
            obs, r, term, trunc, last = self.env.step(_servo_action(self._servo, obs))
            total += self.gamma ** ((in_decision + n) // self.hold) * float(r)
            n += 1
            done = term or trunc
        info = {**last, "recovered": True, "servo_steps": n}
        return obs, total, True, False, info


@dataclass
class RecoveryPolicy:
    """The servo until a :class:`StallDetector` fires, then ``model`` (anything with sb3's ``predict``
    on the flat observation): to the episode's end, or with ``test.until == "waypoint"`` until the
    stalled waypoint is reached (the ``progress`` observation changes), and then the servo again, the
    detector watching for the next stall. One observation at a time; call :meth:`start_episode` after
    each reset (the evaluation loop does), or pass ``episode_start=True``."""

    model: Any
    observation_spec: Any
    test: StallTest

    def __post_init__(self) -> None:
        from .servo import ServoPolicy

        self._servo = ServoPolicy(self.observation_spec)
        self._joints = _joint_slice(self.observation_spec)
        if self._joints.stop - self._joints.start != len(self.test.lower):
            raise ConfigError(f"recovery: the stall test has {len(self.test.lower)} joint limits, the observation "
                              f"{self._joints.stop - self._joints.start} joints")
        self._detector = StallDetector(self.test)
        self._progress = self.observation_spec.slices().get("progress")
        if self.test.until == "waypoint" and self._progress is None:
            raise ConfigError("recovery.until: 'waypoint' reads 'progress' from the observation, which has none")
        self._progress_at_stall: float | None = None

    @property
    def took_over(self) -> bool:
        """Whether the learned policy acts (the detector fired this episode)."""
        return self._detector.fired

    def start_at_stall(self) -> None:
        """Start an episode at a stall (a :class:`StallStartEnv` reset): the learned policy acts from the next
        call, as it would after the detector fired there."""
        self.start_episode()
        self._detector.fired = True

    def start_episode(self) -> None:
        self._detector.reset()
        self._progress_at_stall = None
        inner = getattr(self.model, "start_episode", None)  # a held residual's correction
        if inner is not None:
            inner()

    def predict(self, observation, state: Any = None, episode_start: Any = None, deterministic: bool = True):
        """stable-baselines3-style ``predict`` for one observation: ``(action, state)``."""
        if np.ndim(observation) != 1:
            raise ValueError(f"RecoveryPolicy: takes one observation at a time, got shape {np.shape(observation)}")
        if episode_start is not None and np.any(episode_start):
            self.start_episode()
        observation = np.asarray(observation)
        if self._detector.fired and self.test.until == "waypoint" and self._progress_at_stall is not None and \
                float(observation[self._progress][0]) != self._progress_at_stall:  # the stalled waypoint reached
            self.start_episode()
        if self._detector.update(observation[self._joints]):
            if self._progress_at_stall is None and self._progress is not None:  # the first call after the stall
                self._progress_at_stall = float(observation[self._progress][0])
            return self.model.predict(observation, state, episode_start, deterministic)
        return _servo_action(self._servo, observation), state
