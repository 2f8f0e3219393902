"""Load the policy that executes a template: a named policy of the env, the shipped agent, or a saved model.

The named policies (words, not model files) depend on the env, in one place, :func:`named_policies`:
``"servo"`` (the scripted servo) for the waypoint envs, ``"scripted"`` (optimal) and ``"random"`` for
``Push``. A name that belongs to another env is refused with :class:`PolicyLoadError` naming the env's
choices. Anything else is a model (``"agent"``, a file or a run directory).

A saved model is a stable-baselines3 zip with a sidecar ``<name>.meta.json`` beside it recording
the algorithm and the observation layout it was trained on; loading it for an environment with a
different layout fails with :class:`PolicyLoadError` naming both layouts.

Model files are untrusted input. stable-baselines3's own ``load`` unpickles (cloudpickle) objects from
the zip's ``data`` entry, and unpickling runs whatever code the file names. :func:`load_policy`
therefore never unpickles anything: it builds the network of the algorithm's ``MlpPolicy`` from plain
JSON (the sidecar meta, else the JSON-only fields of ``data``) and loads the weights ``policy.pth`` with
``torch.load(..., weights_only=True)``. A model whose network cannot be rebuilt that way (a pickled
``policy_kwargs``, a non-Box action space) is refused with :class:`PolicyLoadError`, never loaded through
pickle. Resuming a training run (``at-suite train --resume``) still uses sb3's ``load`` and the pickled
replay buffer: only resume runs you trust.
"""

from __future__ import annotations

import io
import json
import math
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from ..checks import in_interval, integer
from ..envs import EnvConfigError, ObservationSpec, check_env_kwargs, check_observation_options
from ..errors import ATSuiteError, ConfigError
from .algorithms import OFF_POLICY, algorithm_class, algorithm_name
from .checkpoints import file_sha256, latest_checkpoint
from .config import LEARNING as _LEARNING
from .servo import ServoPolicy

__all__ = ["PolicyLoadError", "zip_weights", "SHIPPED_BY_LEARNING", "SHIPPED_NAMES", "shipped_by_learning",
           "SHIPPED_AGENT", "SHIPPED_AGENTS", "SHIPPED_CLONE_WAYPOINT", "SHIPPED_RL_WAYPOINT",
           "SHIPPED_RL_WAYPOINT_BASE", "SHIPPED_RL_WAYPOINT_DOOR", "SHIPPED_PAPER_WAYPOINT", "SHIPPED_PUSH_WAYPOINT",
           "shipped_agent", "ModelMeta", "TrainedPolicy", "load_policy", "meta_path", "read_meta", "model_meta",
           "resolve_model_path", "network_model_path", "model_record", "observation_kwargs", "named_policies",
           "POLICY_NAMES"]

_SHIPPED = Path(__file__).resolve().parent / "shipped"

SHIPPED_CLONE_WAYPOINT = _SHIPPED / "waypoint_clone" / "waypoint_agent.zip"
"""The waypoint envs' ``"clone"`` model: a behaviour clone of the servo, trained on WaypointReach
(``configs/waypoint_agent.yaml``; its actor learned only by cloning)."""

SHIPPED_AGENTS: Mapping[str, Path] = {
    "Push": _SHIPPED / "push" / "push_agent.zip",
    "Navigation": _SHIPPED / "navigation" / "navigation_agent.zip",
    "SequentialReach": _SHIPPED / "sequential_reach" / "sequential_reach_agent.zip",
}
"""The shipped agent of each env that has its own (``"agent"`` elsewhere is :data:`SHIPPED_AGENT`)."""

SHIPPED_RL_WAYPOINT_BASE = _SHIPPED / "waypoint_rl" / "waypoint_rl_agent.zip"
"""SAC with goal relabelling on the target distribution (position, orientation and gripper rewarded;
``configs/waypoint_rl.yaml``), from the reward alone: the base of :data:`SHIPPED_RL_WAYPOINT`."""

SHIPPED_RL_WAYPOINT_DOOR = _SHIPPED / "waypoint_rl_door" / "waypoint_rl_door_agent.zip"
""":data:`SHIPPED_RL_WAYPOINT_BASE` fine-tuned from the reward alone with door workers
(``configs/waypoint_rl_door_budget.yaml``, its 12k-step checkpoint)."""

SHIPPED_RL_WAYPOINT = _SHIPPED / "waypoint_rl_interpolated" / "waypoint_rl_interpolated_agent.zip"
"""The waypoint envs' ``"rl"`` model: the weights ``0.25 * base + 0.75 * door fine-tune``
(:data:`SHIPPED_RL_WAYPOINT_BASE`, :data:`SHIPPED_RL_WAYPOINT_DOOR`; :mod:`.interpolation`), both
learned from the reward alone."""

SHIPPED_PAPER_WAYPOINT = _SHIPPED / "waypoint_paper" / "waypoint_paper_agent.zip"
"""The waypoint envs' ``"rl-paper"`` model: SAC with goal relabelling on the seed paper's setting (position
and gripper rewarded, orientation neither rewarded nor checked; ``configs/waypoint_paper.yaml``)."""

SHIPPED_PUSH_WAYPOINT = _SHIPPED / "waypoint_push" / "push_model.json"
"""The waypoint envs' ``"rl-push"`` model: the servo, and a push chosen when it is stuck by a value fitted
to each push's return (:mod:`.pushes`, ``at-suite train-pushes`` on WaypointReach)."""

SHIPPED_AGENT = SHIPPED_PUSH_WAYPOINT
"""``"agent"`` of the waypoint envs, the best measured of their shipped models: :data:`SHIPPED_PUSH_WAYPOINT`
(``rl-push``; docs/results.md compares them on the same held-out seeds)."""

SHIPPED_BY_LEARNING: Mapping[str, Mapping[str, Path]] = {
    "waypoint": {"clone": SHIPPED_CLONE_WAYPOINT, "rl": SHIPPED_RL_WAYPOINT, "rl-paper": SHIPPED_PAPER_WAYPOINT,
                 "rl-push": SHIPPED_PUSH_WAYPOINT},
    "Push": {"rl": SHIPPED_AGENTS["Push"]},
    "Navigation": {"rl": SHIPPED_AGENTS["Navigation"]},
    "SequentialReach": {"rl": SHIPPED_AGENTS["SequentialReach"]},
}
"""The shipped models by how their actor learned, or ``rl-paper`` (``rl``: from the reward alone;
``rl-paper``: from the reward alone, in the seed paper's setting, a setting rather than a way of learning;
``rl-from-demos``: the servo's demonstrations seeded it, the reward drove it after; ``rl-push``: the
servo acts, and the push it adds when stuck was chosen from the reward's returns; ``clone``: it cloned
the servo), per env (``"waypoint"``: every waypoint env). ``"agent"`` is the best measured one of each
env (:func:`shipped_agent`)."""

SHIPPED_NAMES = ("rl", "rl-paper", "rl-from-demos", "rl-push", "clone")
"""Model specs that name a shipped model by how it learned, or ``rl-paper`` (:data:`SHIPPED_BY_LEARNING`)."""

OBSERVATION_KWARGS = ("orientation_repr", "observation", "action_repr", "distance_sensors", "joint_ranges",
                      "action_range", "positions")
"""The env arguments a model's meta may set (``observation_kwargs``): the ones that decide the observation
layout, what an action means or the scene the policy learned (an env's ``POLICY_ARGUMENTS``)."""

_STRUCTURED_KWARGS = ("joint_ranges", "action_range", "positions")
"""Of :data:`OBSERVATION_KWARGS`, those whose value may also be null, a list or an object (the env's own
checker validates it); the others are a string or true/false."""


class PolicyLoadError(ATSuiteError, ValueError):
    """A policy cannot be loaded or does not fit the environment."""


# ------------------------------------------------------------------------------------------ named policies

def _servo(observation_spec: ObservationSpec, env: Any, seed: int | None) -> Any:
    return ServoPolicy(observation_spec)


def _scripted_push(observation_spec: ObservationSpec, env: Any, seed: int | None) -> Any:
    from .push_policies import ScriptedPushPolicy

    return ScriptedPushPolicy(getattr(_inner(env), "geometry", None), _push_action_repr(env))


def _random_push(observation_spec: ObservationSpec, env: Any, seed: int | None) -> Any:
    from .push_policies import RandomPushPolicy

    return RandomPushPolicy(seed, _push_action_repr(env))


def _inner(env: Any):
    """The robosuite env of a built gymnasium env (None for a name or None)."""
    return getattr(getattr(env, "unwrapped", None), "robosuite_env", None)


def _push_action_repr(env: Any) -> str:
    """The ``action_repr`` of a built Push env (``"angle"``, the default, for a name or None)."""
    return getattr(_inner(env), "action_repr", "angle")


class RandomPolicy:
    """Uniform random actions in a Box action space, from its own generator seeded by ``seed``
    (sb3's ``predict`` interface; ``deterministic`` is ignored: it is random either way)."""

    def __init__(self, action_space: Any, seed: int | None = None) -> None:
        self.low = np.asarray(action_space.low, dtype=np.float32)
        self.high = np.asarray(action_space.high, dtype=np.float32)
        self.rng = np.random.default_rng(seed)

    def predict(self, observation: Any, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, None]:
        """``(action, None)``: one action, or a batch of them for a batch of observations."""
        batch = np.ndim(observation) > 1
        shape = (len(observation), *self.low.shape) if batch else self.low.shape
        return self.rng.uniform(self.low, self.high, size=shape).astype(np.float32), None


def _random(observation_spec: ObservationSpec, env: Any, seed: int | None) -> Any:
    space = getattr(env, "action_space", None)
    if space is None:
        raise PolicyLoadError("policy: 'random' needs the built env (its action space), not only its name")
    return RandomPolicy(space, seed)


_WAYPOINT_POLICIES = {"servo": _servo}
_PUSH_POLICIES = {"scripted": _scripted_push, "random": _random_push}
_OTHER_POLICIES = {"random": _random}

POLICY_NAMES = frozenset(_WAYPOINT_POLICIES) | frozenset(_PUSH_POLICIES) | frozenset(_OTHER_POLICIES)
"""Every word that names a policy of some env rather than a model file."""


def _env_name(env: Any) -> str | None:
    return env if env is None or isinstance(env, str) else getattr(env.unwrapped, "env_name", None)


def named_policies(env: Any = None) -> dict[str, Any]:
    """The named policies of ``env`` (a registered env name, a built gymnasium env, or None for a waypoint
    env): name -> ``factory(observation_spec, env, seed)``. ``Push`` (and its subclasses) has
    ``scripted`` and ``random``; the waypoint envs ``servo``; any other env (``Navigation``) ``random``
    (uniform in its action space, seeded)."""
    from ..envs import WaypointEnv, env_class
    from ..envs.manipulation.push import Push

    name = _env_name(env)
    if name is not None:
        try:
            cls = env_class(name)
        except EnvConfigError:
            cls = None
        if cls is not None and issubclass(cls, Push):
            return dict(_PUSH_POLICIES)
        if cls is not None and not issubclass(cls, WaypointEnv):
            return dict(_OTHER_POLICIES)
    return dict(_WAYPOINT_POLICIES)


def _named(spec: Any, env: Any) -> Any:
    """The factory of ``spec`` when it names a policy of ``env``; None for a model spec;
    :class:`PolicyLoadError` for a name that belongs to another env."""
    if not isinstance(spec, str) or spec not in POLICY_NAMES:
        return None
    choices = named_policies(env)
    if spec not in choices:
        where = _env_name(env) or "this environment"
        raise PolicyLoadError(f"policy: '{spec}' is not a policy of {where}; choose "
                              f"{' or '.join(repr(c) for c in choices)}, or a model path")
    return choices[spec]


def meta_path(model_path: str | Path) -> Path:
    """Sidecar metadata file of a model zip: ``model.zip`` -> ``model.meta.json``."""
    p = Path(model_path)
    return p.with_name(p.name[:-4] + ".meta.json" if p.name.endswith(".zip") else p.name + ".meta.json")


def read_meta(model_path: str | Path) -> dict[str, Any]:
    """The sidecar metadata of a model as stored ({} when absent); :class:`PolicyLoadError` unless it is a
    JSON object. :func:`model_meta` validates the fields a policy is loaded from."""
    mp = meta_path(model_path)
    if not mp.is_file():
        return {}
    try:
        data = json.loads(mp.read_bytes())
    except (UnicodeDecodeError, json.JSONDecodeError) as e:
        where = f"{e.msg}, line {e.lineno} column {e.colno}" if isinstance(e, json.JSONDecodeError) else "not UTF-8"
        raise PolicyLoadError(f"{mp}: invalid JSON ({where})") from None
    except OSError as e:
        raise PolicyLoadError(f"{mp}: cannot read ({e.strerror or e})") from None
    if not isinstance(data, dict):
        raise PolicyLoadError(f"{mp}: expected a JSON object, got {type(data).__name__}")
    return data


@dataclass(frozen=True)
class ModelMeta:
    """The validated fields of a model's sidecar meta that loading it depends on (the rest is a record)."""

    algorithm: str = "SAC"
    """Canonical algorithm name (a zip without meta is taken as SAC)."""
    env: str | None = None
    """The registered env the model was trained on."""
    observation_layout: tuple[tuple[str, int], ...] | None = None
    """``(component, size)`` pairs of the observation the model reads."""
    observation_kwargs: tuple[tuple[str, Any], ...] = ()
    """Env arguments (:data:`OBSERVATION_KWARGS`) that give that layout, checked by the env's own checker."""
    policy_kwargs: Mapping[str, Any] | None = field(default=None, compare=False)
    """Keyword arguments of the policy network (``net_arch``...); ``None``: read from the zip's JSON."""
    action_space: tuple[tuple[float, ...], tuple[float, ...]] | None = None
    """``(low, high)`` of the Box action space; ``None``: read from the zip's JSON."""
    goal_conditioned: bool = False
    """Trained on the goal dict (:mod:`at_suite.envs.goal`, ``her``): loaded as ``MultiInputPolicy`` and
    run on the flat observation through :class:`~at_suite.envs.goal.GoalConditionedPolicy`."""
    learning: str | None = None
    """How its actor learned (``rl``, ``rl-from-demos``, ``rl-residual``, ``clone``), as its run recorded;
    None: not recorded."""
    residual_scale: float | None = None
    """A residual model's correction scale (:mod:`.residual`): it runs as the servo plus this times its
    output; None: the network's output is the action."""
    residual_hold: int = 1
    """A residual model's hold: the env steps each of its corrections is kept for."""
    recovery: Any = None
    """A recovery model's :class:`~.recovery.StallTest` (:mod:`.recovery`): it runs as the servo until the
    test fires, then as the network; None: the network acts throughout."""

    @classmethod
    def parse(cls, data: Mapping[str, Any], source: Path) -> ModelMeta:
        """Validate ``data`` (a meta JSON object); :class:`PolicyLoadError` ``"<source>: <field>: ..."``."""
        def bad(name: str, message: str) -> PolicyLoadError:
            return PolicyLoadError(f"{source}: {name}: {message}")

        try:
            algorithm = algorithm_name(data.get("algorithm", "SAC"))
        except ConfigError as e:
            raise bad("algorithm", e.detail) from None
        env = data.get("env")
        if env is not None and not isinstance(env, str):
            raise bad("env", f"expected an env name, got {env!r}")
        layout = data.get("observation_layout")
        if layout is not None:
            if not isinstance(layout, list) or not layout:
                raise bad("observation_layout", f"expected a list of [name, size] pairs, got {layout!r}")
            for i, item in enumerate(layout):
                if not (isinstance(item, list) and len(item) == 2 and isinstance(item[0], str) and item[0]
                        and type(item[1]) is int and item[1] > 0):
                    raise bad(f"observation_layout[{i}]", f"expected [name, positive size], got {item!r}")
            layout = tuple((name, size) for name, size in layout)
            if len({name for name, _ in layout}) != len(layout):
                raise bad("observation_layout", "a component is listed twice")
        kwargs = data.get("observation_kwargs", {})
        if not isinstance(kwargs, dict):
            raise bad("observation_kwargs", f"expected an object, got {kwargs!r}")
        for key, value in kwargs.items():
            if key not in OBSERVATION_KWARGS:
                raise bad(f"observation_kwargs.{key}", f"not an observation argument; expected "
                                                       f"{', '.join(OBSERVATION_KWARGS)}")
            if key in _STRUCTURED_KWARGS:
                if not (value is None or isinstance(value, (str, list, dict))):
                    raise bad(f"observation_kwargs.{key}", f"expected null, a string, a list or an object, "
                                                           f"got {value!r}")
            elif not isinstance(value, (str, bool)):
                raise bad(f"observation_kwargs.{key}", f"expected a string or true/false, got {value!r}")
        try:
            check_observation_options(**{k: v for k, v in kwargs.items() if k in ("orientation_repr", "observation")})
            if env is not None:
                check_env_kwargs(env, kwargs)
        except EnvConfigError as e:  # its message starts with the argument's name
            if e.field == "env":
                raise bad("env", e.detail) from None
            raise PolicyLoadError(f"{source}: observation_kwargs.{e}") from None
        policy_kwargs = data.get("policy_kwargs")
        if policy_kwargs is not None:
            policy_kwargs = _plain_policy_kwargs(policy_kwargs, lambda m: bad("policy_kwargs", m))
        action_space = data.get("action_space")
        if action_space is not None:
            if not isinstance(action_space, dict) or set(action_space) != {"low", "high"}:
                raise bad("action_space", f"expected {{\"low\": [...], \"high\": [...]}}, got {action_space!r}")
            action_space = _box_bounds(action_space["low"], action_space["high"], lambda m: bad("action_space", m))
        goal = data.get("goal_conditioned", False)
        if not isinstance(goal, bool):
            raise bad("goal_conditioned", f"expected true or false, got {goal!r}")
        if goal and layout is None:
            raise bad("observation_layout", "a goal-conditioned model needs the flat layout its goals are read from")
        learning = data.get("learning")
        if learning is not None and learning not in _LEARNING:
            raise bad("learning", f"expected {', '.join(map(repr, _LEARNING))}, got {learning!r}")
        residual = data.get("residual")
        scale, hold = None, 1
        if residual is not None:
            if not isinstance(residual, dict):
                raise bad("residual", f"expected an object with the correction's scale, got {residual!r}")
            scale = in_interval(f"{source}: residual.scale", residual.get("scale"), PolicyLoadError, 0.0, 1.0,
                                low_open=True)
            if goal:
                raise bad("residual", "a residual model reads the flat observation, not goals")
            if learning not in (None, "rl-residual", "rl-recovery"):
                raise bad("learning", f"a residual model learned 'rl-residual' (or 'rl-recovery'), got {learning!r}")
            hold = integer(f"{source}: residual.hold", residual.get("hold", 1), PolicyLoadError, 1,
                           integral_floats=False)
        recovery = data.get("recovery")
        if recovery is None and learning == "rl-recovery":
            raise bad("recovery", "a model that learned 'rl-recovery' runs with its stall test, and this meta has none")
        if recovery is not None:
            from .recovery import StallTest

            fields_ = {"margin", "steps", "lower", "upper"}
            if not isinstance(recovery, dict) or not fields_ <= set(recovery) <= fields_ | {"until"}:
                raise bad("recovery", f"expected an object with {', '.join(sorted(fields_))} (and until), got {recovery!r}")
            if learning not in (None, "rl-recovery"):
                raise bad("learning", f"a recovery model learned 'rl-recovery', got {learning!r}")
            try:
                recovery = StallTest(**recovery)
            except ConfigError as e:
                raise PolicyLoadError(f"{source}: {e}") from None
        return cls(algorithm=algorithm, env=env, observation_layout=layout,
                   observation_kwargs=tuple(kwargs.items()), policy_kwargs=policy_kwargs, action_space=action_space,
                   goal_conditioned=goal, learning=learning, residual_scale=scale, residual_hold=hold,
                   recovery=recovery)


def model_meta(model_path: str | Path) -> ModelMeta:
    """The validated sidecar meta of a model (defaults when there is none)."""
    return ModelMeta.parse(read_meta(model_path), meta_path(model_path))


def shipped_agent(env: Any = None) -> Path:
    """The shipped agent of ``env`` (a registered name, a built gymnasium env or None: a waypoint env)."""
    return SHIPPED_AGENTS.get(_env_name(env), SHIPPED_AGENT)


def shipped_by_learning(env: Any = None) -> Mapping[str, Path]:
    """The shipped models of ``env`` by how they learned (:data:`SHIPPED_BY_LEARNING`)."""
    name = _env_name(env)
    return SHIPPED_BY_LEARNING.get(name, {}) if name in SHIPPED_AGENTS else SHIPPED_BY_LEARNING["waypoint"]


def resolve_model_path(spec: str | Path | None, env: Any = None) -> Path:
    """The model file a policy spec names: a zip (its sidecar meta is :func:`read_meta` of the result) or a
    push model's JSON (:mod:`.pushes`; :func:`network_model_path` refuses those).

    A run directory gives its ``best_model.zip``, else ``final_model.zip``, else its latest
    ``checkpoints/step_<N>.zip``; a file gives itself; ``"agent"``/``None`` the shipped agent of ``env``
    (:func:`shipped_agent`); ``"rl"``, ``"rl-paper"``, ``"rl-from-demos"``, ``"rl-push"`` (a push model's
    JSON), ``"clone"`` the shipped model of ``env`` that learned so (:func:`shipped_by_learning`; a file or
    directory of that name wins). Raises :class:`PolicyLoadError` when there is no such model.
    """
    if isinstance(spec, str) and spec in POLICY_NAMES:
        raise PolicyLoadError(f"policy: '{spec}' is a named policy (see named_policies), not a model file")
    if isinstance(spec, str) and spec in SHIPPED_NAMES and not Path(spec).exists():
        shipped = shipped_by_learning(env)
        if spec not in shipped or not shipped[spec].is_file():
            where = _env_name(env) or "the waypoint envs"
            have = ", ".join(repr(k) for k in shipped) or "none"
            raise PolicyLoadError(f"policy: no shipped {spec!r} model for {where} (shipped: {have}, and 'agent', "
                                  f"the best of them); pass one of those or a model path")
        return shipped[spec]
    if spec in (None, "agent"):
        path = shipped_agent(env)
        if not path.is_file():
            choices = " or ".join(repr(c) for c in named_policies(env))
            raise PolicyLoadError(f"policy: no shipped agent at {path}; pass {choices} or a model path")
        return path
    path = Path(spec)
    if path.is_dir():
        for name in ("best_model.zip", "final_model.zip"):
            if (path / name).is_file():
                return path / name
        ckpt = latest_checkpoint(path)
        if ckpt is None:
            raise PolicyLoadError(f"policy: no best_model.zip, final_model.zip or checkpoints/step_*.zip in {spec}")
        return ckpt
    if not path.is_file():
        raise PolicyLoadError(f"policy: no such model file: {spec}")
    return path


def model_record(spec: str | Path | None, env: Any = None) -> dict[str, Any] | None:
    """What ``spec`` resolves to, for a results record: None for a named policy (:func:`named_policies`),
    else ``{"path", "sha256", "learning"}`` of the model file (a zip or a push model's JSON; ``learning`` as
    its meta or file records it, None when it records none). :class:`PolicyLoadError` when there is no such
    model; the file's contents are checked by :func:`load_policy`, not here."""
    if _named(spec, env) is not None:
        return None
    path = _push_model_path(spec, env)
    if path is not None:
        from .pushes import PUSH_LEARNING

        learning = PUSH_LEARNING  # the one a push model's file may record (load_push_model checks it)
    else:
        path = resolve_model_path(spec, env)
        learning = model_meta(path).learning
    return {"path": str(path), "sha256": file_sha256(path), "learning": learning}


def network_model_path(spec: str | Path | None, env: Any = None) -> Path:
    """:func:`resolve_model_path` for a use that needs a network's weights (warm starts, interpolation):
    :class:`PolicyLoadError` when ``spec`` names a push model, which holds the servo and a push value, no
    actor to load."""
    push = _push_model_path(spec, env)  # a push model's file, its run directory or a shipped name of one
    if push is not None:
        raise PolicyLoadError(f"policy: {str(spec)!r} is {push}, a push model (the servo and a learned push, "
                              f"at_suite.agents.pushes) with no network weights to load; name a model zip, a "
                              f"run directory of at-suite train or 'clone'/'rl'")
    return resolve_model_path(spec, env)


def observation_kwargs(spec: str | Path | None, env: str | None = None) -> dict[str, Any]:
    """Env arguments that give the observation layout a policy needs ({} for a named policy, a push model
    (:mod:`.pushes`, the default layout) or a model without meta).

    ``make_gymnasium_env(env, **observation_kwargs(spec, env))`` builds an env that ``load_policy(spec, ...,
    env=env)`` fits. The arguments are validated by the env's own checker first: a missing model, a meta
    that is not valid, a name that is not a policy of ``env`` (see :func:`named_policies`) or a model whose
    observation arguments ``env`` does not take raises :class:`PolicyLoadError` before any env is built.
    """
    if _named(spec, env) is not None or _push_model_path(spec, env) is not None:  # a push model reads the default
        return {}
    path = resolve_model_path(spec, env)
    meta = model_meta(path)
    kwargs = dict(meta.observation_kwargs)
    if env is not None and kwargs:
        try:
            check_env_kwargs(env, kwargs)
        except EnvConfigError as e:
            raise PolicyLoadError(f"policy: {path.name} was trained on {meta.env or 'another env'}, whose "
                                  f"observation {env} does not give ({e}); {env}'s named policies: "
                                  f"{', '.join(named_policies(env))}") from None
    return kwargs


@dataclass(frozen=True, eq=False)
class TrainedPolicy:
    """A trained stable-baselines3 policy network, loaded from its weights alone: sb3's ``predict``
    without the learner (no optimiser state, replay buffer or schedules)."""

    algorithm: str
    """The algorithm that trained it (canonical name)."""
    policy: Any
    """The sb3 policy module (``<algorithm>.policy_aliases["MlpPolicy"]``), in evaluation mode."""
    path: Path
    """The model zip it was loaded from."""

    @property
    def observation_space(self):
        """Box of the model's input size, unbounded (the bounds play no part in ``predict``)."""
        return self.policy.observation_space

    @property
    def action_space(self):
        """The Box action space it was trained with; ``predict`` maps the network's output into it."""
        return self.policy.action_space

    def predict(self, observation, state: Any = None, episode_start: Any = None,
                deterministic: bool = False) -> tuple[Any, Any]:
        """stable-baselines3's ``model.predict``: ``(action, state)``."""
        return self.policy.predict(observation, state, episode_start, deterministic)


def load_policy(spec: str | Path | None, observation_spec: ObservationSpec, device: str = "cpu", *,
                env: Any = None, seed: int | None = None) -> tuple[Any, str]:
    """``(policy, name)`` for ``spec``: a named policy of ``env`` (:func:`named_policies`: ``"servo"``;
    ``"scripted"``, ``"random"`` for Push), ``"agent"``/``None`` (the shipped agent) or a model path (a
    file, or a run directory resolved by :func:`resolve_model_path`).

    ``env`` is the env name or the built gymnasium env (None: a waypoint env); Push's scripted policy
    takes the geometry of a built env, its random policy is seeded by ``seed``. A name that is not one of
    ``env``'s policies raises :class:`PolicyLoadError` naming its choices. A model is a
    :class:`TrainedPolicy` built from the meta and the zip's weights, never unpickled (see the module
    docstring); :class:`PolicyLoadError` names the file and the field for anything it cannot use.
    """
    factory = _named(spec, env)
    if factory is not None:
        return factory(observation_spec, env, seed), str(spec)
    name = "agent" if spec in (None, "agent") else str(spec)
    push = _push_model_path(spec, env)
    if push is not None:
        return _push_policy(push, observation_spec), name
    path = resolve_model_path(spec, env)
    meta = model_meta(path)
    layout = meta.observation_layout
    if layout is not None and [list(c) for c in layout] != observation_spec.to_list():
        raise PolicyLoadError(
            f"policy: {path.name} was trained on observation layout {_fmt_layout(layout)}, "
            f"but this environment gives {_fmt_layout(observation_spec.to_list())}; "
            "train for this layout or build the env with the model's observation_kwargs "
            "(orientation_repr, observation; at-suite run/evaluate read them from the model's .meta.json)")
    try:
        cls = algorithm_class(meta.algorithm)
    except ConfigError as e:
        raise PolicyLoadError(f"policy: {path.name}: {e}") from None
    policy = _load_network(path, cls, meta, device, observation_spec)
    if meta.recovery is not None:
        from .recovery import RecoveryPolicy

        inner = _network_policy(policy, path, meta, observation_spec)
        try:
            return RecoveryPolicy(inner, observation_spec, meta.recovery), name
        except ConfigError as e:
            raise PolicyLoadError(f"policy: {path.name} is a recovery model of the servo: {e}") from None
    return _network_policy(policy, path, meta, observation_spec), name


def _push_model_path(spec: Any, env: Any = None) -> Path | None:
    """The push model (:mod:`.pushes`) ``spec`` names: a run directory of ``at-suite train-pushes``, its
    ``push_model.json``, or a shipped name of ``env`` whose model is one (``rl-push``, and ``agent`` of the
    waypoint envs); None for anything else."""
    from .push_training import PUSH_MODEL_FILE

    if spec in (None, "agent") or (isinstance(spec, str) and spec in SHIPPED_NAMES and not Path(spec).exists()):
        path = resolve_model_path(spec, env)  # the shipped model ("agent" is never a folder), or PolicyLoadError
        return path if path.suffix == ".json" else None
    if not isinstance(spec, (str, Path)):
        return None
    path = Path(spec)
    if path.is_dir() and (path / PUSH_MODEL_FILE).is_file():
        return path / PUSH_MODEL_FILE
    return path if path.suffix == ".json" and path.is_file() else None


def _push_policy(path: Path, observation_spec: ObservationSpec) -> Any:
    from .pushes import PushModelError, PushRecoveryPolicy, load_push_model

    try:
        value, config, record = load_push_model(path)
    except PushModelError as e:
        raise PolicyLoadError(f"policy: {e}") from None
    layout = record.get("observation_layout")
    if layout is not None and [list(c) for c in layout] != observation_spec.to_list():
        raise PolicyLoadError(f"policy: {path} was trained on observation layout {_fmt_layout(layout)}, but this "
                              f"environment gives {_fmt_layout(observation_spec.to_list())}")
    try:
        return PushRecoveryPolicy(value, observation_spec, config)
    except ConfigError as e:
        raise PolicyLoadError(f"policy: {path} is a push recovery model of the servo: {e}") from None


def _network_policy(policy: Any, path: Path, meta: ModelMeta, observation_spec: ObservationSpec) -> Any:
    """The loaded network as a policy on the flat observation (goal-conditioned, residual or plain)."""
    if meta.goal_conditioned:
        from ..envs.goal import GoalConditionedPolicy

        return GoalConditionedPolicy(TrainedPolicy(algorithm=meta.algorithm, policy=policy, path=path),
                                     observation_spec)
    shape = policy.observation_space.shape
    if shape != (observation_spec.size,):
        raise PolicyLoadError(f"policy: {path.name} expects observations of shape {shape}, "
                              f"this environment gives ({observation_spec.size},)")
    trained = TrainedPolicy(algorithm=meta.algorithm, policy=policy, path=path)
    if meta.residual_scale is not None:
        from .residual import RESIDUAL_DIMS, ResidualPolicy

        if policy.action_space.shape != (RESIDUAL_DIMS,):
            raise PolicyLoadError(f"policy: {path.name} is a residual model, but its network outputs "
                                  f"{policy.action_space.shape[0]} actions, not the {RESIDUAL_DIMS} a correction has")
        try:
            return ResidualPolicy(trained, observation_spec, meta.residual_scale, meta.residual_hold)
        except ConfigError as e:
            raise PolicyLoadError(f"policy: {path.name} is a residual model of the servo: {e}") from None
    return trained


# ------------------------------------------------------------------------------------------ weights only

def _read_zip(path: Path, device: str = "cpu") -> tuple[dict[str, Any], dict[str, Any]]:
    """``(data, state)`` of a model zip: its ``data`` entry's plain JSON and its ``policy.pth`` weights
    (a state dict of tensors, loaded weights-only); :class:`PolicyLoadError` naming the file otherwise."""
    import torch

    def bad(message: str) -> PolicyLoadError:
        return PolicyLoadError(f"policy: {path}: {message}")

    try:
        with zipfile.ZipFile(path) as archive:
            names = set(archive.namelist())
            data = json.loads(archive.read("data")) if "data" in names else {}
            weights = archive.read("policy.pth") if "policy.pth" in names else None
    except (zipfile.BadZipFile, zipfile.LargeZipFile, OSError, EOFError, ValueError) as e:
        raise bad(f"not a readable model zip ({_first_line(e)})") from None
    if weights is None:
        raise bad("no policy.pth (the network's weights) in the zip; not a stable-baselines3 model")
    if not isinstance(data, dict):
        raise bad("its data entry is not a JSON object")
    try:
        state = torch.load(io.BytesIO(weights), map_location=device, weights_only=True)
    except Exception as e:  # torch raises UnpicklingError, RuntimeError... for a corrupt or non-tensor file
        raise bad(f"policy.pth is not a weights-only state dict ({_first_line(e)})") from None
    if not isinstance(state, dict) or not all(isinstance(v, torch.Tensor) for v in state.values()):
        raise bad("policy.pth is not a state dict of tensors")
    return data, state


def zip_weights(path: str | Path, device: str = "cpu") -> dict[str, Any]:
    """The policy weights (``policy.pth``, a state dict of tensors) of a model zip, loaded weights-only."""
    return _read_zip(Path(path), device)[1]


def _load_network(path: Path, cls: type, meta: ModelMeta, device: str, spec: ObservationSpec):
    """The ``MlpPolicy`` network of ``cls`` (``MultiInputPolicy`` on the goal dict for a goal-conditioned
    model) described by ``meta`` and the zip's plain JSON, with the zip's ``policy.pth`` weights
    (strictly: every tensor, each of the right shape)."""
    import gymnasium
    import numpy as np

    def bad(message: str) -> PolicyLoadError:
        return PolicyLoadError(f"policy: {path}: {message}")

    data, state = _read_zip(path, device)
    policy_cls = cls.policy_aliases["MultiInputPolicy" if meta.goal_conditioned else "MlpPolicy"]
    trained_with = data.get("policy_class")  # pickled; its module is written beside the pickle as text
    if isinstance(trained_with, dict) and trained_with.get("__module__") not in (None, policy_cls.__module__):
        raise bad(f"trained with a policy class from {trained_with['__module__']}; only {cls.__name__}'s "
                  f"MlpPolicy ({policy_cls.__module__}) loads from weights")
    if meta.policy_kwargs is not None:
        kwargs = dict(meta.policy_kwargs)
    else:
        kwargs = _plain_policy_kwargs(data.get("policy_kwargs", {}), lambda m: bad(f"policy_kwargs: {m}"))
    if meta.algorithm not in OFF_POLICY and "use_sde" not in kwargs:  # on-policy: an algorithm argument
        use_sde = data.get("use_sde", False)
        if not isinstance(use_sde, bool):
            raise bad(f"use_sde: expected true or false, got {use_sde!r}")
        kwargs["use_sde"] = use_sde
    low, high = meta.action_space or _zip_action_space(data.get("action_space"), bad)
    if meta.goal_conditioned:
        from ..envs.goal import GoalLayoutError, goal_layout, goal_observation_space

        recorded = read_meta(path).get("goal_layout")  # a meta without it: the weights' shapes decide
        if recorded is not None and recorded != goal_layout():
            raise bad(f"trained on goals {_fmt_layout(recorded)}, but at_suite's goals are "
                      f"{_fmt_layout(goal_layout())}; train it anew")
        try:
            observation_space = goal_observation_space(spec)
        except GoalLayoutError as e:
            raise bad(f"goal-conditioned, but {e}") from None
        n_obs = spec.size
    else:
        n_obs = _model_input_size(meta, data, bad)
        observation_space = gymnasium.spaces.Box(-np.inf, np.inf, (n_obs,), np.float32)
    action_space = gymnasium.spaces.Box(np.array(low, np.float32), np.array(high, np.float32), dtype=np.float32)
    try:
        policy = policy_cls(observation_space, action_space, _no_learning, **kwargs)
    except Exception as e:  # sb3 raises TypeError/ValueError/... for arguments it cannot use
        raise bad(f"cannot build {policy_cls.__name__} from policy_kwargs {kwargs!r} ({_first_line(e)})") from None
    try:
        policy.load_state_dict(state)
    except RuntimeError as e:
        raise bad(f"policy.pth does not fit {policy_cls.__name__}(policy_kwargs={kwargs!r}, "
                  f"{'the goal dict of ' if meta.goal_conditioned else ''}{n_obs} observations, {action_space.shape[0]} actions): {_first_line(e)}") from None
    policy.set_training_mode(False)
    return policy.to(device)


def _no_learning(_progress: float) -> float:
    """The learning-rate schedule of a policy that is only evaluated."""
    return 0.0


def _plain_policy_kwargs(value: Any, bad) -> dict[str, Any]:
    """``policy_kwargs`` as plain JSON (names, numbers, lists of them); a pickled value is refused."""
    if not isinstance(value, dict):
        raise bad(f"expected an object, got {value!r}")
    if ":serialized:" in value:
        raise bad("stored pickled (a class or function in it); pickles are never loaded")
    return json.loads(json.dumps(value))  # a deep, plain copy


def _zip_action_space(value: Any, bad) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """``(low, high)`` of the zip's Box action space, from the text sb3 writes beside its pickle."""
    kind = value.get(":type:") if isinstance(value, dict) else value
    if kind != "<class 'gymnasium.spaces.box.Box'>":
        raise bad(f"action_space: only a Box action space loads from weights, got {kind!r}")
    return _box_bounds(_array_text(value.get("low"), bad), _array_text(value.get("high"), bad),
                       lambda m: bad(f"action_space: {m}"))


def _array_text(text: Any, bad) -> list[float]:
    """The numbers of a 1-d numpy array's text (``"[-1. -1.  1.]"``)."""
    if not (isinstance(text, str) and text.startswith("[") and text.endswith("]")) or "..." in text:
        raise bad(f"action_space: expected the text of its bounds, got {text!r}")
    try:
        return [float(x) for x in text[1:-1].split()]
    except ValueError:
        raise bad(f"action_space: unreadable bounds {text!r}") from None


def _box_bounds(low: Any, high: Any, bad) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """Validated ``(low, high)``: equal-length lists of finite numbers, ``low < high``."""
    for name, values in (("low", low), ("high", high)):
        if not (isinstance(values, list) and values and all(type(v) in (int, float) and math.isfinite(v)
                                                            for v in values)):
            raise bad(f"{name}: expected a list of finite numbers, got {values!r}")
    if len(low) != len(high) or not all(lo < hi for lo, hi in zip(low, high)):
        raise bad(f"low {low} and high {high} must have one low < high per action")
    return tuple(float(v) for v in low), tuple(float(v) for v in high)


def _model_input_size(meta: ModelMeta, data: Mapping[str, Any], bad) -> int:
    """The model's observation size: its meta layout's, else the zip's observation space shape (plain JSON)."""
    space = data.get("observation_space")
    shape = space.get("_shape") if isinstance(space, dict) else None
    from_zip = shape[0] if isinstance(shape, list) and len(shape) == 1 and type(shape[0]) is int else None
    if meta.observation_layout is None:
        if from_zip is None or from_zip <= 0:
            raise bad("no observation_layout in the .meta.json and no 1-d observation shape in the zip")
        return from_zip
    size = sum(n for _, n in meta.observation_layout)
    if from_zip is not None and from_zip != size:
        raise bad(f"the .meta.json's observation_layout has {size} values, the zip's observation space {from_zip}")
    return size


def _first_line(e: BaseException) -> str:
    text = str(e).strip()
    return text.splitlines()[0] if text else type(e).__name__


def _fmt_layout(layout) -> str:
    return "[" + ", ".join(f"{n}:{k}" for n, k in layout) + "]"
