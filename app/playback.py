"""What a realtime run shows while it plays: `Pose` events and the metrics they carry.

The run is simulated whole first; `RunningMetrics` then gives the pose at any tick played,
with the running averages of the run's metrics up to there (at the last tick they equal the
run's metrics). A pose carries the robot's estimate (Eq. 31 from its step counts) and its true
pose; the live metrics are what the run's camera sees of the true pose (docs/experiment.md).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from hilare_core.metrics import cross_track_errors
from hilare_core.randomness import normal_pair, seed_state, substream
from hilare_core.results import SimulationResult
from hilare_core.run_inputs import window_ticks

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
        true_x_mm, true_y_mm, true_theta_rad: the true pose (the estimate's in ideal runs).
        true_trail_xy_mm: (m, 2) true positions [mm] of the same ticks as `trail_xy_mm`.
        disturbed: the run's true pose may differ from its estimate (a profile with errors).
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
    true_x_mm: float | None = None
    true_y_mm: float | None = None
    true_theta_rad: float | None = None
    true_trail_xy_mm: np.ndarray | None = None
    disturbed: bool = False

    def robot_pose(self) -> tuple[float, float, float]:
        """Where the robot is drawn: its true pose in a disturbed run, else the estimate."""
        x, y, theta = self.true_x_mm, self.true_y_mm, self.true_theta_rad
        if self.disturbed and x is not None and y is not None and theta is not None:
            return x, y, theta
        return self.x_mm, self.y_mm, self.theta_rad

    def as_dict(self) -> dict:
        """JSON-ready: the trails as lists of [x, y]."""
        true_trail = None if self.true_trail_xy_mm is None else self.true_trail_xy_mm.tolist()
        return {
            **asdict(self),
            "trail_xy_mm": self.trail_xy_mm.tolist(),
            "true_trail_xy_mm": true_trail,
        }


def camera_every_ticks(result: SimulationResult) -> int | None:
    """Ticks between the run's camera frames, or None when its profile has no camera: one frame
    every round(1 / (camera_rate_hz · dt)) ticks (every tick for a noise-only camera), the first
    at t = 0 (docs/experiment.md)."""
    profile = result.disturbance
    every = 1
    if profile.camera_rate_hz > 0:
        every = max(1, round(1.0 / (profile.camera_rate_hz * result.robot.dt_s)))
    return every if every > 1 or profile.camera_noise_mm > 0 else None


def camera_noise_mm(result: SimulationResult, n_frames: int) -> np.ndarray:
    """(n_frames, 2) x, y noise [mm] of the camera's frames 0, 1, ... of the run: the kernel's
    camera stream (docs/experiment.md), derived from the seed after the six per-run draws."""
    sigma = result.disturbance.camera_noise_mm
    noise = np.zeros((n_frames, 2))
    if sigma <= 0:
        return noise
    state = _u64(seed_state(result.seed))
    for _ in range(3):  # start x, y, heading, right and left wheel, track
        state = _u64(normal_pair(state)[0])
    state = _u64(substream(state, 3))
    for j in range(n_frames):
        drawn, noise[j, 0], noise[j, 1] = normal_pair(state)
        state = _u64(drawn)
    return sigma * noise


def _u64(state: int | np.integer) -> np.uint64:
    """A generator state as numba returns it to Python (an int, maybe negative) back to the
    uint64 it is."""
    return np.uint64(int(state) & 0xFFFF_FFFF_FFFF_FFFF)


class RunningMetrics:
    """Per-tick running values of a simulated run's metrics, for the pose events.

    The velocity error is the core's `measured_velocity_mm_s` (the true pose seen at every
    tick, see docs/architecture.md) minus v_r; the averages at the last tick equal the run's
    metrics. Under a profile with a camera the values are those of its frames, each held until
    the next: the cross-track error of the frame's measured position and the velocity over the
    frames of the window (`camera_every_ticks`). The camera's noise, drawn inside the kernel,
    is reproduced from the seed (`camera_noise_mm`), so the averages at the last tick equal
    the run's metrics.
    """

    def __init__(self, result: SimulationResult) -> None:
        v_r = result.params.v_r_mm_s
        self.command_error = result.column("v_cmd_mm_s") - v_r
        self.disturbed = not result.disturbance.is_ideal
        every = camera_every_ticks(result)
        if every is None:
            self.cte = result.column("cross_track_error_mm")
            self.avg_cte = np.cumsum(self.cte) / np.arange(1, len(self.cte) + 1)
            self.velocity_error = result.measured_velocity_mm_s() - v_r
            self.avg_velocity_error = _running_mean_abs(self.velocity_error)
        else:
            self._camera_view(result, every)

    def _camera_view(self, result: SimulationResult, every: int) -> None:
        """The values of the newest frame at every row (before the first frame, the tick's
        exact cross-track error and no velocity)."""
        n = len(result.trace)
        v_r = result.params.v_r_mm_s
        frames = np.arange(every - 1, n, every)  # the rows of frames 1, 2, ...
        newest = np.arange(1, n + 1) // every  # frames taken by row i (tick i + 1); 0: the start
        cte_exact = result.column("cross_track_error_mm")
        xy = np.vstack([result.true_start_pose[:2], result.trace[frames, 12:14]])
        xy += camera_noise_mm(result, len(xy))  # row j: frame j, frame 0 at t = 0
        segment = result.trace[frames, 10].astype(np.int64)
        seen = np.concatenate([[np.nan], cross_track_errors(xy[1:], result.waypoints, segment)])
        avg_seen = np.concatenate([[np.nan], np.cumsum(seen[1:]) / np.arange(1, len(frames) + 1)])
        before = newest == 0
        self.cte = np.where(before, cte_exact, seen[newest])
        self.avg_cte = np.where(
            before, np.cumsum(cte_exact) / np.arange(1, n + 1), avg_seen[newest]
        )
        window = max(1, round(window_ticks(result.velocity_window_s, result.robot) / every))
        error = np.full(len(xy), np.nan)
        moved = xy[window:] - xy[:-window]
        error[window:] = np.hypot(moved[:, 0], moved[:, 1]) / (window * every * result.robot.dt_s)
        error -= v_r
        self.velocity_error = error[newest]
        self.avg_velocity_error = _running_mean_abs(error)[newest]

    def pose(self, result: SimulationResult, shown: int, ticks: int) -> Pose:
        """The pose at `ticks` played, with the trail since `shown` ticks."""
        i = ticks - 1
        row = result.trace[i]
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
            cross_track_error_mm=float(self.cte[i]),
            avg_cross_track_error_mm=float(self.avg_cte[i]),
            linear_velocity_error_mm_s=_number(self.velocity_error[i]),
            avg_linear_velocity_error_mm_s=_number(self.avg_velocity_error[i]),
            command_velocity_error_mm_s=float(self.command_error[i]),
            progress=ticks / len(result.trace),
            trail_xy_mm=result.trace[trail_rows, 1:3],
            true_x_mm=float(row[12]),
            true_y_mm=float(row[13]),
            true_theta_rad=float(row[14]),
            true_trail_xy_mm=result.trace[trail_rows, 12:14],
            disturbed=self.disturbed,
        )


def _running_mean_abs(values: np.ndarray) -> np.ndarray:
    """Running mean of |values| over the non-NaN ones so far (NaN before the first)."""
    valid = ~np.isnan(values)
    count = np.cumsum(valid)
    total = np.cumsum(np.where(valid, np.abs(values), 0.0))
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(count > 0, total / count, np.nan)


def _number(value: float) -> float | None:
    return None if np.isnan(value) else float(value)
