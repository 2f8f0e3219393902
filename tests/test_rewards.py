"""Tests for at_suite.rewards."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from at_suite.errors import ConfigError
from at_suite.rewards import RewardConfig, RewardTerms, action_effort, gripper_error, tanh_reward, waypoint_reward


# --------------------------------------------------------------------------- tanh_reward
class TestTanhReward:
    @pytest.mark.parametrize("scale", [0.0, 1.0, 10.0, 75.0])
    def test_one_at_zero_error(self, scale):
        assert tanh_reward(0.0, scale) == pytest.approx(1.0, abs=0.0)

    def test_hand_computed(self):
        # 1 - tanh(10 * 0.05) = 1 - tanh(0.5)
        assert tanh_reward(0.05, 10.0) == pytest.approx(1.0 - math.tanh(0.5), rel=1e-12)
        assert tanh_reward(0.05, 10.0) == pytest.approx(0.537882842739990, rel=1e-9)
        assert tanh_reward(0.01, 75.0) == pytest.approx(1.0 - math.tanh(0.75), rel=1e-12)

    def test_strictly_decreasing(self):
        e = np.linspace(0.0, 0.5, 200)
        r = tanh_reward(e, 10.0)
        assert np.all(np.diff(r) < 0)
        assert np.all((r > 0) & (r <= 1))

    def test_larger_scale_is_stricter(self):
        assert tanh_reward(0.05, 20.0) < tanh_reward(0.05, 10.0)

    def test_success_bonus_pays_inside_the_region_only_and_vectorised_equals_scalar(self):
        c = RewardConfig(success_bonus=2.0)
        tol_p, tol_o, tol_g, tol_s = c.success_position, c.success_orientation, c.success_gripper, c.success_speed
        cases = [  # (position, gripper, orientation, speed) -> bonus paid
            ((0.0, 0.0, 0.0, 0.0), True), ((tol_p, tol_g, tol_o, 0.0), True),  # the region's edges count
            ((tol_p + 1e-9, 0.0, 0.0, 0.0), False), ((0.0, tol_g + 1e-9, 0.0, 0.0), False),
            ((0.0, 0.0, tol_o + 1e-9, 0.0), False), ((0.0, 0.0, 0.0, tol_s), False),  # speed strictly under
            ((float("nan"), 0.0, 0.0, 0.0), False)]
        for (ep, eg, th, speed), paid in cases:
            r = waypoint_reward(ep, eg, th, c, joint_speed=speed)
            assert r.success == (2.0 if paid else 0.0), (ep, eg, th, speed)
            if paid:
                assert r.total == pytest.approx(r.position + r.gripper + r.orientation + 2.0, rel=1e-12)
        arrays = [np.array([case[0][k] for case in cases]) for k in range(4)]
        v = waypoint_reward(*arrays[:3], c, joint_speed=arrays[3])
        assert v.success.tolist() == [2.0 if paid else 0.0 for _, paid in cases]
        scalar = [waypoint_reward(*case[:3], c, joint_speed=case[3]).total for case, _ in cases]
        np.testing.assert_array_equal(v.total, scalar)  # the NaN row's NaN too
        assert waypoint_reward(0.0, 0.0, 0.0, c).total == pytest.approx(c.max_reward, rel=1e-12)

    def test_success_region_is_left_out_of_to_dict_while_off(self):
        d = RewardConfig().to_dict()
        assert not any(k.startswith("success_") for k in d)
        c = RewardConfig(success_bonus=1.0, success_speed=0.2)
        assert c.to_dict()["success_speed"] == 0.2 and RewardConfig.from_dict(c.to_dict()) == c
        with pytest.raises(ConfigError, match=r"^reward\.success_position: must be >= 0"):
            RewardConfig(success_position=-0.01)

    def test_a_success_region_at_the_waypoints_tolerances_reads_region_not_the_config(self):
        c = RewardConfig(success_bonus=2.0, success_at_tolerance=True, success_position=0.001)
        region = (0.012, math.inf, 0.045)  # no orientation tolerance
        cases = [((0.012, 0.045, 3.0, 0.0), True),  # the edges count; the orientation is unchecked
                 ((0.0121, 0.0, 0.0, 0.0), False), ((0.0, 0.0451, 0.0, 0.0), False),
                 ((0.0, 0.0, 0.0, c.success_speed), False)]  # success_speed still applies
        for (ep, eg, th, speed), paid in cases:
            assert waypoint_reward(ep, eg, th, c, joint_speed=speed, region=region).success == (2.0 if paid else 0.0)
        arrays = [np.array([case[0][k] for case in cases]) for k in range(4)]
        per_row = tuple(np.full(len(cases), v) for v in region)  # arrays like the errors
        v = waypoint_reward(*arrays[:3], c, joint_speed=arrays[3], region=per_row)
        assert v.success.tolist() == [2.0 if paid else 0.0 for _, paid in cases]
        np.testing.assert_array_equal(v.total, [waypoint_reward(*case[:3], c, joint_speed=case[3], region=region).total
                                                for case, _ in cases])
        # the config's own region when the option is off, whatever region is passed
        off = RewardConfig(success_bonus=2.0)
        assert waypoint_reward(0.015, 0.0, 0.0, off, region=(0.001, 0.001, 0.001)).success == 2.0
        with pytest.raises(ConfigError, match=r"^reward\.success_at_tolerance: the success region is the waypoint's"):
            waypoint_reward(0.0, 0.0, 0.0, c)
        assert c.to_dict()["success_at_tolerance"] is True and RewardConfig.from_dict(c.to_dict()) == c
        assert "success_at_tolerance" not in off.to_dict()
        with pytest.raises(ConfigError, match=r"^reward\.success_at_tolerance: expected true or false, got 1"):
            RewardConfig(success_at_tolerance=1)

    def test_action_cost_charges_the_effort_and_vectorised_equals_scalar(self):
        assert action_effort(np.zeros(6)) == 0.0
        assert action_effort([1.0, -1.0, 0.0, 0.0, 0.0, 0.0]) == pytest.approx(2.0 / 6.0, rel=1e-15)
        assert action_effort([3.0, -2.0]) == 1.0  # clipped to the controller's range
        batch = np.array([[0.5, 0.5], [0.0, 1.0], [0.2, -0.4]])
        np.testing.assert_array_equal(action_effort(batch), [action_effort(row) for row in batch])
        c = RewardConfig(action_weight=2.0, settle_weight=1.0, success_bonus=1.0)
        free = RewardConfig(settle_weight=1.0, success_bonus=1.0)
        errors = (np.array([0.0, 0.01, 0.3]), np.array([0.0, 0.002, 0.04]), np.array([0.0, 0.05, 1.2]))
        speed, effort = np.array([0.0, 0.05, 1.0]), np.array([0.0, 0.25, 1.0])
        v = waypoint_reward(*errors, c, joint_speed=speed, effort=effort)
        np.testing.assert_array_equal(v.action, -2.0 * effort)
        np.testing.assert_allclose(v.total, waypoint_reward(*errors, free, joint_speed=speed).total - 2.0 * effort,
                                   rtol=0, atol=1e-15)
        scalar = [waypoint_reward(float(errors[0][i]), float(errors[1][i]), float(errors[2][i]), c,
                                  joint_speed=float(speed[i]), effort=float(effort[i])) for i in range(3)]
        np.testing.assert_array_equal(v.total, [t.total for t in scalar])
        np.testing.assert_array_equal(v.action, [t.action for t in scalar])
        assert waypoint_reward(0.0, 0.0, 0.0, c, effort=0.0).total == pytest.approx(c.max_reward, rel=1e-12)
        assert waypoint_reward(0.0, 0.0, 0.0, free, effort=1.0).total == waypoint_reward(0.0, 0.0, 0.0, free).total

    def test_action_cost_is_left_out_of_to_dict_while_off(self):
        assert "action_weight" not in RewardConfig().to_dict()
        c = RewardConfig(action_weight=0.5)
        assert c.to_dict()["action_weight"] == 0.5 and RewardConfig.from_dict(c.to_dict()) == c
        with pytest.raises(ConfigError, match=r"^reward\.action_weight: must be >= 0"):
            RewardConfig(action_weight=-1.0)

    def test_vectorised(self):
        e = np.array([[0.0, 0.1], [0.2, 0.3]])
        r = tanh_reward(e, 5.0)
        assert isinstance(r, np.ndarray) and r.shape == (2, 2)
        np.testing.assert_allclose(r, 1.0 - np.tanh(5.0 * e), rtol=1e-12)
        np.testing.assert_allclose(tanh_reward([0.0, 0.1], 5.0), [1.0, 1.0 - math.tanh(0.5)])

    def test_tends_to_zero(self):
        assert tanh_reward(100.0, 10.0) == pytest.approx(0.0, abs=1e-12)


# --------------------------------------------------------------------------- gripper_error
class TestGripperError:
    def test_panda_open_matches_goal(self):
        assert gripper_error(np.array([0.04, -0.04]), 0.08) == pytest.approx(0.0, abs=1e-15)

    def test_panda_closed(self):
        assert gripper_error(np.array([0.0, 0.0]), 0.0) == pytest.approx(0.0, abs=1e-15)
        # fully open vs a closed goal: each finger 0.04 off
        assert gripper_error(np.array([0.04, -0.04]), 0.0) == pytest.approx(0.08)

    def test_half_open(self):
        # opening 0.04 vs goal 0.08: each finger 0.02 short
        assert gripper_error(np.array([0.02, -0.02]), 0.08) == pytest.approx(0.04)

    def test_moving_one_finger_changes_error(self):
        base = gripper_error(np.array([0.04, -0.04]), 0.08)
        left = gripper_error(np.array([0.03, -0.04]), 0.08)
        right = gripper_error(np.array([0.04, -0.03]), 0.08)
        assert left == pytest.approx(0.01)
        assert right == pytest.approx(0.01)
        assert left > base and right > base

    def test_uses_both_fingers_not_just_one(self):
        # left finger at the goal, right finger closed: a one-finger error would be 0
        assert gripper_error(np.array([0.04, 0.0]), 0.08) == pytest.approx(0.04)
        assert gripper_error(np.array([0.0, -0.04]), 0.08) == pytest.approx(0.04)

    def test_vectorised(self):
        q = np.array([[0.04, -0.04], [0.02, -0.02], [0.0, 0.0]])
        out = gripper_error(q, 0.08)
        assert out.shape == (3,)
        np.testing.assert_allclose(out, [0.0, 0.04, 0.08], atol=1e-15)
        out = gripper_error(q, np.array([0.08, 0.04, 0.0]))
        np.testing.assert_allclose(out, [0.0, 0.0, 0.0], atol=1e-15)

    def test_nonnegative(self):
        rng = np.random.default_rng(0)
        q = rng.uniform(-0.05, 0.05, size=(100, 2))
        goal = rng.uniform(0.0, 0.08, size=100)
        assert np.all(gripper_error(q, goal) >= 0)


# --------------------------------------------------------------------------- RewardConfig
class TestRewardConfig:
    def test_defaults(self):
        c = RewardConfig()
        assert (c.position_scale, c.position_weight) == (10.0, 1.0)
        assert (c.gripper_scale, c.gripper_weight) == (75.0, 0.25)
        assert (c.orientation_scale, c.orientation_weight) == (5.0, 0.5)

    def test_frozen(self):
        with pytest.raises(dataclasses.FrozenInstanceError):
            RewardConfig().position_scale = 3.0  # type: ignore[misc]

    def test_max_reward(self):
        assert RewardConfig().max_reward == pytest.approx(1.75)
        assert RewardConfig.paper_eq10().max_reward == pytest.approx(1.0)
        assert RewardConfig.paper_eq11().max_reward == pytest.approx(1.25)
        assert RewardConfig(position_weight=2.0, gripper_weight=0.0, orientation_weight=0.0).max_reward == 2.0

    def test_max_reward_equals_zero_error_total(self):
        for c in (RewardConfig(), RewardConfig.paper_eq10(), RewardConfig.paper_eq11(),
                  RewardConfig(position_weight=0.3, gripper_weight=0.7, orientation_weight=1.1)):
            assert waypoint_reward(0.0, 0.0, 0.0, c).total == pytest.approx(c.max_reward)

    def test_from_dict(self):
        c = RewardConfig.from_dict({"position_scale": 20.0, "orientation_weight": 0.0})
        assert c.position_scale == 20.0 and c.orientation_weight == 0.0
        assert c.gripper_scale == 75.0  # untouched default

    def test_from_dict_empty_and_none(self):
        assert RewardConfig.from_dict(None) == RewardConfig()
        assert RewardConfig.from_dict({}) == RewardConfig()

    def test_from_dict_does_not_mutate_input(self):
        d = {"position_scale": 3.0}
        RewardConfig.from_dict(d)
        assert d == {"position_scale": 3.0}

    def test_from_dict_unknown_key_named(self):
        with pytest.raises(ValueError, match="position_scael"):
            RewardConfig.from_dict({"position_scael": 3.0})

    def test_from_dict_unknown_key_among_known(self):
        with pytest.raises(ValueError, match="bogus"):
            RewardConfig.from_dict({"position_scale": 3.0, "bogus": 1.0})

    def test_to_dict_round_trip(self):
        c = RewardConfig(position_scale=12.0, gripper_weight=0.1)
        d = c.to_dict()
        assert d["position_scale"] == 12.0 and d["gripper_weight"] == 0.1
        assert set(d) == {"position_scale", "position_weight", "gripper_scale", "gripper_weight",
                          "orientation_scale", "orientation_weight", "position_coarse_scale",
                          "position_coarse_weight", "orientation_coarse_scale", "orientation_coarse_weight",
                          "reached_credit"}
        assert RewardConfig.from_dict(d) == c

    @pytest.mark.parametrize("field", ["position_scale", "position_weight", "gripper_scale",
                                       "gripper_weight", "orientation_scale", "orientation_weight"])
    def test_negative_rejected(self, field):
        with pytest.raises(ValueError, match=field):
            RewardConfig(**{field: -0.1})
        with pytest.raises(ValueError, match=field):
            RewardConfig.from_dict({field: -1.0})

    @pytest.mark.parametrize("bad", [float("nan"), float("inf"), -float("inf")])
    def test_non_finite_rejected(self, bad):
        with pytest.raises(ValueError, match="position_scale"):
            RewardConfig(position_scale=bad)
        with pytest.raises(ValueError, match="gripper_weight"):
            RewardConfig.from_dict({"gripper_weight": bad})

    @pytest.mark.parametrize("bad", ["10", None, True, [1.0]])
    def test_non_number_rejected(self, bad):
        with pytest.raises(ValueError, match="orientation_scale"):
            RewardConfig(orientation_scale=bad)

    def test_int_and_zero_accepted(self):
        c = RewardConfig(position_scale=10, orientation_weight=0)
        assert c.position_scale == 10 and c.orientation_weight == 0

    def test_paper_eq10_fields(self):
        c = RewardConfig.paper_eq10()
        assert c.position_scale == 20.0 and c.gripper_scale == 75.0
        assert c.position_weight == 0.5 and c.gripper_weight == 0.5
        assert c.orientation_weight == 0.0

    def test_paper_eq11_fields(self):
        c = RewardConfig.paper_eq11()
        assert c.position_scale == 10.0 and c.position_weight == 1.0
        assert c.gripper_scale == 75.0 and c.gripper_weight == 0.25
        assert c.orientation_weight == 0.0


# --------------------------------------------------------------------------- waypoint_reward
class TestWaypointReward:
    def test_defaults_at_a_point(self):
        ep, eg, th = 0.03, 0.004, 0.2
        expected = (0.25 * (1 - math.tanh(75 * eg)) + (1 - math.tanh(10 * ep))
                    + 0.5 * (1 - math.tanh(5 * th)))
        r = waypoint_reward(ep, eg, th)
        assert isinstance(r, RewardTerms)
        assert r.total == pytest.approx(expected, rel=1e-12)
        assert r.position == pytest.approx(1 - math.tanh(10 * ep), rel=1e-12)
        assert r.gripper == pytest.approx(0.25 * (1 - math.tanh(75 * eg)), rel=1e-12)
        assert r.orientation == pytest.approx(0.5 * (1 - math.tanh(5 * th)), rel=1e-12)

    def test_argument_order_matters(self):
        # position, gripper, orientation: swapping position and gripper gives a different reward
        assert waypoint_reward(0.03, 0.004, 0.2).total != pytest.approx(waypoint_reward(0.004, 0.03, 0.2).total)

    def test_components_sum_to_total(self):
        rng = np.random.default_rng(1)
        for ep, eg, th in rng.uniform(0.0, [0.5, 0.08, math.pi], size=(50, 3)):
            r = waypoint_reward(ep, eg, th)
            assert r.total == pytest.approx(r.position + r.gripper + r.orientation, rel=1e-12)

    def test_scalar_outputs_are_floats(self):
        r = waypoint_reward(0.1, 0.01, 0.1)
        for v in (r.total, r.position, r.gripper, r.orientation):
            assert type(v) is float

    def test_paper_eq10_exact(self):
        c = RewardConfig.paper_eq10()
        rng = np.random.default_rng(2)
        for ep, eg, th in rng.uniform(0.0, [0.5, 0.08, math.pi], size=(30, 3)):
            expected = ((1 - math.tanh(75 * eg)) + (1 - math.tanh(20 * ep))) / 2
            r = waypoint_reward(ep, eg, th, c)
            assert r.total == pytest.approx(expected, rel=1e-12, abs=1e-15)
            assert r.orientation == 0.0

    def test_paper_eq11_exact(self):
        c = RewardConfig.paper_eq11()
        ep, eg, th = 0.07, 0.002, 1.0
        expected = 0.25 * (1 - math.tanh(75 * eg)) + (1 - math.tanh(10 * ep))
        assert waypoint_reward(ep, eg, th, c).total == pytest.approx(expected, rel=1e-12)

    def test_zero_orientation_weight_removes_term(self):
        c = RewardConfig(orientation_weight=0.0)
        a = waypoint_reward(0.05, 0.01, 0.0, c)
        b = waypoint_reward(0.05, 0.01, 3.0, c)
        assert a.total == b.total
        assert a.orientation == 0.0 and b.orientation == 0.0

    def test_zero_position_weight_removes_term(self):
        c = RewardConfig(position_weight=0.0)
        assert waypoint_reward(0.0, 0.01, 0.2, c).total == waypoint_reward(1.0, 0.01, 0.2, c).total
        assert waypoint_reward(0.3, 0.01, 0.2, c).position == 0.0

    def test_zero_gripper_weight_removes_term(self):
        c = RewardConfig(gripper_weight=0.0)
        assert waypoint_reward(0.05, 0.0, 0.2, c).total == waypoint_reward(0.05, 0.08, 0.2, c).total
        assert waypoint_reward(0.05, 0.03, 0.2, c).gripper == 0.0

    def test_each_error_lowers_reward(self):
        base = waypoint_reward(0.0, 0.0, 0.0).total
        assert waypoint_reward(0.01, 0.0, 0.0).total < base
        assert waypoint_reward(0.0, 0.01, 0.0).total < base
        assert waypoint_reward(0.0, 0.0, 0.01).total < base

    def test_custom_scales_and_weights(self):
        c = RewardConfig(position_scale=3.0, position_weight=2.0, gripper_scale=4.0, gripper_weight=0.5,
                         orientation_scale=1.5, orientation_weight=0.7)
        ep, eg, th = 0.2, 0.05, 0.9
        expected = 2.0 * (1 - math.tanh(0.6)) + 0.5 * (1 - math.tanh(0.2)) + 0.7 * (1 - math.tanh(1.35))
        assert waypoint_reward(ep, eg, th, c).total == pytest.approx(expected, rel=1e-12)

    def test_gated_settle_hand_computed_and_vectorised(self):
        c = RewardConfig(settle_weight=1.0, settle_scale=20.0, settle_gate_scale=30.0)
        ep, eg, th, speed = 0.0233, 0.001, 0.05, 0.002
        settle = (1 - math.tanh(20 * speed)) * (1 - math.tanh(30 * ep))
        r = waypoint_reward(ep, eg, th, c, joint_speed=speed)
        assert r.settle == pytest.approx(settle, rel=1e-12)
        assert r.total == pytest.approx(r.position + r.gripper + r.orientation + settle, rel=1e-12)
        v = waypoint_reward(np.array([ep, 0.0, 0.3]), np.full(3, eg), np.full(3, th), c, joint_speed=np.full(3, speed))
        np.testing.assert_allclose(v.settle, [settle, 1 - math.tanh(20 * speed), (1 - math.tanh(20 * speed))
                                              * (1 - math.tanh(9.0))], rtol=1e-12, atol=1e-15)
        assert v.total[0] == pytest.approx(r.total, rel=1e-12)

    def test_gated_settle_pays_stillness_near_the_goal_only(self):
        ungated = RewardConfig(settle_weight=1.0, settle_scale=20.0)
        gated = RewardConfig(settle_weight=1.0, settle_scale=20.0, settle_gate_scale=30.0)
        far, near = 0.25, 0.005
        assert waypoint_reward(far, 0.0, 0.0, ungated).settle == 1.0  # still, 25 cm away: the whole term
        assert waypoint_reward(far, 0.0, 0.0, gated).settle < 1e-3
        assert waypoint_reward(near, 0.0, 0.0, gated).settle > 0.85
        assert waypoint_reward(0.0, 0.0, 0.0, gated).total == pytest.approx(gated.max_reward, rel=1e-12)

    def test_the_gate_is_left_out_of_to_dict_while_off(self):
        assert "settle_gate_scale" not in RewardConfig(settle_weight=1.0).to_dict()
        c = RewardConfig(settle_weight=1.0, settle_gate_scale=30.0)
        assert c.to_dict()["settle_gate_scale"] == 30.0 and RewardConfig.from_dict(c.to_dict()) == c

    def test_vectorised(self):
        ep = np.array([0.0, 0.05, 0.1])
        eg = np.array([0.0, 0.01, 0.02])
        th = np.array([0.0, 0.1, 0.5])
        r = waypoint_reward(ep, eg, th)
        assert isinstance(r.total, np.ndarray) and r.total.shape == (3,)
        for i in range(3):
            s = waypoint_reward(float(ep[i]), float(eg[i]), float(th[i]))
            assert r.total[i] == pytest.approx(s.total, rel=1e-12)
            assert r.position[i] == pytest.approx(s.position, rel=1e-12)
            assert r.gripper[i] == pytest.approx(s.gripper, rel=1e-12)
            assert r.orientation[i] == pytest.approx(s.orientation, rel=1e-12)
        np.testing.assert_allclose(r.total, r.position + r.gripper + r.orientation, rtol=1e-12)

    def test_vectorised_broadcast(self):
        ep = np.linspace(0.0, 0.2, 5)
        r = waypoint_reward(ep, 0.0, 0.0)
        assert r.total.shape == (5,)
        assert np.all(np.diff(r.total) < 0)

    def test_with_gripper_error(self):
        # Panda fully open, goal open: full gripper reward
        r = waypoint_reward(0.0, gripper_error(np.array([0.04, -0.04]), 0.08), 0.0)
        assert r.gripper == pytest.approx(0.25)


def test_coarse_terms_add_slope_far_from_the_goal():
    from at_suite.rewards import RewardConfig, waypoint_reward

    plain = RewardConfig()
    coarse = RewardConfig(position_coarse_weight=0.5, orientation_coarse_weight=0.25)
    far, farther = 0.40, 0.45
    # the fine term alone is nearly flat 40 cm away; the coarse term keeps a usable slope
    assert waypoint_reward(far, 0, 0, plain).position - waypoint_reward(farther, 0, 0, plain).position < 0.005
    assert waypoint_reward(far, 0, 0, coarse).position - waypoint_reward(farther, 0, 0, coarse).position > 0.02
    t = waypoint_reward(0.1, 0.01, 0.3, coarse)
    expected_pos = (1 - np.tanh(10 * 0.1)) + 0.5 * (1 - np.tanh(2 * 0.1))
    expected_ori = 0.5 * (1 - np.tanh(5 * 0.3)) + 0.25 * (1 - np.tanh(1 * 0.3))
    assert np.isclose(t.position, expected_pos) and np.isclose(t.orientation, expected_ori)
    assert coarse.max_reward == pytest.approx(1 + 0.5 + 0.25 + 0.5 + 0.25)
    assert RewardConfig().max_reward == pytest.approx(1.75)


class TestReachedCredit:
    def test_credit_is_max_reward_per_reached_waypoint(self):
        c = RewardConfig()
        base = waypoint_reward(0.3, 0.01, 0.5, c)
        two = waypoint_reward(0.3, 0.01, 0.5, c, reached=2)
        assert two.reached == pytest.approx(2 * c.max_reward)
        assert two.total == pytest.approx(base.total + 2 * c.max_reward)
        assert base.reached == 0.0

    def test_reaching_a_waypoint_never_lowers_the_reward(self):
        c = RewardConfig(position_scale=30.0, orientation_coarse_weight=0.5)
        at_goal = waypoint_reward(0.0, 0.0, 0.0, c, reached=0).total
        far_next = waypoint_reward(2.0, 0.08, np.pi, c, reached=1).total
        assert far_next >= at_goal

    def test_credit_off(self):
        c = RewardConfig(reached_credit=0.0)
        assert waypoint_reward(0.1, 0.0, 0.1, c, reached=3).total == pytest.approx(waypoint_reward(0.1, 0.0, 0.1, c).total)

    def test_vectorised(self):
        terms = waypoint_reward(np.zeros(3), np.zeros(3), np.zeros(3), RewardConfig(), reached=np.array([0, 1, 2]))
        np.testing.assert_allclose(terms.total, RewardConfig().max_reward * np.array([1, 2, 3]))

    def test_negative_credit_rejected(self):
        with pytest.raises(ConfigError, match="reached_credit"):
            RewardConfig(reached_credit=-1.0)
