"""What a simulation returns: the run's trace with its metrics (`SimulationResult`), or the
metrics of many runs (`BatchResult`), and the columns of the trace."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hilare_core.controller import ControllerParams
from hilare_core.controllers import Controller
from hilare_core.disturbance import DRAWN_FIELDS, DisturbanceProfile
from hilare_core.metrics import SUMMARY_FIELDS, metrics_dict
from hilare_core.robot import RobotSpec
from hilare_core.run_inputs import window_ticks

TRACE_COLUMNS = (
    "t_s",
    "x_mm",
    "y_mm",
    "theta_rad",
    "v_mm_s",
    "omega_rad_s",
    "v_cmd_mm_s",
    "omega_cmd_rad_s",
    "steps_right",
    "steps_left",
    "waypoint_index",
    "cross_track_error_mm",
    "true_x_mm",
    "true_y_mm",
    "true_theta_rad",
)


@dataclass(frozen=True)
class SimulationResult:
    """One run: its inputs, the per-tick trace (rows = ticks, columns = TRACE_COLUMNS), metrics."""

    waypoints: np.ndarray
    start_pose: tuple[float, float, float]
    robot: RobotSpec
    params: ControllerParams
    velocity_window_s: float
    trace: np.ndarray
    metrics: dict
    disturbance: DisturbanceProfile = DisturbanceProfile()
    seed: int = 0
    drawn: dict | None = None
    controller: Controller = Controller()

    @property
    def drawn_values(self) -> dict:
        """What the seed drew (DRAWN_FIELDS); a result built without `drawn` is an ideal run,
        whose values are the nominal start pose and robot."""
        if self.drawn is not None:
            return self.drawn
        nominal = (
            *self.start_pose,
            self.robot.wheel_diameter_mm,
            self.robot.wheel_diameter_mm,
            self.robot.track_width_mm,
        )
        return drawn_dict(np.array(nominal))

    @property
    def true_start_pose(self) -> tuple[float, float, float]:
        """The pose the robot really started from (the start pose in ideal runs)."""
        return tuple(self.drawn_values[name] for name in DRAWN_FIELDS[:3])

    def column(self, name: str) -> np.ndarray:
        """One trace column by its name in TRACE_COLUMNS."""
        return self.trace[:, TRACE_COLUMNS.index(name)]

    def measured_velocity_mm_s(self) -> np.ndarray:
        """Per tick, the true centre's displacement over the trailing velocity window / the window.

        What an exact camera at every tick measures [mm/s]; NaN until the window has filled.
        Without a camera in the profile, the mean of |measured - v_r| over the other ticks is
        `avg_linear_velocity_error_mm_s` (docs/experiment.md).
        """
        window = window_ticks(self.velocity_window_s, self.robot)
        true_xy = [TRACE_COLUMNS.index("true_x_mm"), TRACE_COLUMNS.index("true_y_mm")]
        positions = np.vstack([self.true_start_pose[:2], self.trace[:, true_xy]])
        speed = np.full(len(self.trace), np.nan)
        moved = positions[window:] - positions[:-window]
        speed[window - 1 :] = np.sqrt(np.sum(moved * moved, axis=1)) / (window * self.robot.dt_s)
        return speed


@dataclass(frozen=True)
class BatchResult:
    """N runs on one path: a summary row, the waypoint arrival times, the drawn values
    (DRAWN_FIELDS) and the seed of each."""

    waypoints: np.ndarray
    summaries: np.ndarray
    arrivals_s: np.ndarray
    drawn: np.ndarray
    seeds: np.ndarray

    def metric(self, name: str) -> np.ndarray:
        """One summary metric (a key of SUMMARY_FIELDS) for all N runs, shape (N,)."""
        return self.summaries[:, SUMMARY_FIELDS.index(name)]

    def metrics(self, i: int) -> dict:
        """The metrics of run i, with the same keys and values as `simulate(...).metrics`."""
        return metrics_dict(self.summaries[i], self.arrivals_s[i], self.waypoints)

    def drawn_values(self, i: int) -> dict:
        """What run i's seed drew (DRAWN_FIELDS), as `simulate(...).drawn`."""
        return drawn_dict(self.drawn[i])


def drawn_dict(values: np.ndarray) -> dict:
    """The kernel's drawn values under DRAWN_FIELDS."""
    return {name: float(v) for name, v in zip(DRAWN_FIELDS, values, strict=True)}
