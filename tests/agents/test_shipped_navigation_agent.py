"""The shipped Navigation agent: present with its run record and recipe, loaded for ``--model agent`` on
Navigation, and it reaches the goal on fixed held-out seeds (of docs/results.md's benchmark)."""

import json
from pathlib import Path

import pytest

from at_suite.agents.config import load_config
from at_suite.agents.policies import SHIPPED_AGENTS, meta_path, read_meta
from at_suite.cli import main

ROOT = Path(__file__).resolve().parents[2]
AGENT = SHIPPED_AGENTS["Navigation"]


def test_the_navigation_agent_ships_with_its_recipe_and_record():
    assert AGENT.is_file() and meta_path(AGENT).is_file()
    run = json.loads((AGENT.parent / "run.json").read_text())
    config = json.loads((AGENT.parent / "config.json").read_text())
    assert load_config(ROOT / "configs" / "navigation.yaml").to_dict() == config == run["config"]
    assert run["finished"] and run["steps_done"] == config["total_steps"] == 500_000
    assert run["wall_time"] < 2 * 3600  # the budget
    evaluations = json.loads((AGENT.parent / "evaluations.json").read_text())
    assert evaluations and all("collision_rate" in e for e in evaluations)
    meta = read_meta(AGENT)
    assert meta["env"] == "Navigation" and meta["algorithm"] == "TD3" and meta["reward"] is None
    assert config["exploration"]["random_near_obstacle"]["probability"] == 0.15


@pytest.mark.slow
def test_the_navigation_agent_reaches_the_goal_on_held_out_seeds(tmp_path):
    out = tmp_path / "agent.json"
    assert main(["evaluate", "--env", "Navigation", "--model", "agent", "--episodes", "5", "--seed", "20000",
                 "--json", str(out), "--quiet"]) == 0
    data = json.loads(out.read_text())
    assert data["policy"] == "agent" and data["episodes"] == 5
    assert data["success_rate"] == 1.0 and data["collision_rate"] == 0.0, data
