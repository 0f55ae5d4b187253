"""`hilare plan`: PRM waypoints from start to goal around the obstacles of a map file."""

from __future__ import annotations

import argparse

from hilare_core.cli.common import print_json, write_document
from hilare_core.errors import InputError
from hilare_core.maps import load_map
from hilare_core.paths import default_start_pose, waypoints_document
from hilare_core.planner import DEFAULT_MARGIN_MM, plan_path
from hilare_core.robot import EPUCK_RADIUS_MM

# plan_path's argument names -> this command's options, for error messages.
_OPTIONS = {
    "samples": "--samples",
    "seed": "--seed",
    "margin_mm": "--margin",
    "robot_radius_mm": "--robot-radius",
}


def register(subparsers) -> None:
    parser = subparsers.add_parser("plan", help="plan waypoints around obstacles (PRM)")
    parser.add_argument(
        "--map",
        required=True,
        metavar="FILE",
        help='JSON {"bounds": [xmin, ymin, xmax, ymax], "obstacles": [...]} [mm], or a file '
        'holding one under "map"',
    )
    parser.add_argument(
        "--start", required=True, nargs=2, type=float, metavar=("X", "Y"), help="start [mm]"
    )
    parser.add_argument(
        "--goal", required=True, nargs=2, type=float, metavar=("X", "Y"), help="goal [mm]"
    )
    parser.add_argument(
        "--samples", type=int, default=1000, metavar="N", help="roadmap samples (default 1000)"
    )
    parser.add_argument(
        "--seed", type=int, default=0, metavar="S", help="sampling seed (default 0)"
    )
    parser.add_argument(
        "--margin",
        type=float,
        default=DEFAULT_MARGIN_MM,
        metavar="MM",
        help=f"clearance beyond the robot radius [mm] (default {DEFAULT_MARGIN_MM:g})",
    )
    parser.add_argument(
        "--robot-radius",
        type=float,
        default=EPUCK_RADIUS_MM,
        metavar="MM",
        help=f"robot body radius [mm] (default {EPUCK_RADIUS_MM:g}, the e-puck)",
    )
    parser.add_argument(
        "--out", metavar="FILE", help="write the waypoint file (JSON, input of `hilare simulate`)"
    )
    parser.add_argument("--json", action="store_true", help="print the plan as one JSON object")
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    obstacle_map = load_map(args.map)
    try:
        result = plan_path(
            obstacle_map,
            args.start,
            args.goal,
            samples=args.samples,
            seed=args.seed,
            margin_mm=args.margin,
            robot_radius_mm=args.robot_radius,
        )
    except InputError as exc:
        if exc.field in _OPTIONS:
            raise InputError(_OPTIONS[exc.field], exc.rule) from None
        raise
    if args.out:
        document = waypoints_document(result.waypoints, default_start_pose(result.waypoints))
        document["map"] = obstacle_map.as_dict()
        write_document("--out", args.out, document)
    if args.json:
        print_json(result.as_dict())
        return 0
    print(
        f"{len(result.waypoints)} waypoints, {result.length_mm:.1f} mm, min clearance "
        f"{result.min_clearance_mm:.1f} mm; roadmap of {result.roadmap_nodes} nodes, planned in "
        f"{result.planning_ms:.1f} ms"
    )
    if args.out:
        print(f"wrote {args.out}")
    else:
        for x, y in result.waypoints:
            print(f"  {x:9.1f} {y:9.1f}")
    return 0
