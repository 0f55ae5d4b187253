"""The tuning problem of the paper's §3 on pymoo's `Problem` interface, vectorised over
`simulate_batch`.

Decision variables are the tuned fields of the control law (`ControllerSpec.tuned`): for
Kanayama's Eq. (7), (k1, k2, k3, v_max [mm/s], ω_max [rad/s]) within Table 2's ranges; for the
other laws their own parameters and (v_max, ω_max). Every other field keeps its value in `base`
and `controller` (the paper's Table 1 values and the law's defaults). The two
objectives, both minimised, are the average cross-track error [mm] and an average velocity
error [mm/s], each the mean over the tuning paths.

A run that does not reach the goal on every path has each objective f replaced by

    UNREACHED_PENALTY (1e9) + u + s · f / (1 + f),

u the path length [mm] it left unreached (from the last waypoint it reached, summed over paths)
and s the shortest segment of the paths [mm]. The penalty exceeds any objective of a run that
arrives (checked for the robot, see `TuningProblem`), so such a run is dominated by every run
that arrives. Among runs that fail on one path, one that reached more waypoints dominates (the last
term is below s), and runs that stopped at the same waypoint still compare by their errors,
which leads the search out of a start where no run arrives.

Robust tuning: with a disturbance profile and K Monte Carlo runs, each candidate is run K times
per path with the same K seeds for every candidate (common random numbers), its objectives are
the means over the K runs, and it counts as arriving only if all K runs arrive (u is then the
mean over the K runs).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import replace

import numpy as np
from pymoo.core.problem import Problem

from hilare_core.controller import CONTROLLER_FIELDS, ControllerParams
from hilare_core.controllers import TABLE2_BOUNDS, Controller, controller_from_row
from hilare_core.disturbance import get_disturbance, run_seeds
from hilare_core.errors import InputError, require, require_finite
from hilare_core.paths import (
    MAX_COORDINATE_MM,
    default_start_pose,
    validate_start_pose,
    validate_waypoints,
)
from hilare_core.robot import RobotSpec
from hilare_core.run_inputs import MAX_DURATION_S, validate_run_inputs
from hilare_core.simulate import DEFAULT_VELOCITY_WINDOW_S, simulate_batch

TUNED_FIELDS = Controller().spec.tuned  # Kanayama's: k1, k2, k3, v_max_mm_s, omega_max_rad_s
DEFAULT_BOUNDS: dict[str, tuple[float, float]] = dict(TABLE2_BOUNDS)
CROSS_TRACK_METRIC = "avg_cross_track_error_mm"
VELOCITY_METRICS = ("avg_linear_velocity_error_mm_s", "avg_command_velocity_error_mm_s")
UNREACHED_PENALTY = 1e9


def validate_bounds(
    bounds: Mapping[str, Sequence[float]] | None,
    base: ControllerParams | None = None,
    controller: Controller | None = None,
) -> dict[str, tuple[float, float]]:
    """The controller's tuning bounds (Table 2's for Kanayama) with the given entries replaced,
    as {field: (low, high)}.

    Each entry must be a tuned field with low < high, and both ends must be valid values of
    ControllerParams or of the controller's parameters (e.g. gains >= 0); errors name the field
    as `bounds.<field>`.
    """
    base = base or ControllerParams()
    controller = controller or Controller()
    tuned = controller.spec.tuned
    merged = controller.spec.tuning_bounds()
    if bounds is None:
        return merged
    require(isinstance(bounds, Mapping), "bounds", "must be an object {field: [low, high]}")
    for name, pair in bounds.items():
        field = f"bounds.{name}"
        require(name in tuned, field, f"is not tuned; tuned fields: {', '.join(tuned)}")
        try:
            low, high = pair
        except (TypeError, ValueError):
            raise InputError(field, "must be [low, high]") from None
        low, high = require_finite(field, low), require_finite(field, high)
        require(low < high, field, f"needs low < high, got [{low:g}, {high:g}]")
        for value in (low, high):
            try:
                if name in CONTROLLER_FIELDS:
                    replace(base, **{name: value})
                else:
                    Controller(controller.name, {**controller.values, name: value})
            except InputError as exc:
                raise InputError(field, f"{value:g} is not a valid value ({exc})") from None
        merged[name] = (low, high)
    return merged


def _unreached_mm(waypoints: np.ndarray) -> np.ndarray:
    """u[r]: path length [mm] not covered once waypoints 0..r-1 are reached, shape (n + 1,)."""
    segments = np.hypot(*np.diff(waypoints, axis=0).T)
    to_goal = np.concatenate((np.cumsum(segments[::-1])[::-1], [0.0]))  # from waypoint i
    return np.concatenate(([to_goal[0]], to_goal))


class TuningProblem(Problem):
    """Minimise (average cross-track error [mm], average velocity error [mm/s]) over the tuned
    fields of a control law; paper §3, Table 2.

    Args:
        paths: one or more (n, 2) waypoint arrays [mm].
        start_poses: one (x [mm], y [mm], θ [rad]) or None per path; None starts at waypoint 0
            facing waypoint 1.
        bounds: {field: (low, high)} overriding the law's bounds for some of its tuned fields.
        velocity_metric: the second objective, one of VELOCITY_METRICS.
        base: the controller fields whose untuned values (v_r, d_T, ...) every run uses.
        robot: the robot; default the e-puck of Table 1.
        velocity_window_s: trailing window of the measured linear velocity [s].
        disturbance: the profile of every run (as `simulate` takes it); default `ideal`.
        monte_carlo: K, the runs per candidate and path; seed: the K runs' seeds are
            `run_seeds(seed, K)`.
        controller: the control law (a name or a Controller whose untuned parameters every run
            uses); default Kanayama's Eq. (7).
        executor: where the batches run (`hilare_core.executor`); default this process.
    """

    def __init__(
        self,
        paths: Sequence[np.ndarray],
        start_poses: Sequence | None = None,
        *,
        bounds: Mapping[str, Sequence[float]] | None = None,
        velocity_metric: str = VELOCITY_METRICS[0],
        base: ControllerParams | None = None,
        robot: RobotSpec | None = None,
        velocity_window_s: float = DEFAULT_VELOCITY_WINDOW_S,
        disturbance=None,
        monte_carlo: int = 1,
        seed: int = 0,
        controller: Controller | str | None = None,
        executor=None,
    ) -> None:
        if isinstance(controller, str):
            controller = Controller(controller)
        self.controller: Controller = controller or Controller()
        self.tuned_fields = self.controller.spec.tuned
        self.executor = executor
        require(
            isinstance(monte_carlo, (int, np.integer))
            and not isinstance(monte_carlo, bool)
            and 1 <= monte_carlo <= 1000,
            "monte_carlo",
            f"must be an integer in [1, 1000], got {monte_carlo!r}",
        )
        self.disturbance = get_disturbance(disturbance)
        self.monte_carlo = int(monte_carlo)
        self.run_seeds = run_seeds(seed, self.monte_carlo)
        require(
            isinstance(paths, Sequence) and len(paths) > 0,
            "paths",
            "must be a non-empty list of waypoint arrays",
        )
        poses = [None] * len(paths) if start_poses is None else list(start_poses)
        require(
            len(poses) == len(paths),
            "start_poses",
            f"must have one entry per path ({len(paths)}), got {len(poses)}",
        )
        require(
            velocity_metric in VELOCITY_METRICS,
            "velocity_metric",
            f"must be one of {', '.join(VELOCITY_METRICS)}, got {velocity_metric!r}",
        )
        self.waypoints = [validate_waypoints(p, f"paths[{i}]") for i, p in enumerate(paths)]
        self.start_poses = [
            default_start_pose(w)
            if pose is None
            else validate_start_pose(pose, f"start_poses[{i}]")
            for i, (w, pose) in enumerate(zip(self.waypoints, poses, strict=True))
        ]
        self.parameter_bounds = validate_bounds(bounds, base, self.controller)
        self.base = base or ControllerParams()
        self.robot = robot or RobotSpec()
        # Bounds on the objectives of a run that arrives: it is never further from the path
        # than the start is from a waypoint plus what it can drive in the longest run, and
        # its speed error is at most its top speed plus v_r.
        worst_mm = 2 * math.sqrt(2) * MAX_COORDINATE_MM
        worst_mm += self.robot.max_linear_mm_s * MAX_DURATION_S + self.base.v_r_mm_s
        require(
            worst_mm < UNREACHED_PENALTY,
            "robot",
            f"is too fast for the tuning's penalty of runs that miss the goal ({worst_mm:g})",
        )
        self.velocity_window_s = velocity_window_s
        for i, (waypoints, pose) in enumerate(zip(self.waypoints, self.start_poses, strict=True)):
            try:  # the simulator's own checks: run duration, velocity window
                validate_run_inputs(waypoints, pose, self.robot, self.base, velocity_window_s)
            except InputError as exc:
                field = f"paths[{i}]" if exc.field == "waypoints" else exc.field
                raise InputError(field, exc.rule) from None
        self.objective_names = (CROSS_TRACK_METRIC, velocity_metric)
        self._unreached = [_unreached_mm(w) for w in self.waypoints]
        segments = np.concatenate([np.hypot(*np.diff(w, axis=0).T) for w in self.waypoints])
        positive = segments[segments > 0.0]
        self._shortest_segment_mm = float(positive.min()) if len(positive) else 1.0
        low, high = np.array([self.parameter_bounds[name] for name in self.tuned_fields]).T
        # Decision vector column -> (column in the ControllerParams row | in the law row).
        own = self.controller.spec.parameter_names
        self._params_columns = [
            (i, CONTROLLER_FIELDS.index(n)) for i, n in enumerate(self.tuned_fields) if n not in own
        ]
        self._law_columns = [
            (i, 1 + own.index(n)) for i, n in enumerate(self.tuned_fields) if n in own
        ]
        super().__init__(n_var=len(self.tuned_fields), n_obj=2, xl=low, xu=high)

    def controller_matrix(self, X: np.ndarray | Sequence[float]) -> np.ndarray:
        """(N, 10) controller rows in CONTROLLER_FIELDS order: `base` with the tuned columns
        taken from the (N, n_var) decision vectors X."""
        return self._rows(X, self.base.as_array(), self._params_columns)

    def law_matrix(self, X: np.ndarray | Sequence[float]) -> np.ndarray:
        """(N, LAW_SIZE) law rows: `controller` with its tuned parameters taken from X."""
        return self._rows(X, self.controller.as_array(), self._law_columns)

    @staticmethod
    def _rows(X, template: np.ndarray, columns: list[tuple[int, int]]) -> np.ndarray:
        X = np.atleast_2d(np.asarray(X, dtype=np.float64))
        rows = np.tile(template, (len(X), 1))
        for source, target in columns:
            rows[:, target] = X[:, source]
        return rows

    def decision_vector(
        self, params: ControllerParams, controller: Controller | None = None
    ) -> np.ndarray:
        """The tuned fields of params and controller (default the problem's), in
        `tuned_fields` order."""
        values = {**(controller or self.controller).values}
        return np.array([values.get(n, getattr(params, n, None)) for n in self.tuned_fields])

    def params(self, x: Sequence[float]) -> ControllerParams:
        """The ControllerParams of one decision vector."""
        return ControllerParams(*self.controller_matrix(x)[0])

    def controller_of(self, x: Sequence[float]) -> Controller:
        """The Controller (law and parameters) of one decision vector."""
        return controller_from_row(self.law_matrix(x)[0])

    def objectives(self, param_sets, laws=None) -> np.ndarray:
        """(N, 2) objectives of N controllers (ControllerParams or (N, 10) rows; `laws` as
        simulate_batch's `controllers`, default the problem's controller), penalised for runs
        that do not arrive (see the module docstring); with K Monte Carlo runs, means over the
        K runs of each."""
        rows = np.array(
            [p.as_array() if isinstance(p, ControllerParams) else p for p in param_sets],
            dtype=np.float64,
        )
        k = self.monte_carlo
        if laws is None:
            laws = self.controller
        elif not isinstance(laws, Controller):
            laws = np.repeat(
                np.array([c.as_array() if isinstance(c, Controller) else c for c in laws]),
                k,
                axis=0,
            )
        per_path = []
        failed = False
        unreached_mm: np.ndarray | float = 0.0
        for waypoints, pose, unreached in zip(
            self.waypoints, self.start_poses, self._unreached, strict=True
        ):
            batch = simulate_batch(
                waypoints,
                np.repeat(rows, k, axis=0),  # candidate i's runs are rows i·K .. i·K + K - 1
                start_pose=pose,
                robot=self.robot,
                velocity_window_s=self.velocity_window_s,
                disturbance=self.disturbance,
                seeds=self.run_seeds * len(rows),
                controllers=laws,
                executor=self.executor,
            )
            per_run = np.column_stack([batch.metric(m) for m in self.objective_names])
            per_path.append(per_run.reshape(len(rows), k, 2).mean(axis=1))
            missed = (batch.metric("reached_goal") == 0.0).reshape(len(rows), k)
            failed = failed | missed.any(axis=1)
            reached = np.sum(~np.isnan(batch.arrivals_s), axis=1)
            unreached_mm = unreached_mm + unreached[reached].reshape(len(rows), k).mean(axis=1)
        F = np.mean(per_path, axis=0)
        tie_break = self._shortest_segment_mm * F[failed] / (1.0 + F[failed])
        F[failed] = UNREACHED_PENALTY + np.asarray(unreached_mm)[failed, None] + tie_break
        return F

    def _evaluate(self, X, out, *args, **kwargs) -> None:
        out["F"] = self.objectives(self.controller_matrix(X), self.law_matrix(X))

    def point(self, x: Sequence[float] | np.ndarray, f: Sequence[float] | np.ndarray) -> dict:
        """A front point: {"params": {tuned field: value}, "objectives": {metric: value}}."""
        return {
            "params": {name: float(v) for name, v in zip(self.tuned_fields, x, strict=True)},
            "objectives": {name: float(v) for name, v in zip(self.objective_names, f, strict=True)},
        }

    def path_documents(self) -> list[dict]:
        """The tuning paths as waypoint-file objects {"waypoints", "start_pose"}."""
        return [
            {"waypoints": w.tolist(), "start_pose": list(pose)}
            for w, pose in zip(self.waypoints, self.start_poses, strict=True)
        ]
