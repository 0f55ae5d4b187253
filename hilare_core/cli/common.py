"""Argument helpers shared by the subcommands."""

from __future__ import annotations

import json
import sys
from contextlib import contextmanager
from dataclasses import replace
from pathlib import Path

from hilare_core.controllers import CONTROLLER_NAMES
from hilare_core.disturbance import MAX_SEED, PROFILES, get_disturbance, validate_seed
from hilare_core.errors import InputError, require, require_finite
from hilare_core.logs import write_atomic
from hilare_core.metrics import path_length_mm
from hilare_core.parameters import apply_assignments, controller_assignments
from hilare_core.paths import default_start_pose, load_waypoints, waypoints_document
from hilare_core.presets import preset_scenario
from hilare_core.scenario import Scenario, load_scenario


def print_json(document) -> None:
    """One JSON object on stdout."""
    sys.stdout.write(json.dumps(document) + "\n")


def write_document(option: str, path: str, document: dict) -> None:
    """Write one JSON object to path; a path that cannot be written blames `option`."""
    try:
        write_atomic(path, json.dumps(document) + "\n")
    except OSError as exc:
        raise InputError(option, f"cannot write {path} ({exc.strerror})") from None


def write_drawn_path(path: str, waypoints) -> None:
    """Write a drawn path (`hilare text`, `hilare svg`) as a waypoint file, starting on
    waypoint 0 facing waypoint 1, and say so on stdout (`--out` is blamed for a bad path)."""
    write_document("--out", path, waypoints_document(waypoints, default_start_pose(waypoints)))
    print(f"{len(waypoints)} waypoints, {path_length_mm(waypoints):.1f} mm; wrote {path}")


def parse_set_options(options: list[str]) -> dict[str, float]:
    """`NAME=VALUE` strings as a dict of floats."""
    result = {}
    for option in options:
        name, sep, value = option.partition("=")
        require(bool(sep) and bool(name), "--set", f"expects NAME=VALUE, got {option!r}")
        result[name.strip()] = require_finite(name.strip(), value)
    return result


def load_params_file(path: str) -> tuple[str | None, dict[str, float]]:
    """(controller name or None, parameter fields) from a JSON file: `{"controller": name,
    "params": {name: value}}` (a `hilare tune --pick-out` file) or a flat `{name: value}`."""
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
    except OSError as exc:
        raise InputError("--params", f"cannot read {path} ({exc.__class__.__name__})") from None
    except json.JSONDecodeError as exc:
        raise InputError("--params", f"{path} is not valid JSON ({exc.msg})") from None
    controller = data.pop("controller", None) if isinstance(data, dict) else None
    require(
        controller is None or isinstance(controller, str),
        "--params",
        f"{path}: controller must be a name",
    )
    if isinstance(data, dict) and isinstance(data.get("params"), dict):
        data = data["params"]
    require(isinstance(data, dict), "--params", f"{path} must hold a JSON object of parameters")
    return controller, {str(k): require_finite(str(k), v) for k, v in data.items()}


def add_run_arguments(parser) -> None:
    """The options that say what to run: path or scenario, start pose, parameters, window."""
    source = parser.add_mutually_exclusive_group(required=True)
    source.add_argument("--preset", metavar="NAME", help="a preset path (see `hilare presets`)")
    source.add_argument("--waypoints", metavar="FILE", help="a waypoint file (.json or .csv)")
    source.add_argument(
        "--scenario", metavar="FILE", help="a scenario file (.json); the options below override it"
    )
    parser.add_argument(
        "--start", nargs=3, type=float, metavar=("X", "Y", "THETA"), help="start pose [mm, mm, rad]"
    )
    parser.add_argument(
        "--controller",
        choices=CONTROLLER_NAMES,
        help="the control law (default: the --params file's, else the scenario's, else kanayama)",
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
        metavar="S",
        help="trailing window of the measured linear velocity [s] (default 0.05)",
    )


def add_disturbance_arguments(parser, default: str | None) -> None:
    """--disturbance PROFILE and --seed N; with default None both keep the scenario's."""
    keep = default is None
    profile_default = "the scenario's, else ideal" if keep else default
    seed_default = "the scenario's, else 0" if keep else "0"
    parser.add_argument(
        "--disturbance",
        default=default,
        metavar="PROFILE",
        help=f"{' | '.join(PROFILES)} | a JSON file of profile fields (default {profile_default})",
    )
    parser.add_argument(
        "--seed",
        type=int,
        default=None if keep else 0,
        metavar="N",
        help=f"seed, 0..{MAX_SEED} (default {seed_default})",
    )


def run_scenario(args) -> Scenario:
    """The scenario of --preset, --scenario or --waypoints with the other options applied."""
    if args.preset:
        scenario = preset_scenario(args.preset)
    elif args.scenario:
        scenario = load_scenario(args.scenario)
    else:
        waypoints, start_pose = load_waypoints(args.waypoints)
        scenario = Scenario(waypoints=waypoints, start_pose=start_pose)
    changes: dict = {}
    if args.start:
        changes["start_pose"] = tuple(args.start)
    if args.velocity_window is not None:
        changes["velocity_window_s"] = args.velocity_window
    if getattr(args, "disturbance", None) is not None:
        changes["disturbance"] = get_disturbance(args.disturbance, "--disturbance")
    if getattr(args, "seed", None) is not None:
        changes["seed"] = validate_seed(args.seed, "--seed")
    file_law, assignments = load_params_file(args.params) if args.params else (None, {})
    assignments.update(parse_set_options(args.set))
    law = args.controller or file_law or scenario.controller.name
    base = scenario.controller.values if law == scenario.controller.name else {}
    controller, assignments = controller_assignments(law, {**base, **assignments}, "--controller")
    changes["controller"] = controller
    changes["robot"], changes["params"] = apply_assignments(
        assignments, scenario.robot, scenario.params
    )
    return replace(scenario, **changes)


def add_spacing_options(parser) -> None:
    """--spacing-mm and --tolerance-mm of the commands that turn a drawn line into waypoints."""
    from hilare_core.strokes import DEFAULT_SPACING_MM, DEFAULT_TOLERANCE_MM

    parser.add_argument(
        "--spacing-mm",
        type=float,
        default=DEFAULT_SPACING_MM,
        metavar="MM",
        help=f"longest gap between waypoints [mm] (default {DEFAULT_SPACING_MM:g})",
    )
    parser.add_argument(
        "--tolerance-mm",
        type=float,
        default=DEFAULT_TOLERANCE_MM,
        metavar="MM",
        help=f"simplification tolerance [mm] (default {DEFAULT_TOLERANCE_MM:g})",
    )


@contextmanager
def options_named(options: dict[str, str]):
    """Re-raise an InputError about a function argument as one about its command-line option."""
    try:
        yield
    except InputError as exc:
        field = exc.field.split("[")[0]
        if field in options:
            raise InputError(options[field], exc.rule) from None
        raise


def scheduler_executor(address: str | None):
    """A DaskExecutor on the scheduler at address, or None (run here) when no address."""
    if address is None:
        return None
    from hilare_core.executor import DaskExecutor

    try:
        return DaskExecutor(address)
    except InputError as exc:
        raise InputError("--scheduler", exc.rule) from None
