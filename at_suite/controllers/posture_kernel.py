"""numba kernels of :class:`~at_suite.controllers.posture.PostureSolver`: the damped least-squares
iteration over a serial chain of hinge joints, every start in one call.

The chain (the bodies from the chain's root to the site's body, each with its hinge joints) is read from
the MuJoCo model by :func:`chain_of`; the kernel does the same arithmetic as the solver's reference path
(``mj_kinematics``, ``mj_jacSite``, :func:`at_suite.geometry.axis_angle`, ``np.linalg.solve``) with
rotation matrices instead of quaternions and a Cholesky solve, so the two agree to rounding.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np
from numba import njit

from .cholesky import cholesky

__all__ = ["Chain", "chain_of", "fold_chain", "solve_starts"]


@dataclass(frozen=True)
class Chain:
    """A site's kinematic chain: ``root`` (the body it hangs from: the world, or the last body above the
    site with a joint that is not an arm hinge), ``bodies`` (root's child down to the site's body),
    ``joint_start`` (``bodies[b]``'s joints are ``joints[joint_start[b]:joint_start[b + 1]]``),
    ``joints`` (MuJoCo joint ids) and ``arm_index`` (each joint's position among the arm's joints)."""

    root: int
    bodies: np.ndarray
    joint_start: np.ndarray
    joints: np.ndarray
    arm_index: np.ndarray


def chain_of(model: mujoco.MjModel, site_id: int, joint_ids: np.ndarray) -> Chain | None:
    """The chain from the site up to the first body with a joint that is not one of ``joint_ids`` (the
    arm's), or None when an arm joint on it is not a hinge or an arm joint is above it."""
    arm = {int(j): i for i, j in enumerate(joint_ids)}
    path = []
    body = int(model.site_bodyid[site_id])
    while body != 0:
        joints = range(int(model.body_jntadr[body]), int(model.body_jntadr[body]) + int(model.body_jntnum[body]))
        if any(j not in arm for j in joints):
            break
        if any(model.jnt_type[j] != mujoco.mjtJoint.mjJNT_HINGE for j in joints):
            return None
        path.append(body)
        body = int(model.body_parentid[body])
    above = body
    while above != 0:  # an arm joint above the root would move it
        if any(j in arm for j in range(int(model.body_jntadr[above]),
                                        int(model.body_jntadr[above]) + int(model.body_jntnum[above]))):
            return None
        above = int(model.body_parentid[above])
    path.reverse()
    joints, start = [], [0]
    for b in path:
        joints.extend(range(int(model.body_jntadr[b]), int(model.body_jntadr[b]) + int(model.body_jntnum[b])))
        start.append(len(joints))
    return Chain(root=body, bodies=np.array(path, dtype=np.int64), joint_start=np.array(start, dtype=np.int64),
                 joints=np.array(joints, dtype=np.int64), arm_index=np.array([arm[j] for j in joints], dtype=np.int64))


@njit(cache=True)
def _rotvec(R, q, out):
    """``out``: the axis-angle vector of a rotation matrix (Shepperd's quaternion, as
    :func:`at_suite.geometry.axis_angle`; ``q``: scratch of 4)."""
    t = R[0, 0] + R[1, 1] + R[2, 2]
    if t > 0:
        s = 2.0 * math.sqrt(1.0 + t)
        q[0] = 0.25 * s
        q[1] = (R[2, 1] - R[1, 2]) / s
        q[2] = (R[0, 2] - R[2, 0]) / s
        q[3] = (R[1, 0] - R[0, 1]) / s
    elif R[0, 0] > R[1, 1] and R[0, 0] > R[2, 2]:
        s = 2.0 * math.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2])
        q[0] = (R[2, 1] - R[1, 2]) / s
        q[1] = 0.25 * s
        q[2] = (R[0, 1] + R[1, 0]) / s
        q[3] = (R[0, 2] + R[2, 0]) / s
    elif R[1, 1] > R[2, 2]:
        s = 2.0 * math.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2])
        q[0] = (R[0, 2] - R[2, 0]) / s
        q[1] = (R[0, 1] + R[1, 0]) / s
        q[2] = 0.25 * s
        q[3] = (R[1, 2] + R[2, 1]) / s
    else:
        s = 2.0 * math.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1])
        q[0] = (R[1, 0] - R[0, 1]) / s
        q[1] = (R[0, 2] + R[2, 0]) / s
        q[2] = (R[1, 2] + R[2, 1]) / s
        q[3] = 0.25 * s
    n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    for i in range(4):
        q[i] /= n
    if q[0] < 0:
        for i in range(4):
            q[i] = -q[i]
    sin_half = math.sqrt(q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    if sin_half < 1e-12:
        out[:] = 0.0
        return
    f = 2.0 * math.atan2(sin_half, q[0]) / sin_half
    for i in range(3):
        out[i] = q[i + 1] * f


@njit(cache=True)
def _mat_mul(A, B, out):
    """``out = A @ B`` for 3x3 matrices (``out`` distinct from both)."""
    for i in range(3):
        for j in range(3):
            out[i, j] = A[i, 0] * B[0, j] + A[i, 1] * B[1, j] + A[i, 2] * B[2, j]


@njit(cache=True)
def fold_chain(root_R, root_p, body_R, body_p, joint_start, jnt_pos, site_R, site_p):
    """The chain as one fixed transform before each joint and one after the last, each joint's frame at
    its anchor: the site's pose is ``F_0 Rot_0 F_1 Rot_1 ... F_k`` with ``Rot_j`` the rotation of joint
    ``j`` about its axis, ``F_0`` starting at the root's pose. Returns the ``k + 1`` rotations and
    translations of the ``F``."""
    k = jnt_pos.shape[0]
    fix_R = np.empty((k + 1, 3, 3))
    fix_p = np.empty((k + 1, 3))
    R = root_R.copy()
    p = root_p.copy()
    T = np.empty((3, 3))
    for b in range(body_R.shape[0]):
        for i in range(3):
            p[i] += R[i, 0] * body_p[b, 0] + R[i, 1] * body_p[b, 1] + R[i, 2] * body_p[b, 2]
        _mat_mul(R, body_R[b], T)
        R[:] = T
        for j in range(joint_start[b], joint_start[b + 1]):
            c = jnt_pos[j]
            for i in range(3):
                p[i] += R[i, 0] * c[0] + R[i, 1] * c[1] + R[i, 2] * c[2]
            fix_R[j] = R
            fix_p[j] = p
            R[:] = np.eye(3)
            p[:] = -c
    fix_p[k] = p
    for i in range(3):
        fix_p[k, i] += R[i, 0] * site_p[0] + R[i, 1] * site_p[1] + R[i, 2] * site_p[2]
    _mat_mul(R, site_R, T)
    fix_R[k] = T
    return fix_R, fix_p


@njit(cache=True)
def _site_kinematics(q, fix_R, fix_p, jnt_axis, jnt_qpos0, arm_index, axes, anchors, R, p, T, Rot):
    """The site's world rotation and position (``R``, ``p``) with the arm at ``q``; fills each chain
    joint's world axis and anchor (``axes``, ``anchors``; ``T``, ``Rot``: 3x3 scratch)."""
    k = jnt_axis.shape[0]
    R[:] = 0.0
    R[0, 0] = R[1, 1] = R[2, 2] = 1.0
    p[:] = 0.0
    for j in range(k + 1):
        for i in range(3):
            p[i] += R[i, 0] * fix_p[j, 0] + R[i, 1] * fix_p[j, 1] + R[i, 2] * fix_p[j, 2]
        _mat_mul(R, fix_R[j], T)
        R[:] = T
        if j == k:
            break
        a0, a1, a2 = jnt_axis[j, 0], jnt_axis[j, 1], jnt_axis[j, 2]
        for i in range(3):
            anchors[j, i] = p[i]
            axes[j, i] = R[i, 0] * a0 + R[i, 1] * a1 + R[i, 2] * a2
        theta = q[arm_index[j]] - jnt_qpos0[j]
        c, s = math.cos(theta), math.sin(theta)
        v = 1.0 - c
        Rot[0, 0] = c + a0 * a0 * v
        Rot[0, 1] = a0 * a1 * v - a2 * s
        Rot[0, 2] = a0 * a2 * v + a1 * s
        Rot[1, 0] = a1 * a0 * v + a2 * s
        Rot[1, 1] = c + a1 * a1 * v
        Rot[1, 2] = a1 * a2 * v - a0 * s
        Rot[2, 0] = a2 * a0 * v - a1 * s
        Rot[2, 1] = a2 * a1 * v + a0 * s
        Rot[2, 2] = c + a2 * a2 * v
        _mat_mul(R, Rot, T)
        R[:] = T


@njit(cache=True)
def _cholesky_solve(A, b, L, y, x):
    """``x = A^-1 b`` for a symmetric positive-definite ``A`` (``L``, ``y``: scratch)."""
    n = A.shape[0]
    cholesky(A, L)  # A = J J^T + damping I: positive definite
    for i in range(n):
        s = b[i]
        for k in range(i):
            s -= L[i, k] * y[k]
        y[i] = s / L[i, i]
    for i in range(n - 1, -1, -1):
        s = y[i]
        for k in range(i + 1, n):
            s -= L[k, i] * x[k]
        x[i] = s / L[i, i]


@njit(cache=True)
def _solve_one(q, lower, upper, fix_R, fix_p, jnt_axis, jnt_qpos0, arm_index, goal_p, goal_R, iterations,
               tolerance, damping, stall):
    """Damped least squares from ``q`` (clipped to the limits first, updated in place): True on convergence,
    and the number of steps taken.

    Stops early, unconverged, when no joint moves by more than ``stall`` (rad) in a step (with ``stall=0``:
    when a step leaves ``q`` exactly where it was, a fixed point the iteration never leaves)."""
    n = q.shape[0]
    k = jnt_axis.shape[0]
    axes = np.empty((k, 3))
    anchors = np.empty((k, 3))
    e = np.empty(6)
    J = np.zeros((6, n))
    A = np.empty((6, 6))
    for i in range(n):
        q[i] = min(max(q[i], lower[i]), upper[i])
    R = np.empty((3, 3))
    p = np.empty(3)
    T = np.empty((3, 3))
    Rot = np.empty((3, 3))
    G = np.empty((3, 3))
    quat = np.empty(4)
    w = np.empty(3)
    L = np.zeros((6, 6))
    y = np.empty(6)
    x = np.empty(6)
    for it in range(iterations):
        _site_kinematics(q, fix_R, fix_p, jnt_axis, jnt_qpos0, arm_index, axes, anchors, R, p, T, Rot)
        for i in range(3):
            e[i] = goal_p[i] - p[i]
        for i in range(3):
            for j in range(3):
                G[i, j] = goal_R[i, 0] * R[j, 0] + goal_R[i, 1] * R[j, 1] + goal_R[i, 2] * R[j, 2]
        _rotvec(G, quat, w)
        for i in range(3):
            e[3 + i] = w[i]
        if (math.sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]) < tolerance
                and math.sqrt(e[3] * e[3] + e[4] * e[4] + e[5] * e[5]) < tolerance):
            return True, it
        for j in range(k):
            col = arm_index[j]
            ax, an = axes[j], anchors[j]
            r0, r1, r2 = p[0] - an[0], p[1] - an[1], p[2] - an[2]
            J[0, col] = ax[1] * r2 - ax[2] * r1
            J[1, col] = ax[2] * r0 - ax[0] * r2
            J[2, col] = ax[0] * r1 - ax[1] * r0
            J[3, col] = ax[0]
            J[4, col] = ax[1]
            J[5, col] = ax[2]
        for r in range(6):
            for c in range(r, 6):
                s = 0.0
                for i in range(n):
                    s += J[r, i] * J[c, i]
                A[r, c] = s
                A[c, r] = s
            A[r, r] += damping
        _cholesky_solve(A, e, L, y, x)
        moved = 0.0
        for i in range(n):
            s = 0.0
            for r in range(6):
                s += J[r, i] * x[r]
            new = min(max(q[i] + 0.5 * s, lower[i]), upper[i])
            moved = max(moved, abs(new - q[i]))
            q[i] = new
        if moved <= stall:
            return False, it + 1
    return False, iterations


@njit(cache=True)
def solve_starts(starts, lower, upper, fix_R, fix_p, jnt_axis, jnt_qpos0, arm_index, goal_p, goal_R, iterations,
                 tolerance, damping, stall, first_only):
    """Damped least squares from each row of ``starts``: the final configurations, which converged and the
    steps each took (``first_only``: stop after the first that converges)."""
    out = starts.copy()
    ok = np.zeros(starts.shape[0], dtype=np.bool_)
    steps = np.zeros(starts.shape[0], dtype=np.int64)
    for s in range(starts.shape[0]):
        ok[s], steps[s] = _solve_one(out[s], lower, upper, fix_R, fix_p, jnt_axis, jnt_qpos0, arm_index, goal_p, goal_R,
                                     iterations, tolerance, damping, stall)
        if ok[s] and first_only:
            break
    return out, ok, steps
