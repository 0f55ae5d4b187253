"""`hilare text WORD`: a word in a Hershey script font as a waypoint file (docs/text.md)."""

from __future__ import annotations

import argparse

from hilare_core.cli.common import add_spacing_options, options_named, write_drawn_path
from hilare_core.text import (
    DEFAULT_FONT,
    DEFAULT_HEIGHT_MM,
    DEFAULT_ORIGIN_MM,
    FONTS,
    text_waypoints,
)

_OPTIONS = {
    "word": "WORD",
    "height_mm": "--height-mm",
    "origin_mm": "--origin",
    "font": "--font",
    "spacing_mm": "--spacing-mm",
    "tolerance_mm": "--tolerance-mm",
}


def register(subparsers) -> None:
    parser = subparsers.add_parser("text", help="write a word as one cursive waypoint path")
    parser.add_argument("word", metavar="WORD", help='the word, e.g. "So"')
    parser.add_argument(
        "--height-mm",
        type=float,
        default=DEFAULT_HEIGHT_MM,
        metavar="H",
        help=f"height of a capital [mm] (default {DEFAULT_HEIGHT_MM:g})",
    )
    parser.add_argument(
        "--origin",
        nargs=2,
        type=float,
        default=DEFAULT_ORIGIN_MM,
        metavar=("X", "Y"),
        help="start of the baseline on the platform [mm] (default %(default)s)",
    )
    parser.add_argument(
        "--font", default=DEFAULT_FONT, metavar="NAME", help=f"one of {', '.join(FONTS)}"
    )
    add_spacing_options(parser)
    parser.add_argument(
        "--out", required=True, metavar="FILE", help="the waypoint file to write (JSON)"
    )
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    with options_named(_OPTIONS):
        waypoints = text_waypoints(
            args.word,
            height_mm=args.height_mm,
            origin_mm=args.origin,
            font=args.font,
            spacing_mm=args.spacing_mm,
            tolerance_mm=args.tolerance_mm,
        )
    write_drawn_path(args.out, waypoints)
    return 0
