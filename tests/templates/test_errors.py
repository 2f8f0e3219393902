"""The template error classes."""

from __future__ import annotations

import pickle

import pytest

from at_suite.errors import ATSuiteError
from at_suite.templates import (TemplateError, TemplateValidationError, UnknownActionError, UnknownNameError,
                                UnknownObjectError, load)
from at_suite.templates import errors as template_errors
from at_suite.templates.errors import format_path


def test_str_is_path_colon_problem():
    e = TemplateError("actions.grasp_turn.waypoints[2].origin.quat", "not a unit quaternion (norm 0.71)")
    assert str(e) == "actions.grasp_turn.waypoints[2].origin.quat: not a unit quaternion (norm 0.71)"
    assert e.path == "actions.grasp_turn.waypoints[2].origin.quat"
    assert e.problem == "not a unit quaternion (norm 0.71)"
    assert e.source is None


def test_empty_path_gives_just_the_problem():
    e = TemplateError("", "invalid JSON: Expecting value at line 1 column 1", source="x.json")
    assert str(e) == "invalid JSON: Expecting value at line 1 column 1"
    assert e.source == "x.json"


def test_hierarchy():
    assert issubclass(TemplateError, ATSuiteError) and issubclass(TemplateError, ValueError)
    assert template_errors.ATSuiteError is ATSuiteError
    assert issubclass(TemplateValidationError, TemplateError)
    assert issubclass(UnknownActionError, TemplateError) and issubclass(UnknownActionError, KeyError)
    assert issubclass(UnknownObjectError, KeyError)


def test_validation_error_groups_problems():
    errs = [TemplateError("a", "one"), TemplateError("b[0]", "two")]
    e = TemplateValidationError(errs, source="f.json")
    assert e.errors == errs
    assert (e.path, e.problem) == ("a", "one")
    assert str(e) == "a: one\nb[0]: two"
    assert e.lines() == ["a: one", "b[0]: two"]
    assert all(x.source == "f.json" for x in e.errors)
    with pytest.raises(ValueError):
        TemplateValidationError([])


def test_single_problem_validation_error_str_matches_path_problem():
    e = TemplateValidationError([TemplateError("name", "missing required key")])
    assert str(e) == f"{e.path}: {e.problem}"


def test_unknown_action_message_is_not_a_quoted_keyerror():
    e = UnknownActionError("nope", ["grasp_turn", "push_turn"], template="ball_valve")
    assert str(e) == "unknown action 'nope' in template 'ball_valve'; available actions: grasp_turn, push_turn"
    assert e.path == "" and e.name == "nope" and e.available == ("grasp_turn", "push_turn")
    with pytest.raises(KeyError):
        raise e


def test_unknown_object_message_and_shared_base():
    e = UnknownObjectError("lid", ["lever", "body"], template="ball_valve")
    assert str(e) == "unknown object 'lid' in template 'ball_valve'; objects: lever, body"
    assert str(UnknownActionError("x")) == "unknown action 'x'; available actions: (none)"
    assert issubclass(UnknownActionError, UnknownNameError) and issubclass(UnknownObjectError, UnknownNameError)


def test_errors_pickle():
    for e in (TemplateError("a.b", "bad", "f.json"),
              TemplateValidationError([TemplateError("a", "x"), TemplateError("b", "y")], source="s"),
              UnknownActionError("n", ["a"], "t"), UnknownObjectError("o", ["b"], "t", "f.json")):
        back = pickle.loads(pickle.dumps(e))
        assert type(back) is type(e) and str(back) == str(e) and back.source == e.source


def test_format_path():
    assert format_path(["actions", "grasp", "waypoints", 2, "origin", "quat"]) == "actions.grasp.waypoints[2].origin.quat"
    assert format_path([]) == ""
    assert format_path([0, "name"]) == "[0].name"
    assert format_path(["actions", "grasp turn", "waypoints"]) == 'actions["grasp turn"].waypoints'


def test_loader_raises_only_template_errors_for_junk():
    for junk in ([], "", None, 3.5, {"format_version": 1}, {"objects": "x"}, b"{}"):
        with pytest.raises(TemplateError):
            load(junk)
