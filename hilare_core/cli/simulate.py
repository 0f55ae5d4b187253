"""`hilare simulate`: run a preset, a waypoint file or a scenario; report the paper's metrics."""

from __future__ import annotations

import argparse

from hilare_core.cli.common import (
    add_disturbance_arguments,
    add_run_arguments,
    print_json,
    run_scenario,
)
from hilare_core.logs import write_log_csv, write_log_json
from hilare_core.mcap_log import write_log_mcap
from hilare_core.results import SimulationResult
from hilare_core.scenario import Scenario, save_scenario


def register(subparsers) -> None:
    parser = subparsers.add_parser("simulate", help="simulate one run and print its metrics")
    add_run_arguments(parser)
    add_disturbance_arguments(parser, default=None)
    parser.add_argument("--log-csv", metavar="PATH", help="write the 1 ms log as CSV")
    parser.add_argument("--log-json", metavar="PATH", help="write the 1 ms log as JSON")
    parser.add_argument(
        "--log-mcap", metavar="PATH", help="write the run as MCAP (open it in Foxglove)"
    )
    parser.add_argument(
        "--save-scenario", metavar="PATH", help="write the run's setup as a scenario file"
    )
    parser.add_argument("--json", action="store_true", help="print the metrics as one JSON object")
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    scenario = run_scenario(args)
    result = scenario.simulate()
    if args.log_csv:
        write_log_csv(result, args.log_csv)
    if args.log_json:
        write_log_json(result, args.log_json)
    if args.log_mcap:
        write_log_mcap(result, args.log_mcap, scenario.map)
    if args.save_scenario:
        save_scenario(
            Scenario.from_result(result, scenario.map, scenario.name, scenario.description),
            args.save_scenario,
        )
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
            *([] if result.disturbance.is_ideal else [_disturbed_text(result)]),
        ]
    )


def _disturbed_text(result: SimulationResult) -> str:
    d = result.drawn_values
    return (
        f"  disturbed (seed {result.seed}): true start ({d['true_start_x_mm']:.2f}, "
        f"{d['true_start_y_mm']:.2f}, {d['true_start_theta_rad']:.4f}), wheels "
        f"{d['wheel_diameter_right_mm']:.3f} / {d['wheel_diameter_left_mm']:.3f} mm, track "
        f"{d['track_width_mm']:.3f} mm; final odometry error "
        f"{result.metrics['final_odometry_error_mm']:.2f} mm"
    )
