"""The SequentialReach environment: touches from MuJoCo contacts for each object, the joint-target action,
the observation options, success and termination, seeded placement, the gymnasium checker and the
curriculum's two configs. (The registered-env matrix, tests/envs/test_registered_envs.py, runs the shared
checks on it too.)"""

from __future__ import annotations

import warnings
from pathlib import Path

import gymnasium
import mujoco
import numpy as np
import pytest
import robosuite as suite

from at_suite.envs import EnvConfigError, gym_id
from at_suite.envs.core import ActionError
from at_suite.envs.manipulation.sequential_reach import WORKSPACE_JOINT_RANGES, SequentialReach
from at_suite.tasks.sequential_reach import DEFAULT_POSITIONS, LOOP, OBSTACLES, TouchGate

CONFIGS = Path(__file__).resolve().parents[2] / "configs"


@pytest.fixture(scope="module")
def env():
    e = suite.make("SequentialReach", robots="Panda", positions="default", initialization_noise=None, horizon=40)
    yield e
    e.close()


def hold(env: SequentialReach) -> np.ndarray:
    """The action whose joint targets are the arm's joint positions now."""
    q = env.sim.data.qpos[env.arm_qpos_indexes]
    r = env._ranges
    return np.clip((q - r[:, 0]) / (r[:, 1] - r[:, 0]), 0.0, 1.0)


def put_under_hand(env: SequentialReach, name: str, depth: float = 0.005) -> np.ndarray:
    """Move object ``name`` so that the hand's fingertips sink ``depth`` into its top face; return its old position."""
    m, d = env.mj_model, env.mj_data
    bid = env._object_body_ids[name]
    old = m.body_pos[bid].copy()
    hand = d.site_xpos[env.eef_site_id]
    m.body_pos[bid] = [hand[0], hand[1], hand[2] - env.objects[name].size[2] + depth]
    mujoco.mj_forward(m, d)
    return old


def put_back(env: SequentialReach, name: str, pos: np.ndarray) -> None:
    env.mj_model.body_pos[env._object_body_ids[name]] = pos
    mujoco.mj_forward(env.mj_model, env.mj_data)


# --------------------------------------------------------------------------- touch detection
@pytest.mark.parametrize("name", LOOP + OBSTACLES)
def test_contact_of_the_hand_with_each_object(env, name):
    env.reset()
    assert env.contacts() == frozenset()
    old = put_under_hand(env, name)
    assert env.contacts() == {name}
    _, reward, _, info = env.step(hold(env))
    assert info["touched"] == (name,)  # the first step of the contact is the touch
    kind_reward = 15.0 if name in LOOP else -5.0  # a first target touch is new; an obstacle costs 5
    assert info["touch_reward"] == kind_reward
    assert info["obstacle_contact"] is (name in OBSTACLES)
    _, _, _, info = env.step(hold(env))
    assert env.contacts() == {name} and info["touched"] == ()  # still in contact: no new touch
    put_back(env, name, old)
    assert env.contacts() == frozenset()
    assert info["touch_sequence"] == ((name,) if name in LOOP else ())
    assert info["obstacle_contacts"] == (name in OBSTACLES)


def test_contact_with_an_arm_link_is_no_touch(env):
    env.reset()
    m, d = env.mj_model, env.mj_data
    link = env.sim.model.body_name2id(env.robots[0].robot_model.naming_prefix + "link4")
    bid = env._object_body_ids["red"]
    m.body_pos[bid] = d.xpos[link]
    mujoco.mj_forward(m, d)
    robot_geoms = [i for i in range(m.ngeom) if m.geom_bodyid[i] == link]
    pairs = {(int(c.geom1), int(c.geom2)) for c in d.contact[:d.ncon]}
    assert any(a in robot_geoms or b in robot_geoms for a, b in pairs)  # the object does touch the arm
    assert env.contacts() == frozenset()  # but not the hand


def test_a_contact_that_begins_again_under_a_resting_hand_is_the_same_touch(env):
    env.reset()
    a = hold(env)
    old = put_under_hand(env, "green")
    _, _, _, info = env.step(a)
    assert info["touched"] == ("green",)
    put_back(env, "green", old)
    env.step(a)  # the contact breaks
    old = put_under_hand(env, "green")
    _, _, _, info = env.step(a)  # and begins again, the hand where it was
    assert env.contacts() == {"green"} and info["touched"] == () and info["touch_sequence"] == ("green",)
    put_back(env, "green", old)


def test_loop_through_the_env_succeeds(env):
    env.reset()
    env.touch_gate = TouchGate(0.0)  # the objects come to the hand, which never moves: every contact counts
    a = hold(env)
    for name in ("green", "red", "blue", "green"):
        old = put_under_hand(env, name)
        _, _, _, info = env.step(a)
        assert info["touched"] == (name,)
        put_back(env, name, old)
        _, _, _, info = env.step(a)
    assert info["touch_sequence"] == ("green", "red", "blue", "green")
    assert info["cycles"] == 1 and info["clean_cycles"] == 1 and info["is_success"] is True
    assert info["terminated"] is False  # the loop goes on (terminate_on_success is off)
    assert env.episode_metrics([info])["cycles"] == 1.0
    env.touch_gate = TouchGate(env.touch_rearm_distance)


# --------------------------------------------------------------------------- action
def test_joint_targets_scaled_to_each_joint_range(env):
    env.reset()
    ranges = env._ranges
    np.testing.assert_array_equal(ranges, WORKSPACE_JOINT_RANGES["Panda"])  # the Panda's default
    limits = env.mj_model.jnt_range[[env.sim.model.joint_name2id(j) for j in env.robots[0].robot_joints]]
    assert np.all(ranges[:, 0] >= limits[:, 0]) and np.all(ranges[:, 1] <= limits[:, 1])
    start = env.sim.data.qpos[env.arm_qpos_indexes]
    assert np.all(ranges[:, 0] < start) and np.all(start < ranges[:, 1])  # the start pose lies inside
    a = np.linspace(0.0, 1.0, len(ranges))
    np.testing.assert_allclose(env.joint_targets(a), ranges[:, 0] + a * (ranges[:, 1] - ranges[:, 0]))
    np.testing.assert_allclose(env.joint_targets(np.zeros(7)), ranges[:, 0])
    np.testing.assert_allclose(env.joint_targets(np.ones(7)), ranges[:, 1])


def test_joint_limits_as_ranges():
    e = suite.make("SequentialReach", robots="Panda", joint_ranges="limits", initialization_noise=None, horizon=5)
    e.reset()
    limits = e.mj_model.jnt_range[[e.sim.model.joint_name2id(j) for j in e.robots[0].robot_joints]]
    np.testing.assert_array_equal(e._ranges, limits)
    np.testing.assert_allclose(e.joint_targets(np.full(7, 0.5)), limits.mean(axis=1))
    e.close()


def test_the_arm_follows_its_joint_targets():
    ranges = [[-1.0, 1.0], [-0.2, 1.2], [-0.6, 0.6], [-2.8, -1.2], [-0.6, 0.6], [1.4, 3.4], [-0.2, 1.6]]
    e = suite.make("SequentialReach", robots="Panda", obstacles=False, joint_ranges=ranges,
                   initialization_noise=None, horizon=60)
    e.reset(seed=0)
    a = np.array([0.6, 0.4, 0.5, 0.5, 0.5, 0.5, 0.5])
    target = np.array(ranges)[:, 0] + a * np.ptp(ranges, axis=1)
    np.testing.assert_allclose(e.joint_targets(a), target)
    fingers = e.finger_qpos().copy()
    for _ in range(40):
        e.step(a)
    controller = e.robots[0].part_controllers[e.robots[0].arms[0]]
    np.testing.assert_allclose(controller.goal_qpos, target)  # robosuite's controller got the absolute targets
    np.testing.assert_allclose(e.sim.data.qpos[e.arm_qpos_indexes], target, atol=0.05)
    assert e.gripper_opening() <= np.sum(np.abs(fingers)) + 1e-3  # the gripper stays closed
    e.close()


def test_fast_joint_control_matches_robosuites_controller():
    """The env's torques between a control step's first substep and the next one are robosuite's."""
    fast, slow = (suite.make("SequentialReach", robots="Panda", fast_joint_control=f, horizon=20) for f in (True, False))
    fast.reset(seed=2)
    slow.reset(seed=2)
    np.testing.assert_array_equal(fast.sim.data.qpos, slow.sim.data.qpos)
    for a in np.random.default_rng(0).uniform(0.0, 1.0, (15, 7)):
        fast.step(a)
        slow.step(a)
        np.testing.assert_allclose(fast.sim.data.ctrl, slow.sim.data.ctrl, rtol=0, atol=1e-6)
        np.testing.assert_allclose(fast.sim.data.qpos, slow.sim.data.qpos, rtol=0, atol=1e-6)  # rounding only
    fast.close()
    slow.close()


def test_action_checked(env):
    env.reset()
    with pytest.raises(ActionError, match="\\[0, 1\\]"):
        env.step(np.full(7, 1.5))
    with pytest.raises(ActionError, match="expected 7 values"):
        env.step(np.zeros(8))
    lo, hi = env.action_spec
    assert lo.shape == (7,) and np.all(lo == 0) and np.all(hi == 1)


@pytest.mark.parametrize("kwargs, match", [
    ({"joint_ranges": [[0, 1]] * 6}, "joint_ranges"),        # one pair per arm joint
    ({"joint_ranges": [[-4.0, 0.0]] * 7}, "joint_ranges"),   # outside the limits
    ({"joint_ranges": [[1.0, 0.0]] * 7}, "joint_ranges"),
    ({"joint_ranges": "all"}, "joint_ranges"),
    ({"positions": "fixed"}, "positions"),
    ({"positions": {"green": (0.4, 0.0)}}, "positions"),
    ({"min_target_separation": -1.0}, "min_target_separation"),
    ({"reward_config": {"loop_bonus": -1}}, "loop_bonus"),
    ({"sensor_range": 0.0}, "sensor_range"),
    ({"controller_configs": "OSC_POSE"}, "controller_configs"),
    ({"fast_control": True}, "fast_control"),
    ({"obstacles": "no"}, "obstacles"),
    ({"fast_joint_control": 1}, "fast_joint_control"),
    ({"touch_rearm_distance": -0.1}, "touch_rearm_distance"),
])
def test_arguments_checked(kwargs, match):
    with pytest.raises(EnvConfigError, match=match):
        e = suite.make("SequentialReach", robots="Panda", **kwargs)
        e.reset()


# --------------------------------------------------------------------------- observation
def test_observation_joints_and_hand(env):
    obs = env.reset()
    spec = env.observation_spec_flat
    assert spec.names == ("joint_pos", "hand_pos") and spec.size == 10
    np.testing.assert_array_equal(obs["at-state"][:7], env.sim.data.qpos[env.arm_qpos_indexes])
    np.testing.assert_allclose(obs["hand_pos"], env.eef_pose()[0])


def test_privileged_distance_sensors():
    e = suite.make("SequentialReach", robots="Panda", distance_sensors=True, obstacles=False, positions="default",
                   initialization_noise=None, horizon=10)
    obs = e.reset()
    assert e.observation_spec_flat.names == ("joint_pos", "hand_pos", "target_readings", "obstacle_readings")
    assert obs["at-state"].shape == (15,)
    assert np.all(obs["obstacle_readings"] == 1.0)  # no obstacles: nothing in range
    assert set(e.objects) == set(LOOP)
    d = e.object_distances()
    np.testing.assert_allclose(obs["target_readings"], np.clip(d / e.sensor_range, 0, 1))
    put_under_hand(e, "blue")
    obs = e._get_observations()
    assert obs["target_readings"][2] == 0.0 and obs["target_readings"][0] > 0
    e.close()


# --------------------------------------------------------------------------- termination
def test_terminate_on_obstacle():
    e = suite.make("SequentialReach", robots="Panda", positions="default", terminate_on_obstacle=True,
                   initialization_noise=None, horizon=10)
    e.reset()
    put_under_hand(e, "obstacle_1")
    _, _, done, info = e.step(hold(e))
    assert done and info["terminated"] and not info["truncated"] and not info["is_success"]
    e.close()


def test_truncates_at_the_horizon(env):
    env.reset()
    a = hold(env)
    for t in range(1, 41):
        _, _, done, info = env.step(a)
        assert info["truncated"] is (t == 40) and info["terminated"] is False
    assert done


# --------------------------------------------------------------------------- seeding, gymnasium
def test_seeded_reset_determinism():
    a = gymnasium.make(gym_id("SequentialReach")).unwrapped
    obs1, info1 = a.reset(seed=3)
    pos1 = a.robosuite_env.mj_model.body_pos.copy()
    layout1 = a.robosuite_env.layout.positions()
    a.action_space.seed(0)
    for _ in range(3):
        a.step(a.action_space.sample())
    obs2, _ = a.reset(seed=3)
    np.testing.assert_array_equal(obs1, obs2)
    np.testing.assert_array_equal(pos1, a.robosuite_env.mj_model.body_pos)
    assert a.robosuite_env.layout.positions() == layout1
    a.reset(seed=4)
    assert a.robosuite_env.layout.positions() != layout1
    assert info1["touch_sequence"] == () and info1["is_success"] is False and info1["cycles"] == 0
    a.close()


def test_fixed_positions_every_reset(env):
    for seed in (0, 1):
        env.reset(seed=seed)
        assert env.layout.positions() == {k: tuple(map(float, v)) for k, v in DEFAULT_POSITIONS.items()}
        red_base = env.to_base(env.mj_data.xpos[env._object_body_ids["red"]])
        np.testing.assert_allclose(red_base[:2], DEFAULT_POSITIONS["red"], atol=1e-9)


def test_gymnasium_check_env_with_distance_sensors():
    from gymnasium.utils.env_checker import check_env

    e = gymnasium.make(gym_id("SequentialReach"), distance_sensors=True, horizon=20).unwrapped
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(e)
    assert not caught, [str(w.message) for w in caught]
    e.close()


# --------------------------------------------------------------------------- the curriculum's configs
def test_stage_configs_load_and_chain():
    from at_suite.agents.config import load_config

    one = load_config(CONFIGS / "sequential_reach_stage1.yaml")
    two = load_config(CONFIGS / "sequential_reach_stage2.yaml")
    assert one.env == two.env == "SequentialReach" and one.algorithm == two.algorithm == "PPO"
    assert one.env_kwargs["obstacles"] is False and two.env_kwargs["obstacles"] is True
    # stage 2 starts from stage 1's weights: the same observation, action meaning and fixed scene
    assert {k: v for k, v in one.env_kwargs.items() if k != "obstacles"} == \
        {k: v for k, v in two.env_kwargs.items() if k != "obstacles"} == {"robots": "Panda", "positions": "default", "action_range": [-1.0, 1.0]}
    assert one.init_from is None
    assert two.init_from == "runs/sequential_reach_stage1/best_model.zip"


def test_action_range_maps_onto_the_joint_ranges():
    """``action_range=(-1, 1)``: -1, 0 and 1 are each joint's low end, middle and high end, the declared
    Box follows, and a value outside the range is refused."""
    e = suite.make("SequentialReach", robots="Panda", obstacles=False, positions="default", action_range=(-1, 1),
                   has_renderer=False, has_offscreen_renderer=False, use_camera_obs=False)
    lo, hi = e.action_spec
    assert np.all(lo == -1.0) and np.all(hi == 1.0)
    ranges = np.asarray(WORKSPACE_JOINT_RANGES["Panda"])
    np.testing.assert_allclose(e.joint_targets(np.full(7, -1.0)), ranges[:, 0])
    np.testing.assert_allclose(e.joint_targets(np.zeros(7)), ranges.mean(axis=1))
    np.testing.assert_allclose(e.joint_targets(np.ones(7)), ranges[:, 1])
    e.reset()
    with pytest.raises(ActionError, match=r"expected joint targets in \[-1, 1\]"):
        e.step(np.full(7, 1.5))
    with pytest.raises(EnvConfigError, match="action_range"):
        suite.make("SequentialReach", robots="Panda", action_range=(1, 1))
