"""Argument helpers shared by the subcommands."""

from __future__ import annotations

import json
import sys
from dataclasses import replace
from pathlib import Path

from hilare_core.controller import CONTROLLER_FIELDS, ControllerParams
from hilare_core.disturbance import MAX_SEED, PROFILES
from hilare_core.errors import InputError, require, require_finite
from hilare_core.paths import load_waypoints
from hilare_core.presets import get_preset
from hilare_core.robot import ROBOT_FIELDS, RobotSpec
from hilare_core.simulate import DEFAULT_VELOCITY_WINDOW_S

PARAMETER_FIELDS = CONTROLLER_FIELDS + ROBOT_FIELDS


def print_json(document) -> None:
    """One JSON object on stdout."""
    sys.stdout.write(json.dumps(document) + "\n")


def apply_assignments(
    assignments: dict[str, float], robot: RobotSpec, params: ControllerParams
) -> tuple[RobotSpec, ControllerParams]:
    """robot and params with the named fields replaced; unknown names list the valid ones."""
    for name in assignments:
        require(
            name in PARAMETER_FIELDS,
            name,
            f"unknown parameter; valid names: {', '.join(PARAMETER_FIELDS)}",
        )
    robot_changes = {k: v for k, v in assignments.items() if k in ROBOT_FIELDS}
    params_changes = {k: v for k, v in assignments.items() if k in CONTROLLER_FIELDS}
    return replace(robot, **robot_changes), replace(params, **params_changes)


def parse_set_options(options: list[str]) -> dict[str, float]:
    """`NAME=VALUE` strings as a dict of floats."""
    result = {}
    for option in options:
        name, sep, value = option.partition("=")
        require(bool(sep) and bool(name), "--set", f"expects NAME=VALUE, got {option!r}")
        result[name.strip()] = require_finite(name.strip(), value)
    return result


def load_params_file(path: str) -> dict[str, float]:
    """Parameter fields from a JSON file: `{"params": {name: value}}` or a flat `{name: value}`."""
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
    except OSError as exc:
        raise InputError("--params", f"cannot read {path} ({exc.__class__.__name__})") from None
    except json.JSONDecodeError as exc:
        raise InputError("--params", f"{path} is not valid JSON ({exc.msg})") from None
    if isinstance(data, dict) and isinstance(data.get("params"), dict):
        data = data["params"]
    require(isinstance(data, dict), "--params", f"{path} must hold a JSON object of parameters")
    return {str(k): require_finite(str(k), v) for k, v in data.items()}


def add_run_arguments(parser) -> None:
    """The options that say what to run: path, start pose, parameters, velocity window."""
    source = parser.add_mutually_exclusive_group(required=True)
    source.add_argument("--preset", metavar="NAME", help="a preset path (see `hilare presets`)")
    source.add_argument("--waypoints", metavar="FILE", help="a waypoint file (.json or .csv)")
    parser.add_argument(
        "--start", nargs=3, type=float, metavar=("X", "Y", "THETA"), help="start pose [mm, mm, rad]"
    )
    parser.add_argument(
        "--params", metavar="FILE", help='JSON {"params": {name: value}} (e.g. a tuned front point)'
    )
    parser.add_argument(
        "--set", action="append", default=[], metavar="NAME=VALUE", help="set one parameter field"
    )
    parser.add_argument(
        "--velocity-window",
        type=float,
        default=DEFAULT_VELOCITY_WINDOW_S,
        metavar="S",
        help="trailing window of the measured linear velocity [s] (default 0.05)",
    )


def add_disturbance_arguments(parser, default: str) -> None:
    """--disturbance PROFILE and --seed N."""
    parser.add_argument(
        "--disturbance",
        default=default,
        metavar="PROFILE",
        help=f"{' | '.join(PROFILES)} | a JSON file of profile fields (default {default})",
    )
    parser.add_argument(
        "--seed", type=int, default=0, metavar="N", help=f"seed, 0..{MAX_SEED} (default 0)"
    )


def run_inputs(args) -> tuple:
    """(waypoints, start_pose, robot, params) from the options of `add_run_arguments`."""
    if args.preset:
        preset = get_preset(args.preset)
        waypoints, start_pose = preset.waypoints, preset.start_pose
    else:
        waypoints, start_pose = load_waypoints(args.waypoints)
    if args.start:
        start_pose = tuple(args.start)
    assignments = load_params_file(args.params) if args.params else {}
    assignments.update(parse_set_options(args.set))
    robot, params = apply_assignments(assignments, RobotSpec(), ControllerParams())
    return waypoints, start_pose, robot, params
