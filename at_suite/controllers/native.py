"""MuJoCo's C functions, called from numba-compiled code through their addresses.

The ``mujoco`` Python package ships its shared library next to its bindings; loading that file again
with :mod:`ctypes` gives the very library the bindings run (the dynamic loader hands back the loaded
copy), so a numba kernel can call ``mj_step1`` / ``mj_step2`` and ``mj_jacSite`` on the bindings' own
``mjModel`` / ``mjData`` (their ``_address``) without a Python call per physics substep.

The functions' addresses (:data:`ADDRESSES`) are passed to the kernel as integers and called through
:func:`call_model_data` and :func:`call_jac_site` (numba intrinsics): nothing process-specific is
compiled in, so the kernel is cached on disk like the others. Pointers are integers too (an
``mjModel*``, ``mjData*`` or ``mjtNum*`` address: the bindings' ``_address``, or ``array.ctypes.data``
inside a kernel). :data:`ADDRESSES` is None, with the reason in :data:`UNAVAILABLE`, where the library
cannot be found or loaded; callers then keep to the bindings.
"""

from __future__ import annotations

import ctypes
import glob
import os
from typing import NamedTuple

import mujoco
from llvmlite import ir
from numba import types
from numba.extending import intrinsic

__all__ = ["MujocoAddresses", "ADDRESSES", "UNAVAILABLE", "library_path", "call_model_data", "call_jac_site"]


class MujocoAddresses(NamedTuple):
    """Addresses of the C functions a compiled control step calls (signatures as in ``mujoco.h``)."""

    mj_step: int  # void (const mjModel*, mjData*)
    mj_step1: int
    mj_step2: int
    mj_forward: int
    mj_jacSite: int  # void (const mjModel*, const mjData*, mjtNum* jacp, mjtNum* jacr, int site)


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


def _load() -> tuple[MujocoAddresses | None, str | None]:
    path = library_path()
    if path is None:
        return None, f"no MuJoCo shared library in {os.path.dirname(mujoco.__file__)}"
    try:
        lib = ctypes.CDLL(path)
        if lib.mj_version() != mujoco.mj_version():
            return None, f"{path} is MuJoCo {lib.mj_version()}, the bindings run {mujoco.mj_version()}"
        address = {name: ctypes.cast(getattr(lib, name), ctypes.c_void_p).value for name in MujocoAddresses._fields}
    except (OSError, AttributeError) as e:
        return None, f"cannot load {path}: {e}"
    return MujocoAddresses(**address), None


ADDRESSES, UNAVAILABLE = _load()
"""The functions' addresses (None where unavailable) and why not (None where available)."""


_I64 = ir.IntType(64)


@intrinsic
def call_model_data(typingctx, function, model, data):
    """``function(model, data)`` for a C function ``void f(const mjModel*, mjData*)`` at address ``function``
    (all three integers)."""
    sig = types.void(types.intp, types.intp, types.intp)

    def codegen(context, builder, signature, args):
        f, m, d = args
        fnty = ir.FunctionType(ir.VoidType(), [_I64, _I64])
        builder.call(builder.inttoptr(f, fnty.as_pointer()), [m, d])
        return context.get_dummy_value()

    return sig, codegen


@intrinsic
def call_jac_site(typingctx, function, model, data, jacp, jacr, site):
    """``mj_jacSite(model, data, jacp, jacr, site)`` at address ``function`` (pointers as integers)."""
    sig = types.void(types.intp, types.intp, types.intp, types.intp, types.intp, types.intp)

    def codegen(context, builder, signature, args):
        f, m, d, p, r, s = args
        fnty = ir.FunctionType(ir.VoidType(), [_I64, _I64, _I64, _I64, ir.IntType(32)])
        builder.call(builder.inttoptr(f, fnty.as_pointer()), [m, d, p, r, builder.trunc(s, ir.IntType(32))])
        return context.get_dummy_value()

    return sig, codegen
