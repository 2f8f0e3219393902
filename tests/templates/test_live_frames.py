"""Live frames: template objects bound to a simulation body (``body``) and following it (``track``): parsing
and every load error, the body checks when the env builds its model and at reset (an unknown body, a
frame that disagrees with its body), and a waypoint on the turning valve handle following it."""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest
import robosuite

from at_suite import geometry as geo
from at_suite.cli import main
from at_suite.envs import EnvConfigError
from at_suite.envs.manipulation.template_action import (DEFAULT_BODY_TOLERANCE, BodyBindingError, BodyPoseError,
                                                        body_pose_error)
from at_suite.errors import ATSuiteError, ConfigError
from at_suite.sequencer import WaypointSequencer
from at_suite.templates import TemplateObject, TemplateValidationError, dump, from_dict, load
from at_suite.templates.loader import dumps, loads

NO_DISPLAY = {"has_renderer": False, "has_offscreen_renderer": False, "use_camera_obs": False}
HANDLE = {"xyz": [0, 0, 0.125], "rpy": [0, 0, 0]}


def _valve(**handle) -> dict:
    """ball_valve.json as a dict, its ``handle`` object given ``handle``'s keys (``origin``, ``body``, ...)."""
    d = copy.deepcopy(dump(load("ball_valve")))
    d["objects"][1].update(handle)
    return d


def _live_valve() -> dict:
    """ball_valve.json with ``handle`` bound to valve_handle (untracked) and ``handle_live``, the same frame,
    tracking it; grasp_turn's first waypoint ("above handle") is in handle_live's frame."""
    d = _valve(body="valve_handle")
    d["objects"].append({"name": "handle_live", "parent": "valve_body", "origin": HANDLE, "body": "valve_handle",
                         "track": True})
    d["objects"].append({"name": "handle_live_tip", "parent": "handle_live", "origin": {"xyz": [0.1, 0, 0],
                                                                                         "rpy": [0, 0, 0]}})
    d["actions"]["grasp_turn"]["waypoints"][0]["frame"] = "handle_live"
    return d


def _errors(d: dict) -> list[str]:
    with pytest.raises(TemplateValidationError) as info:
        from_dict(d)
    return [str(e) for e in info.value.errors]


# -- parsing ------------------------------------------------------------------------------------

def test_body_and_track_are_parsed_and_round_trip():
    t = from_dict(_live_valve())
    assert t.object("handle").body == "valve_handle" and t.object("handle").track is False
    assert t.object("handle_live").body == "valve_handle" and t.object("handle_live").track is True
    assert t.object("valve_body").body is None and t.object("valve_body").track is False
    assert [o.name for o in t.bound_objects] == ["handle", "handle_live"]
    assert t.tracked_objects == ("handle_live",)
    assert t.tracking_object("handle_live") == "handle_live"
    assert t.tracking_object("handle_live_tip") == "handle_live"  # a frame below a tracked one moves with it
    assert t.tracking_object("handle") is None and t.tracking_object("valve_body") is None
    d = dump(t)
    assert d["objects"][1]["body"] == "valve_handle" and "track" not in d["objects"][1]
    assert d["objects"][2]["track"] is True
    assert "body" not in d["objects"][0] and "track" not in d["objects"][0]
    assert loads(dumps(t)) == t


def test_the_anchor_itself_may_be_a_body():
    d = _valve()
    d["objects"][0]["body"] = "valve_main"
    d["objects"][0]["track"] = True
    t = from_dict(d)
    assert t.tracked_objects == ("valve_body",) and t.tracking_object("handle") == "valve_body"


def test_track_without_a_body_names_the_field():
    assert _errors(_valve(track=True)) == [
        "objects[1].track: object 'handle' tracks no body: give 'body' (the simulation body to follow, the anchor "
        "or another body of the scene)"]


def test_bad_body_and_track_values_name_the_field():
    assert _errors(_valve(body="", track="yes")) == ["objects[1].body: must not be empty",
                                                     "objects[1].track: expected a boolean, got string \"yes\""]
    assert _errors(_valve(body=3)) == ["objects[1].body: expected a string, got integer 3"]


def test_a_runtime_object_cannot_be_bound():
    assert _errors(_valve(origin="runtime", body="valve_handle")) == [
        "objects[1].body: object 'handle' is a runtime object (its pose comes from the env): it cannot also be "
        "bound to a body"]


def test_the_model_refuses_what_the_loader_refuses():
    with pytest.raises(ValueError, match="^object 'h': track needs a body to follow$"):
        TemplateObject("h", track=True)
    with pytest.raises(ValueError, match="^object 'h': a runtime object cannot be bound to a body$"):
        TemplateObject("h", runtime=True, body="valve_handle")


def test_the_sequencer_takes_moved_waypoints_of_the_same_number():
    targets = load("ball_valve").action("grasp_turn").waypoints()
    seq = WaypointSequencer(targets)
    seq.jump(2)
    moved = load("ball_valve").action("grasp_turn").waypoints(geo.make_pose([0.1, 0, 0], [1, 0, 0, 0]))
    seq.set_waypoints(moved)
    assert seq.index == 2 and seq.current == moved[2]
    with pytest.raises(ConfigError, match=r"^waypoints: expected 8 waypoints, got 7$"):
        seq.set_waypoints(moved[:7])


def test_body_pose_error_is_distance_and_angle():
    a = np.eye(4)
    b = geo.make_pose([0, 0.3, 0.4], geo.rpy_to_quat([0, 0, 0.25]))
    distance, angle = body_pose_error(a, b)
    assert distance == pytest.approx(0.5) and angle == pytest.approx(0.25)
    assert DEFAULT_BODY_TOLERANCE == (0.01, pytest.approx(np.deg2rad(3)))


# -- the env's checks -----------------------------------------------------------------------------

@pytest.mark.slow
def test_a_body_missing_from_the_scene_names_the_object_and_the_body():
    with pytest.raises(BodyBindingError) as info:
        robosuite.make("BallValve", template=_valve(body="valve_knob"), **NO_DISPLAY)
    e = info.value
    assert isinstance(e, EnvConfigError) and isinstance(e, ATSuiteError)
    assert str(e) == ("template: object 'handle' of template 'ball_valve' is bound to body 'valve_knob', not a "
                      "body of BallValve; its objects' bodies: valve_main, valve_handle")
    assert (e.object_name, e.body, e.template, e.env_name) == ("handle", "valve_knob", "ball_valve", "BallValve")


@pytest.mark.slow
def test_a_handle_frame_moved_30_cm_up_disagrees_with_its_body(tmp_path, capsys):
    moved = _valve(body="valve_handle", origin={"xyz": [0, 0, 0.425], "rpy": [0, 0, 0]})
    message = ("template: object 'handle' of template 'ball_valve' and its body 'valve_handle' disagree at reset: "
               "the body is 30.0 cm and 0.0 deg from the object's frame (tolerance 1 cm, 3 deg); fix the object's "
               "origin or its body")
    with pytest.raises(BodyPoseError) as info:
        robosuite.make("BallValve", template=moved, **NO_DISPLAY)
    e = info.value
    assert str(e) == message and isinstance(e, EnvConfigError)
    assert (e.object_name, e.body) == ("handle", "valve_handle") and e.distance == pytest.approx(0.3)
    f = tmp_path / "moved.json"
    f.write_text(json.dumps(moved))
    assert main(["run", str(f), "--policy", "servo", "--episodes", "1", "--quiet"]) == 2
    assert capsys.readouterr().err.strip().splitlines() == [f"at-suite run: {message}"]


@pytest.mark.slow
def test_the_tolerance_is_an_argument_and_a_turned_frame_is_caught():
    turned = _valve(body="valve_handle", origin={"xyz": [0, 0, 0.125], "rpy": [0, 0, 0.2]})
    with pytest.raises(BodyPoseError, match=r"the body is 0\.0 cm and 11\.5 deg from the object's frame"):
        robosuite.make("BallValve", template=turned, **NO_DISPLAY)
    env = robosuite.make("BallValve", template=turned, body_tolerance=(0.01, 0.25), **NO_DISPLAY)
    env.close()
    with pytest.raises(EnvConfigError, match=r"^body_tolerance: expected finite \(position m >= 0, angle rad >= 0\), "
                                             r"got \(0\.01, -1\.0\)$"):
        robosuite.make("BallValve", template=turned, body_tolerance=(0.01, -1.0), **NO_DISPLAY)


# -- tracking ------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def live_env():
    env = robosuite.make("BallValve", template=_live_valve(), action="grasp_turn", **NO_DISPLAY)
    yield env
    env.close()


def _turn_handle(env, angle: float) -> None:
    env.sim.data.qpos[env._hinge_qpos] = angle
    env.sim.forward()


@pytest.mark.slow
def test_a_waypoint_on_the_turning_handle_follows_it(live_env):
    env = live_env
    env.reset()
    wp = env.template.action("grasp_turn").waypoints_spec[0].origin.matrix
    tracked0, untracked0 = env.targets[0].position.copy(), env.targets[1].position.copy()
    base_T_handle = env.base_T_world @ env.body_pose("valve_handle")
    np.testing.assert_allclose(env.targets[0].pose, base_T_handle @ wp, atol=1e-9)
    assert env.update_tracked_targets() is False  # nothing moved
    _turn_handle(env, 0.6)
    assert env.update_tracked_targets() is True
    base_T_handle = env.base_T_world @ env.body_pose("valve_handle")
    np.testing.assert_allclose(env.targets[0].pose, base_T_handle @ wp, atol=1e-9)
    assert np.linalg.norm(env.targets[0].position - tracked0) > 0.05  # 0.6 rad at 0.1 m from the hinge
    np.testing.assert_array_equal(env.targets[1].position, untracked0)  # the untracked frame stays
    assert env.sequencer.current == env.targets[0]
    # every control step: the handle turned further, the step's reward and the observation use the moved target
    _turn_handle(env, 1.0)
    _, _, _, info = env.step(np.zeros(env.action_dim))
    assert env.handle_angle == pytest.approx(1.0, abs=1e-3)
    base_T_handle = env.base_T_world @ env.body_pose("valve_handle")
    np.testing.assert_allclose(env.sequencer.current.pose, base_T_handle @ wp, atol=1e-9)
    pos, _ = env.eef_pose()
    assert info["position_error"] == pytest.approx(np.linalg.norm(env.sequencer.current.position - pos), abs=1e-9)
    np.testing.assert_array_equal(env.targets[1].position, untracked0)


@pytest.mark.slow
def test_without_tracked_frames_the_targets_stay_at_reset():
    env = robosuite.make("BallValve", **NO_DISPLAY)
    try:
        env.reset()
        before = [t.position.copy() for t in env.targets]
        _turn_handle(env, 0.6)
        assert env.update_tracked_targets() is False
        env.step(np.zeros(env.action_dim))
        for t, b in zip(env.targets, before):
            np.testing.assert_array_equal(t.position, b)
    finally:
        env.close()


@pytest.mark.slow
def test_the_servo_returns_above_the_turned_handle_through_a_tracked_frame():
    """grasp_turn, then one more waypoint in handle_live's frame: above the lever as it is now, turned 100 deg."""
    from at_suite.agents.servo import ServoPolicy
    from at_suite.envs import OBS_KEY

    d = _live_valve()
    waypoints = d["actions"]["grasp_turn"]["waypoints"]
    waypoints.append({**copy.deepcopy(waypoints[0]), "label": "above the turned handle"})
    env = robosuite.make("BallValve", template=d, action="grasp_turn", horizon=300, **NO_DISPLAY)
    try:
        obs = env.reset(seed=0)
        at_reset = env.targets[-1].position.copy()
        policy = ServoPolicy(env.observation_spec_flat)
        for _ in range(300):
            obs, _, _, info = env.step(policy.action(obs[OBS_KEY]))
            if env.sequencer.done:
                break
        assert env.sequencer.done and info["is_success"]
        assert env.handle_angle > np.deg2rad(90)
        wp = env.template.action("grasp_turn").waypoints_spec[-1].origin.matrix
        now = (env.base_T_world @ env.body_pose("valve_handle") @ wp)[:3, 3]
        np.testing.assert_allclose(env.targets[-1].position, now, atol=1e-9)
        assert np.linalg.norm(now - at_reset) > 0.1  # the lever's end swept about 0.15 m
        assert np.linalg.norm(env.eef_pose()[0] - now) <= 0.03  # reached, within its tolerance
    finally:
        env.close()
