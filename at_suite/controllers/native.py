"""MuJoCo's C functions as ctypes function objects, callable from numba-compiled code.

The ``mujoco`` Python package ships its shared library next to its bindings; loading that file again
with :mod:`ctypes` gives the very library the bindings run (the dynamic loader hands back the loaded
copy), so a numba kernel can call ``mj_step1`` / ``mj_step2`` and ``mj_jacSite`` on
the bindings' own ``mjModel`` / ``mjData`` (their ``_address``) without a Python call per physics
substep.

Pointers are passed as ``size_t`` (an ``mjModel*``, ``mjData*`` or ``mjtNum*`` address: the bindings'
``_address``, or ``array.ctypes.data`` inside a kernel). :data:`FUNCTIONS` is None, with the reason in
:data:`UNAVAILABLE`, where the library cannot be found or loaded; callers then keep to the bindings.
"""

from __future__ import annotations

import ctypes
import glob
import os
from typing import NamedTuple

import mujoco

__all__ = ["MujocoFunctions", "FUNCTIONS", "UNAVAILABLE", "library_path"]


class MujocoFunctions(NamedTuple):
    """The C functions a compiled control step calls (signatures as in ``mujoco.h``)."""

    mj_step: object
    mj_step1: object
    mj_step2: object
    mj_forward: object
    mj_jacSite: object


def library_path() -> str | None:
    """Path of the MuJoCo shared library inside the installed ``mujoco`` package (None if not found)."""
    folder = os.path.dirname(mujoco.__file__)
    version = mujoco.__version__
    for pattern in (f"libmujoco.so.{version}", f"libmujoco.{version}.dylib", "mujoco.dll", "libmujoco*.so*",
                    "libmujoco*.dylib"):
        found = sorted(glob.glob(os.path.join(folder, pattern)))
        if found:
            return found[0]
    return None


def _load() -> tuple[MujocoFunctions | None, str | None]:
    path = library_path()
    if path is None:
        return None, f"no MuJoCo shared library in {os.path.dirname(mujoco.__file__)}"
    try:
        lib = ctypes.CDLL(path)
        if lib.mj_version() != mujoco.mj_version():
            return None, f"{path} is MuJoCo {lib.mj_version()}, the bindings run {mujoco.mj_version()}"
    except (OSError, AttributeError) as e:
        return None, f"cannot load {path}: {e}"
    ptr, integer = ctypes.c_size_t, ctypes.c_int

    def function(name: str, *argtypes):
        f = getattr(lib, name)
        f.argtypes = argtypes
        f.restype = None
        return f

    return MujocoFunctions(
        mj_step=function("mj_step", ptr, ptr),
        mj_step1=function("mj_step1", ptr, ptr),
        mj_step2=function("mj_step2", ptr, ptr),
        mj_forward=function("mj_forward", ptr, ptr),
        mj_jacSite=function("mj_jacSite", ptr, ptr, ptr, ptr, integer),  # (m, d, jacp, jacr, site)
    ), None


FUNCTIONS, UNAVAILABLE = _load()
"""The loaded functions (None where unavailable) and why not (None where available)."""
