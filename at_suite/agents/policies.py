"""Load the policy that executes a template: the scripted servo, the shipped agent, or a saved model.

A saved model is a stable-baselines3 zip with a sidecar ``<name>.meta.json`` beside it recording
the algorithm and the observation layout it was trained on; loading it for an environment with a
different layout fails with :class:`PolicyLoadError` naming both layouts.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from ..envs.base import ObservationSpec
from ..errors import ATSuiteError
from .servo import ServoPolicy

__all__ = ["PolicyLoadError", "SHIPPED_AGENT", "ALGORITHMS", "load_policy", "meta_path", "read_meta", "algorithm_class"]

SHIPPED_AGENT = Path(__file__).resolve().parent / "shipped" / "waypoint_agent.zip"
"""The waypoint agent shipped with the package (trained on WaypointReach)."""

ALGORITHMS = ("SAC", "TD3", "PPO", "TRPO")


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


def algorithm_class(name: str):
    """The stable-baselines3 (or sb3-contrib) class of an algorithm name."""
    key = name.upper()
    if key not in ALGORITHMS:
        raise PolicyLoadError(f"algorithm: unknown {name!r}; choose one of {', '.join(ALGORITHMS)}")
    if key == "TRPO":
        try:
            from sb3_contrib import TRPO
        except ImportError:
            raise PolicyLoadError("algorithm: TRPO needs sb3-contrib (pip install 'at_suite[trpo]')") from None
        return TRPO
    import stable_baselines3

    return getattr(stable_baselines3, key)


def load_policy(spec: str | Path | None, observation_spec: ObservationSpec, device: str = "cpu") -> tuple[Any, str]:
    """``(policy, name)`` for ``spec``: ``"servo"``, ``"agent"``/``None`` (the shipped agent) or a model path."""
    if spec == "servo":
        return ServoPolicy(observation_spec), "servo"
    if spec in (None, "agent"):
        if not SHIPPED_AGENT.is_file():
            raise PolicyLoadError(f"policy: no shipped agent at {SHIPPED_AGENT}; pass --policy servo or a model path")
        path, name = SHIPPED_AGENT, "agent"
    else:
        path = Path(spec)
        if path.is_dir():
            path = path / "best_model.zip" if (path / "best_model.zip").is_file() else path / "final_model.zip"
        if not path.is_file():
            raise PolicyLoadError(f"policy: no such model file: {spec}")
        name = str(spec)
    meta = read_meta(path)
    layout = meta.get("observation_layout")
    if layout is not None and [list(c) for c in layout] != observation_spec.to_list():
        raise PolicyLoadError(
            f"policy: {path.name} was trained on observation layout {_fmt_layout(layout)}, "
            f"but this environment gives {_fmt_layout(observation_spec.to_list())}; "
            "train for this layout or build the env with the model's orientation_repr")
    cls = algorithm_class(meta.get("algorithm", "SAC"))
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
