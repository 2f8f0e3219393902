"""The scripted servo executor completes every shipped template action; fast path vs robosuite's controller."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("robosuite")

from at_suite.agents.evaluation import evaluate  # noqa: E402
from at_suite.agents.servo import ServoPolicy  # noqa: E402
from at_suite.envs import ENVS  # noqa: E402
from at_suite.envs.gymnasium_env import make_gymnasium_env  # noqa: E402
from at_suite.templates import load  # noqa: E402

SEEDS = 3


def shipped_actions() -> list[tuple[str, str]]:
    """(env name, action) for every action of every env's default template."""
    out = []
    for name, cls in ENVS.items():
        if cls.DEFAULT_TEMPLATE is not None:
            out += [(name, a) for a in load(cls.DEFAULT_TEMPLATE).action_names]
    return out


def test_shipped_actions_are_covered():
    assert {("BallValve", "grasp_turn"), ("BallValve", "push_turn"),
            ("WaypointDoor", "unlock_and_open")} <= set(shipped_actions())


@pytest.mark.parametrize("env_name,action", shipped_actions(), ids=lambda v: str(v))
def test_servo_completes_template_action(env_name, action):
    env = make_gymnasium_env(env_name, action=action)  # default horizon, terminate_on_success False
    policy = ServoPolicy(env.observation_spec)
    result = evaluate(env, policy, episodes=SEEDS, seed=0, env_name=env_name, policy_name="servo",
                      template=env.env.template.name, action=action, progress=False)
    assert len(result.episodes) == SEEDS
    assert [e.seed for e in result.episodes] == list(range(SEEDS))
    for ep in result.episodes:
        assert ep.success, ep.to_dict()
        assert ep.waypoints_reached == ep.n_waypoints == len(env.env.template.action(action).waypoints_spec)
        assert len(ep.reached_at) == ep.n_waypoints and ep.reached_at == sorted(ep.reached_at)
        assert ep.reached_at[-1] < ep.steps  # all reached before the horizon
        assert np.isfinite(ep.final_position_error) and ep.final_position_error < 0.05
    assert result.success_rate == 1.0
    d = result.to_dict()
    assert d["episodes"] == SEEDS and d["success_rate"] == 1.0
    env.close()


def test_fast_control_matches_robosuite_controller():
    """Same seed, same 30 servo actions: the fast path and robosuite's OSC_POSE give the same motion."""
    fast = make_gymnasium_env("BallValve", fast_control=True, horizon=50)
    stock = make_gymnasium_env("BallValve", fast_control=False, horizon=50)
    assert fast.env._fast is not None
    policy = ServoPolicy(fast.observation_spec)
    obs_f, _ = fast.reset(seed=3)
    obs_s, _ = stock.reset(seed=3)
    assert stock.env._fast is None
    np.testing.assert_array_equal(obs_f, obs_s)
    moved = 0.0
    start = fast.env.eef_pose()[0]
    for _ in range(30):
        action = policy.action(obs_f)
        obs_f, *_ = fast.step(action)
        obs_s, *_ = stock.step(action)
        pf, ps = fast.env.eef_pose()[0], stock.env.eef_pose()[0]
        np.testing.assert_allclose(pf, ps, atol=1e-5, rtol=0)
        moved = max(moved, float(np.linalg.norm(pf - start)))
    assert moved > 0.05  # the arm really moved
    np.testing.assert_allclose(fast.env.sim.data.qpos, stock.env.sim.data.qpos, atol=1e-4, rtol=0)
    fast.close()
    stock.close()
