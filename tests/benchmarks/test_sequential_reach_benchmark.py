"""benchmarks/sequential_reach_benchmark.py: rows read from the evaluation summaries, the target, the Markdown
table, the defaults, a missing model and a bad --out failing in one line before any episode, Ctrl-C writing
nothing, and one short real run with two tiny curriculum models trained here whose rows are at_suite's own
evaluations (``at-suite evaluate`` for the models, ``evaluate`` of the random policy in the same scene)."""

from __future__ import annotations

import importlib.util
import json
import math
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SEEDS = ["--episodes", "2", "--seed", "20000"]


@pytest.fixture(scope="module")
def bench():
    spec = importlib.util.spec_from_file_location("sequential_reach_benchmark",
                                                  ROOT / "benchmarks" / "sequential_reach_benchmark.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _tiny_config(obstacles: bool, **changes) -> dict:
    """A curriculum stage in miniature: the fixed scene, a few dozen PPO steps on short episodes."""
    config = {"env": "SequentialReach",
              "env_kwargs": {"robots": "Panda", "obstacles": obstacles, "positions": "default", "horizon": 32},
              "algorithm": "PPO", "total_steps": 64, "n_envs": 1, "seed": 0,
              "hyperparameters": {"n_steps": 32, "batch_size": 32, "n_epochs": 1, "policy_kwargs": {"net_arch": [8]}},
              "eval": {"every_steps": 64, "episodes": 1, "seed": 10000}, "checkpoint_every_steps": 64}
    config.update(changes)
    return config


@pytest.fixture(scope="module")
def curriculum(tmp_path_factory):
    """``(stage-1 run, stage-2 run)``: tiny models of the two stages, stage 2 initialised from stage 1."""
    from at_suite.agents.training import train

    root = tmp_path_factory.mktemp("curriculum")
    one, two = root / "stage1", root / "stage2"
    train(_tiny_config(False), one, progress=False)
    train(_tiny_config(True, seed=1, init_from=str(one / "best_model.zip")), two, progress=False)
    return one, two


def _summary(success: float, cycles: float = 1.5, contact: float = 0.1) -> dict:
    return {"policy": "p", "episodes": 50, "max_steps": 250, "success_rate": success, "cycles_mean": cycles,
            "clean_cycles_mean": cycles - 0.25, "cycle_rate": 0.9, "obstacle_contact_rate": contact,
            "obstacle_contacts_mean": 0.2, "targets_found_mean": 2.9, "return_mean": 300.0, "wall_time": 4.0}


def test_rows_take_the_summary_metrics_as_they_are(bench):
    summaries = [("agent", "a.zip", _summary(0.84)), ("stage1", "s.zip", _summary(0.3, 0.5, 0.6)),
                 ("random", "random", _summary(0.0, 0.0, 0.98))]
    rows = bench.make_rows(summaries)
    assert [r["row"] for r in rows] == ["agent", "stage1", "random"]
    assert [r["policy"] for r in rows] == ["agent", "stage 1", "random"]
    for row, (_, model, s) in zip(rows, summaries):
        assert row["model"] == model and row["max_steps"] == 250 and row["episodes"] == 50
        for key in ("success_rate", *bench.METRICS):
            assert row[key] == s[key]
    assert [r["meets_target"] for r in rows] == [True, None, None]


@pytest.mark.parametrize("success, meets", [(0.8, True), (0.79, False), (1.0, True), (0.0, False)])
def test_the_target_is_80_percent_success_for_the_agent(bench, success, meets):
    assert bench.meets_target("agent", _summary(success)) is meets
    assert bench.meets_target("stage1", _summary(success)) is None
    assert bench.meets_target("random", _summary(success)) is None


def test_a_summary_without_a_metric_gives_nan(bench):
    s = _summary(0.5)
    del s["targets_found_mean"]
    (row,) = bench.make_rows([("agent", "a.zip", s)])
    assert math.isnan(row["targets_found_mean"])


def test_markdown_table_has_the_three_rows_and_the_envs_labels(bench, tmp_path):
    rows = bench.make_rows([("agent", "/x/a.zip", _summary(0.84, 2.345, 0.06)),
                            ("stage1", "/x/s.zip", _summary(0.3, 0.5, 0.62)),
                            ("random", "random", _summary(0.0, 0.0, 0.98))])
    args = bench.build_parser().parse_args(["--out", str(tmp_path)])
    lines = bench.markdown_table(rows, args, "python benchmarks/sequential_reach_benchmark.py").splitlines()
    table = [line for line in lines if line.startswith("|")]
    assert table[0] == ("| policy | model | success | cycles per episode | clean cycles per episode | "
                        "obstacle-contact rate | targets found | >= 80% |")
    assert len(table) == 2 + 3
    assert table[2] == "| agent | `/x/a.zip` | 84% | 2.35 | 2.10 | 6% | 2.90 | yes |"
    assert table[3] == "| stage 1 | `/x/s.zip` | 30% | 0.50 | 0.25 | 62% | 2.90 | – |"
    assert table[4] == "| random | – | 0% | 0.00 | -0.25 | 98% | 2.90 | – |"
    assert "the fixed scene with both obstacles" in lines[0] and "seeds 20000..20049" in lines[0]
    assert "50 episodes per row" in lines[0] and "250 steps each" in lines[0]
    assert lines[-1] == "Target: the agent (after both stages) succeeds in >= 80% of the episodes."


def test_defaults(bench):
    args = bench.build_parser().parse_args([])
    assert (args.episodes, args.seed, args.workers, args.quiet) == (50, 20000, None, False)
    assert args.agent == "at_suite/agents/shipped/sequential_reach/sequential_reach_agent.zip"
    assert args.stage1 == "at_suite/agents/shipped/sequential_reach/stage1/stage1_model.zip"
    assert Path(args.json) == ROOT / "benchmarks" / "results" / "sequential_reach.json"
    assert Path(args.markdown) == ROOT / "benchmarks" / "results" / "sequential_reach.md"
    assert bench.SCENE == {"robots": "Panda", "obstacles": True, "positions": "default"}


def _never(*args, **kwargs):
    raise AssertionError("no evaluation should start")


@pytest.mark.parametrize("option", ["--agent", "--stage1"])
def test_a_missing_model_is_one_line_before_any_episode(bench, tmp_path, monkeypatch, capsys, option):
    monkeypatch.setattr(bench.Row, "evaluate", _never)
    other = "--stage1" if option == "--agent" else "--agent"
    rc = bench.main([option, str(tmp_path / "missing.zip"), other, str(tmp_path), "--quiet", "--out", str(tmp_path)])
    assert rc == bench.EXIT_INVALID == 2
    err = capsys.readouterr().err
    assert err.splitlines() == [f"sequential_reach_benchmark: {option}: no model at {tmp_path / 'missing.zip'}"]
    assert list(tmp_path.iterdir()) == []


def test_a_missing_default_model_says_how_to_make_it(bench, tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(bench.Row, "evaluate", _never)
    monkeypatch.setattr(bench, "ROOT", tmp_path)  # no shipped models there
    monkeypatch.chdir(tmp_path)
    rc = bench.main(["--quiet", "--out", str(tmp_path)])
    assert rc == bench.EXIT_INVALID
    (line,) = capsys.readouterr().err.splitlines()
    assert line == ("sequential_reach_benchmark: --agent: no model at "
                    "at_suite/agents/shipped/sequential_reach/sequential_reach_agent.zip; train it with "
                    "configs/sequential_reach_stage2.yaml and pass --agent runs/sequential_reach_stage2")


def test_a_model_of_another_env_fails_before_any_episode(bench, tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(bench.Row, "evaluate", _never)
    push = ROOT / "at_suite" / "agents" / "shipped" / "push" / "push_agent.zip"
    if not push.is_file():
        pytest.skip("no shipped Push agent")
    rc = bench.main(["--agent", str(push), "--stage1", str(push), "--quiet", "--out", str(tmp_path)])
    assert rc == bench.EXIT_INVALID
    (line,) = capsys.readouterr().err.splitlines()
    assert line.startswith("sequential_reach_benchmark: --agent: policy: push_agent.zip was trained on Push")


def test_a_bad_out_fails_before_any_episode(bench, tmp_path, capsys):
    a_file = tmp_path / "file"
    a_file.write_text("")
    with pytest.raises(SystemExit) as e:
        bench.main(["--out", str(a_file)])
    assert e.value.code == 2
    assert capsys.readouterr().err.splitlines()[-1] == \
        f"sequential_reach_benchmark: error: --out: {a_file} is a file, not a directory"


@pytest.mark.slow
def test_ctrl_c_writes_nothing(bench, curriculum, tmp_path, monkeypatch, capsys):
    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    one, two = curriculum
    monkeypatch.setattr(bench.Row, "evaluate", interrupted)
    out = tmp_path / "out"
    rc = bench.main(["--agent", str(two), "--stage1", str(one), *SEEDS, "--quiet", "--out", str(out)])
    assert rc == bench.EXIT_INTERRUPTED == 130
    assert not out.exists() or list(out.iterdir()) == []
    assert "sequential_reach_benchmark: interrupted; nothing written" in capsys.readouterr().err


def _cli_summary(model: Path, out: Path) -> dict:
    """``at-suite evaluate --env SequentialReach --model <model>`` on the benchmark's seeds, as JSON."""
    from at_suite.cli import main

    assert main(["evaluate", "--env", "SequentialReach", "--model", str(model), *SEEDS, "--workers", "1",
                 "--quiet", "--json", str(out)]) == 0
    return json.loads(out.read_text())


@pytest.mark.slow
def test_a_short_run_gives_at_suites_own_evaluations(bench, curriculum, tmp_path, capsys):
    from at_suite.agents.evaluation import evaluate
    from at_suite.agents.parallel import EvaluationSpec

    one, two = curriculum
    out = tmp_path / "results"
    rc = bench.main(["--agent", str(two), "--stage1", str(one / "best_model.zip"), *SEEDS, "--workers", "1",
                     "--quiet", "--out", str(out)])
    assert rc == 0
    printed = capsys.readouterr().out
    markdown = (out / "sequential_reach.md").read_text()
    assert markdown in printed
    data = json.loads((out / "sequential_reach.json").read_text())  # strict JSON
    assert data["env"] == "SequentialReach" and data["episodes"] == 2 and data["seeds"] == [20000, 20001]
    assert data["scene"] == {"robots": "Panda", "obstacles": True, "positions": "default"}
    rows = {r["row"]: r for r in data["rows"]}
    assert list(rows) == ["agent", "stage1", "random"]
    assert rows["agent"]["model"] == str(two / "best_model.zip")
    assert rows["stage1"]["model"] == str(one / "best_model.zip") and rows["random"]["model"] == "random"
    for s in data["summaries"]:
        assert "per_episode" not in s and s["episodes"] == 2 and s["max_steps"] == 250
        assert {k: s["env_kwargs"][k] for k in bench.SCENE} == bench.SCENE
    table = [line for line in markdown.splitlines() if line.startswith("| ")]
    assert [line.split(" | ")[0] for line in table[1:]] == ["| agent", "| stage 1", "| random"]

    keys = ("success_rate", *bench.METRICS, "return_mean")
    # the models' rows: what at-suite evaluate gives for them (the scene from the models' meta)
    for row, model in (("agent", two), ("stage1", one / "best_model.zip")):
        cli = _cli_summary(model, tmp_path / f"{row}.json")
        assert {k: rows[row][k] for k in keys} == {k: cli[k] for k in keys}, row
    # the random row: evaluate() of at-suite evaluate's random policy in the benchmark's scene
    spec = EvaluationSpec(env="SequentialReach", env_kwargs=bench.SCENE, policy="random")
    env = spec.make_env()
    try:
        policy_for, name = spec.episode_policies(env, seed=20000)
        expected = evaluate(env, policy_for, episodes=2, seed=20000, policy_name=name, progress=False).to_dict()
    finally:
        env.close()
    assert {k: rows["random"][k] for k in keys} == {k: expected[k] for k in keys}
    assert rows["random"]["obstacle_contact_rate"] > 0  # random joint targets hit the obstacles of this scene
