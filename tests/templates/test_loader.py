"""Loader, validation, dump and waypoint resolution of affordance templates."""

from __future__ import annotations

import copy
import json
import math
import random

import jsonschema
import numpy as np
import pytest

from at_suite.geometry import make_pose, quat_to_mat, rpy_to_quat
from at_suite.templates import (GRIPPER_OPEN, Action, AffordanceTemplate, Pose, TemplateError, TemplateObject,
                                TemplateValidationError, Tolerance, UnknownActionError, Waypoint, WaypointTarget,
                                dump, dumps, list_templates, load, loads, schema, template_path, validate)


def minimal() -> dict:
    """A small valid template used as the base of the malformed cases."""
    return {
        "format_version": 1,
        "name": "mini",
        "env": "BallValve",
        "anchor": "valve_root",
        "objects": [
            {"name": "body", "origin": {"xyz": [0, 0, 0], "quat": [1, 0, 0, 0]}},
            {"name": "handle", "parent": "body", "origin": {"xyz": [0, 0, 0.08], "rpy": [0, 0, 0]},
             "shape": {"type": "box", "size": [0.1, 0.01, 0.01]}},
        ],
        "actions": {
            "grasp": {
                "waypoints": [
                    {"frame": "handle", "origin": {"xyz": [0, 0, 0.1], "rpy": [math.pi, 0, 0]}, "gripper": "open",
                     "label": "above"},
                    {"frame": "handle", "origin": {"xyz": [0, 0, 0], "quat": [0, 1, 0, 0]}, "gripper": "closed",
                     "tolerance": {"position": 0.01}},
                    {"frame": "body", "origin": {"xyz": [0.1, 0, 0], "quat": [0, 1, 0, 0]}, "gripper": 0.02,
                     "tool_offset": {"xyz": [0, 0, 0.1], "quat": [1, 0, 0, 0]}},
                ]
            }
        },
    }


def problems_of(data) -> list[tuple[str, str]]:
    with pytest.raises(TemplateError) as info:
        load(data)
    errs = getattr(info.value, "errors", [info.value])
    return [(e.path, e.problem) for e in errs]


def paths_of(data) -> list[str]:
    return [p for p, _ in problems_of(data)]


# ------------------------------------------------------------------ builtin templates

def test_builtin_templates_listed():
    names = list_templates()
    assert "ball_valve" in names and "door" in names
    assert template_path("ball_valve").name == "ball_valve.json"
    assert template_path("door.json") == template_path("door")
    with pytest.raises(TemplateError, match="unknown template 'nope'.*ball_valve"):
        template_path("nope")


@pytest.mark.parametrize("name", list_templates())
def test_builtin_validates_and_round_trips(name):
    t = load(name)
    assert isinstance(t, AffordanceTemplate)
    assert t.format_version == 1 and t.name == name
    raw = json.loads(template_path(name).read_text())
    jsonschema.Draft202012Validator(schema()).validate(raw)
    d = dump(t)
    json.dumps(d)  # serialisable
    assert d == raw
    assert load(d) == t
    assert loads(dumps(t)) == t
    assert load(template_path(name)) == t
    assert load(str(template_path(name))) == t
    assert load(t) is t
    for action in t.actions:
        targets = action.waypoints()
        assert len(targets) == len(action.waypoints_spec) >= 1
        for wp, spec in zip(targets, action.waypoints_spec):
            assert spec.label, "every builtin waypoint has a label"
            assert wp.quat[0] >= 0 and np.isclose(np.linalg.norm(wp.quat), 1.0)


def test_builtin_expected_contents():
    bv = load("ball_valve")
    # Numbers are tuned elsewhere; check only the structure other code relies on.
    assert bv.env == "BallValve" and bv.anchor
    assert bv.action_names == ("grasp_turn", "push_turn")
    assert len(bv.action("grasp_turn").waypoints_spec) >= 6
    assert bv.object("handle").parent == "valve_body"
    assert bv.object_pose("handle")[2, 3] > 0
    assert all(w.gripper == "closed" for w in bv.action("push_turn").waypoints_spec)
    door = load("door")
    assert (door.env, door.anchor, door.action_names) == ("WaypointDoor", "Door_main", ("unlock_and_open",))
    assert door.object_names == ("door", "hinge", "latch")
    assert door.object("hinge").parent == door.object("latch").parent == "door"


def test_schema_is_valid_draft_2020_12():
    s = schema()
    assert s["$schema"] == "https://json-schema.org/draft/2020-12/schema"
    jsonschema.Draft202012Validator.check_schema(s)


def test_minimal_loads_and_round_trips():
    d = minimal()
    t = load(d)
    assert t.objects[1] == TemplateObject("handle", "body", Pose((0, 0, 0.08), rpy=(0, 0, 0)),
                                          {"type": "box", "size": [0.1, 0.01, 0.01]})
    assert dump(t) == d
    assert load(dump(t)) == t
    assert hash(t) == hash(load(d))
    assert d == minimal(), "load must not change its input"


def test_equality_ignores_source():
    assert load(minimal()) == loads(json.dumps(minimal()), source="x.json")


# ------------------------------------------------------------------ malformed input, exact paths

def test_invalid_json_reports_line_and_column():
    with pytest.raises(TemplateError) as info:
        loads('{\n  "name": "x",\n  oops\n}', source="bad.json")
    e = info.value
    assert "invalid JSON" in e.problem and "line 3 column 3" in e.problem
    assert e.source == "bad.json" and e.path == ""


def test_duplicate_json_key_rejected():
    with pytest.raises(TemplateError, match="duplicate key 'name'"):
        loads('{"name": "a", "name": "b"}')


def test_nan_rejected():
    with pytest.raises(TemplateError, match="NaN"):
        loads(json.dumps(minimal()).replace('"xyz": [0, 0, 0.08]', '"xyz": [0, 0, NaN]'))
    d = minimal()
    d["objects"][0]["origin"]["xyz"][0] = float("inf")
    assert problems_of(d) == [("objects[0].origin.xyz[0]", "not a finite number (inf)")]


def _mut(fn):
    d = minimal()
    fn(d)
    return d


CASES = [
    ("unknown key, top level", lambda d: d.update(colour="red"), "colour", "unknown key"),
    ("unknown key, object", lambda d: d["objects"][1].update(colour="red"), "objects[1].colour", "unknown key"),
    ("unknown key, waypoint", lambda d: d["actions"]["grasp"]["waypoints"][0].update(speed=1),
     "actions.grasp.waypoints[0].speed", "unknown key"),
    ("unknown key, tolerance", lambda d: d["actions"]["grasp"]["waypoints"][1]["tolerance"].update(pos=1),
     "actions.grasp.waypoints[1].tolerance.pos", "unknown key"),
    ("missing name", lambda d: d.pop("name"), "name", "missing required key"),
    ("missing origin", lambda d: d["objects"][0].pop("origin"), "objects[0].origin", "missing required key"),
    ("missing frame", lambda d: d["actions"]["grasp"]["waypoints"][2].pop("frame"),
     "actions.grasp.waypoints[2].frame", "missing required key"),
    ("missing xyz", lambda d: d["objects"][0]["origin"].pop("xyz"), "objects[0].origin.xyz", "missing required key"),
    ("wrong type, name", lambda d: d.update(name=3), "name", "expected a string, got integer 3"),
    ("wrong type, xyz", lambda d: d["objects"][0]["origin"].update(xyz="0 0 0"), "objects[0].origin.xyz",
     'expected an array, got string "0 0 0"'),
    ("wrong type, xyz item", lambda d: d["objects"][0]["origin"]["xyz"].__setitem__(1, None),
     "objects[0].origin.xyz[1]", "expected a number, got null null"),
    ("wrong type, actions", lambda d: d.update(actions=[]), "actions", "expected an object, got array []"),
    ("wrong length, xyz", lambda d: d["objects"][0]["origin"]["xyz"].pop(), "objects[0].origin.xyz",
     "expected 3 numbers, got 2"),
    ("format_version", lambda d: d.update(format_version=2), "format_version",
     "unsupported format_version 2 (this at_suite reads format_version 1)"),
    ("non-unit quaternion", lambda d: d["actions"]["grasp"]["waypoints"][1]["origin"].update(quat=[0.5, 0.5, 0.0, 0.0]),
     "actions.grasp.waypoints[1].origin.quat", "not a unit quaternion (norm 0.71)"),
    ("non-unit tool_offset", lambda d: d["actions"]["grasp"]["waypoints"][2]["tool_offset"].update(quat=[2, 0, 0, 0]),
     "actions.grasp.waypoints[2].tool_offset.quat", "not a unit quaternion (norm 2)"),
    ("both quat and rpy", lambda d: d["objects"][0]["origin"].update(rpy=[0, 0, 0]), "objects[0].origin",
     "both 'quat' and 'rpy' given; give exactly one"),
    ("neither quat nor rpy", lambda d: d["objects"][0]["origin"].pop("quat"), "objects[0].origin",
     "no rotation: give 'quat' [w, x, y, z] or 'rpy' [roll, pitch, yaw]"),
    ("unknown parent", lambda d: d["objects"][1].update(parent="bdoy"), "objects[1].parent",
     "unknown parent 'bdoy' (objects: body, handle)"),
    ("own parent", lambda d: d["objects"][1].update(parent="handle"), "objects[1].parent",
     "object 'handle' is its own parent"),
    ("cycle", lambda d: d["objects"][0].update(parent="handle"), "objects[0].parent",
     "cycle in object tree: body -> handle -> body"),
    ("duplicate names", lambda d: d["objects"].append({"name": "body", "origin": {"xyz": [0, 0, 0], "rpy": [0, 0, 0]}}),
     "objects[2].name", "duplicate object name 'body' (also objects[0])"),
    ("unknown frame", lambda d: d["actions"]["grasp"]["waypoints"][0].update(frame="lever"),
     "actions.grasp.waypoints[0].frame", "unknown frame 'lever' (objects: body, handle)"),
    ("gripper too large", lambda d: d["actions"]["grasp"]["waypoints"][2].update(gripper=0.5),
     "actions.grasp.waypoints[2].gripper", "finger opening 0.5 m out of range [0, 0.2]"),
    ("gripper negative", lambda d: d["actions"]["grasp"]["waypoints"][2].update(gripper=-0.01),
     "actions.grasp.waypoints[2].gripper", "finger opening -0.01 m out of range [0, 0.2]"),
    ("gripper word", lambda d: d["actions"]["grasp"]["waypoints"][2].update(gripper="half"),
     "actions.grasp.waypoints[2].gripper", "expected 'open', 'closed' or an opening in metres, got \"half\""),
    ("gripper bool", lambda d: d["actions"]["grasp"]["waypoints"][2].update(gripper=True),
     "actions.grasp.waypoints[2].gripper", "expected 'open', 'closed' or a number, got boolean true"),
    ("negative tolerance", lambda d: d["actions"]["grasp"]["waypoints"][1]["tolerance"].update(position=-0.1),
     "actions.grasp.waypoints[1].tolerance.position", "-0.1 is outside (0, 1] m"),
    ("negative template tolerance", lambda d: d.update(defaults={"tolerance": {"orientation": -1}}),
     "defaults.tolerance.orientation", "-1 is outside (0, 3.14159] rad"),
    ("zero tolerance", lambda d: d["actions"]["grasp"]["waypoints"][1]["tolerance"].update(position=0),
     "actions.grasp.waypoints[1].tolerance.position", "0 is outside (0, 1] m"),
    ("huge tolerance", lambda d: d["actions"]["grasp"]["waypoints"][1]["tolerance"].update(position=1e9),
     "actions.grasp.waypoints[1].tolerance.position", "1e+09 is outside (0, 1] m"),
    ("gripper tolerance", lambda d: d.update(defaults={"tolerance": {"gripper": 0.5}}),
     "defaults.tolerance.gripper", "0.5 is outside (0, 0.2] m"),
    ("far waypoint", lambda d: d["actions"]["grasp"]["waypoints"][0]["origin"].update(xyz=[1e308, 0, 0]),
     "actions.grasp.waypoints[0].origin.xyz[0]", "1e+308 is outside [-10, 10] m"),
    ("far object", lambda d: d["objects"][1]["origin"]["xyz"].__setitem__(2, -10.5),
     "objects[1].origin.xyz[2]", "-10.5 is outside [-10, 10] m"),
    ("far tool offset", lambda d: d["actions"]["grasp"]["waypoints"][2]["tool_offset"]["xyz"].__setitem__(0, 11),
     "actions.grasp.waypoints[2].tool_offset.xyz[0]", "11 is outside [-10, 10] m"),
    ("angle past a turn", lambda d: d["objects"][1]["origin"]["rpy"].__setitem__(0, 7),
     "objects[1].origin.rpy[0]", "7 is outside [-6.28319, 6.28319] rad"),
    ("huge shape", lambda d: d["objects"][1]["shape"]["size"].__setitem__(0, 1e6),
     "objects[1].shape.size[0]", "1e+06 is outside [0, 10] m"),
    ("huge quaternion", lambda d: d["objects"][0]["origin"].update(quat=[1e308, 0, 0, 0]),
     "objects[0].origin.quat", "not a unit quaternion (norm inf)"),
    ("integer beyond a float", lambda d: d["objects"][0]["origin"]["xyz"].__setitem__(0, 10 ** 400),
     "objects[0].origin.xyz[0]", "number too large (401 digits)"),
    ("lone surrogate, name", lambda d: d.update(name="\ud800"), "name",
     "not valid Unicode text: lone surrogate '\\ud800' at character 0"),
    ("lone surrogate, label", lambda d: d["actions"]["grasp"]["waypoints"][0].update(label="ok \udfff"),
     "actions.grasp.waypoints[0].label", "not valid Unicode text: lone surrogate '\\udfff' at character 3"),
    ("lone surrogate, action name", lambda d: d["actions"].update({"\ud83d": d["actions"]["grasp"]}), "actions",
     "key '\\ud83d' is not valid Unicode text (lone surrogate)"),
    ("empty waypoints", lambda d: d["actions"]["grasp"].update(waypoints=[]), "actions.grasp.waypoints",
     "no waypoints (an action needs at least one)"),
    ("no actions", lambda d: d.update(actions={}), "actions", "no actions (a template needs at least one)"),
    ("no objects", lambda d: d.update(objects=[]), "objects", "no objects (a template needs at least one)"),
    ("empty name", lambda d: d.update(name=""), "name", "must not be empty"),
    ("bad shape type", lambda d: d["objects"][1]["shape"].update(type="cone"), "objects[1].shape.type",
     'expected one of "box", "cylinder", "sphere", "mesh", got "cone"'),
    ("mesh without name", lambda d: d["objects"][1]["shape"].update(type="mesh"), "objects[1].shape.mesh",
     "missing required key (shape type 'mesh' needs a mesh name)"),
    ("top level not an object", lambda d: None, "", None),
]


@pytest.mark.parametrize("label,mutate,path,problem", CASES, ids=[c[0] for c in CASES])
def test_malformed_exact_path(label, mutate, path, problem):
    if problem is None:
        with pytest.raises(TemplateError) as info:
            loads("[1, 2]")
        assert str(info.value) == "expected an object, got array [1, 2]"
        return
    d = _mut(mutate)
    found = problems_of(d)
    assert (path, problem) in found, found
    assert len(found) == 1, found
    with pytest.raises(TemplateError) as info:
        load(d)
    assert str(info.value) == (f"{path}: {problem}" if path else problem)
    assert info.value.path == path


def test_several_problems_reported_together():
    d = minimal()
    d["colour"] = 1
    d["objects"][0]["origin"]["xyz"] = [0, 0]
    with pytest.raises(TemplateValidationError) as info:
        load(d)
    e = info.value
    assert [x.path for x in e.errors] == ["colour", "objects[0].origin.xyz"]
    assert str(e).splitlines() == ["colour: unknown key", "objects[0].origin.xyz: expected 3 numbers, got 2"]


def test_file_errors_carry_source(tmp_path):
    d = minimal()
    d["objects"][1]["colour"] = "red"
    p = tmp_path / "bad.json"
    p.write_text(json.dumps(d))
    with pytest.raises(TemplateError) as info:
        load(p)
    assert info.value.source == str(p)
    assert all(e.source == str(p) for e in info.value.errors)
    assert str(info.value) == "objects[1].colour: unknown key"


def test_every_bound_is_in_the_schema_with_its_unit():
    """One mechanism: each bounded number of the schema names its unit (the messages read it)."""
    def walk(node):
        if isinstance(node, dict):
            if any(k in node for k in ("minimum", "maximum", "exclusiveMinimum")) and node.get("title") is None:
                yield node
            for v in node.values():
                yield from walk(v)
        elif isinstance(node, list):
            for v in node:
                yield from walk(v)

    s = schema()
    bounded = list(walk(s))
    assert len(bounded) >= 6
    gripper_choice = s["$defs"]["gripper"]["anyOf"][1]  # has its own message (finger opening)
    assert all("x-unit" in b for b in bounded if b is not gripper_choice), bounded


def test_a_lone_surrogate_from_a_json_escape_is_refused():
    text = json.dumps(minimal()).replace('"mini"', '"\\ud800x"')
    with pytest.raises(TemplateError) as info:
        loads(text)
    assert str(info.value) == "name: not valid Unicode text: lone surrogate '\\ud800' at character 0"
    str(info.value).encode("utf-8")  # the message itself prints anywhere


def test_a_directory_is_not_a_template(tmp_path):
    (tmp_path / "d").mkdir()
    for given in (tmp_path / "d", str(tmp_path / "d")):
        with pytest.raises(TemplateError) as info:
            load(given)
        assert str(info.value) == "is a directory, not a template file" and info.value.source == str(given)


def test_dump_refuses_a_template_built_out_of_range():
    t = AffordanceTemplate(name="t", env="BallValve", anchor="root",
                           objects=(TemplateObject("a", origin=Pose((float("inf"), 0.0, 0.0))),),
                           actions=(Action("go", (Waypoint("a", Pose((0.0, 0.0, 20.0))),)),))
    with pytest.raises(TemplateValidationError) as info:
        dumps(t)
    assert [str(e) for e in info.value.errors] == ["objects[0].origin.xyz[0]: not a finite number (inf)"]


def test_missing_file_and_unknown_name(tmp_path):
    with pytest.raises(TemplateError, match="no such file"):
        load(tmp_path / "missing.json")
    with pytest.raises(TemplateError, match="no such file"):
        load(str(tmp_path / "missing.json"))
    with pytest.raises(TemplateError, match="unknown template 'nope'"):
        load("nope")
    with pytest.raises(TemplateError, match="cannot load a template from int"):
        load(42)


def test_validate_returns_problems():
    assert validate(minimal()) == []
    d = minimal()
    d.pop("env")
    assert [str(e) for e in validate(d)] == ["env: missing required key"]


def test_unknown_action():
    t = load(minimal())
    with pytest.raises(UnknownActionError) as info:
        t.action("nope")
    assert isinstance(info.value, KeyError) and isinstance(info.value, TemplateError)
    assert "'nope'" in str(info.value) and "available actions: grasp" in str(info.value)


def test_unknown_object_pose():
    with pytest.raises(TemplateError, match="unknown object 'x'.*body, handle"):
        load(minimal()).object_pose("x")


# ------------------------------------------------------------------ fuzz: only TemplateError escapes

_WRONG = [None, [], {}, "x", 0, -1.5, True, [None], {"a": 1}, [1, 2, 3, 4, 5], ""]


def _containers(node, path=()):
    yield path, node
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _containers(v, path + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _containers(v, path + (i,))


def _get(d, path):
    for p in path:
        d = d[p]
    return d


def _mutate(d, rng):
    nodes = [(p, n) for p, n in _containers(d) if p]
    for _ in range(rng.randint(1, 3)):
        path, _node = rng.choice(nodes)
        parent = _get(d, path[:-1])
        key = path[-1]
        r = rng.random()
        if r < 0.3 and isinstance(parent, dict):
            parent.pop(key, None)
        elif r < 0.4 and isinstance(parent, list) and key < len(parent):
            parent.pop(key)
        else:
            try:
                parent[key] = copy.deepcopy(rng.choice(_WRONG))
            except (IndexError, KeyError):
                pass
        nodes = [(p, n) for p, n in _containers(d) if p]
        if not nodes:
            break
    return d


@pytest.mark.slow
@pytest.mark.parametrize("seed", range(4))
def test_fuzz_only_template_errors(seed):
    rng = random.Random(seed)
    bases = [minimal()] + [json.loads(template_path(n).read_text()) for n in list_templates()]
    for i in range(150):
        d = _mutate(copy.deepcopy(rng.choice(bases)), rng)
        try:
            t = load(d)
        except TemplateError as e:
            assert str(e)
            assert "\n" not in e.problem
        else:  # still valid: it must work end to end
            assert load(dump(t)) == t
            for a in t.actions:
                a.waypoints()
    # Text-level mutations must not escape either.
    text = json.dumps(minimal())
    for i in range(100):
        j = rng.randrange(len(text))
        mutated = text[:j] + rng.choice(['', '"', '}', '[', ',', 'x', '1e999', 'null']) + text[j + 1:]
        try:
            loads(mutated)
        except TemplateError:
            pass


# ------------------------------------------------------------------ waypoint resolution

def _rz(deg: float) -> np.ndarray:
    a = math.radians(deg)
    return np.array([[math.cos(a), -math.sin(a), 0], [math.sin(a), math.cos(a), 0], [0, 0, 1]])


def _quat_close(q, expected):
    q, expected = np.asarray(q), np.asarray(expected)
    assert np.allclose(q, expected, atol=1e-9) or np.allclose(q, -expected, atol=1e-9), (q, expected)


def test_waypoints_hand_computed():
    d = minimal()
    d["objects"][1]["origin"] = {"xyz": [0.1, 0, 0.05], "rpy": [0, 0, 0]}
    d["actions"]["grasp"]["waypoints"] = [
        {"frame": "handle", "origin": {"xyz": [0.02, 0, 0], "quat": [1, 0, 0, 0]}, "gripper": "open", "label": "a"},
        {"frame": "handle", "origin": {"xyz": [0, 0, 0], "rpy": [0, 0, math.pi / 2]}, "gripper": "closed"},
    ]
    t = load(d)
    base_T_root = np.eye(4)
    base_T_root[:3, :3] = _rz(90)
    base_T_root[:3, 3] = [1.0, 2.0, 0.5]
    np.testing.assert_allclose(t.object_pose("handle"), make_pose([0.1, 0, 0.05]))
    wps = t.action("grasp").waypoints(base_T_root)
    assert [w.index for w in wps] == [0, 1] and wps[0].label == "a" and wps[1].label is None
    # handle point (0.12, 0, 0.05) in root -> rotated 90 deg about z -> (0, 0.12, 0.05), + (1, 2, 0.5)
    np.testing.assert_allclose(wps[0].position, [1.0, 2.12, 0.55], atol=1e-12)
    _quat_close(wps[0].quat, [math.cos(math.pi / 4), 0, 0, math.sin(math.pi / 4)])
    np.testing.assert_allclose(wps[1].position, [1.0, 2.1, 0.55], atol=1e-12)
    _quat_close(wps[1].quat, [0, 0, 0, 1])  # 90 + 90 = 180 deg about z
    assert wps[1].quat[0] >= 0
    assert wps[0].gripper == GRIPPER_OPEN and not wps[0].gripper_closed
    assert wps[1].gripper == 0.0 and wps[1].gripper_closed
    np.testing.assert_allclose(wps[0].pose[:3, :3], _rz(90), atol=1e-12)
    np.testing.assert_allclose(wps[0].vector, [1.0, 2.12, 0.55, *wps[0].quat, GRIPPER_OPEN])
    assert wps[0].vector.shape == (8,)
    # identity base frame by default
    np.testing.assert_allclose(t.action("grasp").waypoints()[0].position, [0.12, 0, 0.05], atol=1e-12)


def test_waypoint_target_is_frozen_and_comparable():
    t = load(minimal())
    a = t.action("grasp").waypoints()
    b = t.action("grasp").waypoints()
    assert a == b
    with pytest.raises(ValueError):
        a[0].position[0] = 5.0
    with pytest.raises(AttributeError):
        a[0].gripper = 1.0  # type: ignore[misc]
    assert isinstance(a[0], WaypointTarget)


def test_tool_offset_puts_tool_point_on_waypoint():
    d = minimal()
    d["objects"][1]["origin"] = {"xyz": [0, 0, 0], "quat": [1, 0, 0, 0]}
    d["actions"]["grasp"]["waypoints"] = [
        {"frame": "handle", "origin": {"xyz": [0.5, 0, 0], "rpy": [math.pi, 0, 0]}, "gripper": "open",
         "tool_offset": {"xyz": [0, 0, 0.1], "quat": [1, 0, 0, 0]}},
        {"frame": "handle", "origin": {"xyz": [0.5, 0, 0], "rpy": [0, 0, 0]}, "gripper": "open",
         "tool_offset": {"xyz": [0.1, 0, 0], "rpy": [0, 0, math.pi / 2]}},
    ]
    w0, w1 = load(d).action("grasp").waypoints()
    # Gripper pointing down (EE z = -z); the tool point 0.1 m along EE z sits on the waypoint,
    # so the EE origin is 0.1 m above it.
    np.testing.assert_allclose(w0.position, [0.5, 0, 0.1], atol=1e-12)
    ee_T_tool = make_pose([0, 0, 0.1])
    np.testing.assert_allclose((w0.pose @ ee_T_tool)[:3, 3], [0.5, 0, 0], atol=1e-12)
    # Rotated tool frame: EE = waypoint @ inv(ee_T_tool) -> rotation Rz(-90), position -R^T t
    np.testing.assert_allclose(w1.pose[:3, :3], _rz(-90), atol=1e-12)
    np.testing.assert_allclose(w1.position, [0.5, 0, 0] + _rz(-90) @ [-0.1, 0, 0], atol=1e-12)
    ee_T_tool = make_pose([0.1, 0, 0], rpy_to_quat([0, 0, math.pi / 2]))
    np.testing.assert_allclose(w1.pose @ ee_T_tool, make_pose([0.5, 0, 0]), atol=1e-12)


def test_tolerance_resolution():
    d = minimal()
    wps = d["actions"]["grasp"]["waypoints"]
    wps[0].pop("tolerance", None)
    wps[1]["tolerance"] = {"position": 0.01}
    wps[2]["tolerance"] = {"gripper": 0.005}
    # built-in defaults only
    tols = [w.tolerance for w in load(d).action("grasp").waypoints()]
    assert tols == [Tolerance(0.05, None, None), Tolerance(0.01, None, None), Tolerance(0.05, None, 0.005)]
    # template defaults
    d["defaults"] = {"tolerance": {"position": 0.03, "orientation": 0.2}}
    tols = [w.tolerance for w in load(d).action("grasp").waypoints()]
    assert tols == [Tolerance(0.03, 0.2, None), Tolerance(0.01, 0.2, None), Tolerance(0.03, 0.2, 0.005)]
    # action defaults beat template defaults; waypoint beats both
    d["actions"]["grasp"]["defaults"] = {"tolerance": {"orientation": 0.1, "gripper": 0.02}}
    t = load(d)
    tols = [w.tolerance for w in t.action("grasp").waypoints()]
    assert tols == [Tolerance(0.03, 0.1, 0.02), Tolerance(0.01, 0.1, 0.02), Tolerance(0.03, 0.1, 0.005)]
    assert t.action("grasp").tolerance(1) == tols[1]
    assert load(dump(t)) == t and dump(t) == d


def test_gripper_numbers():
    d = minimal()
    wps = d["actions"]["grasp"]["waypoints"]
    wps[0]["gripper"] = 0.05
    wps[1]["gripper"] = 0.039
    wps[2]["gripper"] = 0
    out = load(d).action("grasp").waypoints()
    assert [w.gripper for w in out] == [0.05, 0.039, 0.0]
    assert [w.gripper_closed for w in out] == [False, True, True]


def test_nested_parents_compose():
    d = minimal()
    d["objects"] = [
        {"name": "c", "parent": "b", "origin": {"xyz": [0, 0, 1], "quat": [1, 0, 0, 0]}},
        {"name": "a", "origin": {"xyz": [1, 0, 0], "rpy": [0, 0, math.pi / 2]}},
        {"name": "b", "parent": "a", "origin": {"xyz": [1, 0, 0], "quat": [1, 0, 0, 0]}},
    ]
    d["actions"]["grasp"]["waypoints"] = [{"frame": "c", "origin": {"xyz": [0, 0, 0], "quat": [1, 0, 0, 0]},
                                           "gripper": "open"}]
    t = load(d)
    np.testing.assert_allclose(t.object_pose("c")[:3, 3], [1, 1, 1], atol=1e-12)
    np.testing.assert_allclose(t.action("grasp").waypoints()[0].position, [1, 1, 1], atol=1e-12)


def test_programmatic_construction():
    obj = TemplateObject("body", None, Pose((0, 0, 0)))
    act = Action("go", (Waypoint("body", Pose((0.1, 0, 0), rpy=(0, 0, 0)), "open", label="x"),))
    t = AffordanceTemplate("prog", "BallValve", "root", (obj,), (act,))
    assert t.action("go").waypoints()[0].position.tolist() == [0.1, 0, 0]
    assert load(dump(t)) == t
    assert np.allclose(Pose((1, 2, 3), quat=(0, 0, 0, 1)).matrix[:3, :3], quat_to_mat([0, 0, 0, 1]))
    with pytest.raises(ValueError):
        Pose((0, 0, 0), quat=(1, 0, 0, 0), rpy=(0, 0, 0))


def test_waypoint_target_rotation_matches_its_quaternion_and_is_read_only():
    from at_suite.geometry import quat_to_mat

    for wp in load("door").action("unlock_and_open").waypoints():
        np.testing.assert_allclose(wp.rotation, quat_to_mat(wp.quat), atol=1e-12)
        assert not wp.rotation.flags.writeable
