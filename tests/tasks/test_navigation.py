"""Tests for at_suite.tasks.navigation: the Navigation task's pure command mapping, polar goal, reward,
collision by range, configuration, layout sampling and evaluation metrics."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from at_suite.errors import ATSuiteError, ConfigError
from at_suite.tasks.navigation import (
    COLLISION_PENALTY,
    GOAL_RADIUS,
    GOAL_REWARD,
    NAVIGATION_METRIC_FORMATS,
    NavigationConfig,
    NavigationConfigError,
    NavigationSamplingError,
    box_distance,
    decode_action,
    encode_action,
    episode_metrics,
    goal_polar,
    navigation_reward,
    r3,
    range_collision,
    ray_angles,
    sample_layout,
    summarise_metrics,
    wheel_speeds,
    wrap_angle,
)

C = NavigationConfig()


# --------------------------------------------------------------------------- polar goal
class TestGoalPolar:
    @pytest.mark.parametrize("yaw,goal,distance,heading", [
        (0.0, (2.0, 0.0), 2.0, 0.0),                       # straight ahead
        (0.0, (0.0, 3.0), 3.0, math.pi / 2),               # to the left
        (0.0, (0.0, -3.0), 3.0, -math.pi / 2),             # to the right
        (math.pi / 2, (1.0, 1.0), math.sqrt(2), -math.pi / 4),
        (0.0, (1.0, 1.0), math.sqrt(2), math.pi / 4),
    ])
    def test_known_cases(self, yaw, goal, distance, heading):
        d, h = goal_polar((0.0, 0.0), yaw, goal)
        assert isinstance(d, float) and isinstance(h, float)
        assert d == pytest.approx(distance)
        assert h == pytest.approx(heading)

    def test_heading_wraps_into_minus_pi_pi(self):
        # robot at yaw 3 rad, goal in the direction -3.1 rad: the raw difference -6.1 rad is 0.18 rad left
        _, h = goal_polar((0.0, 0.0), 3.0, (math.cos(-3.1), math.sin(-3.1)))
        assert h == pytest.approx(2 * math.pi - 6.1) and h == pytest.approx(wrap_angle(-3.1 - 3.0))
        # robot at yaw -3 rad, goal in the direction pi: the raw difference 6.14 rad is 0.14 rad right
        _, h = goal_polar((1.0, 1.0), -3.0, (0.0, 1.0))
        assert h == pytest.approx(math.pi + 3.0 - 2 * math.pi)
        assert wrap_angle(math.pi) == pytest.approx(-math.pi)
        np.testing.assert_allclose(wrap_angle(np.array([0.5, 7.0, -7.0])), [0.5, 7.0 - 2 * math.pi, -7.0 + 2 * math.pi])

    def test_relative_to_the_robot_position(self):
        d, h = goal_polar((1.0, 2.0), 0.0, (1.0, 5.0))
        assert (d, h) == (pytest.approx(3.0), pytest.approx(math.pi / 2))

    def test_vectorised(self):
        rng = np.random.default_rng(0)
        p, g = rng.uniform(-5, 5, (50, 2)), rng.uniform(-5, 5, (50, 2))
        yaw = rng.uniform(-10, 10, 50)
        d, h = goal_polar(p, yaw, g)
        assert d.shape == h.shape == (50,)
        assert np.all((h >= -math.pi) & (h < math.pi))
        for i in range(50):
            di, hi = goal_polar(p[i], yaw[i], g[i])
            assert d[i] == pytest.approx(di) and h[i] == pytest.approx(hi)
            # the heading turns the robot's direction onto the goal's
            direction = yaw[i] + hi
            np.testing.assert_allclose(p[i] + di * np.array([math.cos(direction), math.sin(direction)]), g[i],
                                       atol=1e-9)

    def test_rejects_bad_input(self):
        with pytest.raises(NavigationConfigError, match=r"^robot_xy"):
            goal_polar((0.0,), 0.0, (1.0, 1.0))
        with pytest.raises(NavigationConfigError, match=r"^goal_xy"):
            goal_polar((0.0, 0.0), 0.0, (np.nan, 1.0))


# --------------------------------------------------------------------------- reward
class TestReward:
    @pytest.mark.parametrize("x,expected", [(0.0, 1.0), (0.25, 0.75), (0.999, 0.001), (1.0, 0.0), (3.0, 0.0)])
    def test_r3(self, x, expected):
        assert r3(x) == pytest.approx(expected)

    def test_r3_vectorised_and_scaled(self):
        np.testing.assert_allclose(r3(np.array([0.2, 1.5])), [0.8, 0.0])
        assert r3(1.5, proximity_range=2.0) == pytest.approx(0.5)

    def test_constants_are_the_originals(self):
        assert (GOAL_REWARD, COLLISION_PENALTY, GOAL_RADIUS) == (100.0, 100.0, 0.3)

    def test_goal_and_collision(self):
        assert navigation_reward(0.5, 0.2, 2.0, reached=True) == 100.0
        assert navigation_reward(0.5, 0.2, 0.1, collided=True) == -100.0
        assert navigation_reward(0.5, 0.2, 0.1, reached=True, collided=True) == 100.0  # the goal wins
        assert navigation_reward(0.5, 0.2, 0.1, collided=True, collision_penalty=10.0) == -10.0
        assert navigation_reward(0.5, 0.2, 0.1, reached=True, goal_reward=5.0) == 5.0

    @pytest.mark.parametrize("v,w,min_range", [(1.0, 0.0, 5.0), (0.5, -0.8, 0.4), (0.0, 1.0, 0.0), (0.3, 0.3, 1.0)])
    def test_step_reward_is_the_originals(self, v, w, min_range):
        expected = v / 2 - abs(w) / 2 - (1 - min_range if min_range < 1 else 0.0) / 2
        r = navigation_reward(v, w, min_range)
        assert isinstance(r, float) and r == pytest.approx(expected)

    def test_vectorised_matches_scalar(self):
        v, w, x = np.array([1.0, 0.5, 0.2]), np.array([0.0, -0.5, 1.0]), np.array([2.0, 0.5, 0.1])
        reached, collided = np.array([False, False, True]), np.array([False, True, True])
        out = navigation_reward(v, w, x, reached=reached, collided=collided)
        assert out.shape == (3,)
        for i in range(3):
            assert out[i] == pytest.approx(navigation_reward(float(v[i]), float(w[i]), float(x[i]),
                                                             reached=bool(reached[i]), collided=bool(collided[i])))

    def test_weights(self):
        r = navigation_reward(1.0, 1.0, 0.5, speed_weight=1.0, turn_weight=0.0, proximity_weight=2.0)
        assert r == pytest.approx(1.0 - 2.0 * 0.5)

    def test_rejects_bad_weights(self):
        with pytest.raises(NavigationConfigError, match=r"^speed_weight"):
            navigation_reward(1.0, 0.0, 1.0, speed_weight=-1.0)
        with pytest.raises(NavigationConfigError, match=r"^min_range"):
            navigation_reward(1.0, 0.0, float("nan"))


class TestRangeCollision:
    def test_below_the_distance(self):
        assert range_collision([1.0, 0.29, 3.0], 0.3) is True
        assert range_collision([1.0, 0.3, 3.0], 0.3) is False
        np.testing.assert_array_equal(range_collision(np.array([[1.0, 0.1], [1.0, 2.0]]), 0.3), [True, False])

    def test_rejects_an_empty_scan(self):
        with pytest.raises(NavigationConfigError, match=r"^ranges"):
            range_collision([], 0.3)


# --------------------------------------------------------------------------- command
class TestCommand:
    @pytest.mark.parametrize("a,v,w", [((-1, 0), 0.0, 0.0), ((1, 0), 1.0, 0.0), ((0, 1), 0.5, 1.0),
                                       ((0, -1), 0.5, -1.0), ((0.5, -0.25), 0.75, -0.25)])
    def test_decode(self, a, v, w):
        got = decode_action(np.array(a, float), 1.0, 1.0)
        assert isinstance(got[0], float) and got == (pytest.approx(v), pytest.approx(w))

    def test_decode_scales_and_clips(self):
        assert decode_action([1.0, 1.0], 0.5, 2.0) == (pytest.approx(0.5), pytest.approx(2.0))
        assert decode_action([3.0, -7.0], 0.5, 2.0) == (pytest.approx(0.5), pytest.approx(-2.0))
        assert decode_action([-3.0, 0.0], 0.5, 2.0)[0] == 0.0  # never backwards

    def test_round_trip(self):
        rng = np.random.default_rng(1)
        a = rng.uniform(-1, 1, (100, 2))
        v, w = decode_action(a, 0.8, 1.5)
        assert v.shape == w.shape == (100,)
        assert np.all((v >= 0) & (v <= 0.8)) and np.all(np.abs(w) <= 1.5)
        np.testing.assert_allclose(encode_action(v, w, 0.8, 1.5), a, atol=1e-12)

    def test_decode_rejects_non_finite(self):
        with pytest.raises(NavigationConfigError, match=r"^action"):
            decode_action([np.nan, 0.0], 1.0, 1.0)
        with pytest.raises(NavigationConfigError, match=r"^v_max"):
            decode_action([0.0, 0.0], 0.0, 1.0)

    def test_wheel_speeds(self):
        assert wheel_speeds(1.0, 0.0, 0.05, 0.3) == (pytest.approx(20.0), pytest.approx(20.0))
        left, right = wheel_speeds(0.0, 1.0, 0.05, 0.3)  # turning left in place: right wheel forward
        assert left == pytest.approx(-3.0) and right == pytest.approx(3.0)
        # the kinematics back: v = r (wl + wr) / 2, w = r (wr - wl) / track
        left, right = wheel_speeds(0.6, -0.4, 0.06, 0.24)
        assert 0.06 * (left + right) / 2 == pytest.approx(0.6)
        assert 0.06 * (right - left) / 0.24 == pytest.approx(-0.4)
        lv, rv = wheel_speeds(np.array([0.0, 1.0]), np.array([1.0, 0.0]), 0.05, 0.3)
        np.testing.assert_allclose(lv, [-3.0, 20.0])


def test_ray_angles_cover_the_front_from_right_to_left():
    a = ray_angles(20)
    assert a.shape == (20,)
    assert a[0] == pytest.approx(-math.pi / 2 + math.pi / 40) and a[-1] == pytest.approx(math.pi / 2 - math.pi / 40)
    assert np.all(np.diff(a) == pytest.approx(math.pi / 20))
    np.testing.assert_allclose(a, -a[::-1])
    assert ray_angles(1) == pytest.approx([0.0])


# --------------------------------------------------------------------------- config
class TestConfig:
    def test_defaults(self):
        assert C.arena_size == (10.0, 10.0) and C.n_rays == 20 and C.fov == pytest.approx(math.pi)
        assert (C.goal_radius, C.v_max, C.w_max) == (0.3, 1.0, 1.0)
        assert C.start_clearance > max(C.collision_distance, C.robot_radius)
        assert C.diagonal == pytest.approx(math.hypot(10, 10))
        np.testing.assert_allclose(C.half_extents, [5.0, 5.0])
        assert C.obstacle_half_sizes.shape == (C.n_obstacles, 2)
        np.testing.assert_allclose(C.obstacle_half_sizes[len(C.obstacle_sizes)], np.array(C.obstacle_sizes[0]) / 2)

    def test_frozen_and_stored_as_tuples(self):
        c = NavigationConfig(arena_size=[6, 8], obstacle_sizes=[[0.5, 1]])
        assert c.arena_size == (6.0, 8.0) and c.obstacle_sizes == ((0.5, 1.0),)
        with pytest.raises(dataclasses.FrozenInstanceError):
            c.n_obstacles = 3

    @pytest.mark.parametrize("kwargs,field", [
        ({"arena_size": (10.0, -1.0)}, "arena_size"),
        ({"arena_size": 10.0}, "arena_size"),
        ({"n_obstacles": -1}, "n_obstacles"),
        ({"n_obstacles": 2.5}, "n_obstacles"),
        ({"obstacle_sizes": ()}, "obstacle_sizes"),
        ({"obstacle_sizes": ((0.5, 0.0),)}, r"obstacle_sizes\[0\]"),
        ({"obstacle_sizes": ((9.0, 9.0),)}, r"obstacle_sizes\[0\]"),
        ({"max_range": 0.2}, "max_range"),
        ({"start_clearance": 0.25}, "start_clearance"),
        ({"min_goal_distance": 0.2}, "min_goal_distance"),
        ({"goal_clearance": 5.0}, "goal_clearance"),
        ({"random_yaw": "yes"}, "random_yaw"),
        ({"fov": 7.0}, "fov"),
        ({"v_max": float("inf")}, "v_max"),
        ({"max_tries": 0}, "max_tries"),
        ({"collision_distance": -0.1}, "collision_distance"),
    ])
    def test_rejects_each_bad_field_by_name(self, kwargs, field):
        with pytest.raises(NavigationConfigError, match=rf"^{field}(?!\w)") as info:
            NavigationConfig(**kwargs)
        assert isinstance(info.value, ConfigError)


# --------------------------------------------------------------------------- geometry and sampling
class TestBoxDistance:
    def test_axis_aligned(self):
        d = box_distance([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.5, 0.0]], [[0.0, 0.0]], [0.0], [[1.0, 0.5]])
        np.testing.assert_allclose(d[:, 0], [0.0, 1.0, math.hypot(1.0, 1.5), 0.0])

    def test_turned(self):
        # a 2 x 1 box turned by 90 degrees: its long side along y
        d = box_distance([[0.0, 1.5], [1.5, 0.0]], [[0.0, 0.0]], [math.pi / 2], [[1.0, 0.5]])
        np.testing.assert_allclose(d[:, 0], [0.5, 1.0], atol=1e-12)

    def test_shape(self):
        d = box_distance(np.zeros((4, 3, 2)), np.zeros((5, 2)), np.zeros(5), np.ones((5, 2)))
        assert d.shape == (4, 3, 5)


def check_layout(layout, c: NavigationConfig) -> None:
    half = c.half_extents
    assert np.all(np.abs(layout.start) <= half - c.start_clearance + 1e-12)
    assert np.all(np.abs(layout.goal) <= half - c.goal_clearance + 1e-12)
    assert -math.pi <= layout.start_yaw < math.pi
    assert math.hypot(*(layout.goal - layout.start)) >= c.min_goal_distance
    assert layout.obstacle_centres.shape == (c.n_obstacles, 2)
    if not c.n_obstacles:
        return
    assert layout.clearance(layout.start) >= c.start_clearance
    assert layout.clearance(layout.goal) >= c.goal_clearance
    # every obstacle corner lies obstacle_gap inside the walls
    for xy, yaw, h in zip(layout.obstacle_centres, layout.obstacle_yaws, layout.obstacle_half_sizes):
        rot = np.array([[math.cos(yaw), -math.sin(yaw)], [math.sin(yaw), math.cos(yaw)]])
        corners = xy + (np.array([[1, 1], [1, -1], [-1, 1], [-1, -1]]) * h) @ rot.T
        assert np.all(np.abs(corners) <= half - c.obstacle_gap + 1e-9)
    radii = np.hypot(*layout.obstacle_half_sizes.T)
    for i in range(c.n_obstacles):
        for j in range(i):
            assert math.hypot(*(layout.obstacle_centres[i] - layout.obstacle_centres[j])) >= \
                radii[i] + radii[j] + c.obstacle_gap - 1e-12


class TestSampleLayout:
    def test_never_inside_or_near_an_obstacle(self):
        rng = np.random.default_rng(0)
        for _ in range(300):
            check_layout(sample_layout(rng, C), C)

    def test_crowded_configs_still_keep_their_clearances(self):
        c = NavigationConfig(arena_size=(6.0, 6.0), n_obstacles=6, obstacle_gap=0.4)
        rng = np.random.default_rng(3)
        for _ in range(100):
            check_layout(sample_layout(rng, c), c)

    def test_seeded(self):
        a, b = sample_layout(np.random.default_rng(5)), sample_layout(np.random.default_rng(5))
        for name in ("start", "goal", "obstacle_centres", "obstacle_yaws"):
            np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
        c = sample_layout(np.random.default_rng(6))
        assert not np.allclose(a.obstacle_centres, c.obstacle_centres)
        assert not np.allclose(a.start, c.start)

    def test_read_only(self):
        layout = sample_layout(np.random.default_rng(0))
        with pytest.raises(ValueError):
            layout.start[0] = 1.0

    def test_aligned_obstacles_and_an_empty_room(self):
        layout = sample_layout(np.random.default_rng(1), NavigationConfig(random_yaw=False))
        np.testing.assert_array_equal(layout.obstacle_yaws, 0.0)
        empty = NavigationConfig(n_obstacles=0)
        layout = sample_layout(np.random.default_rng(1), empty)
        assert layout.obstacle_centres.shape == (0, 2) and layout.clearance(layout.start) == math.inf
        check_layout(layout, empty)

    def test_a_crowded_arena_raises_a_clear_error(self):
        c = NavigationConfig(arena_size=(5.0, 5.0), n_obstacles=30, max_tries=200)
        pattern = r"^no place for obstacle \d+ .*in 200 tries.*too crowded"
        with pytest.raises(NavigationSamplingError, match=pattern) as info:
            sample_layout(np.random.default_rng(0), c)
        assert isinstance(info.value, ATSuiteError) and isinstance(info.value, RuntimeError)
        assert "5 x 5 m" in str(info.value) and "30 obstacles" in str(info.value)

    def test_an_unreachable_goal_distance_raises(self):
        c = NavigationConfig(arena_size=(2.0, 2.0), n_obstacles=0, start_clearance=0.7, goal_clearance=0.7,
                             min_goal_distance=1.0, max_tries=50)
        with pytest.raises(NavigationSamplingError, match=r"^no goal in 50 tries"):
            sample_layout(np.random.default_rng(0), c)

    def test_rejects_a_bad_rng_or_config(self):
        with pytest.raises(NavigationConfigError, match=r"^rng"):
            sample_layout(0)
        with pytest.raises(NavigationConfigError, match=r"^config"):
            sample_layout(np.random.default_rng(0), {"n_obstacles": 2})


# --------------------------------------------------------------------------- metrics
def infos(n: int, *, success_at: int | None = None, collision_at: int | None = None, path: float = 4.0,
          start: float = 2.0) -> list[dict]:
    out = []
    for t in range(n):
        out.append({"is_success": success_at is not None and t >= success_at,
                    "collision": collision_at is not None and t == collision_at,
                    "path_length": path * (t + 1) / n, "start_distance": start})
    return out


class TestMetrics:
    def test_success(self):
        m = episode_metrics(infos(10, success_at=9))
        assert m == {"success": 1.0, "collision": 0.0, "timeout": 0.0, "steps": 10.0, "path_length": 4.0,
                     "start_distance": 2.0, "path_ratio": 2.0}

    def test_collision_and_timeout(self):
        m = episode_metrics(infos(5, collision_at=4))
        assert (m["success"], m["collision"], m["timeout"], m["steps"]) == (0.0, 1.0, 0.0, 5.0)
        m = episode_metrics(infos(500))
        assert (m["success"], m["collision"], m["timeout"]) == (0.0, 0.0, 1.0)

    def test_a_collision_in_the_step_that_reaches_the_goal_is_a_success(self):
        m = episode_metrics(infos(3, success_at=2, collision_at=2))
        assert (m["success"], m["collision"]) == (1.0, 0.0)
        m = episode_metrics(infos(6, success_at=5, collision_at=2))  # collided first, drove on
        assert (m["success"], m["collision"]) == (0.0, 1.0)

    def test_no_steps(self):
        m = episode_metrics([])
        assert m["steps"] == 0.0 and math.isnan(m["path_ratio"])

    def test_summary(self):
        per = [episode_metrics(infos(10, success_at=9, path=3.0)), episode_metrics(infos(20, success_at=19, path=5.0)),
               episode_metrics(infos(4, collision_at=3)), episode_metrics(infos(500))]
        s = summarise_metrics(per, [True, True, False, False])
        assert s == {"collision_rate": 0.25, "timeout_rate": 0.25, "mean_steps_to_goal": 15.0,
                     "mean_path_ratio": pytest.approx(2.0)}

    def test_summary_without_successes_or_episodes(self):
        s = summarise_metrics([episode_metrics(infos(4, collision_at=3))], [False])
        assert s["collision_rate"] == 1.0 and math.isnan(s["mean_steps_to_goal"]) and math.isnan(s["mean_path_ratio"])
        assert all(math.isnan(v) for v in summarise_metrics([], []).values())
        with pytest.raises(NavigationConfigError, match=r"^successes"):
            summarise_metrics([episode_metrics(infos(2))], [])


class TestMetricFormats:
    def test_every_metric_has_a_format(self):
        keys = set(episode_metrics(infos(3))) | set(summarise_metrics([episode_metrics(infos(3))], [False]))
        assert set(NAVIGATION_METRIC_FORMATS) == keys

    def test_an_episode_line_names_its_outcome(self):
        from at_suite.agents.evaluation import format_metrics

        line = format_metrics(episode_metrics(infos(5, collision_at=4)), NAVIGATION_METRIC_FORMATS)
        assert line == "collision, steps 5, path 4.00 m, straight line 2.00 m, path ratio 2.00"
        line = format_metrics(episode_metrics(infos(10, success_at=9, path=3.0)), NAVIGATION_METRIC_FORMATS)
        assert line.startswith("goal reached, steps 10, path 3.00 m")
        assert format_metrics(episode_metrics(infos(500)), NAVIGATION_METRIC_FORMATS).startswith("timeout, steps 500")

    def test_a_summary_line(self):
        from at_suite.agents.evaluation import format_metrics

        per = [episode_metrics(infos(10, success_at=9, path=3.0)), episode_metrics(infos(4, collision_at=3))]
        line = format_metrics(summarise_metrics(per, [True, False]), NAVIGATION_METRIC_FORMATS)
        assert line == "collision rate 50%, timeout rate 0%, steps to goal 10.0, path ratio 1.50"


def test_goal_polar_of_one_robot_agrees_with_the_array_form():
    rng = np.random.default_rng(0)
    for _ in range(200):
        p, g, yaw = rng.uniform(-5, 5, 2), rng.uniform(-5, 5, 2), float(rng.uniform(-7, 7))
        d, h = goal_polar((float(p[0]), float(p[1])), yaw, g)  # the env's call: floats
        d_a, h_a = goal_polar(p[None], np.array([yaw]), g[None])
        assert isinstance(d, float) and d == pytest.approx(d_a[0], abs=1e-12)
        assert -math.pi <= h < math.pi and math.remainder(h - h_a[0], 2 * math.pi) == pytest.approx(0, abs=1e-12)
    with pytest.raises(NavigationConfigError, match="robot_yaw"):
        goal_polar((0.0, 0.0), float("nan"), (1.0, 1.0))
