"""Pose math on homogeneous transforms and quaternions.

Conventions, stated once for the whole package:

* A pose is a 4x4 homogeneous transform ``a_T_b`` (frame ``b`` expressed in frame ``a``).
* Quaternions are **(w, x, y, z)** everywhere in at_suite (templates, targets, observations).
  robosuite reports **(x, y, z, w)**; convert at the boundary with :func:`xyzw_to_wxyz`.
* Rotation error from the current end-effector orientation to the goal is ``R_ee^-1 R_goal``
  (in the end-effector frame); its angle is ``2 acos(|w|)``, which is sign-invariant.
* OSC takes rotation commands in the base frame: :func:`rotation_error_base` gives the
  axis-angle vector of ``R_goal R_ee^-1``.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence

import numpy as np
from scipy.spatial.transform import Rotation

ArrayLike = Sequence[float] | np.ndarray

__all__ = [
    "norm",
    "xyzw_to_wxyz",
    "wxyz_to_xyzw",
    "quat_normalize",
    "quat_to_mat",
    "mat_to_quat",
    "rpy_to_quat",
    "quat_to_rpy",
    "make_pose",
    "pose_position",
    "pose_rotation",
    "pose_quat",
    "compose",
    "invert",
    "relative_rotation",
    "rotation_angle",
    "quat_angle",
    "quat_angle_between",
    "angle_between",
    "axis_angle",
    "axis_angle_to_mat",
    "rotation_error_base",
    "rot6d",
    "rot6d_to_mat",
    "look_at",
]


def xyzw_to_wxyz(q: ArrayLike) -> np.ndarray:
    """Convert a (x, y, z, w) quaternion (robosuite, scipy) to (w, x, y, z) (MuJoCo, at_suite)."""
    q = np.asarray(q, dtype=float)
    return np.concatenate([q[..., 3:4], q[..., 0:3]], axis=-1)


def wxyz_to_xyzw(q: ArrayLike) -> np.ndarray:
    """Convert a (w, x, y, z) quaternion to (x, y, z, w)."""
    q = np.asarray(q, dtype=float)
    return np.concatenate([q[..., 1:4], q[..., 0:1]], axis=-1)


def norm(v: np.ndarray) -> float:
    """Euclidean norm of a float array (all its entries), as a float: ``float(np.linalg.norm(v))``,
    computed as numpy does (the square root of the flattened array's dot product with itself) with
    less overhead per call."""
    v = v.ravel(order="K")
    return math.sqrt(v.dot(v))


def quat_normalize(q: ArrayLike) -> np.ndarray:
    """Quaternion scaled to unit norm (component order and sign unchanged)."""
    q = np.asarray(q, dtype=float)
    # np.linalg.norm(q, axis=-1, keepdims=True) is this, with less overhead per call
    return q / np.sqrt(np.add.reduce(q * q, axis=-1, keepdims=True))


def _canonical_wxyz(q: np.ndarray) -> np.ndarray:
    sign = np.where(q[..., :1] < 0.0, -1.0, 1.0)
    return q * sign


def quat_to_mat(q_wxyz: ArrayLike) -> np.ndarray:
    """Rotation matrix (3x3, or ...x3x3) of a (w, x, y, z) quaternion."""
    return Rotation.from_quat(wxyz_to_xyzw(quat_normalize(q_wxyz))).as_matrix()


def mat_to_quat(R: ArrayLike) -> np.ndarray:
    """(w, x, y, z) quaternion of a rotation matrix, with w >= 0."""
    R = np.asarray(R, dtype=float)
    if R.shape == (3, 3):
        return _mat_to_quat_single(R)
    return _canonical_wxyz(xyzw_to_wxyz(Rotation.from_matrix(R).as_quat()))


def _mat_to_quat_single(R: np.ndarray) -> np.ndarray:
    # Shepperd's method on one matrix: a tenth of scipy's per-call overhead, used every env step; the
    # arithmetic on Python floats (the same IEEE operations as on numpy scalars, faster), the norm as
    # np.linalg.norm computes it (sqrt of q.dot(q))
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = R.tolist()
    t = r00 + r11 + r22
    if t > 0:
        s = 2.0 * math.sqrt(1.0 + t)
        q = np.array([0.25 * s, (r21 - r12) / s, (r02 - r20) / s, (r10 - r01) / s])
    elif r00 > r11 and r00 > r22:
        s = 2.0 * math.sqrt(1.0 + r00 - r11 - r22)
        q = np.array([(r21 - r12) / s, 0.25 * s, (r01 + r10) / s, (r02 + r20) / s])
    elif r11 > r22:
        s = 2.0 * math.sqrt(1.0 + r11 - r00 - r22)
        q = np.array([(r02 - r20) / s, (r01 + r10) / s, 0.25 * s, (r12 + r21) / s])
    else:
        s = 2.0 * math.sqrt(1.0 + r22 - r00 - r11)
        q = np.array([(r10 - r01) / s, (r02 + r20) / s, (r12 + r21) / s, 0.25 * s])
    q /= math.sqrt(q.dot(q))
    return -q if q[0] < 0 else q


def rpy_to_quat(rpy: ArrayLike) -> np.ndarray:
    """(w, x, y, z) quaternion of fixed-axis roll, pitch, yaw (radians): R = Rz(yaw) Ry(pitch) Rx(roll)."""
    return _canonical_wxyz(xyzw_to_wxyz(Rotation.from_euler("xyz", np.asarray(rpy, dtype=float)).as_quat()))


def quat_to_rpy(q_wxyz: ArrayLike) -> np.ndarray:
    """Fixed-axis roll, pitch, yaw (radians) of a (w, x, y, z) quaternion (at pitch +-90 deg, yaw = 0)."""
    with warnings.catch_warnings():  # gimbal lock is expected for e.g. a horizontal approach; handled above
        warnings.simplefilter("ignore", UserWarning)
        return Rotation.from_quat(wxyz_to_xyzw(quat_normalize(q_wxyz))).as_euler("xyz")


def make_pose(position: ArrayLike = (0.0, 0.0, 0.0), quat_wxyz: ArrayLike | None = None,
              rotation: ArrayLike | None = None) -> np.ndarray:
    """4x4 transform from a position and either a (w, x, y, z) quaternion or a 3x3 rotation."""
    T = np.eye(4)
    T[:3, 3] = np.asarray(position, dtype=float)
    if quat_wxyz is not None and rotation is not None:
        raise ValueError("give either quat_wxyz or rotation, not both")
    if quat_wxyz is not None:
        T[:3, :3] = quat_to_mat(quat_wxyz)
    elif rotation is not None:
        T[:3, :3] = np.asarray(rotation, dtype=float)
    return T


def pose_position(T: np.ndarray) -> np.ndarray:
    """Translation part of a 4x4 transform."""
    return np.array(T[:3, 3], dtype=float)


def pose_rotation(T: np.ndarray) -> np.ndarray:
    """Rotation part of a 4x4 transform."""
    return np.array(T[:3, :3], dtype=float)


def pose_quat(T: np.ndarray) -> np.ndarray:
    """(w, x, y, z) quaternion of a 4x4 transform's rotation."""
    return mat_to_quat(T[:3, :3])


def compose(*poses: np.ndarray) -> np.ndarray:
    """Product of transforms, left to right: ``compose(a_T_b, b_T_c) == a_T_c``."""
    out = np.eye(4)
    for T in poses:
        out = out @ T
    return out


def invert(T: np.ndarray) -> np.ndarray:
    """Inverse of a rigid transform."""
    R = T[:3, :3]
    out = np.eye(4)
    out[:3, :3] = R.T
    out[:3, 3] = -R.T @ T[:3, 3]
    return out


def relative_rotation(R_current: ArrayLike, R_goal: ArrayLike) -> np.ndarray:
    """Rotation from current to goal, in the current frame: ``R_current^-1 R_goal``."""
    R_current = np.asarray(R_current, dtype=float)
    R_current_inv = R_current.T if R_current.ndim == 2 else np.swapaxes(R_current, -1, -2)
    return R_current_inv @ np.asarray(R_goal, dtype=float)


def quat_angle(q_wxyz: ArrayLike) -> np.ndarray | float:
    """Rotation angle of a (w, x, y, z) quaternion, ``2 acos(|w|)`` in [0, pi]; q and -q agree."""
    q = quat_normalize(q_wxyz)
    return _angle_of_cos_half(q[..., 0])


def quat_angle_between(q_a: ArrayLike, q_b: ArrayLike) -> np.ndarray | float:
    """Angle (rad, in [0, pi]) of the rotation between two (w, x, y, z) orientations.

    ``2 acos(|<q_a, q_b>|)``: the :func:`quat_angle` of ``q_a^-1 q_b``, so sign-invariant in each.
    """
    a, b = quat_normalize(q_a), quat_normalize(q_b)
    return _angle_of_cos_half(np.sum(a * b, axis=-1))


def _angle_of_cos_half(c: np.ndarray) -> np.ndarray | float:
    """``2 acos(|c|)`` with ``|c|`` clipped to [0, 1]: the angle whose half-angle cosine is ``c`` (sign-free)."""
    if isinstance(c, float) or (isinstance(c, np.ndarray) and c.ndim == 0):
        # one value: min/max clip as np.clip does (NaN kept), the same np.arccos
        return 2.0 * np.arccos(min(max(abs(float(c)), 0.0), 1.0))
    return 2.0 * np.arccos(np.clip(np.abs(c), 0.0, 1.0))


def rotation_angle(R: ArrayLike) -> np.ndarray | float:
    """Rotation angle of a rotation matrix, in [0, pi]."""
    return quat_angle(mat_to_quat(R))


def angle_between(R_a: ArrayLike, R_b: ArrayLike) -> np.ndarray | float:
    """Angle of the rotation taking orientation ``R_a`` to ``R_b`` (radians, in [0, pi])."""
    return rotation_angle(relative_rotation(R_a, R_b))


def axis_angle(R: ArrayLike) -> np.ndarray:
    """Axis-angle (rotation vector, angle in [0, pi] times unit axis) of a rotation matrix."""
    R = np.asarray(R, dtype=float)
    if R.shape == (3, 3):
        q = _mat_to_quat_single(R)
        v = q[1:]
        sin_half = math.sqrt(v.dot(v))  # np.linalg.norm(v)
        if sin_half < 1e-12:
            return np.zeros(3)
        return q[1:] * (2.0 * np.arctan2(sin_half, q[0]) / sin_half)
    return Rotation.from_matrix(R).as_rotvec()


def axis_angle_to_mat(rotvec: ArrayLike) -> np.ndarray:
    """Rotation matrix of an axis-angle vector."""
    return Rotation.from_rotvec(np.asarray(rotvec, dtype=float)).as_matrix()


def rotation_error_base(R_current: ArrayLike, R_goal: ArrayLike) -> np.ndarray:
    """Axis-angle vector, in the base frame, of the rotation ``R_goal R_current^-1``.

    Applying this rotation (about base-frame axes) to the current orientation yields the goal,
    which is the frame OSC_POSE takes its rotation deltas in.
    """
    R_current = np.asarray(R_current, dtype=float)
    R_current_inv = R_current.T if R_current.ndim == 2 else np.swapaxes(R_current, -1, -2)
    return axis_angle(np.asarray(R_goal, dtype=float) @ R_current_inv)


def rot6d(R: ArrayLike) -> np.ndarray:
    """Continuous 6-D representation: the first two columns of R, concatenated (Zhou et al. 2019)."""
    R = np.asarray(R, dtype=float)
    return np.concatenate([R[..., :, 0], R[..., :, 1]], axis=-1)


def rot6d_to_mat(v: ArrayLike) -> np.ndarray:
    """Rotation matrix from a 6-D representation (Gram-Schmidt on the two columns)."""
    v = np.asarray(v, dtype=float)
    a, b = v[..., :3], v[..., 3:6]
    x = a / np.linalg.norm(a, axis=-1, keepdims=True)
    b = b - np.sum(x * b, axis=-1, keepdims=True) * x
    y = b / np.linalg.norm(b, axis=-1, keepdims=True)
    z = np.cross(x, y)
    return np.stack([x, y, z], axis=-1)


def look_at(eye: ArrayLike, target: ArrayLike, up: ArrayLike = (0.0, 0.0, 1.0)) -> np.ndarray:
    """The 4x4 pose at ``eye`` whose +z points at ``target`` (a viewpoint: the end-effector site's
    approach axis), its x perpendicular to ``up`` and to z (``x = z x up``, normalised: "right" when
    looking along z with ``up`` up) and ``y = z x x`` ("down"). All three points in one frame (a
    template object's, for a waypoint's ``origin``: ``frame_T_waypoint``). ValueError when ``eye`` is
    ``target`` or the viewing direction is parallel to ``up``."""
    eye = np.asarray(eye, dtype=float)
    forward = np.asarray(target, dtype=float) - eye
    distance = np.linalg.norm(forward)
    if not distance > 1e-12:
        raise ValueError("look_at: eye and target are the same point")
    z = forward / distance
    x = np.cross(z, np.asarray(up, dtype=float))
    norm = np.linalg.norm(x)
    if not norm > 1e-9:
        raise ValueError(f"look_at: the viewing direction {np.round(z, 6).tolist()} is parallel to up; give "
                         "another up")
    x = x / norm
    return make_pose(eye, rotation=np.stack([x, np.cross(z, x), z], axis=-1))
