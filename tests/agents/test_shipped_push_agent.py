"""The shipped Push agent: present with its run record and recipe, loaded for ``--model agent`` on Push,
and it pushes the disc to the goal on fixed held-out seeds (of docs/results.md's benchmark)."""

import json
from pathlib import Path

import pytest

from at_suite.agents.config import load_config
from at_suite.agents.policies import SHIPPED_AGENTS, load_policy, meta_path, observation_kwargs, read_meta
from at_suite.cli import main
from at_suite.envs.gymnasium_env import make_gymnasium_env

ROOT = Path(__file__).resolve().parents[2]
AGENT = SHIPPED_AGENTS["Push"]


def test_the_push_agent_ships_with_its_recipe_and_record():
    assert AGENT.is_file() and meta_path(AGENT).is_file()
    run = json.loads((AGENT.parent / "run.json").read_text())
    config = json.loads((AGENT.parent / "config.json").read_text())
    assert load_config(ROOT / "configs" / "push.yaml").to_dict() == config == run["config"]
    assert run["finished"] and run["steps_done"] == config["total_steps"]
    assert json.loads((AGENT.parent / "evaluations.json").read_text())  # its periodic evaluations
    meta = read_meta(AGENT)
    assert meta["env"] == "Push" and meta["algorithm"] == "SAC" and meta["reward"] is None
    assert observation_kwargs("agent", "Push") == meta["observation_kwargs"] == {"action_repr": "vector"}
    assert config["guide"]["steps"] == 0  # learned from the reward alone: no guide, no cloning


@pytest.mark.slow
def test_the_push_agent_reaches_the_goal_on_held_out_seeds(tmp_path):
    out = tmp_path / "agent.json"
    assert main(["evaluate", "--env", "Push", "--robot", "UR5e", "--model", "agent", "--episodes", "3",
                 "--seed", "20000", "--json", str(out), "--quiet"]) == 0
    data = json.loads(out.read_text())
    assert data["policy"] == "agent" and data["episodes"] == 3
    assert data["success_rate"] == 1.0 and data["invalid_action_rate"] == 0.0, data
    env = make_gymnasium_env("Push", action_repr="vector")
    try:
        model, name = load_policy("agent", env.observation_spec, env=env)
        assert name == "agent" and model.action_space.low.tolist() == [-1.0, -1.0]
    finally:
        env.close()
