"""Affordance templates: a tree of object frames plus named actions made of waypoints.

See ``docs/template-format.md`` for the file format (JSON, ``format_version`` 1).

>>> from at_suite.templates import load
>>> t = load("ball_valve")
>>> targets = t.action("grasp_turn").waypoints(base_T_root)   # doctest: +SKIP
"""

from at_suite.templates.errors import (ATSuiteError, TemplateError, TemplateValidationError,
                                       UnknownActionError, UnknownNameError, UnknownObjectError)
from at_suite.templates.loader import (builtin_dir, dump, dumps, from_dict, list_templates, load, load_file,
                                       loads, schema, schema_path, template_path, validate)
from at_suite.templates.model import (DEFAULT_POSITION_TOLERANCE, FORMAT_VERSION, GRIPPER_CLOSED, GRIPPER_MAX,
                                      GRIPPER_OPEN, Action, AffordanceTemplate, Pose, TemplateObject, Tolerance,
                                      ToleranceSpec, Waypoint, WaypointTarget)

__all__ = [
    "load", "loads", "load_file", "from_dict", "dump", "dumps", "validate",
    "template_path", "list_templates", "builtin_dir", "schema", "schema_path",
    "AffordanceTemplate", "Action", "Waypoint", "WaypointTarget", "Tolerance", "ToleranceSpec", "Pose",
    "TemplateObject",
    "ATSuiteError", "TemplateError", "TemplateValidationError", "UnknownNameError", "UnknownActionError",
    "UnknownObjectError",
    "FORMAT_VERSION", "GRIPPER_OPEN", "GRIPPER_CLOSED", "GRIPPER_MAX", "DEFAULT_POSITION_TOLERANCE",
]
