"""``at-suite show --scene ENV`` and :mod:`at_suite.authoring.scene`: the frames a template author works with."""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from at_suite import geometry as geo
from at_suite.authoring import scene
from at_suite.cli import main
from at_suite.envs.manipulation.template_action import object_bodies

ANCHORS = {
    "BallValve": ("valve_main", "valve_handle"),
    "Push": ("disc_main",),
    "WaypointDoor": ("Door_main", "Door_frame", "Door_door", "Door_latch"),
    "WaypointReach": (),
}
SITES = {"BallValve": ("valve_handle_tip", "valve_grasp_point"), "Push": (), "WaypointDoor": ("Door_handle",),
         "WaypointReach": ()}


def _one_error_line(capsys) -> str:
    captured = capsys.readouterr()
    err = captured.err.strip().splitlines()
    assert len(err) == 1, err
    return err[0]


def _check_pose(pose: scene.FramePose) -> None:
    R = pose.rotation
    assert np.allclose([np.linalg.norm(a) for a in pose.axes], 1.0, atol=1e-9)
    assert np.allclose(R.T @ R, np.eye(3), atol=1e-9) and np.linalg.det(R) == pytest.approx(1.0)
    assert np.allclose(geo.quat_to_mat(pose.quat_wxyz), R, atol=1e-9)


def test_the_anchor_rule_is_the_task_objects_bodies():
    root = ET.fromstring('<body name="thing_main"><body name="thing_lid"/><geom name="g"/></body>')
    other = ET.fromstring('<body name="knob_main"/>')
    model = SimpleNamespace(mujoco_objects=[SimpleNamespace(get_obj=lambda: root),
                                            SimpleNamespace(get_obj=lambda: other)])
    assert object_bodies(model) == ("thing_main", "thing_lid", "knob_main")


def test_arm_envs_are_the_scenes():
    assert scene.arm_envs() == ("BallValve", "Push", "SequentialReach", "WaypointDoor", "WaypointReach")


@pytest.fixture(scope="module", params=sorted(ANCHORS))
def env_and_scene(request):
    env = scene.make_scene_env(request.param, seed=0)
    yield env, scene.scene_frames(env, seed=0)
    env.close()


def test_each_scene_lists_its_anchors_with_unit_axes(env_and_scene):
    env, s = env_and_scene
    assert tuple(a.name for a in s.anchors) == ANCHORS[s.env]
    assert tuple(x.name for x in s.sites) == SITES[s.env]
    assert not {"table", "robot0_base", "world"} & {a.name for a in s.anchors}
    if s.template_anchor is not None:
        assert s.template_anchor in ANCHORS[s.env]
    for f in (*s.anchors, *s.sites):
        _check_pose(f.base)
        _check_pose(f.world)
        # one pose in two frames: world = world_T_base @ base
        assert np.allclose(s.base_in_world.matrix @ f.base.matrix, f.world.matrix, atol=1e-9)
    for a in s.anchors:  # the env's own reading of the body
        assert np.allclose(env.body_pose(a.name), a.world.matrix, atol=1e-12)
    ee = s.end_effector
    assert ee.site == "gripper0_right_grip_site" and (ee.approach_axis, ee.closing_axis) == ("+z", "x")
    _check_pose(ee.base)
    pos, rot = env.eef_pose()
    assert np.allclose(ee.base.position, pos) and np.allclose(ee.base.rotation, rot)


def test_joints_and_parents_say_what_moves(env_and_scene):
    _, s = env_and_scene
    if s.env == "BallValve":
        handle = s.anchor("valve_handle")
        assert handle.parent == "valve_main" and handle.joints == (("valve_hinge", "hinge"),)
        assert s.anchor("valve_main").parent is None and s.anchor("valve_main").joints == ()
        # the lever's body sits 0.125 m above the valve body's origin, along its z
        rel = geo.invert(s.anchor("valve_main").world.matrix) @ handle.world.matrix
        assert np.allclose(rel[:3, 3], [0.0, 0.0, 0.125], atol=1e-9)
    elif s.env == "Push":
        assert s.anchor("disc_main").joints[0][1] == "free"
    with pytest.raises(scene.SceneError, match="'nope' is not an anchor of " + s.env):
        s.anchor("nope")


@pytest.mark.slow
def test_the_seed_fixes_the_poses(env_and_scene):
    env, s = env_and_scene
    if s.env != "BallValve":
        pytest.skip("one env is enough")
    env.reset(seed=0)
    again = scene.scene_frames(env, seed=0)
    env.reset(seed=1)
    other = scene.scene_frames(env, seed=1)
    env.reset(seed=0)
    assert again.anchors == s.anchors
    assert not np.allclose(other.anchor("valve_main").world.position, s.anchor("valve_main").world.position)


def test_show_scene_prints_the_frames_and_writes_json(tmp_path, capsys):
    out = tmp_path / "sub" / "scene.json"
    assert main(["show", "--scene", "BallValve", "--seed", "3", "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "site gripper0_right_grip_site" in text
    assert "approach along +z" in text and "fingers close along x" in text
    assert "valve_handle  (object valve; child of valve_main; joint valve_hinge (hinge))" in text
    assert "robot base body 'robot0_base'" in text and f"wrote {out}" in text
    data = json.loads(out.read_text())
    assert (data["env"], data["robot"], data["seed"]) == ("BallValve", "Panda", 3)
    assert data["template_anchor"] == "valve_main"
    assert [a["name"] for a in data["anchors"]] == list(ANCHORS["BallValve"])
    assert {"base", "world", "quat", "axes", "units"} <= set(data["frames"])
    ee = data["end_effector"]
    assert (ee["site"], ee["approach_axis"], ee["closing_axis"]) == ("gripper0_right_grip_site", "+z", "x")
    for frame in (ee, *data["anchors"], *data["sites"]):
        for where in ("base", "world"):
            pose = frame[where]
            assert set(pose) == {"position", "x_axis", "y_axis", "z_axis", "quat_wxyz"}
            assert np.allclose([np.linalg.norm(pose[k]) for k in ("x_axis", "y_axis", "z_axis", "quat_wxyz")], 1.0)
    # the same reset as the Python API's
    env = scene.make_scene_env("BallValve", seed=3)
    try:
        assert json.loads(json.dumps(scene.scene_frames(env, seed=3).to_dict())) == data
    finally:
        env.close()


def test_show_scene_json_to_stdout(capsys):
    assert main(["show", "--scene", "Push", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert [a["name"] for a in data["anchors"]] == ["disc_main"] and data["template_anchor"] == "disc_main"


def test_show_json_before_a_template_name_still_shows_the_template(capsys):
    assert main(["show", "--json", "door"]) == 0
    assert json.loads(capsys.readouterr().out)["name"] == "door"


@pytest.mark.parametrize("argv, message", [
    (["show", "--scene", "Navigation"], "at-suite show: --scene: Navigation has no arm and takes no template; "
                                        "scenes: BallValve, Push, SequentialReach, WaypointDoor, "
                                        "WaypointReach"),
    (["show", "--scene", "Nope"], "at-suite show: --scene: unknown environment 'Nope'; registered: "),
    (["show", "--scene", "BallValve", "ball_valve"], "at-suite show: --scene: takes no template (got 'ball_valve')"),
    (["show", "ball_valve", "--png", "x.png"], "at-suite show: --png: only with --scene"),
    (["show", "--scene", "BallValve", "--png", "{tmp}/x.jpg"], "at-suite show: --png: {tmp}/x.jpg must end with .png"),
    (["show"], "at-suite show: FILE_OR_NAME: a template is required (or --scene ENV)"),
])
def test_show_scene_bad_arguments_are_one_line_exit_2(argv, message, tmp_path, capsys):
    argv = [a.format(tmp=tmp_path) for a in argv]
    assert main(argv) == 2
    assert _one_error_line(capsys).startswith(message.format(tmp=tmp_path))


def test_axis_segments_are_the_columns():
    R = geo.quat_to_mat(geo.rpy_to_quat([0.3, -0.2, 1.0]))
    segs = scene.axis_segments([((1.0, 2.0, 3.0), R)], length=0.5, width=0.01)
    assert len(segs) == 3
    for i, (a, b, w, rgba) in enumerate(segs):
        assert np.allclose(a, [1, 2, 3]) and np.allclose((b - a) / 0.5, R[:, i]) and w == 0.01
        assert rgba == scene.AXIS_COLOURS[i]


@pytest.mark.slow
def test_show_scene_png_draws_the_axes(tmp_path, capsys):
    import imageio.v3 as iio

    from at_suite.envs.rendering import render_with_segments

    png = tmp_path / "valve.png"
    assert main(["show", "--scene", "BallValve", "--png", str(png)]) == 0
    assert f"wrote {png}" in capsys.readouterr().out
    img = iio.imread(png)
    assert img.shape == (480, 640, 3) and img.dtype == np.uint8 and img.std() > 10
    env = scene.make_scene_env("BallValve", seed=0, render=True)
    try:
        plain = render_with_segments(env, 640, 480, "sideview", [])
        drawn = scene.render_scene(env, scene.scene_frames(env, seed=0))
    finally:
        env.close()
    assert np.abs(drawn.astype(int) - img.astype(int)).max() <= 2  # the same picture (GL may round a pixel)
    changed = np.abs(drawn.astype(int) - plain.astype(int)).sum(axis=-1) > 60
    assert changed.sum() > 200  # the axes of the end effector and both anchors
    blue = (drawn[..., 2].astype(int) - drawn[..., 0] > 80) & changed
    green = (drawn[..., 1].astype(int) - drawn[..., 0] > 80) & changed
    assert blue.sum() > 20 and green.sum() > 20


@pytest.mark.slow
def test_show_scene_png_camera_must_exist(tmp_path, capsys):
    assert main(["show", "--scene", "Push", "--png", str(tmp_path / "p.png"), "--camera", "nope"]) == 2
    assert _one_error_line(capsys).startswith("at-suite show: camera: 'nope' is not a camera of Push; cameras: ")
    assert not (tmp_path / "p.png").exists()


def test_worked_example_fixture_loads():
    from at_suite.templates import load

    t = load(Path(__file__).resolve().parents[1] / "fixtures" / "authoring_valve_nudge.json")
    assert (t.env, t.anchor, t.action_names) == ("BallValve", "valve_main", ("nudge_30",))
    assert len(t.action("nudge_30").waypoints()) == 6
