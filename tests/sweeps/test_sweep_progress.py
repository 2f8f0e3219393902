"""The driver's count over training trials (no Ray): the bar's total and position as trials report."""

from at_suite.sweeps.trials import TrialProgress, trial_line


def test_the_total_is_the_trials_steps_and_finished_trials_count_from_the_start():
    count = TrialProgress({"a": 200, "b": 300, "c": 500}, done={"b": 100, "c": 0}, ended=["a"])
    assert (count.unit, count.total, count.position) == ("step", 1000, 300)


def test_reported_steps_advance_the_position_once_and_never_past_a_trials_total():
    count = TrialProgress({"a": 200, "b": 300})
    assert count.report("a", {"steps": 100, "return_mean": 1.0}) == 100
    assert count.report("a", {"steps": 100}) == 0  # the same evaluation again
    assert count.report("a", {"steps": 50}) == 0  # never backwards
    assert count.report("b", {"steps": 400}) == 300
    assert count.report("a", {"return_mean": 2.0}) == 0  # no steps: nothing to count
    assert count.report("a", {"steps": True}) == 0
    assert count.position == 400
    assert count.report("a", {"steps": 150, "done": True}) == 100  # done counts the trial whole
    assert count.position == count.total == 500


def test_a_trial_that_ends_counts_whole_and_a_resumed_one_from_its_steps_done():
    count = TrialProgress({"a": 200, "b": 300}, done={"b": 200})
    assert count.report("b", {"steps": 100}) == 0  # resumed from an earlier checkpoint than run.json's count
    assert count.report("b", {"steps": 300}) == 100
    assert count.end("a") == 200 and count.end("a") == 0
    assert count.position == count.total


def test_without_every_trials_steps_the_bar_counts_trials():
    count = TrialProgress({"a": None, "b": 300, "c": 100}, done={"b": 150}, ended=["c"])
    assert (count.unit, count.total, count.position) == ("trial", 3, 1)
    assert count.report("b", {"steps": 200}) == 0
    assert count.report("b", {"done": True}) == 1
    assert count.end("a") == 1 and count.position == 3


def test_a_line_per_trial():
    ok = {"name": "eq10_seed0", "status": "ok", "steps_done": 200,
          "evaluation": {"success_rate": 0.5, "return_mean": 12.34, "return_std": 1.25}}
    assert trial_line(ok) == "eq10_seed0: success 50%, return 12.3 +- 1.2 (200 steps)"
    assert trial_line({"name": "b", "status": "failed", "error": "RuntimeError: boom"}) == \
        "b: FAILED (RuntimeError: boom)"
    assert trial_line({"name": "c", "status": "unfinished", "steps_done": 100}) == "c: unfinished at 100 steps"
