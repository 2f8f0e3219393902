"""The shipped waypoint ``rl`` model: the weight interpolation of two SAC models learned from the reward alone
with goal relabelling (the base, configs/waypoint_rl.yaml, and its door fine-tune,
configs/waypoint_rl_door_budget.yaml), each present with its run record and recipe, within 300k env steps
together, loaded for ``--model rl`` on the waypoint envs, and completing held-out WaypointReach episodes
(of docs/results.md's pure-RL table)."""

import json
from pathlib import Path

import pytest
import torch

from at_suite.agents.config import load_config
from at_suite.agents.checkpoints import file_sha256, read_unit
from at_suite.agents.interpolation import interpolate_weights
from at_suite.agents.policies import (SHIPPED_PUSH_WAYPOINT, SHIPPED_RL_WAYPOINT, SHIPPED_RL_WAYPOINT_BASE,
                                      SHIPPED_RL_WAYPOINT_DOOR, meta_path, read_meta, resolve_model_path, zip_weights)

ROOT = Path(__file__).resolve().parents[2]
AGENT = SHIPPED_RL_WAYPOINT_BASE
RECIPE = ROOT / "configs" / "waypoint_rl.yaml"
DOOR_RECIPE = ROOT / "configs" / "waypoint_rl_door_budget.yaml"
ALPHA = 0.75


def test_the_base_ships_with_its_recipe_and_record():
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


def test_the_door_fine_tune_ships_with_its_recipe_and_record():
    folder = SHIPPED_RL_WAYPOINT_DOOR.parent
    run = json.loads((folder / "run.json").read_text())
    config = json.loads((folder / "config.json").read_text())
    assert load_config(DOOR_RECIPE).to_dict() == config == run["config"]
    # started from the base's file, the reward alone after: no guide, no cloning
    assert (ROOT / config["init_from"]).resolve() == SHIPPED_RL_WAYPOINT_BASE
    assert load_config(DOOR_RECIPE).learning == "rl" and config["guide"]["steps"] == 0
    assert {m["env"] for m in config["mix_envs"]} == {"WaypointDoor"}
    meta = read_meta(SHIPPED_RL_WAYPOINT_DOOR)
    assert meta["learning"] == "rl" and meta["num_timesteps"] == 12_000 and meta["goal_conditioned"]
    evaluations = {e["step"] for e in json.loads((folder / "evaluations.json").read_text())}
    assert 12_000 in evaluations  # the run's periodic evaluation of this checkpoint


def test_the_rl_model_is_the_interpolation_of_the_two_within_the_budget():
    unit = read_unit(SHIPPED_RL_WAYPOINT)
    assert unit is not None
    unit.verify()
    meta = read_meta(SHIPPED_RL_WAYPOINT)
    record = meta["interpolation"]
    assert record["alpha"] == ALPHA and meta["learning"] == "rl"
    assert record["base"]["sha256"] == file_sha256(SHIPPED_RL_WAYPOINT_BASE)
    assert record["tuned"]["sha256"] == file_sha256(SHIPPED_RL_WAYPOINT_DOOR)
    # issue #16's budget counts every env step of the lineage: the base's and the fine-tune's
    assert record["base"]["num_timesteps"] + record["tuned"]["num_timesteps"] == 292_000 <= 300_000
    expected = interpolate_weights(zip_weights(SHIPPED_RL_WAYPOINT_BASE), zip_weights(SHIPPED_RL_WAYPOINT_DOOR), ALPHA)
    shipped = zip_weights(SHIPPED_RL_WAYPOINT)
    assert shipped.keys() == expected.keys() and all(torch.equal(shipped[k], expected[k]) for k in shipped)
    for env in ("WaypointReach", "BallValve", "WaypointDoor"):
        assert resolve_model_path("rl", env) == SHIPPED_RL_WAYPOINT
    assert resolve_model_path("agent", "WaypointReach") == SHIPPED_PUSH_WAYPOINT  # rl-push measures better


@pytest.mark.slow
def test_the_rl_model_completes_held_out_target_episodes(run_episodes):
    # the target distribution: 3 waypoints, 45 deg; 93% of seeds 1000-1099 in docs/results.md
    episodes, name = run_episodes("WaypointReach", "rl", 10, 1000)
    assert name == "rl"
    assert sum(e.success for e in episodes) >= 8, [(e.seed, e.waypoints_reached) for e in episodes]
