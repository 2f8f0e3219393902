"""``at-suite validate`` and ``at-suite show``."""

from __future__ import annotations

import json
import os
import signal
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
    assert data["model"] is None  # a named policy: no model file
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


# ------------------------------------------------------------------------------------------ bad input fails first

class _Task:
    template_name, action_name = "ball_valve", "push_turn"

    def waypoint_labels(self):
        return ("a",)

    def task_state(self):
        return {}


class _FakeEnv:
    """One-step episodes; ``position_error`` is what each step reports (inf to test non-finite output)."""

    render_mode = None
    env_name = "BallValve"
    metadata = {"render_fps": 20}
    observation_spec = None

    def __init__(self, position_error=0.0):
        self.robosuite_env = _Task()
        self.position_error = position_error

    @property
    def unwrapped(self):
        return self

    def reset(self, seed=None):
        return 0.0, {}

    def step(self, action):
        info = {"events": [("reached", 0, 1)], "is_success": True, "waypoints_reached": 1, "n_waypoints": 1,
                "position_error": self.position_error, "orientation_error": 0.0, "gripper_error": 0.0}
        return 0.0, 1.0, True, False, info

    def close(self):
        pass


class _Policy:
    """Acts; raises KeyboardInterrupt (Ctrl-C) at its ``interrupt_at``-th call."""

    def __init__(self, interrupt_at=None, signal_at=None):
        self.calls, self.interrupt_at, self.signal_at = 0, interrupt_at, signal_at

    def predict(self, obs, deterministic=True):
        self.calls += 1
        if self.calls == self.interrupt_at:
            raise KeyboardInterrupt
        if self.calls == self.signal_at:  # as a scheduler stops a job
            os.kill(os.getpid(), signal.SIGTERM)
        return 0.0, None


def _fake_run(monkeypatch, env=None, policy=None):
    """``run``/``evaluate`` on a fake env and policy (no simulation)."""
    import at_suite.agents.policies as policies
    import at_suite.envs.gymnasium_env as gymnasium_env

    monkeypatch.setattr(gymnasium_env, "make_gymnasium_env", lambda *a, **k: env or _FakeEnv())
    monkeypatch.setattr(policies, "load_policy", lambda *a, **k: (policy or _Policy(), "fake"))


def _no_env(monkeypatch):
    """Fail the test if an env is built: the argument must be refused before any work."""
    import at_suite.envs.gymnasium_env as gymnasium_env

    def boom(*a, **k):
        raise AssertionError("an env was built before the bad argument was reported")

    monkeypatch.setattr(gymnasium_env, "make_gymnasium_env", boom)


def _one_error_line(capsys) -> str:
    captured = capsys.readouterr()
    err = captured.err.strip().splitlines()
    assert len(err) == 1, err
    assert captured.out == "", captured.out
    return err[0]


def _files(root: Path) -> set[Path]:
    return set(root.rglob("*"))


# --workers 1: the fakes below replace the env and policy in this process only
_RUN = ["run", "ball_valve", "--policy", "servo", "--episodes", "1", "--quiet", "--workers=1"]
_EVALUATE = ["evaluate", "--model", "servo", "--env", "BallValve", "--episodes", "1", "--quiet", "--workers=1"]


@pytest.mark.parametrize("command", [_RUN, _EVALUATE], ids=["run", "evaluate"])
@pytest.mark.parametrize("option, where, message", [
    ("--json", "file/r.json", "--json: cannot create {p}: {tmp}/file is not a directory"),
    ("--json", "dir", "--json: {p} is a directory"),
    ("--video", "file/v.mp4", "--video: cannot create {p}: {tmp}/file is not a directory"),
    ("--video", "dir.mp4", "--video: {p} is a directory"),
    ("--video", "v.avi", "--video: {p} must end with .mp4"),
])
def test_output_paths_are_checked_before_any_episode(command, option, where, message, tmp_path, monkeypatch, capsys):
    (tmp_path / "file").write_text("x")
    (tmp_path / "dir").mkdir()
    (tmp_path / "dir.mp4").mkdir()
    before = _files(tmp_path)
    _no_env(monkeypatch)
    p = tmp_path / where
    assert main([*command, option, str(p)]) == 2
    assert _one_error_line(capsys) == f"at-suite {command[0]}: " + message.format(p=p, tmp=tmp_path)
    assert _files(tmp_path) == before


def test_output_path_in_a_directory_nobody_may_write(monkeypatch, capsys):
    """/sys refuses new files even to root (os.access would say yes to root); the probe finds out."""
    if not Path("/sys").is_dir():
        pytest.skip("needs Linux /sys")
    _no_env(monkeypatch)
    assert main([*_RUN, "--json", "/sys/at-suite-test/r.json"]) == 2
    line = _one_error_line(capsys)
    assert line.startswith("at-suite run: --json: cannot write to /sys ("), line


def test_a_write_that_fails_late_is_one_line_naming_the_file(tmp_path, monkeypatch, capsys):
    """An OSError from a writer after the up-front check passed (the disk changed meanwhile): one line, exit 2,
    no temporary file left."""
    import at_suite.outputs as outputs

    _fake_run(monkeypatch)
    monkeypatch.setattr(outputs, "check_writable", lambda path, name, suffixes=None: Path(path))
    (tmp_path / "r.json").mkdir()
    assert main([*_RUN, "--json", str(tmp_path / "r.json")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"at-suite run: {tmp_path / 'r.json'}: "), err
    assert [p.name for p in tmp_path.iterdir()] == ["r.json"]


@pytest.mark.parametrize("stop", [{"interrupt_at": 3}, {"signal_at": 3}], ids=["ctrl-c", "sigterm"])
@pytest.mark.parametrize("command", [_RUN, _EVALUATE], ids=["run", "evaluate"])
def test_a_stop_writes_the_finished_episodes_marked_interrupted(command, stop, tmp_path, monkeypatch, capsys):
    """Ctrl-C, or SIGTERM as a scheduler sends it, at the third step: the two finished episodes are written."""
    _fake_run(monkeypatch, policy=_Policy(**stop))
    sigterm_handler = signal.getsignal(signal.SIGTERM)
    out = tmp_path / "r.json"
    argv = [a for a in command if a not in ("--episodes", "1")]
    assert main([*argv, "--episodes", "5", "--json", str(out)]) == 130
    data = json.loads(out.read_text())
    assert data["interrupted"] is True and data["episodes"] == 2 and len(data["per_episode"]) == 2
    captured = capsys.readouterr()
    assert captured.err.strip().splitlines() == [f"at-suite {command[0]}: interrupted after 2/5 episodes"]
    assert f"wrote {out}" in captured.out
    assert [p.name for p in tmp_path.iterdir()] == ["r.json"]
    assert signal.getsignal(signal.SIGTERM) is sigterm_handler  # the handler is restored


def test_results_json_has_null_and_a_reason_for_non_finite_numbers(tmp_path, monkeypatch):
    _fake_run(monkeypatch, env=_FakeEnv(position_error=float("inf")))
    out = tmp_path / "r.json"
    assert main([*_RUN, "--json", str(out)]) == 0
    data = json.loads(out.read_text(), parse_constant=lambda c: pytest.fail(f"{c} in the results JSON"))
    assert data["per_episode"][0]["final_position_error"] is None
    assert data["final_position_error_median"] is None
    assert data["non_finite"] == {"final_position_error_median": "inf", "per_episode[0].final_position_error": "inf"}


def test_a_waypoint_out_of_range_is_refused_naming_the_bound(tmp_path, monkeypatch, capsys):
    d = _valid()
    action = next(iter(d["actions"]))
    d["actions"][action]["waypoints"][0]["origin"]["xyz"] = [1e308, 0, 0]
    f = _write(tmp_path, "far.json", d)
    problem = f"actions.{action}.waypoints[0].origin.xyz[0]: 1e+308 is outside [-10, 10] m"
    assert main(["validate", f]) == 2
    assert capsys.readouterr().out.splitlines() == [f"{f}: {problem}"]
    _no_env(monkeypatch)
    assert main(["run", f, "--policy", "servo", "--json", str(tmp_path / "r.json")]) == 2
    assert _one_error_line(capsys) == f"at-suite run: {f}: {problem}"
    assert not (tmp_path / "r.json").exists()


@pytest.mark.parametrize("argv, message", [
    ([*_RUN, "--seed", "-1"], "argument --seed: must be >= 0, got -1"),
    ([*_RUN, "--horizon", "0"], "argument --horizon: must be >= 1, got 0"),
    ([*_RUN, "--horizon", "-5"], "argument --horizon: must be >= 1, got -5"),
    ([*_RUN, "--horizon", "ten"], "argument --horizon: expected an integer, got 'ten'"),
    ([*_RUN, "--video-episodes", "-1"], "argument --video-episodes: must be >= 1, got -1"),
    ([*_RUN, "--episodes", "0"], "argument --episodes: must be >= 1, got 0"),
    ([*_RUN, "--json", ""], "argument --json: empty path"),
    ([*_EVALUATE, "--seed", "-1"], "argument --seed: must be >= 0, got -1"),
    (["train", "--config", "x.yaml", "--steps", "0"], "argument --steps: must be >= 1, got 0"),
    (["train", "--config", "x.yaml", "--seed", "-2"], "argument --seed: must be >= 0, got -2"),
    (["train", "--config", ""], "argument --config: empty path"),
])
def test_arguments_out_of_range_are_argparse_errors(argv, message, monkeypatch, capsys):
    _no_env(monkeypatch)
    assert main(argv) == 2
    assert _one_error_line(capsys) == f"at-suite {argv[0]}: {message} (see at-suite {argv[0]} --help)"


@pytest.mark.parametrize("argv, message", [
    ([*_EVALUATE, "--env-kwarg", "horizon=50"], "argument --env-kwarg: horizon: give it with --horizon"),
    ([*_EVALUATE, "--env-kwarg", "robots=UR5e"], "argument --env-kwarg: robots: give it with --robot"),
    ([*_RUN, "--env-kwarg", "template=door"], "argument --env-kwarg: template: give it with TEMPLATE / --template"),
    ([*_EVALUATE, "--env-kwarg", "n_waypoints"],
     "argument --env-kwarg: expected KEY=VALUE with KEY an argument name, got 'n_waypoints'"),
    ([*_EVALUATE, "--env-kwarg", "=3"], "argument --env-kwarg: expected KEY=VALUE with KEY an argument name, got '=3'"),
])
def test_bad_env_kwargs_are_argparse_errors(argv, message, monkeypatch, capsys):
    _no_env(monkeypatch)
    assert main(argv) == 2
    assert _one_error_line(capsys) == f"at-suite {argv[0]}: {message} (see at-suite {argv[0]} --help)"


@pytest.mark.parametrize("text, expected", [
    ("n_waypoints=1", ("n_waypoints", 1)), ("orientation_tolerance=null", ("orientation_tolerance", None)),
    ("orientation_cone=0.79", ("orientation_cone", 0.79)), ("terminate_on_success=true", ("terminate_on_success", True)),
    ("workspace=[[0, 1], [0, 1], [1, 2]]", ("workspace", [[0, 1], [0, 1], [1, 2]])),
    ("observation=full", ("observation", "full")), ("label=", ("label", "")), ("note=a: b: c", ("note", "a: b: c")),
])
def test_env_kwarg_values_are_read_as_yaml(text, expected):
    from at_suite.cli import env_kwarg

    assert env_kwarg(text) == expected


@pytest.mark.parametrize("kwarg, message", [
    ("n_waypoint=1", "--env-kwarg n_waypoint: unknown argument of WaypointReach"),
    ("n_waypoints=x", "--env-kwarg n_waypoints: expected a positive integer, got 'x'"),
])
def test_env_kwargs_the_env_refuses_are_named_as_the_option(kwarg, message, capsys):
    argv = ["evaluate", "--model", "servo", "--env", "WaypointReach", "--episodes", "1", "--quiet", "--workers=1"]
    assert main([*argv, "--env-kwarg", kwarg]) == 2
    assert _one_error_line(capsys) == f"at-suite evaluate: {message}"


def test_env_kwargs_reach_the_env_and_a_models_layout_wins_loudly(tmp_path, capsys):
    out = tmp_path / "r.json"
    argv = ["evaluate", "--model", "servo", "--env", "WaypointReach", "--episodes", "1", "--quiet", "--workers=1"]
    assert main([*argv, "--env-kwarg", "n_waypoints=2", "--horizon", "5", "--json", str(out)]) == 0
    episode = json.loads(out.read_text())["per_episode"][0]
    assert (episode["n_waypoints"], episode["steps"]) == (2, 5)
    capsys.readouterr()
    model = ["evaluate", "--model", "rl", "--env", "WaypointReach", "--episodes", "1", "--quiet", "--workers=1"]
    assert main([*model, "--env-kwarg", "observation=relative"]) == 2
    assert _one_error_line(capsys) == "at-suite evaluate: --env-kwarg observation: rl needs observation='full'"


def test_a_lone_surrogate_is_refused_at_load_not_when_printed(tmp_path, capsys):
    d = _valid()
    d["name"] = "\ud800"
    f = tmp_path / "s.json"
    f.write_text(json.dumps(d))  # json.dumps escapes it: the file is plain ASCII
    problem = "name: not valid Unicode text: lone surrogate '\\ud800' at character 0"
    assert main(["show", str(f)]) == 2
    assert capsys.readouterr().err.splitlines() == [f"{f}: {problem}"]
    assert main(["validate", str(f)]) == 2
    assert capsys.readouterr().out.splitlines() == [f"{f}: {problem}"]


def test_a_directory_is_named_as_one(tmp_path, capsys):
    d = tmp_path / "templates"
    d.mkdir()
    assert main(["show", str(d)]) == 2
    assert capsys.readouterr().err.splitlines() == [f"{d}: is a directory, not a template file"]
    assert main(["validate", str(d)]) == 2
    assert capsys.readouterr().out.splitlines() == [f"{d}: is a directory, not a template file"]
    assert main(["train", "--config", str(d)]) == 2
    assert _one_error_line(capsys) == f"at-suite train: {d}: is a directory, not a config file"


def test_a_binary_config_is_one_line(tmp_path, capsys):
    f = tmp_path / "c.yaml"
    f.write_bytes(b"\x89PNG\r\n\x1a\n\xff\xfe\x00")
    assert main(["train", "--config", str(f)]) == 2
    assert _one_error_line(capsys) == f"at-suite train: {f}: not a YAML/JSON text file (not UTF-8 at byte 0)"


def test_train_out_or_resume_on_a_regular_file_is_one_line(tmp_path, capsys):
    f = tmp_path / "taken"
    f.write_text("x")
    cfg = _write(tmp_path, "c.json", {"total_steps": 10})
    assert main(["train", "--config", cfg, "--out", str(f)]) == 2
    assert _one_error_line(capsys) == f"at-suite train: --out: {f} is a file, not a directory"
    assert main(["train", "--resume", str(f)]) == 2
    assert _one_error_line(capsys) == f"at-suite train: --resume: {f}: not a directory"
    assert f.read_text() == "x"


def test_json_and_video_on_one_path_are_refused_before_any_work(tmp_path, monkeypatch, capsys):
    _no_env(monkeypatch)
    same = str(tmp_path / "r.mp4")
    assert main([*_RUN, "--json", same, "--video", same]) == 2
    assert _one_error_line(capsys) == f"at-suite run: --video: {same} is also the --json file; give each its own path"
    assert list(tmp_path.iterdir()) == []


class _RenderingEnv(_FakeEnv):
    render_mode = "rgb_array"

    def render(self):
        import numpy as np

        return np.zeros((16, 16, 3), dtype=np.uint8)


def test_a_stop_before_the_videos_last_episode_says_no_video_was_written(tmp_path, monkeypatch, capsys):
    _fake_run(monkeypatch, env=_RenderingEnv(), policy=_Policy(interrupt_at=2))
    out, video = tmp_path / "r.json", tmp_path / "r.mp4"
    argv = [a for a in _RUN if a not in ("--episodes", "1")]
    assert main([*argv, "--episodes", "5", "--json", str(out), "--video", str(video), "--video-episodes", "3"]) == 130
    captured = capsys.readouterr()
    assert captured.err.strip().splitlines() == [
        "at-suite run: interrupted after 1/5 episodes",
        "at-suite run: no video written (interrupted before its 3 episode(s) ended)"]
    assert f"wrote {video}" not in captured.out and not video.exists()
    assert json.loads(out.read_text())["episodes"] == 1


@pytest.mark.parametrize("extra, needle", [
    (["--scale", "-1"], "push.scale"),
    (["--margin", "0"], "push.margin"),
    (["--episodes", "0"], "--episodes"),
])
def test_train_pushes_bad_options_are_one_line_before_any_episode(extra, needle, tmp_path, capsys):
    assert main(["train-pushes", "--out", str(tmp_path / "run"), *extra]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0], err
    assert not (tmp_path / "run").exists()
