"""The shipped waypoint ``rl`` model: SAC with goal relabelling on the target distribution, from the reward
alone, present with its run record and recipe (configs/waypoint_rl.yaml), loaded for ``--model rl`` on the
waypoint envs, and completing held-out WaypointReach episodes (of docs/results.md's pure-RL table)."""

import json
from pathlib import Path

import pytest

from at_suite.agents.config import load_config
from at_suite.agents.policies import SHIPPED_AGENT, SHIPPED_RL_WAYPOINT, meta_path, read_meta, resolve_model_path

ROOT = Path(__file__).resolve().parents[2]
AGENT = SHIPPED_RL_WAYPOINT
RECIPE = ROOT / "configs" / "waypoint_rl.yaml"


def test_the_rl_model_ships_with_its_recipe_and_record():
    assert AGENT.is_file() and meta_path(AGENT).is_file()
    run = json.loads((AGENT.parent / "run.json").read_text())
    config = json.loads((AGENT.parent / "config.json").read_text())
    assert load_config(RECIPE).to_dict() == config == run["config"]
    assert run["finished"] and run["steps_done"] == config["total_steps"] == 300_000
    evaluations = json.loads((AGENT.parent / "evaluations.json").read_text())
    meta = read_meta(AGENT)
    # the shipped zip is the run's best periodic evaluation, by training's own order (success, then return)
    best = max(evaluations, key=lambda e: (e["success_rate"], e["return_mean"]))
    assert best["step"] == meta["num_timesteps"] == 280_000
    assert f"step_{meta['num_timesteps']}" == meta["evaluation"]["policy"]
    # learned from the reward alone: goal relabelling, no guide, no cloning, no servo in its buffer
    assert load_config(RECIPE).learning == "rl" and "init_from" not in config
    assert config["guide"]["steps"] == 0 and config["her"]["goal_selection_strategy"] == "future"
    assert meta["env"] == "WaypointReach" and meta["algorithm"] == "SAC" and meta["learning"] == "rl"
    assert meta["goal_conditioned"] and meta["reward"]["orientation_weight"] == 1.0
    assert meta["reward"]["action_weight"] == 1.0 and meta["reward"]["reached_credit"] == 0.0
    for env in ("WaypointReach", "BallValve", "WaypointDoor"):
        assert resolve_model_path("rl", env) == AGENT
    assert resolve_model_path("agent", "WaypointReach") == SHIPPED_AGENT  # the clone measures better


@pytest.mark.slow
def test_the_rl_model_completes_held_out_target_episodes(run_episodes):
    episodes, name = run_episodes("WaypointReach", "rl", 3, 1000)  # the target distribution: 3 waypoints, 45 deg
    assert name == "rl"
    assert [e.waypoints_reached for e in episodes] == [3, 3, 3], episodes
