"""The shipped SequentialReach agent: present with both stages' records and recipes, loaded for
``--model agent`` (and ``rl``) on SequentialReach in the fixed scene it learned, and it completes a clean
cycle on held-out seeds (of docs/results.md's benchmark)."""

import json
from pathlib import Path

import pytest

from at_suite.agents.config import load_config
from at_suite.agents.policies import (SHIPPED_AGENTS, SHIPPED_BY_LEARNING, meta_path, observation_kwargs, read_meta,
                                      resolve_model_path)
from at_suite.cli import main

ROOT = Path(__file__).resolve().parents[2]
AGENT = SHIPPED_AGENTS["SequentialReach"]
STAGE1 = AGENT.parent / "stage1"


@pytest.mark.parametrize("folder, config", [(AGENT.parent, "sequential_reach_stage2.yaml"),
                                            (STAGE1, "sequential_reach_stage1.yaml")])
def test_each_stage_ships_with_its_recipe_and_record(folder, config):
    run = json.loads((folder / "run.json").read_text())
    recorded = json.loads((folder / "config.json").read_text())
    assert load_config(ROOT / "configs" / config).to_dict() == recorded == run["config"]
    assert run["finished"] and run["steps_done"] >= recorded["total_steps"]
    assert json.loads((folder / "evaluations.json").read_text())  # its periodic evaluations


def test_the_agent_and_its_stage_1_model_record_the_scene_they_learned():
    for model in (AGENT, STAGE1 / "stage1_model.zip"):
        assert model.is_file() and meta_path(model).is_file()
        meta = read_meta(model)
        assert meta["env"] == "SequentialReach" and meta["algorithm"] == "PPO" and meta["learning"] == "rl"
        assert meta["observation_kwargs"] == {"distance_sensors": False, "joint_ranges": None,
                                              "action_range": [-1.0, 1.0], "positions": "default"}
    assert read_meta(STAGE1 / "stage1_model.zip")["env_kwargs"]["obstacles"] is False
    assert read_meta(AGENT)["env_kwargs"]["obstacles"] is True
    assert observation_kwargs("agent", "SequentialReach")["positions"] == "default"
    assert resolve_model_path("agent", "SequentialReach") == AGENT == SHIPPED_BY_LEARNING["SequentialReach"]["rl"]
    assert resolve_model_path("rl", "SequentialReach") == AGENT


@pytest.mark.slow
def test_the_agent_completes_a_clean_cycle_on_held_out_seeds(tmp_path):
    out = tmp_path / "agent.json"
    assert main(["evaluate", "--env", "SequentialReach", "--model", "agent", "--episodes", "3", "--seed", "20000",
                 "--workers", "1", "--json", str(out), "--quiet"]) == 0
    data = json.loads(out.read_text())
    assert data["policy"] == "agent" and data["episodes"] == 3
    assert data["success_rate"] > 0.0 and data["targets_found_mean"] >= 2.0, data
