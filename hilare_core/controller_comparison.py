"""Controllers side by side on one path: the same constraints (Eq. 9-24), stepper and dead
reckoning (Eq. 25-31) and metrics for each, optionally each tuned by the same MOPSO first.

`run_comparison` returns a `ComparisonResult`: per controller the mean and 95 % confidence
interval of the run metrics over N runs, the fraction of runs that reached the goal, the gains
used, and one recorded run (for plots and the scene). It reports progress through a callback
and stops between steps when a cancel flag is set, like `run_tuning`.

The N runs of a controller are one batch of the batched kernel (through an executor, so a Dask
cluster can run them), disturbed by one profile with the seeds `run_seeds(seed, N)`: every
controller drives the same N robots (common random numbers). Under the `ideal` profile the N
runs are identical and their interval has width 0.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, replace

import numpy as np
from scipy import stats

from hilare_core.controller import CONTROLLER_FIELDS, ControllerParams
from hilare_core.controllers import (
    CONTROLLER_NAMES,
    CONTROLLERS,
    LAW_PARAMETERS,
    Controller,
    controller_spec,
)
from hilare_core.disturbance import DisturbanceProfile, get_disturbance, run_seeds
from hilare_core.errors import require
from hilare_core.paths import default_start_pose, validate_start_pose, validate_waypoints
from hilare_core.results import SimulationResult
from hilare_core.robot import RobotSpec
from hilare_core.simulate import simulate, simulate_batch
from hilare_core.tuning import knee_point, run_tuning

# The numeric metrics of `hilare simulate --json` averaged over runs; duration_s is the time
# to the goal of a run that reached it.
COMPARED_METRICS = (
    "avg_cross_track_error_mm",
    "max_cross_track_error_mm",
    "avg_linear_velocity_error_mm_s",
    "avg_command_velocity_error_mm_s",
    "duration_s",
    "distance_travelled_mm",
    "steps_right",
    "steps_left",
)
DEFAULT_TUNE_EVALUATIONS = 1000
DEFAULT_TUNE_PARTICLES = 50


@dataclass(frozen=True)
class ComparisonRow:
    """One controller's figures.

    Attributes:
        controller: its name.
        params: the gains used: its tuned fields (`ControllerSpec.tuned`) and their values.
        mean: {metric: mean over the runs} for COMPARED_METRICS.
        ci95: {metric: [low, high]} 95 % confidence interval of the mean (Student t), None
            for a single run.
        reached_fraction: runs that reached the goal / runs.
        run: one recorded run (the first), with its 1 ms trace.
        front: the Pareto front the gains were picked from (its knee), when tuned.
    """

    controller: str
    params: dict[str, float]
    mean: dict[str, float]
    ci95: dict[str, list[float] | None]
    reached_fraction: float
    run: SimulationResult
    front: list[dict] | None = None

    def as_dict(self) -> dict:
        """{"controller", "params", "mean", "ci95", "reached_fraction"}."""
        return {
            "controller": self.controller,
            "params": self.params,
            "mean": self.mean,
            "ci95": self.ci95,
            "reached_fraction": self.reached_fraction,
        }


@dataclass(frozen=True)
class ComparisonResult:
    """A finished (or cancelled) comparison: one row per controller compared so far."""

    rows: tuple[ComparisonRow, ...]
    runs: int
    disturbance: DisturbanceProfile
    seed: int
    tuned: bool
    cancelled: bool

    def as_dict(self) -> dict:
        """The `hilare compare --json` document."""
        return {
            "controllers": [row.as_dict() for row in self.rows],
            "runs": self.runs,
            "disturbance": asdict(self.disturbance),
            "seed": self.seed,
            "tuned": self.tuned,
            "cancelled": self.cancelled,
        }


@dataclass(frozen=True)
class ComparisonProgress:
    """After each step: `stage` ("tuning" or "running") of `controller` is done; progress is
    the fraction of all steps done."""

    controller: str
    stage: str
    progress: float


def mean_and_ci95(values: np.ndarray) -> tuple[float, list[float] | None]:
    """(mean, [low, high]) of the mean's 95 % Student-t interval; None for one value; equal
    values give their value and an interval of width 0 (free of rounding in the sums)."""
    if np.all(values == values[0]):
        mean = float(values[0])
        return mean, None if len(values) < 2 else [mean, mean]
    mean = float(np.mean(values))
    half = float(stats.t.ppf(0.975, len(values) - 1) * np.std(values, ddof=1))
    half /= math.sqrt(len(values))
    return mean, [mean - half, mean + half]


def resolve_controllers(
    names: Sequence[str], assignments: Mapping[str, float], field_name: str = "controllers"
) -> tuple[list[Controller], dict[str, float]]:
    """The Controllers of `names`, each with its own parameters out of `assignments`, and the
    remaining (shared) assignments; InputError for an unknown or repeated name (naming
    field_name) or a law parameter of no controller compared (naming the parameter)."""
    require(len(names) > 0, field_name, "names no controller")
    for name in names:
        require(
            name in CONTROLLERS,
            field_name,
            f"unknown controller {name!r}; choose from {', '.join(CONTROLLER_NAMES)}",
        )
    require(len(set(names)) == len(names), field_name, "lists a controller twice")
    own = {k: v for k, v in assignments.items() if k in LAW_PARAMETERS}
    for key in own:
        require(
            any(key in CONTROLLERS[n].parameter_names for n in names),
            key,
            "is a parameter of a controller not compared",
        )
    controllers = [
        Controller(n, {k: v for k, v in own.items() if k in CONTROLLERS[n].parameter_names})
        for n in names
    ]
    return controllers, {k: v for k, v in assignments.items() if k not in own}


def _run_rows(waypoints, pose, robot, params, controller, disturbance, seeds, executor):
    """The batch of a controller's runs, row i disturbed with seeds[i]."""
    return simulate_batch(
        waypoints,
        [params] * len(seeds),
        start_pose=pose,
        robot=robot,
        controllers=controller,
        executor=executor,
        disturbance=disturbance,
        seeds=seeds,
    )


def split_point(
    controller: Controller, values: Mapping[str, float], base: ControllerParams
) -> tuple[ControllerParams, Controller]:
    """(base, controller) with the values of a front point's "params" put in."""
    spec = controller_spec(controller.name)
    own = {k: v for k, v in values.items() if k in spec.parameter_names}
    rest = {k: v for k, v in values.items() if k in CONTROLLER_FIELDS}
    return replace(base, **rest), Controller(controller.name, {**controller.values, **own})


def gains_used(params: ControllerParams, controller: Controller) -> dict[str, float]:
    """The controller's tuned fields and their values."""
    values = {**controller.values}
    return {n: float(values.get(n, getattr(params, n, math.nan))) for n in controller.spec.tuned}


def run_comparison(
    waypoints,
    controllers: Sequence[str | Controller],
    *,
    start_pose=None,
    params: ControllerParams | None = None,
    robot: RobotSpec | None = None,
    tuned: bool = False,
    tune_evaluations: int = DEFAULT_TUNE_EVALUATIONS,
    tune_particles: int = DEFAULT_TUNE_PARTICLES,
    runs: int = 1,
    disturbance="ideal",
    seed: int = 0,
    executor=None,
    on_progress: Callable[[ComparisonProgress], None] | None = None,
    cancel: threading.Event | None = None,
) -> ComparisonResult:
    """Compare control laws on one path.

    Args:
        waypoints: (n, 2) waypoints [mm]; start_pose as `simulate`'s.
        controllers: names (default parameters) or Controllers, each at most once.
        params: the controller fields all of them share (v_r, limits, d_T; Kanayama's gains);
            default the paper's (Table 1, optimized set).
        robot: the robot; default the e-puck of Table 1.
        tuned: tune each controller's fields first (run_tuning with the same algorithm, budget
            and seed for each) and use the knee of its front (`knee_point`).
        tune_evaluations, tune_particles: the tuning budget.
        runs: runs per controller, >= 1.
        disturbance: the disturbance profile of the runs (anything `get_disturbance` takes);
            tuning, when asked for, is on the ideal model.
        seed: the source of randomness of tuning and disturbances (run i's seed is
            `run_seeds(seed, runs)[i]`, the same for every controller).
        executor: where the batches run (`hilare_core.executor`); default this process.
        on_progress: called after each tuning and each controller's runs.
        cancel: when set, stops after the current step; the result holds the rows done.
    """
    points = validate_waypoints(waypoints)
    pose = default_start_pose(points) if start_pose is None else validate_start_pose(start_pose)
    robot = robot or RobotSpec()
    require(len(controllers) > 0, "controllers", "needs at least one controller")
    chosen = [Controller(c) if isinstance(c, str) else c for c in controllers]
    names = [c.name for c in chosen]
    require(len(set(names)) == len(names), "controllers", "lists a controller twice")
    profile = get_disturbance(disturbance)
    require(
        isinstance(runs, int) and not isinstance(runs, bool) and runs >= 1,
        "runs",
        f"must be an integer >= 1, got {runs!r}",
    )
    seeds = run_seeds(seed, runs)
    params = params or ControllerParams()
    steps = len(chosen) * (2 if tuned else 1)
    done = 0
    rows: list[ComparisonRow] = []
    cancelled = False

    def report(name: str, stage: str) -> None:
        nonlocal done
        done += 1
        if on_progress is not None:
            on_progress(ComparisonProgress(name, stage, done / steps))

    for controller in chosen:
        if cancel is not None and cancel.is_set():
            cancelled = True
            break
        base = params
        front = None
        if tuned:
            tuning = run_tuning(
                [points],
                start_poses=[pose],
                evaluations=tune_evaluations,
                particles=tune_particles,
                seed=seed,
                controller=controller,
                base=base,
                executor=executor,
                cancel=cancel,
            )
            if tuning.cancelled:
                cancelled = True
                break
            front = tuning.front
            if front:
                base, controller = split_point(controller, knee_point(front)["params"], base)
            report(controller.name, "tuning")
        batch = _run_rows(points, pose, robot, base, controller, profile, seeds, executor)
        mean, ci95 = {}, {}
        for metric in COMPARED_METRICS:
            mean[metric], ci95[metric] = mean_and_ci95(batch.metric(metric))
        rows.append(
            ComparisonRow(
                controller=controller.name,
                params=gains_used(base, controller),
                mean=mean,
                ci95=ci95,
                reached_fraction=float(np.mean(batch.metric("reached_goal"))),
                run=simulate(points, start_pose=pose, robot=robot, params=base,
                             controller=controller, disturbance=profile, seed=seeds[0]),
                front=front,
            )
        )  # fmt: skip
        report(controller.name, "running")
    return ComparisonResult(
        rows=tuple(rows),
        runs=runs,
        disturbance=profile,
        seed=seed,
        tuned=tuned,
        cancelled=cancelled,
    )
