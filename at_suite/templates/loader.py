"""Load, validate and dump affordance templates (format_version 1, JSON).

Validation runs in two passes: the JSON Schema (``schema/affordance_template.schema.json``) for
structure, types and the physical range of every number (each bound carries its unit, ``x-unit``,
for the message: ``...xyz[0]: 1e+308 is outside [-10, 10] m``), then Python checks for what a schema
cannot say (unit quaternions, unique object names, the object tree, body bindings, waypoint frames, each action's
``success`` against the task_state keys its env declares: :mod:`~at_suite.templates.success`). Before both,
the document is copied into plain JSON types, which rejects non-finite numbers and strings that are
not valid Unicode (a lone surrogate, which a JSON ``\\u`` escape such as ``"\\ud800"`` can spell but
no UTF-8 file or terminal can hold). Every problem becomes a
:class:`~at_suite.templates.errors.TemplateError` with a path such as
``actions.grasp_turn.waypoints[2].origin.quat``; all problems found are raised together as one
:class:`~at_suite.templates.errors.TemplateValidationError`.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np

from at_suite.templates.errors import TemplateError, TemplateValidationError, format_path
from at_suite.templates.model import (FORMAT_VERSION, GRIPPER_MAX, RUNTIME, Action, AffordanceTemplate, Pose,
                                      TemplateObject, ToleranceSpec, Waypoint)
from at_suite.templates.success import (HOLDS, LATCHED, WAYPOINTS, AllOf, AnyOf, Condition, InRange, Success,
                                        WaypointsReached)

__all__ = [
    "load",
    "loads",
    "load_file",
    "from_dict",
    "dump",
    "dumps",
    "dump_success",
    "format_json",
    "validate",
    "template_path",
    "list_templates",
    "builtin_dir",
    "schema",
    "schema_path",
    "UNIT_QUAT_TOLERANCE",
]

#: |norm(quat) - 1| above this is an error.
UNIT_QUAT_TOLERANCE = 1e-3

_HERE = Path(__file__).resolve().parent


def builtin_dir() -> Path:
    """Folder of the templates shipped with at_suite."""
    return _HERE / "builtin"


def schema_path() -> Path:
    return _HERE / "schema" / "affordance_template.schema.json"


@lru_cache(maxsize=1)
def _schema_text() -> str:
    return schema_path().read_text(encoding="utf-8")


def schema() -> dict:
    """The JSON Schema (draft 2020-12) of format_version 1, as a fresh dict."""
    return json.loads(_schema_text())


@lru_cache(maxsize=1)
def _validator():
    import jsonschema

    s = schema()
    cls = jsonschema.validators.validator_for(s)
    cls.check_schema(s)
    return cls(s)


def list_templates() -> list[str]:
    """Names of the builtin templates (sorted)."""
    d = builtin_dir()
    if not d.is_dir():
        return []
    return sorted(p.stem for p in d.glob("*.json") if p.is_file())


def template_path(name: str) -> Path:
    """Path of the builtin template ``name`` (``"ball_valve"`` or ``"ball_valve.json"``)."""
    stem = str(name)
    if stem.endswith(".json"):
        stem = stem[: -len(".json")]
    names = list_templates()
    if stem not in names or "/" in stem or "\\" in stem:
        raise TemplateError("", f"unknown template {str(name)!r}; builtin templates: {', '.join(names) or '(none)'}")
    return builtin_dir() / f"{stem}.json"


# --------------------------------------------------------------------------------------------
# Entry points
# --------------------------------------------------------------------------------------------

def load(template: Any) -> AffordanceTemplate:
    """Load a template from a builtin name, a path (str or Path) to a ``.json``, a dict, or an
    :class:`AffordanceTemplate` (returned as-is). Raises :class:`TemplateError`."""
    if isinstance(template, AffordanceTemplate):
        return template
    if isinstance(template, Mapping):
        return from_dict(template)
    if isinstance(template, Path):
        return load_file(template)
    if isinstance(template, str):
        p = Path(template)
        if p.is_file():
            return load_file(p)
        looks_like_path = ("/" in template or "\\" in template or template.startswith("."))
        if not looks_like_path:
            stem = template[:-5] if template.endswith(".json") else template
            if stem in list_templates():
                return load_file(template_path(stem))
        if p.exists():  # a directory or a special file: load_file says which
            return load_file(p)
        if looks_like_path or template.endswith(".json"):
            raise TemplateError("", f"no such file: {template}", source=template)
        raise TemplateError(
            "", f"unknown template {template!r} (not a file, not a builtin template; builtin templates: "
                f"{', '.join(list_templates()) or '(none)'})")
    raise TemplateError("", f"cannot load a template from {type(template).__name__}; "
                            "give a builtin name, a path, a dict or an AffordanceTemplate")


def load_file(path: str | Path) -> AffordanceTemplate:
    """Load a template from a JSON file."""
    p = Path(path)
    source = str(path)
    try:
        raw = p.read_bytes()
    except FileNotFoundError:
        raise TemplateError("", f"no such file: {source}", source=source) from None
    except IsADirectoryError:
        raise TemplateError("", "is a directory, not a template file", source=source) from None
    except NotADirectoryError:
        raise TemplateError("", "no such file (a parent is not a directory)", source=source) from None
    except OSError as e:
        raise TemplateError("", f"cannot read file: {e.strerror or e}", source=source) from None
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        raise TemplateError("", f"not UTF-8 text (byte {e.start})", source=source) from None
    return loads(text, source=source)


class _DuplicateKey(Exception):
    def __init__(self, key: str):
        self.key = key


def _no_duplicates(pairs):
    out = {}
    for k, v in pairs:
        if k in out:
            raise _DuplicateKey(k)
        out[k] = v
    return out


def _reject_constant(name: str):
    raise ValueError(f"{name} is not allowed in a template")


def loads(text: str, source: str | None = None) -> AffordanceTemplate:
    """Load a template from JSON text. Invalid JSON gives a TemplateError naming line and column."""
    if isinstance(text, (bytes, bytearray)):
        try:
            text = bytes(text).decode("utf-8-sig")
        except UnicodeDecodeError as e:
            raise TemplateError("", f"not UTF-8 text (byte {e.start})", source=source) from None
    if not isinstance(text, str):
        raise TemplateError("", f"expected JSON text, got {type(text).__name__}", source=source)
    try:
        data = json.loads(text, object_pairs_hook=_no_duplicates, parse_constant=_reject_constant)
    except json.JSONDecodeError as e:
        raise TemplateError("", f"invalid JSON: {e.msg} at line {e.lineno} column {e.colno}",
                            source=source) from None
    except _DuplicateKey as e:
        raise TemplateError("", f"invalid JSON: duplicate key {e.key!r}", source=source) from None
    except ValueError as e:  # NaN / Infinity
        raise TemplateError("", f"invalid JSON: {e}", source=source) from None
    except RecursionError:
        raise TemplateError("", "invalid JSON: nested too deeply", source=source) from None
    return from_dict(data, source=source)


def from_dict(data: Any, source: str | None = None) -> AffordanceTemplate:
    """Validate a JSON-like dict and build the template. Raises :class:`TemplateValidationError`."""
    problems, clean = _check(data)
    if problems:
        raise TemplateValidationError(problems, source=source)
    return _build(clean, source)


def validate(template: Any) -> list[TemplateError]:
    """All problems of a template (name, path, dict or JSON file), ``[]`` when it is valid."""
    try:
        load(template)
    except TemplateValidationError as e:
        return list(e.errors)
    except TemplateError as e:
        return [e]
    return []


# --------------------------------------------------------------------------------------------
# Validation
# --------------------------------------------------------------------------------------------

def _json_type(v: Any) -> str:
    if v is None:
        return "null"
    if isinstance(v, bool):
        return "boolean"
    if isinstance(v, int):
        return "integer"
    if isinstance(v, float):
        return "number"
    if isinstance(v, str):
        return "string"
    if isinstance(v, list):
        return "array"
    if isinstance(v, dict):
        return "object"
    return type(v).__name__


def _short(v: Any, limit: int = 40) -> str:
    try:
        text = json.dumps(v)
    except (TypeError, ValueError):
        text = repr(v)
    return text if len(text) <= limit else text[: limit - 3] + "..."


_LARGEST_INT = 2 ** 63  # integers in a template are small; larger ones are refused before any check


def _lone_surrogate(text: str) -> int | None:
    """Index of the first lone surrogate in ``text`` (not encodable as UTF-8), or ``None``."""
    try:
        text.encode("utf-8")
    except UnicodeEncodeError as e:
        return e.start
    return None


def _plain(value: Any, path: list, problems: list[TemplateError], depth: int = 0) -> Any:
    """Deep copy into plain JSON types (tuples -> lists, numpy scalars -> Python numbers)."""
    if depth > 64:
        problems.append(TemplateError(format_path(path), "nested too deeply"))
        return None
    if isinstance(value, Mapping):
        out = {}
        for k, v in value.items():
            if not isinstance(k, str):
                problems.append(TemplateError(format_path(path), f"key {k!r} is not a string"))
                continue
            if _lone_surrogate(k) is not None:  # the key cannot be part of a printable path
                problems.append(TemplateError(format_path(path), f"key {ascii(k)} is not valid Unicode text "
                                                                 "(lone surrogate)"))
                continue
            out[k] = _plain(v, path + [k], problems, depth + 1)
        return out
    if isinstance(value, (list, tuple)):
        return [_plain(v, path + [i], problems, depth + 1) for i, v in enumerate(value)]
    if isinstance(value, np.ndarray):
        return _plain(value.tolist(), path, problems, depth)
    if isinstance(value, str):
        bad = _lone_surrogate(value)
        if bad is not None:
            problems.append(TemplateError(format_path(path), f"not valid Unicode text: lone surrogate "
                                                             f"{ascii(value[bad])} at character {bad}"))
        return value
    if value is None or isinstance(value, bool):
        return value
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        if abs(int(value)) > _LARGEST_INT:  # beyond a float: no arithmetic on it is safe
            problems.append(TemplateError(format_path(path), f"number too large ({len(str(abs(int(value))))} digits)"))
            return None
        return int(value)
    if isinstance(value, (float, np.floating)):
        f = float(value)
        if not math.isfinite(f):
            problems.append(TemplateError(format_path(path), f"not a finite number ({f})"))
        return f
    problems.append(TemplateError(format_path(path), f"not a JSON value ({type(value).__name__})"))
    return None


def _check(data: Any) -> tuple[list[TemplateError], Any]:
    problems: list[TemplateError] = []
    clean = _plain(data, [], problems)
    if problems:
        return problems, None
    problems = _schema_problems(clean)
    if problems:
        return problems, None
    return _semantic_problems(clean), clean


def _error_sort_key(e) -> tuple:
    return tuple((0, p, "") if isinstance(p, int) else (1, 0, str(p)) for p in e.absolute_path)


def _schema_problems(data: Any) -> list[TemplateError]:
    errors = list(_validator().iter_errors(data))
    # When a value has the wrong type, the other complaints about it are noise.
    typed = {tuple(e.absolute_path) for e in errors if e.validator == "type"}
    out: list[TemplateError] = []
    seen: set[tuple[str, str]] = set()
    for e in sorted(errors, key=_error_sort_key):
        path = list(e.absolute_path)
        if tuple(path) in typed and e.validator != "type":
            continue
        for p, problem in _describe(e, path):
            key = (p, problem)
            if key not in seen:
                seen.add(key)
                out.append(TemplateError(p, problem))
    return out


_BOUNDS = ("minimum", "maximum", "exclusiveMinimum", "exclusiveMaximum")


def _number(x: Any) -> str:
    return f"{x:g}" if isinstance(x, (int, float)) and not isinstance(x, bool) else _short(x)


def _interval(schema_: dict) -> str:
    """A bounded number's range as written in messages: ``[-10, 10] m``, ``(0, 1] m``."""
    if "exclusiveMinimum" in schema_:
        low = f"({_number(schema_['exclusiveMinimum'])}"
    else:
        low = f"[{_number(schema_['minimum'])}" if "minimum" in schema_ else "(-inf"
    if "exclusiveMaximum" in schema_:
        high = f"{_number(schema_['exclusiveMaximum'])})"
    else:
        high = f"{_number(schema_['maximum'])}]" if "maximum" in schema_ else "inf)"
    return f"{low}, {high} {schema_['x-unit']}"


def _describe(e, path: list) -> list[tuple[str, str]]:
    """Turn one jsonschema ValidationError into (path, problem) pairs."""
    inst = e.instance
    v = e.validator
    schema_ = e.schema if isinstance(e.schema, dict) else {}
    where = format_path(path)
    last = path[-1] if path else None
    if v == "additionalProperties" and isinstance(inst, dict):
        props = schema_.get("properties", {})
        extra = sorted(k for k in inst if k not in props)
        problem = "unknown key (a range takes 'min' and 'max')" if schema_.get("title") == "range" else "unknown key"
        return [(format_path(path + [k]), problem) for k in extra] or [(where, e.message)]
    if v == "required" and isinstance(inst, dict):
        missing = [k for k in e.validator_value if k not in inst]
        return [(format_path(path + [k]), "missing required key") for k in missing]
    if v == "type" and schema_.get("title") == "condition":
        return [(where, f"expected {_short(WAYPOINTS)} or a condition object, got {_json_type(inst)} {_short(inst)}")]
    if v == "type" and schema_.get("title") == "range":
        if last == WAYPOINTS:
            return [(where, _WAYPOINTS_NOT_A_KEY)]
        if last == "hold":
            return [(where, "'hold' belongs to the action's success itself, not to a condition inside it")]
        return [(where, f"expected a range {{\"min\": ..., \"max\": ...}}, got {_json_type(inst)} {_short(inst)}")]
    if v == "type" and last == "origin" and len(path) == 3 and path[0] == "objects":
        return [(where, f"expected a pose or {_short(RUNTIME)}, got {_json_type(inst)} {_short(inst)}")]
    if v == "type":
        want = e.validator_value
        want = " or ".join(want) if isinstance(want, list) else want
        article = "an" if str(want)[:1] in "aeiou" else "a"
        return [(where, f"expected {article} {want}, got {_json_type(inst)} {_short(inst)}")]
    if v == "const" and last == "format_version" and len(path) == 1:
        return [(where, f"unsupported format_version {_short(inst)} (this at_suite reads format_version "
                        f"{FORMAT_VERSION})")]
    if v == "const" and e.validator_value == RUNTIME and last == "origin":
        return [(where, f"expected a pose or {_short(RUNTIME)}, got {_short(inst)}")]
    if v == "const":
        return [(where, f"expected {_short(e.validator_value)}, got {_short(inst)}")]
    if v == "enum":
        options = ", ".join(_short(x) for x in e.validator_value)
        return [(where, f"expected one of {options}, got {_short(inst)}")]
    if v == "oneOf" and schema_.get("title") == "pose" and isinstance(inst, dict):
        if "quat" in inst and "rpy" in inst:
            return [(where, "both 'quat' and 'rpy' given; give exactly one")]
        return [(where, "no rotation: give 'quat' [w, x, y, z] or 'rpy' [roll, pitch, yaw]")]
    if v == "anyOf" and schema_.get("title") == "gripper":
        if isinstance(inst, (int, float)) and not isinstance(inst, bool):
            return [(where, f"finger opening {_short(inst)} m out of range [0, {GRIPPER_MAX:g}]")]
        if isinstance(inst, str):
            return [(where, f"expected 'open', 'closed' or an opening in metres, got {_short(inst)}")]
        return [(where, f"expected 'open', 'closed' or a number, got {_json_type(inst)} {_short(inst)}")]
    if v in ("minItems", "maxItems") and isinstance(inst, list):
        lo, hi = schema_.get("minItems"), schema_.get("maxItems")
        if last == "waypoints":
            return [(where, "no waypoints (an action needs at least one)")]
        if last == "objects":
            return [(where, "no objects (a template needs at least one)")]
        if last in ("all", "any") and "success" in path:
            return [(where, f"no conditions (an {last!r} list needs at least one)")]
        if lo is not None and lo == hi:
            return [(where, f"expected {lo} numbers, got {len(inst)}")]
        if lo is not None and hi is not None:
            return [(where, f"expected {lo} to {hi} values, got {len(inst)}")]
        return [(where, f"{'too few' if v == 'minItems' else 'too many'} items ({len(inst)})")]
    if v == "minProperties" and isinstance(inst, dict):
        if last == "actions":
            return [(where, "no actions (a template needs at least one)")]
        if schema_.get("title") == "range":
            return [(where, "empty range: give min, max or both")]
        if schema_.get("title") == "condition":
            return [(where, f"empty condition: give {_short(WAYPOINTS)}, task_state ranges, 'all' or 'any'")]
        return [(where, "must not be empty")]
    if v == "minLength":
        if e.relative_schema_path and "propertyNames" in e.relative_schema_path:
            return [(where, "names must not be empty")]
        return [(where, "must not be empty")]
    if v in _BOUNDS and "x-unit" in schema_:
        return [(where, f"{_number(inst)} is outside {_interval(schema_)}")]
    if v == "minimum":
        m = e.validator_value
        if m == 0:
            return [(where, f"must be non-negative (got {_short(inst)})")]
        return [(where, f"must be >= {m} (got {_short(inst)})")]
    if v == "maximum":
        return [(where, f"must be <= {e.validator_value} (got {_short(inst)})")]
    if v in ("anyOf", "oneOf"):
        return [(where, f"invalid value {_short(inst)}")]
    return [(where, str(e.message).splitlines()[0] if e.message else f"invalid ({v})")]


def _pose_problems(pose: dict, path: list, out: list[TemplateError]) -> None:
    q = pose.get("quat")
    if q is not None:
        norm = math.sqrt(sum(float(x) * float(x) for x in q))
        if abs(norm - 1.0) > UNIT_QUAT_TOLERANCE:
            out.append(TemplateError(format_path(path + ["quat"]), f"not a unit quaternion (norm {norm:.2g})"))


def _semantic_problems(d: dict) -> list[TemplateError]:
    out: list[TemplateError] = []
    objects = d["objects"]
    first_index: dict[str, int] = {}
    for i, obj in enumerate(objects):
        name = obj["name"]
        if name in first_index:
            out.append(TemplateError(format_path(["objects", i, "name"]),
                                     f"duplicate object name {name!r} (also objects[{first_index[name]}])"))
        else:
            first_index[name] = i
        if obj["origin"] != RUNTIME:
            _pose_problems(obj["origin"], ["objects", i, "origin"], out)
        if obj.get("track") and "body" not in obj:
            out.append(TemplateError(format_path(["objects", i, "track"]),
                                     f"object {name!r} tracks no body: give 'body' (the simulation body to follow, "
                                     "the anchor or another body of the scene)"))
        if "body" in obj and obj["origin"] == RUNTIME:
            out.append(TemplateError(format_path(["objects", i, "body"]),
                                     f"object {name!r} is a runtime object (its pose comes from the env): it cannot "
                                     "also be bound to a body"))
        shape = obj.get("shape")
        if shape is not None and shape.get("type") == "mesh" and "mesh" not in shape:
            out.append(TemplateError(format_path(["objects", i, "shape", "mesh"]),
                                     "missing required key (shape type 'mesh' needs a mesh name)"))
    # Tree: known parents, no cycles.
    parent_of = {}
    for i, obj in enumerate(objects):
        parent = obj.get("parent")
        if parent is None:
            continue
        if parent == obj["name"]:
            out.append(TemplateError(format_path(["objects", i, "parent"]), f"object {parent!r} is its own parent"))
            continue
        if parent not in first_index:
            out.append(TemplateError(format_path(["objects", i, "parent"]),
                                     f"unknown parent {parent!r} (objects: {', '.join(first_index)})"))
            continue
        parent_of.setdefault(obj["name"], (parent, i))
    reported: set[str] = set()
    for start in parent_of:
        chain = [start]
        current = start
        while current in parent_of and current not in reported:
            current = parent_of[current][0]
            if current in chain:
                cycle = chain[chain.index(current):] + [current]
                members = set(cycle)
                reported |= members
                # Report at the first object of the cycle in file order.
                i = min(parent_of[m][1] for m in members)
                out.append(TemplateError(format_path(["objects", i, "parent"]),
                                         f"cycle in object tree: {' -> '.join(cycle)}"))
                break
            chain.append(current)
        reported.update(chain)
    names = list(first_index)
    for aname, action in d["actions"].items():
        for j, wp in enumerate(action["waypoints"]):
            base = ["actions", aname, "waypoints", j]
            if wp["frame"] not in first_index:
                out.append(TemplateError(format_path(base + ["frame"]),
                                         f"unknown frame {wp['frame']!r} (objects: {', '.join(names)})"))
            _pose_problems(wp["origin"], base + ["origin"], out)
            if "tool_offset" in wp:
                _pose_problems(wp["tool_offset"], base + ["tool_offset"], out)
    successes = [(aname, a["success"]) for aname, a in d["actions"].items() if "success" in a]
    if successes:
        env = _EnvSuccess.of(d["env"])
        for aname, success in successes:
            _success_problems(env, success, ["actions", aname, "success"], out)
    return out


_WAYPOINTS_NOT_A_KEY = (f"{WAYPOINTS!r} is a condition of its own, not a task_state key: write the string "
                        f"{_short(WAYPOINTS)} (in an 'all' list to combine it)")


class _EnvSuccess:
    """What a template's env says about success: whether it takes a template's, and its task_state keys."""

    def __init__(self, name: str, problem: str | None, keys: Mapping[str, Any]):
        self.name, self.problem, self.keys = name, problem, dict(keys)

    @classmethod
    def of(cls, name: str) -> "_EnvSuccess":
        """The env class registered as ``name`` (at_suite's envs, else robosuite's registry, where a user's
        own env is), read only for a template that states a success."""
        from robosuite.environments.base import REGISTERED_ENVS

        from at_suite.envs import ENVS

        env_class = ENVS.get(name) or REGISTERED_ENVS.get(name)
        if env_class is None:
            return cls(name, f"env {name!r} is not a registered environment, so a success cannot be checked "
                             f"against it (at_suite's environments: {', '.join(ENVS)})", {})
        if not getattr(env_class, "TEMPLATE_SUCCESS", False):
            return cls(name, f"env {name!r} does not take a template's success (its own stays); "
                             "leave 'success' out", {})
        return cls(name, None, getattr(env_class, "TASK_STATE_KEYS", {}))

    def listing(self) -> str:
        return f"{self.name}'s task_state keys: {', '.join(self.keys) or '(none)'}"


def _success_problems(env: _EnvSuccess, success: Any, path: list, out: list[TemplateError]) -> None:
    """Problems of one action's ``success`` (after the schema): the env takes none, an unknown key, an
    impossible range, a hold without a condition."""
    if env.problem is not None:
        out.append(TemplateError(format_path(path), env.problem))
        return
    if isinstance(success, dict) and set(success) == {"hold"}:
        out.append(TemplateError(format_path(path), f"no condition besides 'hold': give {_short(WAYPOINTS)}, "
                                                    "task_state ranges, 'all' or 'any'"))
        return
    _condition_problems(env, success, path, out)


def _condition_problems(env: _EnvSuccess, condition: Any, path: list, out: list[TemplateError]) -> None:
    if not isinstance(condition, dict):  # "waypoints"
        return
    for key, value in condition.items():
        if key == "hold":
            continue
        if key in ("all", "any"):
            for i, c in enumerate(value):
                _condition_problems(env, c, path + [key, i], out)
            continue
        where = path + [key]
        if key == WAYPOINTS:
            out.append(TemplateError(format_path(where), _WAYPOINTS_NOT_A_KEY))
            continue
        if key not in env.keys:
            out.append(TemplateError(format_path(where), f"unknown task_state key {key!r}; {env.listing()}"))
            continue
        declared = env.keys[key]
        low, high = getattr(declared, "low", None), getattr(declared, "high", None)
        for bound in ("min", "max"):
            v = value.get(bound)
            if v is not None and ((low is not None and v < low) or (high is not None and v > high)):
                out.append(TemplateError(format_path(where + [bound]),
                                         f"{_number(v)} is outside {key}'s range {declared.bounds} ({env.name})"))
        if "min" in value and "max" in value and value["min"] > value["max"]:
            out.append(TemplateError(format_path(where + ["max"]), f"max {_number(value['max'])} is below min "
                                                                   f"{_number(value['min'])}: no value is in this range"))


# --------------------------------------------------------------------------------------------
# Building and dumping
# --------------------------------------------------------------------------------------------

def _pose(d: dict) -> Pose:
    return Pose(tuple(d["xyz"]), quat=tuple(d["quat"]) if "quat" in d else None,
                rpy=tuple(d["rpy"]) if "rpy" in d else None)


def _tol(d: dict | None) -> ToleranceSpec | None:
    if d is None:
        return None
    return ToleranceSpec(d.get("position"), d.get("orientation"), d.get("gripper"))


def _defaults_tol(d: dict | None) -> ToleranceSpec | None:
    return None if d is None else _tol(d.get("tolerance"))


def _condition(c: Any) -> Condition:
    """A condition as written (after validation): one entry is itself, several are all of them, and an
    'all' / 'any' of one condition is that condition."""
    if c == WAYPOINTS:
        return WaypointsReached()
    parts: list[Condition] = []
    for key, value in c.items():
        if key == "hold":
            continue
        if key in ("all", "any"):
            inner = tuple(_condition(x) for x in value)
            parts.append(inner[0] if len(inner) == 1 else (AllOf if key == "all" else AnyOf)(inner))
        else:
            parts.append(InRange(key, value.get("min"), value.get("max")))
    return parts[0] if len(parts) == 1 else AllOf(tuple(parts))


def _success(s: Any) -> Success | None:
    if s is None:
        return None
    hold = s.get("hold", LATCHED) if isinstance(s, dict) else LATCHED
    return Success(_condition(s), hold)


def _build(d: dict, source: str | None) -> AffordanceTemplate:
    objects = tuple(
        TemplateObject(name=o["name"], parent=o.get("parent"), shape=o.get("shape"), runtime=True)
        if o["origin"] == RUNTIME else
        TemplateObject(name=o["name"], parent=o.get("parent"), origin=_pose(o["origin"]), shape=o.get("shape"),
                       body=o.get("body"), track=o.get("track", False))
        for o in d["objects"])
    actions = []
    for aname, a in d["actions"].items():
        wps = tuple(
            Waypoint(frame=w["frame"], origin=_pose(w["origin"]), gripper=w["gripper"],
                     tolerance=_tol(w.get("tolerance")),
                     tool_offset=_pose(w["tool_offset"]) if "tool_offset" in w else None,
                     label=w.get("label"))
            for w in a["waypoints"])
        actions.append(Action(name=aname, waypoints_spec=wps, description=a.get("description", ""),
                              default_tolerance=_defaults_tol(a.get("defaults")), success=_success(a.get("success"))))
    return AffordanceTemplate(
        name=d["name"], env=d["env"], anchor=d["anchor"], objects=objects, actions=tuple(actions),
        description=d.get("description", ""), default_tolerance=_defaults_tol(d.get("defaults")),
        format_version=int(d["format_version"]), source=source)


def _dump_pose(p: Pose) -> dict:
    out: dict[str, Any] = {"xyz": list(p.xyz)}
    if p.rpy is not None:
        out["rpy"] = list(p.rpy)
    else:
        out["quat"] = list(p.quat)
    return out


def _dump_tol(t: ToleranceSpec) -> dict:
    return {k: getattr(t, k) for k in ("position", "orientation", "gripper") if getattr(t, k) is not None}


def _dump_condition(c: Condition) -> str | dict:
    if isinstance(c, WaypointsReached):
        return WAYPOINTS
    if isinstance(c, InRange):
        return {c.key: {k: getattr(c, k) for k in ("min", "max") if getattr(c, k) is not None}}
    return {"all" if isinstance(c, AllOf) else "any": [_dump_condition(x) for x in c.conditions]}


def dump_success(success: Success) -> str | dict:
    """A :class:`~at_suite.templates.success.Success` as a template writes it (``hold`` left out when it is
    the default)."""
    c = _dump_condition(success.condition)
    if success.hold == HOLDS[0]:
        return c
    return {**(c if isinstance(c, dict) else {"all": [c]}), "hold": success.hold}


def dump(template: AffordanceTemplate) -> dict:
    """The template as a JSON-serialisable dict; ``load(dump(t)) == t``.

    Optional keys that hold their default (empty description, no parent, ...) are left out.
    """
    t = load(template)
    out: dict[str, Any] = {"format_version": t.format_version, "name": t.name}
    if t.description:
        out["description"] = t.description
    out["env"] = t.env
    out["anchor"] = t.anchor
    if t.default_tolerance is not None:
        out["defaults"] = {"tolerance": _dump_tol(t.default_tolerance)}
    objs = []
    for o in t.objects:
        od: dict[str, Any] = {"name": o.name}
        if o.parent is not None:
            od["parent"] = o.parent
        od["origin"] = RUNTIME if o.runtime else _dump_pose(o.origin)
        if o.shape is not None:
            od["shape"] = {k: (list(v) if isinstance(v, tuple) else v) for k, v in o.shape.items()}
        if o.body is not None:
            od["body"] = o.body
        if o.track:
            od["track"] = True
        objs.append(od)
    out["objects"] = objs
    actions: dict[str, Any] = {}
    for a in t.actions:
        ad: dict[str, Any] = {}
        if a.description:
            ad["description"] = a.description
        if a.default_tolerance is not None:
            ad["defaults"] = {"tolerance": _dump_tol(a.default_tolerance)}
        wps = []
        for w in a.waypoints_spec:
            wd: dict[str, Any] = {}
            if w.label is not None:
                wd["label"] = w.label
            wd["frame"] = w.frame
            wd["origin"] = _dump_pose(w.origin)
            if w.tool_offset is not None:
                wd["tool_offset"] = _dump_pose(w.tool_offset)
            wd["gripper"] = w.gripper
            if w.tolerance is not None:
                wd["tolerance"] = _dump_tol(w.tolerance)
            wps.append(wd)
        ad["waypoints"] = wps
        if a.success is not None:
            ad["success"] = dump_success(a.success)
        actions[a.name] = ad
    out["actions"] = actions
    problems, _ = _check(out)  # a template built in Python was never validated: its dump must load
    if problems:
        raise TemplateValidationError(problems, source=t.source)
    return out


def dumps(template: AffordanceTemplate, indent: int | None = 2) -> str:
    """:func:`dump` as JSON text (arrays of numbers kept on one line)."""
    if indent is None:
        return json.dumps(dump(template), allow_nan=False) + "\n"
    return format_json(dump(template), indent) + "\n"


def format_json(value: Any, indent: int = 2, _level: int = 0) -> str:
    """Indented JSON with flat arrays of scalars on one line (``"xyz": [0.1, 0.0, 0.2]``)."""
    pad = " " * (indent * (_level + 1))
    end = " " * (indent * _level)
    if isinstance(value, dict):
        if not value:
            return "{}"
        items = [f"{pad}{json.dumps(k)}: {format_json(v, indent, _level + 1)}" for k, v in value.items()]
        return "{\n" + ",\n".join(items) + "\n" + end + "}"
    if isinstance(value, (list, tuple)):
        if all(not isinstance(v, (dict, list, tuple)) for v in value):
            return "[" + ", ".join(json.dumps(v, allow_nan=False) for v in value) + "]"
        items = [pad + format_json(v, indent, _level + 1) for v in value]
        return "[\n" + ",\n".join(items) + "\n" + end + "]"
    return json.dumps(value, allow_nan=False)
