"""evaluate(..., workers=N): the episodes of workers=1, whichever process runs them; errors and Ctrl-C.

The calling process runs episodes too; these tests slow it down (a policy function that sleeps until a worker's
episode has come back) so that the worker, which needs a few seconds to start, runs some of the episodes.
"""

from __future__ import annotations

import json
import multiprocessing as mp
import time

import pytest

from at_suite.agents.evaluation import EvaluationError, EvaluationInterrupted, evaluate
from at_suite.agents.parallel import EvaluationSpec, default_workers
from at_suite.cli import main


def _episodes(result) -> list[str]:
    """Each episode as JSON, but for its wall time (NaN compares equal as text)."""
    return [json.dumps({k: v for k, v in e.items() if k != "wall_time"}, sort_keys=True)
            for e in result.to_dict()["per_episode"]]


def _summary(result) -> str:
    return json.dumps({k: v for k, v in result.to_dict().items() if k not in ("wall_time", "per_episode")},
                      sort_keys=True)


class _Parent:
    """The calling process's policy function: it sleeps before each episode until a worker's episode has been
    reported (``on_episode``, in episode order), then stops sleeping, or with ``interrupt`` raises Ctrl-C."""

    def __init__(self, policy_for, delay: float, interrupt: bool = False):
        self.policy_for, self.delay, self.interrupt = policy_for, delay, interrupt
        self.seeds, self.reported = [], 0

    def on_episode(self, i, ep) -> None:
        self.reported += 1

    @property
    def worker_ran(self) -> bool:
        return self.reported > len(self.seeds)

    def __call__(self, seed: int):
        if not self.worker_ran:
            time.sleep(self.delay)
        elif self.interrupt:
            raise KeyboardInterrupt
        self.seeds.append(seed)
        return self.policy_for(seed)


def _compare(spec: EvaluationSpec, episodes: int, delay: float, seed: int = 0):
    env = spec.make_env()
    try:
        policy_for, name = spec.episode_policies(env, seed=seed)
        one = evaluate(env, policy_for, episodes=episodes, seed=seed, policy_name=name, progress=False)
        parent = _Parent(policy_for, delay)
        two = evaluate(env, parent, episodes=episodes, seed=seed, policy_name=name, progress=False, workers=2,
                       spec=spec, on_episode=parent.on_episode)
    finally:
        env.close()
    assert parent.worker_ran and len(parent.seeds) < episodes, "the worker ran some episodes"
    assert [e.seed for e in two.episodes] == list(range(seed, seed + episodes))
    assert _episodes(two) == _episodes(one)
    assert _summary(two) == _summary(one)
    return one


@pytest.mark.slow
def test_servo_on_waypoint_reach_gives_the_episodes_of_one_process():
    one = _compare(EvaluationSpec("WaypointReach", {"horizon": 20}, "servo"), episodes=40, delay=1.5, seed=3)
    assert len({e.final_position_error for e in one.episodes}) > 20, "different episodes"


def test_the_random_policy_is_seeded_per_episode_and_the_recorded_episodes_run_here(tmp_path):
    spec = EvaluationSpec("Navigation", {}, "random")
    env = spec.make_env()
    try:
        policy_for, name = spec.episode_policies(env, seed=10)
        one = evaluate(env, policy_for, episodes=40, seed=10, policy_name=name, progress=False)
        # an episode depends on its seed alone: episode 13 run on its own is the same
        alone = evaluate(env, policy_for, episodes=1, seed=13, policy_name=name, progress=False)
    finally:
        env.close()
    assert _episodes(alone) == _episodes(one)[3:4]
    env = spec.make_env(render_mode="rgb_array")
    try:
        parent = _Parent(spec.episode_policies(env, seed=10)[0], 0.5)
        video = tmp_path / "v.mp4"
        two = evaluate(env, parent, episodes=40, seed=10, policy_name=name, progress=False, video=video,
                       video_episodes=2, workers=2, spec=spec, on_episode=parent.on_episode)
    finally:
        env.close()
    assert parent.seeds[:2] == [10, 11] and parent.worker_ran and len(parent.seeds) < 40
    assert video.stat().st_size > 0
    assert _episodes(two) == _episodes(one) and _summary(two) == _summary(one)


def test_ctrl_c_stops_the_workers_and_keeps_the_finished_episodes_in_seed_order():
    spec = EvaluationSpec("Navigation", {}, "random")
    env = spec.make_env()
    try:
        policy_for, name = spec.episode_policies(env, seed=0)
        parent = _Parent(policy_for, 0.5, interrupt=True)
        with pytest.raises(EvaluationInterrupted) as e:
            evaluate(env, parent, episodes=100_000, seed=0, policy_name=name, progress=False, workers=2, spec=spec,
                     on_episode=parent.on_episode)
    finally:
        env.close()
    result = e.value.result
    seeds = [ep.seed for ep in result.episodes]
    assert result.interrupted and seeds == sorted(seeds) and len(seeds) > len(parent.seeds), "the worker's are kept"
    assert mp.active_children() == [], "no worker is left running"


def test_an_error_in_a_worker_is_raised_with_its_traceback():
    spec = EvaluationSpec("Navigation", {"no_such_argument": 1}, "random")  # the worker's env fails
    env = EvaluationSpec("Navigation", {}, "random").make_env()
    try:
        policy_for, name = EvaluationSpec("Navigation", {}, "random").episode_policies(env, seed=0)
        with pytest.raises(Exception, match="no_such_argument") as e:
            evaluate(env, _Parent(policy_for, 0.5), episodes=200, seed=0, policy_name=name, progress=False,
                     workers=2, spec=spec)
    finally:
        env.close()
    assert "Traceback" in str(e.value.__cause__)
    assert mp.active_children() == []


def test_a_worker_that_dies_is_an_evaluation_error(tmp_path):
    (tmp_path / "dies.py").write_text("import os\nos._exit(3)\n")
    spec = EvaluationSpec("Navigation", {}, "random", imports=(str(tmp_path / "dies.py"),))
    env = spec.make_env()
    try:
        policy_for, name = spec.episode_policies(env, seed=0)
        with pytest.raises(EvaluationError, match=r"workers: worker process \d+ exited with code 3"):
            evaluate(env, _Parent(policy_for, 0.5), episodes=200, seed=0, policy_name=name, progress=False,
                     workers=2, spec=spec)
    finally:
        env.close()
    assert mp.active_children() == []


def test_bad_worker_arguments_are_evaluation_errors():
    with pytest.raises(EvaluationError, match="workers: must be an integer >= 1, got 0"):
        evaluate(None, None, episodes=1, seed=0, policy_name="p", workers=0)
    with pytest.raises(EvaluationError, match="workers: more than 1 needs spec"):
        evaluate(None, None, episodes=1, seed=0, policy_name="p", workers=2)
    assert default_workers() >= 1


@pytest.mark.parametrize("command", [["evaluate", "--model", "random", "--env", "Navigation"],
                                     ["run", "ball_valve", "--policy", "servo"]], ids=["evaluate", "run"])
@pytest.mark.parametrize("value, message", [("0", "must be >= 1, got 0"), ("two", "expected an integer, got 'two'")])
def test_the_workers_option_is_checked(command, value, message, capsys):
    assert main([*command, "--workers", value]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"at-suite {command[0]}: argument --workers: {message} (see at-suite {command[0]} --help)"]


def test_a_short_evaluation_starts_no_worker():
    spec = EvaluationSpec("Navigation", {}, "random")
    env = spec.make_env()
    try:
        policy_for, name = spec.episode_policies(env, seed=0)
        result = evaluate(env, policy_for, episodes=3, seed=0, policy_name=name, progress=False, workers=2, spec=spec)
    finally:
        env.close()
    assert result.workers == 1 and len(result.episodes) == 3


def test_the_cli_writes_the_worker_count_and_the_same_episodes(tmp_path, monkeypatch):
    import at_suite.agents.parallel as parallel

    monkeypatch.setattr(parallel, "MIN_PARALLEL_S", 0.0)  # a worker even for these short episodes
    records = {}
    for workers in (1, 2):
        out = tmp_path / f"w{workers}.json"
        assert main(["evaluate", "--model", "random", "--env", "Navigation", "--episodes", "30", "--seed", "5",
                     "--quiet", f"--workers={workers}", "--json", str(out)]) == 0
        records[workers] = json.loads(out.read_text())
    assert records[2]["workers"] == 2 and records[1]["workers"] == 1
    assert records[2]["eval_wall_time"] > 0
    drop = ("wall_time", "eval_wall_time", "workers")
    assert [{k: v for k, v in e.items() if k != "wall_time"} for e in records[2]["per_episode"]] == \
        [{k: v for k, v in e.items() if k != "wall_time"} for e in records[1]["per_episode"]]
    assert {k: v for k, v in records[2].items() if k not in drop + ("per_episode",)} == \
        {k: v for k, v in records[1].items() if k not in drop + ("per_episode",)}
