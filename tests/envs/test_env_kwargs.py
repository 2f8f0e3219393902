"""env_class / check_env_kwargs: the env's own argument checks, run without building a simulation
(every bad argument of the constructor tests: tests/envs/test_waypoint_resolution.py)."""

from __future__ import annotations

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
