"""The scripted servo executor completes every shipped template action; fast path vs robosuite's controller."""

from __future__ import annotations

import numpy as np
import pytest

from at_suite import geometry as geo
from at_suite.agents.evaluation import evaluate
from at_suite.agents.servo import ServoPolicy
from at_suite.envs import ENVS, WaypointEnv
from at_suite.envs.gymnasium_env import make_gymnasium_env
from at_suite.templates import load

SEEDS = 3


def shipped_actions() -> list[tuple[str, str]]:
    """(env name, action) for every action of every waypoint env's default template (Push runs its
    template action itself, inside a step)."""
    out = []
    for name, cls in ENVS.items():
        if cls.DEFAULT_TEMPLATE is not None and issubclass(cls, WaypointEnv):
            out += [(name, a) for a in load(cls.DEFAULT_TEMPLATE).action_names]
    return out


def test_shipped_actions_are_covered():
    assert {("BallValve", "grasp_turn"), ("BallValve", "push_turn"),
            ("WaypointDoor", "unlock_and_open")} <= set(shipped_actions())


@pytest.mark.slow
@pytest.mark.parametrize("env_name,action", shipped_actions(), ids=lambda v: str(v))
def test_servo_completes_template_action(env_name, action):
    env = make_gymnasium_env(env_name, action=action)  # default horizon, terminate_on_success False
    policy = ServoPolicy(env.observation_spec)
    result = evaluate(env, policy, episodes=SEEDS, seed=0, policy_name="servo", progress=False)
    assert len(result.episodes) == SEEDS
    assert [e.seed for e in result.episodes] == list(range(SEEDS))
    for ep in result.episodes:
        assert ep.success, ep.to_dict()
        assert ep.waypoints_reached == ep.n_waypoints == len(env.robosuite_env.template.action(action).waypoints_spec)
        assert len(ep.reached_at) == ep.n_waypoints and ep.reached_at == sorted(ep.reached_at)
        assert ep.reached_at[-1] < ep.steps  # all reached before the horizon
        assert np.isfinite(ep.final_position_error) and ep.final_position_error < 0.05
    assert result.success_rate == 1.0
    assert (result.env, result.template, result.action) == (env_name, env.robosuite_env.template_name, action)
    d = result.to_dict()
    assert d["episodes"] == SEEDS and d["success_rate"] == 1.0
    env.close()


@pytest.mark.slow
def test_fast_control_matches_robosuite_controller():
    """Same seed, same servo actions through a whole push_turn: the fast path tracks robosuite's OSC_POSE.

    In free space the two agree to round-off. Sliding contact with the lever amplifies the ~1e-11
    relative torque difference (up to ~1 mm mid-push), and the arm comes to rest where the contact left
    it (3e-5 to 4.4e-4 m apart, depending on the CPU), so the contact phase and the rest pose are held
    to a 2 mm and a 1 mm bound and the outcome to equality. Robosuite's null-space
    posture on both: the waypoint posture is solved from each path's own state, and the contact phase
    amplifies that difference too (tests/envs/test_nullspace_posture.py covers it on both paths).
    """
    fast = make_gymnasium_env("BallValve", action="push_turn", fast_control=True, horizon=200, nullspace_posture="start")
    stock = make_gymnasium_env("BallValve", action="push_turn", fast_control=False, horizon=200, nullspace_posture="start")
    assert fast.robosuite_env.fast_arm_control is not None and stock.robosuite_env.fast_arm_control is None
    policy = ServoPolicy(fast.observation_spec)
    obs_f, _ = fast.reset(seed=3)
    obs_s, _ = stock.reset(seed=3)
    np.testing.assert_array_equal(obs_f, obs_s)
    start = fast.robosuite_env.eef_pose()[0]
    for step in range(200):
        action = policy.action(obs_f)
        obs_f, *_ = fast.step(action)
        obs_s, *_ = stock.step(action)
        (pf, Rf), (ps, Rs) = fast.robosuite_env.eef_pose(), stock.robosuite_env.eef_pose()
        free_space = fast.robosuite_env.sequencer.index < 2  # approach, before the fingers touch the lever
        bound = 1e-9 if free_space else 2e-3
        assert np.linalg.norm(pf - ps) < bound, (step, np.linalg.norm(pf - ps))
        assert geo.angle_between(Rf, Rs) < (1e-9 if free_space else 2e-2)
    assert np.linalg.norm(fast.robosuite_env.eef_pose()[0] - start) > 0.05  # the arm really moved
    assert fast.robosuite_env.handle_angle > 1.6 and stock.robosuite_env.handle_angle > 1.6  # same outcome: both pushed through
    np.testing.assert_allclose(fast.robosuite_env.eef_pose()[0], stock.robosuite_env.eef_pose()[0], atol=1e-3, rtol=0)
    fast.close()
    stock.close()
