"""env_class / check_env_kwargs: the env's own argument checks, run without building a simulation
(every bad argument of the constructor tests: tests/envs/test_waypoint_resolution.py)."""

from __future__ import annotations

import numpy as np
import pytest
from robosuite.environments.base import MujocoEnv

from at_suite.envs import ENVS, EnvConfigError, check_env_kwargs, env_class
from at_suite.templates import UnknownActionError


@pytest.fixture
def no_simulation(monkeypatch):
    """Fail the test if robosuite's constructor (which builds the simulation) runs."""

    def fail(self, *args, **kwargs):
        raise AssertionError("a simulation was built")

    monkeypatch.setattr(MujocoEnv, "__init__", fail)


def test_env_class_returns_the_registered_class():
    for name, cls in ENVS.items():
        assert env_class(name) is cls


def test_env_class_names_the_registered_envs_for_an_unknown_one():
    with pytest.raises(EnvConfigError, match=r"^env: unknown environment 'Lift'; registered: ") as info:
        env_class("Lift")
    assert all(name in str(info.value) for name in ENVS)


@pytest.mark.parametrize("name,kwargs", [
    ("WaypointReach", {"nullspace_posture": "ik"}),
    ("WaypointReach", {"bogus": 1}),
    ("BallValve", {"fast_contrl": False}),
])
def test_config_mistakes_are_rejected_by_name(no_simulation, name, kwargs):
    with pytest.raises(EnvConfigError, match=rf"^{next(iter(kwargs))}\b"):
        check_env_kwargs(name, kwargs)


def test_unknown_action_is_rejected_without_a_simulation(no_simulation):
    with pytest.raises(UnknownActionError, match="nope"):
        check_env_kwargs("BallValve", {"action": "nope"})


@pytest.mark.parametrize("name,kwargs", [
    ("BallValve", {}),
    ("BallValve", {"action": "push_turn", "valve_x_range": (-0.05, 0.0), "horizon": 50, "terminate_on_success": True}),
    ("WaypointDoor", {"robots": "Panda", "orientation_repr": "quat", "fast_control": False}),
    ("WaypointReach", {"n_waypoints": 2, "nullspace_posture": "start", "observation": "relative",
                       "reward_config": {"reached_credit": 0.0}, "control_freq": 20}),
])
def test_valid_arguments_pass_without_a_simulation(no_simulation, name, kwargs):
    check_env_kwargs(name, kwargs)


# -- every kind of argument, its message (issue 13: checked before any simulation is built) ----------
ROBOTS = r"single-arm robots: .*\bPanda\b.*"
CONTROLLERS = (r"composite controllers: BASIC, .*; arm controllers: .*\bOSC_POSE\b.*")

BAD_ARGUMENT_MESSAGES = [
    ("WaypointReach", {"horizon": 0}, r"horizon: expected a positive integer \(control steps\), got 0"),
    ("BallValve", {"horizon": -5}, r"horizon: expected a positive integer \(control steps\), got -5"),
    ("BallValve", {"horizon": 2.5}, r"horizon: expected a positive integer \(control steps\), got 2.5"),
    ("BallValve", {"horizon": True}, r"horizon: expected a positive integer \(control steps\), got True"),
    ("BallValve", {"position_tolerance": float("nan")},
     r"position_tolerance: expected a finite number > 0 \(m\) or None \(the template's\), got nan"),
    ("BallValve", {"position_tolerance": -1},
     r"position_tolerance: expected a finite number > 0 \(m\) or None \(the template's\), got -1"),
    ("WaypointDoor", {"position_tolerance": "2 cm"},
     r"position_tolerance: expected a finite number > 0 \(m\) or None \(the template's\), got '2 cm'"),
    ("WaypointReach", {"position_tolerance": float("nan")},
     r"position_tolerance: expected a finite number > 0 \(m\), got nan"),
    ("WaypointReach", {"position_tolerance": None},
     r"position_tolerance: expected a finite number > 0 \(m\), got None"),
    ("WaypointReach", {"orientation_tolerance": float("inf")},
     r"orientation_tolerance: expected a finite number > 0 \(rad\) or None \(not checked\), got inf"),
    ("WaypointReach", {"gripper_tolerance": 0},
     r"gripper_tolerance: expected a finite number > 0 \(m\) or None \(not checked\), got 0"),
    ("BallValve", {"settle_tolerance": 0},
     r"settle_tolerance: expected a finite number > 0 \(joint motion per step\), got 0"),
    ("WaypointReach", {"settle_tolerance": float("nan")},
     r"settle_tolerance: expected a finite number > 0 \(joint motion per step\), got nan"),
    ("BallValve", {"placement_noise": 0.01},
     r"placement_noise: expected finite \(position m >= 0, yaw rad >= 0\), got 0.01"),
    ("BallValve", {"placement_noise": ("a", 0.0)},
     r"placement_noise: expected finite \(position m >= 0, yaw rad >= 0\), got \('a', 0.0\)"),
    ("WaypointReach", {"orientation_cone": float("nan")},
     r"orientation_cone: expected a number in \[0, pi\] \(rad\), got nan"),
    ("WaypointReach", {"orientation_cone": "45"},
     r"orientation_cone: expected a number in \[0, pi\] \(rad\), got '45'"),
    ("WaypointReach", {"workspace": ((0, 1), (0, float("nan")), (0, 1))},
     r"workspace: expected \(\(x_lo, x_hi\), \(y_lo, y_hi\), \(z_lo, z_hi\)\) \(world frame, m\) with finite "
     r"y_lo <= y_hi, got \(\(0, 1\), \(0, nan\), \(0, 1\)\)"),
    ("WaypointReach", {"workspace": ((0, 1), (0, 1), (0, float("inf")))},
     r"workspace: .* with finite z_lo <= z_hi, got .*inf\)\)"),
    ("WaypointReach", {"workspace": 1.0}, r"workspace: expected \(\(x_lo, x_hi\), .*\), got 1.0"),
    ("WaypointReach", {"n_waypoints": float("nan")}, r"n_waypoints: expected a positive integer, got nan"),
    ("WaypointReach", {"n_waypoints": "3"}, r"n_waypoints: expected a positive integer, got '3'"),
    ("BallValve", {"success_angle": float("nan")},
     r"success_angle: expected a number in \(0, 100 deg\] \(rad\), got nan"),
    ("WaypointDoor", {"success_angle": "0.3"},
     r"success_angle: expected a number in \(0, 0.4\] \(rad, the hinge's range\), got '0.3'"),
    ("BallValve", {"valve_x_range": (0.0, "1")},
     r"valve_x_range: expected finite \(low, high\) with low <= high, got \(0.0, '1'\)"),
    ("BallValve", {"nullspace_posture": "ik"}, r"nullspace_posture: expected one of 'waypoint', 'start', got 'ik'"),
    ("BallValve", {"orientation_repr": "euler"}, r"orientation_repr: expected one of 'rot6d', .*got 'euler'"),
    ("BallValve", {"reward_config": [1]},
     r"reward_config: expected a RewardConfig, a mapping of its fields or None, got \[1\]"),
    ("BallValve", {"terminate_on_success": "false"}, r"terminate_on_success: expected True or False, got 'false'"),
    ("BallValve", {"fast_control": 0}, r"fast_control: expected True or False, got 0"),
    ("BallValve", {"control_freq": 0}, r"control_freq: expected a finite number > 0 \(Hz\), got 0"),
    ("BallValve", {"initialization_noise": "none"},
     r"initialization_noise: expected 'default', None or \{'magnitude': \.\.\., 'type': \.\.\.\}, got 'none'"),
    ("BallValve", {"initialization_noise": {"magnitude": float("nan"), "type": "gaussian"}},
     r"initialization_noise: magnitude: expected a finite number >= 0 \(rad\), got nan"),
    ("BallValve", {"initialization_noise": {"magnitude": 0.02, "type": "normal"}},
     r"initialization_noise: type: expected one of 'gaussian', 'uniform', got 'normal'"),
    ("BallValve", {"robots": "Pandaa"}, rf"robots: unknown robot 'Pandaa'; {ROBOTS}"),
    ("WaypointReach", {"robots": ["Sawyerr"]}, rf"robots: unknown robot 'Sawyerr'; {ROBOTS}"),
    ("BallValve", {"robots": "Baxter"}, rf"robots: 'Baxter' has 2 arms, one expected; {ROBOTS}"),
    ("BallValve", {"robots": 3}, rf"robots: expected a robot name, got 3; {ROBOTS}"),
    ("BallValve", {"controller_configs": "OSC"}, rf"controller_configs: unknown controller 'OSC'; {CONTROLLERS}"),
    ("BallValve", {"controller_configs": 3},
     r"controller_configs: expected None, a controller name or a controller configuration \(dict\), "
     rf"got 3; {CONTROLLERS}"),
    ("BallValve", {"controller_configs": {"type": "BOGUS"}},
     rf"controller_configs: 'type' 'BOGUS' is not a controller; {CONTROLLERS}"),
    ("BallValve", {"controller_configs": {"type": "BASIC"}},
     r"controller_configs: expected the arm's controller under body_parts\['right'\], got body_parts=None"),
    ("BallValve", {"controller_configs": {"type": "BASIC", "body_parts": {"right": {"type": "OSC"}}}},
     r"controller_configs: body_parts\['right'\] 'type' 'OSC' is not an arm controller; "
     r"arm controllers: .*\bOSC_POSE\b.*"),
    ("BallValve", {"controller_configs": {"type": "BASIC", "body_parts": {"right": {"type": "OSC_POSE"}}}},
     r"controller_configs: body_parts\['right'\] has no 'gripper' controller \(robosuite's: \{'type': 'GRIP'\}\)"),
]


@pytest.mark.parametrize("name,kwargs,message", BAD_ARGUMENT_MESSAGES,
                         ids=[f"{n}-{next(iter(k))}-{i}" for i, (n, k, _) in enumerate(BAD_ARGUMENT_MESSAGES)])
def test_bad_argument_message_from_the_dry_run_and_the_constructor(no_simulation, name, kwargs, message):
    with pytest.raises(EnvConfigError, match=rf"^{message}$"):
        check_env_kwargs(name, kwargs)
    with pytest.raises(EnvConfigError, match=rf"^{message}$"):
        env_class(name)(**kwargs)


def test_robot_choices_are_robosuites_single_arm_robots():
    from robosuite.robots import ROBOT_CLASS_MAPPING

    from at_suite.envs.manipulation.robot_arguments import single_arm_robots

    robots = single_arm_robots()
    assert {"Panda", "Sawyer", "IIWA", "UR5e", "Jaco", "Kinova3"} <= set(robots) <= set(ROBOT_CLASS_MAPPING)
    assert not {"Baxter", "GR1", "Tiago"} & set(robots)


def test_controller_choices_are_robosuites_controllers():
    from robosuite.controllers import ALL_COMPOSITE_CONTROLLERS, ALL_PART_CONTROLLERS

    with pytest.raises(EnvConfigError) as info:
        check_env_kwargs("WaypointReach", {"controller_configs": "OSC"})
    assert all(c in str(info.value) for c in [*ALL_COMPOSITE_CONTROLLERS, *ALL_PART_CONTROLLERS])


@pytest.mark.parametrize("name,kwargs", [
    ("WaypointReach", {"horizon": 1, "position_tolerance": 0.05, "orientation_tolerance": None,
                       "gripper_tolerance": None, "n_waypoints": 2.0, "orientation_cone": 0}),
    ("BallValve", {"position_tolerance": None, "settle_tolerance": 1e-3, "placement_noise": (0, 0),
                   "initialization_noise": None, "terminate_on_success": np.True_}),
    ("BallValve", {"initialization_noise": {"magnitude": 0.01, "type": "uniform"}, "robots": ["IIWA"]}),
    ("BallValve", {"controller_configs": "BASIC"}),
    ("BallValve", {"controller_configs": "OSC_POSE"}),
    ("WaypointDoor", {"controller_configs": {"type": "OSC_POSE"}}),
])
def test_valid_boundary_arguments_pass(no_simulation, name, kwargs):
    check_env_kwargs(name, kwargs)


def test_a_controller_by_name_is_robosuites_configuration():
    from robosuite.controllers import load_composite_controller_config

    from at_suite.envs.manipulation.robot_arguments import controller_config

    assert controller_config("BASIC", "Panda") == load_composite_controller_config(controller="BASIC", robot="Panda")
    assert controller_config(None, "Panda") == load_composite_controller_config(controller=None, robot="Panda")
    arm = controller_config("JOINT_POSITION", "Panda")["body_parts"]["right"]
    assert arm["type"] == "JOINT_POSITION" and arm["gripper"] == {"type": "GRIP"}


# -- a template's anchor is a body of its env: checked when the model is built, before the simulation -----
@pytest.mark.parametrize("name,template,anchor,bodies", [
    ("BallValve", "ball_valve", "valve_bogus", "valve_main, valve_handle"),
    ("WaypointDoor", "door", "valve_main", "Door_main, Door_frame, Door_door, Door_latch"),
])
def test_template_anchor_not_a_body_of_the_env(monkeypatch, name, template, anchor, bodies):
    import json

    from at_suite.templates import dumps, load

    def no_simulation(self, *args, **kwargs):
        raise AssertionError("the simulation was built")

    monkeypatch.setattr(MujocoEnv, "_initialize_sim", no_simulation)
    spec = json.loads(dumps(load(template)))
    spec["anchor"] = anchor
    check_env_kwargs(name, {"template": spec})  # the anchor needs the model: left to the constructor
    with pytest.raises(EnvConfigError, match=rf"^template: anchor '{anchor}' of template '{template}' is not a body "
                                             rf"of {name}; its objects' bodies: {bodies}$"):
        env_class(name)(template=spec)
