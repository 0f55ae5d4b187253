"""The paper's run metrics: cross-track error and velocity errors (read as docs/architecture.md,
"How the paper was read", says)."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

METRIC_KEYS = (
    "avg_cross_track_error_mm",
    "max_cross_track_error_mm",
    "avg_linear_velocity_error_mm_s",
    "avg_command_velocity_error_mm_s",
    "duration_s",
    "reached_goal",
    "n_waypoints",
    "path_length_mm",
    "distance_travelled_mm",
    "steps_right",
    "steps_left",
    "waypoint_arrival_s",
    "final_odometry_error_mm",
)

# Layout of the kernel's summary vector, one slot per scalar the kernel accumulates.
SUMMARY_FIELDS = (
    "avg_cross_track_error_mm",
    "max_cross_track_error_mm",
    "avg_linear_velocity_error_mm_s",
    "avg_command_velocity_error_mm_s",
    "duration_s",
    "reached_goal",
    "distance_travelled_mm",
    "steps_right",
    "steps_left",
    "final_odometry_error_mm",
)


@njit(cache=True)
def cross_track_error(
    x_mm: float, y_mm: float, ax_mm: float, ay_mm: float, ux: float, uy: float, length_mm: float
) -> float:
    """Distance [mm] from (x, y) to the line through the previous and current waypoints.

    The line starts at (ax, ay) with unit direction (ux, uy); a zero-length segment falls back to
    the distance to its point (paper §3; docs/architecture.md).
    """
    dx = x_mm - ax_mm
    dy = y_mm - ay_mm
    if length_mm == 0.0:
        return math.hypot(dx, dy)
    return abs(ux * dy - uy * dx)


def cross_track_errors(
    xy_mm: np.ndarray, waypoints: np.ndarray, waypoint_index: np.ndarray
) -> np.ndarray:
    """Per point, `cross_track_error` to the line through waypoints k - 1 and k [mm].

    Vector form for recorded trajectories: xy_mm (n, 2) [mm], waypoint_index (n,) with k >= 1.
    """
    start = waypoints[waypoint_index - 1]
    along = waypoints[waypoint_index] - start
    length = np.hypot(along[:, 0], along[:, 1])
    offset = xy_mm - start
    unit = along / np.where(length > 0, length, 1.0)[:, None]
    across = np.abs(unit[:, 0] * offset[:, 1] - unit[:, 1] * offset[:, 0])
    return np.where(length > 0, across, np.hypot(offset[:, 0], offset[:, 1]))


def path_length_mm(waypoints: np.ndarray) -> float:
    """Length [mm] of the polyline through the waypoints."""
    return float(np.sum(np.hypot(*np.diff(waypoints, axis=0).T)))


def metrics_dict(summary: np.ndarray, arrivals_s: np.ndarray, waypoints: np.ndarray) -> dict:
    """The run metrics under their JSON keys (METRIC_KEYS order), from one kernel summary row
    and its arrival times."""
    value: dict[str, object] = {name: float(summary[i]) for i, name in enumerate(SUMMARY_FIELDS)}
    value.update(
        reached_goal=bool(value["reached_goal"]),
        n_waypoints=len(waypoints),
        path_length_mm=path_length_mm(waypoints),
        steps_right=int(summary[SUMMARY_FIELDS.index("steps_right")]),
        steps_left=int(summary[SUMMARY_FIELDS.index("steps_left")]),
        waypoint_arrival_s=[float(t) for t in arrivals_s[1:] if not math.isnan(t)],
    )
    return {key: value[key] for key in METRIC_KEYS}
