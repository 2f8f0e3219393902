"""The end effector's pose and its errors to a waypoint target, for one state, in one compiled call.

:func:`pose_errors` does what an arm env step computes with :mod:`at_suite.geometry`'s one-state paths
(:meth:`~at_suite.envs.manipulation.arm.ArmEnv.eef_pose`, the position error's :func:`~at_suite.geometry.norm`,
:func:`~at_suite.geometry.angle_between` and :func:`~at_suite.geometry.rotation_error_base`) with the
same operations in the same order: the matrix products through ``np.dot`` (the BLAS numpy calls), Shepperd's
method on scalars. It stops short of the final ``arccos`` / ``arctan2``, which numpy's own functions finish
(:func:`finish_angle`, :func:`finish_rotation_error`): numpy's vectorised versions may round differently
from the C library a compiled function calls. The results are those of the numpy expressions, bit for bit
(tests/envs/test_pose_kernel.py).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["pose_errors", "finish_angle", "finish_rotation_error"]


@njit(cache=True)
def _shepperd(R):
    """(w, x, y, z) unit quaternion of a rotation matrix, w >= 0: ``geometry._mat_to_quat_single``."""
    r00, r01, r02 = R[0, 0], R[0, 1], R[0, 2]
    r10, r11, r12 = R[1, 0], R[1, 1], R[1, 2]
    r20, r21, r22 = R[2, 0], R[2, 1], R[2, 2]
    q = np.empty(4)
    t = r00 + r11 + r22
    if t > 0:
        s = 2.0 * math.sqrt(1.0 + t)
        q[0], q[1], q[2], q[3] = 0.25 * s, (r21 - r12) / s, (r02 - r20) / s, (r10 - r01) / s
    elif r00 > r11 and r00 > r22:
        s = 2.0 * math.sqrt(1.0 + r00 - r11 - r22)
        q[0], q[1], q[2], q[3] = (r21 - r12) / s, 0.25 * s, (r01 + r10) / s, (r02 + r20) / s
    elif r11 > r22:
        s = 2.0 * math.sqrt(1.0 + r11 - r00 - r22)
        q[0], q[1], q[2], q[3] = (r02 - r20) / s, (r01 + r10) / s, 0.25 * s, (r12 + r21) / s
    else:
        s = 2.0 * math.sqrt(1.0 + r22 - r00 - r11)
        q[0], q[1], q[2], q[3] = (r10 - r01) / s, (r02 + r20) / s, (r12 + r21) / s, 0.25 * s
    n = math.sqrt(np.dot(q, q))
    for i in range(4):
        q[i] = q[i] / n
    if q[0] < 0:
        for i in range(4):
            q[i] = -q[i]
    return q


@njit(cache=True)
def pose_errors(R_bw, p_bw, site_pos, site_mat, goal_pos, goal_rot):
    """The controlled site's base-frame pose and its errors to a base-frame goal.

    ``R_bw``, ``p_bw``: the base frame's rotation (C-contiguous) and translation from the world
    (``base_T_world``); ``site_pos``, ``site_mat``: the site's world position and rotation matrix.
    Returns ``(pos, rot, position_error, cos_half, q_error, sin_half)``: the pose (``eef_pose``), the
    position error (m), the orientation error's clipped half-angle cosine (:func:`finish_angle` gives
    the angle ``angle_between(rot, goal_rot)``), and the quaternion of ``goal_rot rot^T`` with the sine
    of its half angle (:func:`finish_rotation_error` gives ``rotation_error_base(rot, goal_rot)``).
    """
    pos = np.dot(R_bw, site_pos) + p_bw
    rot = np.dot(R_bw, site_mat)
    d = goal_pos - pos
    position_error = math.sqrt(np.dot(d, d))
    # angle_between: quat_angle(mat_to_quat(rot^T goal)), the quaternion normalised once more
    q = _shepperd(np.dot(rot.T, goal_rot))
    n = math.sqrt(((q[0] * q[0] + q[1] * q[1]) + q[2] * q[2]) + q[3] * q[3])
    c = abs(q[0] / n)
    if 0.0 > c:  # min(max(c, 0.0), 1.0) as Python's min / max compare (NaN kept)
        c = 0.0
    if 1.0 < c:
        c = 1.0
    # rotation_error_base: axis_angle(goal rot^T)
    q_error = _shepperd(np.dot(goal_rot, rot.T))
    v = q_error[1:]
    sin_half = math.sqrt(np.dot(v, v))
    return pos, rot, position_error, c, q_error, sin_half


def finish_angle(cos_half: float) -> float:
    """The angle (rad) of :func:`pose_errors`'s clipped half-angle cosine: ``2 arccos``, numpy's."""
    return float(2.0 * np.arccos(cos_half))


def finish_rotation_error(q_error: np.ndarray, sin_half: float) -> np.ndarray:
    """The axis-angle vector of :func:`pose_errors`'s ``q_error`` (``axis_angle``'s last step, numpy's)."""
    if sin_half < 1e-12:
        return np.zeros(3)
    return q_error[1:] * (2.0 * np.arctan2(sin_half, q_error[0]) / sin_half)
