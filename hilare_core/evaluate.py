"""Score a recorded trajectory with the paper's metrics (docs/evaluate.md).

A trajectory is timestamped poses at any rate, possibly irregular: a real robot's log, an
overhead camera's samples, or this product's own 1 ms run log. `sampled_trajectory_metrics` is
the general case (numpy arrays in, the metrics of `simulate` out, same definitions);
`evaluate_trajectory` adds the start pose, the switch instants and the log's optional columns.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numba import njit

from hilare_core.controller import ControllerParams, within_transition
from hilare_core.errors import InputError, require, require_finite
from hilare_core.metrics import METRIC_KEYS, cross_track_errors, path_length_mm
from hilare_core.paths import validate_start_pose, validate_waypoints
from hilare_core.robot import RobotSpec
from hilare_core.simulate import DEFAULT_VELOCITY_WINDOW_S

REQUIRED_COLUMNS = ("t_s", "x_mm", "y_mm")
# Columns of this product's run log that give the metrics a trajectory alone cannot.
LOG_COLUMNS = ("v_cmd_mm_s", "steps_right", "steps_left", "true_x_mm", "true_y_mm")
# Columns only this product's run log has: a file with all of them is one of its logs.
_RUN_LOG_MARKERS = ("omega_cmd_rad_s", "steps_right", "steps_left", "waypoint_index")
# The parameters that change an evaluation; the others drive the simulated robot only.
EVALUATION_PARAMS = ("d_t_mm", "v_r_mm_s")
MAX_SAMPLES = 5_000_000
MAX_VELOCITY_WINDOW_S = 10.0
# A sample is a switch instant when its time is a whole number of periods within this fraction
# of a period.
_INSTANT_TOLERANCE = 1e-6


@dataclass(frozen=True)
class Trajectory:
    """Timestamped poses [s, mm, mm, rad]: t_s strictly increasing, all values finite.

    Attributes:
        t_s: (n,) sample times [s].
        xy_mm: (n, 2) positions [mm].
        theta_rad: (n,) headings [rad], or None when the log has none.
        columns: the column names of the source, in order.
        extra: the LOG_COLUMNS the source had, each (n,).
    """

    t_s: np.ndarray
    xy_mm: np.ndarray
    theta_rad: np.ndarray | None = None
    columns: tuple[str, ...] = REQUIRED_COLUMNS
    extra: Mapping[str, np.ndarray] = field(default_factory=dict)


@dataclass(frozen=True)
class SampledScore:
    """The metrics of a sampled trajectory and what they were computed from, per point.

    Point 0 is the start (not scored); points 1..n_scored are scored, later points come after
    the arrival at the goal and are ignored.

    Attributes:
        metrics: the keys of `simulate(...).metrics` (METRIC_KEYS); a value the trajectory
            cannot give (no commanded velocity, no step counts, no odometry) is None.
        waypoint_index: (n,) the waypoint each point is scored against (0 where unscored).
        cross_track_error_mm: (n,) [mm], NaN where unscored.
        measured_velocity_mm_s: (n,) displacement over the trailing window / window [mm/s],
            NaN where unscored or where the window reaches back before the start.
        n_scored: the number of scored points.
    """

    metrics: dict
    waypoint_index: np.ndarray
    cross_track_error_mm: np.ndarray
    measured_velocity_mm_s: np.ndarray
    n_scored: int


def make_trajectory(
    t_s,
    x_mm,
    y_mm,
    theta_rad=None,
    *,
    extra: Mapping[str, object] | None = None,
    columns: tuple[str, ...] | None = None,
    where: Callable[[str, int], str] | None = None,
) -> Trajectory:
    """A validated Trajectory from columns of numbers, or InputError naming the column and row.

    where(column, i) names sample i of a column in messages (default `trajectory.t_s[i]`).
    Rules: at least 2 samples, at most MAX_SAMPLES, every value finite, t_s strictly increasing.
    """
    where = where or (lambda column, i: f"trajectory.{column}[{i}]")
    named = {"t_s": t_s, "x_mm": x_mm, "y_mm": y_mm}
    if theta_rad is not None:
        named["theta_rad"] = theta_rad
    named.update(extra or {})
    arrays = {}
    for name, values in named.items():
        try:
            array = np.asarray(values, dtype=np.float64)
        except (TypeError, ValueError):
            raise InputError(f"trajectory.{name}", "must be a list of numbers") from None
        require(array.ndim == 1, f"trajectory.{name}", "must be a list of numbers")
        arrays[name] = array
    n = len(arrays["t_s"])
    require(n >= 2, "trajectory", f"needs at least 2 samples, got {n}")
    require(n <= MAX_SAMPLES, "trajectory", f"allows at most {MAX_SAMPLES} samples, got {n}")
    for name, array in arrays.items():
        require(len(array) == n, f"trajectory.{name}", f"has {len(array)} values, t_s has {n}")
        bad = np.flatnonzero(~np.isfinite(array))
        if len(bad):
            raise InputError(where(name, int(bad[0])), f"must be finite, got {array[bad[0]]}")
    back = np.flatnonzero(np.diff(arrays["t_s"]) <= 0)
    if len(back):
        i = int(back[0]) + 1
        raise InputError(
            where("t_s", i),
            f"must be after the previous sample's {arrays['t_s'][i - 1]:.9g} s "
            f"(time must increase strictly), got {arrays['t_s'][i]:.9g}",
        )
    return Trajectory(
        t_s=arrays.pop("t_s"),
        xy_mm=np.column_stack([arrays.pop("x_mm"), arrays.pop("y_mm")]),
        theta_rad=arrays.pop("theta_rad", None),
        columns=columns or tuple(named),
        extra=arrays,
    )


def parse_trajectory_csv(text: str, source: str = "trajectory") -> Trajectory:
    """A Trajectory from CSV text with a header row holding t_s,x_mm,y_mm (theta_rad optional).

    Other columns are ignored except LOG_COLUMNS, kept in `extra`; blank lines are skipped.
    Messages name the line: `run.csv line 12 x_mm: must be finite, got nan`.
    """
    rows = csv.reader(io.StringIO(text))
    header = [name.strip() for name in next(rows, [])]
    missing = [name for name in REQUIRED_COLUMNS if name not in header]
    require(
        not missing,
        source,
        f"needs columns t_s,x_mm,y_mm (theta_rad optional) in its header row, missing "
        f"{','.join(missing)}; got {','.join(header)!r}",
    )
    wanted = [c for c in (*REQUIRED_COLUMNS, "theta_rad", *LOG_COLUMNS) if c in header]
    index = [header.index(c) for c in wanted]
    cells: list[list[str]] = []
    lines: list[int] = []
    for line_no, row in enumerate(rows, start=2):
        if not any(cell.strip() for cell in row):
            continue
        require(len(row) >= len(header), f"{source} line {line_no}", "has too few columns")
        cells.append([row[i] for i in index])
        lines.append(line_no)
    try:
        table = np.array(cells, dtype=np.float64).reshape(len(cells), len(wanted))
    except ValueError:  # name the first cell that is not a number
        for line_no, row in zip(lines, cells, strict=True):
            for name, cell in zip(wanted, row, strict=True):
                require_finite(f"{source} line {line_no} {name}", cell)
        raise
    column = {name: table[:, j] for j, name in enumerate(wanted)}
    return make_trajectory(
        column.pop("t_s"),
        column.pop("x_mm"),
        column.pop("y_mm"),
        column.pop("theta_rad", None),
        extra=column,
        columns=tuple(header),
        where=lambda name, i: f"{source} line {lines[i]} {name}",
    )


def load_trajectory(path: str | Path) -> Trajectory:
    """A Trajectory from a CSV file (see parse_trajectory_csv)."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(str(path), f"cannot be read ({exc.__class__.__name__})") from None
    return parse_trajectory_csv(text, str(path))


def default_switch_period_s(trajectory: Trajectory) -> float | None:
    """The control period T_lag when the trajectory is this product's own run log (it has the
    log's command, step and waypoint columns), else None: Eq. (8) is then tested at every
    sample."""
    if set(_RUN_LOG_MARKERS) <= set(trajectory.columns):
        return RobotSpec().control_period_s
    return None


def switch_instants(t_s: np.ndarray, period_s: float | None) -> np.ndarray:
    """(n,) bool: the samples at which Eq. (8) is tested.

    Every sample when period_s is None; otherwise the samples at whole multiples of period_s on
    the trajectory's clock (within 1e-6 of a period, plus the clock's rounding), where a
    controller started at t = 0 s and cycling every period_s tests it.
    """
    if period_s is None:
        return np.ones(len(t_s), dtype=bool)
    period = require_finite("switch_period_s", period_s)
    require(period > 0, "switch_period_s", f"must be > 0, got {period_s}")
    cycles = t_s / period
    tolerance = _INSTANT_TOLERANCE + 4.0 * np.spacing(np.abs(t_s)) / period
    return np.abs(cycles - np.round(cycles)) <= tolerance


@njit(cache=True)
def _switch_along(xy_mm, instants, waypoints, d_t_mm):
    """The waypoint switch Eq. (8) along the points, as the kernel applies it.

    At each switch instant i every waypoint within d_T is passed (several may be); the current
    waypoint after instant i is the one point i + 1 is scored against. Returns (waypoint index
    per point, index of the instant each waypoint was passed at or -1, last scored point,
    reached).
    """
    n = xy_mm.shape[0]
    n_wp = waypoints.shape[0]
    segment = np.zeros(n, np.int64)
    passed_at = np.full(n_wp, -1, np.int64)
    passed_at[0] = 0
    k = 1
    for i in range(n):
        if instants[i]:
            while k < n_wp and within_transition(
                xy_mm[i, 0], xy_mm[i, 1], waypoints[k, 0], waypoints[k, 1], d_t_mm
            ):
                passed_at[k] = i
                k += 1
            if k == n_wp:
                return segment, passed_at, i, True
        if i + 1 < n:
            segment[i + 1] = k
    return segment, passed_at, n - 1, False


def sampled_trajectory_metrics(
    t_s: np.ndarray,
    xy_mm: np.ndarray,
    waypoints: np.ndarray,
    *,
    d_t_mm: float,
    v_r_mm_s: float,
    velocity_window_s: float = DEFAULT_VELOCITY_WINDOW_S,
    instants: np.ndarray | None = None,
) -> SampledScore:
    """The paper's metrics of a sampled trajectory, with the simulator's definitions.

    Serves any pose samples: a recorded log, a camera's view of a run, the simulator's ticks.
    Point 0 is the start. Eq. (8) is tested at the `instants` (default every point); a point is
    scored against the waypoint current after the instants before it; scoring stops at the
    instant the last waypoint comes within d_T. Each scored point i stands for the interval
    (t[i-1], t[i]] and is weighted by its length, so 1 ms ticks give the simulator's plain means
    (docs/evaluate.md). The measured velocity at point i is |p(t_i) - p(t_i - window)| / window,
    p interpolated linearly between points, defined where t_i - window >= t[0].

    Args:
        t_s: (n,) strictly increasing times [s], n >= 2 (see make_trajectory).
        xy_mm: (n, 2) positions [mm].
        waypoints: (m, 2) waypoints [mm]; waypoint 0 is the start of the path.
        d_t_mm: transition distance d_T [mm]; v_r_mm_s: reference velocity [mm/s].
        velocity_window_s: trailing window of the measured velocity [s].
        instants: (n,) bool, the switch instants (see switch_instants).
    """
    points = validate_waypoints(waypoints)
    window = require_finite("velocity_window_s", velocity_window_s)
    require(
        0 < window <= MAX_VELOCITY_WINDOW_S,
        "velocity_window_s",
        f"must be > 0 and <= {MAX_VELOCITY_WINDOW_S:g} s, got {velocity_window_s}",
    )
    d_t = require_finite("d_t_mm", d_t_mm)
    require(d_t > 0, "d_t_mm", f"must be > 0, got {d_t_mm}")
    v_r = require_finite("v_r_mm_s", v_r_mm_s)
    xy = np.ascontiguousarray(xy_mm, dtype=np.float64)
    require(xy.ndim == 2 and xy.shape[1] == 2, "trajectory", "positions must be (n, 2) [mm]")
    t_s = make_trajectory(t_s, xy[:, 0], xy[:, 1]).t_s
    instants = np.ones(len(t_s), dtype=bool) if instants is None else np.asarray(instants, bool)
    require(instants.shape == t_s.shape, "instants", f"must be {len(t_s)} flags, one a sample")
    segment, passed_at, end, reached = _switch_along(xy, instants, points, d_t)

    scored = slice(1, end + 1)
    weight = np.diff(t_s[: end + 1])
    cte = np.full(len(t_s), np.nan)
    cte[scored] = cross_track_errors(xy[scored], points, segment[scored])

    back_s = t_s[scored] - window
    valid = back_s >= t_s[0] - 1e-9 * max(1.0, abs(t_s[0]))
    back_s = np.maximum(back_s, t_s[0])
    moved = xy[scored] - np.column_stack(
        [np.interp(back_s, t_s, xy[:, 0]), np.interp(back_s, t_s, xy[:, 1])]
    )
    speed = np.full(len(t_s), np.nan)
    speed[scored] = np.where(valid, np.hypot(moved[:, 0], moved[:, 1]) / window, np.nan)

    metrics = {
        "avg_cross_track_error_mm": _weighted_mean(cte[scored], weight),
        "max_cross_track_error_mm": float(np.max(cte[scored])) if end > 0 else None,
        "avg_linear_velocity_error_mm_s": _weighted_mean(
            np.abs(speed[scored] - v_r)[valid], weight[valid]
        ),
        "avg_command_velocity_error_mm_s": None,
        "duration_s": float(t_s[end] - t_s[0]),
        "reached_goal": bool(reached),
        "n_waypoints": len(points),
        "path_length_mm": path_length_mm(points),
        "distance_travelled_mm": float(np.sum(np.hypot(*np.diff(xy[: end + 1], axis=0).T))),
        "steps_right": None,
        "steps_left": None,
        "waypoint_arrival_s": [float(t_s[i] - t_s[0]) for i in passed_at[1:] if i >= 0],
        "final_odometry_error_mm": None,
    }
    return SampledScore(
        metrics={key: metrics[key] for key in METRIC_KEYS},
        waypoint_index=segment,
        cross_track_error_mm=cte,
        measured_velocity_mm_s=speed,
        n_scored=end,
    )


def _weighted_mean(values: np.ndarray, weights: np.ndarray) -> float | None:
    total = float(np.sum(weights))
    return float(np.dot(values, weights) / total) if total > 0 else None


def evaluate_trajectory(
    trajectory: Trajectory,
    waypoints,
    *,
    start_pose=None,
    params: ControllerParams | None = None,
    velocity_window_s: float = DEFAULT_VELOCITY_WINDOW_S,
    switch_period_s: float | None = None,
) -> SampledScore:
    """Score a recorded trajectory against waypoints with the paper's metrics.

    Args:
        trajectory: the samples (make_trajectory, parse_trajectory_csv, load_trajectory).
        waypoints: (m, 2) waypoints [mm].
        start_pose: (x [mm], y [mm], θ [rad]), the pose at t = 0 s of the trajectory's clock,
            prepended as point 0 (the trajectory must then start after 0); default the first
            sample is the start.
        params: d_t_mm and v_r_mm_s are used; default the paper's.
        velocity_window_s: trailing window of the measured velocity [s].
        switch_period_s: test Eq. (8) only at the multiples of switch_period_s on the
            trajectory's clock (the robot's control instants); default at every sample.

    The result's per-point arrays include the start pose as point 0 when given. Where the
    trajectory has the run log's v_cmd_mm_s / steps_* columns, the command velocity error and
    the step counts are filled in from them. Where it has the run log's true_x_mm / true_y_mm,
    the metrics are measured on that true pose, as the simulator's are, and x_mm / y_mm (the
    robot's estimate) give the final odometry error.
    """
    params = params or ControllerParams()
    t_s, xy = trajectory.t_s, trajectory.xy_mm
    has_true = "true_x_mm" in trajectory.extra and "true_y_mm" in trajectory.extra
    if has_true:
        xy = np.column_stack([trajectory.extra["true_x_mm"], trajectory.extra["true_y_mm"]])
    measured = xy
    offset = 0
    if start_pose is not None:
        pose = validate_start_pose(start_pose)
        require(
            t_s[0] > 0,
            "start_pose",
            f"is the pose at t = 0 s, but the trajectory starts at {t_s[0]:g} s",
        )
        t_s = np.concatenate([[0.0], t_s])
        xy = np.vstack([pose[:2], xy])
        offset = 1
    score = sampled_trajectory_metrics(
        t_s,
        xy,
        waypoints,
        d_t_mm=params.d_t_mm,
        v_r_mm_s=params.v_r_mm_s,
        velocity_window_s=velocity_window_s,
        instants=switch_instants(t_s, switch_period_s),
    )
    rows = slice(1 - offset, score.n_scored + 1 - offset)  # the scored points' samples
    metrics = dict(score.metrics)
    if "v_cmd_mm_s" in trajectory.extra and score.n_scored > 0:
        error = np.abs(trajectory.extra["v_cmd_mm_s"][rows] - params.v_r_mm_s)
        metrics["avg_command_velocity_error_mm_s"] = _weighted_mean(
            error, np.diff(t_s)[: score.n_scored]
        )
    for name in ("steps_right", "steps_left"):
        if name in trajectory.extra:
            last = trajectory.extra[name][rows]
            metrics[name] = int(round(last[-1])) if len(last) else 0
    if has_true:
        gap = trajectory.xy_mm[rows] - measured[rows]
        metrics["final_odometry_error_mm"] = float(np.hypot(*gap[-1])) if len(gap) else 0.0
    return SampledScore(
        metrics=metrics,
        waypoint_index=score.waypoint_index,
        cross_track_error_mm=score.cross_track_error_mm,
        measured_velocity_mm_s=score.measured_velocity_mm_s,
        n_scored=score.n_scored,
    )
