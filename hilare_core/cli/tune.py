"""`hilare tune`: find the Pareto front of a controller's tuned fields on a path (paper §3);
(k1, k2, k3, v_max, ω_max) for Kanayama's law, the default.

The front goes to --out (front.json) and optionally --plot (a PNG like Fig. 6, with the paper's
parameter set marked for Kanayama); --pick-out writes one front point as a `hilare simulate
--params` file.
Ctrl-C stops after the current iteration and still writes what was found.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import sys
import threading
from pathlib import Path

from hilare_core.cli.common import print_json, scheduler_executor
from hilare_core.controller import ControllerParams
from hilare_core.controllers import CONTROLLER_NAMES, CONTROLLERS
from hilare_core.disturbance import get_disturbance
from hilare_core.errors import require, require_finite
from hilare_core.paths import load_waypoints
from hilare_core.presets import get_preset
from hilare_core.tuning import (
    ALGORITHMS,
    VELOCITY_METRICS,
    TuningProgress,
    TuningResult,
    compare_to_front,
    evaluate_params,
    knee_point,
    pick_point,
    preference,
    run_tuning,
)
from hilare_core.tuning.problem import CROSS_TRACK_METRIC

_BAR_WIDTH = 30


def register(subparsers) -> None:
    parser = subparsers.add_parser("tune", help="tune a controller's gains and limits with MOPSO")
    parser.add_argument(
        "--controller",
        choices=CONTROLLER_NAMES,
        default="kanayama",
        help="the control law tuned (default kanayama)",
    )
    source = parser.add_mutually_exclusive_group()
    source.add_argument("--preset", metavar="NAME", help="a preset path (default: step)")
    source.add_argument(
        "--waypoints", nargs="+", metavar="FILE", help="waypoint file(s); objectives are means"
    )
    parser.add_argument(
        "--algorithm", choices=tuple(ALGORITHMS), default="mopso", help="default: mopso"
    )
    parser.add_argument(
        "--evaluations", type=int, default=20000, metavar="N", help="simulations (default 20000)"
    )
    parser.add_argument(
        "--particles", type=int, default=50, metavar="N", help="swarm and front size (default 50)"
    )
    parser.add_argument("--seed", type=int, default=0, metavar="N", help="random seed (default 0)")
    parser.add_argument(
        "--disturbance",
        default="ideal",
        metavar="PROFILE",
        help="tune for runs disturbed by this profile (ideal | experiment | FILE; default ideal)",
    )
    parser.add_argument(
        "--monte-carlo",
        type=int,
        default=1,
        metavar="K",
        help="score each candidate by the mean of K disturbed runs, the same K seeds for all",
    )
    parser.add_argument(
        "--velocity-metric",
        choices=VELOCITY_METRICS,
        default=VELOCITY_METRICS[0],
        help="second objective (default: the measured linear velocity error)",
    )
    parser.add_argument(
        "--bound",
        nargs=3,
        action="append",
        default=[],
        metavar=("FIELD", "LOW", "HIGH"),
        help="replace the tuning range of one tuned field (Table 2's for kanayama)",
    )
    parser.add_argument("--out", metavar="FILE", help="write the front as JSON (front.json)")
    parser.add_argument(
        "--plot", metavar="FILE", help="write a PNG of the front (needs matplotlib)"
    )
    parser.add_argument(
        "--pick-out", metavar="FILE", help="write the picked point as a `simulate --params` file"
    )
    pick = parser.add_mutually_exclusive_group()
    pick.add_argument(
        "--weights",
        nargs=2,
        type=float,
        metavar=("W_CTE", "W_VEL"),
        help="pick by weighted sum of the objectives scaled to [0, 1] (default 1 1)",
    )
    pick.add_argument(
        "--target",
        nargs=2,
        type=float,
        metavar=("CTE_MM", "VEL_MM_S"),
        help="pick the front point nearest this objective point",
    )
    pick.add_argument(
        "--pick",
        choices=("knee",),
        help="pick the knee of the front (furthest below the line through its extremes)",
    )
    parser.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="run the simulations on a Dask cluster, e.g. tcp://host:8786 (extra 'cluster')",
    )
    parser.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    parser.set_defaults(handler=run)


def _check_output(option: str, path: str | None) -> None:
    if path is not None:
        parent = Path(path).resolve().parent
        require(parent.is_dir(), option, f"directory {parent} does not exist")


def _bounds(options: list[list[str]]) -> dict | None:
    bounds = {}
    for name, low, high in options:
        field = f"--bound {name}"
        bounds[name] = (require_finite(field, low), require_finite(field, high))
    return bounds or None


def _progress_bar(stream):
    """A TuningProgress callback drawing a bar on stream (a line per 10 % when not a tty)."""
    tty = stream.isatty()
    shown = {"decile": -1}

    def show(p: TuningProgress) -> None:
        decile = int(p.progress * 10)
        if not tty and decile == shown["decile"]:
            return
        shown["decile"] = decile
        filled = int(p.progress * _BAR_WIDTH)
        text = (
            f"[{'#' * filled}{'.' * (_BAR_WIDTH - filled)}] {p.progress:4.0%} "
            f"{p.evaluations_done}/{p.evaluations_total} evaluations, front {len(p.front)}, "
            f"hypervolume {p.hypervolume:.1f}"
        )
        stream.write(f"\r{text}" if tty else f"{text}\n")
        stream.flush()

    return show


def _run_interruptibly(**kwargs) -> TuningResult:
    """run_tuning in a worker thread; Ctrl-C sets its cancel flag and waits for the iteration."""
    cancel, finished = threading.Event(), threading.Event()
    outcome: dict = {}

    def work() -> None:
        try:
            outcome["result"] = run_tuning(cancel=cancel, **kwargs)
        except BaseException as exc:  # handed to the main thread
            outcome["error"] = exc
        finally:
            finished.set()

    threading.Thread(target=work, name="hilare-tune", daemon=True).start()
    try:  # an Event, not Thread.join: a join interrupted by Ctrl-C can return early (3.10/3.11)
        while not finished.wait(0.2):
            pass
    except KeyboardInterrupt:
        cancel.set()
        sys.stderr.write("\ninterrupted: stopping after this iteration\n")
        finished.wait()
    if "error" in outcome:
        raise outcome["error"]
    return outcome["result"]


def run(args: argparse.Namespace) -> int:
    if args.waypoints:
        loaded = [load_waypoints(path) for path in args.waypoints]
        paths = [w for w, _ in loaded]
        start_poses = [pose for _, pose in loaded]
    else:
        preset = get_preset(args.preset or "step")
        paths, start_poses = [preset.waypoints], [preset.start_pose]
    for option in ("out", "plot", "pick_out"):
        _check_output(f"--{option.replace('_', '-')}", getattr(args, option))
    require(
        args.plot is None or importlib.util.find_spec("matplotlib") is not None,
        "--plot",
        "needs matplotlib: pip install 'hilare[plot]'",
    )
    disturbance = get_disturbance(args.disturbance, "--disturbance")
    require(
        1 <= args.monte_carlo <= 1000,
        "--monte-carlo",
        f"must be in [1, 1000], got {args.monte_carlo}",
    )
    objective_names = (CROSS_TRACK_METRIC, args.velocity_metric)
    weights, target = preference(objective_names, args.weights, args.target)

    executor = scheduler_executor(args.scheduler)
    result = _run_interruptibly(
        paths=paths,
        start_poses=start_poses,
        algorithm=args.algorithm,
        evaluations=args.evaluations,
        particles=args.particles,
        seed=args.seed,
        bounds=_bounds(args.bound),
        velocity_metric=args.velocity_metric,
        on_progress=_progress_bar(sys.stderr),
        disturbance=disturbance,
        monte_carlo=args.monte_carlo,
        controller=args.controller,
        executor=executor,
    )
    if executor is not None:
        executor.close()
    if sys.stderr.isatty():
        sys.stderr.write("\n")

    paper = None  # the paper's set is a Kanayama set
    if args.controller == "kanayama":
        paper = evaluate_params(
            paths,
            ControllerParams(),
            start_poses=start_poses,
            velocity_metric=args.velocity_metric,
            disturbance=disturbance,
            monte_carlo=args.monte_carlo,
            seed=args.seed,
        )
    if paper is not None and result.front:
        paper.update(compare_to_front(result.front, paper["objectives"]))
    picked = None
    if result.front:
        if args.pick == "knee":
            picked = knee_point(result.front)
        else:
            picked = pick_point(result.front, weights, target)

    if args.out:
        Path(args.out).write_text(json.dumps(result.as_dict(), indent=1) + "\n", encoding="utf-8")
    law = {"controller": result.controller}
    if args.pick_out and picked is not None:
        # Like front.json, the file names the law unless it is Kanayama's.
        document = picked if result.controller == "kanayama" else {**picked, **law}
        Path(args.pick_out).write_text(json.dumps(document, indent=1) + "\n", encoding="utf-8")
    if args.plot and result.front:
        from hilare_core.tuning.plot import plot_front

        plot_front(
            args.plot,
            result.front,
            reference=paper,
            picked=picked,
            title=f"{args.controller}: {args.algorithm}, seed {args.seed}, "
            f"{result.evaluations} evaluations",
        )

    if args.json:
        print_json(
            {
                **result.as_dict(),
                "cancelled": result.cancelled,
                "paper_point": paper,
                "picked": picked,
            }
        )
    else:
        print(summary_text(result, paper, picked))
    # Which files were written: on stderr beside --json, whose stdout stays one JSON object.
    for path in (args.out, args.pick_out if picked else None, args.plot if result.front else None):
        if path:
            print(f"wrote {path}", file=sys.stderr if args.json else sys.stdout)
    if not result.front:
        sys.stderr.write("error: no parameter set reached the goal; nothing to pick\n")
        return 1
    return 130 if result.cancelled else 0


def summary_text(result: TuningResult, paper: dict | None, picked: dict | None) -> str:
    """The front as a table, the paper's set placed against it, and the picked point."""
    names = list(result.reference_point)
    state = "cancelled after" if result.cancelled else "finished,"
    tuned = CONTROLLERS[result.controller].tuned
    lines = [
        f"{result.controller}, {result.algorithm}, seed {result.seed}: {state} "
        f"{result.evaluations} evaluations; "
        f"{len(result.front)} front points, hypervolume {result.hypervolume:.2f} "
        f"(reference {result.reference_point[names[0]]:g} mm, "
        f"{result.reference_point[names[1]]:g} mm/s)",
        " ".join([f"{'#':>3}", *(f"{_short(n):>{_width(n)}}" for n in tuned), "  CTE mm vel mm/s"]),
    ]
    for i, point in enumerate(result.front):
        lines.append(f"{i:>3} {_row(point)}")
    if paper is None and result.controller == "kanayama":
        lines.append("paper's set: does not reach the goal on this path")
    elif paper is not None:
        lines.append(f"paper's set {_row(paper)}")
        if "dominated_by" in paper:
            lines.append(
                f"    dominated by {paper['dominated_by']} of {len(result.front)} front points, "
                f"dominates {paper['dominates']}"
            )
    if picked is not None:
        lines.append(f"picked #{result.front.index(picked)}: {_row(picked)}")
    return "\n".join(lines)


def _short(name: str) -> str:
    """A field name without its unit suffix, for a column head."""
    for unit in ("_mm_s", "_rad_s", "_rad", "_mm", "_1_s", "_s"):
        if name.endswith(unit):
            return name[: -len(unit)]
    return name


def _width(name: str) -> int:
    return max(8, len(_short(name)))


def _row(point: dict) -> str:
    values = [f"{v:{_width(n)}.4g}" for n, v in point["params"].items()]
    return " ".join(values + [f"{f:8.3f}" for f in point["objectives"].values()])
