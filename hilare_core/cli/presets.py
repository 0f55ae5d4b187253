"""`hilare presets [NAME] [--json]`: list the presets, or show one in the waypoint file format."""

from __future__ import annotations

import argparse

from hilare_core.cli.common import print_json
from hilare_core.paths import waypoints_document
from hilare_core.presets import get_preset, preset_names


def register(subparsers) -> None:
    parser = subparsers.add_parser("presets", help="list presets or show one")
    parser.add_argument("name", nargs="?", help="the preset to show")
    parser.add_argument("--json", action="store_true", help="print JSON")
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    if args.name is None:
        presets = [get_preset(name) for name in preset_names()]
        if args.json:
            print_json(
                {
                    "presets": [
                        {
                            "name": p.name,
                            "description": p.description,
                            "n_waypoints": len(p.waypoints),
                        }
                        for p in presets
                    ]
                }
            )
        else:
            for p in presets:
                print(f"{p.name:<10} {len(p.waypoints):>3} waypoints  {p.description}")
        return 0
    preset = get_preset(args.name)
    document = waypoints_document(preset.waypoints, preset.start_pose)
    if preset.map is not None:
        document["map"] = preset.map
    if args.json:
        print_json(document)
    else:
        print(f"{preset.name}: {preset.description}")
        print(f"start pose {preset.start_pose}")
        for x, y in preset.waypoints:
            print(f"  {x:9.1f} {y:9.1f}")
    return 0
