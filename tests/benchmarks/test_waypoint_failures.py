"""benchmarks/waypoint_failures.py: the end-state kinds (pure), and a short real run whose failures and
successes agree with at-suite's own evaluation of the same episodes."""

from __future__ import annotations

import json

import numpy as np
import pytest


@pytest.fixture(scope="module")
def bench(load_benchmark):
    return load_benchmark("waypoint_failures")


@pytest.mark.parametrize("inside, motion, kind", [
    (True, 0.01, "not settled"),   # inside every tolerance, moving
    (True, 0.0, "not settled"),    # inside and still: the sequencer would have counted it; never a failure here
    (False, 0.0, "stalled"),       # outside, still
    (False, 0.004, "stalled"),     # under the settle tolerance
    (False, 0.005, "moving"),      # at it: moving, as the sequencer sees it
    (False, 0.01, "moving"),
])
def test_end_state_kinds(bench, inside, motion, kind):
    assert bench.end_kind(inside, motion, settle_tolerance=0.005) == kind
    # every waypoint reached and the task not done: whatever the last step was
    assert bench.end_kind(inside, motion, settle_tolerance=0.005, waypoints_done=True) == "task not done"


def test_a_short_run_agrees_with_the_evaluation(bench, tmp_path, capsys, reference_episodes):
    out = tmp_path / "f.json"
    argv = ["--model", "servo", "--episodes", "2", "--seed", "1000", "--horizon", "30", "--json", str(out)]
    assert bench.main(argv) == 0
    data = json.loads(out.read_text())
    episodes = reference_episodes("servo", seed=1000, episodes=2, horizon=30)
    failed = [e for e in episodes if not e.success]
    assert data["successes"] == 2 - len(failed) and len(data["failures"]) == len(failed) > 0
    for row, episode in zip(data["failures"], failed):
        assert row["seed"] == episode.seed and row["kind"] in bench.KINDS
        assert row["kind"] == bench.end_kind(row["inside"], row["joint_motion"], data["settle_tolerance"],
                                             row["waypoints_done"])
        assert not row["waypoints_done"]  # 30 steps do not reach 3 waypoints
        assert row["position_error"] == pytest.approx(episode.final_position_error, abs=1e-9)
        assert 0 <= row["inside_steps"] <= 30
        if row["inside_steps"]:  # actions are in [-1, 1]: a mean of absolute values is too
            assert 0.0 <= row["action_inside"] <= 1.0
        else:
            assert np.isnan(row["action_inside"]) and np.isnan(row["action_change_inside"])
    assert sum(data["counts"].values()) == len(failed)
    assert f"{2 - len(failed)}/2 succeeded" in capsys.readouterr().out


def test_a_template_env_and_action_are_read_and_a_non_waypoint_env_refused(bench, tmp_path, capsys):
    out = tmp_path / "f.json"
    argv = ["--model", "servo", "--env", "BallValve", "--action", "grasp_turn", "--episodes", "1", "--seed", "100",
            "--horizon", "10", "--json", str(out)]
    assert bench.main(argv) == 0
    data = json.loads(out.read_text())
    assert (data["env"], data["env_kwargs"]) == ("BallValve", {"horizon": 10, "action": "grasp_turn"})
    assert data["successes"] == 0 and data["failures"][0]["waypoint"] == 0  # 10 steps reach no waypoint
    with pytest.raises(SystemExit):
        bench.main(["--model", "servo", "--env", "BallValve", "--action", "nope", "--episodes", "1"])
    assert "unknown action 'nope'" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        bench.main(["--model", "random", "--env", "Push", "--episodes", "1"])
    assert "--env: Push has no waypoints" in capsys.readouterr().err
