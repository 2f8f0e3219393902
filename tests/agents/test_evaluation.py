"""evaluation.py: JSON writing, the summary's keys, and its errors (no simulation needed)."""

from __future__ import annotations

import json
import os
import stat
from types import SimpleNamespace

import numpy as np
import pytest

from at_suite.agents.evaluation import (EpisodeResult, EvaluationError, EvaluationInterrupted, EvaluationResult,
                                        evaluate, write_json_atomic)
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
