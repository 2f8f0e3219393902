"""``at-suite evaluate --env Push`` / ``run push``: the Push policies by name and the Push metrics.

Also the pieces underneath, without a simulation: which names are whose policies (``named_policies``,
``load_policy``, ``observation_kwargs``) and the Push metrics of :mod:`at_suite.tasks.push` (the env's metrics hook).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from at_suite.agents.evaluation import EpisodeResult, EvaluationResult
from at_suite.agents.policies import PolicyLoadError, load_policy, named_policies, observation_kwargs
from at_suite.agents.push_policies import RandomPushPolicy, ScriptedPushPolicy
from at_suite.agents.servo import ServoPolicy
from at_suite.cli import main
from at_suite.envs.observation import waypoint_observation_spec
from at_suite.tasks.push import push_episode_metrics as episode_task_metrics
from at_suite.tasks.push import summarise_push_metrics


def summarise_task_metrics(episodes):
    return summarise_push_metrics([e.task_metrics for e in episodes], [e.success for e in episodes])

PUSH_KEYS = {"pushes_to_success_mean", "invalid_action_rate", "final_distance_median", "final_distance_mean",
             "control_steps_mean"}


# ------------------------------------------------------------------------------------------ named policies

def test_named_policies_are_per_env():
    assert set(named_policies("Push")) == {"scripted", "random"}
    assert set(named_policies("BallValve")) == set(named_policies(None)) == {"servo"}


def test_load_policy_builds_the_push_policies_and_seeds_the_random_one():
    policy, name = load_policy("scripted", None, env="Push")
    assert isinstance(policy, ScriptedPushPolicy) and name == "scripted"
    a, _ = load_policy("random", None, env="Push", seed=5)
    b, _ = load_policy("random", None, env="Push", seed=5)
    assert isinstance(a, RandomPushPolicy) and a.seed == 5
    obs = np.zeros(4)
    assert np.array_equal(a.predict(obs)[0], b.predict(obs)[0])
    assert isinstance(load_policy("servo", waypoint_observation_spec(7, "relative"))[0], ServoPolicy)


@pytest.mark.parametrize("spec, env, choices", [("servo", "Push", "'scripted' or 'random'"),
                                                ("scripted", "BallValve", "'servo'"),
                                                ("random", "WaypointReach", "'servo'")])
def test_a_name_of_another_env_is_refused_naming_the_choices(spec, env, choices):
    for call in (lambda: observation_kwargs(spec, env), lambda: load_policy(spec, None, env=env)):
        with pytest.raises(PolicyLoadError, match=f"'{spec}' is not a policy of {env}; choose {choices}"):
            call()


def test_named_policies_need_no_env_arguments():
    assert observation_kwargs("scripted", "Push") == observation_kwargs("servo", "BallValve") == {}


# ------------------------------------------------------------------------------------------ task metrics

def _info(invalid=None, control_steps=100, distance=0.1):
    return {"invalid_action": invalid, "control_steps": control_steps, "distance": distance}


def _episode(success, infos):
    return EpisodeResult(seed=0, success=success, steps=len(infos), waypoints_reached=0, n_waypoints=0,
                         final_position_error=math.nan, final_orientation_error=math.nan,
                         final_gripper_error=math.nan, wall_time=0.0, task_metrics=episode_task_metrics(infos))


def test_episode_task_metrics_of_push_steps_and_none_for_waypoint_steps():
    infos = [_info(), _info("start outside workspace", 0), _info(control_steps=50, distance=0.02)]
    assert episode_task_metrics(infos) == {"pushes": 3.0, "invalid_actions": 1.0, "control_steps": 150.0,
                                           "final_distance": 0.02}
    assert episode_task_metrics([{"is_success": True, "position_error": 0.0}]) == {}


def test_summary_rates_are_over_all_pushes_and_pushes_to_success_over_successes():
    eps = [_episode(True, [_info(distance=0.01)]),
           _episode(False, [_info("x", 0)] * 3 + [_info(control_steps=200, distance=0.2)])]
    s = summarise_task_metrics(eps)
    assert s["pushes_to_success_mean"] == 1.0
    assert s["invalid_action_rate"] == 3 / 5
    assert s["control_steps_mean"] == 150.0  # (100 + 200) / 2 executed pushes
    assert s["final_distance_median"] == s["final_distance_mean"] == pytest.approx(0.105)
    none = summarise_task_metrics([_episode(False, [_info("x", 0)])])
    assert math.isnan(none["pushes_to_success_mean"]) and math.isnan(none["control_steps_mean"])


def test_waypoint_json_has_no_task_metrics():
    ep = _episode(True, [{"is_success": True}])
    d = EvaluationResult(env="BallValve", template="ball_valve", action="push_turn", policy="servo",
                         episodes=[ep]).to_dict()
    assert "task_metrics" not in d["per_episode"][0] and not PUSH_KEYS & set(d)


# ------------------------------------------------------------------------------------------ the CLI

@pytest.mark.parametrize("argv, needle", [
    (["evaluate", "--model", "servo", "--env", "Push"], "'servo' is not a policy of Push"),
    (["evaluate", "--model", "scripted", "--env", "BallValve"], "'scripted' is not a policy of BallValve"),
    (["run", "ball_valve", "--policy", "random"], "'random' is not a policy of BallValve"),
])
def test_a_policy_of_another_env_is_one_line_exit_2(argv, needle, capsys):
    assert main([*argv, "--episodes", "1", "--quiet"]) == 2
    captured = capsys.readouterr()
    err = captured.err.strip().splitlines()
    assert len(err) == 1 and needle in err[0], err
    assert captured.out == ""


@pytest.mark.slow
def test_evaluate_push_scripted_writes_the_push_metrics(tmp_path, capsys):
    out = tmp_path / "scripted.json"
    assert main(["evaluate", "--env", "Push", "--model", "scripted", "--episodes", "3", "--seed", "0",
                 "--json", str(out), "--quiet"]) == 0
    d = json.loads(out.read_text())
    assert (d["env"], d["template"], d["action"], d["policy"]) == ("Push", "push", "push", "scripted")
    assert d["success_rate"] == 1.0 and PUSH_KEYS <= set(d)
    assert d["pushes_to_success_mean"] >= 1.0 and d["invalid_action_rate"] == 0.0
    assert 0.0 <= d["final_distance_median"] < 0.03 and d["control_steps_mean"] > 0
    assert all(set(e["task_metrics"]) == {"pushes", "invalid_actions", "control_steps", "final_distance"}
               for e in d["per_episode"])
    line = capsys.readouterr().out.splitlines()[0]
    assert "success 100% (3/3)" in line and "pushes to success" in line and "invalid actions 0%" in line


@pytest.mark.slow
def test_push_random_is_reproducible_by_seed_through_run_and_evaluate(tmp_path):
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    assert main(["evaluate", "--env", "Push", "--model", "random", "--episodes", "2", "--seed", "3",
                 "--json", str(a), "--quiet"]) == 0
    assert main(["run", "push", "--policy", "random", "--episodes", "2", "--seed", "3", "--json", str(b),
                 "--quiet"]) == 0
    da, db = json.loads(a.read_text()), json.loads(b.read_text())
    per = [[(e["return"], e["task_metrics"]) for e in d["per_episode"]] for d in (da, db)]
    assert per[0] == per[1] and da["policy"] == "random" and PUSH_KEYS <= set(da)


@pytest.mark.slow
def test_evaluate_push_video_writes_an_mp4(tmp_path):
    import imageio_ffmpeg

    video = tmp_path / "push.mp4"
    assert main(["evaluate", "--env", "Push", "--model", "random", "--episodes", "1", "--seed", "3",
                 "--video", str(video), "--quiet"]) == 0
    reader = imageio_ffmpeg.read_frames(str(video))
    w, h = next(reader)["size"]
    frames = [np.frombuffer(f, dtype=np.uint8).reshape(h, w, 3) for f in reader]
    assert (w, h) == (256, 256) and frames and frames[0].std() > 10


def test_evaluate_builds_the_robot_asked_for(capsys):
    assert main(["evaluate", "--env", "Push", "--model", "scripted", "--robot", "NoSuchArm", "--episodes", "1",
                 "--quiet"]) == 2
    assert "robots: unknown robot 'NoSuchArm'" in capsys.readouterr().err
