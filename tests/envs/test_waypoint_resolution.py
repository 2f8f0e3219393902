"""Waypoint targets resolve against the task object's sampled pose; argument validation of the envs.

Poses are computed here by hand (numpy and MuJoCo's own quaternion conversion), independently of
``at_suite.geometry``, from the bodies' poses in the simulation.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
import robosuite as suite

from at_suite.envs import BallValve, EnvConfigError, WaypointDoor, WaypointReach
from at_suite.templates import UnknownActionError, load

TOL = 1e-9

CASES = [("BallValve", "grasp_turn"), ("BallValve", "push_turn"), ("WaypointDoor", "unlock_and_open")]
CLASSES = {"BallValve": BallValve, "WaypointDoor": WaypointDoor}
TEMPLATES = {"BallValve": "ball_valve", "WaypointDoor": "door"}
# the placement-range arguments of each env: (x, y, yaw)
RANGE_ARGS = {"BallValve": ("valve_x_range", "valve_y_range", "valve_yaw_range"),
              "WaypointDoor": ("door_x_range", "door_y_range", "door_yaw_range")}
# two placements inside (or at the edge of) each env's default ranges: (x, y, yaw)
PLACEMENTS = {"BallValve": ((-0.05, -0.06, -0.3), (0.02, 0.07, 0.25)),
              "WaypointDoor": ((0.07, -0.01, -np.pi / 2 - 0.2), (0.09, 0.01, -np.pi / 2))}


# -- hand-made pose algebra ----------------------------------------------------------------------

def pose(p, R) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = np.asarray(R, dtype=float).reshape(3, 3)
    T[:3, 3] = p
    return T


def inv(T) -> np.ndarray:
    R, p = T[:3, :3], T[:3, 3]
    return pose(-R.T @ p, R.T)


def rz(yaw: float) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def quat_mat(q_wxyz) -> np.ndarray:
    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, np.asarray(q_wxyz, dtype=float))
    return R.reshape(3, 3)


def body_pose(env, name: str) -> np.ndarray:
    """World pose of a body from the simulation's forward kinematics."""
    bid = env.sim.model.body_name2id(name)
    return pose(env.sim.data.xpos[bid], env.sim.data.xmat[bid])


def base_T_world(env) -> np.ndarray:
    return inv(body_pose(env, env.robots[0].robot_model.root_body))


def target_poses(targets) -> list[np.ndarray]:
    return [pose(t.position, quat_mat(t.quat)) for t in targets]


def assert_targets_equal(actual, expected, tol=TOL) -> None:
    assert len(actual) == len(expected)
    for a, e in zip(actual, expected):
        assert a.index == e.index and a.label == e.label
        np.testing.assert_allclose(a.position, e.position, atol=tol, rtol=0, err_msg=a.label)
        np.testing.assert_allclose(quat_mat(a.quat), quat_mat(e.quat), atol=tol, rtol=0, err_msg=a.label)
        assert a.gripper == e.gripper and a.gripper_closed == e.gripper_closed
        assert a.tolerance == e.tolerance


def assert_poses_close(actual: list[np.ndarray], expected: list[np.ndarray], tol=TOL) -> None:
    assert len(actual) == len(expected)
    for a, e in zip(actual, expected):
        np.testing.assert_allclose(a, e, atol=tol, rtol=0)


def make_env(name: str, **kw):
    return CLASSES[name](robots="Panda", horizon=20, **kw)


def fixed(name: str, x: float, y: float, yaw: float) -> dict:
    ax, ay, ayaw = RANGE_ARGS[name]
    return {ax: (x, x), ay: (y, y), ayaw: (yaw, yaw)}


# -- resolution -----------------------------------------------------------------------------------

@pytest.mark.slow
@pytest.mark.parametrize("name,action", CASES)
def test_targets_are_template_waypoints_at_the_object(name, action):
    env = make_env(name, action=action)
    template = load(TEMPLATES[name])
    assert env.template.anchor == template.anchor
    for seed in (0, 1, 2):
        env.reset(seed=seed)
        world_T_anchor = body_pose(env, template.anchor)
        # the anchor's kinematic pose is the placement written into the model (a child of the world body)
        bid = env.sim.model.body_name2id(template.anchor)
        np.testing.assert_allclose(world_T_anchor, pose(env.sim.model.body_pos[bid],
                                                        quat_mat(env.sim.model.body_quat[bid])), atol=1e-12)
        expected = template.action(action).waypoints(base_T_world(env) @ world_T_anchor)
        assert_targets_equal(env.targets, expected)
        # the sequencer runs exactly these targets
        assert len(env.sequencer) == len(expected)
    env.close()


@pytest.mark.slow
@pytest.mark.parametrize("name,action", CASES)
def test_targets_follow_the_object_between_seeds(name, action):
    env = make_env(name, action=action)
    anchor = env.template.anchor
    env.reset(seed=10)
    A1, P1 = body_pose(env, anchor), target_poses(env.targets)
    env.reset(seed=11)
    A2, P2 = body_pose(env, anchor), target_poses(env.targets)
    assert not np.allclose(A1, A2)
    bTw = base_T_world(env)
    D = bTw @ A2 @ inv(A1) @ inv(bTw)  # the object's move, in the base frame
    assert_poses_close(P2, [D @ P for P in P1])
    env.close()


@pytest.mark.slow
@pytest.mark.parametrize("name,action", CASES)
def test_fixed_placement_moves_targets_by_that_transform(name, action):
    (x1, y1, yaw1), (x2, y2, yaw2) = PLACEMENTS[name]
    e1 = make_env(name, action=action, **fixed(name, x1, y1, yaw1))
    e2 = make_env(name, action=action, **fixed(name, x2, y2, yaw2))
    e1.reset(seed=0)
    e2.reset(seed=5)  # the seed no longer matters: the ranges are points
    anchor = e1.template.anchor
    A1, A2 = body_pose(e1, anchor), body_pose(e2, anchor)

    # the object is where the arguments put it: table offset + (x, y, z0), yaw about the vertical
    z0 = A1[2, 3]
    offset = np.array(type(e1).TABLE_OFFSET)
    np.testing.assert_allclose(A1, pose(offset + [x1, y1, z0 - offset[2]], rz(yaw1)), atol=1e-12)
    np.testing.assert_allclose(A2, pose(offset + [x2, y2, z0 - offset[2]], rz(yaw2)), atol=1e-12)
    if name == "BallValve":
        assert z0 == pytest.approx(offset[2])  # the valve stands on the table top

    # the targets move by exactly the object's rigid transform
    bTw = base_T_world(e1)
    np.testing.assert_allclose(bTw, base_T_world(e2), atol=1e-12)
    move = pose([x2 - x1, y2 - y1, 0.0], np.eye(3))  # by hand: the translation ...
    D_world = pose(A2[:3, 3], np.eye(3)) @ pose(np.zeros(3), rz(yaw2 - yaw1)) @ pose(-A1[:3, 3], np.eye(3))
    np.testing.assert_allclose(D_world @ A1, A2, atol=1e-12)  # ... and the yaw about the object's axis
    np.testing.assert_allclose((move @ A1)[:3, 3], A2[:3, 3], atol=1e-12)
    D = bTw @ D_world @ inv(bTw)
    assert_poses_close(target_poses(e2.targets), [D @ P for P in target_poses(e1.targets)])

    # same seed again in the fixed env: identical targets (nothing else is random in them)
    before = e2.targets
    e2.reset(seed=123)
    assert_targets_equal(e2.targets, before, tol=0)
    e1.close()
    e2.close()


@pytest.mark.slow
@pytest.mark.parametrize("name,action", [("BallValve", "grasp_turn"), ("WaypointDoor", "unlock_and_open")])
def test_placement_noise_perturbs_targets_not_object(name, action):
    clean = make_env(name, action=action)
    noisy = make_env(name, action=action, placement_noise=(0.02, 0.1))
    anchor = clean.template.anchor
    bid = clean.sim.model.body_name2id(anchor)
    errors = []
    for seed in (0, 1):
        clean.reset(seed=seed)
        noisy.reset(seed=seed)
        # the object is not moved by the noise ...
        np.testing.assert_array_equal(noisy.sim.model.body_pos[bid], clean.sim.model.body_pos[bid])
        np.testing.assert_array_equal(noisy.sim.model.body_quat[bid], clean.sim.model.body_quat[bid])
        np.testing.assert_array_equal(body_pose(noisy, anchor), body_pose(clean, anchor))
        # ... the targets are: one planar rigid error E of the template root, in the object's frame
        bTa = base_T_world(clean) @ body_pose(clean, anchor)
        Pc = [inv(bTa) @ P for P in target_poses(clean.targets)]
        Pn = [inv(bTa) @ P for P in target_poses(noisy.targets)]
        E = Pn[0] @ inv(Pc[0])
        assert_poses_close(Pn, [E @ P for P in Pc], tol=1e-8)
        assert not np.allclose(E, np.eye(4), atol=1e-6)
        assert abs(E[2, 3]) < 1e-9  # no vertical offset
        np.testing.assert_allclose(E[:3, :3] @ [0, 0, 1], [0, 0, 1], atol=1e-9)  # rotation about the vertical
        assert np.linalg.norm(E[:2, 3]) < 0.02 * 6  # within 6 sigma (sigma 2 cm, two components)
        assert abs(np.arctan2(E[1, 0], E[0, 0])) < 0.1 * 6
        errors.append(E)
    assert not np.allclose(errors[0], errors[1])  # drawn anew at every reset
    clean.close()
    noisy.close()


def test_robot_base_frame_is_used():
    """Targets are in the robot base frame, not the world frame (the base is not at the world origin)."""
    env = make_env("BallValve")
    env.reset(seed=0)
    world_T_base = inv(base_T_world(env))
    assert np.linalg.norm(world_T_base[:3, 3]) > 0.1
    template = load("ball_valve")
    in_world = template.action(env.action_name).waypoints(body_pose(env, template.anchor))
    assert not np.allclose(env.targets[0].position, in_world[0].position)
    np.testing.assert_allclose(world_T_base[:3, :3] @ env.targets[0].position + world_T_base[:3, 3],
                               in_world[0].position, atol=TOL)
    env.close()


# -- argument validation -------------------------------------------------------------------------

BAD_ARGS = [
    (BallValve, {"valve_x_range": (1, 0)}, "valve_x_range"),
    (BallValve, {"valve_y_range": (0.1, -0.1)}, "valve_y_range"),
    (BallValve, {"valve_yaw_range": (0.5, 0.4)}, "valve_yaw_range"),
    (BallValve, {"valve_x_range": (0.0,)}, "valve_x_range"),
    (BallValve, {"success_angle": 0.0}, "success_angle"),
    (BallValve, {"success_angle": 2.0}, "success_angle"),
    (BallValve, {"orientation_repr": "euler"}, "orientation_repr"),
    (BallValve, {"template": "door"}, "template"),
    (BallValve, {"placement_noise": (-0.01, 0.0)}, "placement_noise"),
    (BallValve, {"placement_noise": (0.01,)}, "placement_noise"),
    (BallValve, {"use_camera_obs": True}, "use_camera_obs"),
    (BallValve, {"reward_config": {"bogus": 1.0}}, "reward_config"),
    (BallValve, {"robots": ["Panda", "Panda"]}, "robots"),
    (WaypointDoor, {"door_x_range": (1, 0)}, "door_x_range"),
    (WaypointDoor, {"door_y_range": (0.1, -0.1)}, "door_y_range"),
    (WaypointDoor, {"door_yaw_range": (0.0, -1.0)}, "door_yaw_range"),
    (WaypointDoor, {"success_angle": 1.0}, "success_angle"),
    (WaypointDoor, {"orientation_repr": "euler"}, "orientation_repr"),
    (WaypointDoor, {"template": "ball_valve"}, "template"),
    (WaypointReach, {"n_waypoints": 0}, "n_waypoints"),
    (WaypointReach, {"n_waypoints": 1.5}, "n_waypoints"),
    (WaypointReach, {"workspace": ((0, 1), (0, 1))}, "workspace"),
    (WaypointReach, {"workspace": ((1, 0), (0, 1), (0, 1))}, "workspace"),
    (WaypointReach, {"orientation_cone": 4.0}, "orientation_cone"),
    (WaypointReach, {"template": "ball_valve"}, "template"),
    (WaypointReach, {"orientation_repr": "euler"}, "orientation_repr"),
    (WaypointReach, {"observation": "pixels"}, "observation"),
]


@pytest.mark.parametrize("cls,kwargs,arg", BAD_ARGS,
                         ids=[f"{c.__name__}-{a}-{i}" for i, (c, _, a) in enumerate(BAD_ARGS)])
def test_bad_argument_raises_env_config_error(cls, kwargs, arg):
    with pytest.raises(EnvConfigError, match=rf"^{arg}\b"):
        cls(**kwargs)


def test_bad_argument_through_robosuite_and_gymnasium():
    import gymnasium

    from at_suite.envs import gym_id

    with pytest.raises(EnvConfigError, match=r"^valve_x_range\b"):
        suite.make("BallValve", robots="Panda", valve_x_range=(1, 0))
    with pytest.raises(EnvConfigError, match=r"^orientation_repr\b"):
        gymnasium.make(gym_id("WaypointDoor"), orientation_repr="euler")
    assert issubclass(EnvConfigError, ValueError)


@pytest.mark.parametrize("cls,action", [(BallValve, "nope"), (WaypointDoor, "grasp_turn")])
def test_unknown_action(cls, action):
    with pytest.raises(UnknownActionError) as info:
        cls(action=action)
    assert repr(action) in str(info.value)
    known = load(cls.DEFAULT_TEMPLATE).action_names
    assert all(a in str(info.value) for a in known)


NON_FINITE_ARGS = [
    (BallValve, {"valve_x_range": (0.0, float("nan"))}, "valve_x_range"),
    (WaypointDoor, {"door_yaw_range": (float("nan"), float("nan"))}, "door_yaw_range"),
    (BallValve, {"placement_noise": (float("nan"), 0.0)}, "placement_noise"),
    (BallValve, {"placement_noise": (0.0, float("inf"))}, "placement_noise"),
]


@pytest.mark.parametrize("cls,kwargs,arg", NON_FINITE_ARGS,
                         ids=[f"{c.__name__}-{a}-{i}" for i, (c, _, a) in enumerate(NON_FINITE_ARGS)])
def test_non_finite_argument_raises_env_config_error(cls, kwargs, arg):
    try:
        cls(**kwargs)
    except EnvConfigError as e:
        assert str(e).startswith(arg), str(e)
        return
    raise AssertionError(f"{cls.__name__}({kwargs}) raised no EnvConfigError")


@pytest.mark.parametrize("cls,kwargs,arg", BAD_ARGS + NON_FINITE_ARGS,
                         ids=[f"{c.__name__}-{a}-{i}" for i, (c, _, a) in enumerate(BAD_ARGS + NON_FINITE_ARGS)])
def test_check_env_kwargs_rejects_the_same_arguments_without_a_simulation(monkeypatch, cls, kwargs, arg):
    from robosuite.environments.base import MujocoEnv

    from at_suite.envs import check_env_kwargs

    def no_simulation(self, *args, **kw):
        raise AssertionError("a simulation was built")

    monkeypatch.setattr(MujocoEnv, "__init__", no_simulation)
    with pytest.raises(EnvConfigError, match=rf"^{arg}\b"):
        check_env_kwargs(cls.__name__, kwargs)
