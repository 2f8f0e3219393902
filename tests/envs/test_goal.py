"""The goal-conditioned view of the waypoint task: goals read from the flat observation, the goal reward
equal to the env's, goal episodes, and the relabelled rewards of the replay buffer."""

from __future__ import annotations

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from at_suite import geometry as geo
from at_suite.agents.servo import ServoPolicy
from at_suite.envs.goal import (GOAL_SIZE, GoalConditionedPolicy, GoalLayoutError, GoalWaypointEnv, goal_errors,
                                SPEED_INDEX, goal_reward, split_observation)
from at_suite.envs.gymnasium_env import make_gymnasium_env
from at_suite.rewards import RewardConfig, gripper_error, in_success_region, waypoint_reward
from at_suite.templates import GRIPPER_OPEN

REWARD = {"reached_credit": 0.0, "position_scale": 30.0, "position_coarse_weight": 0.5, "orientation_weight": 1.0,
          "orientation_coarse_weight": 0.5, "settle_weight": 0.5, "settle_gate_scale": 30.0,
          "success_bonus": 1.0}


def _random_rotations(rng, n):
    return np.stack([geo.axis_angle_to_mat(rng.normal(size=3)) for _ in range(n)])


def _goals(rng, n):
    R = _random_rotations(rng, n)
    return np.concatenate([rng.uniform(-1, 1, (n, 3)), geo.rot6d(R), rng.uniform(0, 1, (n, 2)),
                           rng.uniform(0, 1, (n, 1))], axis=1), R


def test_goal_errors_match_the_envs_error_functions():
    rng = np.random.default_rng(0)
    a, Ra = _goals(rng, 50)
    d, Rd = _goals(rng, 50)
    d[:, 9:11] = d[:, 9:10]  # a desired goal's fingers are equal (half the opening each)
    pos, ori, grip = goal_errors(a, d)
    np.testing.assert_allclose(pos, np.linalg.norm(a[:, :3] - d[:, :3], axis=1), atol=1e-12)
    np.testing.assert_allclose(ori, [geo.angle_between(x, y) for x, y in zip(Ra, Rd)], atol=1e-9)
    fingers = a[:, 9:11] * GRIPPER_OPEN / 2
    np.testing.assert_allclose(grip, gripper_error(fingers, d[:, 9] * GRIPPER_OPEN), atol=1e-12)


def test_goal_errors_are_precise_near_zero_rotation():
    R = geo.axis_angle_to_mat([0.0, 0.0, 1e-4])
    a = np.concatenate([np.zeros(3), geo.rot6d(np.eye(3)), np.zeros(2)])
    d = np.concatenate([np.zeros(3), geo.rot6d(R), np.zeros(2)])
    assert goal_errors(a, d)[1] == pytest.approx(1e-4, rel=1e-6)


def test_goal_reward_is_the_waypoint_reward_of_the_goal_errors_and_vectorised():
    rng = np.random.default_rng(1)
    a, _ = _goals(rng, 20)
    d, _ = _goals(rng, 20)
    d[:, :3] = a[:, :3] + rng.normal(0.0, 0.02, (20, 3))  # within the settle term's gate
    config = RewardConfig.from_dict(REWARD)
    pos, ori, grip = goal_errors(a, d)
    expected = waypoint_reward(pos, grip, ori, config, joint_speed=a[:, 11]).total
    assert not np.allclose(expected, waypoint_reward(pos, grip, ori, config).total)  # the settle term counts
    np.testing.assert_allclose(goal_reward(a, d, config), expected, atol=1e-12)
    assert goal_reward(a[3], d[3], config) == pytest.approx(expected[3], abs=1e-12)


def test_goal_reward_at_the_goal_is_the_max_reward():
    rng = np.random.default_rng(2)
    a, _ = _goals(rng, 1)
    a[:, 11] = 0.0  # still
    config = RewardConfig.from_dict(REWARD)
    assert float(np.squeeze(goal_reward(a, a, config))) == pytest.approx(config.max_reward, abs=1e-9)


@pytest.fixture(scope="module")
def flat_env():
    env = make_gymnasium_env("WaypointReach", reward_config=REWARD, horizon=90)
    yield env
    env.close()


def _servo_rollout(env, seed, steps):
    servo = ServoPolicy(env.observation_spec)
    obs, _ = env.reset(seed=seed)
    out = []
    for _ in range(steps):
        action, _ = servo.predict(obs)
        nxt, reward, term, trunc, info = env.step(action)
        out.append((obs, nxt, reward, info))
        obs = nxt
        if term or trunc:
            break
    return out


@pytest.mark.slow
def test_compute_reward_equals_the_envs_reward_on_the_same_goals(flat_env):
    """Along a servo episode (waypoints reached, gripper switched), the goal reward of the goal reached
    after each step and the goal asked for during it is the env's reward."""
    config = RewardConfig.from_dict(REWARD)
    steps = _servo_rollout(flat_env, seed=3, steps=90)
    assert max(info["waypoints_reached"] for *_, info in steps) >= 1  # the goal changes along the episode
    bonus_paid = []
    for obs, nxt, reward, _ in steps:
        achieved = split_observation(nxt, flat_env.observation_spec)["achieved_goal"]
        desired = split_observation(obs, flat_env.observation_spec)["desired_goal"]
        assert float(goal_reward(achieved, desired, config)) == pytest.approx(reward, abs=2e-5)
        pos, ori, grip = goal_errors(achieved, desired)
        bonus_paid.append(bool(in_success_region(pos, ori, grip, achieved[SPEED_INDEX], config)))
    assert any(bonus_paid) and not all(bonus_paid)  # the success bonus is paid on some steps, not all


@pytest.mark.slow
def test_an_action_cost_is_reported_in_info_and_charged_by_compute_reward(flat_env):
    from at_suite.rewards import action_effort

    reward = {**REWARD, "action_weight": 2.0}
    env = GoalWaypointEnv(make_gymnasium_env("WaypointReach", reward_config=reward, horizon=30))
    inner = env.unwrapped.robosuite_env
    assert inner.arm_action_slice == (0, 6)
    obs, _ = env.reset(seed=1)
    rng = np.random.default_rng(0)
    achieved, desired, infos = [], [], []
    for _ in range(5):
        action = rng.uniform(-1, 1, 7).astype(np.float32)
        action[6] = 1.0  # a saturated gripper action is not charged
        nxt, reward_paid, _, _, info = env.step(action)
        assert info["action_effort"] == action_effort(action[:6].astype(np.float64))
        assert info["reward_action"] == -2.0 * info["action_effort"]
        # robosuite's reward(action): the same cost
        assert inner.reward(action) - inner.reward(None) == pytest.approx(-2.0 * info["action_effort"], abs=1e-12)
        assert reward_paid == float(env.compute_reward(nxt["achieved_goal"], obs["desired_goal"], info))
        achieved.append(nxt["achieved_goal"]), desired.append(obs["desired_goal"]), infos.append(info)
        obs = nxt
    batch = env.compute_reward(np.stack(achieved), np.stack(desired), np.array(infos, dtype=object))
    np.testing.assert_array_equal(batch, [env.compute_reward(a, d, i) for a, d, i in zip(achieved, desired, infos)])
    with pytest.raises(GoalLayoutError, match=r"^compute_reward: reward.action_weight > 0 charges the step's action"):
        env.compute_reward(achieved[0], desired[0], {})
    with pytest.raises(GoalLayoutError, match=r"^compute_reward: reward.action_weight > 0 charges the step's action"):
        env.compute_reward(achieved[0], desired[0], None)
    with pytest.raises(GoalLayoutError, match=r"^compute_reward: 5 infos for 2 goals"):
        env.compute_reward(np.stack(achieved[:2]), np.stack(desired[:2]), infos)
    env.close()
    flat_env.reset(seed=1)  # without the cost: no effort computed, none reported
    *_, info = flat_env.step(np.full(7, 0.5))
    assert "action_effort" not in info and info["reward_action"] == 0.0


@pytest.mark.slow
def test_a_success_region_at_the_tolerances_is_reported_in_info_and_read_by_compute_reward():
    """The env's own position_tolerance is the region, not the config's success_position."""
    reward = {**REWARD, "success_at_tolerance": True, "success_position": 0.5}
    flat = make_gymnasium_env("WaypointReach", reward_config=reward, horizon=90, position_tolerance=0.03)
    inner = flat.robosuite_env
    config = inner.reward_config
    steps = _servo_rollout(flat, seed=3, steps=90)
    assert max(info["waypoints_reached"] for *_, info in steps) >= 1
    paid = []
    for obs, nxt, reward_paid, info in steps:
        region = info["success_region"]
        # the env's position_tolerance; WaypointReach's 5 deg and gripper 1 cm
        assert region == pytest.approx((0.03, np.deg2rad(5.0), 0.01), abs=1e-12)
        achieved = split_observation(nxt, flat.observation_spec)["achieved_goal"]
        desired = split_observation(obs, flat.observation_spec)["desired_goal"]
        assert float(goal_reward(achieved, desired, config, region=np.array(region))) == pytest.approx(reward_paid,
                                                                                                       abs=2e-5)
        paid.append(info["reward_success"] > 0)
        if paid[-1]:
            assert info["position_error"] <= 0.03
    assert any(paid) and not all(paid)
    goal_env = GoalWaypointEnv(flat)
    obs, _ = goal_env.reset(seed=4)
    nxt, reward_paid, *_, info = goal_env.step(np.zeros(7, np.float32))
    assert reward_paid == float(goal_env.compute_reward(nxt["achieved_goal"], obs["desired_goal"], info))
    # the same transition judged by a region that holds it and by one that does not: each info's own region
    assert nxt["achieved_goal"][SPEED_INDEX] < config.success_speed
    batch = goal_env.compute_reward(np.stack([nxt["achieved_goal"]] * 3), np.stack([obs["desired_goal"]] * 3),
                                    [info, {**info, "success_region": (10.0, np.inf, np.inf)},
                                     {**info, "success_region": (0.0, 0.0, 0.0)}])
    assert batch[0] == reward_paid and batch[1] - batch[2] == pytest.approx(config.success_bonus, abs=1e-9)
    with pytest.raises(GoalLayoutError, match=r"^compute_reward: reward.success_at_tolerance reads the waypoint's"):
        goal_env.compute_reward(nxt["achieved_goal"], obs["desired_goal"], {})
    with pytest.raises(GoalLayoutError, match=r"^compute_reward: reward.success_at_tolerance reads the waypoint's"):
        goal_env.compute_reward(nxt["achieved_goal"], obs["desired_goal"], {"success_region": ("a", 1, 2)})
    goal_env.close()


@pytest.mark.slow
def test_the_desired_goal_holds_the_waypoint(flat_env):
    obs, _ = flat_env.reset(seed=4)
    inner = flat_env.robosuite_env
    wp = inner.sequencer.current
    desired = split_observation(obs, flat_env.observation_spec)["desired_goal"]
    np.testing.assert_allclose(desired[:3], wp.position, atol=1e-6)
    np.testing.assert_allclose(geo.rot6d_to_mat(desired[3:9]), wp.rotation, atol=1e-6)
    np.testing.assert_allclose(desired[9:11], [wp.gripper / GRIPPER_OPEN] * 2, atol=1e-6)
    assert desired[11] == 0.0  # a still arm
    achieved = split_observation(obs, flat_env.observation_spec)["achieved_goal"]
    assert achieved[11] == pytest.approx(inner.joint_speed(), rel=1e-5)


@pytest.mark.slow
@pytest.mark.filterwarnings("ignore:.*different from the unwrapped version")
def test_goal_env_is_check_env_clean_and_pays_the_goal_reward():
    env = GoalWaypointEnv(make_gymnasium_env("WaypointReach", reward_config=REWARD, horizon=60))
    check_env(env.unwrapped, skip_render_check=True)
    check_env(env, skip_render_check=True)
    obs, info = env.reset(seed=0)
    assert set(obs) == {"observation", "achieved_goal", "desired_goal"}
    assert obs["achieved_goal"].shape == obs["desired_goal"].shape == (GOAL_SIZE,)
    assert info["is_success"] is False
    nxt, reward, *_ = env.step(env.action_space.sample())
    assert reward == pytest.approx(float(env.compute_reward(nxt["achieved_goal"], obs["desired_goal"], {})))
    env.close()


@pytest.mark.slow
def test_each_waypoint_is_a_goal_episode_that_continues_the_simulation():
    env = GoalWaypointEnv(make_gymnasium_env("WaypointReach", reward_config=REWARD, horizon=150))
    servo = ServoPolicy(env.unwrapped.observation_spec)
    inner = env.unwrapped.robosuite_env
    obs, _ = env.reset(seed=3)
    asked = obs["desired_goal"].copy()
    for _ in range(150):
        flat = env.unwrapped._obs(inner._get_observations())
        obs, _, term, trunc, info = env.step(servo.predict(flat)[0])
        if term or trunc:
            break
    assert trunc and not term and info["is_success"] and info["waypoints_reached"] == 1
    np.testing.assert_array_equal(obs["desired_goal"], asked)  # the final observation keeps its goal
    qpos = inner.sim.data.qpos.copy()
    obs2, info2 = env.reset()  # no seed: the next waypoint, same simulation
    assert info2["continued"] and info2["is_success"] is False
    np.testing.assert_array_equal(inner.sim.data.qpos, qpos)
    np.testing.assert_allclose(obs2["desired_goal"][:3], inner.sequencer.current.position, atol=1e-6)
    assert not np.allclose(obs2["desired_goal"], asked)
    obs3, info3 = env.reset(seed=3)  # a seed resets the simulation
    assert not info3["continued"]
    np.testing.assert_array_equal(obs3["desired_goal"], asked)
    env.close()


@pytest.mark.slow
def test_a_reward_with_reached_credit_or_a_layout_without_goals_is_refused():
    with pytest.raises(GoalLayoutError, match=r"^reward.reached_credit: "):
        GoalWaypointEnv(make_gymnasium_env("WaypointReach", horizon=10))
    with pytest.raises(GoalLayoutError, match=r"^observation: goals need the 'full' layout"):
        GoalWaypointEnv(make_gymnasium_env("WaypointReach", reward_config=REWARD, horizon=10, observation="relative"))


@pytest.mark.slow
def test_goal_conditioned_policy_feeds_the_split_observation(flat_env):
    seen = []

    class Recorder:
        def predict(self, observation, state=None, episode_start=None, deterministic=True):
            seen.append(observation)
            return np.zeros(7, np.float32), None

    obs, _ = flat_env.reset(seed=5)
    GoalConditionedPolicy(Recorder(), flat_env.observation_spec).predict(obs)
    expected = split_observation(obs, flat_env.observation_spec)
    assert set(seen[0]) == set(expected)
    for key in expected:
        np.testing.assert_array_equal(seen[0][key], expected[key])
