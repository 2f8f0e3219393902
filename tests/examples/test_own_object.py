"""examples/drawer: a user's own object and task (a drawer on a slide joint) on the public WaypointEnv base,
its template validated against it and run with the servo, from Python and as the example's script."""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import pytest

from at_suite.envs import ENVS, check_env_kwargs, gym_id
from at_suite.envs.manipulation.template_action import object_body_names
from at_suite.templates import load
from at_suite.templates.errors import TemplateError

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "examples" / "drawer"
TEMPLATE = EXAMPLE / "drawer.json"


@pytest.fixture(scope="module")
def drawer_task():
    """The example module, imported from its file; its env taken out of ENVS and gymnasium afterwards."""
    import gymnasium
    from robosuite.environments.base import REGISTERED_ENVS

    spec = importlib.util.spec_from_file_location("drawer_task", EXAMPLE / "drawer_task.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    yield module
    ENVS.pop("SlideDrawer", None)
    REGISTERED_ENVS.pop("SlideDrawer", None)
    gymnasium.registry.pop(gym_id("SlideDrawer"), None)


def test_import_registers_the_env(drawer_task):
    from robosuite.environments.base import REGISTERED_ENVS

    assert ENVS["SlideDrawer"] is drawer_task.SlideDrawer
    assert REGISTERED_ENVS["SlideDrawer"] is drawer_task.SlideDrawer
    assert set(drawer_task.SlideDrawer.TASK_STATE_KEYS) == {"opening"}


def test_template_loads_and_validates_against_the_env(drawer_task):
    template = load(TEMPLATE)
    assert (template.env, template.anchor, template.action_names) == ("SlideDrawer", "cabinet_drawer", ("pull_open",))
    success = template.action("pull_open").success
    assert success is not None and not success.latches
    assert success.holds({"opening": 0.08}, True) and not success.holds({"opening": 0.05}, True)
    assert "cabinet_drawer" in object_body_names(drawer_task.CabinetObject())  # the anchor is a body of the object
    check_env_kwargs("SlideDrawer", {"template": str(TEMPLATE)})  # the env's own checks, no simulation

    data = json.loads(TEMPLATE.read_text())
    data["actions"]["pull_open"]["success"] = {"openin": {"min": 0.07}}
    with pytest.raises(TemplateError) as info:
        load(data)
    assert ("actions.pull_open.success.openin: unknown task_state key 'openin'; "
            "SlideDrawer's task_state keys: opening") in str(info.value)


@pytest.mark.slow
def test_servo_opens_the_drawer(drawer_task):
    from at_suite.agents.evaluation import evaluate
    from at_suite.agents.policies import load_policy
    from at_suite.envs.gymnasium_env import make_gymnasium_env

    env = make_gymnasium_env("SlideDrawer")
    try:
        policy, name = load_policy("servo", env.observation_spec, env=env, seed=0)
        result = evaluate(env, policy, episodes=2, seed=0, policy_name=name, progress=False)
        robosuite_env = env.unwrapped.robosuite_env
        assert robosuite_env.success_report() == {
            "source": "template", "success": {"opening": {"min": 0.07}, "hold": "at_end"}}
        assert robosuite_env.task_state()["opening"] >= 0.07
    finally:
        env.close()
    assert [ep.success for ep in result.episodes] == [True, True]
    assert all(ep.waypoints_reached == ep.n_waypoints == 8 for ep in result.episodes)


@pytest.mark.slow
def test_example_script_is_the_cli_with_the_env(tmp_path):
    out = tmp_path / "run.json"
    proc = subprocess.run([sys.executable, str(EXAMPLE / "drawer_task.py"), "run", str(TEMPLATE), "--policy", "servo",
                           "--episodes", "1", "--quiet", "--json", str(out)],
                          cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    record = json.loads(out.read_text())
    assert (record["env"], record["template"], record["action"]) == ("SlideDrawer", "drawer", "pull_open")
    assert record["success"] == {"source": "template", "success": {"opening": {"min": 0.07}, "hold": "at_end"}}
    assert record["success_rate"] == 1.0


@pytest.mark.slow
def test_at_suite_run_imports_the_example_and_runs_it(tmp_path):
    out = tmp_path / "run.json"
    proc = subprocess.run([sys.executable, "-m", "at_suite.cli", "--import", str(EXAMPLE / "drawer_task.py"), "run",
                           str(TEMPLATE), "--policy", "servo", "--episodes", "1", "--quiet", "--json", str(out)],
                          cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    record = json.loads(out.read_text())
    assert (record["env"], record["action"], record["success_rate"]) == ("SlideDrawer", "pull_open", 1.0)


def test_a_bad_import_is_one_line_and_exit_2(capsys):
    from at_suite.cli import main

    assert main(["--import", "no/such/file.py", "validate", str(TEMPLATE)]) == 2
    assert capsys.readouterr().err.strip() == "at-suite validate: --import: no such file: no/such/file.py"
    assert main(["--import", "no_such_module_xyz", "validate", str(TEMPLATE)]) == 2
    assert "--import no_such_module_xyz: ModuleNotFoundError" in capsys.readouterr().err
