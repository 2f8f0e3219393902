"""The success an evaluation was judged by is in its record: ``evaluate().to_dict()["success"]`` (and so the
JSON of ``at-suite run`` / ``evaluate``) is the template's success as it writes it, or ``{"source": "env"}``."""

from __future__ import annotations

from pathlib import Path

import pytest

from at_suite.agents.evaluation import COMMON_SUMMARY_KEYS, EvaluationResult, evaluate, task_summary
from at_suite.agents.policies import load_policy
from at_suite.envs.gymnasium_env import make_gymnasium_env

EXAMPLE = Path(__file__).resolve().parents[1] / "fixtures" / "authoring_valve_nudge.json"
EXAMPLE_SUCCESS = {"all": ["waypoints", {"handle_angle": {"min": 0.35, "max": 0.7}}], "hold": "at_end"}


@pytest.mark.parametrize("template, expected", [
    (str(EXAMPLE), {"source": "template", "success": EXAMPLE_SUCCESS}),
    ("ball_valve", {"source": "env"}),
])
def test_evaluate_records_the_success_source(template, expected):
    env = make_gymnasium_env("BallValve", template=template, horizon=3)
    try:
        policy, name = load_policy("servo", env.observation_spec, env=env, seed=0)
        result = evaluate(env, policy, episodes=1, seed=0, policy_name=name, progress=False)
    finally:
        env.close()
    d = result.to_dict()
    assert d["success"] == expected
    assert list(d)[:4] == ["env", "template", "action", "success"]
    assert task_summary(d) == {}, "the success source is not one of the env's metrics"


def test_a_result_built_without_a_success_reports_the_env_default():
    d = EvaluationResult(env="E", template=None, action=None, policy="p", episodes=[]).to_dict()
    assert d["success"] == {"source": "env"} and "success" in COMMON_SUMMARY_KEYS
