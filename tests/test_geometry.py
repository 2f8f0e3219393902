"""Tests for at_suite.geometry (quaternions are (w, x, y, z))."""

from __future__ import annotations

import math

import numpy as np
import pytest

from at_suite import geometry as g

C45 = math.cos(math.pi / 4)
S45 = math.sin(math.pi / 4)
RZ90 = np.array([[0.0, -1.0, 0.0],
                 [1.0, 0.0, 0.0],
                 [0.0, 0.0, 1.0]])


def rx(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]], dtype=float)


def ry(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]], dtype=float)


def rz(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]], dtype=float)


def random_quats(rng, n):
    q = rng.normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def random_rotations(rng, n):
    return [g.quat_to_mat(q) for q in random_quats(rng, n)]


def random_pose(rng):
    return g.make_pose(rng.uniform(-2, 2, size=3), quat_wxyz=random_quats(rng, 1)[0])


def assert_same_quat(q1, q2, atol=1e-9):
    """Equal up to sign (q and -q are the same rotation)."""
    q1, q2 = np.asarray(q1), np.asarray(q2)
    assert np.allclose(q1, q2, atol=atol) or np.allclose(q1, -q2, atol=atol), (q1, q2)


# --------------------------------------------------------------------------- conventions
class TestConventions:
    def test_xyzw_to_wxyz_exact_permutation(self):
        np.testing.assert_array_equal(g.xyzw_to_wxyz([1.0, 2.0, 3.0, 4.0]), [4.0, 1.0, 2.0, 3.0])

    def test_wxyz_to_xyzw_exact_permutation(self):
        np.testing.assert_array_equal(g.wxyz_to_xyzw([1.0, 2.0, 3.0, 4.0]), [2.0, 3.0, 4.0, 1.0])

    def test_round_trips_and_batch(self):
        rng = np.random.default_rng(0)
        q = rng.normal(size=(7, 4))
        np.testing.assert_array_equal(g.xyzw_to_wxyz(g.wxyz_to_xyzw(q)), q)
        np.testing.assert_array_equal(g.wxyz_to_xyzw(g.xyzw_to_wxyz(q)), q)
        out = g.xyzw_to_wxyz(q)
        assert out.shape == (7, 4)
        np.testing.assert_array_equal(out[:, 0], q[:, 3])
        np.testing.assert_array_equal(out[:, 1:], q[:, :3])

    def test_conversion_does_not_mutate_input(self):
        q = np.array([1.0, 2.0, 3.0, 4.0])
        g.xyzw_to_wxyz(q)
        g.wxyz_to_xyzw(q)
        np.testing.assert_array_equal(q, [1.0, 2.0, 3.0, 4.0])

    def test_quat_normalize_unit_norm(self):
        q = g.quat_normalize([2.0, 0.0, 0.0, 0.0])
        np.testing.assert_allclose(q, [1.0, 0.0, 0.0, 0.0])
        rng = np.random.default_rng(1)
        qs = g.quat_normalize(rng.normal(size=(5, 4)) * 3.0)
        np.testing.assert_allclose(np.linalg.norm(qs, axis=-1), 1.0)


# --------------------------------------------------------------------------- hand-computed
class TestHandComputed:
    def test_quat_to_mat_90_about_z(self):
        np.testing.assert_allclose(g.quat_to_mat([C45, 0.0, 0.0, S45]), RZ90, atol=1e-12)

    def test_quat_to_mat_identity(self):
        np.testing.assert_allclose(g.quat_to_mat([1.0, 0.0, 0.0, 0.0]), np.eye(3), atol=1e-12)

    def test_quat_to_mat_normalises_input(self):
        np.testing.assert_allclose(g.quat_to_mat([3 * C45, 0.0, 0.0, 3 * S45]), RZ90, atol=1e-12)

    def test_quat_to_mat_sign_invariant(self):
        np.testing.assert_allclose(g.quat_to_mat([-C45, 0.0, 0.0, -S45]), RZ90, atol=1e-12)

    def test_quat_to_mat_180_about_x(self):
        np.testing.assert_allclose(g.quat_to_mat([0.0, 1.0, 0.0, 0.0]), np.diag([1.0, -1.0, -1.0]),
                                   atol=1e-12)

    def test_mat_to_quat_90_about_z(self):
        np.testing.assert_allclose(g.mat_to_quat(RZ90), [C45, 0.0, 0.0, S45], atol=1e-12)

    def test_rpy_to_quat_yaw_90(self):
        np.testing.assert_allclose(g.rpy_to_quat([0.0, 0.0, math.pi / 2]), [C45, 0.0, 0.0, S45],
                                   atol=1e-12)

    def test_rpy_to_quat_roll_and_pitch_90(self):
        np.testing.assert_allclose(g.rpy_to_quat([math.pi / 2, 0.0, 0.0]), [C45, S45, 0.0, 0.0],
                                   atol=1e-12)
        np.testing.assert_allclose(g.rpy_to_quat([0.0, math.pi / 2, 0.0]), [C45, 0.0, S45, 0.0],
                                   atol=1e-12)

    def test_rpy_is_fixed_axis_rz_ry_rx(self):
        roll, pitch, yaw = 0.3, -0.7, 1.9
        expected = rz(yaw) @ ry(pitch) @ rx(roll)
        np.testing.assert_allclose(g.quat_to_mat(g.rpy_to_quat([roll, pitch, yaw])), expected, atol=1e-12)
        # and not the intrinsic/reversed order
        assert not np.allclose(g.quat_to_mat(g.rpy_to_quat([roll, pitch, yaw])), rx(roll) @ ry(pitch) @ rz(yaw))

    def test_quat_to_rpy_known(self):
        np.testing.assert_allclose(g.quat_to_rpy([C45, 0.0, 0.0, S45]), [0.0, 0.0, math.pi / 2], atol=1e-12)

    def test_rotate_point(self):
        T = g.make_pose([1.0, 2.0, 3.0], quat_wxyz=[C45, 0.0, 0.0, S45])
        p = np.array([1.0, 0.0, 0.0, 1.0])
        np.testing.assert_allclose(T @ p, [1.0, 3.0, 3.0, 1.0], atol=1e-12)
        p2 = np.array([0.0, 1.0, 5.0, 1.0])
        np.testing.assert_allclose(T @ p2, [0.0, 2.0, 8.0, 1.0], atol=1e-12)

    def test_make_pose_parts(self):
        T = g.make_pose([1.0, 2.0, 3.0], quat_wxyz=[C45, 0.0, 0.0, S45])
        assert T.shape == (4, 4)
        np.testing.assert_allclose(T[3], [0.0, 0.0, 0.0, 1.0])
        np.testing.assert_allclose(g.pose_position(T), [1.0, 2.0, 3.0])
        np.testing.assert_allclose(g.pose_rotation(T), RZ90, atol=1e-12)
        np.testing.assert_allclose(g.pose_quat(T), [C45, 0.0, 0.0, S45], atol=1e-12)

    def test_make_pose_default_and_rotation_arg(self):
        np.testing.assert_array_equal(g.make_pose(), np.eye(4))
        T = g.make_pose([0.5, 0.0, 0.0], rotation=RZ90)
        np.testing.assert_allclose(T[:3, :3], RZ90)
        np.testing.assert_allclose(T[:3, 3], [0.5, 0.0, 0.0])

    def test_make_pose_rejects_both(self):
        with pytest.raises(ValueError):
            g.make_pose([0, 0, 0], quat_wxyz=[1, 0, 0, 0], rotation=np.eye(3))

    def test_pose_accessors_return_copies(self):
        T = g.make_pose([1.0, 2.0, 3.0])
        p = g.pose_position(T)
        p[0] = 99.0
        R = g.pose_rotation(T)
        R[0, 0] = 99.0
        assert T[0, 3] == 1.0 and T[0, 0] == 1.0

    def test_compose_known(self):
        a_T_b = g.make_pose([1.0, 0.0, 0.0], quat_wxyz=[C45, 0.0, 0.0, S45])
        b_T_c = g.make_pose([1.0, 0.0, 0.0])
        a_T_c = g.compose(a_T_b, b_T_c)
        # c's origin is 1 m along b's x, which is a's y; plus b's offset of 1 m along a's x.
        np.testing.assert_allclose(g.pose_position(a_T_c), [1.0, 1.0, 0.0], atol=1e-12)
        np.testing.assert_allclose(g.pose_rotation(a_T_c), RZ90, atol=1e-12)
        # order matters
        np.testing.assert_allclose(g.pose_position(g.compose(b_T_c, a_T_b)), [2.0, 0.0, 0.0], atol=1e-12)

    def test_compose_empty_and_single(self):
        np.testing.assert_array_equal(g.compose(), np.eye(4))
        T = g.make_pose([1.0, 2.0, 3.0], quat_wxyz=[C45, 0.0, 0.0, S45])
        np.testing.assert_allclose(g.compose(T), T)

    def test_compose_three(self):
        T = g.make_pose([0.0, 0.0, 0.0], quat_wxyz=[C45, 0.0, 0.0, S45])
        # four 90 degree turns about z is identity
        np.testing.assert_allclose(g.compose(T, T, T, T), np.eye(4), atol=1e-12)
        np.testing.assert_allclose(g.pose_rotation(g.compose(T, T)), np.diag([-1.0, -1.0, 1.0]), atol=1e-12)

    def test_invert_known(self):
        T = g.make_pose([1.0, 2.0, 3.0], quat_wxyz=[C45, 0.0, 0.0, S45])
        Ti = g.invert(T)
        np.testing.assert_allclose(g.pose_rotation(Ti), RZ90.T, atol=1e-12)
        # -R^T t = -[[0,1,0],[-1,0,0],[0,0,1]] [1,2,3] = -[2,-1,3]
        np.testing.assert_allclose(g.pose_position(Ti), [-2.0, 1.0, -3.0], atol=1e-12)
        np.testing.assert_allclose(Ti[3], [0.0, 0.0, 0.0, 1.0])

    def test_invert_does_not_mutate(self):
        T = g.make_pose([1.0, 2.0, 3.0], quat_wxyz=[C45, 0.0, 0.0, S45])
        T0 = T.copy()
        g.invert(T)
        np.testing.assert_array_equal(T, T0)


# --------------------------------------------------------------------------- angles
class TestAngles:
    def test_mat_to_quat_w_nonnegative(self):
        rng = np.random.default_rng(2)
        for R in random_rotations(rng, 200):
            q = g.mat_to_quat(R)
            assert q[0] >= 0.0
            np.testing.assert_allclose(np.linalg.norm(q), 1.0)

    def test_mat_to_quat_w_nonnegative_batch(self):
        rng = np.random.default_rng(3)
        Rs = np.stack(random_rotations(rng, 50))
        qs = g.mat_to_quat(Rs)
        assert qs.shape == (50, 4)
        assert np.all(qs[:, 0] >= 0.0)

    def test_mat_to_quat_from_negative_w_quat(self):
        q = np.array([-0.5, 0.5, 0.5, 0.5])  # w < 0
        out = g.mat_to_quat(g.quat_to_mat(q))
        np.testing.assert_allclose(out, -q, atol=1e-12)

    def test_rpy_to_quat_w_nonnegative(self):
        rng = np.random.default_rng(4)
        for rpy in rng.uniform(-math.pi, math.pi, size=(200, 3)):
            assert g.rpy_to_quat(rpy)[0] >= 0.0

    def test_quat_angle_sign_invariant(self):
        rng = np.random.default_rng(5)
        for q in random_quats(rng, 100):
            assert g.quat_angle(q) == pytest.approx(g.quat_angle(-q), abs=1e-12)

    def test_quat_angle_known(self):
        assert g.quat_angle([1.0, 0.0, 0.0, 0.0]) == pytest.approx(0.0, abs=1e-12)
        assert g.quat_angle([C45, 0.0, 0.0, S45]) == pytest.approx(math.pi / 2)
        assert g.quat_angle([0.0, 1.0, 0.0, 0.0]) == pytest.approx(math.pi)
        # 120 degrees about (1,1,1)/sqrt(3): q = (cos 60, sin 60 * axis) = (0.5, 0.5, 0.5, 0.5)
        q = np.array([0.5, 0.5, 0.5, 0.5])
        assert g.quat_angle(q) == pytest.approx(2 * math.pi / 3)
        assert g.quat_angle(q) == pytest.approx(2 * math.acos(0.5))
        assert g.quat_angle(-q) == pytest.approx(2 * math.pi / 3)

    def test_quat_angle_in_zero_pi(self):
        # 270 degrees about z has w = cos(135) < 0; its angle is 90 degrees the other way round
        a = 3 * math.pi / 2
        q = [math.cos(a / 2), 0.0, 0.0, math.sin(a / 2)]
        assert g.quat_angle(q) == pytest.approx(math.pi / 2)

    def test_quat_angle_unnormalised_and_batch(self):
        assert g.quat_angle([2 * C45, 0.0, 0.0, 2 * S45]) == pytest.approx(math.pi / 2)
        out = g.quat_angle(np.array([[1.0, 0, 0, 0], [0.5, 0.5, 0.5, 0.5], [-0.5, 0.5, 0.5, 0.5]]))
        np.testing.assert_allclose(out, [0.0, 2 * math.pi / 3, 2 * math.pi / 3], atol=1e-12)

    def test_quat_angle_between(self):
        def quat_z(a):
            return np.array([math.cos(a / 2), 0.0, 0.0, math.sin(a / 2)])

        identity = np.array([1.0, 0.0, 0.0, 0.0])
        assert g.quat_angle_between(identity, identity) == pytest.approx(0.0, abs=1e-7)
        assert g.quat_angle_between(quat_z(0.3), quat_z(-0.4)) == pytest.approx(0.7)
        assert g.quat_angle_between(quat_z(0.3), -quat_z(-0.4)) == pytest.approx(0.7)
        q = np.array([0.5, 0.5, 0.5, 0.5])  # 120 degrees about (1,1,1)
        assert g.quat_angle_between(identity, q) == pytest.approx(2 * math.pi / 3)
        assert isinstance(g.quat_angle_between(identity, q), float)

    def test_quat_angle_between_is_the_angle_of_the_relative_rotation(self):
        rng = np.random.default_rng(11)
        qa, qb = random_quats(rng, 50), random_quats(rng, 50)
        for a, b in zip(qa, qb):
            rel = g.angle_between(g.quat_to_mat(a), g.quat_to_mat(b))
            assert g.quat_angle_between(a, b) == pytest.approx(rel, abs=1e-6)
        np.testing.assert_allclose(g.quat_angle_between(qa, qb),
                                   [g.quat_angle_between(a, b) for a, b in zip(qa, qb)], atol=1e-12)

    def test_rotation_angle(self):
        assert g.rotation_angle(np.eye(3)) == pytest.approx(0.0, abs=1e-7)
        assert g.rotation_angle(RZ90) == pytest.approx(math.pi / 2)
        assert g.rotation_angle(rx(2.5)) == pytest.approx(2.5)
        assert g.rotation_angle(rx(-2.5)) == pytest.approx(2.5)

    def test_relative_rotation_known(self):
        R_a = rz(0.3)
        R_b = rz(1.0)
        np.testing.assert_allclose(g.relative_rotation(R_a, R_b), rz(0.7), atol=1e-12)

    def test_relative_rotation_is_Ra_T_Rb(self):
        rng = np.random.default_rng(6)
        Rs = random_rotations(rng, 40)
        for R_a, R_b in zip(Rs[::2], Rs[1::2]):
            rel = g.relative_rotation(R_a, R_b)
            np.testing.assert_allclose(rel, R_a.T @ R_b, atol=1e-12)
            np.testing.assert_allclose(R_a @ rel, R_b, atol=1e-12)
            # not the other order (R_b R_a^T) in general
            assert not np.allclose(rel, R_b @ R_a.T, atol=1e-6)

    def test_relative_rotation_batched(self):
        rng = np.random.default_rng(7)
        A = np.stack(random_rotations(rng, 5))
        B = np.stack(random_rotations(rng, 5))
        rel = g.relative_rotation(A, B)
        for i in range(5):
            np.testing.assert_allclose(rel[i], A[i].T @ B[i], atol=1e-12)

    def test_angle_between(self):
        assert g.angle_between(rz(0.2), rz(1.4)) == pytest.approx(1.2)
        assert g.angle_between(rz(1.4), rz(0.2)) == pytest.approx(1.2)
        assert g.angle_between(rx(0.5), rx(0.5)) == pytest.approx(0.0, abs=1e-7)
        rng = np.random.default_rng(8)
        Rs = random_rotations(rng, 20)
        for R_a, R_b in zip(Rs[::2], Rs[1::2]):
            ang = g.angle_between(R_a, R_b)
            assert 0.0 <= ang <= math.pi + 1e-12
            # same as the norm of the relative axis-angle
            assert ang == pytest.approx(np.linalg.norm(g.axis_angle(R_a.T @ R_b)), abs=1e-7)
            assert ang == pytest.approx(g.angle_between(R_b, R_a), abs=1e-9)


# --------------------------------------------------------------------------- axis-angle
class TestAxisAngle:
    def test_axis_angle_known(self):
        np.testing.assert_allclose(g.axis_angle(RZ90), [0.0, 0.0, math.pi / 2], atol=1e-12)
        np.testing.assert_allclose(g.axis_angle(np.eye(3)), [0.0, 0.0, 0.0], atol=1e-12)
        np.testing.assert_allclose(g.axis_angle(rx(-0.4)), [-0.4, 0.0, 0.0], atol=1e-12)

    def test_axis_angle_to_mat_known(self):
        np.testing.assert_allclose(g.axis_angle_to_mat([0.0, 0.0, math.pi / 2]), RZ90, atol=1e-12)
        np.testing.assert_allclose(g.axis_angle_to_mat([0.0, 0.7, 0.0]), ry(0.7), atol=1e-12)

    def test_axis_angle_norm_at_most_pi(self):
        rng = np.random.default_rng(9)
        for R in random_rotations(rng, 100):
            assert np.linalg.norm(g.axis_angle(R)) <= math.pi + 1e-9

    def test_rotation_error_base_applies_to_goal(self):
        rng = np.random.default_rng(10)
        Rs = random_rotations(rng, 60)
        for R_cur, R_goal in zip(Rs[::2], Rs[1::2]):
            err = g.rotation_error_base(R_cur, R_goal)
            assert err.shape == (3,)
            np.testing.assert_allclose(g.axis_angle_to_mat(err) @ R_cur, R_goal, atol=1e-9)

    def test_rotation_error_base_is_base_frame(self):
        # current yaw 90, goal = 0.5 rad about *base* x applied on top of current
        R_cur = RZ90
        R_goal = rx(0.5) @ R_cur
        np.testing.assert_allclose(g.rotation_error_base(R_cur, R_goal), [0.5, 0.0, 0.0], atol=1e-12)
        # the same goal in the end-effector frame would be about -y (rz90^T x = -y); base frame is not that
        rel_ee = g.axis_angle(g.relative_rotation(R_cur, R_goal))
        np.testing.assert_allclose(rel_ee, [0.0, -0.5, 0.0], atol=1e-12)

    def test_rotation_error_base_zero(self):
        R = rx(0.3) @ ry(-1.1)
        np.testing.assert_allclose(g.rotation_error_base(R, R), [0.0, 0.0, 0.0], atol=1e-12)

    def test_rotation_error_base_magnitude_matches_angle_between(self):
        rng = np.random.default_rng(11)
        Rs = random_rotations(rng, 20)
        for R_cur, R_goal in zip(Rs[::2], Rs[1::2]):
            assert np.linalg.norm(g.rotation_error_base(R_cur, R_goal)) == pytest.approx(
                g.angle_between(R_cur, R_goal), abs=1e-7)


# --------------------------------------------------------------------------- rot6d
class TestRot6d:
    def test_rot6d_first_two_columns(self):
        R = rz(0.4) @ rx(1.2)
        v = g.rot6d(R)
        assert v.shape == (6,)
        np.testing.assert_allclose(v[:3], R[:, 0])
        np.testing.assert_allclose(v[3:], R[:, 1])

    def test_rot6d_known(self):
        np.testing.assert_allclose(g.rot6d(RZ90), [0.0, 1.0, 0.0, -1.0, 0.0, 0.0])
        np.testing.assert_allclose(g.rot6d(np.eye(3)), [1.0, 0.0, 0.0, 0.0, 1.0, 0.0])

    def test_rot6d_round_trip(self):
        rng = np.random.default_rng(12)
        for R in random_rotations(rng, 100):
            np.testing.assert_allclose(g.rot6d_to_mat(g.rot6d(R)), R, atol=1e-10)

    def test_rot6d_batch(self):
        rng = np.random.default_rng(13)
        Rs = np.stack(random_rotations(rng, 8))
        v = g.rot6d(Rs)
        assert v.shape == (8, 6)
        back = g.rot6d_to_mat(v)
        assert back.shape == (8, 3, 3)
        np.testing.assert_allclose(back, Rs, atol=1e-10)

    def test_rot6d_to_mat_gram_schmidt(self):
        # scaled, non-orthogonal columns still give a proper rotation whose first column is a/|a|
        v = np.array([2.0, 0.0, 0.0, 1.0, 3.0, 0.0])
        R = g.rot6d_to_mat(v)
        np.testing.assert_allclose(R, np.eye(3), atol=1e-12)
        rng = np.random.default_rng(14)
        for v in rng.normal(size=(50, 6)):
            R = g.rot6d_to_mat(v)
            np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-10)
            assert np.linalg.det(R) == pytest.approx(1.0)
            np.testing.assert_allclose(R[:, 0], v[:3] / np.linalg.norm(v[:3]), atol=1e-12)


# --------------------------------------------------------------------------- random round trips
class TestRoundTrips:
    def test_compose_invert(self):
        rng = np.random.default_rng(20)
        for _ in range(50):
            T = random_pose(rng)
            np.testing.assert_allclose(g.compose(T, g.invert(T)), np.eye(4), atol=1e-10)
            np.testing.assert_allclose(g.compose(g.invert(T), T), np.eye(4), atol=1e-10)
            np.testing.assert_allclose(g.invert(T), np.linalg.inv(T), atol=1e-10)
            np.testing.assert_allclose(g.invert(g.invert(T)), T, atol=1e-10)

    def test_invert_of_compose(self):
        rng = np.random.default_rng(21)
        for _ in range(30):
            A, B = random_pose(rng), random_pose(rng)
            np.testing.assert_allclose(g.invert(g.compose(A, B)), g.compose(g.invert(B), g.invert(A)),
                                       atol=1e-10)
            np.testing.assert_allclose(g.compose(A, B), A @ B, atol=1e-12)

    def test_quat_mat_round_trip(self):
        rng = np.random.default_rng(22)
        for q in random_quats(rng, 200):
            R = g.quat_to_mat(q)
            np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-10)
            assert np.linalg.det(R) == pytest.approx(1.0)
            q2 = g.mat_to_quat(R)
            assert_same_quat(q2, q)
            np.testing.assert_allclose(q2, q if q[0] >= 0 else -q, atol=1e-9)
        for R in random_rotations(rng, 100):
            np.testing.assert_allclose(g.quat_to_mat(g.mat_to_quat(R)), R, atol=1e-10)

    def test_quat_mat_batch(self):
        rng = np.random.default_rng(23)
        qs = random_quats(rng, 10)
        Rs = g.quat_to_mat(qs)
        assert Rs.shape == (10, 3, 3)
        for q, R in zip(qs, Rs):
            np.testing.assert_allclose(R, g.quat_to_mat(q), atol=1e-12)

    def test_rpy_quat_round_trip(self):
        rng = np.random.default_rng(24)
        # keep pitch away from +-pi/2 (gimbal lock) so rpy is unique
        rpys = np.column_stack([rng.uniform(-math.pi + 1e-3, math.pi - 1e-3, 200),
                                rng.uniform(-1.5, 1.5, 200),
                                rng.uniform(-math.pi + 1e-3, math.pi - 1e-3, 200)])
        for rpy in rpys:
            q = g.rpy_to_quat(rpy)
            np.testing.assert_allclose(g.quat_to_rpy(q), rpy, atol=1e-9)
            np.testing.assert_allclose(g.quat_to_mat(q), rz(rpy[2]) @ ry(rpy[1]) @ rx(rpy[0]), atol=1e-10)
        for q in random_quats(rng, 100):
            assert_same_quat(g.rpy_to_quat(g.quat_to_rpy(q)), q)

    def test_axis_angle_round_trip(self):
        rng = np.random.default_rng(25)
        for R in random_rotations(rng, 100):
            np.testing.assert_allclose(g.axis_angle_to_mat(g.axis_angle(R)), R, atol=1e-10)
        for _ in range(100):
            axis = rng.normal(size=3)
            axis /= np.linalg.norm(axis)
            angle = rng.uniform(0.0, math.pi - 1e-3)
            rv = axis * angle
            np.testing.assert_allclose(g.axis_angle(g.axis_angle_to_mat(rv)), rv, atol=1e-9)
            assert g.rotation_angle(g.axis_angle_to_mat(rv)) == pytest.approx(angle, abs=1e-7)

    def test_quat_angle_matches_axis_angle_norm(self):
        rng = np.random.default_rng(26)
        for q in random_quats(rng, 100):
            assert g.quat_angle(q) == pytest.approx(np.linalg.norm(g.axis_angle(g.quat_to_mat(q))), abs=1e-7)


def test_single_matrix_fast_paths_agree_with_scipy_including_half_turns():
    from scipy.spatial.transform import Rotation

    mats = list(Rotation.random(500, random_state=3).as_matrix())
    mats += [np.diag([1.0, -1.0, -1.0]), np.diag([-1.0, 1.0, -1.0]), np.diag([-1.0, -1.0, 1.0]), np.eye(3),
             g.axis_angle_to_mat([np.pi - 1e-9, 0.0, 0.0]), g.axis_angle_to_mat([0.0, 1e-13, 0.0])]
    for R in mats:
        q = g.mat_to_quat(R)
        assert q[0] >= 0 and np.isclose(np.linalg.norm(q), 1.0)
        np.testing.assert_allclose(g.quat_to_mat(q), R, atol=1e-9)
        np.testing.assert_allclose(g.axis_angle_to_mat(g.axis_angle(R)), R, atol=1e-8)
    batch = np.stack(mats[:10])
    np.testing.assert_allclose(g.mat_to_quat(batch), np.stack([g.mat_to_quat(R) for R in mats[:10]]), atol=1e-12)


def test_look_at_points_z_at_the_target_with_x_level():
    eye, target = np.array([-0.3, 0.1, 0.4]), np.array([0.0, 0.0, 0.125])
    T = g.look_at(eye, target)
    R = T[:3, :3]
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0)
    np.testing.assert_allclose(T[:3, 3], eye)
    np.testing.assert_allclose(R[:, 2], (target - eye) / np.linalg.norm(target - eye), atol=1e-12)
    assert R[2, 0] == pytest.approx(0.0, abs=1e-12), "x is level (perpendicular to up)"
    assert R[2, 1] < 0, "y points down when looking from above"
    # looking along +x with z up: x is "right" (-y), y is "down" (-z)
    np.testing.assert_allclose(g.look_at([0, 0, 0], [1, 0, 0])[:3, :3], [[0, 0, 1], [-1, 0, 0], [0, -1, 0]],
                               atol=1e-12)
    # another up: straight down at the target, x along -y
    down = g.look_at([0, 0, 1], [0, 0, 0], up=[1, 0, 0])[:3, :3]
    np.testing.assert_allclose(down[:, 2], [0, 0, -1], atol=1e-12)


@pytest.mark.parametrize("eye, target, up, message", [
    ([0, 0, 0], [0, 0, 0], (0, 0, 1), "eye and target are the same point"),
    ([0, 0, 1], [0, 0, 0], (0, 0, 1), "parallel to up"),
])
def test_look_at_refuses_a_degenerate_view(eye, target, up, message):
    with pytest.raises(ValueError, match=message):
        g.look_at(eye, target, up=up)
