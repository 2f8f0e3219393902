"""A sweep spec (YAML/JSON) parsed at the boundary into frozen dataclasses.

A spec has an ``evaluate`` section (evaluation cells), a ``train`` section (training trials), or both::

    evaluate:
      seeds: {start: 100, episodes: 100}   # every cell's, unless a cell gives its own
      chunk: 25                            # episodes per Ray task (default: a cell's episodes in one task)
      num_cpus: 1                          # per task
      max_retries: 2                       # Ray retries of a task that crashed or raised
      cells:
        - {env: WaypointReach, env_kwargs: {n_waypoints: 3}, policy: [servo, agent]}
        - {template: ball_valve, action: [push_turn, grasp_turn], policy: [servo, agent]}
    train:
      config: ../configs/paper_reward_study.yaml   # relative to the spec file
      seeds: [0, 1, 2]
      steps: 200000                        # total_steps of every trial (default: the config's)
      grid: {hyperparameters.learning_rate: [0.001, 0.0003]}   # product of dotted-key values
      trials:                              # and/or named override sets
        - {name: eq10, overrides: {reward: {...}}}

A cell entry whose ``action``, ``policy`` (``model`` is the same key) or ``seeds`` is a list expands to
one cell per combination. A cell names an ``env`` (with ``action``: of the env's default template) or a
``template`` (its env is the template's); ``env_kwargs``, ``horizon`` and ``robot`` are passed to the env
as ``at-suite evaluate`` passes ``--horizon`` / ``--robot``. Every problem raises
:class:`~at_suite.errors.ConfigError` whose message starts with the field's path
(``evaluate.cells[2].policy: ...``).
"""

from __future__ import annotations

import hashlib
import itertools
import json
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..checks import integer, known_keys, mapping
from ..errors import ConfigError
from ..frozen import freeze, thaw

__all__ = ["SeedRange", "EvalCell", "EvalSweep", "Trial", "TrainSweep", "SweepSpec", "load_sweep",
           "parse_sweep"]


@dataclass(frozen=True)
class SeedRange:
    """Episodes ``start, start + 1, ..., start + episodes - 1`` (``at-suite evaluate --seed --episodes``)."""

    start: int = 0
    episodes: int = 20

    def chunks(self, size: int | None) -> list["SeedRange"]:
        """The range cut into consecutive ranges of at most ``size`` episodes (None: one range)."""
        size = self.episodes if size is None else size
        return [SeedRange(s, min(size, self.start + self.episodes - s))
                for s in range(self.start, self.start + self.episodes, size)]


@dataclass(frozen=True)
class EvalCell:
    """One evaluation: a task (``env``, ``template``, ``action``, ``env_kwargs``, ``horizon``, ``robot``),
    a policy spec (as ``at-suite evaluate --model``) and its seeds."""

    env: str
    template: str | None
    action: str | None
    policy: str
    seeds: SeedRange
    env_kwargs: Mapping[str, Any] = field(default_factory=dict)
    horizon: int | None = None
    robot: str | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "env_kwargs", freeze(self.env_kwargs))

    def to_dict(self) -> dict[str, Any]:
        return {"env": self.env, "template": self.template, "action": self.action, "policy": self.policy,
                "seeds": {"start": self.seeds.start, "episodes": self.seeds.episodes},
                "env_kwargs": thaw(self.env_kwargs), "horizon": self.horizon, "robot": self.robot}

    @property
    def label(self) -> str:
        """``template:action/policy`` (or ``env/policy``) and the seeds, as the table prints it."""
        task = f"{self.template}:{self.action}" if self.template else self.env
        return f"{task}/{self.policy} seeds {self.seeds.start}+{self.seeds.episodes}"

    @property
    def cell_id(self) -> str:
        """A file-name-safe id: the readable task and policy, then a hash of everything that defines
        the cell (a changed cell gets a new id, so a rerun never takes an old result for it)."""
        digest = hashlib.sha1(json.dumps(self.to_dict(), sort_keys=True).encode()).hexdigest()[:10]
        task = f"{self.template}-{self.action}" if self.template else self.env
        slug = re.sub(r"[^A-Za-z0-9_.-]+", "_", f"{task}-{Path(self.policy).stem or self.policy}")
        return f"{slug[:60]}-{digest}"


@dataclass(frozen=True)
class EvalSweep:
    """The evaluation cells and how they run: ``chunk`` episodes per Ray task (None: a whole cell),
    ``num_cpus`` per task, ``max_retries`` Ray retries of a task."""

    cells: tuple[EvalCell, ...]
    chunk: int | None = None
    num_cpus: float = 1.0
    max_retries: int = 2


@dataclass(frozen=True)
class Trial:
    """One training run: its name (the run directory under ``DIR/trials``), its config as a mapping
    (the base config with the trial's overrides; checked by :func:`at_suite.agents.config.load_config`)
    and its seed."""

    name: str
    config: Mapping[str, Any]
    seed: int

    def __post_init__(self) -> None:
        object.__setattr__(self, "config", freeze(self.config))


@dataclass(frozen=True)
class TrainSweep:
    """The training trials; ``steps`` the total steps of each (None: the config's), ``num_cpus`` and
    ``num_gpus`` the resources of each Tune trial."""

    trials: tuple[Trial, ...]
    steps: int | None = None
    num_cpus: float = 1.0
    num_gpus: float = 0.0


@dataclass(frozen=True)
class SweepSpec:
    evaluate: EvalSweep | None = None
    train: TrainSweep | None = None
    source: str | None = None
    """The spec file, when read from one."""


_TOP_KEYS = ("evaluate", "train")
_EVAL_KEYS = ("seeds", "chunk", "num_cpus", "max_retries", "cells")
_CELL_KEYS = ("env", "template", "action", "policy", "model", "seeds", "env_kwargs", "horizon", "robot")
_TRAIN_KEYS = ("config", "seeds", "steps", "grid", "trials", "num_cpus", "num_gpus")
_TRIAL_KEYS = ("name", "overrides")


def load_sweep(path: str | Path) -> SweepSpec:
    """Read and parse a spec file (YAML or JSON); relative paths in it are relative to its folder."""
    import yaml

    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as e:
        raise ConfigError(f"{path}: {e.strerror or e}") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as e:
        raise ConfigError(f"{path}: not valid YAML ({str(e).splitlines()[0]})") from None
    try:
        spec = parse_sweep(data, base=path.parent)
    except ConfigError as e:
        raise ConfigError(f"{path}: {e}") from None
    return SweepSpec(spec.evaluate, spec.train, source=str(path))


def parse_sweep(data: Any, base: str | Path = ".") -> SweepSpec:
    """A :class:`SweepSpec` from a mapping (a parsed spec file); ``base`` resolves relative paths."""
    data = mapping("spec", {} if data is None else data, ConfigError)
    known_keys("", data, _TOP_KEYS, ConfigError)
    if not any(k in data for k in _TOP_KEYS):
        raise ConfigError("spec: needs an 'evaluate' or a 'train' section")
    base = Path(base)
    return SweepSpec(evaluate=_evaluate(data["evaluate"], base) if "evaluate" in data else None,
                     train=_train(data["train"], base) if "train" in data else None)


def _seeds(value: Any, name: str) -> SeedRange:
    d = mapping(name, value, ConfigError)
    known_keys(f"{name}.", d, ("start", "episodes"), ConfigError)
    return SeedRange(start=integer(f"{name}.start", d.get("start", 0), ConfigError, 0),
                     episodes=integer(f"{name}.episodes", d.get("episodes", 20), ConfigError, 1))


def _resources(name: str, value: Any) -> float:
    from ..checks import non_negative

    return non_negative(name, value, ConfigError)


def _as_list(value: Any) -> list:
    return list(value) if isinstance(value, (list, tuple)) else [value]


def _evaluate(value: Any, base: Path) -> EvalSweep:
    d = mapping("evaluate", value, ConfigError)
    known_keys("evaluate.", d, _EVAL_KEYS, ConfigError)
    default_seeds = _seeds(d["seeds"], "evaluate.seeds") if "seeds" in d else SeedRange()
    chunk = d.get("chunk")
    chunk = None if chunk is None else integer("evaluate.chunk", chunk, ConfigError, 1)
    cells_src = d.get("cells")
    if not isinstance(cells_src, list) or not cells_src:
        raise ConfigError(f"evaluate.cells: expected a non-empty list of cells, got {cells_src!r}")
    cells: list[EvalCell] = []
    for i, entry in enumerate(cells_src):
        cells.extend(_cells(entry, f"evaluate.cells[{i}]", default_seeds, base))
    ids = {}
    for c in cells:
        if c.cell_id in ids:
            raise ConfigError(f"evaluate.cells: {c.label} is listed twice")
        ids[c.cell_id] = c
    return EvalSweep(cells=tuple(cells), chunk=chunk,
                     num_cpus=_resources("evaluate.num_cpus", d.get("num_cpus", 1)),
                     max_retries=integer("evaluate.max_retries", d.get("max_retries", 2), ConfigError, 0))


def _path_or_name(value: str, base: Path) -> str:
    """A relative path that exists relative to the spec's folder, made absolute (the same cell whichever
    folder the sweep is started from); a name stays a name."""
    candidate = base / value
    return str(candidate.resolve()) if not Path(value).is_absolute() and candidate.exists() else value


def _cells(entry: Any, name: str, default_seeds: SeedRange, base: Path) -> list[EvalCell]:
    from ..envs import EnvConfigError, env_class
    from ..templates import TemplateError, load

    d = mapping(name, entry, ConfigError)
    known_keys(f"{name}.", d, _CELL_KEYS, ConfigError)
    if "policy" in d and "model" in d:
        raise ConfigError(f"{name}.model: give policy or model, not both")
    policies = _as_list(d.get("policy", d.get("model", "agent")))
    pkey = f"{name}.{'model' if 'model' in d else 'policy'}"
    for p in policies:
        if not isinstance(p, str) or not p:
            raise ConfigError(f"{pkey}: expected a policy name or model path, got {p!r}")
    policies = [_path_or_name(p, base) for p in policies]
    seeds = [_seeds(s, f"{name}.seeds") for s in _as_list(d["seeds"])] if "seeds" in d else [default_seeds]
    env_kwargs = mapping(f"{name}.env_kwargs", d.get("env_kwargs", {}), ConfigError)
    horizon = d.get("horizon")
    horizon = None if horizon is None else integer(f"{name}.horizon", horizon, ConfigError, 1)
    robot = d.get("robot")
    if robot is not None and (not isinstance(robot, str) or not robot):
        raise ConfigError(f"{name}.robot: expected a robot name, got {robot!r}")
    template, env = d.get("template"), d.get("env")
    for key, v in (("template", template), ("env", env)):
        if v is not None and (not isinstance(v, str) or not v):
            raise ConfigError(f"{name}.{key}: expected a name, got {v!r}")
    actions = _as_list(d.get("action"))
    for a in actions:
        if a is not None and (not isinstance(a, str) or not a):
            raise ConfigError(f"{name}.action: expected an action name, got {a!r}")
    loaded = None
    if template is not None:
        template = _path_or_name(template, base)
        try:
            loaded = load(template)
        except TemplateError as e:
            raise ConfigError(f"{name}.template: {e}") from None
        if env is not None and env != loaded.env:
            raise ConfigError(f"{name}.template: '{loaded.name}' is written for env '{loaded.env}', not '{env}'")
        env = loaded.env
    elif env is None:
        raise ConfigError(f"{name}: needs env or template")
    try:
        cls = env_class(env)
    except EnvConfigError as e:
        raise ConfigError(f"{name}.{e}") from None
    if loaded is None and actions != [None]:
        if cls.DEFAULT_TEMPLATE is None:
            raise ConfigError(f"{name}.action: {env} takes no template")
        template = cls.DEFAULT_TEMPLATE
        loaded = load(template)
    for a in actions:
        if a is not None:
            try:
                loaded.action(a)
            except TemplateError as e:
                raise ConfigError(f"{name}.action: {e}") from None
    return [EvalCell(env=env, template=template, action=a, policy=p, seeds=s, env_kwargs=env_kwargs,
                     horizon=horizon, robot=robot)
            for a, p, s in itertools.product(actions, policies, seeds)]


def _set_dotted(config: dict[str, Any], key: str, value: Any, name: str) -> None:
    """``config[a][b] = value`` for ``key`` ``a.b`` (mappings along the way are created)."""
    parts = key.split(".")
    node = config
    for part in parts[:-1]:
        child = node.setdefault(part, {})
        if not isinstance(child, dict):
            raise ConfigError(f"{name}: {part} is not a mapping in the base config")
        node = child
    node[parts[-1]] = thaw(value) if isinstance(value, Mapping) else value


def _merge(config: dict[str, Any], overrides: Mapping[str, Any], name: str) -> dict[str, Any]:
    """``config`` with ``overrides`` merged in: a mapping merges into a mapping, anything else replaces;
    a dotted key (``hyperparameters.learning_rate``) reaches into nested mappings."""
    out = thaw(config)
    for key, value in overrides.items():
        if "." in key:
            _set_dotted(out, key, value, f"{name}.{key}")
        elif isinstance(value, Mapping) and isinstance(out.get(key), dict):
            out[key] = _merge(out[key], value, f"{name}.{key}")
        else:
            out[key] = thaw(value) if isinstance(value, Mapping) else value
    return out


def _slug(value: Any) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", str(value))


def _train(value: Any, base: Path) -> TrainSweep:
    from ..agents.config import load_config

    d = mapping("train", value, ConfigError)
    known_keys("train.", d, _TRAIN_KEYS, ConfigError)
    if not isinstance(d.get("config"), str) or not d["config"]:
        raise ConfigError(f"train.config: expected the base config file, got {d.get('config')!r}")
    config_path = Path(_path_or_name(d["config"], base))
    try:
        base_config = load_config(config_path).to_dict()
    except ConfigError as e:
        raise ConfigError(f"train.config: {e}") from None
    except OSError as e:
        raise ConfigError(f"train.config: {config_path}: {e.strerror or e}") from None
    seeds = [integer("train.seeds", s, ConfigError, 0) for s in _as_list(d.get("seeds", base_config["seed"]))]
    steps = d.get("steps")
    steps = None if steps is None else integer("train.steps", steps, ConfigError, 1)
    grid = mapping("train.grid", d.get("grid", {}), ConfigError)
    for k, v in grid.items():
        if not isinstance(v, list) or not v:
            raise ConfigError(f"train.grid.{k}: expected a non-empty list of values, got {v!r}")
    variants: list[tuple[str, dict[str, Any]]] = []
    trials_src = d.get("trials", [{"name": config_path.stem}])
    if not isinstance(trials_src, list) or not trials_src:
        raise ConfigError(f"train.trials: expected a non-empty list of trials, got {trials_src!r}")
    for i, t in enumerate(trials_src):
        tname = f"train.trials[{i}]"
        t = mapping(tname, t, ConfigError)
        known_keys(f"{tname}.", t, _TRIAL_KEYS, ConfigError)
        if not isinstance(t.get("name"), str) or not t["name"]:
            raise ConfigError(f"{tname}.name: expected a name, got {t.get('name')!r}")
        variants.append((t["name"], mapping(f"{tname}.overrides", t.get("overrides", {}), ConfigError)))
    trials: list[Trial] = []
    keys = list(grid)
    for (tname, overrides), values in itertools.product(variants, itertools.product(*grid.values())):
        point = dict(zip(keys, values))
        label = "_".join([_slug(tname)] + [f"{k.split('.')[-1]}={_slug(v)}" for k, v in point.items()])
        merged = _merge(_merge(base_config, overrides, f"train.trials[{tname}].overrides"), point, "train.grid")
        for seed in seeds:
            config = {**merged, "seed": seed}
            if steps is not None:
                config["total_steps"] = steps
            try:
                load_config(config)
            except ConfigError as e:
                raise ConfigError(f"train.trials[{tname}]: {e}") from None
            trials.append(Trial(name=f"{label}_seed{seed}", config=config, seed=seed))
    if len({t.name for t in trials}) != len(trials):
        raise ConfigError("train.trials: two trials have the same name")
    return TrainSweep(trials=tuple(trials), steps=steps,
                      num_cpus=_resources("train.num_cpus", d.get("num_cpus", 1)),
                      num_gpus=_resources("train.num_gpus", d.get("num_gpus", 0)))
