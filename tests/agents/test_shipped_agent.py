"""The shipped waypoint agent: present with its run record, loads for every env, runs every template."""

import json

import pytest

from at_suite.agents.policies import SHIPPED_AGENT, load_policy, meta_path, read_meta
from at_suite.cli import main
from at_suite.envs.gymnasium_env import make_gymnasium_env
from at_suite.templates import list_templates, load

RUN_KEYS = {"env", "template", "action", "policy", "episodes", "success_rate", "return_mean", "return_std",
            "per_episode"}
EPISODE_KEYS = {"success", "return", "steps", "waypoints_reached"}
TEMPLATE_ACTIONS = [(name, action) for name in list_templates() for action in load(name).action_names]


def test_shipped_agent_has_its_run_record_and_layout():
    assert SHIPPED_AGENT.is_file() and meta_path(SHIPPED_AGENT).is_file()
    run = json.loads((SHIPPED_AGENT.parent / "run.json").read_text())
    meta = read_meta(SHIPPED_AGENT)
    assert meta["env"] == "WaypointReach" and meta["algorithm"] == "SAC"
    assert run["config"]["env"] == "WaypointReach" and run["finished"]
    # steps_done is the run's total, resumed steps included. A run resumed from a directory without
    # run.json (the shipped one: the clone's checkpoint) restarts its wall clock: the evaluations'
    # wall time drops there, and the time before the drop is added
    evaluations = json.loads((SHIPPED_AGENT.parent / "evaluations.json").read_text())
    walls = [e["wall_time"] for e in evaluations]
    wall_before = sum(a for a, b in zip(walls, walls[1:]) if b < a)
    assert 0 < run["steps_done"] <= 300_000 and wall_before + run["wall_time"] < 90 * 60
    env = make_gymnasium_env("WaypointReach", **meta["observation_kwargs"])
    assert meta["observation_layout"] == env.observation_spec.to_list()
    model, name = load_policy("agent", env.observation_spec)
    assert name == "agent" and model.observation_space.shape == (env.observation_spec.size,)
    env.close()


@pytest.mark.parametrize("template,action", TEMPLATE_ACTIONS, ids=[f"{t}:{a}" for t, a in TEMPLATE_ACTIONS])
def test_shipped_agent_runs_each_template_with_documented_json(template, action, tmp_path):
    out = tmp_path / "r.json"
    # the default policy is the shipped agent: no task-specific model anywhere
    assert main(["run", template, "--action", action, "--episodes", "2", "--seed", "0", "--json", str(out),
                 "--quiet", "--horizon", "60"]) == 0
    data = json.loads(out.read_text())
    assert RUN_KEYS <= set(data) and data["policy"] == "agent" and data["episodes"] == 2
    assert (data["template"], data["action"]) == (template, action)
    for ep in data["per_episode"]:
        assert EPISODE_KEYS <= set(ep) and ep["steps"] == 60
        assert ep["waypoints_reached"] >= 0 and isinstance(ep["success"], bool)
