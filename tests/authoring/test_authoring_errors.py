"""The errors a template author meets first: an anchor that is not in the scene, a missing template
file; and the docs' worked example (tests/fixtures/authoring_valve_nudge.json) running with the servo."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import robosuite

from at_suite.cli import main
from at_suite.envs.manipulation.template_action import AnchorError
from at_suite.errors import ATSuiteError
from at_suite.templates import TemplateError, load, template_path

EXAMPLE = Path(__file__).resolve().parents[1] / "fixtures" / "authoring_valve_nudge.json"
VALVE_BODIES = "valve_main, valve_handle"


def _with_anchor(tmp_path: Path, anchor: str) -> Path:
    d = json.loads(template_path("ball_valve").read_text())
    d["anchor"] = anchor
    f = tmp_path / "moved.json"
    f.write_text(json.dumps(d))
    return f


def test_an_anchor_missing_from_the_scene_names_it_and_lists_the_bodies(tmp_path):
    with pytest.raises(AnchorError) as info:
        robosuite.make("BallValve", template=str(_with_anchor(tmp_path, "valve_nope")), has_renderer=False,
                       has_offscreen_renderer=False, use_camera_obs=False)
    e = info.value
    assert isinstance(e, ATSuiteError) and isinstance(e, ValueError)
    assert str(e) == ("template: anchor 'valve_nope' of template 'ball_valve' is not a body of BallValve; "
                      f"its objects' bodies: {VALVE_BODIES}")
    assert (e.anchor, e.template, e.env_name, e.bodies) == ("valve_nope", "ball_valve", "BallValve",
                                                            ("valve_main", "valve_handle"))


def test_an_anchor_missing_from_the_scene_is_one_line_exit_2(tmp_path, capsys):
    f = _with_anchor(tmp_path, "valve_nope")
    assert main(["run", str(f), "--policy", "servo", "--episodes", "1", "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["at-suite run: template: anchor 'valve_nope' of template 'ball_valve' is not a body of "
                   f"BallValve; its objects' bodies: {VALVE_BODIES}"]


def test_a_missing_template_file_is_named(tmp_path):
    missing = tmp_path / "my_valve.json"
    for given in (missing, str(missing)):
        with pytest.raises(TemplateError) as info:
            load(given)
        assert str(info.value) == f"no such file: {missing}" and info.value.source == str(missing)
    with pytest.raises(TemplateError, match="^no such file: my_valve.json$"):
        robosuite.make("BallValve", template="my_valve.json")


def test_a_missing_template_file_is_named_once_by_the_cli(tmp_path, capsys):
    missing = str(tmp_path / "my_valve.json")
    assert main(["run", missing, "--policy", "servo"]) == 2
    assert capsys.readouterr().err.strip().splitlines() == [f"at-suite run: no such file: {missing}"]
    assert main(["show", missing]) == 2
    assert capsys.readouterr().err.strip().splitlines() == [f"no such file: {missing}"]


@pytest.mark.slow
def test_the_worked_example_runs_with_the_servo(tmp_path, capsys):
    out = tmp_path / "run.json"
    assert main(["run", str(EXAMPLE), "--policy", "servo", "--episodes", "1", "--horizon", "150", "--quiet",
                 "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    assert data["success"]["source"] == "template" and data["success_rate"] == 1.0
    episode = data["per_episode"][0]
    assert episode["waypoints_reached"] == episode["n_waypoints"] == 6
    assert episode["waypoint_labels"] == ["above grasp", "grasp", "close", "turn 30 deg", "release", "withdraw"]
    assert 0.4 < episode["task_state"]["handle_angle"] < 0.7  # about 30 deg: the lever followed the fingers
