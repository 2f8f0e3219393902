"""The compiled one-state pose errors give at_suite.geometry's values, bit for bit."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from at_suite import geometry as geo
from at_suite.envs.manipulation.pose_kernel import finish_angle, finish_rotation_error, pose_errors


def _reference(base_T_world, site_pos, site_mat, goal_pos, goal_rot):
    """What the env computed with numpy: eef_pose (to_base), waypoint_errors' position and orientation
    errors, and the observation's rotation error."""
    R, p = base_T_world[:3, :3], base_T_world[:3, 3]
    pos, rot = R @ site_pos + p, R @ site_mat
    return (pos, rot, geo.norm(goal_pos - pos), float(geo.angle_between(rot, goal_rot)),
            geo.rotation_error_base(rot, goal_rot))


def test_pose_errors_equal_the_numpy_expressions():
    rng = np.random.default_rng(0)
    n = 4000
    rots = Rotation.random(n, random_state=1).as_matrix()
    goals = Rotation.random(n, random_state=2).as_matrix()
    for i in range(n):
        base_T_world = geo.make_pose(rng.normal(size=3), rotation=Rotation.random(random_state=i).as_matrix())
        site_pos = rng.normal(size=3)
        site_mat = rots[i]
        if i % 4 == 0:  # goals near the current orientation (the small-angle branches), and on it
            goal = base_T_world[:3, :3] @ site_mat
            goal_rot = goal if i % 8 == 0 else Rotation.from_rotvec(1e-7 * rng.normal(size=3)).as_matrix() @ goal
        elif i % 4 == 1:  # half turns (the other branches of Shepperd's method)
            goal_rot = Rotation.from_rotvec(np.pi * np.eye(3)[i % 3]).as_matrix() @ base_T_world[:3, :3] @ site_mat
        else:
            goal_rot = goals[i]
        goal_rot = np.ascontiguousarray(goal_rot)
        goal_pos = rng.normal(size=3)
        R_bw = np.ascontiguousarray(base_T_world[:3, :3])
        pos, rot, pos_err, cos_half, q_error, sin_half = pose_errors(
            R_bw, base_T_world[:3, 3].copy(), site_pos, site_mat, goal_pos, goal_rot)
        ref_pos, ref_rot, ref_pos_err, ref_angle, ref_rot_err = _reference(base_T_world, site_pos, site_mat,
                                                                           goal_pos, goal_rot)
        np.testing.assert_array_equal(pos, ref_pos)
        np.testing.assert_array_equal(rot, ref_rot)
        assert pos_err == ref_pos_err
        assert finish_angle(cos_half) == ref_angle
        np.testing.assert_array_equal(finish_rotation_error(q_error, sin_half), ref_rot_err)
