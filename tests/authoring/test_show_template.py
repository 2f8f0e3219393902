"""``at-suite show TEMPLATE`` prints what an author states beyond the waypoints: each action's ``success`` (as the
template writes it, or ``env default``) and each object's body binding (``body``, tracked or placed at reset)."""

from __future__ import annotations

import copy
import json
from pathlib import Path

from at_suite.cli import main
from at_suite.templates import dump, load

EXAMPLE = Path(__file__).resolve().parents[1] / "fixtures" / "authoring_valve_nudge.json"


def _show(capsys, target) -> list[str]:
    assert main(["show", str(target)]) == 0
    return capsys.readouterr().out.splitlines()


def test_show_prints_the_success_as_the_template_writes_it(capsys):
    lines = _show(capsys, EXAMPLE)
    i = lines.index("  nudge_30: " + load(EXAMPLE).action("nudge_30").description)
    assert lines[i + 1] == ('    success: {"all": ["waypoints", {"handle_angle": {"min": 0.35, "max": 0.7}}], '
                            '"hold": "at_end"}')


def test_show_prints_env_default_for_an_action_without_success(capsys):
    lines = _show(capsys, "door")
    t = load("door")
    for a in t.actions:
        i = next(k for k, line in enumerate(lines) if line.startswith(f"  {a.name}"))
        assert lines[i + 1] == "    success: env default"


def test_show_prints_each_objects_body_and_whether_it_tracks(tmp_path, capsys):
    d = copy.deepcopy(dump(load("ball_valve")))
    d["objects"][0]["body"] = "valve_main"
    d["objects"][1].update(body="valve_handle", track=True)
    d["actions"]["grasp_turn"]["success"] = {"handle_angle": {"min": 1.5}}
    f = tmp_path / "live.json"
    f.write_text(json.dumps(d))
    lines = _show(capsys, f)
    body = next(line for line in lines if line.startswith("  valve_body  xyz ["))
    handle = next(line for line in lines if line.startswith("    handle  xyz ["))
    assert body.endswith("  body valve_main (placed at reset)")
    assert handle.endswith("  body valve_handle (tracked)")
    assert '    success: {"handle_angle": {"min": 1.5}}' in lines
    plain = _show(capsys, "ball_valve")
    assert not any("  body " in line for line in plain)
