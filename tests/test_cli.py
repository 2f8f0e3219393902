"""``at-suite validate`` and ``at-suite show``."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
import pytest

from at_suite.cli import main
from at_suite.templates import list_templates, load, template_path

REPO = Path(__file__).resolve().parents[1]


def _write(tmp_path: Path, name: str, data) -> str:
    p = tmp_path / name
    p.write_text(data if isinstance(data, str) else json.dumps(data))
    return str(p)


def _valid() -> dict:
    return json.loads(template_path("ball_valve").read_text())


def test_validate_ok(tmp_path, capsys):
    a = _write(tmp_path, "a.json", _valid())
    assert main(["validate", a, str(template_path("door"))]) == 0
    assert capsys.readouterr().out.splitlines() == [f"{a}: OK", f"{template_path('door')}: OK"]


def test_validate_builtin_files(capsys):
    files = [str(template_path(n)) for n in list_templates()]
    assert main(["validate", *files]) == 0
    assert capsys.readouterr().out.splitlines() == [f"{f}: OK" for f in files]


def test_validate_reports_each_problem(tmp_path, capsys):
    d = _valid()
    d["colour"] = "red"
    d["objects"][0]["origin"] = {"xyz": [0, 0, 0], "quat": [0.5, 0.5, 0, 0]}
    bad = _write(tmp_path, "bad.json", d)
    good = _write(tmp_path, "good.json", _valid())
    assert main(["validate", good, bad]) == 2
    assert capsys.readouterr().out.splitlines() == [
        f"{good}: OK",
        f"{bad}: colour: unknown key",
    ]
    d.pop("colour")
    bad = _write(tmp_path, "bad2.json", d)
    assert main(["validate", bad]) == 2
    assert capsys.readouterr().out.splitlines() == [f"{bad}: objects[0].origin.quat: not a unit quaternion (norm 0.71)"]


def test_validate_invalid_json_and_missing_file(tmp_path, capsys):
    broken = _write(tmp_path, "broken.json", '{"name": \n')
    missing = str(tmp_path / "missing.json")
    assert main(["validate", broken, missing]) == 2
    out = capsys.readouterr().out.splitlines()
    assert len(out) == 2
    assert out[0].startswith(f"{broken}: invalid JSON: ") and "line 2 column 1" in out[0]
    assert out[1] == f"{missing}: no such file"


def test_validate_needs_a_file(capsys):
    assert main(["validate"]) == 2


def test_show_builtin(capsys):
    assert main(["show", "ball_valve"]) == 0
    out = capsys.readouterr().out
    t = load("ball_valve")
    lines = out.splitlines()
    assert lines[0] == "name: ball_valve"
    assert f"env: {t.env}" in lines and f"anchor: {t.anchor}" in lines
    assert any(line.startswith("  valve_body  xyz [") and "rpy [" in line for line in lines)
    assert any(line.startswith("    handle  xyz [") for line in lines), "children indented under parents"
    for a in t.actions:
        assert any(line.startswith(f"  {a.name}") for line in lines)
        for spec in a.waypoints_spec:
            assert spec.label in out
    assert "open (0.080)" in out and "closed (0.000)" in out and "pos " in out


def test_show_resolves_waypoints_in_root_frame(tmp_path, capsys):
    d = {
        "format_version": 1, "name": "t", "env": "BallValve", "anchor": "root",
        "objects": [{"name": "a", "origin": {"xyz": [1, 0, 0], "rpy": [0, 0, 1.5707963267948966]}}],
        "actions": {"go": {"waypoints": [
            {"label": "p", "frame": "a", "origin": {"xyz": [0.5, 0, 0], "quat": [1, 0, 0, 0]}, "gripper": 0.04,
             "tolerance": {"orientation": 0.1}}]}},
    }
    f = _write(tmp_path, "t.json", d)
    assert main(["show", f]) == 0
    row = [line for line in capsys.readouterr().out.splitlines() if line.strip().startswith("0 ")][0]
    assert row.split()[:3] == ["0", "p", "a"]
    assert "[1.000, 0.500, 0.000]" in row and "[0.0, 0.0, 90.0]" in row
    assert "0.040" in row and "pos 0.05 m" in row and "ori 5.7 deg" in row and "grip -" in row


def test_show_json(capsys):
    assert main(["show", "door", "--json"]) == 0
    assert load(json.loads(capsys.readouterr().out)) == load("door")


def test_show_invalid(tmp_path, capsys):
    d = _valid()
    d.pop("env")
    f = _write(tmp_path, "x.json", d)
    assert main(["show", f]) == 2
    assert capsys.readouterr().err.splitlines() == [f"{f}: env: missing required key"]
    assert main(["show", "no_such_template"]) == 2


def test_no_command_and_help(capsys):
    assert main([]) == 2
    assert main(["--help"]) == 0
    assert "validate" in capsys.readouterr().out


@pytest.mark.slow
def test_python_dash_m(tmp_path):
    for module in ("at_suite.cli", "at_suite"):
        r = subprocess.run([sys.executable, "-m", module, "validate", str(template_path("door"))],
                           capture_output=True, text=True, cwd=REPO,
                           env={"PYTHONPATH": str(REPO), "PATH": "/usr/bin:/bin"})
        assert r.returncode == 0, r.stderr
        assert r.stdout.strip().endswith(": OK")


# ------------------------------------------------------------------------------------------ run / evaluate

RUN_KEYS = {"env", "template", "action", "policy", "episodes", "success_rate", "return_mean", "return_std",
            "per_episode"}
EPISODE_KEYS = {"success", "return", "steps", "waypoints_reached"}


@pytest.mark.slow
def test_run_servo_writes_documented_json(tmp_path, capsys):
    out = tmp_path / "r.json"
    rc = main(["run", "ball_valve", "--action", "push_turn", "--policy", "servo", "--episodes", "1", "--seed", "3",
               "--json", str(out), "--quiet"])
    assert rc == 0
    data = json.loads(out.read_text())
    assert RUN_KEYS <= set(data)
    assert (data["env"], data["template"], data["action"], data["policy"], data["episodes"]) == \
        ("BallValve", "ball_valve", "push_turn", "servo", 1)
    assert EPISODE_KEYS <= set(data["per_episode"][0])
    assert data["per_episode"][0]["success"] is True and data["success_rate"] == 1.0
    labels = [w.label or f"#{w.index}" for w in load("ball_valve").action("push_turn").waypoints()]
    assert data["per_episode"][0]["waypoint_labels"] == labels
    assert "success 100%" in capsys.readouterr().out


@pytest.mark.parametrize("argv, needle", [
    (["run", "ball_valve", "--action", "nope", "--policy", "servo"], "nope"),
    (["run", "no_such_template.json", "--policy", "servo"], "no_such_template.json"),
    (["run", "ball_valve", "--policy", "servo", "--episodes", "0"], "--episodes"),
    (["run", "ball_valve", "--policy", "/nonexistent/model.zip", "--episodes", "1"], "model"),
    (["evaluate", "--model", "servo", "--env", "WaypointDoor", "--template", "ball_valve"], "BallValve"),
    (["evaluate", "--model", "servo", "--env", "NoSuchEnv"], "NoSuchEnv"),
])
def test_run_and_evaluate_bad_arguments_one_line_exit_2(argv, needle, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0], err
