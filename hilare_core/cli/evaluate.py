"""`hilare evaluate`: score a recorded trajectory against waypoints with the paper's metrics."""

from __future__ import annotations

import argparse

from hilare_core.cli.common import apply_assignments, parse_set_options, print_json
from hilare_core.controller import ControllerParams
from hilare_core.errors import require
from hilare_core.evaluate import (
    EVALUATION_PARAMS,
    default_switch_period_s,
    evaluate_trajectory,
    load_trajectory,
)
from hilare_core.paths import load_waypoints
from hilare_core.robot import RobotSpec
from hilare_core.simulate import DEFAULT_VELOCITY_WINDOW_S

_SETTABLE = EVALUATION_PARAMS


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "evaluate", help="score a recorded trajectory (t_s,x_mm,y_mm[,theta_rad]) on waypoints"
    )
    parser.add_argument(
        "--trajectory",
        required=True,
        metavar="LOG",
        help="CSV with a header row t_s,x_mm,y_mm[,theta_rad] (e.g. `hilare simulate --log-csv`)",
    )
    parser.add_argument(
        "--waypoints", required=True, metavar="FILE", help="a waypoint file (.json or .csv)"
    )
    parser.add_argument(
        "--start",
        nargs=3,
        type=float,
        metavar=("X", "Y", "THETA"),
        help="the pose at t = 0 s [mm, mm, rad] (default: the first sample is the start)",
    )
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help=f"one of {', '.join(_SETTABLE)} (default the paper's 27 mm, 40 mm/s)",
    )
    parser.add_argument(
        "--velocity-window",
        type=float,
        default=DEFAULT_VELOCITY_WINDOW_S,
        metavar="S",
        help="trailing window of the measured linear velocity [s] (default 0.05)",
    )
    parser.add_argument(
        "--switch-period",
        type=float,
        metavar="S",
        help="test the waypoint switch at the multiples of S seconds on the log's clock "
        "(default: at every sample; for a `hilare simulate` log, its control period 0.005 s)",
    )
    parser.add_argument("--json", action="store_true", help="print the metrics as one JSON object")
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    assignments = parse_set_options(args.set)
    for name in assignments:
        require(
            name in _SETTABLE, name, f"does not affect an evaluation; use {', '.join(_SETTABLE)}"
        )
    _, params = apply_assignments(assignments, RobotSpec(), ControllerParams())
    waypoints, _ = load_waypoints(args.waypoints)
    trajectory = load_trajectory(args.trajectory)
    period = args.switch_period
    if period is None:
        period = default_switch_period_s(trajectory)
    score = evaluate_trajectory(
        trajectory,
        waypoints,
        start_pose=args.start,
        params=params,
        velocity_window_s=args.velocity_window,
        switch_period_s=period,
    )
    if args.json:
        print_json(score.metrics)
    else:
        print(summary_text(score.metrics, args.velocity_window))
    return 0


def summary_text(metrics: dict, velocity_window_s: float) -> str:
    """A readable summary of an evaluation's metrics."""
    m = metrics
    arrived = "reached the goal" if m["reached_goal"] else "did NOT reach the goal"
    lines = [
        f"{m['n_waypoints']} waypoints, path {m['path_length_mm']:.1f} mm: {arrived} "
        f"after {m['duration_s']:.3f} s; waypoints reached {len(m['waypoint_arrival_s'])} of "
        f"{m['n_waypoints'] - 1}",
        f"  cross-track error   avg {_number(m['avg_cross_track_error_mm'])} mm, "
        f"max {_number(m['max_cross_track_error_mm'])} mm",
        f"  linear velocity err avg {_number(m['avg_linear_velocity_error_mm_s'])} mm/s measured "
        f"over {velocity_window_s:g} s",
        f"  travelled {m['distance_travelled_mm']:.1f} mm",
    ]
    return "\n".join(lines)


def _number(value: float | None) -> str:
    return "n/a" if value is None else f"{value:.3f}"
