"""Load the policy that executes a template: the scripted servo, the shipped agent, or a saved model.

A saved model is a stable-baselines3 zip with a sidecar ``<name>.meta.json`` beside it recording
the algorithm and the observation layout it was trained on; loading it for an environment with a
different layout fails with :class:`PolicyLoadError` naming both layouts.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from ..envs import ObservationSpec
from ..errors import ATSuiteError, ConfigError
from .algorithms import algorithm_class
from .checkpoints import latest_checkpoint
from .servo import ServoPolicy

__all__ = ["PolicyLoadError", "SHIPPED_AGENT", "load_policy", "meta_path", "read_meta", "resolve_model_path",
           "observation_kwargs"]

SHIPPED_AGENT = Path(__file__).resolve().parent / "shipped" / "waypoint_agent.zip"
"""The waypoint agent shipped with the package (trained on WaypointReach)."""


class PolicyLoadError(ATSuiteError, ValueError):
    """A policy cannot be loaded or does not fit the environment."""


def meta_path(model_path: str | Path) -> Path:
    """Sidecar metadata file of a model zip: ``model.zip`` -> ``model.meta.json``."""
    p = Path(model_path)
    return p.with_name(p.name[:-4] + ".meta.json" if p.name.endswith(".zip") else p.name + ".meta.json")


def read_meta(model_path: str | Path) -> dict[str, Any]:
    """The sidecar metadata of a model ({} when absent)."""
    mp = meta_path(model_path)
    if not mp.is_file():
        return {}
    try:
        return json.loads(mp.read_text())
    except json.JSONDecodeError as e:
        raise PolicyLoadError(f"{mp}: invalid JSON ({e.msg}, line {e.lineno} column {e.colno})") from None


def resolve_model_path(spec: str | Path | None) -> Path:
    """The model zip a policy spec names (its sidecar meta is :func:`read_meta` of the result).

    A run directory gives its ``best_model.zip``, else ``final_model.zip``, else its latest
    ``checkpoints/step_<N>.zip``; a file gives itself; ``"agent"``/``None`` the shipped agent.
    Raises :class:`PolicyLoadError` when there is no such model.
    """
    if spec == "servo":
        raise PolicyLoadError("policy: 'servo' is the scripted policy, not a model file")
    if spec in (None, "agent"):
        if not SHIPPED_AGENT.is_file():
            raise PolicyLoadError(f"policy: no shipped agent at {SHIPPED_AGENT}; pass --policy servo or a model path")
        return SHIPPED_AGENT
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


def observation_kwargs(spec: str | Path | None) -> dict[str, Any]:
    """Env arguments that give the observation layout a policy needs ({} for the servo or without meta).

    ``make_gymnasium_env(name, **observation_kwargs(spec))`` builds an env that ``load_policy(spec, ...)`` fits.
    """
    if spec == "servo":
        return {}
    try:
        return dict(read_meta(resolve_model_path(spec)).get("observation_kwargs", {}))
    except PolicyLoadError:
        return {}  # a missing model is reported by load_policy


def load_policy(spec: str | Path | None, observation_spec: ObservationSpec, device: str = "cpu") -> tuple[Any, str]:
    """``(policy, name)`` for ``spec``: ``"servo"``, ``"agent"``/``None`` (the shipped agent) or a model path
    (a file, or a run directory resolved by :func:`resolve_model_path`)."""
    if spec == "servo":
        return ServoPolicy(observation_spec), "servo"
    path = resolve_model_path(spec)
    name = "agent" if spec in (None, "agent") else str(spec)
    meta = read_meta(path)
    layout = meta.get("observation_layout")
    if layout is not None and [list(c) for c in layout] != observation_spec.to_list():
        raise PolicyLoadError(
            f"policy: {path.name} was trained on observation layout {_fmt_layout(layout)}, "
            f"but this environment gives {_fmt_layout(observation_spec.to_list())}; "
            "train for this layout or build the env with the model's observation_kwargs "
            "(orientation_repr, observation; at-suite run/evaluate read them from the model's .meta.json)")
    try:
        cls = algorithm_class(meta.get("algorithm", "SAC"))
    except ConfigError as e:
        raise PolicyLoadError(f"policy: {path.name}: {e}") from None
    try:
        model = cls.load(str(path), device=device)
    except Exception as e:  # sb3 raises assorted errors for a wrong or corrupt file
        raise PolicyLoadError(f"policy: cannot load {path} as {cls.__name__}: {e}") from None
    shape = getattr(model.observation_space, "shape", None)
    if shape != (observation_spec.size,):
        raise PolicyLoadError(f"policy: {path.name} expects observations of shape {shape}, "
                              f"this environment gives ({observation_spec.size},)")
    return model, name


def _fmt_layout(layout) -> str:
    return "[" + ", ".join(f"{n}:{k}" for n, k in layout) + "]"
