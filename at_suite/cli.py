"""``at-suite`` command line.

Each subcommand is one ``_register_<name>(subparsers)`` function that adds its parser and sets
``func`` to a ``cmd_<name>(args) -> int`` handler; add new ones to :data:`COMMANDS`.

Errors the user can fix end in one place, :func:`main`: a bad argument value is argparse's (the
``type=`` checkers below), anything at_suite raises on purpose (:class:`~at_suite.errors.ATSuiteError`)
and any :class:`OSError` become one ``at-suite COMMAND: ...`` line on stderr and exit status 2; Ctrl-C
exits 130. Output paths (``--json``, ``--video``, ``--out``) are checked before any work starts.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Callable, Sequence
from typing import Any
from pathlib import Path

__all__ = ["main", "build_parser", "COMMANDS", "cmd_validate", "cmd_show", "cmd_run", "cmd_evaluate"]

EXIT_OK = 0
EXIT_INVALID = 2
EXIT_INTERRUPTED = 130


class _Parser(argparse.ArgumentParser):
    """An argument parser whose usage errors are one line: ``at-suite run: argument --seed: ...``."""

    def error(self, message: str):
        self.exit(EXIT_INVALID, f"{self.prog}: {message} (see {self.prog} --help)\n")


def _int_at_least(minimum: int, kind: str) -> Callable[[str], int]:
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"must be >= {minimum}, got {value}")
        return value
    parse.__name__ = kind  # argparse names the type in some messages
    return parse


#: ``type=`` of integer options that count something (``--episodes``, ``--horizon``, ``--steps``).
positive_int = _int_at_least(1, "positive_int")
#: ``type=`` of integer options that may be 0 (``--seed``).
non_negative_int = _int_at_least(0, "non_negative_int")


#: Env arguments that have their own option (or come from the template), refused in ``--env-kwarg``.
_OWN_OPTION_KWARGS = {"template": "TEMPLATE / --template", "action": "--action", "horizon": "--horizon",
                      "robots": "--robot", "render_mode": "--video"}


def env_kwarg(text: str) -> tuple[str, Any]:
    """``type=`` of ``--env-kwarg KEY=VALUE``: the value is read as YAML (``3``, ``0.79``, ``null``,
    ``[0.1, 0.2]``, ``false``; anything else stays a string)."""
    import yaml

    key, sep, value = text.partition("=")
    key = key.strip()
    if not sep or not key.isidentifier():
        raise argparse.ArgumentTypeError(f"expected KEY=VALUE with KEY an argument name, got {text!r}")
    if key in _OWN_OPTION_KWARGS:
        raise argparse.ArgumentTypeError(f"{key}: give it with {_OWN_OPTION_KWARGS[key]}")
    try:
        parsed = yaml.safe_load(value) if value.strip() else value
    except yaml.YAMLError:
        parsed = value
    return key, parsed


def fraction(text: str) -> float:
    """``type=`` of options that are a fraction: a number from 0 to 1."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number from 0 to 1, got {text!r}") from None
    if not 0.0 <= value <= 1.0:  # also refuses nan
        raise argparse.ArgumentTypeError(f"expected a number from 0 to 1, got {text!r}")
    return value


def non_empty_path(text: str) -> str:
    """``type=`` of file and directory options: an empty string is an error, not "no file"."""
    if text == "":
        raise argparse.ArgumentTypeError("empty path")
    return text


def _fmt_vec(values, digits: int = 3) -> str:
    return "[" + ", ".join(f"{(0.0 if abs(v) < 0.5 * 10 ** -digits else v):.{digits}f}" for v in values) + "]"


def _problem_lines(err) -> list[str]:
    errors = getattr(err, "errors", None) or [err]
    return [str(e) for e in errors]


def _prefixed(prefix: str, lines: list[str]) -> list[str]:
    """``prefix: line`` for each line that does not name ``prefix`` already (``no such file: x.json``)."""
    return [line if prefix in line else f"{prefix}: {line}" for line in lines]


# ------------------------------------------------------------------------------------------ validate

def _register_validate(sub) -> None:
    p = sub.add_parser("validate", help="check affordance template files",
                       description="Check affordance template files. Prints 'FILE: OK' or one "
                                   "'FILE: path: problem' line per problem; exit status 2 if any is invalid.")
    p.add_argument("files", nargs="+", metavar="FILE", type=non_empty_path,
                   help="template .json file (or builtin template name)")
    p.add_argument("--reach", action="store_true",
                   help="also solve inverse kinematics for every waypoint of every action over placements drawn "
                        "from the env's randomisation (reset(seed=S + i)) and print, per waypoint, the fraction "
                        "reachable within the joint limits and the smallest joint-limit margin; exit status 2 if "
                        "a waypoint is unreachable in more than --max-unreachable of them")
    p.add_argument("--samples", type=positive_int, metavar="N", help="placements with --reach (default 20)")
    p.add_argument("--seed", type=non_negative_int, metavar="S",
                   help="with --reach: the reset seed of the first placement (default 0)")
    p.add_argument("--max-unreachable", type=fraction, metavar="F",
                   help="with --reach: the fraction of placements (0 to 1) in which a waypoint may be unreachable "
                        "(default 0.1)")
    p.add_argument("--json", metavar="FILE", type=non_empty_path, help="with --reach: write the reports as JSON")
    p.set_defaults(func=cmd_validate)


#: ``validate`` options that only --reach takes.
_REACH_OPTIONS = ("samples", "seed", "max_unreachable", "json")


def cmd_validate(args: argparse.Namespace) -> int:
    from at_suite.templates import TemplateError, list_templates, load

    reach = getattr(args, "reach", False)
    if not reach:
        given = [o for o in _REACH_OPTIONS if getattr(args, o, None) is not None]
        if given:
            raise _UsageError(f"--{given[0].replace('_', '-')}: needs --reach")
    elif args.json is not None:
        from at_suite.outputs import check_writable

        check_writable(args.json, "--json")
    reports = []
    rc = EXIT_OK
    builtins = set(list_templates())
    for name in args.files:
        path = Path(name)
        if path.is_file():
            target = path
        elif path.is_dir():
            print(f"{name}: is a directory, not a template file")
            rc = EXIT_INVALID
            continue
        elif path.exists():
            print(f"{name}: not a regular file")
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
            if reach:
                rc = max(rc, _validate_reach(name, target, args, reports))
    if reach and args.json is not None:
        from at_suite.outputs import write_json_atomic

        write_json_atomic(args.json, {"reach": reports})
        print(f"wrote {args.json}")
    return rc


def _validate_reach(name: str, target, args: argparse.Namespace, reports: list) -> int:
    """``validate --reach`` of one valid template: its table, its report appended to ``reports``."""
    from at_suite.authoring import reach
    from at_suite.errors import ATSuiteError

    options = {k: v for k, v in (("samples", args.samples), ("seed", args.seed),
                                  ("max_unreachable", args.max_unreachable)) if v is not None}
    try:
        report = reach.check_reach(target, progress=True, **options)
    except ATSuiteError as e:  # an env without template waypoints, a template its env refuses
        for line in _problem_lines(e):
            print(f"{name}: reach: {line}")
        return EXIT_INVALID
    lines = reach.format_report(report)
    print(f"{name}: {lines[0]}")
    print("\n".join(lines[1:-1]))
    print(f"{name}: {lines[-1]}")
    reports.append({"file": name, **report.to_dict()})
    return EXIT_OK if report.ok else EXIT_INVALID


# ------------------------------------------------------------------------------------------ show

def _register_show(sub) -> None:
    p = sub.add_parser("show", help="print a template (objects, resolved waypoints) or an env's scene frames",
                       description="Print a template's objects (tree, xyz, rpy in degrees) and each action's "
                                   "waypoints resolved in the template root frame; or, with --scene ENV, the "
                                   "frames of an arm env's scene at reset: the controlled end-effector site and "
                                   "its axes, the bodies a template may anchor to and the task objects' sites, "
                                   "each in the robot base frame and the world frame.")
    p.add_argument("template", metavar="FILE_OR_NAME", type=non_empty_path, nargs="?",
                   help="template .json file or builtin template name (not with --scene)")
    p.add_argument("--scene", metavar="ENV", help="list the scene frames of arm env ENV (BallValve, WaypointDoor, "
                                                  "WaypointReach, SequentialReach, Push) after a reset with --seed")
    p.add_argument("--json", metavar="FILE", nargs="?", const="-", type=non_empty_path,
                   help="the normalised template, or with --scene the scene frames, as JSON: to FILE, or to "
                        "stdout when no FILE is given")
    p.add_argument("--seed", type=non_negative_int, default=0, help="with --scene: the reset's seed (default 0)")
    p.add_argument("--robot", help="with --scene: the robot arm (default: the env's)")
    p.add_argument("--png", metavar="FILE", type=non_empty_path,
                   help="with --scene: write a rendered frame (PNG) with the end-effector's and each anchor's "
                        "axes drawn (x red, y green, z blue)")
    p.add_argument("--camera", default="sideview", help="with --scene --png: the camera (default sideview)")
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


def _fmt_binding(o) -> str:
    """An object's body binding as ``show`` prints it: ``  body B (tracked)`` / ``  body B (placed at reset)``."""
    if o.body is None:
        return ""
    return f"  body {o.body} ({'tracked' if o.track else 'placed at reset'})"


def _fmt_success(success) -> str:
    """An action's success as the template writes it (JSON), or ``env default`` when it states none."""
    import json

    from at_suite.templates.loader import dump_success

    if success is None:
        return "env default"
    return json.dumps(dump_success(success))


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
            pose = ("runtime (posed by the env; shown at its parent)" if o.runtime else
                    f"xyz {_fmt_vec(o.origin.xyz)}  rpy {_fmt_vec(rpy, 1)} deg")
            lines.append(f"{'  ' * (depth + 1)}{o.name}  {pose}{shape}{_fmt_binding(o)}")
            walk(o.name, depth + 1)

    walk(None, 0)
    lines.append("actions:")
    for a in t.actions:
        lines.append(f"  {a.name}" + (f": {a.description}" if a.description else ""))
        lines.append(f"    success: {_fmt_success(a.success)}")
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

    if args.template is None and args.scene is None and args.json not in (None, "-"):
        args.template, args.json = args.json, "-"  # ``show --json NAME``: NAME is the template
    if args.scene is not None:
        if args.template is not None:
            raise _UsageError(f"--scene: takes no template (got {args.template!r})")
        return _show_scene(args)
    if args.template is None:
        raise _UsageError("FILE_OR_NAME: a template is required (or --scene ENV)")
    for option in ("png", "robot"):
        if getattr(args, option) is not None:
            raise _UsageError(f"--{option}: only with --scene")
    try:
        t = load(args.template)
    except TemplateError as e:
        for line in _prefixed(args.template, _problem_lines(e)):
            print(line, file=sys.stderr)
        return EXIT_INVALID
    if args.json == "-":
        sys.stdout.write(dumps(t))
    elif args.json is not None:
        from at_suite.outputs import check_writable

        check_writable(args.json, "--json").parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(dumps(t), encoding="utf-8")
        print(f"wrote {args.json}")
    else:
        print("\n".join(render_template(t)))
    return EXIT_OK


def _show_scene(args: argparse.Namespace) -> int:
    """``at-suite show --scene ENV``: the scene frames as text, JSON or a picture."""
    import json

    from at_suite.authoring import scene
    from at_suite.errors import ConfigError
    from at_suite.outputs import check_writable, write_json_atomic

    if args.json not in (None, "-"):
        check_writable(args.json, "--json")
    if args.png is not None:
        check_writable(args.png, "--png", suffixes=(".png",))
        if args.json not in (None, "-") and Path(args.json).resolve() == Path(args.png).resolve():
            raise _UsageError(f"--png: {args.png} is also the --json file; give each its own path")
    try:
        env = scene.make_scene_env(args.scene, seed=args.seed, robot=args.robot, render=args.png is not None)
    except ConfigError as e:  # "env: ...", named as the option
        if e.field == "env":
            raise _UsageError(f"--scene: {e.detail}") from None
        raise
    try:
        frames = scene.scene_frames(env, args.seed)
        image = scene.render_scene(env, frames, camera=args.camera) if args.png is not None else None
    finally:
        env.close()
    if args.json == "-":
        print(json.dumps(frames.to_dict(), indent=2))
    else:
        print("\n".join(scene.render_lines(frames)))
    if args.json not in (None, "-"):
        write_json_atomic(args.json, frames.to_dict())
        print(f"wrote {args.json}")
    if image is not None:
        scene.write_png(args.png, image)
        print(f"wrote {args.png}")
    return EXIT_OK


# ------------------------------------------------------------------------------------------ run / evaluate

class _UsageError(Exception):
    """A bad command-line argument: printed as one line, exit status 2."""


#: File names ``--video`` writes (imageio picks the ffmpeg format by the name).
VIDEO_SUFFIXES = (".mp4",)


def _add_execution_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--episodes", type=positive_int, default=20, help="number of episodes (default 20)")
    p.add_argument("--seed", type=non_negative_int, default=0,
                   help="seed of the first episode (>= 0); episode i uses seed + i")
    p.add_argument("--json", metavar="FILE", type=non_empty_path,
                   help="write the results as JSON (also the finished episodes after Ctrl-C, marked interrupted)")
    p.add_argument("--video", metavar="FILE", type=non_empty_path,
                   help="write an MP4 (.mp4) of the first episode(s), rendered offscreen")
    p.add_argument("--video-episodes", type=positive_int, default=1, metavar="N",
                   help="episodes recorded with --video (default 1)")
    p.add_argument("--horizon", type=positive_int, help="episode length in steps (default: the env's)")
    p.add_argument("--robot", help="robot arm of an arm env, e.g. Panda, UR5e (default: the env's)")
    p.add_argument("--env-kwarg", dest="env_kwargs", type=env_kwarg, action="append", default=[],
                   metavar="KEY=VALUE",
                   help="an argument of the env, repeatable, the value read as YAML: e.g. --env-kwarg n_waypoints=1 "
                        "--env-kwarg orientation_tolerance=null (a model's observation arguments are its own)")
    p.add_argument("--quiet", action="store_true", help="no progress bar and no per-episode lines")
    p.add_argument("--workers", type=positive_int, metavar="N",
                   help="processes that run the episodes at once (default: the number of cores; an evaluation "
                        "shorter than about 10 s runs in one); the results are those of --workers 1, each episode "
                        "depending on its seed alone")


def _register_run(sub) -> None:
    p = sub.add_parser("run", help="execute a template action with a policy",
                       description="Execute one action of an affordance template for N randomised episodes and "
                                   "print per-waypoint progress and a summary.")
    p.add_argument("template", metavar="TEMPLATE", type=non_empty_path, help="template .json file or builtin name")
    p.add_argument("--action", help="action name (default: the template's first action)")
    p.add_argument("--policy", default="agent", type=non_empty_path,
                   help="'agent' (the env's best measured shipped model, default; the waypoint envs': 'rl-push'), "
                        "a named policy of the template's env ('servo', "
                        "the scripted baseline, for the waypoint envs; 'scripted' or 'random' for Push, seeded per "
                        "episode with its seed), a shipped model by how it learned ('rl', 'rl-paper', 'rl-push', "
                        "'clone') or a model path (weights and JSON only are read from it, nothing is unpickled)")
    _add_execution_args(p)
    p.set_defaults(func=cmd_run)


def _register_evaluate(sub) -> None:
    p = sub.add_parser("evaluate", help="evaluate a trained model on an environment",
                       description="Evaluate a saved model (the seed paper's protocol plus success rate, final "
                                   "errors, waypoints reached, steps, wall time; for Push: pushes to success, "
                                   "invalid-action rate, final distance, control steps per push).")
    p.add_argument("--model", required=True, type=non_empty_path,
                   help="model .zip (or a run directory, or a push model's JSON), 'agent' (the env's best "
                        "measured shipped model), a shipped model by how it learned ('rl', 'rl-paper', 'rl-push', "
                        "'clone'), or a named policy of the env: 'servo' for the "
                        "waypoint envs, 'scripted' or 'random' (seeded per episode with its seed) for Push "
                        "(weights and JSON only "
                        "are read from a model, nothing is unpickled)")
    p.add_argument("--env", required=True, help="registered environment name")
    p.add_argument("--template", type=non_empty_path, help="template .json file or builtin name (default: the env's)")
    p.add_argument("--action", help="action name (default: the template's first action)")
    _add_execution_args(p)
    p.set_defaults(func=cmd_evaluate)


def _summary_line(result, policy_name: str) -> str:
    """Success and return, then the env's summary metrics when it has some (each as its
    ``metric_formats`` says), else the waypoint errors."""
    import numpy as np

    from at_suite.agents.evaluation import format_metrics

    d = result.to_dict()
    n_success = sum(e.success for e in result.episodes)
    task = f" {result.template or ''}:{result.action or ''}" if result.template or result.action else ""
    head = (f"{result.env}{task} policy={policy_name}: "
            f"success {d['success_rate']:.0%} ({n_success}/{d['episodes']}), return {d['return_mean']:.1f} "
            f"+- {d['return_std']:.1f}, ")
    metrics = result.metric_summary()
    if metrics:
        return head + format_metrics(metrics, result.metric_formats)
    return (head + f"waypoints {d['waypoints_reached_mean']:.1f}, "
            f"final position error {1000 * d['final_position_error_median']:.1f} mm, "
            f"orientation {np.degrees(d['final_orientation_error_median']):.1f} deg")


def _execute(env_name: str, template, action: str | None, policy_spec: str, args: argparse.Namespace) -> int:
    import time

    from at_suite.agents.evaluation import (EVAL_WALL_TIME_KEY, WORKERS_KEY, EvaluationInterrupted, evaluate,
                                            format_metrics)
    from at_suite.agents.parallel import EvaluationSpec, default_workers
    from at_suite.agents.policies import model_record
    from at_suite.agents.pushes import describe_pushes
    from at_suite.envs import EnvConfigError
    from at_suite.outputs import check_writable, write_json_atomic

    if args.json is not None:  # before any episode: a bad path must not cost the run
        check_writable(args.json, "--json")
    if args.video is not None:
        check_writable(args.video, "--video", suffixes=VIDEO_SUFFIXES)
        if args.json is not None and Path(args.json).resolve() == Path(args.video).resolve():
            raise _UsageError(f"--video: {args.video} is also the --json file; give each its own path")
    workers = getattr(args, "workers", None) or default_workers()
    env_kwargs = dict(getattr(args, "env_kwargs", None) or ())
    spec = EvaluationSpec.for_task(env_name, template, action, policy_spec, horizon=args.horizon, robot=args.robot,
                                   env_kwargs=env_kwargs, imports=tuple(getattr(args, "imports", ())))
    for key, value in env_kwargs.items():
        if spec.env_kwargs[key] != value:  # the model's observation layout wins; say so rather than ignore it
            raise _UsageError(f"--env-kwarg {key}: {policy_spec} needs {key}={spec.env_kwargs[key]!r}")
    try:
        env = spec.make_env(render_mode="rgb_array" if args.video else None)
    except EnvConfigError as e:
        if e.field in env_kwargs:  # the user's --env-kwarg, named as the option
            raise _UsageError(f"--env-kwarg {e}") from None
        raise
    rc = EXIT_OK
    try:
        policy, policy_name = spec.episode_policies(env, seed=args.seed)
        model = model_record(policy_spec, env_name)
        if model is not None and not args.quiet:
            print(f"{policy_name}: {model['path']} (learning: {model['learning'] or 'not recorded'}, "
                  f"sha256 {model['sha256'][:12]})")
        formats = getattr(env.unwrapped.robosuite_env, "metric_formats", {})
        report = getattr(env.unwrapped.robosuite_env, "success_report", None)
        success = report() if report is not None else {"source": "env"}  # the template's, or the env's default
        from tqdm.auto import tqdm

        def report(i: int, ep) -> None:
            if args.quiet:
                return
            status = "success" if ep.success else "FAIL"
            m = ep.task_metrics
            progress = (format_metrics(m, formats) if m else
                        f"{ep.waypoints_reached}/{ep.n_waypoints} waypoints, {ep.steps} steps")
            if ep.policy_record.get("pushes"):  # rl-push: where the servo was stuck, and the push it added
                progress += ", " + describe_pushes(ep.policy_record["pushes"])
            tqdm.write(f"episode {i + 1}/{args.episodes} (seed {ep.seed}): {status}, return {ep.episode_return:.1f}, "
                       f"{progress}")
            for k, step in enumerate(ep.reached_at):
                label = ep.waypoint_labels[k] if k < len(ep.waypoint_labels) else f"#{k}"
                tqdm.write(f"    waypoint {k} {label!r} reached at step {step}")

        started = time.perf_counter()
        try:
            result = evaluate(env, policy, episodes=args.episodes, seed=args.seed, policy_name=policy_name,
                              progress=not args.quiet, video=args.video, video_episodes=args.video_episodes,
                              on_episode=report, workers=workers, spec=spec)
        except EvaluationInterrupted as e:  # Ctrl-C: the finished episodes are still written
            result, rc = e.result, EXIT_INTERRUPTED
            print(f"at-suite {args.command}: interrupted after {len(result.episodes)}/{args.episodes} episodes",
                  file=sys.stderr)
    finally:
        env.close()
    elapsed = time.perf_counter() - started
    if not result.episodes:
        return rc
    print(_summary_line(result, policy_name))
    if args.json:
        record = result.to_dict()
        head = {k: record[k] for k in ("env", "template", "action")}
        timing = {WORKERS_KEY: result.workers, EVAL_WALL_TIME_KEY: elapsed}
        write_json_atomic(args.json, {**head, "success": success, "model": model, **timing, **record})
        print(f"wrote {args.json}")
    if args.video:
        if len(result.episodes) >= min(args.video_episodes, args.episodes):
            print(f"wrote {args.video}")
        else:  # evaluate() keeps a video only once its last episode has ended
            print(f"at-suite {args.command}: no video written (interrupted before its "
                  f"{min(args.video_episodes, args.episodes)} episode(s) ended)", file=sys.stderr)
    return rc


def cmd_run(args: argparse.Namespace) -> int:
    """``at-suite run TEMPLATE``: the env comes from the template."""
    from at_suite.templates import load

    template = load(args.template)
    if args.action is not None:
        template.action(args.action)
    return _execute(template.env, template, args.action, args.policy, args)


def cmd_evaluate(args: argparse.Namespace) -> int:
    """``at-suite evaluate --model M --env E``."""
    from at_suite.envs import EnvConfigError, env_class
    from at_suite.templates import load

    try:
        cls = env_class(args.env)
    except EnvConfigError as e:  # "env: unknown environment ...", named as the option
        raise _UsageError(f"--{e}") from None
    template = None
    if args.template is not None:
        template = load(args.template)
        if template.env != args.env:
            raise _UsageError(f"--template: '{template.name}' is written for env '{template.env}', not '{args.env}'")
        if args.action is not None:
            template.action(args.action)
    elif args.action is not None:
        default = cls.DEFAULT_TEMPLATE
        if default is None:
            raise _UsageError(f"--action: {args.env} takes no template")
        template = load(default)
        template.action(args.action)
    return _execute(args.env, template, args.action, args.model, args)


# ------------------------------------------------------------------------------------------ train / plot

def _register_train(sub) -> None:
    p = sub.add_parser("train", help="train a waypoint agent (stable-baselines3) from a config file",
                       description="Train an agent from a YAML/JSON config (see configs/). Writes models, "
                                   "checkpoints, evaluations, Monitor CSVs, TensorBoard logs and run.json to the "
                                   "run directory. Ctrl-C saves a usable final_model.zip and exits 130.")
    p.add_argument("--config", metavar="FILE", type=non_empty_path,
                   help="training config (YAML/JSON); optional with --resume")
    p.add_argument("--steps", type=positive_int, metavar="N", help="total training steps (overrides total_steps)")
    p.add_argument("--seed", type=non_negative_int, metavar="S", help="seed (overrides the config's)")
    p.add_argument("--out", metavar="DIR", type=non_empty_path,
                   help="run directory (default runs/<config-stem>-<timestamp>; with --resume, the resumed run's "
                        "directory)")
    p.add_argument("--resume", metavar="DIR", type=non_empty_path,
                   help="continue the run in DIR from its latest model and replay buffer (both are unpickled, "
                        "which can run code: resume only runs you trust); the config may change only total_steps, "
                        "eval.every_steps, checkpoint_every_steps and overlap")
    p.add_argument("--restart", action="store_true",
                   help="discard the run already in --out DIR (records, models, checkpoints, logs) and start "
                        "afresh; without --config, with that run's config.json")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_train)


def cmd_train(args: argparse.Namespace) -> int:
    """``at-suite train --config FILE``."""
    import json
    import time

    from at_suite.agents.config import load_config
    from at_suite.agents.evaluation import format_metrics, task_summary
    from at_suite.agents.training import train
    from at_suite.envs import env_class
    from at_suite.outputs import check_dir_writable

    if args.resume is not None and not Path(args.resume).is_dir():
        what = "not a directory" if Path(args.resume).exists() else "no such directory"
        raise _UsageError(f"--resume: {args.resume}: {what}")
    if args.restart and (args.resume is not None or args.out is None):
        raise _UsageError("--restart: needs --out DIR and no --resume (it discards the run in DIR)")
    if args.config is None:
        if args.resume is None and not args.restart:
            raise _UsageError("--config: required (unless --resume DIR is given)")
        source = "--resume" if args.resume is not None else "--out"
        base = Path(args.resume if args.resume is not None else args.out)
        cfg_file = base / "config.json"
        if not cfg_file.is_file():
            raise _UsageError(f"{source}: {base} has no config.json; pass --config")
        config = load_config(cfg_file)
    else:
        config = load_config(args.config)
    if args.out is not None:
        out = Path(args.out)
    elif args.resume is not None:
        out = Path(args.resume)
    else:
        stem = Path(args.config).stem
        out = Path("runs") / f"{stem}-{time.strftime('%Y%m%d-%H%M%S')}"
    check_dir_writable(out, "--out")
    print(f"training {config.algorithm} on {config.env} -> {out}", flush=True)
    train(config, out, steps=args.steps, seed=args.seed, resume=args.resume, progress=not args.quiet,
          restart=args.restart)
    run = json.loads((out / "run.json").read_text())
    ev = run.get("final_evaluation") or run.get("last_evaluation")
    line = f"{run['steps_done']} steps in {run['wall_time']:.0f} s"
    if ev:
        line += (f"; evaluation: success {_fmt_number(ev['success_rate'], '.0%')}, "
                 f"return {_fmt_number(ev['return_mean'], '.1f')}, ")
        metrics = task_summary(ev)  # the env's summary metrics, if it has some
        line += (format_metrics(metrics, env_class(config.env).metric_formats) if metrics else
                 f"final position error {_fmt_number(ev['final_position_error_median'], '.1f', 1000)} mm")
    print(line)
    if run.get("interrupted"):
        print(f"interrupted: saved {out / 'final_model.zip'}; continue with at-suite train --resume {out}")
        return 130
    print(f"wrote {out}")
    return EXIT_OK


# ------------------------------------------------------------------------------------------ train-pushes

def _register_train_pushes(sub) -> None:
    from at_suite.agents.push_training import PushTraining
    from at_suite.agents.pushes import PushConfig

    d, dp = PushTraining(), PushConfig()
    p = sub.add_parser("train-pushes", help="train a push recovery agent: the servo, and a learned push where it gets stuck",
                       description="Explore every push from the servo's stuck states on training seeds, fit each push's "
                                   "value (its return) and write OUT/push_model.json (at_suite.agents.push_training). "
                                   "Explored chunks are kept in OUT/outcomes/: a rerun with the same settings explores "
                                   "only what is missing.")
    p.add_argument("--out", required=True, metavar="DIR", type=non_empty_path, help="run directory")
    p.add_argument("--episodes", type=positive_int, default=d.episodes, help=f"servo episodes explored (default {d.episodes})")
    p.add_argument("--first-seed", type=non_negative_int, default=d.first_seed,
                   help=f"reset seed of the first episode (default {d.first_seed}, a training range)")
    p.add_argument("--n-procs", type=positive_int, default=d.n_procs, help=f"exploring processes (default {d.n_procs})")
    p.add_argument("--chunk", type=positive_int, default=d.chunk, help=f"seeds per saved chunk (default {d.chunk})")
    p.add_argument("--directions", type=positive_int, default=dp.directions,
                   help=f"random push directions (default {dp.directions}; arm 0 is no push)")
    p.add_argument("--direction-seed", type=non_negative_int, default=dp.direction_seed, help="seed of the directions")
    p.add_argument("--scale", type=float, default=dp.scale, help=f"a push's size in action units (default {dp.scale})")
    p.add_argument("--hold", type=positive_int, default=dp.hold, help=f"steps a push lasts (default {dp.hold})")
    p.add_argument("--patience", type=non_negative_int, default=dp.patience,
                   help=f"steps after a stall without reaching the waypoint that make the servo stuck (default {dp.patience})")
    p.add_argument("--margin", type=float, default=dp.margin, help=f"rad from a joint limit (default {dp.margin})")
    p.add_argument("--stall-steps", type=positive_int, default=dp.steps, help=f"steps at a limit that make a stall (default {dp.steps})")
    p.add_argument("--members", type=positive_int, default=d.members, help=f"value networks averaged (default {d.members})")
    p.add_argument("--hidden", type=positive_int, default=d.hidden, help=f"units per hidden layer (default {d.hidden})")
    p.add_argument("--epochs", type=positive_int, default=d.epochs, help=f"full-batch fit steps (default {d.epochs})")
    p.add_argument("--env-kwarg", type=env_kwarg, action="append", default=[], metavar="KEY=VALUE")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_train_pushes)


def cmd_train_pushes(args: argparse.Namespace) -> int:
    """``at-suite train-pushes --out DIR``."""
    from at_suite.agents.push_training import PushTraining, train_pushes
    from at_suite.agents.pushes import PushConfig
    from at_suite.outputs import check_dir_writable

    check_dir_writable(args.out, "--out")
    push = PushConfig(directions=args.directions, direction_seed=args.direction_seed, scale=args.scale, hold=args.hold,
                      patience=args.patience, margin=args.margin, steps=args.stall_steps)
    training = PushTraining(push=push, episodes=args.episodes, first_seed=args.first_seed, n_procs=args.n_procs,
                            chunk=args.chunk, env_kwargs=dict(args.env_kwarg), hidden=args.hidden, members=args.members,
                            epochs=args.epochs)
    path = train_pushes(training, args.out, progress=not args.quiet)
    print(f"wrote {path}")
    return EXIT_OK


def _fmt_number(value, spec: str, scale: float = 1.0) -> str:
    """``value * scale`` formatted, or ``n/a`` for a non-finite number (or the ``null`` it is written as)."""
    return "n/a" if value is None or not math.isfinite(value) else format(scale * value, spec)


def _register_plot(sub) -> None:
    p = sub.add_parser("plot", help="plot a training run's learning curves (or a sweep's results)",
                       description="Write learning-curve PNGs of a run directory (training episode return from "
                                   "the Monitor CSVs; evaluation success rate and return; success and collision rate "
                                   "over training for a task that records collisions) to RUN_DIR/plots/; for a sweep "
                                   "directory (at-suite sweep --out DIR), bars of its evaluation cells and learning "
                                   "curves of its training trials.")
    p.add_argument("run_dir", metavar="RUN_DIR", type=non_empty_path,
                   help="run directory written by at-suite train, or a sweep directory written by at-suite sweep")
    p.set_defaults(func=cmd_plot)


def cmd_plot(args: argparse.Namespace) -> int:
    """``at-suite plot RUN_DIR``."""
    from at_suite.agents.plotting import plot_run

    for path in plot_run(args.run_dir):
        print(f"wrote {path}")
    return EXIT_OK


# ------------------------------------------------------------------------------------------ interpolate

def _register_interpolate(sub) -> None:
    p = sub.add_parser("interpolate", help="write a model whose weights lie between a base model and its fine-tune",
                       description="Write OUT, a model whose weights are (1 - ALPHA) * BASE + ALPHA * TUNED, tensor by "
                                   "tensor (weight interpolation, WiSE-FT), with a meta that records both sources "
                                   "and a manifest. BASE and TUNED must be one network (TUNED: BASE fine-tuned); "
                                   "both are read weights-only. Pick ALPHA on validation seeds: "
                                   "benchmarks/weight_interpolation.py.")
    p.add_argument("base", metavar="BASE", type=non_empty_path,
                   help="model zip or run directory (or a shipped name) of the model fine-tuned from; the shipped "
                        "waypoint base is at_suite/agents/shipped/waypoint_rl/waypoint_rl_agent.zip (the shipped "
                        "'rl' is itself an interpolation, refused)")
    p.add_argument("tuned", metavar="TUNED", type=non_empty_path,
                   help="model zip or run directory (or a shipped name) of the fine-tune")
    p.add_argument("--alpha", required=True, type=fraction, help="0: BASE's weights, 1: TUNED's")
    p.add_argument("--out", required=True, metavar="FILE", type=non_empty_path, help="the model zip to write")
    p.add_argument("--force", action="store_true", help="replace FILE if it exists")
    p.add_argument("--env", metavar="ENV",
                   help="env whose shipped models a shipped name in BASE or TUNED means (default: the waypoint envs')")
    p.set_defaults(func=cmd_interpolate)


def cmd_interpolate(args: argparse.Namespace) -> int:
    """``at-suite interpolate BASE TUNED --alpha A --out FILE``."""
    from at_suite.agents.interpolation import interpolate_models

    out = interpolate_models(args.base, args.tuned, args.alpha, args.out, env=args.env, overwrite=args.force)
    print(f"wrote {out}")
    return EXIT_OK


# ------------------------------------------------------------------------------------------ sweep

def _register_sweep(sub) -> None:
    p = sub.add_parser("sweep", help="run a sweep spec (evaluation cells, training trials) on Ray",
                       description="Run the evaluation cells (Ray tasks) and training trials (Ray Tune) of a sweep "
                                   "spec (see sweeps/*.yaml) and write each cell's record to DIR/cells/, each trial's "
                                   "run directory to DIR/trials/, and the merged DIR/sweep.json and DIR/sweep.md. "
                                   "Running it again skips finished cells and resumes unfinished trials. Exit status "
                                   "1 when a cell or trial failed (the table shows its error). Needs "
                                   "pip install 'at_suite[distributed]'.")
    p.add_argument("spec", metavar="SPEC", type=non_empty_path, help="sweep spec (YAML/JSON)")
    p.add_argument("--out", required=True, metavar="DIR", type=non_empty_path, help="the sweep's output directory")
    p.add_argument("--address", metavar="ADDR",
                   help="the Ray cluster to run on: 'auto' (the one this machine belongs to), 'ray://HOST:PORT' or "
                        "HOST:PORT (default: start Ray here on every core)")
    p.add_argument("--quiet", action="store_true", help="no progress bars and no per-cell or per-trial lines")
    p.set_defaults(func=cmd_sweep)


def cmd_sweep(args: argparse.Namespace) -> int:
    """``at-suite sweep SPEC --out DIR``."""
    from at_suite.sweeps.driver import run_sweep
    from at_suite.sweeps.spec import load_sweep

    spec = load_sweep(args.spec)  # a bad spec is one line before Ray starts
    result = run_sweep(spec, args.out, address=args.address, imports=tuple(args.imports), progress=not args.quiet)
    print(f"wrote {result.json_path}")
    print(f"wrote {result.md_path}")
    if result.failed:
        print(f"at-suite sweep: {result.failed} failed (see {result.md_path})", file=sys.stderr)
        return 1
    return EXIT_OK


def _register_record(sub) -> None:
    p = sub.add_parser("record", help="record a template action by teleoperation (needs a display)",
                       description="Open a mujoco.viewer window on arm env ENV and record waypoints in the frame of "
                                   "one object of its template, by keyboard (I/K, J/L, U/O: base x, y, z; G: "
                                   "gripper; Enter: add a waypoint); closing the window writes the template. "
                                   "Headless, record from Python: at_suite.authoring.recorder.TemplateRecorder.")
    p.add_argument("env", metavar="ENV", help="arm env with a template (BallValve, WaypointDoor, ...)")
    p.add_argument("--frame", required=True, help="the template object the waypoints are stored in")
    p.add_argument("--out", required=True, type=non_empty_path, help="the template .json file to write")
    p.add_argument("--template", type=non_empty_path, help="template file or builtin name (default: the env's)")
    p.add_argument("--action", default="recorded", help="name of the recorded action (default 'recorded')")
    p.add_argument("--step", type=float, default=0.01, help="metres per key press (default 0.01)")
    p.add_argument("--seed", type=non_negative_int, default=0, help="the reset's seed (default 0)")
    p.add_argument("--robot", help="the robot arm (default: the env's)")
    p.set_defaults(func=cmd_record)


def cmd_record(args: argparse.Namespace) -> int:
    from at_suite.authoring.recorder import RecorderError, TemplateRecorder, display_missing, teleop
    from at_suite.outputs import check_writable

    why = display_missing()
    if why is not None:  # before any env is built
        raise RecorderError(f"{why}: teleoperation needs a window; headless, record from Python with "
                            "at_suite.authoring.recorder.TemplateRecorder")
    if not (math.isfinite(args.step) and args.step > 0):
        raise _UsageError(f"--step: expected metres > 0, got {args.step}")
    check_writable(args.out, "--out")
    import robosuite

    import at_suite.envs  # noqa: F401  (registers the envs)

    kwargs = {"has_renderer": False, "has_offscreen_renderer": False, "use_camera_obs": False, "horizon": 100_000}
    if args.template is not None:
        kwargs["template"] = args.template
    if args.robot is not None:
        kwargs["robots"] = args.robot
    env = robosuite.make(args.env, **kwargs)
    env.reset(seed=args.seed)
    try:
        path = teleop(TemplateRecorder(env, args.frame, action=args.action), args.out, step=args.step)
    finally:
        env.close()
    print(f"wrote {path}" if Path(path).is_file() else "no waypoint added: nothing written")
    return EXIT_OK


# ------------------------------------------------------------------------------------------ main

#: Subcommand registration functions, in help order.
COMMANDS: list[Callable[[argparse._SubParsersAction], None]] = [
    _register_validate, _register_show, _register_run, _register_evaluate,
    _register_train, _register_train_pushes, _register_plot, _register_interpolate, _register_record, _register_sweep,
]


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="at-suite", description="Affordance templates in robosuite.")
    parser.add_argument("--import", dest="imports", action="append", default=[], metavar="FILE_OR_MODULE",
                        help="import a Python file (.py) or module before the command, e.g. one that registers "
                             "your own env (examples/drawer/drawer_task.py); it runs that code: only import what "
                             "you trust (repeatable)")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for register in COMMANDS:
        register(sub)
    return parser


def _error_lines(e: BaseException) -> list[str]:
    """What an expected error says, one line per problem, prefixed with its file when it has one (and
    the line does not name it already)."""
    if isinstance(e, OSError) and e.filename is not None:
        return [f"{e.filename}: {e.strerror or e}"]
    lines = _problem_lines(e)
    source = getattr(e, "source", None)
    return _prefixed(source, lines) if source else lines


def _import_user_code(names: Sequence[str]) -> None:
    """Import each ``--import``: a ``.py`` file by its path (as module ``at_suite_user_<stem>``), else a
    module name."""
    import importlib
    import importlib.util

    for name in names:
        try:
            if name.endswith(".py"):
                path = Path(name)
                if not path.is_file():
                    raise _UsageError(f"--import: no such file: {name}")
                module_name = f"at_suite_user_{path.stem}"  # never shadows a real module (a json.py)
                spec = importlib.util.spec_from_file_location(module_name, path)
                module = importlib.util.module_from_spec(spec)
                sys.modules[module_name] = module
                try:
                    spec.loader.exec_module(module)
                except BaseException:
                    sys.modules.pop(module_name, None)
                    raise
            else:
                importlib.import_module(name)
        except _UsageError:
            raise
        except Exception as e:  # the user's code: whatever it raised, named with its file or module
            raise _UsageError(f"--import {name}: {type(e).__name__}: {e}") from None


def main(argv: Sequence[str] | None = None) -> int:
    from at_suite.errors import ATSuiteError

    parser = build_parser()
    try:
        args = parser.parse_args(list(argv) if argv is not None else None)
    except SystemExit as e:  # --help, usage errors
        return e.code if isinstance(e.code, int) else (0 if e.code is None else EXIT_INVALID)
    if getattr(args, "func", None) is None:
        parser.print_help(sys.stderr)
        return EXIT_INVALID
    from at_suite.interrupts import stop_signals_interrupt

    try:
        _import_user_code(args.imports)
        with stop_signals_interrupt():  # SIGTERM stops a command as Ctrl-C does
            return int(args.func(args) or 0)
    except (_UsageError, ATSuiteError, OSError) as e:
        lines = _error_lines(e)
        print(f"at-suite {args.command}: {lines[0]}", file=sys.stderr)
        for line in lines[1:]:
            print(f"    {line}", file=sys.stderr)
        return EXIT_INVALID
    except KeyboardInterrupt:
        print(f"at-suite {args.command}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


if __name__ == "__main__":
    sys.exit(main())
