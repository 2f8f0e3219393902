"""A training run directory's housekeeping: its lock, what a resume may change, and the repairs a
resume makes before it continues (orphan temporaries, Monitor rows past the checkpoint).

* :func:`locked` holds an exclusive ``fcntl.flock`` on ``DIR/.lock`` (which holds the owner's PID)
  for a run's lifetime. The kernel releases the lock when its process dies, so the file a killed run
  leaves is stale by construction: the next run takes the lock and writes its own PID.
* :func:`config_changes` compares a resumed run's config with the new one; only
  :data:`RESUMABLE_FIELDS` may differ.
* :func:`remove_orphans`, :func:`truncate_monitors` and :func:`clear_run` repair or empty a run directory.
"""

from __future__ import annotations

import contextlib
import errno
import os
import shutil
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

from ..errors import ATSuiteError

__all__ = ["RunDirLocked", "LOCK_NAME", "RESUMABLE_FIELDS", "locked", "config_changes", "remove_orphans",
           "truncate_monitors", "clear_run", "RUN_FILES", "RUN_WRITES"]

LOCK_NAME = ".lock"

RESUMABLE_FIELDS = ("total_steps", "eval.every_steps", "checkpoint_every_steps", "overlap")
"""Config fields a resume may change: how long the run goes on, how often it evaluates and checkpoints,
and whether gradient steps overlap env steps. Everything else defines the run (the saved model keeps it)."""

RUN_FILES = ("run.json", "config.json", "evaluations.json")
RUN_FOLDERS = ("checkpoints", "monitor", "tb", "plots")
"""The folders a training run writes into; :func:`clear_run` removes them once they are empty."""
MODEL_NAMES = ("final_model", "best_model")


_NO_LOCKS = {getattr(errno, name) for name in ("ENOLCK", "EOPNOTSUPP", "ENOSYS") if hasattr(errno, name)}


class RunDirLocked(ATSuiteError):
    """Another process trains in (or resumes from) the run directory."""


def _lock_pid(path: Path) -> str:
    try:
        return path.read_text().strip() or "unknown"
    except OSError:
        return "unknown"


@contextlib.contextmanager
def locked(run_dir: Path, name: str = "out") -> Iterator[None]:
    """Hold the exclusive lock of ``run_dir`` (which must exist); :class:`RunDirLocked` names the holder's PID.

    The lock file is removed on release. A process that opened the file just before it was removed
    finds, after locking, that the path no longer leads to its file, and tries again. Without
    ``fcntl`` (Windows) or on a file system that refuses ``flock``, the run goes on unlocked.
    """
    try:
        import fcntl
    except ImportError:  # no flock (Windows): no lock
        yield
        return
    path = Path(run_dir) / LOCK_NAME
    while True:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as e:
            os.close(fd)
            if e.errno in _NO_LOCKS:  # a file system without flock: run unlocked
                fd = None
                break
            if e.errno not in (errno.EAGAIN, errno.EACCES, errno.EWOULDBLOCK):
                raise
            raise RunDirLocked(f"{name}: {run_dir} is in use by another training run (PID {_lock_pid(path)}, "
                               f"lock {path}); wait for it to end or stop it") from None
        try:
            same = os.path.samestat(os.fstat(fd), os.stat(path))
        except FileNotFoundError:
            same = False
        if same:
            break
        os.close(fd)
    if fd is None:
        with contextlib.suppress(OSError):
            path.unlink()
        yield
        return
    try:
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        yield
    finally:
        with contextlib.suppress(OSError):
            path.unlink()
        os.close(fd)


def _flatten(d: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in d.items():
        if isinstance(value, Mapping):
            out.update(_flatten(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out


_MISSING = "<unset>"


def config_changes(saved: Mapping[str, Any], new: Mapping[str, Any]) -> tuple[dict[str, list], dict[str, list]]:
    """``(allowed, refused)``: the fields (dotted, e.g. ``hyperparameters.batch_size``) whose values differ
    between two configs' ``to_dict()``, each as ``[saved, new]``; ``allowed`` are those in
    :data:`RESUMABLE_FIELDS` (a nested resumable field covers everything under it)."""
    a, b = _flatten(saved), _flatten(new)
    allowed: dict[str, list] = {}
    refused: dict[str, list] = {}
    for key in sorted(set(a) | set(b)):
        old, value = a.get(key, _MISSING), b.get(key, _MISSING)
        if old == value:
            continue
        resumable = any(key == f or key.startswith(f"{f}.") for f in RESUMABLE_FIELDS)
        (allowed if resumable else refused)[key] = [old, value]
    return allowed, refused


def _is_orphan(p: Path) -> bool:
    return p.name.startswith(".") and ".tmp" in p.name and p.is_file()


def remove_orphans(run_dir: Path) -> list[Path]:
    """Remove the temporaries an interrupted save leaves (``.<name>.tmp*``) in ``run_dir``, its
    ``checkpoints/`` and ``monitor/``; the removed paths."""
    removed = []
    for folder in (run_dir, run_dir / "checkpoints", run_dir / "monitor"):
        if folder.is_dir():
            for p in folder.iterdir():
                if _is_orphan(p):
                    p.unlink(missing_ok=True)
                    removed.append(p)
    return removed


def truncate_monitors(run_dir: Path, steps_per_env: int) -> int:
    """Drop the rows of every ``monitor/*.monitor.csv`` whose cumulative episode length exceeds
    ``steps_per_env`` (episodes the resumed checkpoint does not include); the number of rows dropped.
    Each file is rewritten atomically."""
    dropped = 0
    for csv in sorted((run_dir / "monitor").glob("*.monitor.csv")):
        lines = csv.read_text().splitlines(keepends=True)
        keep, total = [], 0
        for i, line in enumerate(lines):
            if i < 2 or not line.strip():  # the JSON header line and the column names
                keep.append(line)
                continue
            try:
                length = int(float(line.split(",")[1]))
            except (IndexError, ValueError):
                break  # a torn last row
            total += length
            if total > steps_per_env:
                break
            keep.append(line)
        if len(keep) < len(lines):
            dropped += len(lines) - len(keep)
            tmp = csv.with_name(f".{csv.name}.tmp")
            tmp.write_text("".join(keep))
            os.replace(tmp, csv)
    return dropped


RUN_WRITES = ("checkpoints", "monitor/*.monitor.csv", "tb/run_*", "plots/training_return.png",
              "plots/evaluation.png")
"""What a training run (and ``at-suite plot``) writes below its directory, besides :data:`RUN_FILES` and
the model units: :func:`clear_run` removes these and nothing else."""


def clear_run(run_dir: Path) -> list[str]:
    """Remove what a training run writes into ``run_dir`` (records, models, checkpoints, its Monitor
    CSVs, its TensorBoard logs, its plots); other files stay, and so do the folders that then hold them.
    The names removed, relative to ``run_dir``."""
    removed = []

    def remove(p: Path) -> None:
        if p.is_dir():
            shutil.rmtree(p)
        elif p.exists():
            p.unlink()
        else:
            return
        removed.append(str(p.relative_to(run_dir)))

    for name in RUN_FILES:
        remove(run_dir / name)
    for pattern in RUN_WRITES:
        for p in sorted(run_dir.glob(pattern)):
            remove(p)
    for stem in MODEL_NAMES:
        for p in sorted(run_dir.glob(f"{stem}.*")):
            if p.is_file():
                remove(p)
    for folder in RUN_FOLDERS:
        with contextlib.suppress(OSError):  # only when now empty
            (run_dir / folder).rmdir()
    remove_orphans(run_dir)
    return removed
