"""The exception hierarchy's one convention: a ConfigError's message starts with the name at fault."""

from __future__ import annotations

from at_suite.envs import EnvConfigError
from at_suite.errors import ATSuiteError, ConfigError


def test_a_config_error_names_its_field_and_detail():
    e = EnvConfigError("n_waypoints: expected an integer >= 1, got 0")
    assert isinstance(e, ConfigError) and isinstance(e, ATSuiteError) and isinstance(e, ValueError)
    assert e.field == "n_waypoints" and e.detail == "expected an integer >= 1, got 0"
    nested = ConfigError("push.hold: expected an integer >= 1, got 0")
    assert nested.field == "push.hold" and nested.detail.startswith("expected")
    bare = ConfigError("no name here")
    assert bare.field == bare.detail == "no name here"
