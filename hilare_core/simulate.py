"""The tick loop: controller every T_lag, step generator and posture update every Δt; Eq. (31).

`simulate` runs one parameter set and returns the full 1 ms trace with the metrics;
`simulate_batch` runs N parameter sets on one path in parallel and returns the metrics only
(`hilare_core.results`).
Both call the same numba kernel, so a batched row equals the single run bit for bit.
"""

from __future__ import annotations

import math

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
from hilare_core.disturbance import (
    DRAWN_FIELDS,
    get_disturbance,
    validate_seed,
)
from hilare_core.errors import require
from hilare_core.metrics import SUMMARY_FIELDS, cross_track_error, metrics_dict
from hilare_core.randomness import normal_pair, seed_state, substream, uniform
from hilare_core.results import TRACE_COLUMNS, BatchResult, SimulationResult, drawn_dict
from hilare_core.robot import RobotSpec, body_velocity, wheel_rates
from hilare_core.run_inputs import max_ticks, timeout_s, validate_run_inputs
from hilare_core.stepper import step_wheel, stepped_rate

DEFAULT_VELOCITY_WINDOW_S = 0.05
_N_SUMMARY = len(SUMMARY_FIELDS)
_N_COLUMNS = len(TRACE_COLUMNS)
_N_DRAWN = len(DRAWN_FIELDS)
_SQRT_3 = math.sqrt(3.0)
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
def rotate(cos_theta: float, sin_theta: float, turn_rad: float) -> tuple[float, float]:
    """(cos, sin) of θ + turn from those of θ, for a turn of a few steps (|turn| < 0.01 rad:
    the series below are then exact to the last bit); Eq. (31)'s θ_{i+1} = θ_i + ω_i·Δt."""
    t2 = turn_rad * turn_rad
    cos_turn = 1.0 - t2 * (0.5 - t2 * (1.0 / 24.0 - t2 / 720.0))
    sin_turn = turn_rad * (1.0 - t2 * (1.0 / 6.0 - t2 * (1.0 / 120.0 - t2 / 5040.0)))
    return (
        cos_theta * cos_turn - sin_theta * sin_turn,
        sin_theta * cos_turn + cos_theta * sin_turn,
    )


@njit(cache=True)
def _kernel(
    waypoints, start_pose, robot, ctrl, law, window_ticks, max_ticks, trace, disturbance, seed
):
    """One run. Returns (trace rows, summary vector, arrival time per waypoint, drawn values).

    trace: a (max_ticks, 15) buffer the rows are written to, or a (0, 15) array for no trace
    (allocated by the caller: numpy maps large buffers in huge pages, numba would not).

    robot: [w_T, d_w, β, Δt, a, ticks per control cycle, ticks per second];
    ctrl: ControllerParams.as_array(); law: Controller.as_array(), the control law (see
    docs/controllers.md). Times are tick / (ticks per second), so 1 ms ticks give times
    without rounding noise.

    disturbance: DisturbanceProfile.as_array(); seed: the run's seed (int64 >= 0). The
    controller sees only the estimate (x, y, θ) of Eq. (31); the true pose (tx, ty, tθ) moves
    by what the wheels really did, and the metrics are what the camera sees of it
    (docs/experiment.md). drawn: the values of DRAWN_FIELDS.
    """
    w_t, d_w, beta, dt, a_max = robot[0], robot[1], robot[2], robot[3], robot[4]
    control_every = int(robot[5])
    rate = robot[6]
    k1, k2, k3, v_r, omega_r = ctrl[0], ctrl[1], ctrl[2], ctrl[3], ctrl[4]
    v_min, v_max, omega_min, omega_max, d_t = ctrl[5], ctrl[6], ctrl[7], ctrl[8], ctrl[9]

    # Per-run draws, then one stream per per-step source (docs/experiment.md).
    rng = seed_state(seed)
    rng, n_x, n_y = normal_pair(rng)
    rng, n_theta, n_right = normal_pair(rng)
    rng, n_left, n_track = normal_pair(rng)
    rng_slip = substream(rng, 1)
    rng_loss = substream(rng, 2)
    rng_camera = substream(rng, 3)
    tx = start_pose[0] + disturbance[0] * n_x
    ty = start_pose[1] + disturbance[0] * n_y
    ttheta = start_pose[2] + disturbance[1] * n_theta
    d_right = d_w * (1.0 + disturbance[2] * n_right)
    d_left = d_w * (1.0 + disturbance[2] * n_left)
    w_true = w_t * (1.0 + disturbance[3] * n_track)
    drawn = np.array([tx, ty, ttheta, d_right, d_left, w_true])
    rim_right = beta * d_right / 2.0  # true travel of one step [mm]
    rim_left = beta * d_left / 2.0
    slip_half_width = _SQRT_3 * disturbance[4]
    loss_per_rad_s = disturbance[5] * d_w / (2.0 * a_max)  # P / ω_max, ω_max of Eq. (17)
    dynamics = False
    for j in range(6):
        dynamics = dynamics or disturbance[j] > 0.0
    camera_every = 1
    if disturbance[6] > 0.0:
        camera_every = max(1, int(round(rate / disturbance[6])))
    camera_noise = disturbance[7]
    camera = camera_every > 1 or camera_noise > 0.0
    camera_window = max(1, int(round(window_ticks / camera_every)))  # in camera frames
    camera_window_s = camera_window * camera_every * dt
    tcos, tsin = math.cos(ttheta), math.sin(ttheta)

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
    ring_x[0] = tx
    ring_y[0] = ty
    if camera:  # the camera's first frame, at tick 0
        rng_camera, n_x, n_y = normal_pair(rng_camera)
        ring_x[0] = tx + camera_noise * n_x
        ring_y[0] = ty + camera_noise * n_y
    slot = 0  # tick % window_ticks, or the camera frame % camera_window
    window_s = window_ticks * dt
    until_frame = camera_every
    n_frames = 0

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
        tx, ty, waypoints[0, 0], waypoints[0, 1], seg_ux[1], seg_uy[1], seg_len[1]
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
            if dynamics:  # what the wheels really did
                travel_r = 0.0
                if step_r != 0:
                    travel_r = step_r * rim_right
                    if slip_half_width > 0.0:
                        rng_slip, u = uniform(rng_slip)
                        travel_r *= 1.0 + slip_half_width * (2.0 * u - 1.0)
                    if loss_per_rad_s > 0.0:
                        rng_loss, u = uniform(rng_loss)
                        if u < loss_per_rad_s * abs(wheel_r):
                            travel_r = 0.0
                travel_l = 0.0
                if step_l != 0:
                    travel_l = step_l * rim_left
                    if slip_half_width > 0.0:
                        rng_slip, u = uniform(rng_slip)
                        travel_l *= 1.0 + slip_half_width * (2.0 * u - 1.0)
                    if loss_per_rad_s > 0.0:
                        rng_loss, u = uniform(rng_loss)
                        if u < loss_per_rad_s * abs(wheel_l):
                            travel_l = 0.0
                travel = 0.5 * (travel_r + travel_l)
                tx += travel * tcos
                ty += travel * tsin
                turn = (travel_r - travel_l) / w_true
                if turn != 0.0:
                    ttheta += turn
                    tcos, tsin = rotate(tcos, tsin, turn)
                distance += abs(travel)
            else:
                tx, ty, ttheta = x, y, theta
                distance += abs(v) * dt
            k_before = -1  # the pose moved: the cross-track error changes
        if k != k_before and (record or not camera):  # a camera measures its own frames
            cte = cross_track_error(
                tx, ty, waypoints[k - 1, 0], waypoints[k - 1, 1], seg_ux[k], seg_uy[k], seg_len[k]
            )
        tick += 1

        sum_cmd_err += abs(v_cmd - v_r)
        if not camera:  # the true pose, exactly, at every tick
            sum_cte += cte
            if cte > max_cte:
                max_cte = cte
            slot += 1
            if slot == window_ticks:
                slot = 0
            if tick >= window_ticks:
                dx = tx - ring_x[slot]
                dy = ty - ring_y[slot]
                sum_vel_err += abs(math.sqrt(dx * dx + dy * dy) / window_s - v_r)
                n_vel += 1
            ring_x[slot] = tx
            ring_y[slot] = ty
        else:
            until_frame -= 1
            if until_frame == 0:  # a camera frame: the true pose plus noise
                until_frame = camera_every
                n_frames += 1
                mx, my = tx, ty
                if camera_noise > 0.0:
                    rng_camera, n_x, n_y = normal_pair(rng_camera)
                    mx += camera_noise * n_x
                    my += camera_noise * n_y
                seen = cross_track_error(
                    mx,
                    my,
                    waypoints[k - 1, 0],
                    waypoints[k - 1, 1],
                    seg_ux[k],
                    seg_uy[k],
                    seg_len[k],
                )
                sum_cte += seen
                if seen > max_cte:
                    max_cte = seen
                slot += 1
                if slot == camera_window:
                    slot = 0
                if n_frames >= camera_window:
                    dx = mx - ring_x[slot]
                    dy = my - ring_y[slot]
                    sum_vel_err += abs(math.sqrt(dx * dx + dy * dy) / camera_window_s - v_r)
                    n_vel += 1
                ring_x[slot] = mx
                ring_y[slot] = my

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
            trace[i, 12] = tx
            trace[i, 13] = ty
            trace[i, 14] = ttheta

    summary = np.zeros(_N_SUMMARY)  # in SUMMARY_FIELDS order
    if tick > 0:
        if not camera:
            summary[0] = sum_cte / tick
        elif n_frames > 0:
            summary[0] = sum_cte / n_frames
        summary[3] = sum_cmd_err / tick
    summary[1] = max_cte
    if n_vel > 0:
        summary[2] = sum_vel_err / n_vel
    summary[4] = tick / rate
    summary[5] = 1.0 if reached else 0.0
    summary[6] = distance
    summary[7] = steps_r
    summary[8] = steps_l
    summary[9] = math.hypot(tx - x, ty - y)
    return trace[:tick], summary, arrivals, drawn


@njit(cache=True, parallel=True)
def _kernel_batch(
    waypoints, start_pose, robot, ctrl_sets, law_sets, window_ticks, max_ticks, disturbance, seeds
):
    """Runs row i of ctrl_sets with law row i of law_sets and seed seeds[i] for at most
    max_ticks[i] ticks on one path.

    Returns (summaries (N, S), arrivals (N, n), drawn (N, len(DRAWN_FIELDS))).
    """
    n_sets = ctrl_sets.shape[0]
    no_trace = np.empty((0, _N_COLUMNS))
    summaries = np.empty((n_sets, _N_SUMMARY))
    arrivals = np.empty((n_sets, waypoints.shape[0]))
    drawn = np.empty((n_sets, _N_DRAWN))
    for i in prange(n_sets):
        _, summary, arrival, values = _kernel(
            waypoints,
            start_pose,
            robot,
            ctrl_sets[i],
            law_sets[i],
            window_ticks,
            max_ticks[i],
            no_trace,
            disturbance,
            seeds[i],
        )
        summaries[i] = summary
        arrivals[i] = arrival
        drawn[i] = values
    return summaries, arrivals, drawn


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


def kernel_arguments(
    waypoints,
    start_pose,
    robot: RobotSpec,
    params: ControllerParams,
    velocity_window_s: float,
    max_duration_s: float | None = None,
    disturbance=None,
    seed: int = 0,
    controller: Controller | None = None,
) -> dict:
    """Keyword arguments of the single-run kernel `_kernel` (`validate_run_inputs`), with a
    trace buffer.

    max_duration_s defaults to `timeout_s` of the path; disturbance is anything
    `get_disturbance` takes (default `ideal`). The buffer is virtual memory: only the rows the
    run writes are ever mapped in.
    """
    inputs = validate_run_inputs(
        waypoints, start_pose, robot, params, velocity_window_s, max_duration_s
    )
    return {
        "waypoints": inputs.waypoints,
        "start_pose": np.array(inputs.start_pose),
        "robot": _robot_array(robot),
        "ctrl": params.as_array(),
        "law": (controller or Controller()).as_array(),
        "window_ticks": inputs.window_ticks,
        "max_ticks": inputs.max_ticks,
        "trace": np.empty((inputs.max_ticks, _N_COLUMNS)),
        "disturbance": get_disturbance(disturbance).as_array(),
        "seed": validate_seed(seed),
    }


def simulate(
    waypoints,
    *,
    start_pose=None,
    robot: RobotSpec | None = None,
    params: ControllerParams | None = None,
    velocity_window_s: float = DEFAULT_VELOCITY_WINDOW_S,
    max_duration_s: float | None = None,
    disturbance=None,
    seed: int = 0,
    controller: Controller | None = None,
) -> SimulationResult:
    """Track the waypoints from start_pose (default: waypoint 0 facing waypoint 1).

    Args:
        waypoints: (n, 2) waypoints [mm]; waypoint 0 is the start.
        start_pose: (x [mm], y [mm], θ [rad]) the robot believes it starts from.
        robot, params: robot and controller fields; default the paper's (Table 1, optimized set).
        velocity_window_s: trailing window of the measured linear velocity [s].
        max_duration_s: stop after this time [s]; default `timeout_s`.
        disturbance: a DisturbanceProfile, a profile name, a JSON file or a mapping of its
            fields; default `ideal`.
        seed: the run's seed, an int in [0, 2^63 - 1].
        controller: the control law; default Kanayama's Eq. (7).
    """
    robot = robot or RobotSpec()
    params = params or ControllerParams()
    controller = controller or Controller()
    profile = get_disturbance(disturbance)
    args = kernel_arguments(
        waypoints,
        start_pose,
        robot,
        params,
        velocity_window_s,
        max_duration_s,
        profile,
        seed,
        controller,
    )
    trace, summary, arrivals, drawn = _kernel(**args)
    x, y, theta = args["start_pose"]
    return SimulationResult(
        waypoints=args["waypoints"],
        start_pose=(float(x), float(y), float(theta)),
        robot=robot,
        params=params,
        velocity_window_s=float(velocity_window_s),
        trace=trace,
        metrics=metrics_dict(summary, arrivals, args["waypoints"]),
        disturbance=profile,
        seed=args["seed"],
        drawn=drawn_dict(drawn),
        controller=controller,
    )


def simulate_batch(
    waypoints,
    param_sets,
    *,
    start_pose=None,
    robot: RobotSpec | None = None,
    velocity_window_s: float = DEFAULT_VELOCITY_WINDOW_S,
    disturbance=None,
    seeds=None,
    controllers=None,
    executor=None,
) -> BatchResult:
    """Run many controller parameter sets on one path in parallel; metrics only.

    Args:
        waypoints: (n, 2) waypoints [mm].
        param_sets: a sequence of ControllerParams, or an (N, 10) array whose columns are
            CONTROLLER_FIELDS (rows are validated by building ControllerParams).
        disturbance: one profile for every run, as `simulate` takes it; default `ideal`.
        seeds: run i's seed (N ints); default 0 for every run. Row i equals
            `simulate(..., params=param_sets[i], disturbance=disturbance, seed=seeds[i])`.
        controllers: the control law of every row (a Controller, default Kanayama), or one per
            row (a sequence of Controller, or an (N, LAW_SIZE) array of law rows, validated).
        executor: where the rows run (`hilare_core.executor`); default this process.
    """
    robot = robot or RobotSpec()
    sets = [p if isinstance(p, ControllerParams) else ControllerParams(*p) for p in param_sets]
    require(len(sets) > 0, "param_sets", "needs at least one parameter set")
    if seeds is None:
        seeds = [0] * len(sets)
    require(
        len(seeds) == len(sets),
        "seeds",
        f"needs one seed per parameter set ({len(sets)}), got {len(seeds)}",
    )
    seed_array = np.array([validate_seed(s, f"seeds[{i}]") for i, s in enumerate(seeds)])
    laws = _law_rows(controllers, len(sets))
    inputs = validate_run_inputs(waypoints, start_pose, robot, sets[0], velocity_window_s)
    points, pose = inputs.waypoints, inputs.start_pose
    ticks = [max_ticks(timeout_s(points, pose, p.v_r_mm_s), robot) for p in sets]
    batch_args = {
        "waypoints": points,
        "start_pose": np.array(pose),
        "robot": _robot_array(robot),
        "ctrl_sets": np.array([p.as_array() for p in sets]),
        "law_sets": laws,
        "window_ticks": inputs.window_ticks,
        "max_ticks": np.array(ticks, dtype=np.int64),
        "disturbance": get_disturbance(disturbance).as_array(),
        "seeds": seed_array.astype(np.int64),
    }
    if executor is None:
        summaries, arrivals, drawn = _kernel_batch(**batch_args)
    else:
        summaries, arrivals, drawn = executor.run_batch(batch_args)
    return BatchResult(
        waypoints=points, summaries=summaries, arrivals_s=arrivals, drawn=drawn, seeds=seed_array
    )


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
