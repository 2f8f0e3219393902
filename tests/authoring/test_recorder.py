""":class:`at_suite.authoring.recorder.TemplateRecorder`: waypoints recorded by moving the arm, saved as a
template that resolves to the same base-frame targets; ``at-suite record`` refuses without a display."""

from __future__ import annotations

import json

import numpy as np
import pytest
import robosuite

import at_suite.envs  # noqa: F401  (registers the envs)
from at_suite import geometry as geo
from at_suite.authoring.recorder import BASE_FRAME, EMPTY_GRIP, HOLD_TOLERANCE, RecorderError, TemplateRecorder
from at_suite.cli import main
from at_suite.templates import Pose, load

DOWN = (np.pi, 0.0, np.pi / 2)  # the builtin grasp orientation in the handle frame
KWARGS = {"has_renderer": False, "has_offscreen_renderer": False, "use_camera_obs": False, "horizon": 5000}


@pytest.fixture(scope="module")
def valve():
    env = robosuite.make("BallValve", **KWARGS)
    yield env
    env.close()


@pytest.fixture
def env(valve):
    valve.reset(seed=3)
    return valve


def _close(a, b, tol=1e-9) -> None:
    assert a.label == b.label and a.gripper == b.gripper and a.gripper_closed == b.gripper_closed
    assert a.tolerance == b.tolerance
    assert np.max(np.abs(a.position - b.position)) <= tol
    assert np.max(np.abs(a.quat - b.quat)) <= tol


def test_round_trip_gives_the_same_base_frame_targets(env, tmp_path):
    rec = TemplateRecorder(env, frame="handle", action="my_grasp", description="recorded grasp",
                           success={"handle_angle": {"min": 0.0}})
    q = env.sim.data.qpos[env.arm_qpos_indexes].copy() + np.array([0.1, 0, 0, 0, 0, 0, 0.0])
    rec.move_joints(q)
    assert np.max(np.abs(env.sim.data.qpos[env.arm_qpos_indexes] - q)) < 0.05
    rec.add("joints")
    rec.move_to(Pose((0.1, 0.0, 0.1), rpy=DOWN))
    rec.add("above", position_tolerance=0.03)
    rec.move_to(Pose((0.1, 0.0, 0.01), rpy=DOWN))
    rec.add("grasp", gripper="closed", gripper_tolerance=0.035, orientation_tolerance=0.2)
    assert rec.gripper == "closed"
    path = rec.save(tmp_path / "my_valve.json")

    loaded = load(path)
    assert loaded.object_names == env.template.object_names and loaded.anchor == env.template.anchor
    assert loaded.action_names == env.template.action_names + ("my_grasp",)
    action = loaded.action("my_grasp")
    assert [w.label for w in action.waypoints_spec] == ["joints", "above", "grasp"]
    assert [w.gripper for w in action.waypoints_spec] == ["open", "open", "closed"]
    assert action.description == "recorded grasp"
    assert json.loads(path.read_text())["actions"]["my_grasp"]["success"] == {"handle_angle": {"min": 0.0}}
    targets = action.waypoints(rec.base_T_root)
    assert len(targets) == 3
    for a, b in zip(targets, rec.targets()):
        _close(a, b)
    # the env resolves the saved file at its anchor to the same targets
    replay = robosuite.make("BallValve", template=str(path), action="my_grasp", **KWARGS)
    try:
        replay.reset(seed=3)
        for a, b in zip(replay.targets, rec.targets()):
            _close(a, b)
    finally:
        replay.close()


def test_closing_on_the_handle_records_the_grip_it_leaves_within_a_tolerance(env):
    rec = TemplateRecorder(env, frame="handle")
    rec.move_to(Pose((0.1, 0.0, 0.1), rpy=DOWN))
    assert rec.close() == "closed"  # on nothing: the fingers close fully
    rec.grip("open")
    rec.move_to(Pose((0.1, 0.0, 0.003), rpy=DOWN))  # the builtin grasp point
    held = rec.close()
    assert isinstance(held, float) and EMPTY_GRIP < held < 0.04  # the handle stops the fingers
    assert held == pytest.approx(env.gripper_opening(), abs=1e-4)
    wp = rec.add("hold").waypoint
    assert wp.gripper == held and wp.gripper_closed and wp.tolerance.gripper == HOLD_TOLERANCE
    assert rec.add("own", gripper_tolerance=0.02).waypoint.tolerance.gripper == 0.02
    rec.grip("open")  # let go: the hold's tolerance ends with it
    assert rec.add("released").waypoint.tolerance is None


def test_move_to_reaches_the_pose_in_the_frame(env):
    rec = TemplateRecorder(env, frame="handle", position_tolerance=0.004)
    goal = Pose((0.08, 0.02, 0.09), rpy=DOWN)
    steps = rec.move_to(goal)
    assert 0 < steps <= rec.max_steps
    T = rec.eef_pose()
    assert np.linalg.norm(geo.pose_position(T) - np.array(goal.xyz)) < 0.004
    assert geo.angle_between(T[:3, :3], goal.matrix[:3, :3]) < 0.05
    # the same pose in the base frame
    rec.move_to(rec.base_T_frame @ goal.matrix, frame=BASE_FRAME)
    assert np.linalg.norm(geo.pose_position(rec.eef_pose()) - np.array(goal.xyz)) < 0.004


def test_add_before_any_motion_records_the_reset_pose(env, tmp_path):
    rec = TemplateRecorder(env, frame="valve_body", keep_actions=False)
    wp = rec.add("start")
    pos, rot = env.eef_pose()
    assert np.max(np.abs(wp.target.position - pos)) <= 1e-9
    assert geo.angle_between(wp.target.rotation, rot) <= 1e-9
    assert wp.waypoint.frame == "valve_body" and wp.waypoint.gripper == "open" and wp.waypoint.tolerance is None
    loaded = load(rec.save(tmp_path / "start.json"))
    assert loaded.action_names == ("recorded",)
    _close(loaded.action("recorded").waypoints(rec.base_T_root)[0], wp.target)


def test_gymnasium_wrapped_env(tmp_path):
    from at_suite.envs.gymnasium_env import make_gymnasium_env

    genv = make_gymnasium_env("BallValve", horizon=5000)
    try:
        genv.reset(seed=1)
        rec = TemplateRecorder(genv, frame="handle")
        assert rec.env is genv.unwrapped.robosuite_env
        rec.add("here")
        assert load(rec.save(tmp_path / "g.json")).action("recorded").waypoints_spec[0].label == "here"
    finally:
        genv.close()


def test_unknown_frame(env):
    with pytest.raises(RecorderError, match=r"frame: 'lever' is not an object of template 'ball_valve'; "
                                            r"its objects: valve_body, handle"):
        TemplateRecorder(env, frame="lever")
    rec = TemplateRecorder(env, frame="handle")
    with pytest.raises(RecorderError, match=r"frame: 'table' is neither 'base' nor an object"):
        rec.move_to(Pose((0, 0, 0.1)), frame="table")


def test_save_to_a_bad_path(env, tmp_path):
    rec = TemplateRecorder(env, frame="handle")
    with pytest.raises(RecorderError, match=r"add: no waypoint recorded yet"):
        rec.save(tmp_path / "empty.json")
    rec.add("start")
    bad = tmp_path / "missing_dir" / "t.json"
    with pytest.raises(RecorderError, match=r"save: cannot write .*missing_dir/t\.json: No such file or directory"):
        rec.save(bad)
    assert not bad.exists()


def test_other_errors(env):
    with pytest.raises(RecorderError, match=r"action: 'grasp_turn' is already an action of template 'ball_valve'"):
        TemplateRecorder(env, frame="handle", action="grasp_turn")
    with pytest.raises(RecorderError, match=r"env: expected an at_suite arm env with a template, got object"):
        TemplateRecorder(object(), frame="handle")
    with pytest.raises(RecorderError, match=r"max_steps: expected an integer >= 1, got 0"):
        TemplateRecorder(env, frame="handle", max_steps=0)
    with pytest.raises(RecorderError, match=r"position_tolerance: expected a finite number > 0, got 'x'"):
        TemplateRecorder(env, frame="handle", position_tolerance="x")
    rec = TemplateRecorder(env, frame="handle", max_steps=2)
    with pytest.raises(RecorderError, match=r"move_to: the pose was not reached in 2 steps \(position error"):
        rec.move_to(Pose((0.1, 0.0, 0.2), rpy=DOWN))
    with pytest.raises(RecorderError, match=r"q: expected 7 finite joint positions, got \(3,\)"):
        rec.move_joints([0.0, 0.0, 0.0])
    with pytest.raises(RecorderError, match=r"q: joint 3 at 1\.0000 rad is outside its limits"):
        rec.move_joints([0.0, 0.0, 0.0, 1.0, 0.0, 1.0, 0.0])
    with pytest.raises(RecorderError, match=r"gripper: expected 'open', 'closed' or an opening in \[0, 0\.2\] m, got 'half'"):
        rec.add("x", gripper="half")
    with pytest.raises(RecorderError, match=r"gripper: .* got 0\.5"):
        rec.move_to(Pose((0.1, 0.0, 0.1), rpy=DOWN), gripper=0.5)
    assert not rec.waypoints
    with pytest.raises(RecorderError, match=r"pose: expected a finite 4x4 transform, got shape \(3,\)"):
        rec.move_to([1.0, 2.0, 3.0])


def test_record_refuses_without_a_display(monkeypatch, tmp_path, capsys):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    rc = main(["record", "BallValve", "--frame", "handle", "--out", str(tmp_path / "t.json")])
    assert rc == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["at-suite record: no display (DISPLAY is not set): teleoperation needs a window; headless, "
                   "record from Python with at_suite.authoring.recorder.TemplateRecorder"]
    assert not (tmp_path / "t.json").exists()


def test_a_bad_success_is_refused_at_save(env, tmp_path):
    from at_suite.templates import TemplateError

    rec = TemplateRecorder(env, frame="handle", success={"hinge_angle": {"min": 0.2}})
    rec.add("start")
    with pytest.raises(TemplateError, match=r"actions\.recorded\.success.*hinge_angle"):
        rec.save(tmp_path / "t.json")
    assert not (tmp_path / "t.json").exists()


def _live_valve() -> dict:
    """ball_valve.json with ``handle_live``: the handle's frame, bound to valve_handle and tracking it."""
    from at_suite.templates import dump

    d = dump(load("ball_valve"))
    handle = next(o for o in d["objects"] if o["name"] == "handle")
    d["objects"].append({"name": "handle_live", "parent": "valve_body", "origin": handle["origin"],
                         "body": "valve_handle", "track": True})
    return d


def _turn_handle(env, angle: float) -> None:
    env.sim.data.qpos[env.sim.model.get_joint_qpos_addr(env.valve.hinge_joint)] = angle
    env.sim.forward()


def test_a_tracked_frame_follows_its_body_and_the_saved_waypoint_follows_it_in_the_env(tmp_path):
    """Recorded on a handle turned by 0.6 rad, a waypoint in the tracked handle frame is stored relative to the
    turned handle: the env, its handle turned as far, puts the waypoint's target where the end effector was."""
    live = robosuite.make("BallValve", template=_live_valve(), **KWARGS)
    try:
        live.reset(seed=3)
        rec = TemplateRecorder(live, frame="handle_live", action="on_turned", keep_actions=False)
        still = TemplateRecorder(live, frame="handle", action="on_turned", keep_actions=False)
        at_start = rec.base_T_frame
        np.testing.assert_allclose(at_start, still.base_T_frame, atol=1e-12)
        _turn_handle(live, 0.6)
        assert geo.angle_between(rec.base_T_frame[:3, :3], at_start[:3, :3]) == pytest.approx(0.6, abs=1e-6)
        np.testing.assert_allclose(still.base_T_frame, at_start, atol=1e-12)  # untracked: where it was
        base_T_ee = rec.eef_pose(BASE_FRAME)
        wp = rec.add("on the turned handle")
        np.testing.assert_allclose(rec.base_T_frame @ wp.waypoint.origin.matrix, base_T_ee, atol=1e-9)
        path = rec.save(tmp_path / "live.json")
        with pytest.raises(RecorderError, match=r"env: template 'ball_valve' has tracked frames \(handle_live\), "
                                                r"which follow their bodies from where they are at reset, and the "
                                                r"env has taken 1 steps since its reset; start the recorder right "
                                                r"after reset\(\)"):
            live.step(np.zeros(live.action_dim))
            TemplateRecorder(live, frame="handle")
    finally:
        live.close()
    replay = robosuite.make("BallValve", template=str(path), action="on_turned", **KWARGS)
    try:
        replay.reset(seed=3)
        _close(replay.targets[0], wp.target)  # at reset, the handle at 0: the target at the frames at start
        _turn_handle(replay, 0.6)
        assert replay.update_tracked_targets()
        np.testing.assert_allclose(replay.targets[0].pose, base_T_ee, atol=1e-9)
    finally:
        replay.close()


def test_teleop_keys_move_grip_and_add_then_closing_saves(env, tmp_path, monkeypatch):
    """The teleop loop, driven by a stand-in for ``mujoco.viewer``'s window: the keys it would pass to
    the key callback move the hand, toggle the gripper and add waypoints; closing the window saves."""
    import mujoco.viewer

    from at_suite.authoring import recorder as recorder_module

    keys = [ord("U"), ord("U"), 257, ord("G"), ord("I"), 257]

    class Window:
        def __init__(self, model, data, key_callback):
            self.key_callback, self.syncs = key_callback, 0

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            return False

        def is_running(self):
            if self.syncs < len(keys):
                self.key_callback(keys[self.syncs])
            return self.syncs <= len(keys)

        def sync(self):
            self.syncs += 1

    monkeypatch.setenv("DISPLAY", ":0")
    monkeypatch.setattr(mujoco.viewer, "launch_passive", lambda m, d, key_callback: Window(m, d, key_callback))
    rec = TemplateRecorder(env, frame="valve_body")
    start = rec.eef_pose(BASE_FRAME)[:3, 3].copy()
    gripper = rec.gripper
    path = recorder_module.teleop(rec, tmp_path / "teleop.json", step=0.02)
    assert path == tmp_path / "teleop.json" and path.is_file()
    assert [wp.waypoint.label for wp in rec.waypoints] == ["#0", "#1"]
    first, second = (geo.pose_position(rec.base_T_frame @ wp.waypoint.origin.matrix) for wp in rec.waypoints)
    np.testing.assert_allclose(first - start, [0.0, 0.0, 0.04], atol=0.005)  # U twice: 2 x 2 cm up (base z)
    np.testing.assert_allclose(second - first, [0.02, 0.0, 0.0], atol=0.005)  # I: 2 cm along base x
    assert rec.waypoints[0].waypoint.gripper == gripper and rec.waypoints[1].waypoint.gripper != gripper  # G
    assert [w.label for w in load(path).action("recorded").waypoints_spec] == ["#0", "#1"]
