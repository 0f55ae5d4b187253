"""The tick loop: controller every T_lag, step generator and posture update every Δt; Eq. (31).

`simulate` runs one parameter set and returns the full 1 ms trace with the metrics;
`simulate_batch` runs N parameter sets on one path in parallel and returns the metrics only.
Both call the same numba kernel, so a batched row equals the single run bit for bit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit, prange

from hilare_core.constraints import limit_angular, limit_linear, limit_motor
from hilare_core.controller import ControllerParams, kanayama, posture_error, within_transition
from hilare_core.controllers import Controller, controller_from_row
from hilare_core.controllers.ids import (
    KANAYAMA_ID,
    PURE_PURSUIT_ID,
    REGULATED_PURE_PURSUIT_ID,
    TURN_THEN_GO_ID,
)
from hilare_core.controllers.pure_pursuit import pure_pursuit
from hilare_core.controllers.regulated import regulated_pure_pursuit
from hilare_core.controllers.turn_then_go import turn_then_go
from hilare_core.errors import require, require_finite
from hilare_core.metrics import SUMMARY_FIELDS, cross_track_error, metrics_dict, path_length_mm
from hilare_core.paths import default_start_pose, validate_start_pose, validate_waypoints
from hilare_core.robot import RobotSpec, body_velocity, wheel_rates
from hilare_core.stepper import step_wheel, stepped_rate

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
)
DEFAULT_VELOCITY_WINDOW_S = 0.05
_N_SUMMARY = len(SUMMARY_FIELDS)
MAX_DURATION_S = 3600.0
_HEADING_CACHE_SIZE = 4096  # a power of two


@njit(cache=True)
def position_update(
    x_mm: float, y_mm: float, cos_theta: float, sin_theta: float, v_mm_s: float, dt_s: float
) -> tuple[float, float]:
    """(x, y) of P_{i+1} = P_i + Ṗ_i·Δt with Ṗ_i of Eq. (2) at heading θ_i; Eq. (31)."""
    return x_mm + v_mm_s * cos_theta * dt_s, y_mm + v_mm_s * sin_theta * dt_s


@njit(cache=True)
def heading_rad(theta0_rad: float, net_turn_steps: int, turn_per_step_rad: float) -> float:
    """θ after a net (right - left) step count: Eq. (31)'s θ_{i+1} = θ_i + ω_i·Δt, summed.

    By Eq. (30) and (3) each tick's ω_i·Δt is (T_1 - T_2)·d_w·β / (2·w_T), so the sum is the
    net step count times turn_per_step_rad = d_w·β / (2·w_T), without accumulated rounding.
    """
    return theta0_rad + net_turn_steps * turn_per_step_rad


@njit(cache=True)
def _kernel(waypoints, start_pose, robot, ctrl, law, window_ticks, max_ticks, trace):
    """One run. Returns (trace rows, summary vector, arrival time per waypoint).

    trace: a (max_ticks, 12) buffer the rows are written to, or a (0, 12) array for no trace
    (allocated by the caller: numpy maps large buffers in huge pages, numba would not).

    robot: [w_T, d_w, β, Δt, a, ticks per control cycle, ticks per second];
    ctrl: ControllerParams.as_array(); law: Controller.as_array(), the control law (see
    docs/controllers.md). Times are tick / (ticks per second), so 1 ms ticks give times
    without rounding noise.
    """
    w_t, d_w, beta, dt, a_max = robot[0], robot[1], robot[2], robot[3], robot[4]
    control_every = int(robot[5])
    rate = robot[6]
    k1, k2, k3, v_r, omega_r = ctrl[0], ctrl[1], ctrl[2], ctrl[3], ctrl[4]
    v_min, v_max, omega_min, omega_max, d_t = ctrl[5], ctrl[6], ctrl[7], ctrl[8], ctrl[9]

    n_wp = waypoints.shape[0]
    seg_ux = np.zeros(n_wp)
    seg_uy = np.zeros(n_wp)
    seg_len = np.zeros(n_wp)
    for k in range(1, n_wp):
        dx = waypoints[k, 0] - waypoints[k - 1, 0]
        dy = waypoints[k, 1] - waypoints[k - 1, 1]
        seg_len[k] = math.hypot(dx, dy)
        if seg_len[k] > 0.0:
            seg_ux[k] = dx / seg_len[k]
            seg_uy[k] = dy / seg_len[k]
    arrivals = np.full(n_wp, np.nan)
    arrivals[0] = 0.0

    record = trace.shape[0] > 0

    x, y, theta = start_pose[0], start_pose[1], start_pose[2]
    cos_t, sin_t = math.cos(theta), math.sin(theta)
    # The heading takes one value per net step count: a direct-mapped cache of its cos and sin.
    turn_per_step = d_w * beta / (2.0 * w_t)
    net_turn = 0
    cached_turn = np.full(_HEADING_CACHE_SIZE, np.iinfo(np.int64).min)
    cached_cos = np.empty(_HEADING_CACHE_SIZE)
    cached_sin = np.empty(_HEADING_CACHE_SIZE)
    ring_x = np.empty(window_ticks)
    ring_y = np.empty(window_ticks)
    ring_x[0] = x
    ring_y[0] = y
    slot = 0  # tick % window_ticks
    window_s = window_ticks * dt

    k = 1
    reached = False
    unmoved_r = 0.0
    unmoved_l = 0.0
    wheel_r = 0.0
    wheel_l = 0.0
    v_cmd = 0.0
    omega_cmd = 0.0
    steps_r = 0
    steps_l = 0
    cte = cross_track_error(
        x, y, waypoints[0, 0], waypoints[0, 1], seg_ux[1], seg_uy[1], seg_len[1]
    )
    sum_cte = 0.0
    max_cte = 0.0
    sum_vel_err = 0.0
    n_vel = 0
    sum_cmd_err = 0.0
    distance = 0.0
    tick = 0
    until_control = 0  # ticks to the next control instant
    while tick < max_ticks:
        k_before = k
        if until_control == 0:
            until_control = control_every
            # turn_then_go hands over intermediate waypoints at its own distance law[4].
            d_switch = law[4] if law[0] == TURN_THEN_GO_ID else d_t
            while k < n_wp and within_transition(
                x, y, waypoints[k, 0], waypoints[k, 1], d_t if k == n_wp - 1 else d_switch
            ):
                arrivals[k] = tick / rate
                k += 1
            if k == n_wp:
                reached = True
                break
            if law[0] == KANAYAMA_ID:
                x_e, y_e, cos_e, sin_e = posture_error(
                    x, y, cos_t, sin_t, waypoints[k, 0], waypoints[k, 1]
                )
                v_c, omega_c = kanayama(x_e, y_e, cos_e, sin_e, v_r, omega_r, k1, k2, k3)
            elif law[0] == PURE_PURSUIT_ID:
                v_c, omega_c = pure_pursuit(
                    x, y, cos_t, sin_t, waypoints, k, seg_ux, seg_uy, seg_len, v_r, law[1]
                )
            elif law[0] == REGULATED_PURE_PURSUIT_ID:
                v_c, omega_c = regulated_pure_pursuit(
                    x, y, cos_t, sin_t, waypoints, k, seg_ux, seg_uy, seg_len, v_r, v_cmd, law
                )
            else:  # turn_then_go: [id, tolerance, k_turn, k_head, switch, cos(tolerance)]
                _, _, cos_e, sin_e = posture_error(
                    x, y, cos_t, sin_t, waypoints[k, 0], waypoints[k, 1]
                )
                v_c, omega_c = turn_then_go(cos_e, sin_e, v_r, law[5], law[2], law[3])
            v_im = limit_linear(v_c, v_min, v_max)
            omega_im = limit_angular(omega_c, omega_min, omega_max)
            v_cmd, omega_cmd = limit_motor(v_im, omega_im, w_t, a_max)
            wheel_r, wheel_l = wheel_rates(v_cmd, omega_cmd, w_t, d_w)
        until_control -= 1

        unmoved_r, step_r = step_wheel(unmoved_r, wheel_r, dt, beta)
        unmoved_l, step_l = step_wheel(unmoved_l, wheel_l, dt, beta)
        v = 0.0
        omega = 0.0
        if step_r != 0 or step_l != 0:
            steps_r += step_r
            steps_l += step_l
            v, omega = body_velocity(
                stepped_rate(step_r, dt, beta), stepped_rate(step_l, dt, beta), w_t, d_w
            )
            x, y = position_update(x, y, cos_t, sin_t, v, dt)
            if step_r != step_l:
                net_turn += step_r - step_l
                theta = heading_rad(start_pose[2], net_turn, turn_per_step)
                entry = net_turn & (_HEADING_CACHE_SIZE - 1)
                if cached_turn[entry] != net_turn:
                    cached_turn[entry] = net_turn
                    cached_cos[entry] = math.cos(theta)
                    cached_sin[entry] = math.sin(theta)
                cos_t = cached_cos[entry]
                sin_t = cached_sin[entry]
            distance += abs(v) * dt
            k_before = -1  # the pose moved: the cross-track error changes
        if k != k_before:
            cte = cross_track_error(
                x, y, waypoints[k - 1, 0], waypoints[k - 1, 1], seg_ux[k], seg_uy[k], seg_len[k]
            )
        tick += 1

        sum_cte += cte
        if cte > max_cte:
            max_cte = cte
        sum_cmd_err += abs(v_cmd - v_r)
        slot += 1
        if slot == window_ticks:
            slot = 0
        if tick >= window_ticks:
            dx = x - ring_x[slot]
            dy = y - ring_y[slot]
            sum_vel_err += abs(math.sqrt(dx * dx + dy * dy) / window_s - v_r)
            n_vel += 1
        ring_x[slot] = x
        ring_y[slot] = y

        if record:
            i = tick - 1
            trace[i, 0] = tick / rate
            trace[i, 1] = x
            trace[i, 2] = y
            trace[i, 3] = theta
            trace[i, 4] = v
            trace[i, 5] = omega
            trace[i, 6] = v_cmd
            trace[i, 7] = omega_cmd
            trace[i, 8] = steps_r
            trace[i, 9] = steps_l
            trace[i, 10] = k
            trace[i, 11] = cte

    summary = np.zeros(_N_SUMMARY)  # in SUMMARY_FIELDS order
    if tick > 0:
        summary[0] = sum_cte / tick
        summary[3] = sum_cmd_err / tick
    summary[1] = max_cte
    if n_vel > 0:
        summary[2] = sum_vel_err / n_vel
    summary[4] = tick / rate
    summary[5] = 1.0 if reached else 0.0
    summary[6] = distance
    summary[7] = steps_r
    summary[8] = steps_l
    return trace[:tick], summary, arrivals


@njit(cache=True, parallel=True)
def _kernel_batch(waypoints, start_pose, robot, ctrl_sets, law_sets, window_ticks, max_ticks):
    """Runs row i of ctrl_sets with law row i of law_sets for at most max_ticks[i] ticks on one
    path.

    Returns (summaries (N, S), arrivals (N, n)).
    """
    n_sets = ctrl_sets.shape[0]
    no_trace = np.empty((0, 12))
    summaries = np.empty((n_sets, _N_SUMMARY))
    arrivals = np.empty((n_sets, waypoints.shape[0]))
    for i in prange(n_sets):
        _, summary, arrival = _kernel(
            waypoints,
            start_pose,
            robot,
            ctrl_sets[i],
            law_sets[i],
            window_ticks,
            max_ticks[i],
            no_trace,
        )
        summaries[i] = summary
        arrivals[i] = arrival
    return summaries, arrivals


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
    controller: Controller = Controller()

    def column(self, name: str) -> np.ndarray:
        """One trace column by its name in TRACE_COLUMNS."""
        return self.trace[:, TRACE_COLUMNS.index(name)]

    def measured_velocity_mm_s(self) -> np.ndarray:
        """Per tick, the centre's displacement over the trailing velocity window / the window.

        What a camera measures (design.md §4.7) [mm/s]; NaN until the window has filled. The mean
        of |measured - v_r| over the other ticks is `avg_linear_velocity_error_mm_s`.
        """
        window = _window_ticks(self.velocity_window_s, self.robot)
        positions = np.vstack([self.start_pose[:2], self.trace[:, 1:3]])
        speed = np.full(len(self.trace), np.nan)
        moved = positions[window:] - positions[:-window]
        speed[window - 1 :] = np.sqrt(np.sum(moved * moved, axis=1)) / (window * self.robot.dt_s)
        return speed


@dataclass(frozen=True)
class BatchResult:
    """N runs on one path: a summary row and the waypoint arrival times of each."""

    waypoints: np.ndarray
    summaries: np.ndarray
    arrivals_s: np.ndarray

    def metric(self, name: str) -> np.ndarray:
        """One summary metric (a key of SUMMARY_FIELDS) for all N runs, shape (N,)."""
        return self.summaries[:, SUMMARY_FIELDS.index(name)]

    def metrics(self, i: int) -> dict:
        """The metrics of run i, with the same keys and values as `simulate(...).metrics`."""
        return metrics_dict(self.summaries[i], self.arrivals_s[i], self.waypoints)


def timeout_s(waypoints: np.ndarray, start_pose: tuple, v_r_mm_s: float) -> float:
    """Time after which a run that has not arrived stops: 2 × path length / v_r + 20 s."""
    lead_in = math.hypot(waypoints[0, 0] - start_pose[0], waypoints[0, 1] - start_pose[1])
    return 2.0 * (lead_in + path_length_mm(waypoints)) / v_r_mm_s + 20.0


def _check_start_pose(start_pose, waypoints: np.ndarray) -> tuple[float, float, float]:
    return default_start_pose(waypoints) if start_pose is None else validate_start_pose(start_pose)


def _window_ticks(velocity_window_s: float, robot: RobotSpec) -> int:
    window = require_finite("velocity_window_s", velocity_window_s)
    require(
        robot.dt_s <= window <= 10.0,
        "velocity_window_s",
        f"must be between dt_s ({robot.dt_s}) and 10 s, got {velocity_window_s}",
    )
    return max(1, int(round(window / robot.dt_s)))


def _robot_array(robot: RobotSpec) -> np.ndarray:
    return np.array(
        [
            robot.track_width_mm,
            robot.wheel_diameter_mm,
            robot.step_angle_rad,
            robot.dt_s,
            robot.max_linear_mm_s,
            robot.control_every_ticks,
            1.0 / robot.dt_s,
        ]
    )


def _max_ticks(duration_s: float, robot: RobotSpec) -> int:
    return int(math.ceil(duration_s / robot.dt_s))


def kernel_arguments(
    waypoints,
    start_pose,
    robot: RobotSpec,
    params: ControllerParams,
    velocity_window_s: float,
    max_duration_s: float | None = None,
    controller: Controller | None = None,
) -> dict:
    """Validated keyword arguments of the single-run kernel `_kernel`, with a trace buffer.

    max_duration_s defaults to `timeout_s` of the path. The buffer is virtual memory: only the
    rows the run writes are ever mapped in.
    """
    points = validate_waypoints(waypoints)
    pose = _check_start_pose(start_pose, points)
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
    max_ticks = _max_ticks(duration, robot)
    return {
        "waypoints": points,
        "start_pose": np.array(pose),
        "robot": _robot_array(robot),
        "ctrl": params.as_array(),
        "law": (controller or Controller()).as_array(),
        "window_ticks": _window_ticks(velocity_window_s, robot),
        "max_ticks": max_ticks,
        "trace": np.empty((max_ticks, len(TRACE_COLUMNS))),
    }


def simulate(
    waypoints,
    *,
    start_pose=None,
    robot: RobotSpec | None = None,
    params: ControllerParams | None = None,
    velocity_window_s: float = DEFAULT_VELOCITY_WINDOW_S,
    max_duration_s: float | None = None,
    controller: Controller | None = None,
) -> SimulationResult:
    """Track the waypoints from start_pose (default: waypoint 0 facing waypoint 1).

    Args:
        waypoints: (n, 2) waypoints [mm]; waypoint 0 is the start.
        start_pose: (x [mm], y [mm], θ [rad]).
        robot, params: robot and controller fields; default the paper's (Table 1, optimized set).
        velocity_window_s: trailing window of the measured linear velocity [s].
        max_duration_s: stop after this time [s]; default `timeout_s`.
        controller: the control law; default Kanayama's Eq. (7).
    """
    robot = robot or RobotSpec()
    params = params or ControllerParams()
    controller = controller or Controller()
    args = kernel_arguments(
        waypoints, start_pose, robot, params, velocity_window_s, max_duration_s, controller
    )
    trace, summary, arrivals = _kernel(**args)
    return SimulationResult(
        waypoints=args["waypoints"],
        start_pose=tuple(float(v) for v in args["start_pose"]),
        robot=robot,
        params=params,
        velocity_window_s=float(velocity_window_s),
        trace=trace,
        metrics=metrics_dict(summary, arrivals, args["waypoints"]),
        controller=controller,
    )


def simulate_batch(
    waypoints,
    param_sets,
    *,
    start_pose=None,
    robot: RobotSpec | None = None,
    velocity_window_s: float = DEFAULT_VELOCITY_WINDOW_S,
    controllers=None,
    executor=None,
) -> BatchResult:
    """Run many controller parameter sets on one path in parallel; metrics only.

    Args:
        waypoints: (n, 2) waypoints [mm].
        param_sets: a sequence of ControllerParams, or an (N, 10) array whose columns are
            CONTROLLER_FIELDS (rows are validated by building ControllerParams).
        controllers: the control law of every row (a Controller, default Kanayama), or one per
            row (a sequence of Controller, or an (N, LAW_SIZE) array of law rows, validated).
        executor: where the rows run (`hilare_core.executor`); default this process.
    """
    robot = robot or RobotSpec()
    sets = [p if isinstance(p, ControllerParams) else ControllerParams(*p) for p in param_sets]
    require(len(sets) > 0, "param_sets", "needs at least one parameter set")
    laws = _law_rows(controllers, len(sets))
    args = kernel_arguments(waypoints, start_pose, robot, sets[0], velocity_window_s)
    points, pose = args["waypoints"], tuple(args["start_pose"])
    max_ticks = [_max_ticks(timeout_s(points, pose, p.v_r_mm_s), robot) for p in sets]
    batch_args = {
        "waypoints": points,
        "start_pose": args["start_pose"],
        "robot": args["robot"],
        "ctrl_sets": np.array([p.as_array() for p in sets]),
        "law_sets": laws,
        "window_ticks": args["window_ticks"],
        "max_ticks": np.array(max_ticks, dtype=np.int64),
    }
    if executor is None:
        summaries, arrivals = _kernel_batch(**batch_args)
    else:
        summaries, arrivals = executor.run_batch(batch_args)
    return BatchResult(waypoints=points, summaries=summaries, arrivals_s=arrivals)


def _law_rows(controllers, n_sets: int) -> np.ndarray:
    """(n_sets, LAW_SIZE) law rows from None, one Controller, or one per parameter set."""
    if controllers is None or isinstance(controllers, Controller):
        return np.tile((controllers or Controller()).as_array(), (n_sets, 1))
    rows = [c if isinstance(c, Controller) else controller_from_row(c) for c in controllers]
    require(
        len(rows) == n_sets,
        "controllers",
        f"needs one controller per parameter set ({n_sets}), got {len(rows)}",
    )
    return np.array([c.as_array() for c in rows])
