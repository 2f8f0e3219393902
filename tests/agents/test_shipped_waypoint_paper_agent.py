"""The shipped waypoint ``rl-paper`` model: SAC with goal relabelling on the seed paper's setting, present
with its run record and recipe (configs/waypoint_paper.yaml), loaded for ``--model rl-paper`` on the waypoint envs,
and within 2 cm of a single reach on held-out seeds (of docs/results.md's paper-setting benchmark)."""

import json
from pathlib import Path

import pytest

from at_suite.agents.config import load_config
from at_suite.agents.policies import SHIPPED_PAPER_WAYPOINT, meta_path, read_meta, resolve_model_path

ROOT = Path(__file__).resolve().parents[2]
AGENT = SHIPPED_PAPER_WAYPOINT


def test_the_paper_model_ships_with_its_recipe_and_record():
    assert AGENT.is_file() and meta_path(AGENT).is_file()
    run = json.loads((AGENT.parent / "run.json").read_text())
    config = json.loads((AGENT.parent / "config.json").read_text())
    assert load_config(ROOT / "configs" / "waypoint_paper.yaml").to_dict() == config == run["config"]
    assert run["finished"] and run["steps_done"] == config["total_steps"] == 100_000
    assert json.loads((AGENT.parent / "evaluations.json").read_text())  # its periodic evaluations
    # learned from the reward alone: goal relabelling, no guide, no cloning, no servo in its buffer
    assert load_config(ROOT / "configs" / "waypoint_paper.yaml").learning == "rl"
    assert config["guide"]["steps"] == 0 and config["her"]["goal_selection_strategy"] == "future"
    meta = read_meta(AGENT)
    assert meta["env"] == "WaypointReach" and meta["algorithm"] == "SAC" and meta["learning"] == "rl"
    assert meta["goal_conditioned"] and meta["reward"]["orientation_weight"] == 0.0
    assert meta["env_kwargs"]["orientation_tolerance"] is None
    for env in ("WaypointReach", "BallValve", "WaypointDoor"):
        assert resolve_model_path("rl-paper", env) == AGENT


@pytest.mark.slow
def test_the_paper_model_reaches_within_2_cm_on_held_out_seeds(run_episodes):
    episodes, name = run_episodes("WaypointReach", "rl-paper", 3, 1000, horizon=100,
                                  env_kwargs={"n_waypoints": 1, "orientation_tolerance": None})
    errors = [e.final_position_error for e in episodes]
    assert name == "rl-paper" and max(errors) <= 0.02, errors
