"""Files at_suite writes: up-front writability checks, atomic JSON writes, non-finite numbers.

* :func:`check_writable` / :func:`check_dir_writable` run before any work, so that a bad ``--json``,
  ``--video`` or ``--out`` fails in a second with :class:`OutputError` naming the argument, not
  after every episode has run.
* :func:`write_json_atomic` writes through a temporary file and a rename (never a half-written file),
  as strict JSON (``allow_nan=False``): :func:`json_ready` first replaces every non-finite number by
  ``null`` and says so in the outermost mapping around it, under :data:`NON_FINITE_KEY`, as
  ``{"per_episode[3].final_position_error": "inf"}`` (path relative to that mapping, then what the
  value was: ``"nan"``, ``"inf"`` or ``"-inf"``). A non-finite number that no mapping encloses (a
  bare top-level list of numbers) becomes ``null`` with no note.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from .errors import ATSuiteError

__all__ = ["OutputError", "NON_FINITE_KEY", "check_writable", "check_dir_writable", "json_ready",
           "write_json_atomic", "temporary_sibling"]

NON_FINITE_KEY = "non_finite"
"""The key under which :func:`json_ready` lists the non-finite numbers it wrote as ``null``."""


class OutputError(ATSuiteError):
    """An output path that cannot be written; the message starts with the argument's name."""


def _nearest_existing(p: Path) -> Path:
    """``p`` itself or its nearest ancestor that exists (``.`` for a relative path with none)."""
    current = p
    while not current.exists() and current != current.parent:
        current = current.parent
    return current


def _probe(directory: Path, name: str, target: Path) -> None:
    """Create and remove a file in ``directory``: the one test of writability that root cannot pass by
    privilege (``os.access`` says yes to root on read-only mounts and pseudo file systems)."""
    if not directory.is_dir():
        raise OutputError(f"{name}: cannot create {target}: {directory} is not a directory")
    try:
        fd, tmp = tempfile.mkstemp(dir=directory, prefix=".at-suite-probe-")
    except OSError as e:
        raise OutputError(f"{name}: cannot write to {directory} ({e.strerror or e})") from None
    os.close(fd)
    os.unlink(tmp)


def _non_empty(path: str | Path | None, name: str) -> Path:
    if path is None or str(path) == "":
        raise OutputError(f"{name}: empty path")
    return Path(path)


def check_writable(path: str | Path, name: str, suffixes: tuple[str, ...] | None = None) -> Path:
    """Check, without writing it, that the file ``path`` can be written (replaced if it exists).

    ``path`` must not be a directory or a special file, its nearest existing ancestor must be a
    directory where a file can be created (missing directories in between are made when writing),
    and with ``suffixes`` its name must end with one of them. Raises :class:`OutputError` starting
    with ``name`` (the argument, e.g. ``--json``); returns ``path`` as a :class:`~pathlib.Path`.
    """
    p = _non_empty(path, name)
    if suffixes is not None and p.suffix.lower() not in suffixes:
        raise OutputError(f"{name}: {p} must end with {' or '.join(suffixes)}")
    if p.is_dir():
        raise OutputError(f"{name}: {p} is a directory")
    if p.exists() and not p.is_file():
        raise OutputError(f"{name}: {p} is not a regular file")
    _probe(_nearest_existing(p.parent), name, p)
    return p


def check_dir_writable(path: str | Path, name: str) -> Path:
    """Check that ``path`` is, or can be made as, a directory to write files in; as :func:`check_writable`."""
    p = _non_empty(path, name)
    if p.exists() and not p.is_dir():
        raise OutputError(f"{name}: {p} is a file, not a directory")
    _probe(_nearest_existing(p), name, p)
    return p


def _non_finite_name(f: float) -> str:
    return "nan" if math.isnan(f) else ("inf" if f > 0 else "-inf")


def _join(prefix: str, part: str | int) -> str:
    if isinstance(part, int):
        return f"{prefix}[{part}]"
    return f"{prefix}.{part}" if prefix else str(part)


def _clean(value: Any, path: str, notes: dict[str, str] | None) -> Any:
    if isinstance(value, Mapping):
        if notes is None:  # an outermost mapping: it carries the notes of everything inside it
            return _outermost(value)
        return {k: _clean(v, _join(path, str(k)), notes) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_clean(v, _join(path, i), notes) for i, v in enumerate(value)]
    if isinstance(value, (float, np.floating)) and not math.isfinite(float(value)):
        if notes is not None:
            notes[path] = _non_finite_name(float(value))
        return None
    return value


def _outermost(mapping: Mapping) -> dict:
    notes: dict[str, str] = {}
    out = {k: _clean(v, str(k), notes) for k, v in mapping.items()}
    if notes:
        earlier = out.get(NON_FINITE_KEY)
        out[NON_FINITE_KEY] = {**(earlier if isinstance(earlier, dict) else {}), **notes}
    return out


def json_ready(data: Any) -> Any:
    """A copy of ``data`` with every non-finite number ``null`` and noted (see the module docstring)."""
    return _clean(data, "", None)


def temporary_sibling(path: Path, suffix: str = ".tmp") -> Path:
    """A new, empty, uniquely named file next to ``path`` (hidden, ending with ``suffix``), with the mode
    an ordinary ``open(path, "w")`` would give it (``0o666`` less the umask), to be renamed onto ``path``."""
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=suffix)
    os.close(fd)
    os.chmod(tmp, 0o666 & ~_umask())
    return Path(tmp)


def write_json_atomic(path: str | Path, data: Any) -> None:
    """Write ``data`` as strict JSON to ``path`` through a temporary file and a rename: never a
    half-written file. Non-finite numbers are written as ``null`` and noted (:func:`json_ready`).

    The file gets the mode an ordinary ``open(path, "w")`` would (``0o666`` less the umask, usually
    0644), not the 0600 of :func:`tempfile.mkstemp`. An :class:`OSError` names ``path`` itself (not the
    temporary file).
    """
    path = Path(path)
    text = json.dumps(json_ready(data), indent=2, allow_nan=False) + "\n"
    tmp = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = temporary_sibling(path)
        tmp.write_text(text)
        os.replace(tmp, path)
    except OSError as e:
        if tmp is not None:
            tmp.unlink(missing_ok=True)
        if e.errno is None:
            raise
        raise type(e)(e.errno, e.strerror, str(path)) from None
    except BaseException:
        if tmp is not None:
            tmp.unlink(missing_ok=True)
        raise


def _umask() -> int:
    """The process umask (read by setting and restoring it: there is no getter)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask
