"""Tests for at_suite.tasks.sequential_reach: the SequentialReach task's pure touch/loop reward, cycle
counting, proximity shaping, joint target scaling, placement and evaluation metrics (no simulator)."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from at_suite.errors import ATSuiteError, ConfigError
from at_suite.tasks.sequential_reach import (
    DEFAULT_POSITIONS,
    LOOP,
    OBSTACLES,
    SEQUENTIAL_REACH_METRIC_FORMATS,
    PlacementConfig,
    SequentialReachConfigError,
    SequentialReachRewardConfig,
    SequentialReachSamplingError,
    TouchLoop,
    box_distance,
    episode_metrics,
    fixed_layout,
    joint_targets,
    proximity_reward,
    sample_layout,
    sensor_readings,
    summarise_metrics,
)

C = SequentialReachRewardConfig()
# three targets pairwise more than loop_radius (0.4 m) apart; green-red and red-blue strides inside the
# stride band (0.3, 0.5) m, blue-green 0.6 m (neither band nor too far)
AT = {"green": (0.38, -0.30, 0.0), "red": (0.68, 0.0, 0.0), "blue": (0.38, 0.30, 0.0)}


def touch(loop: TouchLoop, name: str, offset=(0.0, 0.0, 0.0)):
    pos = np.add(AT[name], offset) if name in AT else np.array([0.5, 0.0, 0.0])
    return loop.update(pos, name)


# --------------------------------------------------------------------------- reward constants
class TestRewardConfig:
    def test_the_originals_constants(self):
        assert (C.new_target_radius, C.near_radius, C.loop_radius, C.far_radius) == (0.2, 0.3, 0.4, 0.7)
        assert (C.next_target_reward, C.wrong_target_penalty, C.retouch_penalty, C.near_previous_penalty) == \
            (15.0, 3.0, 70.0, 40.0)
        assert (C.loop_bonus, C.stride_band, C.stride_bonus, C.stride_penalty, C.obstacle_penalty) == \
            (100.0, (0.3, 0.5), 30.0, 7.0, 5.0)
        assert C.proximity_thresholds == (0.3, 0.2) and C.proximity_reward == 0.01

    def test_frozen(self):
        with pytest.raises(AttributeError):
            C.loop_bonus = 1.0  # type: ignore[misc]

    @pytest.mark.parametrize("field, value", [("near_radius", 0.0), ("loop_bonus", -1.0), ("retouch_penalty", math.nan),
                                              ("stride_band", (0.5, 0.3)), ("stride_band", 3),
                                              ("proximity_thresholds", (1.5,)), ("next_target_reward", "15")])
    def test_invalid_fields_named(self, field, value):
        with pytest.raises(SequentialReachConfigError, match=field):
            SequentialReachRewardConfig(**{field: value})

    def test_from_mapping(self):
        assert SequentialReachRewardConfig.from_mapping(None) == C
        assert SequentialReachRewardConfig.from_mapping(C) is C
        assert SequentialReachRewardConfig.from_mapping({"loop_bonus": 50}).loop_bonus == 50.0
        with pytest.raises(SequentialReachConfigError, match="unknown constant 'bonus'"):
            SequentialReachRewardConfig.from_mapping({"bonus": 1})
        with pytest.raises(SequentialReachConfigError, match="reward_config"):
            SequentialReachRewardConfig.from_mapping([1, 2])

    def test_errors_in_the_hierarchy(self):
        assert issubclass(SequentialReachConfigError, ConfigError)
        assert issubclass(SequentialReachSamplingError, ATSuiteError)


# --------------------------------------------------------------------------- the touch loop, case by case
class TestTouchLoop:
    def test_first_touch_is_a_new_target_rewarded_as_next(self):
        loop = TouchLoop()
        r, e = touch(loop, "red")
        assert e.new_target and e.in_order and e.kind == "target"
        assert r == C.next_target_reward and e.terms == {"next_target": C.next_target_reward}
        assert loop.remembered[0].tolist() == list(AT["red"]) and loop.sequence == ["red"]

    def test_new_target_far_from_every_remembered_touch(self):
        loop = TouchLoop()
        touch(loop, "green")
        # blue out of loop order, but 0.6 m from the only remembered touch: a new target, rewarded as next
        r, e = touch(loop, "blue")
        assert e.new_target and e.in_order and "next_target" in e.terms and "wrong_target" not in e.terms
        assert len(loop.remembered) == 2 and loop.targets_found == 2

    def test_new_target_radius_decides(self):
        loop = TouchLoop()
        loop.update((0.0, 0.0, 0.0), "green")
        _, near = loop.update((0.0, 0.19, 0.0), "red")   # within 0.2 m of the remembered touch: not new
        _, far = loop.update((0.0, -0.21, 0.0), "blue")  # at least 0.2 m from every remembered one: new
        assert not near.new_target and far.new_target
        assert len(loop.remembered) == 2

    def test_right_next_target_rewarded(self):
        loop = TouchLoop()
        for name in LOOP:
            touch(loop, name)
        assert loop.next_target == "green"
        r, e = touch(loop, "green")
        assert not e.new_target and e.in_order
        assert e.terms["next_target"] == C.next_target_reward

    def test_wrong_target_penalised(self):
        loop = TouchLoop()
        for name in LOOP:
            touch(loop, name)
        r, e = touch(loop, "red")  # after blue comes green
        assert not e.in_order and not e.new_target
        assert e.terms["wrong_target"] == -C.wrong_target_penalty and "next_target" not in e.terms

    def test_retouch_penalised_and_does_not_move_the_stride(self):
        loop = TouchLoop()
        touch(loop, "green")
        touch(loop, "red")
        r, e = touch(loop, "red", offset=(0.02, 0.0, 0.0))  # the same target again
        assert not e.in_order
        assert e.terms == {"wrong_target": -C.wrong_target_penalty, "retouch": -C.retouch_penalty,
                           "stride_penalty": -C.stride_penalty}
        assert r == -(C.wrong_target_penalty + C.retouch_penalty + C.stride_penalty)
        # the stride is still measured from the first red touch: blue next is a normal loop step
        r, e = touch(loop, "blue")
        assert e.in_order and e.terms["stride"] == C.stride_bonus and e.terms["loop"] == C.loop_bonus

    def test_near_touch_of_another_target_penalised_as_retouch(self):
        loop = TouchLoop()
        loop.update((0.0, 0.0, 0.0), "green")
        r, e = loop.update((0.25, 0.0, 0.0), "red")  # the right next target, but within near_radius
        assert e.in_order and e.new_target
        assert e.terms["retouch"] == -C.retouch_penalty and e.terms["stride_penalty"] == -C.stride_penalty

    def test_near_previous_penalised(self):
        loop = TouchLoop()
        loop.update((0.0, 0.0, 0.0), "green")
        loop.update((0.45, 0.0, 0.0), "red")
        r, e = loop.update((0.1, 0.0, 0.0), "blue")  # 0.35 m from red, 0.1 m from green (the one before)
        assert e.terms["near_previous"] == -C.near_previous_penalty
        assert "retouch" not in e.terms and "loop" not in e.terms and e.terms["stride"] == C.stride_bonus

    def test_loop_stride_rewarded(self):
        loop = TouchLoop()
        touch(loop, "green")
        r, e = touch(loop, "red")
        assert "loop" not in e.terms  # no touch before the last yet
        assert e.terms["stride"] == C.stride_bonus  # 0.42 m from green
        r, e = touch(loop, "blue")
        assert e.terms == {"next_target": C.next_target_reward, "stride": C.stride_bonus, "loop": C.loop_bonus}
        assert r == C.next_target_reward + C.stride_bonus + C.loop_bonus

    def test_too_long_stride_penalised(self):
        loop = TouchLoop()
        loop.update((0.0, 0.0, 0.0), "green")
        _, e = loop.update((0.8, 0.0, 0.0), "red")
        assert e.terms["stride_penalty"] == -C.stride_penalty and "stride" not in e.terms

    def test_obstacle_penalised_counted_never_remembered(self):
        loop = TouchLoop()
        touch(loop, "green")
        r, e = loop.update((0.5, 0.0, 0.0), OBSTACLES[0])
        assert e.kind == "obstacle" and r == -C.obstacle_penalty and e.terms == {"obstacle": -C.obstacle_penalty}
        assert loop.obstacle_contacts == 1 and len(loop.remembered) == 1 and loop.sequence == ["green"]
        assert loop.next_target == "red"  # the loop is where it was

    def test_unknown_object_refused(self):
        with pytest.raises(SequentialReachConfigError, match="touched_object"):
            TouchLoop().update((0, 0, 0), "purple")
        with pytest.raises(SequentialReachConfigError, match="touch_position"):
            TouchLoop().update((0, 0), "green")

    def test_reset_forgets(self):
        loop = TouchLoop()
        for name in LOOP + ("green",):
            touch(loop, name)
        loop.update((0, 0, 0), OBSTACLES[1])
        loop.reset()
        assert (loop.remembered, loop.sequence, loop.cycles, loop.clean_cycles, loop.obstacle_contacts) == ([], [], 0, 0, 0)
        r, e = touch(loop, "blue")
        assert e.new_target and r == C.next_target_reward

    def test_custom_constants_used(self):
        loop = TouchLoop(SequentialReachRewardConfig(next_target_reward=1.0, obstacle_penalty=2.0))
        assert touch(loop, "green")[0] == 1.0
        assert loop.update((0, 0, 0), OBSTACLES[0])[0] == -2.0


# --------------------------------------------------------------------------- cycles
class TestCycles:
    def test_one_cycle_green_red_blue_green(self):
        loop = TouchLoop()
        events = [touch(loop, n)[1] for n in ("green", "red", "blue", "green")]
        assert [e.cycle_completed for e in events] == [False, False, False, True]
        assert events[-1].clean and loop.cycles == 1 and loop.clean_cycles == 1

    def test_closing_green_opens_the_next_cycle(self):
        loop = TouchLoop()
        for n in ("green", "red", "blue") * 2 + ("green",):
            touch(loop, n)
        assert loop.cycles == 2 and loop.clean_cycles == 2

    def test_a_cycle_starts_at_green_only(self):
        loop = TouchLoop()
        for n in ("red", "blue", "green", "red", "blue"):
            touch(loop, n)
        assert loop.cycles == 0
        touch(loop, "green")
        assert loop.cycles == 1

    def test_wrong_order_breaks_the_cycle(self):
        loop = TouchLoop()
        for n in ("green", "red", "red", "blue", "green"):  # red touched twice
            touch(loop, n)
        assert loop.cycles == 0
        for n in ("green", "blue", "red", "green"):  # green -> green restarts; then the wrong direction
            touch(loop, n)
        assert loop.cycles == 0

    def test_new_target_out_of_order_does_not_count_for_the_cycle(self):
        loop = TouchLoop()
        for n in ("green", "blue", "red", "green"):  # blue and red were new (rewarded) but out of loop order
            touch(loop, n)
        assert loop.cycles == 0

    def test_obstacle_in_a_cycle_makes_it_not_clean(self):
        loop = TouchLoop()
        touch(loop, "green")
        touch(loop, "red")
        loop.update((0.5, 0.0, 0.0), OBSTACLES[0])
        touch(loop, "blue")
        _, e = touch(loop, "green")
        assert e.cycle_completed and not e.clean
        assert loop.cycles == 1 and loop.clean_cycles == 0
        for n in ("red", "blue", "green"):  # the next cycle has no contact
            touch(loop, n)
        assert loop.cycles == 2 and loop.clean_cycles == 1

    def test_obstacle_before_the_first_green_does_not_spoil_the_cycle(self):
        loop = TouchLoop()
        loop.update((0.5, 0.0, 0.0), OBSTACLES[1])
        for n in ("green", "red", "blue", "green"):
            touch(loop, n)
        assert loop.clean_cycles == 1 and loop.obstacle_contacts == 1


# --------------------------------------------------------------------------- shaping, sensors, actions
class TestShapingAndSensors:
    def test_proximity_reward(self):
        far = np.ones(3), np.ones(2)
        assert proximity_reward(*far) == 0.0
        assert proximity_reward([0.25, 1, 1], np.ones(2)) == pytest.approx(0.01)
        assert proximity_reward([0.1, 0.25, 1], np.ones(2)) == pytest.approx(0.02)
        assert proximity_reward(np.ones(3), [0.1, 1.0]) == pytest.approx(-0.02)
        assert proximity_reward([0.1, 1, 1], [0.25, 1.0]) == pytest.approx(0.01)
        assert proximity_reward([0.1, 1, 1], [1.0, 1.0], SequentialReachRewardConfig(proximity_reward=0.0)) == 0.0

    def test_sensor_readings_normalised_and_clipped(self):
        np.testing.assert_allclose(sensor_readings([0.0, 0.25, 0.5, 2.0], 0.5), [0.0, 0.5, 1.0, 1.0])
        with pytest.raises(SequentialReachConfigError, match="sensor_range"):
            sensor_readings([0.1], 0.0)

    def test_box_distance(self):
        c = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
        h = np.array([[0.1, 0.1, 0.1], [0.1, 0.2, 0.1]])
        d = box_distance((0.0, 0.0, 0.3), c, [0.0, math.pi / 2], h)
        assert d[0] == pytest.approx(0.2)
        # the second box turned by 90 deg: its 0.2 half size now lies along x
        assert d[1] == pytest.approx(math.hypot(0.8, 0.2))
        assert box_distance((0.05, 0.0, 0.0), c, [0.0, 0.0], h)[0] == 0.0

    def test_joint_targets_scaled_to_each_range(self):
        low, high = np.array([-2.0, 0.0, 1.0]), np.array([2.0, 3.0, 1.5])
        np.testing.assert_allclose(joint_targets([0.0, 0.0, 0.0], low, high), low)
        np.testing.assert_allclose(joint_targets([1.0, 1.0, 1.0], low, high), high)
        np.testing.assert_allclose(joint_targets([0.5, 0.25, 0.8], low, high), [0.0, 0.75, 1.4])
        for bad in ([1.1, 0, 0], [-0.1, 0, 0], [math.nan, 0, 0]):
            with pytest.raises(SequentialReachConfigError, match="action"):
                joint_targets(bad, low, high)


# --------------------------------------------------------------------------- placement
def _pairwise(layout):
    points = np.concatenate([layout.targets, layout.obstacles])
    return {(i, j): float(np.linalg.norm(points[i] - points[j])) for i, j in itertools.combinations(range(len(points)), 2)}


class TestPlacement:
    def test_non_overlapping_inside_regions(self):
        c = PlacementConfig()
        rng = np.random.default_rng(0)
        for _ in range(300):
            layout = sample_layout(rng, c)
            assert layout.targets.shape == (3, 2) and layout.obstacles.shape == (2, 2)
            (tx, ty), (ox, oy) = c.target_region, c.obstacle_region
            assert np.all((layout.targets[:, 0] >= tx[0]) & (layout.targets[:, 0] <= tx[1]))
            assert np.all((layout.targets[:, 1] >= ty[0]) & (layout.targets[:, 1] <= ty[1]))
            assert np.all((layout.obstacles[:, 0] >= ox[0]) & (layout.obstacles[:, 0] <= ox[1]))
            assert np.all((layout.obstacles[:, 1] >= oy[0]) & (layout.obstacles[:, 1] <= oy[1]))
            radii = [c.target_radius] * 3 + [c.obstacle_radius] * 2
            for (i, j), d in _pairwise(layout).items():
                assert d >= radii[i] + radii[j] + c.min_gap - 1e-12
                if i < 3 and j < 3:
                    assert d >= c.min_target_separation

    def test_seeded_and_random(self):
        a = sample_layout(np.random.default_rng(5))
        b = sample_layout(np.random.default_rng(5))
        c = sample_layout(np.random.default_rng(6))
        np.testing.assert_array_equal(a.targets, b.targets)
        np.testing.assert_array_equal(a.obstacle_yaws, b.obstacle_yaws)
        assert not np.allclose(a.targets, c.targets)

    def test_no_obstacles_and_no_yaw(self):
        layout = sample_layout(np.random.default_rng(0), PlacementConfig(n_obstacles=0, random_yaw=False))
        assert layout.obstacles.shape == (0, 2) and np.all(layout.target_yaws == 0)
        assert set(layout.positions()) == set(LOOP)

    def test_bounded_tries_typed_error(self):
        tight = PlacementConfig(target_region=((0.0, 0.2), (0.0, 0.2)), max_tries=5)
        with pytest.raises(SequentialReachSamplingError, match="no place for"):
            sample_layout(np.random.default_rng(0), tight)

    def test_fixed_layout(self):
        layout = fixed_layout(DEFAULT_POSITIONS)
        assert layout.positions() == {k: tuple(map(float, v)) for k, v in DEFAULT_POSITIONS.items()}
        d = _pairwise(layout)
        assert min(d[(0, 1)], d[(1, 2)], d[(0, 2)]) > C.loop_radius  # every loop stride earns the loop bonus
        with pytest.raises(SequentialReachConfigError, match="positions\\['red'\\].*another"):
            fixed_layout({**DEFAULT_POSITIONS, "red": DEFAULT_POSITIONS["green"]})
        with pytest.raises(SequentialReachConfigError, match="missing: obstacle_1"):
            fixed_layout({k: v for k, v in DEFAULT_POSITIONS.items() if k != "obstacle_1"})
        stage1 = PlacementConfig(n_obstacles=0)
        assert fixed_layout({n: DEFAULT_POSITIONS[n] for n in LOOP}, stage1).obstacles.shape == (0, 2)

    @pytest.mark.parametrize("field, value", [("target_region", ((1, 0), (0, 1))), ("n_obstacles", 3),
                                              ("min_gap", -1.0), ("max_tries", 0), ("random_yaw", "yes"),
                                              ("obstacle_half_size", (0.1, 0.1))])
    def test_invalid_fields_named(self, field, value):
        with pytest.raises(SequentialReachConfigError, match=field):
            PlacementConfig(**{field: value})

    def test_rng_must_be_a_generator(self):
        with pytest.raises(SequentialReachConfigError, match="rng"):
            sample_layout(np.random.RandomState(0))  # type: ignore[arg-type]


# --------------------------------------------------------------------------- metrics
def _info(cycles=0, clean=0, contacts=0, found=0, sequence=()):
    return {"cycles": cycles, "clean_cycles": clean, "obstacle_contacts": contacts, "targets_found": found,
            "touch_sequence": tuple(sequence), "is_success": clean > 0}


class TestMetrics:
    def test_episode_metrics_from_the_last_step(self):
        infos = [_info(), _info(found=1, sequence=("green",)),
                 _info(cycles=1, clean=0, contacts=2, found=3, sequence=("green", "red", "blue", "green"))]
        m = episode_metrics(infos)
        assert m == {"cycles": 1.0, "clean_cycles": 0.0, "target_touches": 4.0, "targets_found": 3.0,
                     "obstacle_contacts": 2.0, "obstacle_contact": 1.0, "steps": 3.0}
        assert episode_metrics([]) == {} and episode_metrics([{"is_success": False}]) == {}

    def test_summary(self):
        eps = [episode_metrics([_info(cycles=2, clean=2, found=3)]), episode_metrics([_info(contacts=1, found=1)])]
        s = summarise_metrics(eps, [True, False])
        assert s == {"cycles_mean": 1.0, "clean_cycles_mean": 1.0, "cycle_rate": 0.5, "obstacle_contact_rate": 0.5,
                     "obstacle_contacts_mean": 0.5, "targets_found_mean": 2.0}
        assert summarise_metrics([{}], [False]) == {}
        with pytest.raises(SequentialReachConfigError, match="successes"):
            summarise_metrics(eps, [True])

    def test_every_metric_has_a_format(self):
        keys = set(episode_metrics([_info()])) | set(summarise_metrics([episode_metrics([_info()])], [False]))
        assert keys <= set(SEQUENTIAL_REACH_METRIC_FORMATS)


# --------------------------------------------------------------------------- touch gate
def test_touch_gate_counts_a_first_contact_and_ignores_flicker_until_the_hand_leaves():
    from at_suite.tasks.sequential_reach import TouchGate

    gate = TouchGate(0.1)
    on = np.array([0.4, -0.3, 0.05])
    assert gate.update(on, ["green"]) == ["green"]
    # the contact breaks and begins again a few mm away: the same touch
    assert gate.update(on + [0.004, 0.0, 0.0], []) == []
    assert gate.update(on + [0.002, 0.003, 0.0], ["green"]) == []
    # another object is armed meanwhile
    assert gate.update(on, ["red"]) == ["red"]
    # the hand leaves 10 cm and comes back: a new touch (the loop scores it as a re-touch)
    assert gate.update(on + [0.0, 0.0, 0.1], []) == []
    assert gate.update(on, ["green"]) == ["green"]
    # red is re-armed too, having been 10 cm away; reset arms everything
    gate.update(on + [0.0, 0.0, 0.05], [])
    gate.reset()
    assert gate.update(on + [0.0, 0.0, 0.05], ["green", "red"]) == ["green", "red"]


def test_touch_gate_with_zero_distance_counts_every_contact_start():
    from at_suite.tasks.sequential_reach import TouchGate

    gate = TouchGate(0.0)
    p = np.zeros(3)
    assert gate.update(p, ["green"]) == ["green"]
    assert gate.update(p, ["green"]) == ["green"]


@pytest.mark.parametrize("bad", [-0.1, float("nan"), "far", True])
def test_touch_gate_rejects_a_bad_distance(bad):
    from at_suite.tasks.sequential_reach import SequentialReachConfigError, TouchGate

    with pytest.raises(SequentialReachConfigError, match="touch_rearm_distance"):
        TouchGate(bad)
