"""evaluation.py: JSON writing, the summary's keys, the env's metrics hook, and its errors (no simulation
needed)."""

from __future__ import annotations

import json
import os
import stat
from types import SimpleNamespace

import numpy as np
import pytest

from at_suite.agents.evaluation import (EpisodeResult, EvaluationError, EvaluationInterrupted, EvaluationResult,
                                        evaluate, format_metrics, task_summary, write_json_atomic)
from at_suite.errors import ATSuiteError
from at_suite.outputs import json_ready


def test_write_json_atomic_makes_a_world_readable_file(tmp_path):
    old = os.umask(0o022)
    try:
        write_json_atomic(tmp_path / "a.json", {"x": 1})
    finally:
        os.umask(old)
    assert stat.S_IMODE((tmp_path / "a.json").stat().st_mode) == 0o644
    assert json.loads((tmp_path / "a.json").read_text()) == {"x": 1}
    assert [p.name for p in tmp_path.iterdir()] == ["a.json"]


def test_write_json_atomic_respects_the_umask(tmp_path):
    old = os.umask(0o077)
    try:
        write_json_atomic(tmp_path / "b.json", [1])
    finally:
        os.umask(old)
    assert stat.S_IMODE((tmp_path / "b.json").stat().st_mode) == 0o600


def _episode(gripper: float) -> EpisodeResult:
    return EpisodeResult(seed=0, success=True, steps=10, waypoints_reached=1, n_waypoints=1,
                         final_position_error=0.01, final_orientation_error=0.1, final_gripper_error=gripper,
                         wall_time=0.5)


def test_summary_has_the_gripper_error_median():
    d = EvaluationResult(env="E", template=None, action=None, policy="p",
                         episodes=[_episode(0.1), _episode(0.3), _episode(0.2)]).to_dict()
    assert d["final_gripper_error_median"] == pytest.approx(0.2)
    empty = EvaluationResult(env="E", template=None, action=None, policy="p", episodes=[]).to_dict()
    assert empty["final_gripper_error_median"] == 0.0


def test_bad_evaluate_arguments_raise_at_suite_errors():
    with pytest.raises(EvaluationError, match="episodes: must be >= 1"):
        evaluate(None, None, episodes=0, seed=0, policy_name="p", progress=False)
    with pytest.raises(EvaluationError, match="render_mode='rgb_array'") as e:
        evaluate(SimpleNamespace(render_mode=None), None, episodes=1, seed=0, policy_name="p", progress=False,
                 video="x.mp4")
    assert isinstance(e.value, ATSuiteError) and isinstance(e.value, ValueError)


class _Task:
    """The inner env's task identity, as a WaypointEnv reports it."""

    template_name = "ball_valve"
    action_name = "push_turn"

    def waypoint_labels(self):
        return ("above", "#1")

    def task_state(self):
        return {"angle": 0.5}


class _FakeEnv:
    """A two-step episode that reaches both waypoints, with the env-side names evaluate reads."""

    render_mode = None
    env_name = "BallValve"

    def __init__(self):
        self.robosuite_env = _Task()

    @property
    def unwrapped(self):
        return self

    def reset(self, seed=None):
        self._t = 0
        return 0.0, {}

    def step(self, action):
        self._t += 1
        done = self._t == 2
        info = {"events": [("reached", self._t - 1, self._t)], "is_success": done, "waypoints_reached": self._t,
                "n_waypoints": 2, "position_error": 0.0, "orientation_error": 0.0, "gripper_error": 0.0}
        return 0.0, 1.0, done, False, info


class _Still:
    def predict(self, obs, deterministic=True):
        return 0.0, None


def test_evaluate_reads_the_task_names_and_labels_from_the_env():
    result = evaluate(_FakeEnv(), _Still(), episodes=2, seed=7, policy_name="p", progress=False)
    d = result.to_dict()
    assert (d["env"], d["template"], d["action"], d["policy"]) == ("BallValve", "ball_valve", "push_turn", "p")
    ep = d["per_episode"][1]
    assert ep["seed"] == 8 and ep["reached_at"] == [1, 2] and ep["waypoint_labels"] == ["above", "#1"]
    assert ep["task_state"] == {"angle": 0.5} and d["success_rate"] == 1.0


def test_write_json_atomic_writes_strict_json_with_null_and_a_reason(tmp_path):
    data = {"a": float("nan"), "b": [1.0, float("-inf")], "c": {"d": np.float32("inf")}, "e": 2.5}
    write_json_atomic(tmp_path / "n.json", data)
    text = (tmp_path / "n.json").read_text()
    assert "NaN" not in text and "Infinity" not in text
    assert json.loads(text) == {"a": None, "b": [1.0, None], "c": {"d": None}, "e": 2.5,
                                "non_finite": {"a": "nan", "b[1]": "-inf", "c.d": "inf"}}
    assert data["a"] != data["a"], "the caller's data is not modified"


def test_json_ready_notes_in_each_outermost_mapping_and_keeps_earlier_notes():
    # a list of evaluations (evaluations.json): each carries its own notes
    assert json_ready([{"x": float("nan")}, {"x": 1.0}]) == [{"x": None, "non_finite": {"x": "nan"}}, {"x": 1.0}]
    # a document read back and rewritten keeps its earlier notes
    assert json_ready({"x": None, "y": float("inf"), "non_finite": {"x": "nan"}}) == \
        {"x": None, "y": None, "non_finite": {"x": "nan", "y": "inf"}}
    assert json_ready([1.0, float("nan")]) == [1.0, None]


def test_write_json_atomic_errors_name_the_target_and_leave_nothing(tmp_path):
    (tmp_path / "d.json").mkdir()
    with pytest.raises(IsADirectoryError) as e:
        write_json_atomic(tmp_path / "d.json", {"x": 1})
    assert e.value.filename == str(tmp_path / "d.json")
    (tmp_path / "f").write_text("")
    with pytest.raises(OSError) as e:
        write_json_atomic(tmp_path / "f" / "x.json", {"x": 1})
    assert e.value.filename == str(tmp_path / "f" / "x.json")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d.json", "f"]


class _Interrupts:
    """Ctrl-C at the ``at``-th action."""

    def __init__(self, at, error=KeyboardInterrupt):
        self.calls, self.at, self.error = 0, at, error

    def predict(self, obs, deterministic=True):
        self.calls += 1
        if self.calls == self.at:
            raise self.error()
        return 0.0, None


def test_ctrl_c_ends_evaluate_with_the_finished_episodes():
    with pytest.raises(EvaluationInterrupted) as e:
        evaluate(_FakeEnv(), _Interrupts(at=5), episodes=4, seed=0, policy_name="p", progress=False)
    assert isinstance(e.value, KeyboardInterrupt), "callers that only know Ctrl-C stop as before"
    result = e.value.result
    assert result.interrupted and [ep.seed for ep in result.episodes] == [0, 1]
    assert result.to_dict()["interrupted"] is True and result.to_dict()["episodes"] == 2
    done = evaluate(_FakeEnv(), _Still(), episodes=1, seed=0, policy_name="p", progress=False)
    assert done.to_dict()["interrupted"] is False


class _FakeRenderingEnv(_FakeEnv):
    render_mode = "rgb_array"
    metadata = {"render_fps": 20}

    def render(self):
        return np.zeros((16, 16, 3), dtype=np.uint8)


def test_an_unfinished_video_is_removed_after_ctrl_c_or_an_error(tmp_path):
    video = tmp_path / "v.mp4"
    with pytest.raises(EvaluationInterrupted):
        evaluate(_FakeRenderingEnv(), _Interrupts(at=3), episodes=3, seed=0, policy_name="p", progress=False,
                 video=video, video_episodes=3)
    assert list(tmp_path.iterdir()) == [], "no partial video"
    with pytest.raises(RuntimeError):
        evaluate(_FakeRenderingEnv(), _Interrupts(at=3, error=RuntimeError), episodes=3, seed=0, policy_name="p",
                 progress=False, video=video, video_episodes=3)
    assert list(tmp_path.iterdir()) == [], "no partial video"


def test_video_is_complete_once_its_episodes_are_recorded(tmp_path):
    video = tmp_path / "v.mp4"
    with pytest.raises(RuntimeError):  # fails in episode 3; the video holds episodes 1 and 2
        evaluate(_FakeRenderingEnv(), _Interrupts(at=5, error=RuntimeError), episodes=4, seed=0, policy_name="p",
                 progress=False, video=video, video_episodes=2)
    assert video.stat().st_size > 0 and [p.name for p in tmp_path.iterdir()] == ["v.mp4"]
    with pytest.raises(EvaluationInterrupted):  # Ctrl-C after the recorded episodes keeps the video too
        evaluate(_FakeRenderingEnv(), _Interrupts(at=5), episodes=4, seed=0, policy_name="p",
                 progress=False, video=video, video_episodes=1)
    assert video.stat().st_size > 0 and [p.name for p in tmp_path.iterdir()] == ["v.mp4"]


# ------------------------------------------------------------------------------------------ the metrics hook

class _MeteredTask(_Task):
    """A task with the metrics hook: steps and collisions per episode, a collision rate over them."""

    @staticmethod
    def episode_metrics(infos):
        return {"collision": float(infos[-1].get("collision", False)), "steps": float(len(infos))}

    @staticmethod
    def summarise_metrics(per_episode, successes):
        return {"collision_rate": float(np.mean([m["collision"] for m in per_episode])),
                "mean_steps_to_goal": float(np.mean([m["steps"] for m, s in zip(per_episode, successes) if s]))}

    metric_formats = {"mean_steps_to_goal": ("steps to goal", ".1f")}


class _MeteredEnv(_FakeEnv):
    def __init__(self):
        self.robosuite_env = _MeteredTask()

    def step(self, action):
        obs, reward, done, truncated, info = super().step(action)
        return obs, reward, done, truncated, {**info, "collision": False}


def test_evaluate_records_the_env_s_episode_metrics_and_their_summary():
    result = evaluate(_MeteredEnv(), _Still(), episodes=2, seed=0, policy_name="p", progress=False)
    d = result.to_dict()
    assert [e["task_metrics"] for e in d["per_episode"]] == [{"collision": 0.0, "steps": 2.0}] * 2
    assert d["collision_rate"] == 0.0 and d["mean_steps_to_goal"] == 2.0
    assert result.metric_summary() == {"collision_rate": 0.0, "mean_steps_to_goal": 2.0}
    assert result.metric_formats == {"mean_steps_to_goal": ("steps to goal", ".1f")}


def test_a_task_without_the_hook_records_no_metrics():
    d = evaluate(_FakeEnv(), _Still(), episodes=1, seed=0, policy_name="p", progress=False).to_dict()
    assert "task_metrics" not in d["per_episode"][0] and task_summary(d) == {}
    interrupted = EvaluationResult(env="E", template=None, action=None, policy="p", episodes=[],
                                   summarise_metrics=_MeteredTask.summarise_metrics)
    assert interrupted.metric_summary() == {}, "no episodes: no summary (the env's function is not asked)"


class _Recording(_Still):
    """A policy that says what it did each episode (as rl-push records its pushes)."""

    def start_episode(self):
        self.calls = 0

    def predict(self, obs, deterministic=True):
        self.calls += 1
        return 0.0, None

    def episode_record(self):
        return {"calls": self.calls} if self.calls > 1 else {}


def test_a_policy_s_episode_record_is_written_per_episode_when_it_has_one():
    d = evaluate(_FakeEnv(), _Recording(), episodes=2, seed=0, policy_name="p", progress=False).to_dict()
    assert [e["policy_record"] for e in d["per_episode"]] == [{"calls": 2}] * 2  # fresh each episode
    quiet = _Recording()
    quiet.episode_record = dict  # nothing to say: no key written
    d = evaluate(_FakeEnv(), quiet, episodes=1, seed=0, policy_name="p", progress=False).to_dict()
    assert "policy_record" not in d["per_episode"][0]
    d = evaluate(_FakeEnv(), _Still(), episodes=1, seed=0, policy_name="p", progress=False).to_dict()
    assert "policy_record" not in d["per_episode"][0]  # a policy without the hook


def test_core_mixin_defaults_have_no_metrics():
    from at_suite.envs.core import CoreMixin

    assert CoreMixin.episode_metrics([{"is_success": True}]) == {}
    assert CoreMixin.summarise_metrics([{}], [True]) == {} and CoreMixin.metric_formats == {}


def test_push_points_its_hook_at_the_pure_functions():
    from at_suite.envs.manipulation.push import Push
    from at_suite.tasks.push import push_episode_metrics, summarise_push_metrics

    assert Push.episode_metrics is push_episode_metrics and Push.summarise_metrics is summarise_push_metrics


def test_task_summary_is_what_an_evaluation_adds_to_the_common_keys():
    result = evaluate(_MeteredEnv(), _Still(), episodes=1, seed=0, policy_name="p", progress=False)
    entry = {"step": 100, **result.to_dict(), "eval_wall_time": 0.1}  # as in evaluations.json
    assert task_summary(entry) == {"collision_rate": 0.0, "mean_steps_to_goal": 2.0}


def test_format_metrics_labels_rates_units_and_non_finite_values():
    formats = {"final_distance": ("final distance", ".1f", 100.0, " cm"), "invalid_action_rate": ("invalid", ".0%")}
    text = format_metrics({"collision_rate": 0.05, "final_distance": 0.012, "invalid_action_rate": 0.25,
                           "mean_path_ratio": 1.23456, "mean_steps_to_goal": float("nan"), "x": None}, formats)
    assert text == ("collision rate 5%, final distance 1.2 cm, invalid 25%, mean path ratio 1.23, "
                    "mean steps to goal n/a, x n/a")
    assert format_metrics({}) == ""
