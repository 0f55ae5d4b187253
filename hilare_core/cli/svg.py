"""`hilare svg FILE`: an SVG drawing's path as a waypoint file fitted to the platform."""

from __future__ import annotations

import argparse
from pathlib import Path

from hilare_core.cli.common import add_spacing_options, options_named, write_drawn_path
from hilare_core.errors import InputError
from hilare_core.maps import DEFAULT_PLATFORM_MM
from hilare_core.svg import DEFAULT_MARGIN_MM, svg_waypoints

_OPTIONS = {
    "bounds": "--bounds",
    "margin_mm": "--margin-mm",
    "spacing_mm": "--spacing-mm",
    "tolerance_mm": "--tolerance-mm",
}


def register(subparsers) -> None:
    parser = subparsers.add_parser("svg", help="follow an SVG drawing's path")
    parser.add_argument("file", metavar="FILE", help="the SVG file")
    parser.add_argument(
        "--bounds",
        nargs=4,
        type=float,
        default=DEFAULT_PLATFORM_MM,
        metavar=("XMIN", "YMIN", "XMAX", "YMAX"),
        help="platform to fit the drawing in [mm] (default 0 0 1000 1500)",
    )
    parser.add_argument(
        "--margin-mm",
        type=float,
        default=DEFAULT_MARGIN_MM,
        metavar="MM",
        help=f"free border inside the bounds [mm] (default {DEFAULT_MARGIN_MM:g})",
    )
    parser.add_argument(
        "--all-paths", action="store_true", help="join every path (default: the first only)"
    )
    add_spacing_options(parser)
    parser.add_argument(
        "--out", required=True, metavar="FILE", help="the waypoint file to write (JSON)"
    )
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    try:
        text = Path(args.file).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(args.file, f"cannot be read ({exc.__class__.__name__})") from None
    with options_named({**_OPTIONS, "svg": args.file}):
        waypoints = svg_waypoints(
            text,
            bounds=args.bounds,
            margin_mm=args.margin_mm,
            all_paths=args.all_paths,
            spacing_mm=args.spacing_mm,
            tolerance_mm=args.tolerance_mm,
        )
    write_drawn_path(args.out, waypoints)
    return 0
