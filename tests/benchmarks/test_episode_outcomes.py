"""benchmarks/episode_outcomes.py: the per-seed comparison (pure), and one short real run whose rows
agree with at-suite's own evaluation of the same episodes."""

from __future__ import annotations

import json

import pytest


@pytest.fixture(scope="module")
def bench(load_benchmark):
    return load_benchmark("episode_outcomes")


def test_outcome_diff_sorts_seeds_into_solved_lost_and_both_failed(bench):
    base = {3: False, 1: True, 2: False, 4: True, 5: False}
    other = {1: False, 2: True, 3: False, 4: True, 5: True}
    diff = bench.outcome_diff(base, other)
    assert (diff.solved, diff.lost, diff.both_failed) == ((2, 5), (1,), (3,))
    with pytest.raises(ValueError, match="different seeds"):
        bench.outcome_diff(base, {1: True})


def test_a_short_run_agrees_with_the_evaluation(bench, tmp_path, capsys, reference_episodes):
    out = tmp_path / "o.json"
    # seeds 1071-1072 of the target distribution: the servo fails 1072 (a joint at its limit), the clone not
    argv = ["--policies", "servo", "clone", "--episodes", "2", "--seed", "1071", "--env-kwarg",
            "orientation_cone=0.7854", "--quiet", "--json", str(out)]
    assert bench.main(argv) == 0
    data = json.loads(out.read_text())
    assert [p["policy"] for p in data["policies"]] == ["servo", "clone"]  # the baseline once, first
    assert data["env_kwargs"] == {"orientation_cone": 0.7854}
    episodes = reference_episodes("servo", seed=1071, episodes=2, env_kwargs={"orientation_cone": 0.7854})
    servo = data["policies"][0]
    assert servo["failed_seeds"] == [e.seed for e in episodes if not e.success] == [1072]
    assert servo["success_rate"] == 0.5
    assert data["policies"][1]["failed_seeds"] == []
    assert data["against_baseline"][0] == {"policy": "clone", "solved": [1072], "lost": [], "both_failed": []}
    printed = capsys.readouterr().out
    assert "| 1072 | **fail** | ok |" in printed and "clone: 100%; solves 1 of the baseline's 1 failures (1072)" in printed


def test_an_unknown_policy_fails_before_any_episode(bench, capsys):
    assert bench.main(["--policies", "no_such_model.zip", "--episodes", "1"]) == 2
    assert "no_such_model.zip" in capsys.readouterr().err
