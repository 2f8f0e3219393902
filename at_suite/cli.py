"""``at-suite`` command line.

Each subcommand is one ``_register_<name>(subparsers)`` function that adds its parser and sets
``func`` to a ``cmd_<name>(args) -> int`` handler; add new ones to :data:`COMMANDS`.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

__all__ = ["main", "build_parser", "COMMANDS", "cmd_validate", "cmd_show"]

EXIT_OK = 0
EXIT_INVALID = 2


def _fmt_vec(values, digits: int = 3) -> str:
    return "[" + ", ".join(f"{(0.0 if abs(v) < 0.5 * 10 ** -digits else v):.{digits}f}" for v in values) + "]"


def _problem_lines(err) -> list[str]:
    errors = getattr(err, "errors", None) or [err]
    return [str(e) for e in errors]


# ------------------------------------------------------------------------------------------ validate

def _register_validate(sub) -> None:
    p = sub.add_parser("validate", help="check affordance template files",
                       description="Check affordance template files. Prints 'FILE: OK' or one "
                                   "'FILE: path: problem' line per problem; exit status 2 if any is invalid.")
    p.add_argument("files", nargs="+", metavar="FILE", help="template .json file (or builtin template name)")
    p.set_defaults(func=cmd_validate)


def cmd_validate(args: argparse.Namespace) -> int:
    from at_suite.templates import TemplateError, list_templates, load

    rc = EXIT_OK
    builtins = set(list_templates())
    for name in args.files:
        path = Path(name)
        if path.is_file():
            target = path
        elif path.exists():
            print(f"{name}: not a file")
            rc = EXIT_INVALID
            continue
        elif name in builtins:
            target = name
        else:
            print(f"{name}: no such file")
            rc = EXIT_INVALID
            continue
        try:
            load(target)
        except TemplateError as e:
            for line in _problem_lines(e):
                print(f"{name}: {line}")
            rc = EXIT_INVALID
        else:
            print(f"{name}: OK")
    return rc


# ------------------------------------------------------------------------------------------ show

def _register_show(sub) -> None:
    p = sub.add_parser("show", help="print a template: objects and resolved waypoints",
                       description="Print a template's objects (tree, xyz, rpy in degrees) and each action's "
                                   "waypoints resolved in the template root frame.")
    p.add_argument("template", metavar="FILE_OR_NAME", help="template .json file or builtin template name")
    p.add_argument("--json", action="store_true", help="print the normalised template as JSON instead")
    p.set_defaults(func=cmd_show)


def _table(rows: list[list[str]], indent: str) -> list[str]:
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    return [indent + "  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip() for r in rows]


def _fmt_tol(tol) -> str:
    parts = [f"pos {tol.position:g} m"]
    parts.append("ori -" if tol.orientation is None else f"ori {math.degrees(tol.orientation):.1f} deg")
    parts.append("grip -" if tol.gripper is None else f"grip {tol.gripper:g} m")
    return ", ".join(parts)


def _fmt_gripper(spec, opening: float) -> str:
    if isinstance(spec, str):
        return f"{spec} ({opening:.3f})"
    return f"{opening:.3f}"


def render_template(t) -> list[str]:
    """Lines that ``at-suite show`` prints for template ``t``."""
    from at_suite.geometry import pose_position, pose_quat, quat_to_rpy

    lines = [f"name: {t.name}", f"env: {t.env}", f"anchor: {t.anchor}"]
    if t.description:
        lines.append(f"description: {t.description}")
    if t.source:
        lines.append(f"source: {t.source}")
    lines.append("objects:")

    def walk(parent, depth):
        for o in t.children(parent):
            rpy = [math.degrees(a) for a in quat_to_rpy(o.origin.quat_wxyz)]
            shape = ""
            if o.shape:
                size = "x".join(f"{s:g}" for s in o.shape.get("size", ()))
                shape = f"  {o.shape.get('type')}" + (f" {size}" if size else "") + (
                    f" {o.shape['mesh']}" if o.shape.get("mesh") else "")
            lines.append(f"{'  ' * (depth + 1)}{o.name}  xyz {_fmt_vec(o.origin.xyz)}  rpy {_fmt_vec(rpy, 1)} deg"
                         f"{shape}")
            walk(o.name, depth + 1)

    walk(None, 0)
    lines.append("actions:")
    for a in t.actions:
        lines.append(f"  {a.name}" + (f": {a.description}" if a.description else ""))
        rows = [["#", "label", "frame", "xyz (root)", "rpy deg (root)", "gripper", "tolerance"]]
        for spec, wp in zip(a.waypoints_spec, a.waypoints()):
            T = wp.pose
            rpy = [math.degrees(x) for x in quat_to_rpy(pose_quat(T))]
            rows.append([str(wp.index), wp.label or "-", spec.frame, _fmt_vec(pose_position(T)), _fmt_vec(rpy, 1),
                         _fmt_gripper(spec.gripper, wp.gripper), _fmt_tol(wp.tolerance)])
        lines.extend(_table(rows, "    "))
    return lines


def cmd_show(args: argparse.Namespace) -> int:
    from at_suite.templates import TemplateError, dumps, load

    try:
        t = load(Path(args.template) if Path(args.template).is_file() else args.template)
    except TemplateError as e:
        for line in _problem_lines(e):
            print(f"{args.template}: {line}", file=sys.stderr)
        return EXIT_INVALID
    if args.json:
        sys.stdout.write(dumps(t))
    else:
        print("\n".join(render_template(t)))
    return EXIT_OK


# ------------------------------------------------------------------------------------------ main

#: Subcommand registration functions, in help order.
COMMANDS: list[Callable[[argparse._SubParsersAction], None]] = [_register_validate, _register_show]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="at-suite", description="Affordance templates in robosuite.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for register in COMMANDS:
        register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(list(argv) if argv is not None else None)
    except SystemExit as e:  # --help, usage errors
        return e.code if isinstance(e.code, int) else (0 if e.code is None else EXIT_INVALID)
    if getattr(args, "func", None) is None:
        parser.print_help(sys.stderr)
        return EXIT_INVALID
    return int(args.func(args) or 0)


if __name__ == "__main__":
    sys.exit(main())
