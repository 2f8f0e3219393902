"""The model files of a training run directory, and which of them is the latest.

A run directory holds ``final_model.zip``, ``best_model.zip`` and ``checkpoints/step_<N>.zip``;
an off-policy model's replay buffer sits beside its zip as ``<name>.replay_buffer.pkl``.
"""

from __future__ import annotations

import json
import re
import zipfile
from pathlib import Path

from ..errors import ConfigError

__all__ = ["checkpoint_path", "replay_buffer_path", "model_num_timesteps", "latest_checkpoint", "latest_model"]

_CHECKPOINT = re.compile(r"step_(\d+)\.zip")


def checkpoint_path(run_dir: str | Path, num_timesteps: int) -> Path:
    """``run_dir/checkpoints/step_<num_timesteps>.zip``."""
    return Path(run_dir) / "checkpoints" / f"step_{int(num_timesteps)}.zip"


def replay_buffer_path(model_path: str | Path) -> Path:
    """The replay buffer saved beside a model zip: ``model.zip`` -> ``model.replay_buffer.pkl``."""
    p = Path(model_path)
    stem = p.name[:-4] if p.name.endswith(".zip") else p.name
    return p.with_name(f"{stem}.replay_buffer.pkl")


def model_num_timesteps(model_path: str | Path) -> int:
    """The ``num_timesteps`` stored in an sb3 model zip itself (what ``cls.load(...).num_timesteps`` gives),
    read without loading the networks. Raises :class:`ConfigError` for a file that is not an sb3 zip."""
    try:
        with zipfile.ZipFile(model_path) as z:
            data = json.loads(z.read("data"))
        return int(data["num_timesteps"])
    except (OSError, KeyError, ValueError, TypeError, zipfile.BadZipFile) as e:
        raise ConfigError(f"resume: {model_path} is not a readable stable-baselines3 model ({e})") from None


def latest_checkpoint(run_dir: str | Path) -> Path | None:
    """The ``checkpoints/step_<N>.zip`` of ``run_dir`` with the largest ``N`` (``None`` when there is none)."""
    steps = []
    for p in (Path(run_dir) / "checkpoints").glob("step_*.zip"):
        m = _CHECKPOINT.fullmatch(p.name)
        if m and p.is_file():
            steps.append((int(m.group(1)), p))
    return max(steps)[1] if steps else None


def latest_model(run_dir: str | Path) -> Path | None:
    """The model of ``run_dir`` with the most timesteps: ``final_model.zip`` or the latest checkpoint (the
    final model on a tie). The final model's step count is read from its zip, not its sidecar meta, which
    an interrupted save can leave one save behind."""
    run_dir = Path(run_dir)
    candidates = []
    final = run_dir / "final_model.zip"
    if final.is_file():
        candidates.append((model_num_timesteps(final), 1, final))
    checkpoint = latest_checkpoint(run_dir)
    if checkpoint is not None:
        candidates.append((int(_CHECKPOINT.fullmatch(checkpoint.name).group(1)), 0, checkpoint))
    return max(candidates)[2] if candidates else None
