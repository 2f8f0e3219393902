"""Training configuration: a frozen :class:`TrainConfig` parsed from YAML/JSON with strict key checking.

Every unknown key, unknown algorithm or badly typed value raises :class:`ConfigError` naming the key
path (``eval.episodes``, ``hyperparameters.policy_kwargs``, ...). Hyperparameters are merged over the
per-algorithm defaults (:data:`DEFAULT_HYPERPARAMETERS`, the robosuite benchmark's SAC settings for
SAC) and checked against the stable-baselines3 constructor; ``env`` and ``env_kwargs`` are checked by
the env's own argument checks (:func:`at_suite.envs.check_env_kwargs`, no simulation built).
"""

from __future__ import annotations

import copy
import inspect
import json
from collections.abc import Callable, Mapping
from dataclasses import InitVar, asdict, dataclass, field, fields
from pathlib import Path
from typing import Any

from ..checks import in_interval, integer, known_keys, mapping
from ..errors import ConfigError
from ..frozen import freeze, thaw
from ..rewards import RewardConfig
from .algorithms import OFF_POLICY, algorithm_class, algorithm_name
from .exploration import ExplorationConfig, check_exploration, exploration_config
from .her import HerConfig, her_config
from .recovery import RecoveryConfig
from .residual import ResidualConfig

__all__ = ["ConfigError", "EvalConfig", "GuideConfig", "MixEnv", "TrainConfig", "load_config", "DEFAULT_HYPERPARAMETERS",
           "EVAL_SEED_LIMIT", "LEARNING", "learning_of"]

LEARNING = ("rl", "rl-from-demos", "rl-residual", "rl-recovery", "clone")
"""How a run's actor learns, the name its model ships under: ``rl``, from the reward alone (no guide, no
cloning); ``rl-from-demos``, the servo's demonstrations seed it (guided steps, a cloning term) and the
reward drives it after; ``rl-residual``, from the reward alone, as a correction added to the servo's
action (:mod:`.residual`: the servo acts with it); ``rl-recovery``, from the reward alone, in episodes
started at the servo's stalls (:mod:`.recovery`: the servo acts until it stalls); ``clone``, by cloning
the servo for the whole run."""

_OFF_POLICY_COMMON: dict[str, Any] = {
    "gamma": 0.99, "learning_rate": 1e-3, "buffer_size": 300_000, "learning_starts": 3300, "train_freq": 2,
    "gradient_steps": 1, "batch_size": 128, "tau": 0.005, "policy_kwargs": {"net_arch": [256, 256]},
}

DEFAULT_HYPERPARAMETERS: dict[str, dict[str, Any]] = {
    # robosuite benchmark SAC (buffer 300k instead of 1M to save RAM); train_freq counts vector-env
    # steps, so with n_envs > 1 the default becomes 1 (one gradient step per 2 transitions either way)
    "SAC": {**_OFF_POLICY_COMMON, "target_update_interval": 5, "ent_coef": "auto"},
    "TD3": {**_OFF_POLICY_COMMON},
    "PPO": {"gamma": 0.99, "learning_rate": 3e-4, "n_steps": 1024, "batch_size": 128, "n_epochs": 10,
            "policy_kwargs": {"net_arch": [256, 256]}},
    "TRPO": {"gamma": 0.99, "learning_rate": 1e-3, "n_steps": 2048, "batch_size": 128,
             "policy_kwargs": {"net_arch": [256, 256]}},
}
"""Per-algorithm defaults; a config's ``hyperparameters`` are merged over these."""

EVAL_SEED_LIMIT = 1_000_000
"""Evaluation seeds stay below this; training envs use seeds from ``1_000_000 * (seed + 1)`` up."""

# set by the trainer itself, not by a config
_RESERVED_HYPERPARAMETERS = ("policy", "env", "seed", "tensorboard_log", "verbose", "device", "_init_setup_model")


@dataclass(frozen=True)
class EvalConfig:
    """Periodic evaluation on held-out seeds ``seed, seed + 1, ...`` (training episodes use other seeds)."""

    every_steps: int = 20_000
    episodes: int = 20
    seed: int = 10_000
    env_kwargs: Mapping[str, Any] = field(default_factory=dict)
    """Env arguments of the evaluation env over the training ones (``{**env_kwargs, **eval.env_kwargs}``):
    e.g. a policy trained on single reaches evaluated, and its best model chosen, on chains of them. Those
    that decide the observation layout or the reward are refused (the policy must read the evaluation env)."""

    def __post_init__(self) -> None:
        object.__setattr__(self, "env_kwargs", freeze(self.env_kwargs))

    def to_dict(self) -> dict[str, Any]:
        """Plain dicts; ``env_kwargs`` left out while empty (the records of runs without it are unchanged)."""
        d = {"every_steps": self.every_steps, "episodes": self.episodes, "seed": self.seed}
        if self.env_kwargs:
            d["env_kwargs"] = thaw(self.env_kwargs)
        return d


@dataclass(frozen=True)
class GuideConfig:
    """Guided exploration (:mod:`.guidance`): the first ``steps`` transitions act with the servo plus
    Gaussian noise of standard deviation ``noise`` (action units); ``bc_learning_rate > 0`` adds a
    behaviour-cloning step on them after every gradient step. ``steps: 0`` turns it off."""

    steps: int = 0
    noise: float = 0.1
    bc_learning_rate: float = 0.0
    advantage_beta: float = 0.0
    """With cloning: > 0 clones every stored action weighted by exp(beta A / std A) (AWAC), and the
    actor learns by this weighted cloning only."""
    bc_alpha: float = 2.5
    """With cloning, after ``steps``: the actor follows the algorithm's loss plus TD3+BC's cloning term
    (mean |Q| / bc_alpha) * MSE to the guided actions; larger follows the critic more."""
    actor_learning_rate: float = 0.0
    """With cloning and ``after: rl``: the actor's learning rate once the learner acts (0: the
    algorithm's own)."""
    labels: str = "stored"
    """What cloning imitates: ``stored``, the guided transitions' own (noisy) actions; ``guide``, the
    guide's noise-free action at every stored observation, the learner's own states included (DAgger)."""
    after: str = "rl"
    """What the actor follows once the learner acts (after ``steps``): ``rl``, the algorithm's loss plus
    the TD3+BC term; ``clone``, cloning alone (with ``labels: guide``: DAgger)."""
    q_filter: bool = False
    """With cloning and ``after: rl``: the TD3+BC term counts only the samples whose guided action the
    critic values above the actor's, ``Q(s, a_guide) > Q(s, pi(s))`` (Nair et al. 2018's Q-filter), so
    the actor may leave the guide where the critic finds it better than the guide. :meth:`TrainConfig.to_dict`
    leaves it out while False (the records of runs without it are unchanged)."""


@dataclass(frozen=True)
class MixEnv:
    """One training worker that runs another env than the config's ``env`` (``mix_envs``): its name and
    arguments; it takes the config's reward and goal relabelling. Its observation must be the main
    env's (the learner reads one observation space), which training checks when it builds the envs."""

    env: str
    env_kwargs: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        object.__setattr__(self, "env_kwargs", freeze(self.env_kwargs))

    def to_dict(self) -> dict[str, Any]:
        return {"env": self.env, "env_kwargs": thaw(self.env_kwargs)}


@dataclass(frozen=True)
class TrainConfig:
    """Everything that defines a training run (see ``configs/*.yaml``).

    Deeply immutable: ``env_kwargs`` and ``hyperparameters`` are read-only
    :class:`~at_suite.frozen.FrozenDict` deep copies (reads hand out copies); :meth:`to_dict` gives plain dicts and lists for JSON.
    ``hyperparameters`` are the resolved ones (defaults merged in); the user's own hyperparameters are
    kept aside so that :meth:`replace` re-derives the defaults (e.g. ``train_freq`` from ``n_envs``).
    """

    env: str = "WaypointReach"
    env_kwargs: Mapping[str, Any] = field(default_factory=dict)
    reward: RewardConfig | None = field(default_factory=RewardConfig)
    """The waypoint reward (:class:`~at_suite.rewards.RewardConfig`); None for an env whose reward has no
    such options (``Push``, ``Navigation``: their env_kwargs set what they have)."""
    algorithm: str = "SAC"
    hyperparameters: Mapping[str, Any] = field(default_factory=dict)
    total_steps: int = 300_000
    seed: int = 0
    n_envs: int = 2
    eval: EvalConfig = field(default_factory=EvalConfig)
    checkpoint_every_steps: int = 50_000
    her: HerConfig | None = None
    """Goal relabelling (:mod:`.her`; waypoint envs, off-policy algorithms); None: off."""
    learning: str = "rl"
    """How the actor learns (:data:`LEARNING`): given, it is checked against the guide; left out, it
    is :func:`learning_of` the guide. :meth:`to_dict` leaves it out (it follows from the guide)."""
    init_from: str | None = None
    """A model (zip or run directory) whose policy weights start a new run; None: fresh weights."""
    init_optimizers: bool = False
    """With ``init_from``: also its optimiser states and SAC's entropy coefficient
    (:func:`~.warm_start.init_optimizers`); false: fresh optimisers. :meth:`to_dict` leaves it out while false."""
    critic_warmup_steps: int = 0
    """Off-policy, no guide: the first this many gradient steps train the critic alone, the actor (and SAC's
    entropy coefficient) held (:class:`~.warm_start.CriticWarmupMixin`). :meth:`to_dict` leaves it out while 0."""
    guide: GuideConfig = field(default_factory=GuideConfig)
    """Off-policy only: servo-guided first steps instead of uniform random ones."""
    exploration: ExplorationConfig = field(default_factory=ExplorationConfig)
    """Off-policy only: decaying action noise, random actions held near obstacles and the policy acting
    before ``learning_starts`` (:mod:`.exploration`)."""
    overlap: bool = True
    """Off-policy, ``n_envs > 1``: gradient steps run while the env workers step (:mod:`.overlap`)."""
    residual: ResidualConfig = field(default_factory=ResidualConfig)
    """SAC only: the actor learns a correction of the servo's action (:mod:`.residual`); scale 0: off.
    :meth:`to_dict` leaves it out while off."""
    recovery: RecoveryConfig = field(default_factory=RecoveryConfig)
    """Waypoint envs: every training episode starts where the servo stalls, and the model runs as the servo
    until it stalls (:mod:`.recovery`); ``episodes`` 0: off. :meth:`to_dict` leaves it out while off."""
    mix_envs: tuple[MixEnv, ...] = ()
    """Training workers that run other envs (:class:`MixEnv`): the last ``len(mix_envs)`` of the
    ``n_envs`` workers, one each; the others, evaluation and ``best_model`` are ``env``'s. Empty: every
    worker runs ``env``. :meth:`to_dict` leaves it out while empty."""
    given_hyperparameters: InitVar[Mapping[str, Any] | None] = None
    """The user's hyperparameters before defaults were merged in (``None``: the resolved ones)."""

    def __post_init__(self, given_hyperparameters: Mapping[str, Any] | None) -> None:
        object.__setattr__(self, "env_kwargs", freeze(self.env_kwargs))
        object.__setattr__(self, "hyperparameters", freeze(self.hyperparameters))
        mixes = tuple(m if isinstance(m, MixEnv) else MixEnv(**m) for m in self.mix_envs)
        object.__setattr__(self, "mix_envs", mixes)
        if mixes and len(mixes) >= self.n_envs:
            n = len(mixes)
            raise ConfigError(f"mix_envs: {n} {'entry takes' if n == 1 else 'entries take'} {n} of the {self.n_envs} "
                              f"workers (n_envs); at least one must run env {self.env}: raise n_envs or drop an entry")
        given = self.hyperparameters if given_hyperparameters is None else freeze(given_hyperparameters)
        object.__setattr__(self, "_given_hyperparameters", given)

    @property
    def off_policy(self) -> bool:
        return self.algorithm in OFF_POLICY

    def env_construction_kwargs(self) -> dict[str, Any]:
        """Keyword arguments of :func:`~at_suite.envs.gymnasium_env.make_gymnasium_env` (reward included)."""
        return self._with_reward(self.env_kwargs)

    def _with_reward(self, env_kwargs: Mapping[str, Any]) -> dict[str, Any]:
        """``env_kwargs`` thawed, with the config's reward (if it has one) as ``reward_config``."""
        reward = {} if self.reward is None else {"reward_config": self.reward.to_dict()}
        return {**thaw(env_kwargs), **reward}

    def worker_envs(self) -> list[tuple[str, dict[str, Any]]]:
        """Each training worker's env name and :func:`~at_suite.envs.gymnasium_env.make_gymnasium_env`
        arguments, in worker order: ``env`` first, then one worker per :attr:`mix_envs` entry."""
        main = [(self.env, self.env_construction_kwargs())] * (self.n_envs - len(self.mix_envs))
        return main + [(m.env, self._with_reward(m.env_kwargs)) for m in self.mix_envs]

    def eval_env_kwargs(self) -> dict[str, Any]:
        """:meth:`env_construction_kwargs` of the evaluation env: with ``eval.env_kwargs`` over them."""
        return {**self.env_construction_kwargs(), **thaw(self.eval.env_kwargs)}

    def to_dict(self) -> dict[str, Any]:
        """Plain, JSON-ready dicts and lists (a fresh copy: mutating it does not touch the config)."""
        d = {f.name: getattr(self, f.name) for f in fields(self)}
        d["env_kwargs"] = thaw(self.env_kwargs)
        d["hyperparameters"] = thaw(self.hyperparameters)
        d["reward"] = None if self.reward is None else self.reward.to_dict()
        d["eval"] = self.eval.to_dict()
        d["guide"] = asdict(self.guide)
        if not self.guide.q_filter:
            del d["guide"]["q_filter"]
        d["her"] = False if self.her is None else self.her.to_dict()
        del d["learning"]  # derived from the guide (learning_of); each model's meta records it
        if self.init_from is None:
            del d["init_from"]
        if not self.init_optimizers:
            del d["init_optimizers"]
        if not self.critic_warmup_steps:
            del d["critic_warmup_steps"]
        if self.residual.active:
            d["residual"] = self.residual.to_dict()
        else:
            del d["residual"]
        if self.recovery.active:
            d["recovery"] = self.recovery.to_dict()
        else:
            del d["recovery"]
        if self.mix_envs:
            d["mix_envs"] = [m.to_dict() for m in self.mix_envs]
        else:
            del d["mix_envs"]
        if self.exploration.active:  # else left out: a config without the section has no exploration key
            d["exploration"] = self.exploration.to_dict()
        else:
            del d["exploration"]
        return d

    def replace(self, **changes: Any) -> "TrainConfig":
        """A copy with some fields changed, re-validated.

        Hyperparameters are re-derived from the user's own ones (``changes["hyperparameters"]`` when
        given), so derived defaults follow the change: ``replace(n_envs=1)`` of an ``n_envs: 2`` config
        gets ``train_freq`` 2 back, unless the user set ``train_freq``.
        """
        unknown = set(changes) - {f.name for f in fields(self)}
        if unknown:
            raise ConfigError(f"{sorted(unknown)[0]}: unknown key (known: {', '.join(f.name for f in fields(self))})")
        d = self.to_dict()
        d["hyperparameters"] = thaw(self._given_hyperparameters)
        d.update(changes)
        return load_config(d)


def _read(path: Path) -> Any:
    """The parsed YAML/JSON of a config file; every way of not being one is a one-line ConfigError."""
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise ConfigError(f"{path}: no such config file") from None
    except IsADirectoryError:
        raise ConfigError(f"{path}: is a directory, not a config file") from None
    except OSError as e:
        raise ConfigError(f"{path}: cannot read ({e.strerror or e})") from None
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        raise ConfigError(f"{path}: not a YAML/JSON text file (not UTF-8 at byte {e.start})") from None
    if path.suffix.lower() == ".json":
        try:
            return json.loads(text)
        except json.JSONDecodeError as e:
            raise ConfigError(f"{path}: invalid JSON ({e.msg}, line {e.lineno} column {e.colno})") from None
    import yaml

    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as e:
        raise ConfigError(f"{path}: invalid YAML ({str(e).splitlines()[0]})") from None


def _int(value: Any, key: str, minimum: int | None = None) -> int:
    return integer(key, value, ConfigError, minimum)


def _number(value: Any, key: str, low: float, high: float) -> float:
    return in_interval(key, value, ConfigError, low, high)


def _mapping(value: Any, key: str) -> dict[str, Any]:
    """``value`` as a dict (``None``: empty)."""
    return {} if value is None else mapping(key, value, ConfigError)


def _check_keys(data: Mapping, known, prefix: str) -> None:
    known_keys(prefix, data, known, ConfigError)


def _init_params(cls: type) -> set[str]:
    """Keyword names accepted by ``cls(...)``, following ``**kwargs`` up the MRO (the hyperparameter check)."""
    names: set[str] = set()
    for klass in cls.__mro__:
        if "__init__" not in vars(klass) or klass is object:
            continue
        params = inspect.signature(vars(klass)["__init__"]).parameters
        names.update(n for n, p in params.items() if p.kind not in (p.VAR_KEYWORD, p.VAR_POSITIONAL) and n != "self")
        if not any(p.kind is p.VAR_KEYWORD for p in params.values()):
            break
    return names


def _has_reward_config(env: str) -> bool:
    """Whether env ``env`` (a checked name) takes the top-level ``reward``: the waypoint envs do."""
    from ..envs import WaypointEnv, env_class

    return issubclass(env_class(env), WaypointEnv)


def _check_env(env: Any, kwargs: dict[str, Any], prefix: str = "env_kwargs") -> None:
    """The env name and its arguments, by the env's own checks (no simulation is built).

    A training config sets the reward with its top-level ``reward`` and trains without a template,
    action or renderer; everything else is the env constructor's to judge.
    """
    from ..envs import check_env_kwargs, env_class  # here, not at the top: importing the envs loads robosuite

    env_class(env)  # EnvConfigError, a ConfigError: "env: unknown environment ..."
    for k in ("reward_config",):
        if k in kwargs:
            raise ConfigError(f"{prefix}.{k}: set the reward with the top-level 'reward' mapping")
    for k in ("template", "action", "has_renderer", "has_offscreen_renderer", "use_camera_obs"):
        if k in kwargs:
            raise ConfigError(f"{prefix}.{k}: not allowed in a training config")
    try:
        check_env_kwargs(env, kwargs)
    except ConfigError as e:  # the message starts with the argument's name
        raise ConfigError(f"{prefix}.{e}") from None


EVAL_FIXED_KWARGS = ("robots", "controller_configs")
"""Env arguments ``eval.env_kwargs`` may not set, besides the observation ones
(:data:`~at_suite.agents.policies.OBSERVATION_KWARGS`) and those no training env takes
(:func:`_check_env`): the evaluation env must be one the policy reads and acts in."""


def _eval_env_kwargs(env: str, env_kwargs: Mapping[str, Any], src: Any) -> dict[str, Any]:
    """``eval.env_kwargs``, checked as the training ``env_kwargs`` are (:func:`_check_env`), merged over them."""
    from .policies import OBSERVATION_KWARGS

    given = _mapping(src, "eval.env_kwargs")
    for k in given:
        if k in OBSERVATION_KWARGS or k in EVAL_FIXED_KWARGS:
            raise ConfigError(f"eval.env_kwargs.{k}: the evaluation env takes the training one's (the policy "
                              f"must read and act in it)")
    if given:
        _check_env(env, {**env_kwargs, **given}, prefix="eval.env_kwargs")
    return copy.deepcopy(dict(given))


def _resolve_hyperparameters(algorithm: str, given: dict[str, Any], n_envs: int) -> dict[str, Any]:
    hp = copy.deepcopy(DEFAULT_HYPERPARAMETERS[algorithm])
    if algorithm in OFF_POLICY and "train_freq" not in given and n_envs > 1:
        hp["train_freq"] = max(1, hp["train_freq"] // n_envs)
    for k, v in given.items():
        if k in _RESERVED_HYPERPARAMETERS:
            raise ConfigError(f"hyperparameters.{k}: set by at-suite, not by the config")
        if k == "policy_kwargs":
            v = _mapping(v, "hyperparameters.policy_kwargs")
            hp["policy_kwargs"] = {**hp.get("policy_kwargs", {}), **copy.deepcopy(v)}
        else:
            hp[k] = copy.deepcopy(v)
    cls = algorithm_class(algorithm)
    names = _init_params(cls)
    for k in hp:
        if k not in names:
            raise ConfigError(f"hyperparameters.{k}: unknown hyperparameter of {cls.__name__}")
    net = hp.get("policy_kwargs", {}).get("net_arch")
    if net is not None and not (isinstance(net, (list, dict))):
        raise ConfigError(f"hyperparameters.policy_kwargs.net_arch: expected a list of layer sizes, got {net!r}")
    return hp


def _section(data: Mapping[str, Any], key: str, cls: type, build: Callable[[dict[str, Any]], Any]) -> Any:
    """The nested section ``data[key]``: a ``cls`` as given, or ``build`` of its checked mapping."""
    src = data.get(key)
    section = asdict(src) if isinstance(src, cls) else _mapping(src, key)  # instances are checked too
    _check_keys(section, {f.name for f in fields(cls)}, f"{key}.")
    return build(section)


GUIDE_LABELS = ("stored", "guide")
GUIDE_AFTER = ("rl", "clone")


def _choice(value: Any, key: str, choices: tuple[str, ...]) -> str:
    if value not in choices:
        raise ConfigError(f"{key}: expected one of {', '.join(map(repr, choices))}, got {value!r}")
    return value


def _guide_config(d: dict[str, Any]) -> GuideConfig:
    bc_lr = _number(d.get("bc_learning_rate", GuideConfig.bc_learning_rate), "guide.bc_learning_rate", 0.0, 1.0)
    beta = _number(d.get("advantage_beta", GuideConfig.advantage_beta), "guide.advantage_beta", 0.0, 100.0)
    if beta > 0 and bc_lr == 0:
        raise ConfigError("guide.advantage_beta: advantage-weighted cloning needs guide.bc_learning_rate > 0")
    steps = _int(d.get("steps", GuideConfig.steps), "guide.steps", 0)
    if steps == 0 and bc_lr > 0:
        raise ConfigError("guide.bc_learning_rate: cloning needs guided transitions (guide.steps > 0)")
    labels = _choice(d.get("labels", GuideConfig.labels), "guide.labels", GUIDE_LABELS)
    after = _choice(d.get("after", GuideConfig.after), "guide.after", GUIDE_AFTER)
    actor_lr = _number(d.get("actor_learning_rate", GuideConfig.actor_learning_rate), "guide.actor_learning_rate", 0.0, 1.0)
    q_filter = d.get("q_filter", GuideConfig.q_filter)
    if not isinstance(q_filter, bool):
        raise ConfigError(f"guide.q_filter: expected true or false, got {q_filter!r}")
    for key, value, default in (("labels", labels, GuideConfig.labels), ("after", after, GuideConfig.after),
                                ("actor_learning_rate", actor_lr, GuideConfig.actor_learning_rate),
                                ("q_filter", q_filter, GuideConfig.q_filter)):
        if value != default and bc_lr == 0:
            raise ConfigError(f"guide.{key}: {value!r} is a cloning option; it needs guide.bc_learning_rate > 0")
    if q_filter and (after != "rl" or beta > 0):
        raise ConfigError("guide.q_filter: it filters the TD3+BC term, which only runs with guide.after: rl "
                          "and without guide.advantage_beta")
    return GuideConfig(steps=steps,
                       noise=_number(d.get("noise", GuideConfig.noise), "guide.noise", 0.0, 2.0),
                       bc_learning_rate=bc_lr, advantage_beta=beta,
                       bc_alpha=_number(d.get("bc_alpha", GuideConfig.bc_alpha), "guide.bc_alpha", 1e-6, 1e6),
                       actor_learning_rate=actor_lr, labels=labels, after=after, q_filter=q_filter)


def _check_guide(guide: GuideConfig, algorithm: str, hyper: Mapping[str, Any]) -> None:
    """The guide against the algorithm and its (resolved) hyperparameters."""
    if not guide.steps:
        return
    if algorithm not in OFF_POLICY:
        raise ConfigError(f"guide.steps: guided exploration needs an off-policy algorithm "
                          f"({', '.join(OFF_POLICY)}), got {algorithm}")
    if guide.bc_learning_rate > 0 and guide.steps <= hyper["learning_starts"]:
        raise ConfigError(f"guide.steps: cloning needs guided steps after learning starts "
                          f"(hyperparameters.learning_starts {hyper['learning_starts']}), got {guide.steps}")
    if guide.bc_learning_rate > 0 and hyper["buffer_size"] < guide.steps:
        raise ConfigError(f"hyperparameters.buffer_size: cloning reads the guided transitions from the replay "
                          f"buffer; it must hold guide.steps ({guide.steps}), got {hyper['buffer_size']}")


def learning_of(guide: GuideConfig, total_steps: int, residual: ResidualConfig = ResidualConfig(),
                recovery: RecoveryConfig = RecoveryConfig()) -> str:
    """What the actor of a run with ``guide`` learns from (:data:`LEARNING`): ``rl-residual`` for a
    residual learner; ``rl-recovery`` for a recovery learner; ``rl`` without a guide; ``clone`` when it clones the servo for every step it takes
    (a cloning guide that acts past ``total_steps``, or ``after: clone``); else ``rl-from-demos``."""
    if recovery.active:
        return "rl-recovery"
    if residual.active:
        return "rl-residual"
    if not guide.steps:
        return "rl"
    if guide.bc_learning_rate > 0 and (guide.after == "clone" or guide.steps >= total_steps):
        return "clone"
    return "rl-from-demos"


def _learning(value: Any, guide: GuideConfig, total_steps: int, residual: ResidualConfig,
              recovery: RecoveryConfig) -> str:
    """The config's ``learning``, checked against its guide, residual and recovery (derived when not given)."""
    derived = learning_of(guide, total_steps, residual, recovery)
    if value is None:
        return derived
    value = _choice(value, "learning", LEARNING)
    if value == "rl" and guide.steps:
        raise ConfigError(f"guide.steps: a pure-RL run (learning: rl) takes no guide or cloning; the servo acts "
                          f"for {guide.steps} steps here (set guide.steps: 0, or learning: {derived})")
    if value != derived:
        what = "recovery" if recovery.active else "residual" if residual.active else "guide"
        raise ConfigError(f"learning: {value!r} does not describe this run's {what}, which makes it {derived!r}")
    return value


def _residual_config(d: dict[str, Any]) -> ResidualConfig:
    config = ResidualConfig(**d)  # it checks its own values
    if not config.active:  # its other options would be dropped from the record, unused
        for name in (f.name for f in fields(ResidualConfig) if f.name != "scale"):
            if getattr(config, name) != getattr(ResidualConfig, name):
                raise ConfigError(f"residual.{name}: only with residual.scale > 0 (residual RL is off at scale 0)")
    return config


def _check_residual(env: str, algorithm: str, guide: GuideConfig, her: HerConfig | None) -> None:
    """A residual learner: SAC on a waypoint env (the servo's), without a guide or goal relabelling."""
    if algorithm != "SAC":
        raise ConfigError(f"residual: residual RL is built on SAC's actor, got algorithm {algorithm}")
    if not _has_reward_config(env):
        raise ConfigError(f"residual: the servo it corrects is the waypoint envs'; {env} has no waypoints")
    if guide.steps:
        raise ConfigError("guide.steps: a residual learner's servo acts at every step already; set guide.steps: 0")
    if her is not None:
        raise ConfigError("her: not with residual (the correction reads the flat observation the servo reads)")


def _check_recovery(env: str, algorithm: str, guide: GuideConfig, her: HerConfig | None, until: str,
                    mix_envs: tuple[Any, ...]) -> None:
    """A recovery learner: off-policy, on a waypoint env (the servo's), without a guide or other workers'
    envs (every episode starts at one of the main env's servo stalls); with a residual, SAC's."""
    if algorithm not in OFF_POLICY:
        raise ConfigError(f"recovery: only for the off-policy algorithms ({', '.join(sorted(OFF_POLICY))}), "
                          f"not {algorithm}")
    if not _has_reward_config(env):
        raise ConfigError(f"recovery: the servo whose stalls it starts from is the waypoint envs'; {env} has no waypoints")
    if guide.steps:
        raise ConfigError("guide.steps: a recovery learner acts from the servo's stalls on; set guide.steps: 0")
    if mix_envs:
        raise ConfigError("mix_envs: not with recovery (every worker starts at the main env's servo stalls)")
    if her is not None and until == "waypoint":
        raise ConfigError("her: not with recovery.until: waypoint (the hand-back's reward holds the servo's rest "
                          "of the episode, which relabelled goals would not)")


def _check_her(env: str, env_kwargs: Mapping[str, Any], reward: RewardConfig | None, algorithm: str,
               guide: GuideConfig) -> None:
    """Goal relabelling needs a waypoint env with the goal layout, a reward of the goals alone, an
    off-policy algorithm and no guide."""
    if reward is None:
        raise ConfigError(f"her: goal relabelling is for the waypoint envs; {env} has no waypoint goals")
    if reward.reached_credit != 0:
        raise ConfigError(f"reward.reached_credit: with her, the reward must be a function of the goals alone; "
                          f"set reached_credit: 0 (got {reward.reached_credit})")
    if algorithm not in OFF_POLICY:
        raise ConfigError(f"her: goal relabelling needs an off-policy algorithm ({', '.join(OFF_POLICY)}), "
                          f"got {algorithm}")
    for key, default in (("observation", "full"), ("orientation_repr", "rot6d")):
        if env_kwargs.get(key, default) != default:
            raise ConfigError(f"env_kwargs.{key}: with her, goals are read from the '{default}' observation, "
                              f"got {env_kwargs[key]!r}")
    if guide.steps:
        raise ConfigError("guide.steps: her trains from the reward alone; set guide.steps: 0")


def _mix_envs(src: Any, env: str, reward: RewardConfig | None, her: HerConfig | None,
              algorithm: str, guide: GuideConfig) -> tuple[MixEnv, ...]:
    """``mix_envs``: a list of ``{env, env_kwargs}``, each checked as the main env is (their number against
    ``n_envs``: :class:`TrainConfig`)."""
    if src is None:
        return ()
    if not isinstance(src, (list, tuple)):
        raise ConfigError(f"mix_envs: expected a list of {{env, env_kwargs}} mappings, got {type(src).__name__}")
    mixes = []
    for i, entry in enumerate(src):
        key = f"mix_envs[{i}]"
        if isinstance(entry, MixEnv):
            entry = entry.to_dict()
        d = _mapping(entry, key)
        _check_keys(d, ("env", "env_kwargs"), f"{key}.")
        if "env" not in d:
            raise ConfigError(f"{key}.env: missing (the env this worker runs)")
        name, kwargs = d["env"], _mapping(d.get("env_kwargs"), f"{key}.env_kwargs")
        try:
            _check_env(name, kwargs, prefix=f"{key}.env_kwargs")
        except ConfigError as e:
            message = str(e)
            raise ConfigError(message if message.startswith(key) else f"{key}.{message}") from None
        if _has_reward_config(name) != (reward is not None):
            raise ConfigError(f"{key}.env: {name} does not take {env}'s reward "
                              f"({'no waypoint reward' if reward is not None else 'a waypoint reward'})")
        if her is not None:
            try:
                _check_her(name, kwargs, reward, algorithm, guide)
            except ConfigError as e:
                raise ConfigError(f"{key}.{e}") from None
        mixes.append(MixEnv(env=name, env_kwargs=kwargs))
    return tuple(mixes)


def load_config(source: str | Path | Mapping[str, Any] | TrainConfig) -> TrainConfig:
    """Parse and validate a config from a YAML/JSON file or a mapping."""
    if isinstance(source, TrainConfig):
        return source
    if isinstance(source, (str, Path)):
        data = _read(Path(source))
    else:
        data = source
    data = _mapping(data, "config") if data is not None else {}
    known = {f.name for f in fields(TrainConfig)}
    _check_keys(data, known, "")

    env = data.get("env", "WaypointReach")
    env_kwargs = _mapping(data.get("env_kwargs"), "env_kwargs")
    _check_env(env, env_kwargs)

    reward_src = data.get("reward")
    if not _has_reward_config(env):
        if reward_src is not None:
            raise ConfigError(f"reward: {env} has no reward options (the waypoint envs' reward mapping); "
                              f"set its reward through env_kwargs, or leave reward out")
        reward = None
    elif isinstance(reward_src, RewardConfig):
        reward = reward_src
    else:
        try:
            reward = RewardConfig.from_dict(_mapping(reward_src, "reward"))
        except (TypeError, ValueError) as e:
            if isinstance(e, ConfigError):
                raise
            raise ConfigError(str(e)) from None

    algorithm = algorithm_name(data.get("algorithm", "SAC"))

    n_envs = _int(data.get("n_envs", 2), "n_envs", 1)
    given = _mapping(data.get("hyperparameters"), "hyperparameters")
    hyper = _resolve_hyperparameters(algorithm, given, n_envs)

    ev = _section(data, "eval", EvalConfig, lambda d: EvalConfig(
        every_steps=_int(d.get("every_steps", EvalConfig.every_steps), "eval.every_steps", 0),
        episodes=_int(d.get("episodes", EvalConfig.episodes), "eval.episodes", 1),
        seed=_int(d.get("seed", EvalConfig.seed), "eval.seed", 0),
        env_kwargs=_eval_env_kwargs(env, env_kwargs, d.get("env_kwargs"))))
    if ev.seed + ev.episodes >= EVAL_SEED_LIMIT:
        raise ConfigError(f"eval.seed: eval.seed + eval.episodes must be below {EVAL_SEED_LIMIT}, got "
                          f"{ev.seed} + {ev.episodes} (training envs use seeds from {EVAL_SEED_LIMIT} up)")

    total_steps = _int(data.get("total_steps", 300_000), "total_steps", 1)
    guide = _section(data, "guide", GuideConfig, _guide_config)
    _check_guide(guide, algorithm, hyper)
    residual = _section(data, "residual", ResidualConfig, _residual_config)
    her = her_config(data.get("her", False))
    if residual.active:
        _check_residual(env, algorithm, guide, her)
    recovery = _section(data, "recovery", RecoveryConfig, lambda d: RecoveryConfig(**d))
    learning = _learning(data.get("learning"), guide, total_steps, residual, recovery)

    if her is not None:
        _check_her(env, env_kwargs, reward, algorithm, guide)

    init_from = data.get("init_from")
    if init_from is not None and not (isinstance(init_from, str) and init_from.strip()):
        raise ConfigError(f"init_from: expected the path of a model zip or run directory, got {init_from!r}")
    init_optimizers = data.get("init_optimizers", False)
    if not isinstance(init_optimizers, bool):
        raise ConfigError(f"init_optimizers: expected true or false, got {init_optimizers!r}")
    if init_optimizers and init_from is None:
        raise ConfigError("init_optimizers: needs init_from (the model whose optimiser states to load)")
    critic_warmup_steps = _int(data.get("critic_warmup_steps", 0), "critic_warmup_steps", 0)
    if critic_warmup_steps and algorithm not in OFF_POLICY:
        raise ConfigError(f"critic_warmup_steps: only for the off-policy algorithms "
                          f"({', '.join(sorted(OFF_POLICY))}), not {algorithm}")
    if critic_warmup_steps and guide.steps:
        raise ConfigError("critic_warmup_steps: not with a guide (guide.steps > 0): its cloning steps move the "
                          "actor with their own optimiser")

    exploration = exploration_config(data.get("exploration"))
    check_exploration(exploration, algorithm, algorithm in OFF_POLICY)

    overlap = data.get("overlap", True)
    if not isinstance(overlap, bool):
        raise ConfigError(f"overlap: expected true or false, got {overlap!r}")

    mix_envs = _mix_envs(data.get("mix_envs"), env, reward, her, algorithm, guide)
    if recovery.active:
        _check_recovery(env, algorithm, guide, her, recovery.until, mix_envs)

    return TrainConfig(
        env=env, env_kwargs=env_kwargs, reward=reward, algorithm=algorithm, hyperparameters=hyper,
        total_steps=total_steps,
        seed=_int(data.get("seed", 0), "seed", 0), n_envs=n_envs, eval=ev,
        checkpoint_every_steps=_int(data.get("checkpoint_every_steps", 50_000), "checkpoint_every_steps", 0),
        her=her, learning=learning, init_from=init_from, init_optimizers=init_optimizers,
        critic_warmup_steps=critic_warmup_steps, guide=guide, exploration=exploration, overlap=overlap,
        residual=residual, recovery=recovery, mix_envs=mix_envs,
        given_hyperparameters=given,
    )
