"""Tests for at_suite.tasks.push: the Push task's pure geometry, validity, reward and reset sampling."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from at_suite.errors import ConfigError
from at_suite.tasks.push import (
    DISC_END_OUTSIDE,
    START_OUTSIDE,
    PushActionError,
    PushConfigError,
    PushGeometry,
    PushSamplingError,
    decode_action,
    disc_end_point,
    encode_action,
    in_rect,
    invalid_reason,
    optimal_action,
    plan_push,
    push_points,
    push_reward,
    reached,
    sample_disc,
)

G = PushGeometry()
S2 = math.sqrt(0.5)


# --------------------------------------------------------------------------- geometry
class TestGeometry:
    def test_defaults(self):
        assert (G.disc_radius, G.flange_radius, G.margin) == (0.05, 0.03, 0.02)
        assert G.max_push_distance == 0.25
        assert G.workspace == ((0.35, 0.75), (-0.25, 0.25))
        assert G.object_space == ((0.45, 0.65), (-0.15, 0.15))
        assert G.contact_offset == pytest.approx(0.08)
        assert G.approach_offset == pytest.approx(0.10)
        assert G.reset_margin == pytest.approx(0.11)
        np.testing.assert_allclose(G.default_goal, [0.55, 0.0])

    def test_default_object_space_is_workspace_shrunk_by_approach_offset(self):
        (wx, wy), (ox, oy) = G.workspace, G.object_space
        for w, o in ((wx, ox), (wy, oy)):
            assert o[0] - w[0] == pytest.approx(G.approach_offset)
            assert w[1] - o[1] == pytest.approx(G.approach_offset)

    def test_max_distance_is_object_space_diagonal(self):
        assert G.max_distance == pytest.approx(math.hypot(0.2, 0.3))
        g = PushGeometry(workspace=((0, 1), (0, 1)), object_space=((0.1, 0.4), (0.2, 0.6)))
        assert g.max_distance == pytest.approx(0.5)

    def test_frozen(self):
        with pytest.raises(dataclasses.FrozenInstanceError):
            G.disc_radius = 0.1  # type: ignore[misc]

    def test_lists_are_stored_as_tuples_and_hashable(self):
        g = PushGeometry(workspace=[[0, 1], [0, 1]], object_space=[[0.2, 0.8], [0.2, 0.8]])
        assert g.workspace == ((0.0, 1.0), (0.0, 1.0))
        assert isinstance(g.workspace[0][0], float)
        assert hash(g) == hash(PushGeometry(workspace=((0, 1), (0, 1)),
                                            object_space=((0.2, 0.8), (0.2, 0.8))))

    @pytest.mark.parametrize("field, value", [
        ("disc_radius", 0.0), ("disc_radius", -0.05), ("disc_radius", math.nan), ("flange_radius", 0.0),
        ("flange_radius", math.inf), ("margin", -0.01), ("push_height", math.nan), ("lift", 0.0),
        ("max_push_distance", 0.0), ("max_push_distance", True), ("disc_radius", "0.05"),
    ])
    def test_bad_number_names_field(self, field, value):
        with pytest.raises(PushConfigError, match=rf"^{field}"):
            PushGeometry(**{field: value})

    @pytest.mark.parametrize("field, value", [
        ("workspace", ((0.35, 0.75),)), ("workspace", ((0.75, 0.35), (-0.25, 0.25))),
        ("workspace", ((0.35, 0.75), (0.25, 0.25))), ("workspace", "abcd"),
        ("workspace", ((0.35, math.nan), (-0.25, 0.25))),
        ("object_space", ((0.45, 0.65), (-0.15, 0.15), (0, 1))),
        ("object_space", ((0.30, 0.65), (-0.15, 0.15))),  # pokes out of the workspace
        ("object_space", ((0.45, 0.65), (-0.15, 0.26))),
    ])
    def test_bad_rect_names_field(self, field, value):
        with pytest.raises(PushConfigError, match=rf"^{field}"):
            PushGeometry(**{field: value})

    def test_errors_are_config_errors(self):
        assert issubclass(PushConfigError, ConfigError) and issubclass(PushActionError, ValueError)

    def test_margin_zero_and_equal_spaces_allowed(self):
        g = PushGeometry(margin=0.0, object_space=G.workspace)
        assert g.approach_offset == pytest.approx(0.08)


# --------------------------------------------------------------------------- actions
class TestDecodeEncode:
    @pytest.mark.parametrize("action, angle, length", [
        ((0.0, 0.0), 0.0, 0.0), ((0.25, 1.0), math.pi / 2, 0.25), ((0.5, 0.5), math.pi, 0.125),
        ((1.0, 0.2), 2 * math.pi, 0.05), ((0.125, 0.4), math.pi / 4, 0.1),
    ])
    def test_decode_hand_computed(self, action, angle, length):
        a, ln = decode_action(action, G)
        assert isinstance(a, float) and isinstance(ln, float)
        assert a == pytest.approx(angle, abs=1e-15) and ln == pytest.approx(length, abs=1e-15)

    def test_decode_uses_max_push_distance(self):
        assert decode_action((0.0, 1.0), PushGeometry(max_push_distance=0.1))[1] == pytest.approx(0.1)

    def test_decode_batched(self):
        a, ln = decode_action(np.array([[0.0, 0.0], [0.5, 1.0], [0.75, 0.5]]), G)
        np.testing.assert_allclose(a, [0.0, math.pi, 1.5 * math.pi])
        np.testing.assert_allclose(ln, [0.0, 0.25, 0.125])

    @pytest.mark.parametrize("action", [
        (-0.01, 0.5), (0.5, 1.0001), (math.nan, 0.5), (0.5, math.inf), (0.5,), (0.1, 0.2, 0.3), 0.5,
        "ab", [[0.5, 2.0]],
    ])
    def test_decode_refuses(self, action):
        with pytest.raises(PushActionError, match=r"^action"):
            decode_action(action, G)

    def test_round_trip(self):
        rng = np.random.default_rng(0)
        actions = rng.uniform(0.0, 1.0, size=(2000, 2))
        angle, length = decode_action(actions, G)
        np.testing.assert_allclose(encode_action(angle, length, G), actions, atol=1e-12)

    def test_encode_wraps_angles(self):
        np.testing.assert_allclose(encode_action(-math.pi / 2, 0.1, G), [0.75, 0.4])
        np.testing.assert_allclose(encode_action(5 * math.pi, 0.25, G), [0.5, 1.0])
        np.testing.assert_allclose(encode_action(2 * math.pi, 0.0, G), [0.0, 0.0], atol=1e-15)
        tiny = encode_action(-1e-18, 0.0, G)
        assert 0.0 <= tiny[0] < 1.0

    @pytest.mark.parametrize("kwargs, name", [
        ({"angle": 0.0, "length": 0.26}, "length"), ({"angle": 0.0, "length": -0.01}, "length"),
        ({"angle": math.nan, "length": 0.1}, "angle"),
    ])
    def test_encode_refuses(self, kwargs, name):
        with pytest.raises(PushConfigError, match=rf"^{name}"):
            encode_action(geometry=G, **kwargs)


# --------------------------------------------------------------------------- primitive points
class TestPushPoints:
    # disc at (0.5, 0.0); start 0.10 m behind it, pusher end 0.08 m behind the disc end
    @pytest.mark.parametrize("angle, d", [
        (0.0, (1.0, 0.0)), (math.pi / 2, (0.0, 1.0)), (math.pi, (-1.0, 0.0)),
        (1.5 * math.pi, (0.0, -1.0)), (math.pi / 4, (S2, S2)), (0.75 * math.pi, (-S2, S2)),
        (2 * math.pi, (1.0, 0.0)),
    ])
    def test_hand_computed(self, angle, d):
        disc = np.array([0.5, 0.0])
        d = np.array(d)
        start, end = push_points(disc, angle, 0.2, G)
        np.testing.assert_allclose(start, disc - 0.10 * d, atol=1e-15)
        np.testing.assert_allclose(end, disc + 0.12 * d, atol=1e-15)
        np.testing.assert_allclose(disc_end_point(disc, angle, 0.2), disc + 0.2 * d, atol=1e-15)

    def test_explicit_numbers(self):
        start, end = push_points([0.55, 0.05], 0.0, 0.1, G)
        np.testing.assert_allclose(start, [0.45, 0.05])
        np.testing.assert_allclose(end, [0.57, 0.05])
        start, end = push_points([0.55, 0.05], math.pi / 2, 0.0, G)
        np.testing.assert_allclose(start, [0.55, -0.05], atol=1e-15)
        np.testing.assert_allclose(end, [0.55, -0.03], atol=1e-15)  # a zero push stops at contact

    def test_contact_distances(self):
        rng = np.random.default_rng(1)
        disc = rng.uniform(0.45, 0.65, size=(500, 2))
        angle = rng.uniform(0.0, 2 * math.pi, size=500)
        length = rng.uniform(0.0, 0.25, size=500)
        start, end = push_points(disc, angle, length, G)
        disc_end = disc_end_point(disc, angle, length)
        np.testing.assert_allclose(np.linalg.norm(start - disc, axis=1), G.approach_offset)
        np.testing.assert_allclose(np.linalg.norm(end - disc_end, axis=1), G.contact_offset)
        # the pusher travels the push length plus the margin, along the direction
        np.testing.assert_allclose(np.linalg.norm(end - start, axis=1), length + G.margin)

    def test_geometry_radii_used(self):
        g = PushGeometry(disc_radius=0.04, flange_radius=0.01, margin=0.03)
        start, end = push_points([0.5, 0.0], 0.0, 0.1, g)
        np.testing.assert_allclose(start, [0.42, 0.0])
        np.testing.assert_allclose(end, [0.55, 0.0])

    def test_broadcast_one_disc_many_angles(self):
        start, end = push_points([0.5, 0.0], np.array([0.0, math.pi]), 0.1, G)
        assert start.shape == end.shape == (2, 2)
        np.testing.assert_allclose(start, [[0.4, 0.0], [0.6, 0.0]], atol=1e-15)

    @pytest.mark.parametrize("args, name", [
        (((0.5,), 0.0, 0.1), "disc_xy"), (((0.5, math.nan), 0.0, 0.1), "disc_xy"),
        (((0.5, 0.0), math.inf, 0.1), "angle"), (((0.5, 0.0), 0.0, math.nan), "length"),
    ])
    def test_refuses(self, args, name):
        with pytest.raises(PushConfigError, match=rf"^{name}"):
            push_points(*args, G)


# --------------------------------------------------------------------------- validity
class TestInvalidReason:
    def test_reason_strings(self):
        assert START_OUTSIDE == "start outside the workspace"
        assert DISC_END_OUTSIDE == "disc end outside the object space"

    def test_valid(self):
        assert invalid_reason([0.5, 0.0], [0.55, 0.0], G) is None

    @pytest.mark.parametrize("start", [
        (0.35, 0.0), (0.75, 0.0), (0.5, -0.25), (0.5, 0.25), (0.35, -0.25), (0.75, 0.25),
    ])
    def test_start_on_workspace_border_is_inside(self, start):
        assert invalid_reason(start, (0.55, 0.0), G) is None

    @pytest.mark.parametrize("start", [
        (0.35 - 1e-9, 0.0), (0.75 + 1e-9, 0.0), (0.5, -0.25 - 1e-9), (0.5, 0.25 + 1e-9), (0.2, 0.4),
    ])
    def test_start_outside(self, start):
        assert invalid_reason(start, (0.55, 0.0), G) == START_OUTSIDE

    @pytest.mark.parametrize("end", [(0.45, 0.0), (0.65, 0.0), (0.55, -0.15), (0.55, 0.15), (0.65, 0.15)])
    def test_disc_end_on_object_space_border_is_inside(self, end):
        assert invalid_reason((0.5, 0.0), end, G) is None

    @pytest.mark.parametrize("end", [
        (0.45 - 1e-9, 0.0), (0.65 + 1e-9, 0.0), (0.55, -0.15 - 1e-9), (0.55, 0.15 + 1e-9), (0.7, 0.0),
    ])
    def test_disc_end_outside(self, end):
        # (0.7, 0.0) is inside the workspace but outside the object space
        assert invalid_reason((0.5, 0.0), end, G) == DISC_END_OUTSIDE

    def test_start_checked_first(self):
        assert invalid_reason((0.0, 0.0), (1.0, 1.0), G) == START_OUTSIDE

    def test_refuses_batches(self):
        with pytest.raises(PushConfigError, match=r"^start_xy"):
            invalid_reason(np.zeros((3, 2)), (0.5, 0.0), G)
        with pytest.raises(PushConfigError, match=r"^disc_end_xy"):
            invalid_reason((0.5, 0.0), (0.5, 0.0, 0.0), G)

    def test_in_rect_vectorised_with_margin(self):
        pts = np.array([[0.46, 0.0], [0.45, 0.0], [0.55, 0.14], [0.55, 0.16]])
        np.testing.assert_array_equal(in_rect(pts, G.object_space), [True, True, True, False])
        np.testing.assert_array_equal(in_rect(pts, G.object_space, 0.005), [True, False, True, False])
        assert in_rect((0.55, 0.0), G.object_space) is True


class TestPlanPush:
    def test_valid_plan(self):
        plan = plan_push([0.5, 0.0], [0.0, 0.4], G)
        assert plan.valid and plan.invalid_reason is None
        assert plan.angle == 0.0 and plan.length == pytest.approx(0.1)
        np.testing.assert_allclose(plan.disc_start, [0.5, 0.0])
        np.testing.assert_allclose(plan.start, [0.4, 0.0])
        np.testing.assert_allclose(plan.end, [0.52, 0.0])
        np.testing.assert_allclose(plan.disc_end, [0.6, 0.0])

    def test_plan_arrays_read_only(self):
        plan = plan_push([0.5, 0.0], [0.0, 0.4], G)
        with pytest.raises(ValueError):
            plan.start[0] = 0.0

    def test_invalid_start(self):
        # disc near the near border: pushing it away from the base starts behind the workspace
        plan = plan_push([0.45, 0.0], [0.0, 0.2], PushGeometry(margin=0.021))
        assert plan.invalid_reason == START_OUTSIDE and not plan.valid

    def test_invalid_disc_end(self):
        plan = plan_push([0.6, 0.0], [0.0, 0.4], G)  # disc end x = 0.7 > 0.65
        assert plan.invalid_reason == DISC_END_OUTSIDE

    def test_refuses_batched_action(self):
        with pytest.raises(PushActionError, match=r"^action"):
            plan_push([0.5, 0.0], [[0.0, 0.4]], G)
        with pytest.raises(PushActionError, match=r"^action"):
            plan_push([0.5, 0.0], [0.0, 1.4], G)


# --------------------------------------------------------------------------- reward and success
class TestReward:
    def test_values(self):
        md = G.max_distance
        assert push_reward(0.0, md) == 0.0
        assert push_reward(md, md) == pytest.approx(-1.0)
        assert push_reward(0.1, 0.4) == pytest.approx(-0.25)
        assert isinstance(push_reward(0.1, 0.4), float)

    def test_invalid_penalty(self):
        assert push_reward(0.1, 0.4, invalid=True) == pytest.approx(-0.25)  # default: no penalty
        assert push_reward(0.1, 0.4, invalid=True, invalid_penalty=0.5) == pytest.approx(-0.75)
        assert push_reward(0.1, 0.4, invalid=False, invalid_penalty=0.5) == pytest.approx(-0.25)

    def test_vectorised(self):
        r = push_reward(np.array([0.0, 0.2, 0.4]), 0.4, invalid=np.array([False, True, False]),
                        invalid_penalty=0.1)
        np.testing.assert_allclose(r, [0.0, -0.6, -1.0])

    @pytest.mark.parametrize("args, name", [
        ((-0.1, 0.4), "distance"), ((math.nan, 0.4), "distance"), ((0.1, 0.0), "max_distance"),
        ((0.1, math.inf), "max_distance"), ((0.1, 0.4, True, -1.0), "invalid_penalty"),
    ])
    def test_refuses(self, args, name):
        with pytest.raises(PushConfigError, match=rf"^{name}"):
            push_reward(*args)

    def test_reached(self):
        assert reached(0.0) is True and reached(0.0299) is True
        assert reached(0.03) is False and reached(0.1) is False
        assert reached(0.04, goal_margin=0.05) is True
        np.testing.assert_array_equal(reached(np.array([0.01, 0.05])), [True, False])
        with pytest.raises(PushConfigError, match=r"^goal_margin"):
            reached(0.01, goal_margin=0.0)


# --------------------------------------------------------------------------- reset sampling
class TestSampleDisc:
    def test_inside_with_margin(self):
        rng = np.random.default_rng(0)
        pts = np.array([sample_disc(rng, G) for _ in range(3000)])
        assert pts.shape == (3000, 2)
        assert np.all(in_rect(pts, G.object_space))
        assert np.all(in_rect(pts, G.workspace, G.reset_margin))
        # uniform over the allowed region x in [0.46, 0.64], y in [-0.14, 0.14]
        np.testing.assert_allclose(pts.min(axis=0), [0.46, -0.14], atol=0.002)
        np.testing.assert_allclose(pts.max(axis=0), [0.64, 0.14], atol=0.002)
        np.testing.assert_allclose(pts.mean(axis=0), [0.55, 0.0], atol=0.005)

    def test_margin_counts_from_the_workspace(self):
        # object space far from the workspace border: the margin rejects nothing
        g = PushGeometry(workspace=((0.0, 1.0), (-0.5, 0.5)), object_space=((0.4, 0.6), (-0.1, 0.1)))
        pts = np.array([sample_disc(np.random.default_rng(s), g) for s in range(500)])
        assert pts[:, 0].min() < 0.405 and pts[:, 0].max() > 0.595
        # object space on the workspace border: samples keep 0.11 m from it
        g = PushGeometry(object_space=G.workspace)
        pts = np.array([sample_disc(np.random.default_rng(s), g) for s in range(500)])
        assert np.all(in_rect(pts, g.workspace, 0.11))

    def test_reproducible_per_seed(self):
        a = [sample_disc(np.random.default_rng(7), G) for _ in range(3)]
        np.testing.assert_array_equal(a[0], a[1])
        rng1, rng2 = np.random.default_rng(11), np.random.default_rng(11)
        np.testing.assert_array_equal([sample_disc(rng1, G) for _ in range(20)],
                                      [sample_disc(rng2, G) for _ in range(20)])
        assert not np.array_equal(sample_disc(np.random.default_rng(1), G),
                                  sample_disc(np.random.default_rng(2), G))

    def test_away_from(self):
        rng = np.random.default_rng(3)
        goal = G.default_goal
        pts = np.array([sample_disc(rng, G, away_from=goal, min_distance=0.1) for _ in range(500)])
        assert np.all(np.linalg.norm(pts - goal, axis=1) >= 0.1)

    def test_empty_region_raises_at_once(self):
        g = PushGeometry(workspace=((0.0, 0.2), (0.0, 0.2)), object_space=((0.0, 0.2), (0.0, 0.2)))
        with pytest.raises(PushSamplingError, match="no reset position"):
            sample_disc(np.random.default_rng(0), g)

    def test_bounded_tries(self):
        with pytest.raises(PushSamplingError, match="in 50 tries"):
            sample_disc(np.random.default_rng(0), G, away_from=G.default_goal, min_distance=10.0, max_tries=50)

    @pytest.mark.parametrize("kwargs, name", [
        ({"rng": np.random.RandomState(0)}, "rng"), ({"rng": 0}, "rng"),
        ({"max_tries": 0}, "max_tries"), ({"max_tries": 1.5}, "max_tries"),
        ({"min_distance": -1.0}, "min_distance"), ({"away_from": (0.5,)}, "away_from"),
    ])
    def test_refuses(self, kwargs, name):
        kwargs = {"rng": np.random.default_rng(0), **kwargs}
        rng = kwargs.pop("rng")
        with pytest.raises(PushConfigError, match=rf"^{name}"):
            sample_disc(rng, G, **kwargs)


# --------------------------------------------------------------------------- optimal action
class TestOptimalAction:
    @pytest.mark.parametrize("goal, expected", [
        ((0.6, 0.0), (0.0, 0.4)), ((0.5, 0.1), (0.25, 0.4)), ((0.4, 0.0), (0.5, 0.4)),
        ((0.5, -0.1), (0.75, 0.4)), ((0.6, 0.1), (0.125, math.hypot(0.1, 0.1) / 0.25)),
        ((0.5, 0.0), (0.0, 0.0)), ((0.5, 0.3), (0.25, 1.0)),  # a far goal is clipped to a full push
    ])
    def test_hand_computed(self, goal, expected):
        np.testing.assert_allclose(optimal_action((0.5, 0.0), goal, G), expected, atol=1e-12)

    def test_points_at_goal(self):
        rng = np.random.default_rng(5)
        disc = rng.uniform(0.45, 0.65, size=(1000, 2)) * [1, 0] + rng.uniform(-0.15, 0.15, (1000, 2)) * [0, 1]
        goal = rng.uniform(0.45, 0.65, size=(1000, 2)) * [1, 0] + rng.uniform(-0.15, 0.15, (1000, 2)) * [0, 1]
        action = optimal_action(disc, goal, G)
        assert np.all((action >= 0.0) & (action < 1.0 + 1e-15)) and np.all(action[:, 0] < 1.0)
        angle, length = decode_action(action, G)
        end = disc_end_point(disc, angle, length)
        dist = np.linalg.norm(goal - disc, axis=1)
        near = dist <= G.max_push_distance
        np.testing.assert_allclose(end[near], goal[near], atol=1e-12)
        # a far goal: a full push along the line to it
        far = ~near
        assert far.any()
        np.testing.assert_allclose(np.linalg.norm(goal[far] - end[far], axis=1),
                                   dist[far] - G.max_push_distance, atol=1e-12)

    def test_always_valid_inside_object_space(self):
        rng = np.random.default_rng(6)
        for _ in range(500):
            disc, goal = sample_disc(rng, G), sample_disc(rng, G)
            assert plan_push(disc, optimal_action(disc, goal, G), G).valid


def test_vector_and_angle_forms_are_inverse():
    from at_suite.tasks.push import action_to_vector, vector_to_action

    rng = np.random.default_rng(0)
    actions = np.stack([rng.uniform(0, 1, 200), rng.uniform(0, 1, 200)], axis=-1)
    np.testing.assert_allclose(vector_to_action(action_to_vector(actions)), actions, atol=1e-12)
    np.testing.assert_allclose(vector_to_action([0.0, 0.0]), [0.0, 0.0])
    np.testing.assert_allclose(vector_to_action([1.0, 1.0]), [0.125, 1.0])  # norm clipped to 1
    np.testing.assert_allclose(vector_to_action([0.0, -0.5]), [0.75, 0.5])
    # the direction just below +x is angle ~1, just above ~0: the vector form is continuous there
    below, above = vector_to_action([[0.5, -1e-9], [0.5, 1e-9]])
    assert below[0] > 0.999 and above[0] < 1e-6
    with pytest.raises(PushActionError, match="action"):
        vector_to_action([1.2, 0.0])
    with pytest.raises(PushActionError, match="action"):
        action_to_vector([0.5, 1.2])
