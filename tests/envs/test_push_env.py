"""The Push env: reset, one push per step through the template action, the invalid-action path, the
control-step budget, the observation and reward, and the scripted policy reaching the goal."""

from __future__ import annotations

import numpy as np
import pytest

from at_suite.agents.push_policies import ScriptedPushPolicy
from at_suite.envs import ActionError, EnvConfigError, OBS_KEY
from at_suite.envs.manipulation.push import Push
from at_suite.tasks.push import DISC_END_OUTSIDE, START_OUTSIDE, encode_action, in_rect, plan_push


@pytest.fixture(scope="module")
def env():
    e = Push(robots="Panda")
    yield e
    e.close()


def test_reset_observation_and_info(env):
    obs = env.reset(seed=3)
    o = obs[OBS_KEY]
    assert o.shape == (4,) and env.observation_spec_flat.size == 4
    np.testing.assert_allclose(o[:2], env.disc_position())  # no noise by default
    np.testing.assert_allclose(o[2:], env.geometry.default_goal)
    assert in_rect(o[:2], env.geometry.object_space)
    assert env.distance() >= env.goal_margin
    info = env.reset_info()
    assert info["is_success"] is False and info["disc_outside_object_space"] is False
    assert {"disc_x", "disc_y", "goal_x", "goal_y", "distance"} <= set(info)
    low, high = env.action_spec
    np.testing.assert_array_equal(low, [0, 0]) and np.testing.assert_array_equal(high, [1, 1])
    first = o.copy()
    env.reset(seed=3)
    np.testing.assert_array_equal(env._get_observations()[OBS_KEY], first)
    env.reset(seed=4)
    assert not np.allclose(env._get_observations()[OBS_KEY][:2], first[:2])


def test_one_push_runs_the_template_action(env):
    obs = env.reset(seed=3)
    disc = obs[OBS_KEY][:2]
    action = encode_action(0.0, 0.05, env.geometry)  # 5 cm away from the base
    plan = plan_push(disc, action, env.geometry)
    assert plan.valid
    obs, reward, done, info = env.step(action)
    assert info["invalid_action"] is None and info["push_completed"] and not info["budget_exhausted"]
    assert 0 < info["control_steps"] <= env.control_budget and info["waypoints_reached"] == 5
    assert [t.label for t in env.targets] == ["above start", "down to push height", "push to end", "up", "home"]
    np.testing.assert_allclose(env.targets[1].position[:2], plan.start, atol=1e-9)
    np.testing.assert_allclose(env.targets[2].position[:2], plan.end, atol=1e-9)
    assert env.targets[1].position[2] == pytest.approx(env.geometry.push_height)
    np.testing.assert_allclose(env.targets[4].position, env.home_position, atol=1e-9)
    moved = env.disc_position() - disc
    assert moved[0] > 0.02 and abs(moved[1]) < 0.02, moved  # pushed towards +x
    assert reward == pytest.approx(-env.distance() / env.geometry.max_distance)
    assert env.timestep == 1 and not done and info["truncated"] is False


def test_invalid_action_not_executed(env):
    obs = env.reset(seed=3)
    qpos = env.sim.data.qpos.copy()
    # the disc 0.25 m further along +y leaves the object space (at most 0.15 m from its centre line)
    action = encode_action(np.pi / 2, 0.25, env.geometry)
    assert plan_push(obs[OBS_KEY][:2], action, env.geometry).invalid_reason == DISC_END_OUTSIDE
    obs2, reward, done, info = env.step(action)
    assert info["invalid_action"] == DISC_END_OUTSIDE and info["control_steps"] == 0
    np.testing.assert_array_equal(env.sim.data.qpos, qpos)  # nothing moved
    np.testing.assert_array_equal(obs2[OBS_KEY], obs[OBS_KEY])
    assert not done and env.timestep == 1
    assert reward == pytest.approx(-env.distance() / env.geometry.max_distance)  # no penalty by default


def test_invalid_start_and_penalty():
    e = Push(robots="Panda", invalid_penalty=0.5, object_space=((0.40, 0.70), (-0.2, 0.2)))
    try:
        e.reset(seed=0)
        # a disc near the workspace's far x border pushed towards -x starts beyond it when placed there
        e.sim.data.set_joint_qpos(e._disc_joint, np.concatenate([e.to_world(np.array([0.68, 0.0, -0.092])),
                                                                 [1, 0, 0, 0]]))
        e.sim.forward()
        e._observe()
        action = encode_action(np.pi, 0.05, e.geometry)
        _, reward, _, info = e.step(action)
        assert info["invalid_action"] == START_OUTSIDE
        assert reward == pytest.approx(-e.distance() / e.geometry.max_distance - 0.5)
    finally:
        e.close()


def test_budget_ends_a_push():
    e = Push(robots="Panda", control_budget=5)
    try:
        e.reset(seed=3)
        _, _, done, info = e.step(encode_action(0.0, 0.05, e.geometry))
        assert info["budget_exhausted"] and not info["push_completed"] and info["control_steps"] == 5
        assert info["waypoints_reached"] < 5 and not done
        _, _, _, info = e.step(encode_action(0.0, 0.05, e.geometry))  # the env stays usable
        assert info["control_steps"] == 5
    finally:
        e.close()


def test_action_and_argument_errors(env):
    env.reset(seed=0)
    for bad in ([0.5], [0.5, 1.5], [np.nan, 0.5]):
        with pytest.raises(ActionError, match="action"):
            env.step(np.array(bad))
    assert env.timestep == 0
    for kwargs, name in [({"goal": (2.0, 0.0)}, "goal"), ({"goal_margin": 0}, "goal_margin"),
                         ({"control_budget": 0}, "control_budget"), ({"obs_noise": -1}, "obs_noise"),
                         ({"workspace": ((0, 1), (1, 0))}, "workspace"), ({"random_goal": "yes"}, "random_goal"),
                         ({"max_episode_steps": 5, "horizon": 5}, "max_episode_steps"),
                         ({"template": "ball_valve"}, "template")]:
        with pytest.raises(EnvConfigError, match=f"^{name}"):
            Push.check_arguments(kwargs)


def test_random_goal_and_noise():
    e = Push(robots="Panda", random_goal=True, obs_noise=0.01)
    try:
        goals = []
        for seed in (1, 2):
            o = e.reset(seed=seed)[OBS_KEY]
            goals.append(o[2:].copy())
            assert in_rect(o[2:], e.geometry.object_space)
            assert 0 < np.linalg.norm(o[:2] - e.disc_position()) < 0.06
        assert not np.allclose(goals[0], goals[1])
        np.testing.assert_array_equal(e.reset(seed=1)[OBS_KEY][2:], goals[0])
    finally:
        e.close()


@pytest.mark.slow
@pytest.mark.parametrize("robot", ["Panda", "UR5e"])
def test_scripted_policy_reaches_the_goal(robot):
    e = Push(robots=robot)
    policy = ScriptedPushPolicy(e.geometry)
    try:
        obs = e.reset(seed=11)[OBS_KEY]
        done, info, pushes = False, {}, 0
        while not done:
            action, _ = policy.predict(obs)
            o, reward, done, info = e.step(action)
            obs = o[OBS_KEY]
            pushes += 1
            assert info["invalid_action"] is None and info["push_completed"], info
        assert info["is_success"] and info["terminated"] and pushes <= e.horizon
        assert info["distance"] < e.goal_margin
    finally:
        e.close()


def test_vector_actions_name_the_same_pushes():
    e = Push(robots="Panda", action_repr="vector")
    try:
        low, high = e.action_spec
        np.testing.assert_array_equal(low, [-1, -1]) and np.testing.assert_array_equal(high, [1, 1])
        obs = e.reset(seed=3)[OBS_KEY]
        angle_action = encode_action(0.0, 0.05, e.geometry)
        vector = np.array([0.05 / e.geometry.max_push_distance, 0.0])
        np.testing.assert_allclose(e.normalised_action(vector), angle_action, atol=1e-12)
        _, _, _, info = e.step(vector)
        assert info["invalid_action"] is None and info["angle"] == pytest.approx(0.0)
        assert info["length"] == pytest.approx(0.05)
        with pytest.raises(ActionError, match=r"\(dx, dy\) in \[-1, 1\]"):
            e.step(np.array([1.5, 0.0]))
        # the scripted policy answers in the env's form
        policy = ScriptedPushPolicy(e.geometry, action_repr="vector")
        a, _ = policy.predict(obs)
        np.testing.assert_allclose(e.normalised_action(a), ScriptedPushPolicy(e.geometry).predict(obs)[0],
                                   atol=1e-6)
    finally:
        e.close()
    with pytest.raises(EnvConfigError, match="action_repr"):
        Push.check_arguments({"action_repr": "polar"})


def test_a_video_recorder_sees_frames_inside_a_push(env):
    calls = []
    env.reset(seed=3)
    env.frame_hook = lambda: calls.append(env.sim.data.time)
    try:
        _, _, _, info = env.step(encode_action(0.0, 0.05, env.geometry))
    finally:
        env.frame_hook = None
    assert len(calls) == info["control_steps"] // env.frame_hook_every > 5
    assert calls == sorted(calls) and calls[0] < calls[-1]  # during the motion, not after it
