"""What a realtime run shows while it plays: `Pose` events and the metrics they carry.

The run is simulated whole first; `RunningMetrics` then gives the pose at any tick played,
with the running averages of the run's metrics up to there (at the last tick they equal the
run's metrics).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from hilare_core.simulate import SimulationResult

# Pose events carry the positions passed since the previous event, one every this many ticks.
TRAIL_STRIDE_TICKS = 10


@dataclass(frozen=True)
class Pose:
    """Where a realtime run is: the trace row of tick `t_s / dt_s` plus metrics so far.

    Attributes:
        t_s, x_mm, y_mm, theta_rad, v_mm_s, omega_rad_s, cross_track_error_mm: the trace row.
        waypoint_index: the current reference waypoint k (1 ... n_waypoints - 1).
        n_waypoints: waypoints in the path.
        avg_cross_track_error_mm: mean cross-track error up to this tick [mm].
        linear_velocity_error_mm_s: measured minus reference velocity, v_measured - v_r, with
            v_measured over the run's trailing velocity window [mm/s]; None until the window
            has filled.
        avg_linear_velocity_error_mm_s: mean |v_measured - v_r| so far [mm/s]; None likewise.
        command_velocity_error_mm_s: v_cmd - v_r, the constrained command's error [mm/s].
        progress: fraction of the run played, 0-1.
        trail_xy_mm: (m, 2) positions [mm] since the previous pose event, this one included.
    """

    t_s: float
    x_mm: float
    y_mm: float
    theta_rad: float
    v_mm_s: float
    omega_rad_s: float
    waypoint_index: int
    n_waypoints: int
    cross_track_error_mm: float
    avg_cross_track_error_mm: float
    linear_velocity_error_mm_s: float | None
    avg_linear_velocity_error_mm_s: float | None
    command_velocity_error_mm_s: float
    progress: float
    trail_xy_mm: np.ndarray

    def as_dict(self) -> dict:
        """JSON-ready: the trail as a list of [x, y]."""
        return {**asdict(self), "trail_xy_mm": self.trail_xy_mm.tolist()}


class RunningMetrics:
    """Per-tick running values of a simulated run's metrics, for the pose events.

    The velocity error is the core's `measured_velocity_mm_s` (what a camera sees, see
    docs/architecture.md) minus v_r; the averages at the last tick equal the run's metrics.
    """

    def __init__(self, result: SimulationResult) -> None:
        ticks = np.arange(1, len(result.trace) + 1)
        v_r = result.params.v_r_mm_s
        self.avg_cte = np.cumsum(result.column("cross_track_error_mm")) / ticks
        self.command_error = result.column("v_cmd_mm_s") - v_r
        measured = result.measured_velocity_mm_s()
        # Row i is tick i + 1; the leading NaN rows are the ticks before the window filled.
        self.first_velocity_row = int(np.count_nonzero(np.isnan(measured)))
        error = measured[self.first_velocity_row :] - v_r
        self.velocity_error = error
        self.avg_velocity_error = np.cumsum(np.abs(error)) / np.arange(1, len(error) + 1)

    def pose(self, result: SimulationResult, shown: int, ticks: int) -> Pose:
        """The pose at `ticks` played, with the trail since `shown` ticks."""
        row = result.trace[ticks - 1]
        j = ticks - 1 - self.first_velocity_row
        trail_rows = np.append(np.arange(shown, ticks - 1, TRAIL_STRIDE_TICKS), ticks - 1)
        return Pose(
            t_s=float(row[0]),
            x_mm=float(row[1]),
            y_mm=float(row[2]),
            theta_rad=float(row[3]),
            v_mm_s=float(row[4]),
            omega_rad_s=float(row[5]),
            waypoint_index=int(row[10]),
            n_waypoints=len(result.waypoints),
            cross_track_error_mm=float(row[11]),
            avg_cross_track_error_mm=float(self.avg_cte[ticks - 1]),
            linear_velocity_error_mm_s=float(self.velocity_error[j]) if j >= 0 else None,
            avg_linear_velocity_error_mm_s=float(self.avg_velocity_error[j]) if j >= 0 else None,
            command_velocity_error_mm_s=float(self.command_error[ticks - 1]),
            progress=ticks / len(result.trace),
            trail_xy_mm=result.trace[trail_rows, 1:3],
        )
