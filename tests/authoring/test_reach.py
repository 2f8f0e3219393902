"""Reachability of template waypoints: at_suite.authoring.reach and ``at-suite validate --reach``."""

import dataclasses
import json

import pytest

from at_suite.authoring.reach import ReachError, ReachReport, WaypointReachResult, check_reach, format_report
from at_suite.cli import main
from at_suite.templates import load, template_path

FAR_LABEL = "two metres out"


def _far_template(tmp_path):
    """The ball valve's objects with one action: above the handle, then a waypoint 2 m beyond it."""
    data = json.loads(template_path("ball_valve").read_text())
    above = data["actions"]["grasp_turn"]["waypoints"][0]
    far = {**above, "label": FAR_LABEL, "origin": {**above["origin"], "xyz": [2.0, 0.0, 0.1]}}
    data["name"] = "far_valve"
    data["actions"] = {"reach_out": {"waypoints": [above, far]}}
    path = tmp_path / "far_valve.json"
    path.write_text(json.dumps(data))
    return path


@pytest.mark.slow
@pytest.mark.parametrize("name", ["ball_valve", "door"])
def test_shipped_templates_are_reachable(name):
    report = check_reach(name, samples=3, seed=0)
    template = load(name)
    assert report.ok and report.failing == ()
    assert (report.template, report.env, report.samples, report.seed) == (name, template.env, 3, 0)
    assert [(w.action, w.label) for w in report.waypoints] == [
        (a.name, wp.label) for a in template.actions for wp in a.waypoints_spec]
    for w in report.waypoints:
        assert w.fraction == 1.0 and w.reachable == 3 and w.unreachable_seeds == ()
        assert w.min_margin is not None and w.min_margin >= 0.0
    if name == "ball_valve":  # every valve waypoint keeps the arm well inside its limits
        assert min(w.min_margin for w in report.waypoints) > 0.3


@pytest.mark.slow
def test_far_waypoint_is_unreachable_exit_2_and_json(tmp_path, capsys):
    path = _far_template(tmp_path)
    out = tmp_path / "reach.json"
    assert main(["validate", str(path), "--reach", "--samples", "2", "--seed", "5", "--json", str(out)]) == 2
    stdout = capsys.readouterr().out
    assert f"{path}: OK" in stdout
    assert f"{path}: reach over 2 placements of BallValve (seeds 5-6), at most 10% unreachable:" in stdout
    far_row = next(line for line in stdout.splitlines() if FAR_LABEL in line and "UNREACHABLE" in line)
    assert "0% (0/2)" in far_row
    assert f"{path}: reach: unreachable: reach_out '{FAR_LABEL}' (100% unreachable)" in stdout
    assert f"wrote {out}" in stdout

    data = json.loads(out.read_text())
    (entry,) = data["reach"]
    assert entry["file"] == str(path)
    assert (entry["template"], entry["env"], entry["samples"], entry["seed"]) == ("far_valve", "BallValve", 2, 5)
    assert entry["max_unreachable"] == 0.1 and entry["ok"] is False
    assert entry["failing"] == [f"reach_out '{FAR_LABEL}'"]
    above, far = entry["waypoints"]
    assert above["label"] == "above handle" and above["fraction"] == 1.0 and above["reachable"] == 2
    assert above["min_margin"] > 0 and above["unreachable_seeds"] == []
    assert far == {"action": "reach_out", "index": 1, "label": FAR_LABEL, "frame": "handle", "samples": 2,
                   "reachable": 0, "fraction": 0.0, "min_margin": None, "unreachable_seeds": [5, 6]}


@pytest.mark.slow
def test_max_unreachable_decides_the_verdict(tmp_path):
    report = check_reach(_far_template(tmp_path), samples=1)
    assert not report.ok and [w.label for w in report.failing] == [FAR_LABEL]
    assert format_report(report)[-1] == f"reach: unreachable: reach_out '{FAR_LABEL}' (100% unreachable)"
    tolerant = dataclasses.replace(report, max_unreachable=1.0)
    assert tolerant.ok and format_report(tolerant)[-1] == "reach: OK"


@pytest.mark.parametrize("argv, message", [
    (["--reach", "--samples", "0"], "argument --samples: must be >= 1, got 0"),
    (["--reach", "--samples", "two"], "argument --samples: expected an integer, got 'two'"),
    (["--reach", "--seed", "-1"], "argument --seed: must be >= 0, got -1"),
    (["--reach", "--max-unreachable", "1.5"], "argument --max-unreachable: expected a number from 0 to 1, got '1.5'"),
    (["--reach", "--max-unreachable", "nan"], "argument --max-unreachable: expected a number from 0 to 1, got 'nan'"),
    (["--samples", "3"], "--samples: needs --reach"),
    (["--json", "r.json"], "--json: needs --reach"),
])
def test_bad_reach_options_are_refused(argv, message, capsys):
    assert main(["validate", "ball_valve", *argv]) == 2
    captured = capsys.readouterr()
    assert captured.err.startswith(f"at-suite validate: {message}")
    assert "reach over" not in captured.out


def test_a_template_of_an_env_without_waypoints_is_refused(capsys):
    assert main(["validate", "push", "--reach"]) == 2
    assert capsys.readouterr().out.splitlines() == [
        "push: OK",
        "push: reach: template: 'push' is written for env Push, which poses its waypoints while it runs; "
        "only the templates of waypoint envs can be checked for reach"]


@pytest.mark.parametrize("kwargs, message", [
    ({"samples": 0}, "samples: must be >= 1, got 0"),
    ({"samples": 2.5}, "samples: expected an integer, got 2.5"),
    ({"seed": -3}, "seed: must be >= 0, got -3"),
    ({"max_unreachable": 1.2}, "max_unreachable: expected a number from 0 to 1, got 1.2"),
    ({"env_kwargs": [1]}, "env_kwargs"),
    ({"env_kwargs": {"template": "door"}}, "env_kwargs: 'template' is the template checked"),
])
def test_check_reach_refuses_bad_arguments(kwargs, message):
    with pytest.raises(ReachError) as e:
        check_reach("ball_valve", **kwargs)
    assert str(e.value).startswith(message)


@pytest.mark.parametrize("reachable, ok", [(10, True), (9, True), (8, False), (0, False)])
def test_a_waypoint_fails_when_unreachable_in_more_than_max_unreachable(reachable, ok):
    row = WaypointReachResult(action="a", index=0, label="w", frame="f", samples=10, reachable=reachable,
                              min_margin=0.5 if reachable else None, unreachable_seeds=tuple(range(10 - reachable)))
    report = ReachReport(template="t", env="BallValve", samples=10, seed=0, max_unreachable=0.1, waypoints=(row,))
    assert report.ok is ok and report.failing == (() if ok else (row,))
    assert row.unreachable_fraction == (10 - reachable) / 10
    assert report.to_dict()["failing"] == ([] if ok else ["a 'w'"])


def _backwards_template(orientation):
    """The ball valve's objects with one action: above the handle, then "backwards", 25 cm beyond the lever and
    30 cm above it, with the site's z (the approach) pointing back at the robot: the stretched arm reaches the
    position but not the orientation (its best is about 2.5-2.8 rad off); position tolerance 3 cm,
    orientation ``orientation`` (None: not checked)."""
    data = json.loads(template_path("ball_valve").read_text())
    above = data["actions"]["grasp_turn"]["waypoints"][0]
    tolerance = {"position": 0.03, **({} if orientation is None else {"orientation": orientation})}
    back = {**above, "label": "backwards", "origin": {"xyz": [0.25, 0.0, 0.3], "rpy": [0.0, -1.5708, 0.0]},
            "tolerance": tolerance}
    data["name"] = "backwards"
    data["actions"] = {"back": {"waypoints": [above, back]}}
    return data


@pytest.mark.slow
@pytest.mark.parametrize("orientation, reachable", [(None, 2), (2.9, 2), (1.0, 0)])
def test_position_and_orientation_tolerances_are_judged_separately_as_the_sequencer_does(orientation, reachable):
    """Reachable as the sequencer judges a waypoint reached: a position-only waypoint whose exact pose is out
    of reach is reachable (its orientation is free), one with an orientation tolerance the arm can meet too,
    and one whose orientation tolerance it cannot is not."""
    report = check_reach(_backwards_template(orientation), samples=2, seed=0)
    assert [w.reachable for w in report.waypoints] == [2, reachable]
    assert report.ok is (reachable == 2)


@pytest.mark.slow
def test_a_position_only_solution_meets_the_sequencers_rule_far_from_the_exact_orientation():
    import numpy as np

    from at_suite import geometry as geo
    from at_suite.authoring.reach import _build_env, _Solver
    from at_suite.sequencer import WaypointErrors

    env = _build_env(load(_backwards_template(None)), {})
    try:
        env.reset(seed=0)
        solver = _Solver(env)
        target = env.targets[1]
        qpos = env.sim.data.qpos.copy()
        q = solver.solve(qpos, qpos[env.arm_qpos_indexes].copy(), target)
        assert q is not None and np.all(q >= solver.exact.lower) and np.all(q <= solver.exact.upper)
        world_pos, world_rot = env.to_world(target.position, target.rotation)
        pos, rot = solver.exact.site_pose(qpos, q)
        errors = WaypointErrors(float(np.linalg.norm(pos - world_pos)), float(geo.angle_between(rot, world_rot)), 0.0)
        assert env.sequencer.within_tolerance(errors, target)
        # the position within its 3 cm; the orientation far off, which a position-only waypoint leaves free
        assert errors.position <= 0.03 and errors.orientation > 2.0
    finally:
        env.close()
