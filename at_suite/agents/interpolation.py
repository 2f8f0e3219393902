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
from .checkpoints import file_sha256, model_num_timesteps, seal_unit, temporary_zip
from .policies import ModelMeta, PolicyLoadError, model_meta, network_model_path, read_meta, zip_weights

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
    :class:`InterpolationError` names the tensors that differ."""
    alpha = _check_alpha(alpha)
    only_base, only_tuned = sorted(set(base) - set(tuned)), sorted(set(tuned) - set(base))
    if only_base or only_tuned:
        where = [f"{keys} only in the {side}" for keys, side in ((only_base, "base"), (only_tuned, "tuned model"))
                 if keys]
        raise InterpolationError(f"tuned: not the base's network: tensors {'; '.join(where)}")
    out = {}
    for key, a in base.items():
        b = tuned[key]
        if a.shape != b.shape or a.dtype != b.dtype:
            raise InterpolationError(f"tuned: not the base's network: {key} is {tuple(b.shape)} {b.dtype}, "
                                     f"the base's {tuple(a.shape)} {a.dtype}")
        out[key] = (a + alpha * (b - a)) if a.is_floating_point() else b.clone()
    return out


def _source(name: str, path: Path) -> dict[str, Any]:
    """The record of one source model: its file name, SHA-256 and step count (its zip's own)."""
    try:
        steps = model_num_timesteps(path)
        digest = file_sha256(path)
    except (ConfigError, OSError) as e:
        raise InterpolationError(f"{name}: {str(e).removeprefix('resume: ')}") from None
    return {"file": path.name, "sha256": digest, "num_timesteps": steps}


def _load(name: str, spec: str | Path, env: str | None) -> tuple[Path, ModelMeta, dict[str, Any], dict[str, Any]]:
    """``(path, meta, raw meta, weights)`` of one source; :class:`InterpolationError` named ``name``."""
    try:
        path = Path(network_model_path(str(spec), env))
        meta = model_meta(path)
        weights = zip_weights(path)
    except PolicyLoadError as e:
        raise InterpolationError(f"{name}: {str(e).removeprefix('policy: ')}") from None
    raw = read_meta(path)
    if "interpolation" in raw:
        raise InterpolationError(f"{name}: {path} is itself an interpolation (its meta's 'interpolation'); "
                                 f"interpolate the models it was made from")
    return path, meta, raw, weights


def interpolate_models(base: str | Path, tuned: str | Path, alpha: float, out: str | Path,
                       env: str | None = None, overwrite: bool = False) -> Path:
    """Write the model ``out`` (a ``.zip``, its meta and manifest beside it) whose weights are
    ``(1 - alpha) * base + alpha * tuned``. ``base`` and ``tuned`` are model zips, run directories or
    shipped names (:func:`~.policies.network_model_path`, ``env`` picks the shipped set; the shipped
    ``rl`` is itself an interpolation, refused as a source). An existing ``out`` is replaced only with
    ``overwrite``. Returns ``out``'s path. :class:`InterpolationError` names the argument at fault.

    The meta's ``num_timesteps`` (and the zip's) is ``tuned``'s own count; ``interpolation`` records
    each source's, whose sum is the env steps behind the weights when ``tuned`` was trained from ``base``."""
    import torch

    alpha = _check_alpha(alpha)
    out = Path(out)
    if out.suffix != ".zip":
        raise InterpolationError(f"out: expected a .zip path, got {str(out)!r}")
    base_path, base_meta, base_raw, base_weights = _load("base", base, env)
    tuned_path, tuned_meta, tuned_raw, tuned_weights = _load("tuned", tuned, env)
    if base_path.resolve() == tuned_path.resolve():
        raise InterpolationError(f"tuned: {tuned_path} is the base itself")
    if out.resolve() in (base_path.resolve(), tuned_path.resolve()):
        raise InterpolationError(f"out: {out} is one of the two models; write a new file")
    if out.exists() and not overwrite:
        raise InterpolationError(f"out: {out} exists; remove it or pass overwrite=True (--force)")
    for field in (*_SAME_NETWORK, "policy_kwargs", "goal_layout"):  # ModelMeta ignores policy_kwargs in ==
        a, b = ((raw.get(field) for raw in (base_raw, tuned_raw)) if field == "goal_layout"
                else (getattr(meta, field) for meta in (base_meta, tuned_meta)))
        if a != b:
            raise InterpolationError(f"tuned: its {field} is {b!r}, the base's {a!r}; "
                                     f"interpolate two models of one network and one kind of learning")
    mixed = interpolate_weights(base_weights, tuned_weights, alpha)
    sources = {"base": _source("base", base_path), "tuned": _source("tuned", tuned_path)}
    buffer = io.BytesIO()
    torch.save(mixed, buffer)

    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = temporary_zip(out)
    try:
        with zipfile.ZipFile(tuned_path) as src, zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as dst:
            for entry in src.namelist():
                dst.writestr(entry, buffer.getvalue() if entry == "policy.pth" else src.read(entry))
        seal_unit(out, tmp, {**tuned_raw, "interpolation": {"alpha": alpha, **sources}},
                  num_timesteps=sources["tuned"]["num_timesteps"])
    except (OSError, zipfile.BadZipFile) as e:
        raise InterpolationError(f"out: cannot write {out} ({e})") from None
    finally:
        tmp.unlink(missing_ok=True)
    return out
