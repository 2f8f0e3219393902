"""The model files of a training run directory: how they are saved, which are complete, which is latest.

A run directory holds ``final_model.zip``, ``best_model.zip`` and ``checkpoints/step_<N>.zip``; an
off-policy model's replay buffer sits beside its zip as ``<name>.replay_buffer.pkl``, its sidecar meta
as ``<name>.meta.json`` (:func:`~.policies.meta_path`).

A saved model is one unit: :func:`save_unit` first removes the unit's manifest ``<name>.manifest.json``,
writes the zip, the replay buffer and the meta (each through a temporary file and a rename), and
writes the manifest last: the unit's step count, training wall time, and the size and SHA-256 of its
zip and buffer. A unit is *complete* when its manifest exists; :meth:`Unit.verify` checks its files
against the manifest, so a truncated or bit-flipped file is reported by name. A save interrupted at
any point leaves no manifest, or the previous unit's files untouched.

Run directories written before manifests (and model folders that are not run directories) have none:
:func:`latest_checkpoint` and :func:`latest_model` then fall back to the newest ``step_<N>.zip``.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import zipfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..errors import ConfigError
from ..outputs import write_json_atomic

__all__ = ["CheckpointDamaged", "Unit", "checkpoint_path", "replay_buffer_path", "manifest_path",
           "model_data", "model_num_timesteps", "file_sha256", "temporary_zip", "save_unit", "seal_unit", "read_unit",
           "complete_units", "drop_replay_buffer", "has_manifests", "latest_checkpoint", "latest_model",
           "MANIFEST_FORMAT"]

MANIFEST_FORMAT = 1
"""The ``format`` a manifest records."""

_CHECKPOINT = re.compile(r"step_(\d+)\.zip")
_CHUNK = 1 << 20


class CheckpointDamaged(ConfigError):
    """A model unit whose files do not match its manifest (or whose manifest is unreadable)."""

    def __init__(self, path: Path, reason: str, unit: Path) -> None:
        super().__init__(f"{path} is damaged ({reason})")
        self.path = path
        self.reason = reason
        self.unit = unit
        """The unit's model zip."""


def checkpoint_path(run_dir: str | Path, num_timesteps: int) -> Path:
    """``run_dir/checkpoints/step_<num_timesteps>.zip``."""
    return Path(run_dir) / "checkpoints" / f"step_{int(num_timesteps)}.zip"


def _stem(model_path: Path) -> str:
    return model_path.name[:-4] if model_path.name.endswith(".zip") else model_path.name


def replay_buffer_path(model_path: str | Path) -> Path:
    """The replay buffer saved beside a model zip: ``model.zip`` -> ``model.replay_buffer.pkl``."""
    p = Path(model_path)
    return p.with_name(f"{_stem(p)}.replay_buffer.pkl")


def manifest_path(model_path: str | Path) -> Path:
    """The manifest of a model unit: ``model.zip`` -> ``model.manifest.json``."""
    p = Path(model_path)
    return p.with_name(f"{_stem(p)}.manifest.json")


def model_data(model_path: str | Path) -> Any:
    """The plain JSON of an sb3 model zip's ``data`` entry (its hyperparameters and counters; the
    pickled values in it are left as text), read without loading the networks. Raises what reading it
    raises (``OSError``, ``KeyError``, ``ValueError``, ``zipfile.BadZipFile``)."""
    with zipfile.ZipFile(model_path) as z:
        return json.loads(z.read("data"))


def model_num_timesteps(model_path: str | Path) -> int:
    """The ``num_timesteps`` stored in an sb3 model zip itself (what ``cls.load(...).num_timesteps`` gives),
    read without loading the networks. Raises :class:`ConfigError` for a file that is not an sb3 zip."""
    try:
        return int(model_data(model_path)["num_timesteps"])
    except (OSError, KeyError, ValueError, TypeError, zipfile.BadZipFile) as e:
        raise ConfigError(f"resume: {model_path} is not a readable stable-baselines3 model ({e})") from None


def file_sha256(path: str | Path) -> str:
    """The SHA-256 of a file, as hex."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        while chunk := f.read(_CHUNK):
            h.update(chunk)
    return h.hexdigest()


def _file_entry(path: Path) -> dict[str, Any]:
    return {"size": path.stat().st_size, "sha256": file_sha256(path)}


def _write_then_rename(write: Callable[[str], None], path: Path, tmp: Path) -> None:
    """``write(tmp)`` then rename onto ``path``: readers see the old file or the new one, never half."""
    try:
        write(str(tmp))
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


@dataclass(frozen=True)
class Unit:
    """A complete model unit: a zip with a manifest (and the replay buffer the manifest lists)."""

    model: Path
    steps: int
    """The step count the manifest records (the zip's own ``num_timesteps`` when it was saved)."""
    manifest: dict[str, Any]

    @property
    def replay_buffer(self) -> Path | None:
        """The unit's replay buffer, ``None`` when it has none (an on-policy model, or a pruned one)."""
        name = replay_buffer_path(self.model).name
        return self.model.with_name(name) if name in self.manifest["files"] else None

    @property
    def wall_time(self) -> float:
        """Training wall time when the unit was saved."""
        return float(self.manifest.get("wall_time", 0.0))

    @property
    def is_final(self) -> bool:
        return self.model.name == "final_model.zip"

    def verify(self) -> None:
        """Check every listed file's size and SHA-256; :class:`CheckpointDamaged` names the first bad one."""
        for name, entry in self.manifest["files"].items():
            path = self.model.with_name(name)
            if not path.is_file():
                raise CheckpointDamaged(path, "missing", self.model)
            size = path.stat().st_size
            if size != entry["size"]:
                raise CheckpointDamaged(path, f"{size} bytes, the manifest says {entry['size']}", self.model)
            if file_sha256(path) != entry["sha256"]:
                raise CheckpointDamaged(path, "its SHA-256 differs from the manifest's", self.model)


def temporary_zip(path: str | Path) -> Path:
    """The temporary file a unit's zip is written to before it is renamed onto ``path``."""
    path = Path(path)
    return path.with_name(f".{_stem(path)}.tmp.zip")


def _finish_unit(path: Path, files: dict[str, Any], meta: dict[str, Any] | None, num_timesteps: int,
                 record: dict[str, Any] | None) -> Unit:
    """Write a unit's meta, then its manifest (last: from then on the unit is complete)."""
    if meta is not None:
        from .policies import meta_path

        write_json_atomic(meta_path(path), meta)
    manifest = {"format": MANIFEST_FORMAT, "num_timesteps": int(num_timesteps), **(record or {}), "files": files}
    write_json_atomic(manifest_path(path), manifest)
    return Unit(model=path, steps=int(num_timesteps), manifest=manifest)


def save_unit(model, path: str | Path, meta: dict[str, Any] | None = None, replay_buffer: bool = False,
              record: dict[str, Any] | None = None) -> Unit:
    """Save ``model`` as the unit ``path`` (a ``.zip``): the manifest goes first, the files are
    replaced one by one, the new manifest is written last (``record`` adds fields to it, e.g. the
    wall time). The replay buffer is saved when ``replay_buffer`` and the model has one."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    manifest_path(path).unlink(missing_ok=True)  # from here until the end the unit is incomplete
    _write_then_rename(model.save, path, temporary_zip(path))
    files = {path.name: _file_entry(path)}
    buffer = replay_buffer_path(path)
    if replay_buffer and getattr(model, "replay_buffer", None) is not None:
        _write_then_rename(model.save_replay_buffer, buffer, path.with_name(f".{_stem(path)}.tmp.pkl"))
        files[buffer.name] = _file_entry(buffer)
    else:
        buffer.unlink(missing_ok=True)  # never leave an older save's buffer beside this zip
    return _finish_unit(path, files, meta, model.num_timesteps, record)


def seal_unit(path: str | Path, written: str | Path, meta: dict[str, Any] | None, num_timesteps: int,
              record: dict[str, Any] | None = None) -> Unit:
    """Make the model zip ``written`` (a finished file in ``path``'s folder, e.g. :func:`temporary_zip`)
    the unit ``path``: the old manifest goes first, the zip is renamed onto ``path`` (no replay buffer
    is left beside it), the meta is written and the manifest last (``num_timesteps`` and ``record`` in
    it). For a zip written by other means than ``model.save``."""
    path = Path(path)
    written = Path(written)
    if written.resolve().parent != path.resolve().parent:
        raise ConfigError(f"seal_unit: {written} is not in {path.parent} (the rename must stay in one folder)")
    manifest_path(path).unlink(missing_ok=True)
    os.replace(written, path)
    replay_buffer_path(path).unlink(missing_ok=True)
    return _finish_unit(path, {path.name: _file_entry(path)}, meta, num_timesteps, record)


def read_unit(model_path: str | Path) -> Unit | None:
    """The unit of ``model_path`` when its manifest exists (``None`` otherwise); an unreadable manifest
    raises :class:`CheckpointDamaged`."""
    model_path = Path(model_path)
    mp = manifest_path(model_path)
    if not mp.is_file():
        return None
    try:
        manifest = json.loads(mp.read_text())
        steps = int(manifest["num_timesteps"])
        files = manifest["files"]
        if not isinstance(files, dict) or not all(
                isinstance(e, dict) and {"size", "sha256"} <= set(e) for e in files.values()):
            raise ValueError("bad 'files'")
    except (OSError, UnicodeDecodeError, ValueError, KeyError, TypeError) as e:
        reason = f"invalid JSON: {e.msg}" if isinstance(e, json.JSONDecodeError) else f"unreadable: {e}"
        raise CheckpointDamaged(mp, reason, model_path) from None
    return Unit(model=model_path, steps=steps, manifest=manifest)


def _checkpoint_zips(run_dir: Path) -> list[tuple[int, Path]]:
    out = []
    for p in (run_dir / "checkpoints").glob("step_*.zip"):
        m = _CHECKPOINT.fullmatch(p.name)
        if m and p.is_file():
            out.append((int(m.group(1)), p))
    return out


def _candidate_zips(run_dir: Path) -> list[Path]:
    return [p for _, p in _checkpoint_zips(run_dir)] + [run_dir / "final_model.zip"]


def has_manifests(run_dir: str | Path) -> bool:
    """Whether any model of ``run_dir`` has a manifest (the run saves units)."""
    run_dir = Path(run_dir)
    return any((run_dir / "checkpoints").glob("*.manifest.json")) or (run_dir / "final_model.manifest.json").is_file()


def complete_units(run_dir: str | Path) -> list[tuple[Path, Unit | CheckpointDamaged]]:
    """The units of ``run_dir`` (final model and checkpoints) that have a manifest, newest first (the
    final model first on a tie); a unit whose manifest cannot be read comes as its :class:`CheckpointDamaged`,
    placed by the step count in its name (the final model's: first)."""
    run_dir = Path(run_dir)
    found: list[tuple[tuple[int, int], Path, Unit | CheckpointDamaged]] = []
    for zip_path in _candidate_zips(run_dir):
        if not manifest_path(zip_path).is_file():
            continue
        final = int(zip_path.name == "final_model.zip")
        try:
            unit = read_unit(zip_path)
            key = (unit.steps, final)
        except CheckpointDamaged as e:
            m = _CHECKPOINT.fullmatch(zip_path.name)
            unit, key = e, (int(m.group(1)) if m else 1 << 62, final)
        found.append((key, zip_path, unit))
    found.sort(key=lambda t: t[0], reverse=True)
    return [(p, u) for _, p, u in found]


def drop_replay_buffer(unit: Unit) -> None:
    """Remove a unit's replay buffer (each can be hundreds of MB): the manifest stops listing it first."""
    buffer = unit.replay_buffer
    if buffer is None:
        return
    files = {k: v for k, v in unit.manifest["files"].items() if k != buffer.name}
    write_json_atomic(manifest_path(unit.model), {**unit.manifest, "files": files})
    buffer.unlink(missing_ok=True)


def latest_checkpoint(run_dir: str | Path) -> Path | None:
    """The newest complete ``checkpoints/step_<N>.zip`` of ``run_dir`` (``None`` when there is none).

    Without any manifest in ``checkpoints/`` (a folder written before manifests), the one with the
    largest ``N``.
    """
    run_dir = Path(run_dir)
    zips = _checkpoint_zips(run_dir)
    if any((run_dir / "checkpoints").glob("*.manifest.json")):
        zips = [(n, p) for n, p in zips if manifest_path(p).is_file()]
    return max(zips)[1] if zips else None


def latest_model(run_dir: str | Path) -> Path | None:
    """The model of ``run_dir`` with the most timesteps, for a run directory without manifests:
    ``final_model.zip`` or the latest checkpoint (the final model on a tie). The final model's step
    count is read from its zip, not its sidecar meta, which an interrupted save can leave one save behind."""
    run_dir = Path(run_dir)
    candidates = []
    final = run_dir / "final_model.zip"
    if final.is_file():
        candidates.append((model_num_timesteps(final), 1, final))
    checkpoint = latest_checkpoint(run_dir)
    if checkpoint is not None:
        candidates.append((int(_CHECKPOINT.fullmatch(checkpoint.name).group(1)), 0, checkpoint))
    return max(candidates)[2] if candidates else None
