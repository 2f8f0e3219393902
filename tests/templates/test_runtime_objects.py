"""Runtime objects: ``"origin": "runtime"`` frames the environment poses when it resolves an action."""

import copy
import json

import numpy as np
import pytest

from at_suite.geometry import make_pose
from at_suite.templates import TemplateError, TemplateValidationError, dump, load, schema, template_path


def _doc() -> dict:
    return {
        "format_version": 1, "name": "t", "env": "Push", "anchor": "disc_main",
        "objects": [{"name": "disc", "origin": {"xyz": [0, 0, 0], "rpy": [0, 0, 0]}},
                    {"name": "start", "parent": "disc", "origin": "runtime"}],
        "actions": {"a": {"waypoints": [
            {"label": "w", "frame": "start", "origin": {"xyz": [0, 0, 0.05], "rpy": [0, 0, 0]}, "gripper": "closed"}]}},
    }


def test_runtime_pose_given_at_resolution():
    t = load(_doc())
    assert t.runtime_objects == ("start",) and t.object("start").runtime
    base_T_root = make_pose([1.0, 2.0, 0.0])
    (wp,) = t.action("a").waypoints(base_T_root, runtime_poses={"start": make_pose([0.1, -0.2, 0.3])})
    np.testing.assert_allclose(wp.position, [1.1, 1.8, 0.35])
    np.testing.assert_allclose(t.object_pose("start", {"start": make_pose([0.1, 0, 0])})[:3, 3], [0.1, 0, 0])
    # not given: at its parent's frame
    (wp,) = t.action("a").waypoints(base_T_root)
    np.testing.assert_allclose(wp.position, [1.0, 2.0, 0.05])


def test_runtime_poses_checked():
    t = load(_doc())
    with pytest.raises(TemplateError, match="runtime_poses: 'disc' is not a runtime object"):
        t.action("a").waypoints(runtime_poses={"disc": np.eye(4)})
    with pytest.raises(ValueError, match="finite 4x4"):
        t.action("a").waypoints(runtime_poses={"start": np.eye(3)})


@pytest.mark.parametrize("origin,problem", [
    ("runtim", 'expected a pose or "runtime", got "runtim"'),
    (3, 'expected a pose or "runtime", got integer 3'),
])
def test_bad_origin_named(origin, problem):
    d = _doc()
    d["objects"][1]["origin"] = origin
    with pytest.raises(TemplateValidationError) as e:
        load(d)
    assert [(x.path, x.problem) for x in e.value.errors] == [("objects[1].origin", problem)]


def test_round_trip_and_schema():
    import jsonschema

    d = _doc()
    jsonschema.Draft202012Validator(schema()).validate(d)
    assert dump(load(d)) == d
    raw = json.loads(template_path("push").read_text())
    t = load("push")
    assert t.env == "Push" and t.anchor == "disc_main" and t.action_names == ("push",)
    assert set(t.runtime_objects) == {"push_start", "push_end", "home"}
    assert dump(t) == raw and load(copy.deepcopy(raw)) == t
