"""Sweep specs parsed at the boundary: expansion into cells and trials, one clear error naming the field."""

import subprocess
import sys
from pathlib import Path

import pytest

from at_suite.errors import ConfigError
from at_suite.sweeps.spec import SeedRange, load_sweep, parse_sweep

ROOT = Path(__file__).resolve().parents[2]


def test_cells_expand_actions_policies_and_seeds():
    spec = parse_sweep({"evaluate": {"seeds": {"start": 100, "episodes": 5}, "chunk": 2, "cells": [
        {"template": "ball_valve", "action": ["push_turn", "grasp_turn"], "policy": ["servo", "agent"]},
        {"env": "WaypointReach", "horizon": 20, "policy": "servo", "seeds": [{"start": 0, "episodes": 3}]},
    ]}})
    cells = spec.evaluate.cells
    assert [(c.env, c.action, c.policy) for c in cells[:4]] == [
        ("BallValve", "push_turn", "servo"), ("BallValve", "push_turn", "agent"),
        ("BallValve", "grasp_turn", "servo"), ("BallValve", "grasp_turn", "agent")]
    assert cells[0].seeds == SeedRange(100, 5) and cells[4].seeds == SeedRange(0, 3)
    assert cells[4].template is None and cells[4].horizon == 20
    assert len({c.cell_id for c in cells}) == 5
    assert spec.evaluate.chunk == 2 and spec.evaluate.num_cpus == 1.0


def test_seed_chunks_cover_the_range_in_order():
    assert SeedRange(10, 5).chunks(2) == [SeedRange(10, 2), SeedRange(12, 2), SeedRange(14, 1)]
    assert SeedRange(10, 5).chunks(None) == [SeedRange(10, 5)]


def test_action_without_template_uses_the_env_default():
    cell = parse_sweep({"evaluate": {"cells": [{"env": "BallValve", "action": "push_turn"}]}}).evaluate.cells[0]
    assert cell.template == "ball_valve" and cell.policy == "agent"


@pytest.mark.parametrize("data, message", [
    ({}, "spec: needs an 'evaluate' or a 'train' section"),
    ({"evaluat": {}}, "evaluat: unknown key"),
    ({"evaluate": {"cells": []}}, "evaluate.cells: expected a non-empty list"),
    ({"evaluate": {"cells": [{"policy": "servo"}]}}, "evaluate.cells[0]: needs env or template"),
    ({"evaluate": {"cells": [{"env": "Nope"}]}}, "evaluate.cells[0].env: unknown environment"),
    ({"evaluate": {"cells": [{"template": "ball_valve", "action": "spin"}]}}, "evaluate.cells[0].action:"),
    ({"evaluate": {"cells": [{"env": "WaypointReach", "horizon": 0}]}}, "evaluate.cells[0].horizon: must be >= 1"),
    ({"evaluate": {"cells": [{"env": "WaypointReach", "seeds": {"start": -1}}]}},
     "evaluate.cells[0].seeds.start: must be >= 0"),
    ({"evaluate": {"cells": [{"env": "WaypointReach", "polcy": "servo"}]}}, "evaluate.cells[0].polcy: unknown key"),
    ({"evaluate": {"chunk": 0, "cells": [{"env": "WaypointReach"}]}}, "evaluate.chunk: must be >= 1"),
    ({"evaluate": {"cells": [{"env": "WaypointReach"}, {"env": "WaypointReach"}]}}, "evaluate.cells: WaypointReach/agent seeds 0+20 is listed twice"),
    ({"train": {"config": "configs/tiny.yaml", "grid": {"total_steps": 5}}}, "train.grid.total_steps: expected a"),
    ({"train": {"config": "configs/tiny.yaml", "trials": [{"name": "a", "overrides": {"algoritm": "SAC"}}]}},
     "train.trials[a]: algoritm: unknown key"),
])
def test_a_bad_spec_names_the_field(data, message):
    with pytest.raises(ConfigError) as e:
        parse_sweep(data, base=ROOT)
    assert str(e.value).startswith(message), str(e.value)


def test_trials_are_the_product_of_variants_grid_and_seeds():
    spec = parse_sweep({"train": {"config": "configs/tiny.yaml", "seeds": [0, 1], "steps": 200,
                                  "grid": {"hyperparameters.learning_rate": [0.001, 0.0003]},
                                  "trials": [{"name": "a"}, {"name": "b", "overrides": {"n_envs": 2}}]}}, base=ROOT)
    trials = spec.train.trials
    assert len(trials) == 8
    assert trials[0].name == "a_learning_rate=0.001_seed0" and trials[0].config["total_steps"] == 200
    assert trials[1].seed == 1 and trials[1].config["seed"] == 1
    assert trials[4].config["n_envs"] == 2 and trials[5].config["hyperparameters"]["learning_rate"] == 0.001


def test_the_shipped_specs_parse():
    templates = load_sweep(ROOT / "sweeps" / "templates.yaml").evaluate
    assert {(c.template, c.action) for c in templates.cells} == {
        (None, None), ("ball_valve", "push_turn"), ("ball_valve", "grasp_turn"), ("door", "unlock_and_open")}
    assert {c.policy for c in templates.cells} == {"servo", "agent", "clone", "rl"}
    assert {c.seeds for c in templates.cells} == {SeedRange(100, 100)}
    study = load_sweep(ROOT / "sweeps" / "paper_reward_study.yaml").train
    assert len(study.trials) == 15


def test_a_bad_spec_file_is_one_line_from_the_cli(tmp_path):
    from at_suite.cli import main

    bad = tmp_path / "bad.yaml"
    bad.write_text("evaluate:\n  cells:\n    - {env: WaypointReach, policy: 3}\n")
    proc = subprocess.run([sys.executable, "-m", "at_suite", "sweep", str(bad), "--out", str(tmp_path / "o")],
                          capture_output=True, text=True)
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [
        f"at-suite sweep: {bad}: evaluate.cells[0].policy: expected a policy name or model path, got 3"]
    assert main  # the CLI module imports


def test_importing_the_package_and_parsing_a_spec_import_no_ray():
    code = ("import sys, at_suite, at_suite.cli, at_suite.sweeps.spec, at_suite.sweeps.report;"
            "at_suite.sweeps.spec.parse_sweep({'evaluate': {'cells': [{'env': 'WaypointReach'}]}});"
            "print('ray' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "False"


def test_without_ray_the_sweep_says_how_to_install_it(tmp_path):
    spec = tmp_path / "s.yaml"
    spec.write_text("evaluate:\n  cells:\n    - {env: WaypointReach, horizon: 5}\n")
    code = ("import sys; sys.modules['ray'] = None; from at_suite.cli import main;"
            f"sys.exit(main(['sweep', {str(spec)!r}, '--out', {str(tmp_path / 'o')!r}]))")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "pip install 'at_suite[distributed]'" in lines[0], lines


def test_the_reward_study_spec_trains_the_benchmarks_variants():
    sys.path.insert(0, str(ROOT / "benchmarks"))
    try:
        from paper_reward_study import VARIANTS, variant_config
    finally:
        sys.path.remove(str(ROOT / "benchmarks"))
    from at_suite.agents.config import load_config

    trials = load_sweep(ROOT / "sweeps" / "paper_reward_study.yaml").train.trials
    assert {t.name.rsplit("_seed", 1)[0] for t in trials} == set(VARIANTS)
    for t in trials:
        expected = variant_config(t.name.rsplit("_seed", 1)[0]).replace(seed=t.seed)
        assert load_config(dict(t.config)) == expected, t.name
