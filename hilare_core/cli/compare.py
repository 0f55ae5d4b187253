"""`hilare compare`: control laws side by side on a path, each with the same constraints,
stepper and metrics; optionally each tuned by the same MOPSO first (its front's knee)."""

from __future__ import annotations

import argparse
import importlib.util
import sys
from pathlib import Path

from hilare_core.cli.common import parse_set_options, print_json, scheduler_executor
from hilare_core.controller import ControllerParams
from hilare_core.controller_comparison import (
    DEFAULT_TUNE_EVALUATIONS,
    DEFAULT_TUNE_PARTICLES,
    ComparisonProgress,
    ComparisonResult,
    resolve_controllers,
    run_comparison,
)
from hilare_core.controllers import CONTROLLER_NAMES
from hilare_core.disturbance import PROFILES, get_disturbance, validate_seed
from hilare_core.errors import require
from hilare_core.parameters import apply_assignments
from hilare_core.paths import load_waypoints
from hilare_core.presets import get_preset
from hilare_core.robot import RobotSpec


def register(subparsers) -> None:
    parser = subparsers.add_parser("compare", help="compare controllers on one path")
    source = parser.add_mutually_exclusive_group(required=True)
    source.add_argument("--preset", metavar="NAME", help="a preset path (see `hilare presets`)")
    source.add_argument("--waypoints", metavar="FILE", help="a waypoint file (.json or .csv)")
    parser.add_argument(
        "--start", nargs=3, type=float, metavar=("X", "Y", "THETA"), help="start pose [mm, mm, rad]"
    )
    parser.add_argument(
        "--controllers",
        default=",".join(CONTROLLER_NAMES),
        metavar="A,B,...",
        help=f"comma-separated, of {', '.join(CONTROLLER_NAMES)} (default: all)",
    )
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="set a shared field (v_r_mm_s, d_t_mm, ...) or a controller's own parameter",
    )
    parser.add_argument(
        "--tuned", action="store_true", help="tune each controller first and use its knee point"
    )
    parser.add_argument(
        "--tune-evaluations",
        type=int,
        default=DEFAULT_TUNE_EVALUATIONS,
        metavar="N",
        help=f"tuning budget per controller (default {DEFAULT_TUNE_EVALUATIONS})",
    )
    parser.add_argument(
        "--tune-particles",
        type=int,
        default=DEFAULT_TUNE_PARTICLES,
        metavar="N",
        help=f"tuning swarm size (default {DEFAULT_TUNE_PARTICLES})",
    )
    parser.add_argument("--runs", type=int, default=1, metavar="N", help="runs per controller")
    parser.add_argument(
        "--disturbance",
        default="ideal",
        metavar="PROFILE",
        help=f"{' | '.join(PROFILES)} | a JSON file of profile fields: the runs' disturbance "
        "(default ideal)",
    )
    parser.add_argument("--seed", type=int, default=0, metavar="N", help="random seed (default 0)")
    parser.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="run the simulations on a Dask cluster, e.g. tcp://host:8786 (extra 'cluster')",
    )
    parser.add_argument("--plot", metavar="FILE", help="write a PNG of the runs (matplotlib)")
    parser.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    parser.set_defaults(handler=run)


def _progress(stream):
    def show(p: ComparisonProgress) -> None:
        stream.write(f"[{p.progress:4.0%}] {p.controller}: {p.stage} done\n")
        stream.flush()

    return show


def run(args: argparse.Namespace) -> int:
    start_pose: tuple | None
    if args.preset:
        preset = get_preset(args.preset)
        waypoints, start_pose = preset.waypoints, preset.start_pose
    else:
        waypoints, start_pose = load_waypoints(args.waypoints)
    if args.start:
        x, y, theta = args.start
        start_pose = (x, y, theta)
    names = [n.strip() for n in args.controllers.split(",") if n.strip()]
    controllers, shared = resolve_controllers(names, parse_set_options(args.set), "--controllers")
    robot, params = apply_assignments(shared, RobotSpec(), ControllerParams())
    if args.plot is not None:
        parent = Path(args.plot).resolve().parent
        require(parent.is_dir(), "--plot", f"directory {parent} does not exist")
        require(
            importlib.util.find_spec("matplotlib") is not None,
            "--plot",
            "needs matplotlib: pip install 'hilare[plot]'",
        )
    executor = scheduler_executor(args.scheduler)
    try:
        result = run_comparison(
            waypoints,
            controllers,
            start_pose=start_pose,
            params=params,
            robot=robot,
            tuned=args.tuned,
            tune_evaluations=args.tune_evaluations,
            tune_particles=args.tune_particles,
            runs=args.runs,
            disturbance=get_disturbance(args.disturbance, "--disturbance"),
            seed=validate_seed(args.seed, "--seed"),
            executor=executor,
            on_progress=_progress(sys.stderr),
        )
    finally:
        if executor is not None:
            executor.close()
    if args.plot:
        from hilare_core.controller_comparison_plot import plot_comparison

        source = args.preset or Path(args.waypoints).name
        tuned = "tuned (knee points)" if args.tuned else "default gains"
        plot_comparison(args.plot, result, title=f"{source}: {tuned}, {args.disturbance}")
    if args.json:
        print_json(result.as_dict())
    else:
        print(summary_text(result, args.disturbance))
    return 0


_COLUMNS = (
    ("avg_cross_track_error_mm", "CTE avg mm", "{:10.3f}"),
    ("max_cross_track_error_mm", "CTE max mm", "{:10.2f}"),
    ("avg_linear_velocity_error_mm_s", "vel err mm/s", "{:12.3f}"),
    ("duration_s", "time s", "{:8.2f}"),
)


def summary_text(result: ComparisonResult, profile_name: str) -> str:
    """One line per controller: its means (± the CI half-width with several runs), the
    fraction that reached the goal and the gains used."""
    head = f"{'controller':<24}" + "".join(
        f" {label:>{len(fmt.format(0.0))}}" for _, label, fmt in _COLUMNS
    )
    lines = [
        f"{result.runs} run(s) per controller, disturbance {profile_name}"
        + (", tuned (knee of each front)" if result.tuned else ", default gains"),
        head + "  reached  gains",
    ]
    for row in result.rows:
        cells = "".join(f" {fmt.format(row.mean[key])}" for key, _, fmt in _COLUMNS)
        gains = ", ".join(f"{k}={v:.4g}" for k, v in row.params.items())
        lines.append(f"{row.controller:<24}{cells}  {row.reached_fraction:7.0%}  {gains}")
    if result.cancelled:
        lines.append("cancelled")
    return "\n".join(lines)
