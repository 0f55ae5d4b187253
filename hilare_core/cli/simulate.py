"""`hilare simulate`: track a preset or a waypoint file and report the paper's metrics."""

from __future__ import annotations

import argparse

from hilare_core.cli.common import (
    apply_assignments,
    controller_assignments,
    load_params_file,
    parse_set_options,
    print_json,
)
from hilare_core.controller import ControllerParams
from hilare_core.controllers import CONTROLLER_NAMES
from hilare_core.logs import write_log_csv, write_log_json
from hilare_core.paths import load_waypoints
from hilare_core.presets import get_preset
from hilare_core.robot import RobotSpec
from hilare_core.simulate import DEFAULT_VELOCITY_WINDOW_S, SimulationResult, simulate


def register(subparsers) -> None:
    parser = subparsers.add_parser("simulate", help="simulate one run and print its metrics")
    source = parser.add_mutually_exclusive_group(required=True)
    source.add_argument("--preset", metavar="NAME", help="a preset path (see `hilare presets`)")
    source.add_argument("--waypoints", metavar="FILE", help="a waypoint file (.json or .csv)")
    parser.add_argument(
        "--start", nargs=3, type=float, metavar=("X", "Y", "THETA"), help="start pose [mm, mm, rad]"
    )
    parser.add_argument(
        "--controller",
        choices=CONTROLLER_NAMES,
        help="the control law (default: the --params file's, else kanayama)",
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
    parser.add_argument("--log-csv", metavar="PATH", help="write the 1 ms log as CSV")
    parser.add_argument("--log-json", metavar="PATH", help="write the 1 ms log as JSON")
    parser.add_argument("--json", action="store_true", help="print the metrics as one JSON object")
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    if args.preset:
        preset = get_preset(args.preset)
        waypoints, start_pose = preset.waypoints, preset.start_pose
    else:
        waypoints, start_pose = load_waypoints(args.waypoints)
    if args.start:
        start_pose = tuple(args.start)
    name, assignments = load_params_file(args.params) if args.params else (None, {})
    assignments.update(parse_set_options(args.set))
    controller, assignments = controller_assignments(
        args.controller or name or "kanayama", assignments
    )
    robot, params = apply_assignments(assignments, RobotSpec(), ControllerParams())
    result = simulate(
        waypoints,
        start_pose=start_pose,
        robot=robot,
        params=params,
        velocity_window_s=args.velocity_window,
        controller=controller,
    )
    if args.log_csv:
        write_log_csv(result, args.log_csv)
    if args.log_json:
        write_log_json(result, args.log_json)
    if args.json:
        print_json(result.metrics)
    else:
        print(summary_text(result))
    return 0


def summary_text(result: SimulationResult) -> str:
    """A readable summary of a run's metrics."""
    m = result.metrics
    arrived = "reached the goal" if m["reached_goal"] else "did NOT reach the goal (timeout)"
    return "\n".join(
        [
            f"{m['n_waypoints']} waypoints, path {m['path_length_mm']:.1f} mm: {arrived} "
            f"after {m['duration_s']:.3f} s",
            f"  cross-track error   avg {m['avg_cross_track_error_mm']:.3f} mm, "
            f"max {m['max_cross_track_error_mm']:.3f} mm",
            f"  linear velocity err avg {m['avg_linear_velocity_error_mm_s']:.3f} mm/s measured "
            f"over {result.velocity_window_s:g} s, {m['avg_command_velocity_error_mm_s']:.3f} mm/s "
            "commanded",
            f"  travelled {m['distance_travelled_mm']:.1f} mm; steps right {m['steps_right']}, "
            f"left {m['steps_left']}; waypoints reached {len(m['waypoint_arrival_s'])} of "
            f"{m['n_waypoints'] - 1}",
        ]
    )
