"""A model whose weights lie on the line between two models of one lineage (weight interpolation).

``weights = (1 - alpha) * base + alpha * tuned``, tensor by tensor, for every network of the policy
(actor, critics and their target copies). ``tuned`` is meant to be ``base`` fine-tuned on a new
distribution: interpolating the two often keeps most of what each does well (Wortsman et al.,
"Robust fine-tuning of zero-shot models", CVPR 2022, WiSE-FT), because the fine-tuned weights stay
in the base's basin. Nothing is trained and no actions enter: a model interpolated between two
reward-trained (``learning: rl``) models is itself ``rl``. Pick ``alpha`` on validation seeds, never
on the seeds its success is reported on (``benchmarks/weight_interpolation.py``).

Both zips are read weights-only (``policy.pth``, :func:`~.policies.zip_weights`) and must be the same
network: same algorithm, observation layout, goal layout, action space and ``net_arch``, and the same
tensors of the same shapes. The output zip is ``tuned``'s with ``policy.pth`` replaced (its optimiser
states and entropy coefficient are ``tuned``'s, so stable-baselines3's own ``load`` still reads it);
its sidecar meta is ``tuned``'s plus an ``interpolation`` record (each source's file name, SHA-256,
step count and ``alpha``), and a manifest seals the unit (:mod:`.checkpoints`).
"""

from __future__ import annotations

import io
import math
import zipfile
from pathlib import Path
from typing import Any

from ..errors import ConfigError
from .checkpoints import file_sha256, model_num_timesteps, seal_unit
from .policies import PolicyLoadError, model_meta, read_meta, resolve_model_path, zip_weights

__all__ = ["InterpolationError", "interpolate_weights", "interpolate_models"]

#: Meta fields that must agree between the two models (the rest of the meta is the tuned model's).
_SAME_NETWORK = ("algorithm", "env", "observation_layout", "observation_kwargs", "action_space",
                 "goal_conditioned", "learning")


class InterpolationError(ConfigError):
    """Two models that cannot be interpolated (different networks, bad ``alpha``, unreadable files)."""


def _check_alpha(alpha: float) -> float:
    if isinstance(alpha, bool) or not isinstance(alpha, (int, float)) or not math.isfinite(alpha) \
            or not 0.0 <= alpha <= 1.0:
        raise InterpolationError(f"alpha: expected a number in [0, 1] (0: the base, 1: the tuned model), "
                                 f"got {alpha!r}")
    return float(alpha)


def interpolate_weights(base: dict[str, Any], tuned: dict[str, Any], alpha: float) -> dict[str, Any]:
    """``(1 - alpha) * base + alpha * tuned`` for each floating-point tensor of two state dicts with
    the same keys and shapes (other tensors, e.g. step counters, are ``tuned``'s).
    :class:`InterpolationError` names the first key that differs."""
    alpha = _check_alpha(alpha)
    missing, extra = sorted(set(base) - set(tuned)), sorted(set(tuned) - set(base))
    if missing or extra:
        raise InterpolationError(f"tuned: not the base's network: tensors {missing or extra} are only in "
                                 f"the {'base' if missing else 'tuned model'}")
    out = {}
    for key, a in base.items():
        b = tuned[key]
        if a.shape != b.shape or a.dtype != b.dtype:
            raise InterpolationError(f"tuned: not the base's network: {key} is {tuple(b.shape)} {b.dtype}, "
                                     f"the base's {tuple(a.shape)} {a.dtype}")
        out[key] = (a + alpha * (b - a)) if a.is_floating_point() else b.clone()
    return out


def _source(name: str, path: Path) -> dict[str, Any]:
    """The record of one source model: its file name, SHA-256 and step count."""
    try:
        steps = model_num_timesteps(path)
    except ConfigError as e:
        raise InterpolationError(f"{name}: {str(e).removeprefix('resume: ')}") from None
    return {"file": path.name, "sha256": file_sha256(path), "num_timesteps": steps}


def interpolate_models(base: str | Path, tuned: str | Path, alpha: float, out: str | Path,
                       env: str | None = None) -> Path:
    """Write the model ``out`` (a ``.zip``, its meta and manifest beside it) whose weights are
    ``(1 - alpha) * base + alpha * tuned``. ``base`` and ``tuned`` are model zips, run directories or
    shipped names (``rl``...; :func:`~.policies.resolve_model_path`, ``env`` picks the shipped set).
    Returns ``out``'s path. :class:`InterpolationError` names the argument at fault."""
    import torch

    alpha = _check_alpha(alpha)
    out = Path(out)
    if out.suffix != ".zip":
        raise InterpolationError(f"out: expected a .zip path, got {str(out)!r}")
    paths, metas, states = {}, {}, {}
    for name, spec in (("base", base), ("tuned", tuned)):
        try:
            paths[name] = Path(resolve_model_path(str(spec), env))
            metas[name] = model_meta(paths[name])
            states[name] = zip_weights(paths[name])
        except PolicyLoadError as e:
            raise InterpolationError(f"{name}: {e}") from None
    if paths["base"].resolve() == out.resolve() or paths["tuned"].resolve() == out.resolve():
        raise InterpolationError(f"out: {out} is one of the two models; write a new file")
    for field in _SAME_NETWORK:
        a, b = getattr(metas["base"], field), getattr(metas["tuned"], field)
        if a != b:
            raise InterpolationError(f"tuned: its {field} is {b!r}, the base's {a!r}; "
                                     f"interpolate two models of one network and one kind of learning")
    if metas["base"].policy_kwargs != metas["tuned"].policy_kwargs:
        raise InterpolationError(f"tuned: its policy_kwargs are {metas['tuned'].policy_kwargs!r}, the base's "
                                 f"{metas['base'].policy_kwargs!r}")
    base_goals, tuned_goals = read_meta(paths["base"]).get("goal_layout"), read_meta(paths["tuned"]).get("goal_layout")
    if base_goals != tuned_goals:
        raise InterpolationError(f"tuned: its goal_layout is {tuned_goals!r}, the base's {base_goals!r}")
    mixed = interpolate_weights(states["base"], states["tuned"], alpha)
    buffer = io.BytesIO()
    torch.save(mixed, buffer)

    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.stem}.tmp.zip")
    try:
        with zipfile.ZipFile(paths["tuned"]) as src, zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as dst:
            for entry in src.namelist():
                dst.writestr(entry, buffer.getvalue() if entry == "policy.pth" else src.read(entry))
        meta = dict(read_meta(paths["tuned"]))
        sources = {name: _source(name, path) for name, path in paths.items()}
        meta["interpolation"] = {"alpha": alpha, **sources}
        seal_unit(out, tmp, meta, num_timesteps=sources["tuned"]["num_timesteps"])
    except (OSError, zipfile.BadZipFile) as e:
        raise InterpolationError(f"out: cannot write {out} ({e})") from None
    finally:
        tmp.unlink(missing_ok=True)
    return out
