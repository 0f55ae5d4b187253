"""`hilare montecarlo`: N disturbed runs of one controller on one path, with mean ± 95 % CI."""

from __future__ import annotations

import argparse
import sys

from hilare_core.cli.common import (
    add_disturbance_arguments,
    add_run_arguments,
    print_json,
    run_scenario,
    scheduler_executor,
)
from hilare_core.montecarlo import MonteCarloProgress, MonteCarloResult, run_monte_carlo

# The figures the text summary shows, with their units.
_SHOWN = (
    ("avg_cross_track_error_mm", "avg cross-track error", "mm"),
    ("max_cross_track_error_mm", "max cross-track error", "mm"),
    ("avg_linear_velocity_error_mm_s", "avg linear velocity error", "mm/s"),
    ("duration_s", "time to goal", "s"),
    ("final_odometry_error_mm", "final odometry error", "mm"),
)


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "montecarlo", help="run N disturbed runs and print the metrics' mean and 95 %% CI"
    )
    add_run_arguments(parser)
    parser.add_argument(
        "--runs", type=int, default=100, metavar="N", help="number of runs (default 100)"
    )
    add_disturbance_arguments(parser, default="experiment")
    parser.add_argument(
        "--scheduler",
        metavar="tcp://HOST:PORT",
        help="run the chunks on this Dask scheduler's workers (extra `cluster`)",
    )
    parser.add_argument(
        "--json",
        action="store_true",
        help='print {"runs", "reached_fraction", "mean", "std", "ci95", "seeds"}',
    )
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    scenario = run_scenario(args)
    executor = scheduler_executor(args.scheduler)
    try:
        result = run_monte_carlo(
            scenario.waypoints,
            start_pose=scenario.resolved_start_pose(),
            robot=scenario.robot,
            params=scenario.params,
            velocity_window_s=scenario.velocity_window_s,
            disturbance=scenario.disturbance,
            runs=args.runs,
            seed=scenario.seed,
            on_progress=None if args.json else _progress(args.runs),
            controller=scenario.controller,
            executor=executor,
        )
    finally:
        if executor is not None:
            executor.close()
    if args.json:
        print_json(result.summary())
    else:
        print(summary_text(result, args.disturbance))
    return 0


def _progress(total: int):
    def show(p: MonteCarloProgress) -> None:
        if p.runs_done < total and sys.stderr.isatty():
            sys.stderr.write(f"\r{p.runs_done}/{total} runs")
            sys.stderr.flush()

    return show


def summary_text(result: MonteCarloResult, profile_name: str) -> str:
    """The mean ± CI of the main figures over the runs."""
    s = result.summary()
    lines = [
        f"{s['runs']} runs, disturbance {profile_name}, seed {result.seed}: "
        f"{s['reached_fraction']:.1%} reached the goal",
    ]
    for key, label, unit in _SHOWN:
        mean, ci = s["mean"][key], s["ci95"][key]
        spread = "" if ci is None else f" ± {(ci[1] - ci[0]) / 2:.3f} (95 % CI)"
        std = "" if s["std"][key] is None else f", std {s['std'][key]:.3f}"
        lines.append(f"  {label:<27} {mean:.3f}{spread} {unit}{std}")
    return "\n".join(lines)
