"""Checking a run's inputs without simulating: path, start pose, velocity window, duration.

`validate_run_inputs` is what the kernel's arguments are built from, and what the web app calls
to accept or refuse a run before it queues it; every bad input raises `InputError(field, rule)`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hilare_core.controller import ControllerParams
from hilare_core.errors import require, require_finite
from hilare_core.metrics import path_length_mm
from hilare_core.paths import default_start_pose, validate_start_pose, validate_waypoints
from hilare_core.robot import RobotSpec

# The longest run the simulator accepts [s].
MAX_DURATION_S = 3600.0


@dataclass(frozen=True)
class RunInputs:
    """A run's validated inputs, in the kernel's terms.

    Attributes:
        waypoints: (n, 2) waypoints [mm].
        start_pose: (x [mm], y [mm], θ [rad]).
        window_ticks: ticks of the measured-velocity window.
        max_ticks: ticks after which the run stops.
    """

    waypoints: np.ndarray
    start_pose: tuple[float, float, float]
    window_ticks: int
    max_ticks: int


def timeout_s(waypoints: np.ndarray, start_pose, v_r_mm_s: float) -> float:
    """Time after which a run that has not arrived stops: 2 × path length / v_r + 20 s."""
    lead_in = math.hypot(waypoints[0, 0] - start_pose[0], waypoints[0, 1] - start_pose[1])
    return 2.0 * (lead_in + path_length_mm(waypoints)) / v_r_mm_s + 20.0


def window_ticks(velocity_window_s: float, robot: RobotSpec) -> int:
    """Ticks of the trailing velocity window; InputError outside dt_s ... 10 s."""
    window = require_finite("velocity_window_s", velocity_window_s)
    require(
        robot.dt_s <= window <= 10.0,
        "velocity_window_s",
        f"must be between dt_s ({robot.dt_s}) and 10 s, got {velocity_window_s}",
    )
    return max(1, int(round(window / robot.dt_s)))


def max_ticks(duration_s: float, robot: RobotSpec) -> int:
    """Ticks of a run of duration_s [s]."""
    return int(math.ceil(duration_s / robot.dt_s))


def validate_run_inputs(
    waypoints,
    start_pose,
    robot: RobotSpec,
    params: ControllerParams,
    velocity_window_s: float,
    max_duration_s: float | None = None,
) -> RunInputs:
    """The inputs of one run, checked; start_pose None is waypoint 0 facing waypoint 1.

    max_duration_s defaults to `timeout_s` of the path, which must not exceed MAX_DURATION_S.
    """
    points = validate_waypoints(waypoints)
    pose = default_start_pose(points) if start_pose is None else validate_start_pose(start_pose)
    if max_duration_s is None:
        timeout = timeout_s(points, pose, params.v_r_mm_s)
        require(
            timeout <= MAX_DURATION_S,
            "waypoints",
            f"path too long: its timeout of {timeout:.0f} s (2 × length / v_r + 20 s) exceeds "
            f"{MAX_DURATION_S:.0f} s",
        )
        max_duration_s = timeout
    duration = require_finite("max_duration_s", max_duration_s)
    require(
        0 < duration <= MAX_DURATION_S,
        "max_duration_s",
        f"must be > 0 and <= {MAX_DURATION_S:.0f} s, got {max_duration_s}",
    )
    return RunInputs(
        waypoints=points,
        start_pose=pose,
        window_ticks=window_ticks(velocity_window_s, robot),
        max_ticks=max_ticks(duration, robot),
    )
