"""Every environment in :data:`at_suite.ENVS`: API checkers, seeding, rollouts, observation content, registration.

One module, parametrised over the registered names (test ids are the gymnasium ids ``at_suite/<Name>-v0``).
Envs are built with short horizons and ``hard_reset=False`` (the default) to keep the module fast.
"""

from __future__ import annotations

import warnings

import gymnasium
import mujoco
import numpy as np
import pytest
import robosuite as suite
from stable_baselines3.common import env_checker as sb3_checker

import at_suite
from at_suite.envs import ENVS, OBS_KEY, ArmEnv, gym_id
from at_suite.envs.gymnasium_env import GymnasiumEnv

NAMES = list(ENVS)
IDS = [gym_id(n) for n in NAMES]
ARM_NAMES = [n for n in NAMES if issubclass(ENVS[n], ArmEnv)]  # Navigation drives a wheeled base, no arm
HORIZON = 30
FORBIDDEN_OBS_WORDS = ("handle", "door", "hinge", "valve")

# Warnings that may be raised while the checkers run and are not about the environment's API. Every other
# warning (in particular every gymnasium / stable-baselines3 checker warning) fails the test. The list is
# empty: with gymnasium 1.4 and stable-baselines3 2.9 the checkers raise no warning for these envs.
ALLOWED_WARNINGS: tuple[tuple[type[Warning], str], ...] = ()
# Per env: Push's action is (angle, length) in [0, 1]^2 and SequentialReach's joint targets are in [0, 1], as
# their tasks define them; stable-baselines3's checker recommends [-1, 1] (its algorithms rescale into any Box
# action space, so that is a recommendation only).
ENV_ALLOWED_WARNINGS: dict[str, tuple[tuple[type[Warning], str], ...]] = {
    "Push": ((UserWarning, "We recommend you to use a symmetric and normalized Box action space"),),
    "SequentialReach": ((UserWarning, "We recommend you to use a symmetric and normalized Box action space"),),
}

# Per env: keyword arguments of the random rollout, which must run its whole horizon. Navigation terminates
# on a collision as well as on success.
ROLLOUT_KWARGS: dict[str, dict] = {"Navigation": {"terminate_on_collision": False}}

parametrize_envs = pytest.mark.parametrize("name", NAMES, ids=IDS)


def make(name: str, **kw) -> GymnasiumEnv:
    """The registered gymnasium env, unwrapped from gymnasium's wrappers (an at_suite GymnasiumEnv)."""
    kw.setdefault("horizon", HORIZON)
    env = gymnasium.make(gym_id(name), **kw).unwrapped
    assert isinstance(env, GymnasiumEnv)
    return env


def task_object_body(env: GymnasiumEnv) -> str | None:
    """Root body of the env's task object (the template's anchor), None for WaypointReach."""
    u = env.robosuite_env
    return u.template.anchor if u.template is not None else None


def task_joints(env: GymnasiumEnv) -> list[str]:
    """Every joint in the model that is not one of the robot's arm or gripper joints."""
    u = env.robosuite_env
    m = u.mj_model
    robot_qpos = set(u.arm_qpos_indexes.tolist()) | set(u.gripper_qpos_indexes.tolist())
    robot_qpos |= set(u.robots[0]._ref_joint_pos_indexes)
    names = []
    for j in range(m.njnt):
        if int(m.jnt_qposadr[j]) not in robot_qpos:
            names.append(mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j))
    return names


def has_free_joint(env: GymnasiumEnv) -> bool:
    """Whether the task object's root body moves on a free joint (placed through its qpos, not its body pose)."""
    u = env.robosuite_env
    body = task_object_body(env)
    if body is None:
        return False
    bid = u.sim.model.body_name2id(body)
    m = u.mj_model
    return any(int(m.jnt_bodyid[j]) == bid and int(m.jnt_type[j]) == mujoco.mjtJoint.mjJNT_FREE for j in range(m.njnt))


def snapshot(env: GymnasiumEnv) -> dict[str, np.ndarray]:
    """Sim state, task-object placement and waypoint targets after a reset (an env without waypoint
    targets, Navigation: the pose of every body in the model, where its layout moves obstacles and goal)."""
    u = env.robosuite_env
    s = {
        "qpos": u.sim.data.qpos.copy(),
        "qvel": u.sim.data.qvel.copy(),
    }
    if hasattr(u, "targets"):
        s["target_pos"] = np.array([t.position for t in u.targets])
        s["target_quat"] = np.array([t.quat for t in u.targets])
        s["target_gripper"] = np.array([t.gripper for t in u.targets])
    else:
        s["layout_pos"] = u.sim.model.body_pos.copy()
        s["layout_quat"] = u.sim.model.body_quat.copy()
    body = task_object_body(env)
    if body is not None:
        bid = u.sim.model.body_name2id(body)
        s["body_pos"] = u.sim.model.body_pos[bid].copy()
        s["body_quat"] = u.sim.model.body_quat[bid].copy()
        s["body_xpos"] = u.sim.data.xpos[bid].copy()
    return s


def assert_same(a: dict, b: dict) -> None:
    assert a.keys() == b.keys()
    for k in a:
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)


def _unexpected(caught, name: str | None = None) -> list[str]:
    allowed = ALLOWED_WARNINGS + ENV_ALLOWED_WARNINGS.get(name, ())
    out = []
    for w in caught:
        if any(issubclass(w.category, cat) and text in str(w.message) for cat, text in allowed):
            continue
        out.append(f"{w.category.__name__}: {w.message} ({w.filename}:{w.lineno})")
    return out


# -- registration ---------------------------------------------------------------------------------

def test_every_env_registered_with_gymnasium():
    assert NAMES, "at_suite.ENVS is empty"
    assert at_suite.ENVS is ENVS
    for name in NAMES:
        spec = gymnasium.spec(gym_id(name))
        assert spec.id == f"at_suite/{name}-v0"
        assert spec.kwargs["env_name"] == name


# -- API checkers ---------------------------------------------------------------------------------

@pytest.mark.slow
@parametrize_envs
def test_gymnasium_check_env(name):
    from gymnasium.utils.env_checker import check_env

    env = make(name)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env)
    assert not _unexpected(caught), _unexpected(caught)


@pytest.mark.slow
@parametrize_envs
def test_sb3_check_env(name):
    env = make(name)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        sb3_checker.check_env(env, warn=True, skip_render_check=True)
    assert not _unexpected(caught, name), _unexpected(caught, name)
    env.close()


# -- seeding --------------------------------------------------------------------------------------

@pytest.mark.slow
@parametrize_envs
def test_seeding_reproducible_and_random(name):
    a, b = make(name, seed=7), make(name, seed=7)
    assert a.robosuite_env.sim.model.get_xml() == b.robosuite_env.sim.model.get_xml()

    # same seed, two envs: the same state, placement, targets and observation
    obs_a, _ = a.reset(seed=11)
    obs_b, _ = b.reset(seed=11)
    snap = snapshot(a)
    assert_same(snap, snapshot(b))
    np.testing.assert_array_equal(obs_a, obs_b)

    # same env, after some steps, reset with the same seed again: reproduced
    a.action_space.seed(0)
    for _ in range(5):
        a.step(a.action_space.sample())
    obs_again, _ = a.reset(seed=11)
    assert_same(snap, snapshot(a))
    np.testing.assert_array_equal(obs_a, obs_again)

    # other seeds: a different episode (targets always where an episode has them at reset; object placement
    # where there is an object: its body pose, or where the object moves on a free joint, its position)
    free = has_free_joint(a)
    for other in (12, 1234):
        a.reset(seed=other)
        s = snapshot(a)
        if "layout_pos" in snap:  # the robot's start, the goal and the obstacles
            assert not np.allclose(s["qpos"], snap["qpos"]), other
            assert not np.allclose(s["layout_pos"], snap["layout_pos"]), other
            assert not np.allclose(s["layout_quat"], snap["layout_quat"]), other
        elif len(snap["target_pos"]) or not free:  # Push: no targets before its first push
            assert not np.allclose(s["target_pos"], snap["target_pos"]), other
        if "body_pos" in snap and free:
            assert not np.allclose(s["body_xpos"], snap["body_xpos"]), other
        elif "body_pos" in snap:
            assert not np.allclose(s["body_pos"], snap["body_pos"]), other
            assert not np.allclose(s["body_quat"], snap["body_quat"]), other
    a.close()
    b.close()


@pytest.mark.slow
@pytest.mark.parametrize("name", ARM_NAMES, ids=[gym_id(n) for n in ARM_NAMES])
def test_seeding_robot_initial_joints(name):
    """With robosuite's initialisation noise on, the seed also draws the robot's initial joints."""
    a, b = make(name, initialization_noise="default"), make(name, initialization_noise="default")
    a.reset(seed=3)
    b.reset(seed=3)
    snap = snapshot(a)
    assert_same(snap, snapshot(b))
    arm = a.robosuite_env.arm_qpos_indexes
    a.reset(seed=4)
    assert not np.allclose(a.robosuite_env.sim.data.qpos[arm], snap["qpos"][arm])
    a.reset(seed=3)
    assert_same(snap, snapshot(a))


# -- rollout --------------------------------------------------------------------------------------

@pytest.mark.parametrize("name", [pytest.param(n, marks=pytest.mark.slow) if n == "Push" else n for n in NAMES],
                         ids=IDS)  # a Push step runs a whole primitive
def test_random_rollout(name):
    # the whole horizon: no env terminates here (Push terminates on success unless told not to)
    env = make(name, horizon=HORIZON, terminate_on_success=False, **ROLLOUT_KWARGS.get(name, {}))
    space = env.observation_space
    assert space.dtype == np.float32
    env.action_space.seed(123)
    obs, info = env.reset(seed=5)
    assert obs.dtype == np.float32 and space.contains(obs)
    assert "is_success" in info
    t = 0
    for _ in range(50):
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        t += 1
        assert obs.dtype == np.float32 and obs.shape == space.shape
        assert np.all(np.isfinite(obs)) and space.contains(obs)
        # the adapter clips into the bounds: the unclipped observation must already lie inside them
        raw = env.robosuite_env._get_observations()[OBS_KEY]
        assert np.all(np.isfinite(raw))
        assert np.all(raw >= space.low - 1e-6) and np.all(raw <= space.high + 1e-6)
        assert np.isfinite(reward)
        assert "is_success" in info and isinstance(info["is_success"], bool)
        assert terminated is False
        assert truncated is (t == HORIZON), (t, truncated)
        if truncated:
            obs, info = env.reset()
            assert "is_success" in info
            t = 0
    assert np.all(np.isfinite(env.robosuite_env.sim.data.qpos))
    env.close()


# -- observation content -------------------------------------------------------------------------

@parametrize_envs
def test_observation_has_no_task_object_state(name):
    if name == "Navigation":
        pytest.skip("Navigation has no task object: its lidar observes the walls and obstacles by design")
    env = make(name)
    u = env.robosuite_env
    joints = task_joints(env)
    body = task_object_body(env)
    if name == "BallValve":
        assert u.valve.hinge_joint in joints
    if name == "WaypointDoor":
        assert set(u.door.joints) <= set(joints) and len(u.door.joints) == 2  # hinge and latch
    if not joints and body is None:
        pytest.skip(f"{name} has no task object")
    if name == "Push":
        pytest.skip("Push observes its task object: the disc's position is its observation")

    m, d = u.mj_model, u.mj_data
    env.action_space.seed(0)
    env.reset(seed=0)
    for _ in range(3):
        env.step(env.action_space.sample())
    # kinematics of the current qpos first (after mj_step they lag it by one substep), then the reference
    mujoco.mj_forward(m, d)
    before = u._get_observations()
    robot_qpos = d.qpos[u.arm_qpos_indexes].copy()

    for j in joints:
        adr = u.sim.model.get_joint_qpos_addr(j)
        lo, hi = m.jnt_range[m.joint(j).id]
        d.qpos[adr] = lo + 0.6 * (hi - lo) if hi > lo else d.qpos[adr] + 0.5
    if body is not None:  # move the whole object as well
        bid = u.sim.model.body_name2id(body)
        m.body_pos[bid] += [0.03, -0.02, 0.0]
    mujoco.mj_forward(m, d)
    after = u._get_observations()

    np.testing.assert_array_equal(d.qpos[u.arm_qpos_indexes], robot_qpos)
    assert before.keys() == after.keys()
    for k in before:
        np.testing.assert_array_equal(before[k], after[k], err_msg=k)
    np.testing.assert_array_equal(env._obs(before), env._obs(after))


@parametrize_envs
def test_observation_keys_name_no_task_object(name):
    env = make(name)
    keys = list(env.robosuite_env.reset(seed=0).keys()) + list(env.robosuite_env.observation_spec().keys())
    keys += [c for c, _ in env.observation_spec.components]
    for k in keys:
        assert not any(w in k.lower() for w in FORBIDDEN_OBS_WORDS), k


# -- robosuite registration -----------------------------------------------------------------------

@parametrize_envs
def test_robosuite_make_alone(name):
    env = suite.make(name, **({"robots": "Panda"} if name in ARM_NAMES else {}))
    assert type(env) is ENVS[name]
    cls = ENVS[name]
    if cls.DEFAULT_TEMPLATE is None:
        assert env.template is None
    else:
        assert env.template.name == cls.DEFAULT_TEMPLATE
        assert env.action_name == env.template.action_names[0]
    obs = env.reset()
    assert "at-state" in obs
    low, _ = env.action_spec
    obs, reward, done, info = env.step(np.zeros_like(low))
    assert np.all(np.isfinite(obs["at-state"])) and np.isfinite(reward) and "is_success" in info
    env.close()


def test_stock_door_not_shadowed_and_base_not_registered():
    from robosuite.environments.base import REGISTERED_ENVS
    from robosuite.environments.manipulation.door import Door

    from at_suite.envs import WaypointEnv

    assert REGISTERED_ENVS["Door"] is Door
    assert "WaypointEnv" not in REGISTERED_ENVS
    assert WaypointEnv not in REGISTERED_ENVS.values()
    for name, cls in ENVS.items():
        assert REGISTERED_ENVS[name] is cls
    env = suite.make("Door", robots="Panda", has_renderer=False, has_offscreen_renderer=False,
                     use_camera_obs=False, hard_reset=False, horizon=5)
    assert type(env) is Door
    assert not isinstance(env, WaypointEnv)
    env.close()
