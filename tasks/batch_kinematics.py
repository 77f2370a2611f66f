"""MuJoCo's own kinematics for many postures in one compiled call: the kinematic plant's placement
and the true Jacobian of a batch of episodes (``tasks.physics.ArmPhysics.place_many``,
``hand_jacobians``).

Per posture the arm's joint angles are written into the MjData's ``qpos`` and MuJoCo's
``mj_kinematics`` (and, for the Jacobian, ``mj_comPos`` and ``mj_jacSite`` / ``mj_jacBody``) is
called through its C entry point from a numba loop, so a batch costs MuJoCo's arithmetic and no
Python per posture, and every hand position and Jacobian is MuJoCo's, to the bit, as one call of
the Python bindings per posture gives it (tested). Why not another route: ``mujoco.rollout`` and
``mujoco.batch.Batch.step`` integrate the dynamics (``mj_step``), not a placement;
``Batch.forward(stage=mjSTAGE_POS)`` places but also runs the position stage's collision detection
and inertia (3-10x the cost of ``mj_kinematics`` on the shipped and foreign arms); a forward
kinematics of our own from the body tree would have to repeat MuJoCo's quaternion arithmetic to
the last bit to keep the records of the sequential engine, and would not be MuJoCo's.

Where the C library cannot be found (a MuJoCo build without it beside its bindings) or numba's JIT
is off (``NUMBA_DISABLE_JIT=1``) the same calls are made through the Python bindings, one per
posture (``COMPILED`` says which). The functions take the MjModel and MjData of the bindings
(``physics.model.ptr``, ``physics.data.ptr``) and leave the data at the last posture.
"""
from __future__ import annotations

import ctypes
import glob
import os

import mujoco
import numba
import numpy as np
from llvmlite import ir
from numba import types
from numba.extending import intrinsic

__all__ = ["COMPILED", "hand_points", "hand_jacobians"]

_njit = numba.njit(cache=True, nogil=True)


def _entry_points() -> dict | None:
    """The C addresses of the MuJoCo functions the loops call, or None (module docstring)."""
    if numba.config.DISABLE_JIT:
        return None
    here = os.path.dirname(mujoco.__file__)
    for pattern in ("libmujoco.so*", "libmujoco*.dylib", "mujoco*.dll"):
        for path in sorted(glob.glob(os.path.join(here, pattern))):
            try:
                lib = ctypes.CDLL(path)
                return {name: ctypes.cast(getattr(lib, name), ctypes.c_void_p).value
                        for name in ("mj_kinematics", "mj_comPos", "mj_jacSite", "mj_jacBody")}
            except (OSError, AttributeError):
                continue
    return None


_C = _entry_points()
#: Whether the batches run in one compiled loop (else one call of the Python bindings per posture).
COMPILED = _C is not None


@intrinsic
def _call_md(typingctx, fn, m, d):
    """``fn(m, d)``: a MuJoCo function of (const mjModel*, mjData*), all three given as addresses."""
    def codegen(context, builder, signature, args):
        ptr = ir.IntType(8).as_pointer()
        f = builder.inttoptr(args[0], ir.FunctionType(ir.VoidType(), [ptr, ptr]).as_pointer())
        builder.call(f, [builder.inttoptr(args[1], ptr), builder.inttoptr(args[2], ptr)])
        return context.get_dummy_value()
    return types.void(types.intp, types.intp, types.intp), codegen


@intrinsic
def _call_jac(typingctx, fn, m, d, jacp, obj):
    """``fn(m, d, jacp, NULL, obj)``: ``mj_jacSite`` / ``mj_jacBody`` (the rotational part not asked)."""
    def codegen(context, builder, signature, args):
        ptr, dbl = ir.IntType(8).as_pointer(), ir.DoubleType().as_pointer()
        fnty = ir.FunctionType(ir.VoidType(), [ptr, ptr, dbl, dbl, ir.IntType(32)])
        f = builder.inttoptr(args[0], fnty.as_pointer())
        builder.call(f, [builder.inttoptr(args[1], ptr), builder.inttoptr(args[2], ptr),
                         builder.inttoptr(args[3], dbl), ir.Constant(dbl, None),
                         builder.trunc(args[4], ir.IntType(32))])
        return context.get_dummy_value()
    return types.void(types.intp, types.intp, types.intp, types.intp, types.intp), codegen


@_njit
def _place(kinematics, m, d, qpos, qadr, angles, points, point, out):
    for a in range(angles.shape[0]):
        for j in range(qadr.shape[0]):
            qpos[qadr[j]] = angles[a, j]
        _call_md(kinematics, m, d)
        for c in range(3):
            out[a, c] = points[point, c]


@_njit
def _jacobians(kinematics, com_pos, jac, m, d, qpos, qadr, dofadr, angles, point, jacp, out):
    for a in range(angles.shape[0]):
        for j in range(qadr.shape[0]):
            qpos[qadr[j]] = angles[a, j]
        _call_md(kinematics, m, d)
        _call_md(com_pos, m, d)
        jacp[:, :] = 0.0
        _call_jac(jac, m, d, jacp.ctypes.data, point)
        for r in range(3):
            for j in range(dofadr.shape[0]):
                out[a, r, j] = jacp[r, dofadr[j]]


def _angles(angles, qadr) -> np.ndarray:
    a = np.ascontiguousarray(angles, dtype=np.float64)
    if a.ndim != 2 or a.shape[1] != len(qadr):
        raise ValueError(f"angles must have shape (k, {len(qadr)}), one row of joint angles (radians) per "
                         f"posture, got {a.shape}")
    if not np.isfinite(a).all():
        raise ValueError("angles must be finite")
    return a


def hand_points(model: mujoco.MjModel, data: mujoco.MjData, qadr, site: bool, point: int, angles) -> np.ndarray:
    """The world position (k, 3) of the hand point (site ``point`` if ``site``, else body ``point``'s
    origin) after ``mj_kinematics`` at each row of ``angles`` (k, n), radians, written into
    ``qpos[qadr]`` (the other entries of ``qpos`` as they are)."""
    qadr = np.ascontiguousarray(qadr, dtype=np.int64)
    angles = _angles(angles, qadr)
    out = np.empty((len(angles), 3))
    points = data.site_xpos if site else data.xpos
    if COMPILED:
        _place(_C["mj_kinematics"], model._address, data._address, data.qpos, qadr, angles, points, int(point), out)
        return out
    for a, q in enumerate(angles):
        data.qpos[qadr] = q
        mujoco.mj_kinematics(model, data)
        out[a] = points[point]
    return out


def hand_jacobians(model: mujoco.MjModel, data: mujoco.MjData, qadr, dofadr, site: bool, point: int,
                   angles) -> np.ndarray:
    """d hand point / d joint angles (k, 3, n), per radian, at each row of ``angles`` (k, n):
    ``mj_kinematics``, ``mj_comPos`` and ``mj_jacSite`` (``site``) or ``mj_jacBody``, the columns of
    the joints' ``dofadr``, as ``ArmPhysics.hand_jacobian`` takes them before projecting."""
    qadr = np.ascontiguousarray(qadr, dtype=np.int64)
    dofadr = np.ascontiguousarray(dofadr, dtype=np.int64)
    angles = _angles(angles, qadr)
    out = np.empty((len(angles), 3, len(dofadr)))
    jacp = np.zeros((3, model.nv))
    if COMPILED:
        _jacobians(_C["mj_kinematics"], _C["mj_comPos"], _C["mj_jacSite" if site else "mj_jacBody"], model._address,
                   data._address, data.qpos, qadr, dofadr, angles, int(point), jacp, out)
        return out
    jac = mujoco.mj_jacSite if site else mujoco.mj_jacBody
    for a, q in enumerate(angles):
        data.qpos[qadr] = q
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        jacp[:] = 0.0
        jac(model, data, jacp, None, point)
        out[a] = jacp[:, dofadr]
    return out
