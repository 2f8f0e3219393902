"""benchmarks/weight_interpolation.py: a short real run whose alpha-1 row is the tuned model's own
evaluation, the models it keeps, the plot, and bad inputs failing before any episode."""

from __future__ import annotations

import json
import pytest

from at_suite.agents.policies import SHIPPED_RL_WAYPOINT_BASE, SHIPPED_RL_WAYPOINT_DOOR, read_meta


@pytest.fixture(scope="module")
def bench(load_benchmark):
    return load_benchmark("weight_interpolation")


@pytest.mark.slow
def test_a_short_run_keeps_its_models_and_matches_the_tuned_models_evaluation(bench, tmp_path, capsys):
    out, keep, plot = tmp_path / "interp.json", tmp_path / "models", tmp_path / "interp.png"
    assert bench.main(["--base", str(SHIPPED_RL_WAYPOINT_BASE), "--tuned", str(SHIPPED_RL_WAYPOINT_DOOR),
                       "--alphas", "0.5", "1", "--reach-episodes", "1", "--reach-seed", "10000",
                       "--door-episodes", "1", "--door-seed", "300", "--workers", "1", "--keep", str(keep),
                       "--plot", str(plot), "--quiet", "--json", str(out)]) == 0
    assert "| 0.5 |" in capsys.readouterr().out and plot.stat().st_size > 0
    rows = json.loads(out.read_text())["rows"]
    assert [r["alpha"] for r in rows] == [0.5, 1.0]
    assert read_meta(keep / "alpha_0.5.zip")["interpolation"]["alpha"] == 0.5
    from at_suite.agents.evaluation import evaluate
    from at_suite.agents.parallel import EvaluationSpec

    spec = EvaluationSpec.for_task("WaypointDoor", policy=str(SHIPPED_RL_WAYPOINT_DOOR))
    env = spec.make_env()
    try:
        policy_for, name = spec.episode_policies(env, seed=300)
        (episode,) = evaluate(env, policy_for, episodes=1, seed=300, policy_name=name, progress=False).episodes
    finally:
        env.close()
    assert rows[1]["door"]["success_rate"] == float(episode.success)
    assert rows[1]["door"]["waypoints_reached_mean"] == episode.waypoints_reached


def test_the_default_base_is_the_shipped_pure_rl_base(bench):
    args = bench.parser().parse_args(["--tuned", "T.zip"])
    assert args.base == str(SHIPPED_RL_WAYPOINT_BASE) and "interpolation" not in read_meta(args.base)


def test_bad_inputs_fail_before_any_episode(bench, tmp_path, capsys):
    assert bench.main(["--tuned", str(tmp_path / "nothing.zip"), "--quiet"]) == bench.EXIT_INVALID
    assert "no such model" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        bench.main(["--tuned", str(SHIPPED_RL_WAYPOINT_DOOR), "--alphas", "1.5"])
    assert "--alphas" in capsys.readouterr().err
