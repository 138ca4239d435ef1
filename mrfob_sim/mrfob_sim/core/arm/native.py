"""MuJoCo's C functions, callable from numba-jitted kernels.

The arm's RK4 step evaluates MuJoCo's forward dynamics four times per step, with the friction
of every joint computed between the position and the acceleration stage. From Python each of
those calls costs a few microseconds of interpreter work, more than the physics of a
twelve-degree-of-freedom chain; from a jitted loop it costs nothing. The ``mujoco`` bindings
expose no function pointers, so this module opens the very ``libmujoco`` shared library that
the bindings loaded (the file beside ``mujoco/__init__.py``; the dynamic loader hands back the
already loaded object) with :mod:`ctypes`, which numba calls natively.

The outer loop (:mod:`.outer_loop`) calls the position and velocity stages and
``mj_jacSite`` the same way: in Python its six MuJoCo calls and the small matrix products
around them cost about 46 us per update, jitted a few (``benchmarks/bench_arm.py``).

The kernels take the functions' addresses as an argument (:data:`FUNCTIONS`, an integer
array) and call them through :func:`call_model_data`, an LLVM intrinsic: a ctypes function
object used inside a jitted function would be a dynamic global, which numba refuses to cache,
and the kernels would be compiled again in every process (about 4 s). The model and data
pointers are the bindings' ``MjModel._address`` / ``MjData._address``; their arrays
(``data.qpos`` ...) are numpy views of the same memory, which the kernels read and write.
"""

from __future__ import annotations

import ctypes
from pathlib import Path

from llvmlite import ir
import mujoco
from numba import types
from numba.extending import intrinsic
import numpy as np

__all__ = ['F_ACCELERATION', 'F_ACTUATION', 'F_JAC_SITE', 'F_POSITION', 'F_VELOCITY', 'FUNCTIONS',
           'LIBRARY', 'address', 'call_jac_site', 'call_model_data']


def _library_path() -> Path:
    folder = Path(mujoco.__file__).resolve().parent
    version = mujoco.mj_versionString()
    exact = folder / f'libmujoco.so.{version}'
    if exact.exists():
        return exact
    found = sorted(folder.glob('libmujoco.so*'))
    if not found:
        msg = f'no libmujoco.so* beside {folder / "__init__.py"}: the mujoco wheel is broken'
        raise ImportError(msg)
    return found[0]


LIBRARY = ctypes.CDLL(str(_library_path()))


# The stages of mj_forward (MuJoCo's engine_forward), each void f(const mjModel*, mjData*):
# kinematics, mass matrix and its factor, tendon and actuator lengths and moments;
# velocities, bias and passive forces, actuator velocities; actuator forces; the smooth
# acceleration qacc_smooth = M^-1 qfrc_smooth; and the outer loop's site Jacobian,
# void mj_jacSite(const mjModel*, const mjData*, mjtNum* jacp, mjtNum* jacr, int site).
# Indices into FUNCTIONS:
F_POSITION, F_VELOCITY, F_ACTUATION, F_ACCELERATION, F_JAC_SITE = 0, 1, 2, 3, 4
_NAMES = ('mj_fwdPosition', 'mj_fwdVelocity', 'mj_fwdActuation', 'mj_fwdAcceleration',
          'mj_jacSite')
FUNCTIONS = np.array([ctypes.cast(getattr(LIBRARY, name), ctypes.c_void_p).value
                      for name in _NAMES], dtype=np.uint64)


@intrinsic
def call_model_data(typingctx, function, model, data):
    """Call the C function at address ``function`` as f(model, data) (jitted code only).

    All three arguments are integers (addresses); the function returns nothing.
    """
    for a in (function, model, data):
        if not isinstance(a, types.Integer):
            return None
    sig = types.void(function, model, data)

    def codegen(context, builder, signature, args):
        word = ir.IntType(64)
        f, m, d = (builder.zext(a, word) if a.type.width < 64 else a for a in args)
        pointer = ir.PointerType(ir.IntType(8))
        fnty = ir.FunctionType(ir.VoidType(), [pointer, pointer])
        callee = builder.inttoptr(f, fnty.as_pointer())
        builder.call(callee, [builder.inttoptr(m, pointer), builder.inttoptr(d, pointer)])
        return context.get_dummy_value()

    return sig, codegen


@intrinsic
def call_jac_site(typingctx, function, model, data, jacp, jacr, site):
    """Call mj_jacSite at address ``function`` as f(model, data, jacp, jacr, site) (jitted).

    ``jacp``, ``jacr``: addresses of the (3, nv) row-major float64 outputs; ``site``: its id.
    All six arguments are integers; the function returns nothing.
    """
    for a in (function, model, data, jacp, jacr, site):
        if not isinstance(a, types.Integer):
            return None
    sig = types.void(function, model, data, jacp, jacr, site)

    def codegen(context, builder, signature, args):
        word = ir.IntType(64)
        f, m, d, p, r = (builder.zext(a, word) if a.type.width < 64 else a for a in args[:5])
        site_id = builder.trunc(args[5], ir.IntType(32)) if args[5].type.width > 32 else \
            builder.sext(args[5], ir.IntType(32)) if args[5].type.width < 32 else args[5]
        pointer = ir.PointerType(ir.IntType(8))
        real = ir.PointerType(ir.DoubleType())
        fnty = ir.FunctionType(ir.VoidType(), [pointer, pointer, real, real, ir.IntType(32)])
        callee = builder.inttoptr(f, fnty.as_pointer())
        builder.call(callee, [builder.inttoptr(m, pointer), builder.inttoptr(d, pointer),
                              builder.inttoptr(p, real), builder.inttoptr(r, real), site_id])
        return context.get_dummy_value()

    return sig, codegen


def address(obj) -> int:
    """Return the C address of a ``mujoco.MjModel`` or ``mujoco.MjData``."""
    return int(obj._address)
