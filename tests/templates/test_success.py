"""A template action's ``success``: parsing, every load error, the pure evaluation (latched vs at_end), the
envs' task_state declarations, and the env and ``at-suite run`` using a template's success."""

from __future__ import annotations

import copy
import json
from collections import OrderedDict
from pathlib import Path

import numpy as np
import pytest
from robosuite.environments.base import MujocoEnv
from robosuite.models.arenas import EmptyArena
from robosuite.models.tasks import Task

from at_suite.envs import ENVS, OBS_KEY, CoreMixin, ObservationSpec
from at_suite.envs.core import unregister
from at_suite.templates import TemplateError, TemplateValidationError, dump, from_dict, load, loads
from at_suite.templates.loader import dump_success, dumps
from at_suite.templates.success import (RESERVED_KEYS, WAYPOINTS, AllOf, AnyOf, InRange, Success, TaskStateKey,
                                        WaypointsReached, condition_keys)

FIXTURE = Path(__file__).resolve().parents[1] / "fixtures" / "ball_valve_partial_turn.json"
ANGLE = {"handle_angle": {"min": 0.7, "max": 0.9}}


def _valve(success, action="grasp_turn", env=None) -> dict:
    """ball_valve.json as a dict, ``action`` given ``success`` (and the template another ``env``)."""
    d = copy.deepcopy(dump(load("ball_valve")))
    d["actions"][action]["success"] = success
    if env is not None:
        d["env"] = env
    return d


def _errors(success, **kwargs) -> list[str]:
    with pytest.raises(TemplateValidationError) as info:
        from_dict(_valve(success, **kwargs))
    return [str(e) for e in info.value.errors]


# ------------------------------------------------------------------------------------------ parsing

@pytest.mark.parametrize("written, parsed", [
    ("waypoints", Success(WaypointsReached())),
    (ANGLE, Success(InRange("handle_angle", 0.7, 0.9))),
    ({"handle_angle": {"min": 1}}, Success(InRange("handle_angle", 1.0, None))),
    ({"handle_angle": {"max": 0.3}, "hold": "at_end"}, Success(InRange("handle_angle", None, 0.3), "at_end")),
    ({"handle_angle": {"min": 1.5}, "hold": "latched"}, Success(InRange("handle_angle", 1.5))),
    ({"all": ["waypoints", ANGLE]}, Success(AllOf((WaypointsReached(), InRange("handle_angle", 0.7, 0.9))))),
    ({"all": ["waypoints"], "hold": "at_end"}, Success(WaypointsReached(), "at_end")),
    ({"any": [{"handle_angle": {"max": 0.1}}, {"all": ["waypoints", {"handle_angle": {"min": 1.5}}]}]},
     Success(AnyOf((InRange("handle_angle", max=0.1),
                    AllOf((WaypointsReached(), InRange("handle_angle", 1.5))))))),
    ({"handle_angle": {"min": 1.5}, "any": ["waypoints", ANGLE]},  # several entries: all of them
     Success(AllOf((InRange("handle_angle", 1.5), AnyOf((WaypointsReached(), InRange("handle_angle", 0.7, 0.9))))))),
])
def test_success_parses_into_frozen_dataclasses_and_round_trips(written, parsed):
    t = from_dict(_valve(written))
    success = t.action("grasp_turn").success
    assert success == parsed
    assert t.action("push_turn").success is None
    assert load(dump(t)) == t and loads(dumps(t)) == t
    with pytest.raises(AttributeError):
        success.hold = "at_end"  # frozen


def test_builtin_templates_state_no_success_and_dump_none():
    for name in ("ball_valve", "door", "push"):
        t = load(name)
        assert all(a.success is None for a in t.actions)
        assert all("success" not in a for a in dump(t)["actions"].values())


def test_dump_success_leaves_the_default_hold_out():
    assert dump_success(Success(WaypointsReached())) == "waypoints"
    assert dump_success(Success(WaypointsReached(), "at_end")) == {"all": ["waypoints"], "hold": "at_end"}
    assert dump_success(Success(InRange("a", 0.0, 1.0), "at_end")) == {"a": {"min": 0.0, "max": 1.0},
                                                                       "hold": "at_end"}


def test_the_fixture_is_a_valid_partial_turn_template():
    t = load(FIXTURE)
    assert t.env == "BallValve" and t.action_names == ("partial_turn",)
    assert t.action("partial_turn").success == Success(InRange("handle_angle", 0.9, 1.4), "at_end")


# ------------------------------------------------------------------------------------------ errors

P = "actions.grasp_turn.success"


@pytest.mark.parametrize("success, message", [
    ({"handle_agle": {"min": 0.7}},
     f"{P}.handle_agle: unknown task_state key 'handle_agle'; BallValve's task_state keys: handle_angle"),
    ({"handle_angle": {"min": 0.9, "max": 0.7}},
     f"{P}.handle_angle.max: max 0.7 is below min 0.9: no value is in this range"),
    ({"handle_angle": {"min": 70}},
     f"{P}.handle_angle.min: 70 is outside handle_angle's range [0, 1.75] rad (BallValve)"),
    ({"handle_angle": {"min": 0.7, "max": 90}},
     f"{P}.handle_angle.max: 90 is outside handle_angle's range [0, 1.75] rad (BallValve)"),
    ({"handle_angle": {"max": -0.1}},
     f"{P}.handle_angle.max: -0.1 is outside handle_angle's range [0, 1.75] rad (BallValve)"),
    ({"all": ["waypoints", {"any": [{"handle_angle": {"min": 1.2, "max": 1.0}}]}]},
     f"{P}.all[1].any[0].handle_angle.max: max 1 is below min 1.2: no value is in this range"),
    ({"any": [{"valve_angle": {"min": 1.0}}]},
     f"{P}.any[0].valve_angle: unknown task_state key 'valve_angle'; BallValve's task_state keys: handle_angle"),
    ({"waypoints": {"min": 1}},
     f"{P}.waypoints: 'waypoints' is a condition of its own, not a task_state key: write the string "
     f"\"waypoints\" (in an 'all' list to combine it)"),
    ({"waypoints": True},
     f"{P}.waypoints: 'waypoints' is a condition of its own, not a task_state key: write the string "
     f"\"waypoints\" (in an 'all' list to combine it)"),
    ({"hold": "at_end"}, f"{P}: no condition besides 'hold': give \"waypoints\", task_state ranges, 'all' or 'any'"),
    ({}, f"{P}: empty condition: give \"waypoints\", task_state ranges, 'all' or 'any'"),
    ({"all": [{}]}, f"{P}.all[0]: empty condition: give \"waypoints\", task_state ranges, 'all' or 'any'"),
    ("waypoint", f"{P}: expected \"waypoints\", got \"waypoint\""),
    (5, f"{P}: expected \"waypoints\" or a condition object, got integer 5"),
    (["waypoints"], f"{P}: expected \"waypoints\" or a condition object, got array [\"waypoints\"]"),
    ({"any": [None]}, f"{P}.any[0]: expected \"waypoints\" or a condition object, got null null"),
    ({"handle_angle": 0.7}, f"{P}.handle_angle: expected a range {{\"min\": ..., \"max\": ...}}, got number 0.7"),
    ({"handle_angle": {}}, f"{P}.handle_angle: empty range: give min, max or both"),
    ({"handle_angle": {"min": "0.7"}}, f"{P}.handle_angle.min: expected a number, got string \"0.7\""),
    ({"handle_angle": {"mn": 0.7}}, f"{P}.handle_angle.mn: unknown key (a range takes 'min' and 'max')"),
    ({"handle_angle": {"min": 0.7}, "hold": "later"}, f"{P}.hold: expected one of \"latched\", \"at_end\", got \"later\""),
    ({"all": [{"handle_angle": {"min": 0.7}, "hold": "at_end"}]},
     f"{P}.all[0].hold: 'hold' belongs to the action's success itself, not to a condition inside it"),
    ({"any": []}, f"{P}.any: no conditions (an 'any' list needs at least one)"),
    ({"all": "waypoints"}, f"{P}.all: expected an array, got string \"waypoints\""),
    ({"": {"min": 1}}, f"{P}: names must not be empty"),
])
def test_each_bad_success_is_one_template_error_naming_its_field(success, message):
    assert _errors(success) == [message]


def test_several_bad_successes_are_reported_together():
    d = _valve({"handle_agle": {"min": 0.7}})
    d["actions"]["push_turn"]["success"] = {"handle_angle": {"min": 3.0}}
    with pytest.raises(TemplateValidationError) as info:
        from_dict(d)
    assert [e.path for e in info.value.errors] == [f"{P}.handle_agle", "actions.push_turn.success.handle_angle.min"]


def test_a_success_for_an_env_that_does_not_take_one_is_refused():
    assert _errors("waypoints", env="Push") == [
        f"{P}: env 'Push' does not take a template's success (its own stays); leave 'success' out"]
    assert _errors("waypoints", env="NoSuchEnv") == [
        f"{P}: env 'NoSuchEnv' is not a registered environment, so a success cannot be checked against it "
        f"(at_suite's environments: {', '.join(ENVS)})"]


def test_keys_are_checked_against_the_templates_env():
    door = copy.deepcopy(dump(load("door")))
    door["actions"]["unlock_and_open"]["success"] = {"hinge_angle": {"min": 0.2}, "latch_angle": {"max": 2.0}}
    with pytest.raises(TemplateValidationError) as info:
        from_dict(door)
    assert [str(e) for e in info.value.errors] == [
        "actions.unlock_and_open.success.latch_angle.max: 2 is outside latch_angle's range [-1.57, 1.57] rad "
        "(WaypointDoor)"]
    door["actions"]["unlock_and_open"]["success"] = {"handle_angle": {"min": 0.2}}
    with pytest.raises(TemplateValidationError, match=r"^actions\.unlock_and_open\.success\.handle_angle: unknown "
                                                      r"task_state key 'handle_angle'; WaypointDoor's task_state "
                                                      r"keys: hinge_angle, latch_angle$"):
        from_dict(door)


def test_dump_refuses_a_python_built_success_its_env_does_not_declare():
    t = load("ball_valve")
    from dataclasses import replace
    bad = replace(t, actions=(replace(t.actions[0], success=Success(InRange("door_angle", 0.1))),))
    with pytest.raises(TemplateError, match=r"success\.door_angle: unknown task_state key"):
        dump(bad)


def test_the_dataclasses_check_themselves():
    with pytest.raises(ValueError, match="give min, max or both"):
        InRange("a")
    with pytest.raises(ValueError, match="min 2 > max 1"):
        InRange("a", 2.0, 1.0)
    with pytest.raises(ValueError, match="hold: expected one of latched, at_end"):
        Success(WaypointsReached(), "always")
    with pytest.raises(TypeError, match="condition: expected a condition"):
        Success("waypoints")
    with pytest.raises(ValueError, match="AllOf needs at least one condition"):
        AllOf(())
    with pytest.raises(TypeError, match="AnyOf: expected conditions, got str"):
        AnyOf(("waypoints",))
    with pytest.raises(ValueError, match="low 1 > high 0"):
        TaskStateKey("m", "x", 1.0, 0.0)
    assert TaskStateKey("m", "x", 0.0).bounds == "[0, inf) m"


# ------------------------------------------------------------------------------------------ pure evaluation

def test_in_range_bounds_are_inclusive_and_optional():
    c = InRange("a", 0.7, 0.9)
    assert [c.holds({"a": v}, False) for v in (0.69, 0.7, 0.8, 0.9, 0.91)] == [False, True, True, True, False]
    assert InRange("a", min=1.0).holds({"a": 1e9}, False) and not InRange("a", max=0.0).holds({"a": 0.1}, False)
    with pytest.raises(KeyError):
        c.holds({"b": 0.8}, False)


def test_waypoints_all_and_any_combine():
    angle = InRange("a", 0.7, 0.9)
    both = AllOf((WaypointsReached(), angle))
    either = AnyOf((WaypointsReached(), angle))
    table = [(0.8, True, True, True), (0.8, False, False, True), (0.5, True, False, True), (0.5, False, False, False)]
    for a, done, want_all, want_any in table:
        assert both.holds({"a": a}, done) is want_all and either.holds({"a": a}, done) is want_any
    nested = AnyOf((InRange("a", max=0.1), AllOf((WaypointsReached(), InRange("b", 1.0)))))
    assert nested.holds({"a": 0.0, "b": 0.0}, False) and nested.holds({"a": 1.0, "b": 2.0}, True)
    assert not nested.holds({"a": 1.0, "b": 2.0}, False)
    assert condition_keys(nested) == ("a", "b") and Success(AllOf((angle, angle))).keys == ("a",)


# a handle angle through an episode: it passes through [0.7, 0.9] and ends beyond it
THROUGH = [({"a": v}, False) for v in (0.0, 0.5, 0.8, 1.2, 1.6)]
ENDS_IN = [({"a": v}, False) for v in (0.0, 0.5, 1.2, 0.8)]


def test_latched_success_stays_once_met():
    s = Success(InRange("a", 0.7, 0.9), "latched")
    assert s.latches and s.episode_success(THROUGH) and s.episode_success(ENDS_IN)
    assert s.update(True, {"a": 0.0}, False) and not s.update(False, {"a": 0.0}, False)
    assert not s.episode_success([])


def test_at_end_success_must_hold_at_the_last_step():
    s = Success(InRange("a", 0.7, 0.9), "at_end")
    assert not s.latches
    assert not s.episode_success(THROUGH) and s.episode_success(ENDS_IN)
    assert not s.update(True, {"a": 0.0}, False) and s.update(False, {"a": 0.8}, False)


def test_waypoints_condition_reads_the_reached_flag():
    s = Success(WaypointsReached(), "at_end")
    assert s.episode_success([({}, False), ({}, True)]) and not s.episode_success([({}, True), ({}, False)])
    assert s.keys == ()


# ------------------------------------------------------------------------------------------ env declarations

def test_every_env_declares_its_task_state_keys():
    for name, cls in ENVS.items():
        keys = cls.TASK_STATE_KEYS
        assert isinstance(keys, dict), name
        for key, declared in keys.items():
            assert isinstance(declared, TaskStateKey) and declared.unit and declared.meaning, (name, key)
            assert key not in RESERVED_KEYS and key != WAYPOINTS, (name, key)
    assert ENVS["BallValve"].TASK_STATE_KEYS["handle_angle"].bounds == "[0, 1.75] rad"
    assert {n for n, c in ENVS.items() if c.TEMPLATE_SUCCESS} == {"BallValve", "WaypointDoor", "WaypointReach"}


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(ENVS))
def test_each_envs_task_state_returns_exactly_its_declared_keys(name):
    env = ENVS[name](has_renderer=False, has_offscreen_renderer=False)
    try:
        env.reset(seed=0)
        assert set(env.task_state()) == set(env.TASK_STATE_KEYS)
        _, _, _, info = env.step(np.zeros(len(env.action_spec[0])) if name != "Push" else np.array([0.5, 0.0]))
        assert set(env.TASK_STATE_KEYS) <= set(info)
    finally:
        env.close()


class _LatchProbe(CoreMixin, MujocoEnv):
    """An empty arena whose success check holds at steps 2 and 3 only; ``success_latches`` as given."""

    DEFAULT_HORIZON = 5

    def __init__(self, *, latches: bool, **kwargs):
        self.success_latches = latches
        super().__init__(has_offscreen_renderer=False, **kwargs)

    def _load_model(self) -> None:
        super()._load_model()
        self.model = Task(mujoco_arena=EmptyArena(), mujoco_robots=[], mujoco_objects=[])

    @property
    def action_spec(self):
        return -np.ones(1), np.ones(1)

    def _pre_action(self, action, policy_step=False) -> None:
        pass

    @property
    def observation_spec_flat(self) -> ObservationSpec:
        return ObservationSpec((("progress", 1),))

    def _get_observations(self, force_update: bool = False) -> OrderedDict:
        return OrderedDict({OBS_KEY: np.array([self.timestep / self.horizon])})

    def _step_task(self, action):
        return 0.0, {}

    def _check_success(self) -> bool:
        return self.timestep in (2, 3)


unregister(_LatchProbe)


@pytest.mark.parametrize("latches, expected", [(True, [False, True, True, True, True]),
                                               (False, [False, True, True, False, False])])
def test_core_latches_success_only_while_success_latches(latches, expected):
    env = _LatchProbe(latches=latches)
    env.reset(seed=0)
    assert [env.step(np.zeros(1))[3]["is_success"] for _ in range(5)] == expected
    env.close()


# ------------------------------------------------------------------------------------------ the env and `at-suite run`

def _servo_episode(template, action, seed=0, **kwargs) -> list[dict]:
    from at_suite.agents.servo import ServoPolicy
    from at_suite.envs.gymnasium_env import make_gymnasium_env

    env = make_gymnasium_env("BallValve", template=template, action=action, **kwargs)
    try:
        servo = ServoPolicy(env.observation_spec)
        obs, _ = env.reset(seed=seed)
        infos = []
        while True:
            obs, _, terminated, truncated, info = env.step(servo.action(obs))
            infos.append(info)
            if terminated or truncated:
                return infos
    finally:
        env.close()


@pytest.mark.slow
def test_run_reports_and_uses_the_templates_success_else_the_envs(tmp_path, capsys):
    """A partial turn (70 deg) succeeds with its template's range at the end; without the template's
    success, the env's default (a 90 deg turn) fails it; the JSON says which success was used."""
    from at_suite.cli import main

    stated = load(FIXTURE)
    without = json.loads(FIXTURE.read_text())
    del without["actions"]["partial_turn"]["success"]
    (tmp_path / "default.json").write_text(json.dumps(without))
    for template, source, rate in [(FIXTURE, "template", 1.0), (tmp_path / "default.json", "env", 0.0)]:
        out = tmp_path / f"{source}.json"
        assert main(["run", str(template), "--policy", "servo", "--episodes", "1", "--seed", "0",
                     "--json", str(out), "--quiet"]) == 0
        data = json.loads(out.read_text())
        assert data["success_rate"] == rate and data["per_episode"][0]["waypoints_reached"] == 7
        assert 0.9 <= data["per_episode"][0]["task_state"]["handle_angle"] <= 1.4
        assert list(data)[:4] == ["env", "template", "action", "success"]
        if source == "template":
            assert data["success"] == {"source": "template", "success": dump_success(stated.action("partial_turn").success)}
        else:
            assert data["success"] == {"source": "env"}


@pytest.mark.slow
def test_a_full_turn_through_the_range_fails_at_end_and_succeeds_latched():
    """grasp_turn turns the handle to 100 deg, through [0.9, 1.4] rad: at_end, success comes and goes and the
    episode fails; latched, it succeeds (and with terminate_on_success ends inside the range)."""
    spec = {"handle_angle": {"min": 0.9, "max": 1.4}}
    at_end = _servo_episode(from_dict(_valve({**spec, "hold": "at_end"})), "grasp_turn")
    flags = [i["is_success"] for i in at_end]
    assert any(flags) and not flags[-1] and at_end[-1]["handle_angle"] > 1.4
    first = flags.index(True)
    assert all(0.9 <= i["handle_angle"] <= 1.4 for i, f in zip(at_end, flags) if f)
    latched = _servo_episode(from_dict(_valve(spec)), "grasp_turn", terminate_on_success=True)
    assert latched[-1]["is_success"] and latched[-1]["terminated"] and len(latched) == first + 1
    assert 0.9 <= latched[-1]["handle_angle"] <= 1.4


def test_the_envs_step_and_a_success_spec_share_one_latching_rule():
    from at_suite.envs import core
    from at_suite.templates.success import next_success

    assert core.next_success is next_success
    assert [next_success(now, before, latches) for now, before, latches in
            [(True, False, False), (False, True, True), (False, True, False), (False, False, True)]] == \
        [True, True, False, False]


@pytest.mark.slow
def test_at_end_with_terminate_on_success_ends_only_after_the_action():
    """terminate_on_success with a success held at_end: the turn through [0.9, 1.4] rad (to 100 deg) does not end
    the episode inside the range, as a latched success would; it runs to the horizon and fails, as at_end says.
    A range the handle is left in ends the episode at the step after the action (every waypoint reached)."""
    spec = {"handle_angle": {"min": 0.9, "max": 1.4}, "hold": "at_end"}
    through = _servo_episode(from_dict(_valve(spec)), "grasp_turn", terminate_on_success=True, horizon=400)
    assert any(i["is_success"] for i in through) and not through[-1]["is_success"]
    assert not any(i["terminated"] for i in through) and through[-1]["truncated"] and len(through) == 400
    left_in = {"handle_angle": {"min": 1.5, "max": 1.75}, "hold": "at_end"}
    ended = _servo_episode(from_dict(_valve(left_in)), "grasp_turn", terminate_on_success=True, horizon=400)
    assert ended[-1]["is_success"] and ended[-1]["terminated"] and ended[-1]["sequencer_done"]
    assert not any(i["sequencer_done"] for i in ended[:-1]), "it ends at the first step after the action"
    assert len(ended) < 400 and 1.5 <= ended[-1]["handle_angle"] <= 1.75
