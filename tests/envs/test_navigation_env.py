"""The Navigation env in simulation: lidar readings against the walls, collisions with a placed obstacle,
reset layouts, physical motion for a constant command, info keys, success, truncation and determinism."""

from __future__ import annotations

import math

import gymnasium
import mujoco
import numpy as np
import pytest

from at_suite.envs import OBS_KEY, EnvConfigError, Navigation, gym_id
from at_suite.envs.navigation import SENSED_GROUP
from at_suite.envs.navigation.arena import WALL_NAMES, obstacle_body
from at_suite.tasks import navigation as task
from at_suite.tasks.navigation import (NavigationConfig, NavigationSamplingError, goal_polar, navigation_reward,
                                       ray_angles)

STEP_INFO_KEYS = {"is_success", "collision", "min_range", "distance", "path_length", "start_distance",
                  "terminated", "truncated"}
FORWARD, TURN_LEFT, STOP = np.array([1.0, 0.0]), np.array([-1.0, 1.0]), np.array([-1.0, 0.0])


@pytest.fixture(scope="module")
def empty():
    """A 10 m x 10 m arena without obstacles."""
    env = Navigation(n_obstacles=0)
    yield env
    env.close()


def wall_ranges(x: float, y: float, yaw: float, half: float = 5.0, max_range: float = 10.0,
                fov: float = math.pi) -> np.ndarray:
    """Expected readings from (x, y) heading yaw inside an empty square room with walls at +-half."""
    out = []
    for a in ray_angles(20, fov) + yaw:
        c, s = math.cos(a), math.sin(a)
        hits = [t for t in ((half - x) / c if c > 1e-12 else math.inf, (-half - x) / c if c < -1e-12 else math.inf,
                            (half - y) / s if s > 1e-12 else math.inf, (-half - y) / s if s < -1e-12 else math.inf)]
        out.append(min(min(hits), max_range))
    return np.array(out)


# -- lidar -------------------------------------------------------------------------------------------

@pytest.mark.parametrize("pose", [(3.0, 0.0, 0.0), (0.0, 0.0, 0.0), (-2.0, 1.5, 2.0), (4.0, -4.0, -0.7)])
def test_ray_readings_against_the_walls(empty, pose):
    empty.reset(seed=0)
    obs = empty.set_robot_pose(*pose)
    np.testing.assert_allclose(obs["ranges"], wall_ranges(*pose), atol=1e-6)
    np.testing.assert_array_equal(obs[OBS_KEY][:20], obs["ranges"])


def test_ray_to_a_wall_at_a_known_distance(empty):
    """Facing the east wall (inner face at x = 5 m) from x = 3.5 m: the two middle rays read 1.5 m / cos(4.5°)."""
    empty.reset(seed=0)
    ranges = empty.set_robot_pose(3.5, 0.0, 0.0)["ranges"]
    assert ranges[9] == pytest.approx(1.5 / math.cos(math.pi / 40), abs=1e-6) == ranges[10]
    assert ranges.min() == pytest.approx(ranges[9])
    # index 0 is the rightmost ray: turned 90° left, the east wall is on the right
    ranges = empty.set_robot_pose(3.5, 0.0, math.pi / 2)["ranges"]
    assert ranges[0] == pytest.approx(1.5 / math.cos(math.pi / 40), abs=1e-6)
    assert ranges[0] < ranges[-1]


def test_rays_see_walls_and_obstacles_but_not_the_robot(empty):
    m = empty.mj_model
    robot = m.body_rootid[m.geom_bodyid] == empty.sim.model.body_name2id(empty.robot.base_body)
    assert robot.sum() >= 5 and not np.any(m.geom_group[robot] == SENSED_GROUP)
    for name in WALL_NAMES:
        assert m.geom_group[m.geom(name).id] == SENSED_GROUP
    # nowhere near a wall, every ray reads beyond the robot's own body
    empty.reset(seed=0)
    assert empty.set_robot_pose(0.0, 0.0, 0.3)["ranges"].min() > 4.9


def test_rays_clip_at_max_range():
    env = Navigation(n_obstacles=0, arena_size=(20.0, 20.0), max_range=3.0)
    env.reset(seed=0)
    obs = env.set_robot_pose(0.0, 0.0, 0.0)
    np.testing.assert_array_equal(obs["ranges"], 3.0)
    assert env.observation_spec_flat.component_bounds("ranges") == (0.0, 3.0)
    env.close()


def test_ray_segments_end_at_the_readings(empty):
    empty.reset(seed=0)
    ranges = empty.set_robot_pose(1.0, 2.0, 0.4)["ranges"]
    origin, ends = empty.ray_segments()
    assert origin[:2] == pytest.approx([1.0, 2.0]) and origin[2] == pytest.approx(empty.robot.lidar_height)
    np.testing.assert_allclose(np.linalg.norm(ends - origin, axis=1), ranges)


# -- collisions ----------------------------------------------------------------------------------------

def place_obstacle(env: Navigation, i: int, x: float, y: float, yaw: float = 0.0) -> None:
    m = env.mj_model
    bid = env.sim.model.body_name2id(obstacle_body(i))
    m.body_pos[bid, :2] = (x, y)
    m.body_quat[bid] = (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))
    mujoco.mj_forward(m, env.mj_data)


def drive_until_done(env: Navigation, action: np.ndarray, limit: int = 60) -> list[tuple[float, dict]]:
    out = []
    for _ in range(limit):
        _, reward, done, info = env.step(action)
        out.append((reward, info))
        if done:
            break
    return out


@pytest.mark.parametrize("collision_distance", [0.5, 0.0])
def test_collision_with_a_placed_obstacle(collision_distance):
    """Driving at an obstacle: collision by range at ``collision_distance``, or (0: range check off) by
    the contact of the robot's body with the box."""
    env = Navigation(n_obstacles=1, obstacle_sizes=((0.6, 0.6),), collision_distance=collision_distance,
                     start_clearance=0.6)
    env.reset(seed=0)
    env.set_goal(-4.0, -4.0)
    place_obstacle(env, 0, 2.0, 0.0)  # its face towards the robot at x = 1.7 m
    obs = env.set_robot_pose(0.0, 0.0, 0.0)
    assert obs["ranges"][9] == pytest.approx(1.7 / math.cos(math.pi / 40), abs=1e-6)
    steps = drive_until_done(env, FORWARD)
    reward, info = steps[-1]
    assert info["collision"] and info["terminated"] and not info["truncated"] and not info["is_success"]
    assert reward == -100.0
    assert not any(i["collision"] for _, i in steps[:-1])
    x = env.robot_pose()[0]
    if collision_distance:  # the range check fires before the body touches (within one step at 1 m/s)
        assert info["min_range"] < 0.5
        assert 1.7 - 0.5 <= x <= 1.7 - 0.5 + 0.11
    else:  # the chassis (radius 0.18 m) touches the box face at x = 1.7 m
        assert x == pytest.approx(1.7 - env.robot.radius, abs=0.03)
        assert info["min_range"] < 0.2
    with pytest.raises(ValueError, match="terminated episode"):
        env.step(FORWARD)
    env.close()


def test_contact_with_the_back_of_the_robot_is_a_collision():
    """A wall touched by the back of the robot, which the front rays cannot see: a contact collision."""
    env = Navigation(n_obstacles=0, collision_distance=0.0)
    env.reset(seed=0)
    env.set_robot_pose(-5.0 + env.robot.radius + 0.01, 0.0, 0.0)  # back 1 cm from the west wall
    assert not env.task_state()["collision"]
    env.set_robot_pose(-5.0 + env.robot.radius - 0.01, 0.0, 0.0)  # 1 cm into it
    assert env.task_state()["collision"] and env.task_state()["min_range"] > 4.9
    env.close()


def test_without_collision_termination_the_episode_goes_on():
    env = Navigation(n_obstacles=0, terminate_on_collision=False)
    env.reset(seed=0)
    env.set_goal(-4.0, -4.0)
    env.set_robot_pose(5.0 - 0.28, 0.0, 0.0)  # 0.28 m from the east wall, facing it: below collision_distance
    for _ in range(3):
        _, reward, done, info = env.step(STOP)
        assert info["collision"] and reward == -100.0 and not done and not info["terminated"]
    env.close()


# -- reset -----------------------------------------------------------------------------------------------

def test_reset_never_inside_or_near_an_obstacle():
    env = Navigation()
    m, c = env.mj_model, env.config
    ids = [env.sim.model.body_name2id(obstacle_body(i)) for i in range(c.n_obstacles)]
    for seed in range(60):
        obs = env.reset(seed=seed)
        layout = env.layout
        x, y, yaw = env.robot_pose()
        np.testing.assert_allclose([x, y, yaw], [*layout.start, layout.start_yaw], atol=1e-9)
        np.testing.assert_allclose(m.body_pos[ids, :2], layout.obstacle_centres)
        np.testing.assert_allclose(m.body_pos[env.sim.model.body_name2id("goal"), :2], layout.goal)
        assert layout.clearance(layout.start) >= c.start_clearance
        assert layout.clearance(layout.goal) >= c.goal_clearance
        info = env.reset_info()
        assert not info["collision"] and not info["is_success"]
        assert info["min_range"] == obs["ranges"].min() >= c.start_clearance - 1e-9
        assert info["distance"] == pytest.approx(info["start_distance"])
        assert info["start_distance"] >= c.min_goal_distance
        assert info["path_length"] == 0.0
        np.testing.assert_array_equal(obs["last_action"], 0.0)
    env.close()


def test_reset_moves_the_obstacles_where_the_rays_and_contacts_see_them():
    env = Navigation(n_obstacles=3)
    for seed in (1, 2):
        env.reset(seed=seed)
        for i, (xy, yaw) in enumerate(zip(env.layout.obstacle_centres, env.layout.obstacle_yaws)):
            gid = env.mj_model.geom(f"{obstacle_body(i)}_geom").id
            np.testing.assert_allclose(env.mj_data.geom_xpos[gid][:2], xy, atol=1e-12)
            # a ray from 1 m away, pointing at the obstacle's centre, hits it (the nearest face within 1 m)
            direction = np.array([math.cos(yaw), math.sin(yaw), 0.0])
            origin = np.array([*xy, 0.2]) - direction * 1.0
            geomid = np.zeros(1, dtype=np.int32)
            group = np.zeros(6, dtype=np.uint8)
            group[SENSED_GROUP] = 1
            dist = mujoco.mj_ray(env.mj_model, env.mj_data, origin, direction, group, 1, -1, geomid)
            assert geomid[0] == gid and 0.0 < dist < 1.0
    env.close()


def test_a_crowded_arena_raises_at_reset():
    with pytest.raises(NavigationSamplingError, match="too crowded"):
        Navigation(arena_size=(4.0, 4.0), n_obstacles=20, max_tries=100)


# -- motion ----------------------------------------------------------------------------------------------

def test_the_robot_drives_forward_on_its_wheels(empty):
    empty.reset(seed=0)
    empty.set_goal(-4.0, 4.0)
    empty.set_robot_pose(-2.0, 0.0, 0.0)
    wheel = empty.mj_model.joint(empty.robot.left_joint).qposadr[0]
    angle0 = float(empty.mj_data.qpos[wheel])
    for _ in range(20):  # 2 s at v = 1 m/s
        _, _, done, info = empty.step(FORWARD)
        assert not done
    x, y, yaw = empty.robot_pose()
    assert 1.8 < x + 2.0 < 2.0 and abs(y) < 0.01 and abs(yaw) < 0.01  # minus the start-up
    # rolled, not slid: the wheel turned by the distance over its radius
    turned = (empty.mj_data.qpos[wheel] - angle0) * empty.robot.wheel_radius
    assert turned == pytest.approx(x + 2.0, rel=0.05)
    assert info["path_length"] == pytest.approx(x + 2.0, rel=1e-3)
    # at full speed after the start-up: 1 m/s
    x0 = empty.robot_pose()[0]
    empty.step(FORWARD)
    assert empty.robot_pose()[0] - x0 == pytest.approx(0.1, abs=0.005)


def test_the_robot_turns_in_place(empty):
    empty.reset(seed=0)
    empty.set_goal(-4.0, 4.0)
    empty.set_robot_pose(0.0, 0.0, 0.0)
    for _ in range(10):  # 1 s at w = 1 rad/s, v = 0
        empty.step(TURN_LEFT)
    x, y, yaw = empty.robot_pose()
    assert 0.8 < yaw < 1.0 and math.hypot(x, y) < 0.02
    empty.step(np.array([-1.0, -0.5]))  # to the right, slower
    empty.step(np.array([-1.0, -0.5]))
    yaw1 = empty.robot_pose()[2]
    empty.step(np.array([-1.0, -0.5]))
    assert empty.robot_pose()[2] - yaw1 == pytest.approx(-0.05, abs=0.01)


def test_an_arc_turns_left_for_a_positive_w(empty):
    empty.reset(seed=0)
    empty.set_goal(-4.0, -4.0)
    empty.set_robot_pose(0.0, 0.0, 0.0)
    for _ in range(10):
        empty.step(np.array([0.0, 0.5]))  # v = 0.5 m/s, w = 0.5 rad/s: radius 1 m
    x, y, yaw = empty.robot_pose()
    assert y > 0.05 and 0.3 < yaw < 0.55 and 0.3 < x < 0.55


# -- observation, info, success, truncation ------------------------------------------------------------

def test_observation_layout_and_content(empty):
    spec = empty.observation_spec_flat
    assert spec.components == (("ranges", 20), ("goal_polar", 2), ("last_action", 2)) and spec.size == 24
    obs = empty.reset(seed=3)
    obs, *_ = empty.step(np.array([0.2, -0.4]))
    x, y, yaw = empty.robot_pose()
    d, h = goal_polar((x, y), yaw, empty.layout.goal)
    np.testing.assert_allclose(obs["goal_polar"], [d, h], atol=1e-12)
    np.testing.assert_allclose(obs["last_action"], [0.6, -0.4])
    np.testing.assert_allclose(obs[OBS_KEY], np.concatenate([obs["ranges"], obs["goal_polar"], obs["last_action"]]))
    low, high = spec.bounds()
    assert np.all(obs[OBS_KEY] >= low) and np.all(obs[OBS_KEY] <= high)


def test_info_keys(empty):
    empty.reset(seed=0)
    assert set(empty.reset_info()) == STEP_INFO_KEYS - {"terminated", "truncated"}
    _, _, _, info = empty.step(FORWARD)
    assert set(info) == STEP_INFO_KEYS
    assert isinstance(info["collision"], bool) and isinstance(info["is_success"], bool)
    assert all(isinstance(info[k], float) for k in ("min_range", "distance", "path_length", "start_distance"))


def test_reaching_the_goal_succeeds_and_terminates(empty):
    empty.reset(seed=1)
    empty.set_goal(1.0, 2.0)
    empty.set_robot_pose(0.55, 2.0, 0.0)  # 0.45 m short of the goal, facing it
    steps = drive_until_done(empty, np.array([-0.4, 0.0]), limit=20)  # 0.3 m/s
    reward, info = steps[-1]
    assert info["is_success"] and info["terminated"] and reward == 100.0 and info["distance"] < 0.3
    assert all(r < 100.0 for r, _ in steps[:-1])


def test_truncates_at_max_episode_steps():
    env = Navigation(n_obstacles=0, max_episode_steps=5)
    assert env.horizon == 5 and Navigation.DEFAULT_HORIZON == 500
    env.reset(seed=0)
    env.set_goal(-4.0, -4.0)
    env.set_robot_pose(0.0, 0.0, 0.0)
    infos = [env.step(TURN_LEFT)[3] for _ in range(5)]
    assert [i["truncated"] for i in infos] == [False] * 4 + [True]
    assert not any(i["terminated"] for i in infos)
    env.close()


def test_step_reward_is_the_task_reward(empty):
    empty.reset(seed=2)
    empty.set_goal(-4.0, -4.0)
    empty.set_robot_pose(4.2, 0.0, 0.0)  # 0.8 m from the east wall, facing it
    _, reward, _, info = empty.step(np.array([-1.0, 0.5]))  # v = 0, w = 0.5 rad/s
    assert not info["collision"]
    assert reward == pytest.approx(0.0 - 0.25 - (1.0 - info["min_range"]) / 2 if info["min_range"] < 1 else -0.25)


def test_the_reward_weights_are_arguments():
    weights = {"speed_weight": 1.0, "turn_weight": 0.2, "proximity_weight": 2.0, "proximity_range": 1.5}
    env = Navigation(n_obstacles=0, **weights)
    env.reset(seed=2)
    env.set_goal(-4.0, -4.0)
    env.set_robot_pose(3.8, 0.0, 0.0)  # 1.2 m from the east wall, facing it: inside proximity_range
    _, reward, _, info = env.step(np.array([0.0, 0.5]))  # v = 0.5 m/s, w = 0.5 rad/s
    assert not info["collision"] and info["min_range"] < 1.5
    assert reward == pytest.approx(navigation_reward(0.5, 0.5, info["min_range"], **weights))
    assert reward == pytest.approx(0.5 - 0.1 - 2.0 * (1.5 - info["min_range"]))
    env.close()


def test_the_field_of_view_is_an_argument():
    env = Navigation(n_obstacles=0, fov=math.pi / 2)
    env.reset(seed=0)
    assert env.config.fov == math.pi / 2
    obs = env.set_robot_pose(-2.0, 1.5, 2.0)
    np.testing.assert_allclose(obs["ranges"], wall_ranges(-2.0, 1.5, 2.0, fov=math.pi / 2), atol=1e-6)
    assert env.observation_spec_flat.size == 24  # the same layout: 20 rays
    env.close()


# -- determinism and arguments --------------------------------------------------------------------------

def test_same_seed_same_episode():
    a, b = Navigation(), Navigation()
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, (40, 2))
    runs = []
    for env in (a, b, a):
        obs = [np.append(env.reset(seed=21)[OBS_KEY], 0.0)]
        for act in actions:
            o, r, done, _ = env.step(act)
            obs.append(np.append(o[OBS_KEY], r))
            if done:
                break
        runs.append(np.array(obs))
    np.testing.assert_array_equal(runs[0], runs[1])
    np.testing.assert_array_equal(runs[0], runs[2])
    a.reset(seed=22)
    b.reset(seed=21)
    assert not np.allclose(a.layout.start, b.layout.start)
    a.close()
    b.close()


@pytest.mark.parametrize("kwargs,name", [
    ({"physics_timestep": 0.03}, "physics_timestep"),
    ({"physics_timestep": -1.0}, "physics_timestep"),
    ({"n_obstacles": -2}, "n_obstacles"),
    ({"arena_size": (1.0, 1.0)}, "obstacle_sizes"),
    ({"obstacle_height": 0.1}, "obstacle_height"),
    ({"wall_height": 0.2}, "wall_height"),
    ({"terminate_on_collision": "no"}, "terminate_on_collision"),
    ({"max_episode_steps": 0}, "max_episode_steps"),
    ({"max_episode_steps": 5, "horizon": 5}, "max_episode_steps"),
    ({"robot": "round"}, "robot"),
    ({"robots": "Panda"}, "robots"),
    ({"fov": 0.0}, "fov"),
    ({"fov": 7.0}, "fov"),
    ({"goal_reward": -1.0}, "goal_reward"),
    ({"speed_weight": -0.5}, "speed_weight"),
    ({"turn_weight": "half"}, "turn_weight"),
    ({"proximity_weight": math.nan}, "proximity_weight"),
    ({"proximity_range": 0.0}, "proximity_range"),
])
def test_arguments_are_checked_by_name(kwargs, name):
    with pytest.raises(EnvConfigError, match=rf"^{name}(?!\w)"):
        Navigation.check_arguments(kwargs)


# -- rendering --------------------------------------------------------------------------------------------

@pytest.mark.slow
def test_top_view_frames_draw_the_rays_and_the_path():
    env = gymnasium.make(gym_id("Navigation"), render_mode="rgb_array", width=120, height=120, camera="topview",
                         terminate_on_collision=False, terminate_on_success=False)
    inner = env.unwrapped.robosuite_env
    env.reset(seed=0)
    for _ in range(8):
        env.step(np.array([0.0, 0.3], dtype=np.float32))
    drawn = env.render()
    plain = inner.render_frame(120, 120, "topview", rays=False, path=False)
    assert drawn.shape == plain.shape == (120, 120, 3) and drawn.dtype == np.uint8
    assert plain.std() > 10  # not a blank frame
    changed = np.abs(drawn.astype(int) - plain.astype(int)).sum(axis=-1) > 60
    assert changed.mean() > 0.005  # the rays and the path
    red = (drawn[..., 0].astype(int) - drawn[..., 2]) > 60
    assert (red & changed).sum() > 20
    assert inner.render_frame(64, 48, "frontview").shape == (48, 64, 3)
    env.close()


def test_the_robot_is_configurable_and_checked():
    from at_suite.envs.navigation import DiffDriveBase
    from at_suite.tasks.navigation import NavigationConfigError

    with pytest.raises(NavigationConfigError, match=r"^track\b"):
        DiffDriveBase(track=0.5)
    with pytest.raises(NavigationConfigError, match=r"^lidar_height\b"):
        DiffDriveBase(lidar_height=0.1)
    with pytest.raises(NavigationConfigError, match=r"^motor_torque\b"):
        DiffDriveBase(motor_torque=0.0)
    with pytest.raises(NavigationConfigError, match=r"^caster_radius\b"):
        DiffDriveBase(caster_radius=0.06, caster_inset=0.07)
    assert DiffDriveBase().radius == NavigationConfig().robot_radius == 0.18  # one default, the task's
    big = DiffDriveBase(radius=0.25, track=0.36, caster_inset=0.05)
    env = Navigation(n_obstacles=0, robot=big, start_clearance=0.7)
    assert env.config.robot_radius == 0.25
    assert env.mj_model.geom("robot_chassis").size[0] == pytest.approx(0.25)
    assert env.mj_model.geom("robot_caster_front").pos[0] == pytest.approx(0.25 - 0.02 - 0.05)
    assert env.mj_model.geom("robot_caster_back").pos[0] == pytest.approx(-(0.25 - 0.02 - 0.05))
    env.reset(seed=0)
    env.set_goal(-4.0, -4.0)
    env.set_robot_pose(0.0, 0.0, 0.0)
    for _ in range(10):
        env.step(TURN_LEFT)
    assert 0.8 < env.robot_pose()[2] < 1.0  # the kinematics use its track and wheel radius
    env.close()


def box_ray_ranges(origin: np.ndarray, angles: np.ndarray, centres, yaws, half_sizes, half_arena,
                   max_range: float) -> np.ndarray:
    """Independent 2-D ranges: each ray (world angle) against every oriented box (slab method in the box's
    frame) and the walls' inner faces, clipped at ``max_range``."""
    out = np.full(len(angles), max_range)
    for k, a in enumerate(angles):
        d = np.array([math.cos(a), math.sin(a)])
        for c, yaw, h in zip(centres, yaws, half_sizes):
            rot = np.array([[math.cos(yaw), math.sin(yaw)], [-math.sin(yaw), math.cos(yaw)]])  # world -> box
            o, v = rot @ (origin - c), rot @ d
            with np.errstate(divide="ignore", invalid="ignore"):
                t1, t2 = (-h - o) / v, (h - o) / v
            near = np.nanmax(np.minimum(t1, t2))
            far = np.nanmin(np.maximum(t1, t2))
            if near <= far and near > 0:
                out[k] = min(out[k], near)
        for axis in (0, 1):  # the walls' inner faces
            if abs(d[axis]) > 1e-12:
                t = (math.copysign(half_arena[axis], d[axis]) - origin[axis]) / d[axis]
                out[k] = min(out[k], t)
    return out


def test_the_scan_sees_every_obstacle_a_ray_crosses():
    env = Navigation()
    try:
        rng = np.random.default_rng(0)
        angles = ray_angles(env.config.n_rays, env.config.fov)
        scans = 0
        for seed in range(6):
            env.reset(seed=seed)
            lay = env.layout
            for _ in range(5):
                while True:
                    xy = rng.uniform(-4.0, 4.0, 2)
                    if lay.clearance(xy) > 0.5:
                        break
                yaw = float(rng.uniform(-math.pi, math.pi))
                ranges = env.set_robot_pose(xy[0], xy[1], yaw)[OBS_KEY][:env.config.n_rays]
                origin = env.ray_segments()[0][:2]
                expected = box_ray_ranges(origin, yaw + angles, lay.obstacle_centres, lay.obstacle_yaws,
                                          lay.obstacle_half_sizes, env.config.half_extents, env.config.max_range)
                np.testing.assert_allclose(ranges, expected, atol=2e-3, err_msg=f"seed {seed}, pose {xy}, {yaw}")
                scans += int(np.any(expected < env.config.max_range - 1e-6))
        assert scans == 30
    finally:
        env.close()


# -- evaluation ------------------------------------------------------------------------------------------

def test_the_evaluation_hooks_are_the_task_modules():
    assert Navigation.episode_metrics is task.episode_metrics
    assert Navigation.summarise_metrics is task.summarise_metrics
    assert Navigation.metric_formats is task.NAVIGATION_METRIC_FORMATS


def test_an_evaluation_of_the_random_policy_reports_collision_and_timeout_rates():
    from at_suite.agents.evaluation import evaluate
    from at_suite.agents.policies import load_policy
    from at_suite.envs.gymnasium_env import make_gymnasium_env

    env = make_gymnasium_env("Navigation")
    policy, name = load_policy("random", env.observation_spec, env=env, seed=0)
    result = evaluate(env, policy, episodes=1, seed=0, policy_name=name, progress=False)
    env.close()
    d = result.to_dict()
    assert d["episodes"] == 1
    assert {"collision_rate", "timeout_rate", "mean_steps_to_goal", "mean_path_ratio"} <= set(d)
    assert d["collision_rate"] + d["timeout_rate"] + d["success_rate"] == 1.0
    (episode,) = result.episodes
    assert set(episode.task_metrics) == {"success", "collision", "timeout", "steps", "path_length",
                                         "start_distance", "path_ratio"}
    assert episode.task_metrics["steps"] == episode.steps
