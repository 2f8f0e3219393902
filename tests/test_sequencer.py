"""Tests for at_suite.sequencer (pure logic; quaternions are (w, x, y, z))."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pytest

from at_suite.rewards import gripper_error
from at_suite.sequencer import SequencerEvent, WaypointErrors, WaypointSequencer

IDENTITY = np.array([1.0, 0.0, 0.0, 0.0])
J0 = np.zeros(7)


@dataclass(frozen=True)
class Tol:
    position: float = 0.05
    orientation: float | None = None
    gripper: float | None = None


@dataclass(frozen=True)
class WP:
    position: np.ndarray
    quat: np.ndarray = field(default_factory=lambda: IDENTITY.copy())
    gripper: float = 0.08
    tolerance: Tol = field(default_factory=Tol)


def wp(x, y=0.0, z=0.0, *, quat=None, gripper=0.08, **tol):
    return WP(np.array([x, y, z], dtype=float), IDENTITY.copy() if quat is None else np.asarray(quat, float),
              gripper, Tol(**tol))


def fingers(opening):
    """Finger joint positions (left, right) of a symmetric ``opening`` (Panda: right finger negative)."""
    return np.array([opening / 2, -opening / 2])


def quat_z(angle):
    return np.array([math.cos(angle / 2), 0.0, 0.0, math.sin(angle / 2)])


def three():
    return [wp(0.0), wp(1.0), wp(2.0)]


def settle_at(seq, pos, quat=IDENTITY, grip=0.08, joints=J0):
    """Two identical updates: the first primes the settle memory, the second can advance."""
    seq.update(pos, quat, fingers(grip), joints)
    return seq.update(pos, quat, fingers(grip), joints)


# --------------------------------------------------------------------------- construction
class TestConstruction:
    def test_empty_rejected(self):
        with pytest.raises(ValueError):
            WaypointSequencer([])

    def test_negative_tolerances_rejected(self):
        with pytest.raises(ValueError):
            WaypointSequencer(three(), settle_tolerance=-0.1)
        with pytest.raises(ValueError):
            WaypointSequencer(three(), position_tolerance=-0.01)

    def test_initial_state(self):
        seq = WaypointSequencer(three())
        assert len(seq) == 3
        assert seq.index == 0 and seq.loops == 0
        assert not seq.done
        assert seq.reached == 0 and seq.progress == 0.0
        assert seq.events == []
        assert seq.current is seq.waypoints[0]
        assert isinstance(seq.waypoints, tuple)
        assert seq.settle_tolerance == 0.005

    def test_waypoints_copied(self):
        wps = three()
        seq = WaypointSequencer(wps)
        wps.append(wp(9.0))
        assert len(seq) == 3


# --------------------------------------------------------------------------- advancing
class TestAdvance:
    def test_advances_when_within_and_settled(self):
        seq = WaypointSequencer(three())
        assert seq.update([0.03, 0.0, 0.0], IDENTITY, fingers(0.08), J0) is False  # first update: no previous joints
        assert seq.update([0.03, 0.0, 0.0], IDENTITY, fingers(0.08), J0 + 0.001) is True
        assert seq.index == 1
        assert seq.current is seq.waypoints[1]

    def test_no_advance_on_first_update(self):
        seq = WaypointSequencer(three())
        assert seq.update([0.0, 0.0, 0.0], IDENTITY, fingers(0.08), J0) is False
        assert seq.index == 0 and seq.events == []

    def test_within_5cm_boundary(self):
        seq = WaypointSequencer(three())
        assert settle_at(seq, [0.0, 0.049, 0.0]) is True
        seq = WaypointSequencer(three())
        assert settle_at(seq, [0.0, 0.0, 0.051]) is False
        assert seq.index == 0

    def test_no_advance_outside_tolerance(self):
        seq = WaypointSequencer(three())
        for _ in range(10):
            assert seq.update([0.2, 0.0, 0.0], IDENTITY, fingers(0.08), J0) is False
        assert seq.index == 0 and seq.events == []

    def test_position_error_is_euclidean(self):
        # 0.04 in each of x and y: 0.0566 > 0.05, even though each axis is within 5 cm
        seq = WaypointSequencer(three())
        assert settle_at(seq, [0.04, 0.04, 0.0]) is False

    def test_no_advance_while_joints_moving(self):
        seq = WaypointSequencer(three())
        seq.update([0.0, 0.0, 0.0], IDENTITY, fingers(0.08), J0)
        j = J0.copy()
        for _ in range(5):
            j = j.copy()
            j[0] += 0.006  # joint change >= 0.005
            assert seq.update([0.0, 0.0, 0.0], IDENTITY, fingers(0.08), j) is False
        assert seq.index == 0
        # once it stops moving, it advances
        assert seq.update([0.0, 0.0, 0.0], IDENTITY, fingers(0.08), j) is True
        assert seq.index == 1

    def test_joint_change_exactly_at_threshold_is_moving(self):
        seq = WaypointSequencer(three())
        seq.update([0.0, 0.0, 0.0], IDENTITY, fingers(0.08), J0)
        j = J0.copy()
        j[2] = 0.005
        assert seq.update([0.0, 0.0, 0.0], IDENTITY, fingers(0.08), j) is False

    def test_joint_change_is_norm_over_joints(self):
        # each joint moves 0.003 (< 0.005) but the norm over 7 joints is ~0.0079 >= 0.005
        seq = WaypointSequencer(three())
        seq.update([0.0, 0.0, 0.0], IDENTITY, fingers(0.08), J0)
        assert seq.update([0.0, 0.0, 0.0], IDENTITY, fingers(0.08), J0 + 0.003) is False
        # a small change below the threshold counts as settled
        assert seq.update([0.0, 0.0, 0.0], IDENTITY, fingers(0.08), J0 + 0.003 + 0.001) is True

    def test_custom_settle_tolerance(self):
        seq = WaypointSequencer(three(), settle_tolerance=0.1)
        seq.update([0.0, 0.0, 0.0], IDENTITY, fingers(0.08), J0)
        j = J0.copy()
        j[0] = 0.05
        assert seq.update([0.0, 0.0, 0.0], IDENTITY, fingers(0.08), j) is True

    def test_joint_input_copied(self):
        seq = WaypointSequencer(three())
        j = J0.copy()
        seq.update([0.0, 0.0, 0.0], IDENTITY, fingers(0.08), j)
        j += 1.0  # mutate in place: the sequencer must have kept its own copy
        assert seq.update([0.0, 0.0, 0.0], IDENTITY, fingers(0.08), j) is False

    def test_joint_shape_change_not_settled(self):
        seq = WaypointSequencer(three())
        seq.update([0.0, 0.0, 0.0], IDENTITY, fingers(0.08), np.zeros(7))
        assert seq.update([0.0, 0.0, 0.0], IDENTITY, fingers(0.08), np.zeros(6)) is False
        assert seq.update([0.0, 0.0, 0.0], IDENTITY, fingers(0.08), np.zeros(6)) is True

    def test_moving_then_outside_memory_updates(self):
        # the settle memory is updated even when outside tolerance
        seq = WaypointSequencer(three())
        seq.update([0.5, 0.0, 0.0], IDENTITY, fingers(0.08), J0 + 1.0)
        assert seq.update([0.0, 0.0, 0.0], IDENTITY, fingers(0.08), J0 + 1.0) is True

    def test_position_tolerance_override(self):
        seq = WaypointSequencer(three(), position_tolerance=0.2)
        assert settle_at(seq, [0.15, 0.0, 0.0]) is True
        seq = WaypointSequencer(three(), position_tolerance=0.01)
        assert settle_at(seq, [0.03, 0.0, 0.0]) is False

    def test_position_tolerance_override_zero(self):
        seq = WaypointSequencer(three(), position_tolerance=0.0)
        assert settle_at(seq, [0.001, 0.0, 0.0]) is False
        assert seq.update([0.0, 0.0, 0.0], IDENTITY, fingers(0.08), J0) is True

    def test_per_waypoint_position_tolerance(self):
        seq = WaypointSequencer([wp(0.0, position=0.01), wp(1.0, position=0.3)])
        assert settle_at(seq, [0.03, 0.0, 0.0]) is False
        assert seq.update([0.005, 0.0, 0.0], IDENTITY, fingers(0.08), J0) is True
        assert seq.update([1.25, 0.0, 0.0], IDENTITY, fingers(0.08), J0) is True
        assert seq.done


class TestOrientationAndGripperTolerance:
    def test_orientation_ignored_when_unset(self):
        seq = WaypointSequencer([wp(0.0), wp(1.0)])
        assert settle_at(seq, [0.0, 0.0, 0.0], quat=quat_z(math.pi)) is True

    def test_orientation_respected_when_set(self):
        seq = WaypointSequencer([wp(0.0, orientation=0.1), wp(1.0)])
        assert settle_at(seq, [0.0, 0.0, 0.0], quat=quat_z(0.3)) is False
        assert seq.index == 0
        assert seq.update([0.0, 0.0, 0.0], quat_z(0.05), fingers(0.08), J0) is True

    def test_orientation_tolerance_sign_invariant(self):
        seq = WaypointSequencer([wp(0.0, orientation=0.1), wp(1.0)])
        assert settle_at(seq, [0.0, 0.0, 0.0], quat=-quat_z(0.05)) is True

    def test_orientation_against_non_identity_goal(self):
        goal = quat_z(1.0)
        seq = WaypointSequencer([wp(0.0, quat=goal, orientation=0.1), wp(1.0)])
        assert settle_at(seq, [0.0, 0.0, 0.0], quat=IDENTITY) is False
        assert seq.update([0.0, 0.0, 0.0], quat_z(1.05), fingers(0.08), J0) is True

    def test_gripper_ignored_when_unset(self):
        seq = WaypointSequencer([wp(0.0, gripper=0.08), wp(1.0)])
        assert settle_at(seq, [0.0, 0.0, 0.0], grip=0.0) is True

    def test_gripper_respected_when_set(self):
        seq = WaypointSequencer([WP(np.zeros(3), IDENTITY.copy(), 0.0, Tol(gripper=0.01)), wp(1.0)])
        assert settle_at(seq, [0.0, 0.0, 0.0], grip=0.05) is False
        assert seq.index == 0
        assert seq.update([0.0, 0.0, 0.0], IDENTITY, fingers(0.005), J0) is True

    def test_gripper_zero_tolerance_is_set(self):
        # 0.0 is a set tolerance (not "unset"), so any gripper error blocks
        seq = WaypointSequencer([WP(np.zeros(3), IDENTITY.copy(), 0.04, Tol(gripper=0.0)), wp(1.0)])
        assert settle_at(seq, [0.0, 0.0, 0.0], grip=0.041) is False
        assert seq.update([0.0, 0.0, 0.0], IDENTITY, fingers(0.04), J0) is True

    def test_orientation_zero_tolerance_is_set(self):
        seq = WaypointSequencer([wp(0.0, orientation=0.0), wp(1.0)])
        assert settle_at(seq, [0.0, 0.0, 0.0], quat=quat_z(0.01)) is False

    def test_within_tolerance_direct(self):
        w = WP(np.zeros(3), IDENTITY.copy(), 0.08, Tol(orientation=0.2, gripper=0.01))
        seq = WaypointSequencer([w])
        assert seq.within_tolerance(WaypointErrors(0.05, 0.2, 0.01))  # boundaries inclusive
        assert not seq.within_tolerance(WaypointErrors(0.0501, 0.0, 0.0))
        assert not seq.within_tolerance(WaypointErrors(0.0, 0.21, 0.0))
        assert not seq.within_tolerance(WaypointErrors(0.0, 0.0, 0.011))
        other = wp(5.0)
        assert seq.within_tolerance(WaypointErrors(0.0, 3.0, 1.0), other)
        # a NaN error is never within a tolerance; a quantity not checked is ignored, NaN or not
        nan = math.nan
        for errors in ((nan, 0.0, 0.0), (0.0, nan, 0.0), (0.0, 0.0, nan)):
            assert not seq.within_tolerance(WaypointErrors(*errors))
        assert seq.within_tolerance(WaypointErrors(0.0, nan, nan), other)
        assert not seq.within_tolerance(WaypointErrors(nan, 0.0, 0.0), other)


# --------------------------------------------------------------------------- done / loop
class TestDoneAndLoop:
    def test_done_after_last(self):
        seq = WaypointSequencer(three())
        assert settle_at(seq, [0.0, 0.0, 0.0]) is True
        assert seq.update([1.0, 0.0, 0.0], IDENTITY, fingers(0.08), J0) is True
        assert not seq.done
        assert seq.update([2.0, 0.0, 0.0], IDENTITY, fingers(0.08), J0) is True
        assert seq.done
        assert seq.index == 2
        assert seq.current is seq.waypoints[2]
        assert seq.reached == 3 and seq.progress == 1.0

    def test_update_false_once_done(self):
        seq = WaypointSequencer([wp(0.0)])
        assert settle_at(seq, [0.0, 0.0, 0.0]) is True
        assert seq.done
        n_events = len(seq.events)
        for _ in range(5):
            assert seq.update([0.0, 0.0, 0.0], IDENTITY, fingers(0.08), J0) is False
        assert seq.done and seq.index == 0 and len(seq.events) == n_events

    def test_loop_wraps(self):
        seq = WaypointSequencer([wp(0.0), wp(1.0)], loop=True)
        assert settle_at(seq, [0.0, 0.0, 0.0]) is True
        assert seq.update([1.0, 0.0, 0.0], IDENTITY, fingers(0.08), J0) is True
        assert seq.index == 0 and seq.loops == 1 and not seq.done
        assert seq.events[-1].kind == "loop"
        assert seq.events[-1].from_index == 1 and seq.events[-1].to_index == 0

    def test_loop_never_done(self):
        seq = WaypointSequencer([wp(0.0), wp(1.0), wp(2.0)], loop=True)
        seq.update([0.0, 0.0, 0.0], IDENTITY, fingers(0.08), J0)
        for k in range(1, 4):
            for x in (0.0, 1.0, 2.0):
                assert seq.update([x, 0.0, 0.0], IDENTITY, fingers(0.08), J0) is True
                assert not seq.done
            assert seq.loops == k and seq.index == 0
        assert [e.kind for e in seq.events].count("loop") == 3

    def test_single_waypoint_loop(self):
        seq = WaypointSequencer([wp(0.0)], loop=True)
        assert settle_at(seq, [0.0, 0.0, 0.0]) is True
        assert seq.update([0.0, 0.0, 0.0], IDENTITY, fingers(0.08), J0) is True
        assert seq.loops == 2 and not seq.done and seq.index == 0


# --------------------------------------------------------------------------- commands
class TestCommands:
    def test_forward(self):
        seq = WaypointSequencer(three())
        seq.forward()
        assert seq.index == 1 and not seq.done
        seq.forward()
        assert seq.index == 2 and not seq.done
        seq.forward()
        assert seq.index == 2 and seq.done and seq.progress == 1.0
        n = len(seq.events)
        seq.forward()  # already done: nothing more happens
        assert seq.index == 2 and seq.done and len(seq.events) == n
        assert [(e.kind, e.from_index, e.to_index) for e in seq.events] == [
            ("forward", 0, 1), ("forward", 1, 2), ("forward", 2, None)]

    def test_back(self):
        seq = WaypointSequencer(three())
        seq.jump(2)
        seq.back()
        assert seq.index == 1
        seq.back()
        assert seq.index == 0
        seq.back()
        assert seq.index == 0  # stays at the first
        assert seq.events[-1].kind == "back"
        assert (seq.events[-1].from_index, seq.events[-1].to_index) == (0, 0)

    def test_back_clears_done(self):
        seq = WaypointSequencer(three())
        for _ in range(3):
            seq.forward()
        assert seq.done
        seq.back()
        assert not seq.done and seq.index == 1 and seq.reached == 1

    def test_jump(self):
        seq = WaypointSequencer(three())
        seq.jump(2)
        assert seq.index == 2
        seq.jump(0)
        assert seq.index == 0
        e = seq.events[0]
        assert (e.kind, e.from_index, e.to_index) == ("jump", 0, 2)

    def test_jump_negative(self):
        seq = WaypointSequencer(three())
        seq.jump(-1)
        assert seq.index == 2
        seq.jump(-3)
        assert seq.index == 0
        assert seq.events[0].to_index == 2 and seq.events[1].to_index == 0

    @pytest.mark.parametrize("bad", [3, 4, -4, 100, -100])
    def test_jump_out_of_range(self, bad):
        seq = WaypointSequencer(three())
        seq.jump(1)
        with pytest.raises(IndexError):
            seq.jump(bad)
        assert seq.index == 1 and len(seq.events) == 1

    def test_jump_clears_done(self):
        seq = WaypointSequencer([wp(0.0), wp(1.0)])
        seq.forward()
        seq.forward()
        assert seq.done
        seq.jump(1)
        assert not seq.done and seq.index == 1

    def test_restart(self):
        seq = WaypointSequencer([wp(0.0), wp(1.0)], loop=True)
        settle_at(seq, [0.0, 0.0, 0.0])
        seq.update([1.0, 0.0, 0.0], IDENTITY, fingers(0.08), J0)
        seq.forward()
        assert seq.loops == 1 and seq.index == 1
        seq.restart()
        assert seq.index == 0 and seq.loops == 0 and not seq.done
        assert seq.events[-1].kind == "restart"
        assert (seq.events[-1].from_index, seq.events[-1].to_index) == (1, 0)

    def test_restart_clears_done(self):
        seq = WaypointSequencer([wp(0.0)])
        settle_at(seq, [0.0, 0.0, 0.0])
        assert seq.done
        seq.restart()
        assert not seq.done and seq.index == 0 and seq.reached == 0

    def test_restart_clears_settle_memory(self):
        seq = WaypointSequencer(three())
        seq.update([0.0, 0.0, 0.0], IDENTITY, fingers(0.08), J0)
        seq.restart()
        # the next update is again a "first" update: no advance even at the waypoint and still
        assert seq.update([0.0, 0.0, 0.0], IDENTITY, fingers(0.08), J0) is False
        assert seq.update([0.0, 0.0, 0.0], IDENTITY, fingers(0.08), J0) is True

    def test_commands_then_update_advance_from_new_index(self):
        seq = WaypointSequencer(three())
        seq.jump(1)
        # at waypoint 0's position, but waypoint 1 is current: no advance
        assert settle_at(seq, [0.0, 0.0, 0.0]) is False
        assert seq.update([1.0, 0.0, 0.0], IDENTITY, fingers(0.08), J0) is True
        assert seq.index == 2


# --------------------------------------------------------------------------- events
class TestEvents:
    def test_event_log_full_run(self):
        seq = WaypointSequencer(three())
        seq.update([0.0, 0.0, 0.0], IDENTITY, fingers(0.08), J0)  # update 1
        seq.update([0.0, 0.0, 0.0], IDENTITY, fingers(0.08), J0)  # update 2: reached 0
        seq.update([0.5, 0.0, 0.0], IDENTITY, fingers(0.08), J0)  # update 3: outside
        seq.update([1.0, 0.0, 0.0], IDENTITY, fingers(0.08), J0)  # update 4: reached 1
        seq.update([2.0, 0.0, 0.0], IDENTITY, fingers(0.08), J0)  # update 5: reached 2, done
        assert seq.events == [
            SequencerEvent(2, "reached", 0, 1),
            SequencerEvent(4, "reached", 1, 2),
            SequencerEvent(5, "reached", 2, None),
        ]

    def test_event_fields(self):
        seq = WaypointSequencer(three())
        seq.forward()
        e = seq.events[0]
        assert e.update == 0 and e.kind == "forward" and e.from_index == 0 and e.to_index == 1

    def test_command_events_carry_update_count(self):
        seq = WaypointSequencer(three())
        for _ in range(3):
            seq.update([5.0, 0.0, 0.0], IDENTITY, fingers(0.08), J0)
        seq.jump(-1)
        seq.back()
        seq.restart()
        assert [(e.update, e.kind, e.from_index, e.to_index) for e in seq.events] == [
            (3, "jump", 0, 2), (3, "back", 2, 1), (3, "restart", 1, 0)]

    def test_loop_events(self):
        seq = WaypointSequencer([wp(0.0), wp(1.0)], loop=True)
        seq.update([0.0, 0.0, 0.0], IDENTITY, fingers(0.08), J0)
        seq.update([0.0, 0.0, 0.0], IDENTITY, fingers(0.08), J0)
        seq.update([1.0, 0.0, 0.0], IDENTITY, fingers(0.08), J0)
        assert [(e.update, e.kind, e.from_index, e.to_index) for e in seq.events] == [
            (2, "reached", 0, 1), (3, "loop", 1, 0)]


# --------------------------------------------------------------------------- progress
class TestProgress:
    def test_progress_through_run(self):
        seq = WaypointSequencer([wp(0.0), wp(1.0), wp(2.0), wp(3.0)])
        assert (seq.reached, seq.progress) == (0, 0.0)
        settle_at(seq, [0.0, 0.0, 0.0])
        assert (seq.reached, seq.progress) == (1, 0.25)
        seq.update([1.0, 0.0, 0.0], IDENTITY, fingers(0.08), J0)
        assert (seq.reached, seq.progress) == (2, 0.5)
        seq.update([2.0, 0.0, 0.0], IDENTITY, fingers(0.08), J0)
        assert (seq.reached, seq.progress) == (3, 0.75)
        assert not seq.done
        seq.update([3.0, 0.0, 0.0], IDENTITY, fingers(0.08), J0)
        assert (seq.reached, seq.progress) == (4, 1.0)
        assert seq.done

    def test_progress_resets_on_loop(self):
        seq = WaypointSequencer([wp(0.0), wp(1.0)], loop=True)
        settle_at(seq, [0.0, 0.0, 0.0])
        assert seq.progress == 0.5
        seq.update([1.0, 0.0, 0.0], IDENTITY, fingers(0.08), J0)
        assert seq.progress == 0.0 and seq.reached == 0

    def test_progress_in_unit_interval(self):
        rng = np.random.default_rng(0)
        seq = WaypointSequencer(three())
        for _ in range(100):
            getattr(seq, rng.choice(["forward", "back", "restart"]))()
            assert 0.0 <= seq.progress <= 1.0
            assert 0 <= seq.index < len(seq)


# --------------------------------------------------------------------------- errors
class TestErrors:
    def test_errors_values(self):
        w = WP(np.array([1.0, 2.0, 3.0]), quat_z(0.0), 0.06, Tol())
        seq = WaypointSequencer([w])
        e = seq.errors([1.3, 2.4, 3.0], quat_z(0.5), fingers(0.02))
        assert isinstance(e, WaypointErrors)
        assert e.position == pytest.approx(0.5)
        assert e.orientation == pytest.approx(0.5)
        assert e.gripper == pytest.approx(0.04)

    def test_errors_orientation_sign_invariant(self):
        seq = WaypointSequencer([wp(0.0, quat=quat_z(0.2))])
        a = seq.errors([0.0, 0.0, 0.0], quat_z(0.9), fingers(0.08)).orientation
        b = seq.errors([0.0, 0.0, 0.0], -quat_z(0.9), fingers(0.08)).orientation
        assert a == pytest.approx(0.7) and b == pytest.approx(0.7)
        assert seq.errors([0.0, 0.0, 0.0], -quat_z(0.2), fingers(0.08)).orientation == pytest.approx(0.0, abs=1e-7)

    def test_errors_orientation_in_zero_pi(self):
        seq = WaypointSequencer([wp(0.0)])
        # 270 degrees one way is 90 degrees the other
        assert seq.errors([0, 0, 0], quat_z(1.5 * math.pi), fingers(0.08)).orientation == pytest.approx(math.pi / 2)
        assert seq.errors([0, 0, 0], [0.0, 1.0, 0.0, 0.0], fingers(0.08)).orientation == pytest.approx(math.pi)

    def test_errors_unnormalised_quat(self):
        seq = WaypointSequencer([wp(0.0)])
        assert seq.errors([0, 0, 0], 3.0 * quat_z(0.4), fingers(0.08)).orientation == pytest.approx(0.4)

    def test_errors_gripper_symmetric(self):
        seq = WaypointSequencer([wp(0.0, gripper=0.04)])
        assert seq.errors([0, 0, 0], IDENTITY, fingers(0.0)).gripper == pytest.approx(0.04)
        assert seq.errors([0, 0, 0], IDENTITY, fingers(0.08)).gripper == pytest.approx(0.04)

    def test_errors_for_other_waypoint(self):
        seq = WaypointSequencer(three())
        e = seq.errors([0.0, 0.0, 0.0], IDENTITY, fingers(0.08), seq.waypoints[2])
        assert e.position == pytest.approx(2.0)
        assert seq.errors([0.0, 0.0, 0.0], IDENTITY, fingers(0.08)).position == pytest.approx(0.0)

    def test_errors_follow_current(self):
        seq = WaypointSequencer(three())
        seq.forward()
        assert seq.errors([0.0, 0.0, 0.0], IDENTITY, fingers(0.08)).position == pytest.approx(1.0)

    def test_errors_gripper_is_the_reward_gripper_error(self):
        seq = WaypointSequencer([wp(0.0, gripper=0.08)])
        for q in ([0.04, -0.02], [0.03, 0.0], [0.0, -0.04]):  # asymmetric fingers count both deviations
            e = seq.errors([0, 0, 0], IDENTITY, np.array(q))
            assert e.gripper == pytest.approx(gripper_error(np.array(q), 0.08))
            assert isinstance(e.gripper, float) and isinstance(e.orientation, float)


class TestEdgeCases:
    def test_nan_position_never_reached(self):
        seq = WaypointSequencer(three())
        seq.update([0.0, 0.0, 0.0], IDENTITY, fingers(0.08), J0)
        assert not seq.update([math.nan] * 3, IDENTITY, fingers(0.08), J0)
        assert seq.index == 0

    def test_forward_on_last_waypoint_wraps_in_loop_mode(self):
        seq = WaypointSequencer(three(), loop=True)
        seq.jump(-1)
        seq.forward()
        assert seq.index == 0 and seq.loops == 1 and not seq.done
        assert seq.events[-1].kind == "loop"


def test_tolerances_are_those_within_tolerance_checks_inf_where_unchecked():
    seq = WaypointSequencer([wp(0.1, orientation=0.2), WP(np.array([0.2, 0.0, 0.0]), tolerance=Tol(gripper=0.045))])
    assert seq.tolerances() == (0.05, 0.2, math.inf)
    assert seq.tolerances(seq.waypoints[1]) == (0.05, math.inf, 0.045)
    override = WaypointSequencer([wp(0.1, position=0.03)], position_tolerance=0.01)
    assert override.tolerances() == (0.01, math.inf, math.inf)
    # the bounds it returns are the checks' edges: inside on them, outside just past
    pos, ori, _ = seq.tolerances()
    assert seq.within_tolerance(WaypointErrors(pos, ori, 1.0))
    assert not seq.within_tolerance(WaypointErrors(pos + 1e-9, ori, 1.0))
    assert not seq.within_tolerance(WaypointErrors(pos, ori + 1e-9, 1.0))
