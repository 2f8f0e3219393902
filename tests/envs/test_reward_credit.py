"""Reached-waypoint credit in the env: advancing to the next waypoint never lowers the reward."""

from __future__ import annotations

import pytest

import at_suite  # noqa: F401
from at_suite.agents.servo import ServoPolicy
from at_suite.envs.gymnasium_env import make_gymnasium_env


@pytest.mark.slow
@pytest.mark.parametrize("credit", [1.0, 0.0])
def test_reward_across_a_waypoint_switch(credit):
    env = make_gymnasium_env("WaypointReach", n_waypoints=2, reward_config={"reached_credit": credit})
    policy = ServoPolicy(env.observation_spec)
    obs, _ = env.reset(seed=5)
    max_reward = env.robosuite_env.reward_config.max_reward
    for _ in range(200):
        obs, at_reach, terminated, truncated, info = env.step(policy.action(obs))
        if info["waypoints_reached"] == 1:  # this step's reward was still against the first waypoint
            break
    else:
        pytest.fail("the servo did not reach the first waypoint")
    assert info["reward_reached"] == 0.0
    obs, after, terminated, truncated, info = env.step(policy.action(obs))  # against the second waypoint
    assert info["reward_reached"] == pytest.approx(credit * max_reward)
    if credit:
        assert after >= at_reach - 1e-9  # advancing never lowers the reward
    else:
        assert after < at_reach  # without credit reaching a waypoint costs reward: the trap the credit removes
    env.close()
