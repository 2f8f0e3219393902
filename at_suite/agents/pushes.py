"""Push recovery: the servo, and a push learned from the env's return wherever the servo gets stuck.

The servo (:class:`~.servo.ServoPolicy`) fails WaypointReach only by stalling with an arm joint on its
limit (docs/results.md), and random held pushes escape about half of those failures, but which push
escapes depends on the stall (``benchmarks/recovery_stalls.py --pushes``). A push recovery agent
learns that choice as a one-decision problem (a contextual bandit), so nothing is bootstrapped:

* :class:`StuckTrigger` (online): the servo is *stuck* once the :class:`~.recovery.StallDetector` has
  fired and ``patience`` more steps pass without the stalled waypoint being reached (the servo reaches
  it by itself from most stalls that it recovers from within that time). Not after the last waypoint.
* :func:`push_directions`: the actions to choose from. Arm 0 is no push (the servo alone); arm ``k``
  adds ``scale * d_k`` (a unit direction in OSC_POSE's translation and rotation inputs,
  :func:`~.residual.residual_action`) to the servo's action for ``hold`` steps, then the servo acts alone.
* :func:`collect_push_outcomes` (exploration): on training seeds, from the first state where the servo
  is stuck, every arm is tried (each from an exact replay of the episode) and the env's **return** from
  there to the episode's end and the episode's success are recorded (:class:`PushOutcomes`).
* :func:`fit_push_value`: an ensemble of small networks regresses each arm's return on the stuck
  state's features (:func:`push_features`): a Monte-Carlo action-value of the one decision.
* :class:`PushRecoveryPolicy` (running): the servo; when it is stuck, the untried arm of highest value
  for ``hold`` steps, then the servo again and the trigger re-arms. Arms tried at a waypoint are not
  tried again there.

So the push's choice is driven by the env's tanh reward (the return of each push), and the servo
still acts everywhere else. The model is a JSON file (:func:`save_push_model`): weights as numbers,
nothing unpickled when it loads (:func:`load_push_model`).
"""

from __future__ import annotations

import json
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..checks import in_interval, integer, positive
from ..errors import ConfigError
from .recovery import StallDetector, StallTest, _joint_slice, _servo_action, arm_joint_limits
from .residual import RESIDUAL_DIMS, residual_action

__all__ = ["PushConfig", "PushOutcomes", "PushValue", "PushRecoveryPolicy", "StuckTrigger", "PushModelError",
           "push_directions", "push_features", "collect_push_outcomes", "fit_push_value", "save_push_model",
           "load_push_model", "describe_pushes", "PUSH_MODEL_KIND", "PUSH_LEARNING"]

PUSH_MODEL_KIND = "push-recovery"
"""``kind`` of a push model file."""
PUSH_LEARNING = "rl-push"
"""How a push model learned: its pushes are chosen by a value fitted to the env's return."""


class PushModelError(ConfigError):
    """A push model file or its fields cannot be used; the message names the file and the field."""


@dataclass(frozen=True)
class PushConfig:
    """The push recovery agent's options. :class:`~at_suite.errors.ConfigError` names a bad field.

    :param directions: random unit push directions (arms ``1..directions``; arm 0 is no push).
    :param direction_seed: seed of the directions (:func:`push_directions`).
    :param scale: a push's size in action units (the servo's rotation inputs are at most 0.2, its
        translation inputs up to 1).
    :param hold: env steps a push lasts (the servo acts at each, plus the push).
    :param patience: steps after a stall without reaching the stalled waypoint that make the servo stuck.
    :param margin: rad from a joint limit that counts as at the limit (the stall detector's).
    :param steps: consecutive steps at a limit that make a stall (the stall detector's).
    """

    directions: int = 16
    direction_seed: int = 0
    scale: float = 1.0
    hold: int = 30
    patience: int = 30
    margin: float = 0.01
    steps: int = 10

    def __post_init__(self) -> None:
        for name, minimum in (("directions", 1), ("direction_seed", 0), ("hold", 1), ("patience", 0),
                              ("steps", 1)):
            object.__setattr__(self, name, integer(f"push.{name}", getattr(self, name), ConfigError, minimum))
        object.__setattr__(self, "scale", positive("push.scale", self.scale, ConfigError))
        object.__setattr__(self, "margin", in_interval("push.margin", self.margin, ConfigError, 0.0, 1.0,
                                                       low_open=True))

    @property
    def arms(self) -> int:
        """The number of choices at a stuck state: no push, and each direction."""
        return self.directions + 1

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: Any, where: str = "push") -> PushConfig:
        if not isinstance(data, Mapping):
            raise ConfigError(f"{where}: expected a mapping, got {data!r}")
        unknown = sorted(set(data) - set(cls.__dataclass_fields__))
        if unknown:
            raise ConfigError(f"{where}: unknown field(s) {unknown}; expected {sorted(cls.__dataclass_fields__)}")
        return cls(**data)


def push_directions(k: int, seed: int) -> np.ndarray:
    """``(k + 1, 6)``: row 0 is no push, rows ``1..k`` unit directions uniform on the sphere (seeded)."""
    d = np.random.default_rng(seed).normal(size=(k, RESIDUAL_DIMS))
    return np.vstack([np.zeros(RESIDUAL_DIMS), d / np.linalg.norm(d, axis=1, keepdims=True)])


def push_features(observations: np.ndarray, lower: Sequence[float], upper: Sequence[float]) -> np.ndarray:
    """The value's inputs for flat waypoint observations ``(..., n)`` whose first entries are the arm's
    joint positions: the observation, each joint's position as a fraction of its range, and whether
    it is within 0.05 rad of its lower or its upper limit. Pure and batched."""
    obs = np.asarray(observations, dtype=np.float64)
    lo, hi = np.asarray(lower, dtype=np.float64), np.asarray(upper, dtype=np.float64)
    q = obs[..., :len(lo)]
    return np.concatenate([obs, (q - lo) / (hi - lo), (q - lo < 0.05).astype(float),
                           (hi - q < 0.05).astype(float)], axis=-1)


class StuckTrigger:
    """Whether the servo is stuck, one observation at a time: :meth:`update` returns True at the
    observation where the :class:`~.recovery.StallDetector` fired ``patience`` observations before and
    ``progress`` has not changed since, unless every waypoint was reached. After a change of
    ``progress`` (the servo reached the waypoint itself) it re-arms; after it fires it stays quiet
    until :meth:`reset`."""

    def __init__(self, test: StallTest, patience: int, joints: slice, progress: slice) -> None:
        self.detector = StallDetector(test)
        self.patience = patience
        self._joints, self._progress = joints, progress
        self.reset()

    def reset(self) -> None:
        self.detector.reset()
        self._since: int | None = None
        self._progress_at_stall: float | None = None
        self.fired = False

    def update(self, observation: np.ndarray) -> bool:
        if self.fired:
            return False
        progress = float(observation[self._progress][0])
        if self._since is not None and progress != self._progress_at_stall:
            self.reset()
        if self._since is None:
            if progress >= 1.0 or not self.detector.update(observation[self._joints]):
                return False
            self._since, self._progress_at_stall = 0, progress
        else:
            self._since += 1
        self.fired = self._since >= self.patience
        return self.fired


def _trigger(observation_spec: Any, lower: Sequence[float], upper: Sequence[float],
             config: PushConfig) -> StuckTrigger:
    """The stuck test of ``config`` for an arm with joint limits ``lower``/``upper`` on ``observation_spec``;
    :class:`~at_suite.errors.ConfigError` when the observation lacks ``progress`` or has another joint count."""
    slices = observation_spec.slices()
    if "progress" not in slices:
        raise ConfigError("push: the stuck test reads 'progress' from the observation, which has none")
    joints = _joint_slice(observation_spec)
    if joints.stop - joints.start != len(lower):
        raise ConfigError(f"push: the value has {len(lower)} joint limits, the observation "
                          f"{joints.stop - joints.start} joints")
    return StuckTrigger(StallTest(tuple(lower), tuple(upper), config.margin, config.steps), config.patience, joints,
                        slices["progress"])


def _servo_until_stuck(env: Any, servo: Any, trigger: StuckTrigger, seed: int):
    """Reset ``env`` with ``seed`` and run the servo until ``trigger`` fires or the episode ends:
    ``(observation, actions taken, stuck)``."""
    obs, _ = env.reset(seed=seed)
    trigger.reset()
    step = 0
    while not trigger.update(obs):
        obs, _, terminated, truncated, _ = env.step(_servo_action(servo, obs))
        step += 1
        if terminated or truncated:
            return obs, step, False
    return obs, step, True


def _finish(env: Any, servo: Any, obs: np.ndarray, push: np.ndarray, config: PushConfig) -> tuple[float, bool]:
    """From ``obs``: the servo plus ``push`` for ``config.hold`` steps, then the servo, to the episode's
    end: ``(the return, success)``."""
    total, i, done, info = 0.0, 0, False, {"is_success": False}
    while not done:
        action = _servo_action(servo, obs)
        if i < config.hold and push.any():
            action = residual_action(action, push, config.scale).astype(np.float32)
        obs, reward, terminated, truncated, info = env.step(action)
        total += float(reward)
        i += 1
        done = terminated or truncated
    return total, bool(info["is_success"])


@dataclass(frozen=True)
class PushOutcomes:
    """Every arm's outcome from the servo's first stuck state of some episodes: the episode's reset
    ``seeds``, the ``steps`` (actions taken) at the stuck state, its ``observations`` (N, n), each arm's
    ``returns`` (N, arms: the sum of the env's rewards from there to the episode's end) and
    ``success`` (N, arms), and ``searched``, the episodes searched."""

    seeds: tuple[int, ...]
    steps: tuple[int, ...]
    observations: np.ndarray
    returns: np.ndarray
    success: np.ndarray
    searched: int

    def __len__(self) -> int:
        return len(self.seeds)

    @classmethod
    def concatenate(cls, parts: Iterable[PushOutcomes], arms: int, size: int) -> PushOutcomes:
        """One set of outcomes from ``parts`` in order (``arms`` and ``size``: the shape of an empty one)."""
        parts = list(parts)
        full = [p for p in parts if len(p)]
        return cls(tuple(s for p in full for s in p.seeds), tuple(s for p in full for s in p.steps),
                   np.concatenate([p.observations for p in full]) if full else np.zeros((0, size)),
                   np.concatenate([p.returns for p in full]) if full else np.zeros((0, arms)),
                   np.concatenate([p.success for p in full]) if full else np.zeros((0, arms), bool),
                   sum(p.searched for p in parts))

    def to_dict(self) -> dict[str, Any]:
        return {"seeds": list(self.seeds), "steps": list(self.steps), "observations": self.observations.tolist(),
                "returns": self.returns.tolist(), "success": self.success.tolist(), "searched": self.searched}

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> PushOutcomes:
        n = len(d["seeds"])
        obs, ret, ok = (np.asarray(d[k], dtype=t).reshape(n, -1) if n else np.zeros((0, 0), dtype=t) for k, t in
                        (("observations", np.float64), ("returns", np.float64), ("success", bool)))
        return cls(tuple(int(s) for s in d["seeds"]), tuple(int(s) for s in d["steps"]), obs, ret, ok,
                   int(d["searched"]))


def collect_push_outcomes(env: Any, seeds: Iterable[int], config: PushConfig,
                          progress: Callable[[int], None] | None = None) -> PushOutcomes:
    """Every arm's outcome (:class:`PushOutcomes`) from the first state of each episode (one per seed)
    where the servo is stuck (:class:`StuckTrigger`); episodes where it never is give none. Each arm
    but the first starts from a replay of the episode to that state (the servo and the simulation are
    deterministic: a replay that does not reach the same observation raises RuntimeError).
    ``progress(1)`` after each episode."""
    from .servo import ServoPolicy

    servo = ServoPolicy(env.observation_spec)
    trigger = _trigger(env.observation_spec, *arm_joint_limits(env), config)
    arms = push_directions(config.directions, config.direction_seed)
    rows: list[tuple[int, int, np.ndarray, list[float], list[bool]]] = []
    searched = 0
    for seed in seeds:
        seed, searched = int(seed), searched + 1
        obs0, step, stuck = _servo_until_stuck(env, servo, trigger, seed)
        if stuck:
            returns, success = [], []
            for k, push in enumerate(arms):
                obs = obs0
                if k:
                    obs, again, _ = _servo_until_stuck(env, servo, trigger, seed)
                    if again != step or not np.array_equal(obs, obs0):
                        raise RuntimeError(f"collect_push_outcomes: replaying seed {seed} did not reach its stuck "
                                           f"state at step {step} again")
                ret, ok = _finish(env, servo, obs, push, config)
                returns.append(ret)
                success.append(ok)
            rows.append((seed, step, np.asarray(obs0, dtype=np.float64), returns, success))
        if progress is not None:
            progress(1)
    size = env.observation_spec.size
    return PushOutcomes(tuple(r[0] for r in rows), tuple(r[1] for r in rows),
                        np.array([r[2] for r in rows]).reshape(len(rows), size),
                        np.array([r[3] for r in rows], dtype=np.float64).reshape(len(rows), config.arms),
                        np.array([r[4] for r in rows], dtype=bool).reshape(len(rows), config.arms), searched)


@dataclass(frozen=True)
class PushValue:
    """Each arm's value at a stuck state: the mean of an ensemble of small ReLU networks on
    :func:`push_features`, standardised inside (``mean``/``std`` of the features, ``target_mean``/
    ``target_std`` of the returns). ``layers`` holds, per member, its ``(weight, bias)`` pairs."""

    lower: tuple[float, ...]
    upper: tuple[float, ...]
    mean: np.ndarray
    std: np.ndarray
    target_mean: float
    target_std: float
    layers: tuple[tuple[tuple[np.ndarray, np.ndarray], ...], ...]

    def __call__(self, observations: np.ndarray) -> np.ndarray:
        """``(..., arms)`` values of observations ``(..., n)``."""
        x = (push_features(observations, self.lower, self.upper) - self.mean) / self.std
        out = []
        for member in self.layers:
            h = x
            for i, (w, b) in enumerate(member):
                h = h @ w + b
                if i < len(member) - 1:
                    h = np.maximum(h, 0.0)
            out.append(h)
        return np.mean(out, axis=0) * self.target_std + self.target_mean

    @property
    def arms(self) -> int:
        return int(self.layers[0][-1][1].shape[0])

    def to_dict(self) -> dict[str, Any]:
        return {"lower": list(self.lower), "upper": list(self.upper), "mean": self.mean.tolist(),
                "std": self.std.tolist(), "target_mean": self.target_mean, "target_std": self.target_std,
                "layers": [[[w.tolist(), b.tolist()] for w, b in member] for member in self.layers]}

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> PushValue:
        """The value :meth:`to_dict` wrote; ValueError names the field (``layers``, ``mean``...) that is wrong."""
        def floats(name: str) -> np.ndarray:
            try:
                return np.asarray(d[name], dtype=np.float64)
            except KeyError:
                raise ValueError(f"{name}: missing") from None
            except (TypeError, ValueError):
                raise ValueError(f"{name}: expected numbers") from None

        lower, upper, mean, std = (floats(k) for k in ("lower", "upper", "mean", "std"))
        if lower.ndim != 1 or lower.shape != upper.shape or not np.all(lower < upper):
            raise ValueError(f"lower/upper: expected two equal-length lists with lower < upper")
        if mean.ndim != 1 or mean.shape != std.shape or not np.all(std > 0):
            raise ValueError("mean/std: expected two equal-length lists, std > 0")
        members = d.get("layers")
        if not isinstance(members, list) or not members:
            raise ValueError("layers: expected a non-empty list of members")
        layers, arms = [], None
        for i, member in enumerate(members):
            width, pairs = len(mean), []
            if not isinstance(member, list) or not member:
                raise ValueError(f"layers[{i}]: expected a non-empty list of [weight, bias] pairs")
            for j, pair in enumerate(member):
                try:
                    w, b = (np.asarray(x, dtype=np.float64) for x in pair)
                except (TypeError, ValueError):
                    raise ValueError(f"layers[{i}][{j}]: expected [weight, bias] of numbers") from None
                if w.ndim != 2 or w.shape[0] != width or b.shape != (w.shape[1],):
                    raise ValueError(f"layers[{i}][{j}]: a weight of shape {w.shape} (bias {b.shape}) does not "
                                     f"follow a layer of width {width}")
                width = w.shape[1]
                pairs.append((w, b))
            if arms is not None and width != arms:
                raise ValueError(f"layers[{i}]: outputs {width} values, member 0 {arms}")
            arms = width
            layers.append(tuple(pairs))
        try:
            target_mean, target_std = float(d["target_mean"]), float(d["target_std"])
        except (KeyError, TypeError, ValueError):
            raise ValueError("target_mean/target_std: expected numbers") from None
        return cls(tuple(lower.tolist()), tuple(upper.tolist()), mean, std, target_mean, target_std, tuple(layers))

    def check_observation(self, size: int) -> None:
        """ValueError unless the value reads observations of ``size`` entries (its features: those, and 3 per joint)."""
        if len(self.mean) != size + 3 * len(self.lower):
            raise ValueError(f"reads {len(self.mean) - 3 * len(self.lower)}-entry observations, not {size}")


def fit_push_value(outcomes: PushOutcomes, lower: Sequence[float], upper: Sequence[float], *, hidden: int = 64,
                   members: int = 3, epochs: int = 300, learning_rate: float = 1e-3, weight_decay: float = 1e-2,
                   seed: int = 0) -> PushValue:
    """Regress every arm's return in ``outcomes`` on the stuck state's features (full-batch AdamW on the
    mean squared error, ``members`` networks of two ``hidden``-unit layers, each from its own seed
    ``seed + i``): the Monte-Carlo value of each push, as :class:`PushValue`."""
    import torch

    if len(outcomes) < 2:
        raise ConfigError(f"push: {len(outcomes)} stuck states to learn from; search more episodes")
    x = push_features(outcomes.observations, lower, upper)
    mean, std = x.mean(0), x.std(0) + 1e-6
    y = outcomes.returns
    target_mean, target_std = float(y.mean()), float(y.std() + 1e-6)
    xt = torch.tensor((x - mean) / std, dtype=torch.float32)
    yt = torch.tensor((y - target_mean) / target_std, dtype=torch.float32)
    layers = []
    for i in range(members):
        torch.manual_seed(seed + i)
        net = torch.nn.Sequential(torch.nn.Linear(x.shape[1], hidden), torch.nn.ReLU(), torch.nn.Linear(hidden, hidden),
                                  torch.nn.ReLU(), torch.nn.Linear(hidden, y.shape[1]))
        opt = torch.optim.AdamW(net.parameters(), lr=learning_rate, weight_decay=weight_decay)
        for _ in range(epochs):
            opt.zero_grad()
            loss = ((net(xt) - yt) ** 2).mean()
            loss.backward()
            opt.step()
        linear = [m for m in net if isinstance(m, torch.nn.Linear)]
        layers.append(tuple((m.weight.detach().double().numpy().T.copy(), m.bias.detach().double().numpy().copy())
                            for m in linear))
    return PushValue(tuple(float(v) for v in lower), tuple(float(v) for v in upper), mean, std, target_mean,
                     target_std, tuple(layers))


class PushRecoveryPolicy:
    """The servo, and when it is stuck (:class:`StuckTrigger`) the untried arm of highest ``value``:
    that push added to the servo's action for ``config.hold`` steps, then the servo again, the trigger
    re-armed. The arms tried since the waypoint last changed are not chosen again (no push counts as
    tried too); when all are, the servo acts alone. One observation at a time; call
    :meth:`start_episode` after each reset (the evaluation loop does), or pass ``episode_start=True``."""

    def __init__(self, value: PushValue, observation_spec: Any, config: PushConfig) -> None:
        from .servo import ServoPolicy

        self._trigger = _trigger(observation_spec, value.lower, value.upper, config)
        if value.arms != config.arms:
            raise ConfigError(f"push: the value scores {value.arms} arms, the config has {config.arms}")
        try:
            value.check_observation(observation_spec.size)
        except ValueError as e:
            raise ConfigError(f"push: the value {e}") from None
        self.value, self.config = value, config
        self._servo = ServoPolicy(observation_spec)
        self._progress = observation_spec.slices()["progress"]
        self._arms = push_directions(config.directions, config.direction_seed)
        self.start_episode()

    def start_at_stall(self) -> None:
        """Start an episode at a stall (a :class:`~.recovery.StallStartEnv` reset): the trigger counts the
        patience from the first observation it is given (the stall's), as if the stall detector fired there."""
        self.start_episode()
        self._trigger.detector.fired = True

    def start_episode(self) -> None:
        self._trigger.reset()
        self._push: np.ndarray | None = None
        self._left = 0
        self._tried: set[int] = set()
        self._progress_at_try: float | None = None
        self._step = 0
        self._stuck: list[tuple[int, int]] = []  # (step, arm) each time it was stuck this episode

    @property
    def chosen(self) -> list[int]:
        """The arms chosen this episode, in order (-1: the servo was stuck with every arm tried)."""
        return [arm for _, arm in self._stuck]

    def episode_record(self) -> dict[str, Any]:
        """What it did this episode, for the evaluation's per-episode record: ``pushes``, one
        ``{"step", "arm"}`` per time it was stuck (``step``: 0-based, the observations seen before it;
        arm 0: no push; -1: every arm tried), or {} if never (:func:`describe_pushes` words it)."""
        return {"pushes": [{"step": t, "arm": k} for t, k in self._stuck]} if self._stuck else {}

    def choose(self, observation: np.ndarray) -> int:
        """The untried arm of highest value at ``observation`` (-1 when every arm was tried)."""
        values = self.value(observation)
        for k in np.argsort(-values, kind="stable"):
            if int(k) not in self._tried:
                return int(k)
        return -1

    def predict(self, observation, state: Any = None, episode_start: Any = None, deterministic: bool = True):
        """stable-baselines3-style ``predict`` for one observation: ``(action, state)``."""
        if np.ndim(observation) != 1:
            raise ValueError(f"PushRecoveryPolicy: takes one observation at a time, got shape {np.shape(observation)}")
        if episode_start is not None and np.any(episode_start):
            self.start_episode()
        observation = np.asarray(observation)
        progress = float(observation[self._progress][0])
        if self._progress_at_try is not None and progress != self._progress_at_try:
            self._tried.clear()
            self._progress_at_try = None
        action = _servo_action(self._servo, observation)
        step, self._step = self._step, self._step + 1
        if self._left == 0 and self._trigger.update(observation):
            k = self.choose(observation)
            self._stuck.append((step, k))
            if k >= 0:
                self._tried.add(k)
                self._progress_at_try = progress
                self._push, self._left = self._arms[k], self.config.hold
            self._trigger.reset()
        if self._left > 0:
            self._left -= 1
            if self._push.any():
                action = residual_action(action, self._push, self.config.scale).astype(np.float32)
        return action, state


def describe_pushes(pushes: list[dict[str, int]]) -> str:
    """:meth:`PushRecoveryPolicy.episode_record`'s ``pushes`` in words: ``stuck at step 112 (push 3)``."""
    said = {0: "no push", -1: "every push tried"}
    return "stuck at step " + ", ".join(f"{p['step']} ({said.get(p['arm'], 'push ' + str(p['arm']))})" for p in pushes)


def save_push_model(path: str | Path, value: PushValue, config: PushConfig, record: Mapping[str, Any]) -> None:
    """Write a push model to ``path`` (JSON): its ``kind``, ``learning``, ``config``, ``value`` and
    ``record`` (provenance: env, seeds, the data's size)."""
    from ..outputs import write_json_atomic

    write_json_atomic(path, {"kind": PUSH_MODEL_KIND, "learning": PUSH_LEARNING, "config": config.to_dict(),
                             "value": value.to_dict(), "record": dict(record)})


def load_push_model(path: str | Path) -> tuple[PushValue, PushConfig, dict[str, Any]]:
    """``(value, config, record)`` from a :func:`save_push_model` file; :class:`PushModelError` names the
    file and the field it cannot use."""
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError) as e:
        raise PushModelError(f"push model {path}: cannot read it as JSON ({e})") from None
    if not isinstance(data, dict) or data.get("kind") != PUSH_MODEL_KIND:
        raise PushModelError(f"push model {path}: kind: expected {PUSH_MODEL_KIND!r}, got "
                             f"{data.get('kind') if isinstance(data, dict) else data!r}")
    try:
        config = PushConfig.from_dict(data.get("config"), "config")
    except ConfigError as e:  # the field as the file names it: config.hold, not push.hold
        raise PushModelError(f"push model {path}: {str(e).replace('push.', 'config.', 1)}") from None
    if data.get("learning") != PUSH_LEARNING:
        raise PushModelError(f"push model {path}: learning: expected {PUSH_LEARNING!r}, got {data.get('learning')!r}")
    if not isinstance(data.get("value"), dict):
        raise PushModelError(f"push model {path}: value: expected a mapping")
    try:
        value = PushValue.from_dict(data["value"])
    except ValueError as e:
        raise PushModelError(f"push model {path}: value.{e}") from None
    if value.arms != config.arms:
        raise PushModelError(f"push model {path}: value: scores {value.arms} arms, config.directions gives "
                             f"{config.arms}")
    record = data.get("record", {})
    if not isinstance(record, dict):
        raise PushModelError(f"push model {path}: record: expected a mapping, got {record!r}")
    return value, config, record
