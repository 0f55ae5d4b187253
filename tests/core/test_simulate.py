"""The tick loop: analytic cases, invariants over random inputs, batched = single."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hilare_core.controller import ControllerParams
from hilare_core.errors import InputError
from hilare_core.presets import get_preset, preset_names
from hilare_core.robot import RobotSpec, wheel_rates
from hilare_core.simulate import simulate, simulate_batch

PAPER = ControllerParams()


def _step_ticks(result, column):
    steps = np.diff(np.r_[0, result.column(column)])
    return steps, np.flatnonzero(steps)


def test_straight_run_steps_both_wheels_together_at_v_max():
    result = simulate([[0, 0], [5000, 0]], start_pose=(0, 0, 0), max_duration_s=3.0)
    right, left = result.column("steps_right"), result.column("steps_left")
    assert np.array_equal(right, left)
    assert np.all(result.column("v_cmd_mm_s") == PAPER.v_max_mm_s)
    assert np.all(result.column("omega_cmd_rad_s") == 0.0)
    # Wheel rate 2·v_max/d_w; one step per β of accumulated angle.
    expected_steps = 3000 * (2 * 41.0 / 40.0) * 0.001 / 0.0065
    assert abs(right[-1] - expected_steps) <= 1
    assert result.column("y_mm")[-1] == 0.0 and result.column("theta_rad")[-1] == 0.0
    assert result.column("x_mm")[-1] == pytest.approx(right[-1] * 0.13)
    assert np.all(result.column("cross_track_error_mm") == 0.0)
    assert result.metrics["avg_command_velocity_error_mm_s"] == pytest.approx(1.0)
    assert result.metrics["reached_goal"] is False


def test_waypoint_behind_turns_on_the_spot_at_omega_max():
    result = simulate([[0, 0], [-1000, 1]], start_pose=(0, 0, 0), max_duration_s=1.0)
    assert np.all(result.column("v_cmd_mm_s") == 0.0)
    assert np.all(result.column("omega_cmd_rad_s") == PAPER.omega_max_rad_s)
    right, left = result.column("steps_right"), result.column("steps_left")
    assert np.array_equal(right, -left) and right[-1] > 0
    assert np.all(result.column("x_mm") == 0.0) and np.all(result.column("y_mm") == 0.0)
    assert result.column("theta_rad")[-1] == pytest.approx(right[-1] * 2 * 0.13 / 54.0)


@pytest.mark.parametrize("k", [2, 4, 8])
def test_a_wheel_rate_of_beta_per_k_ticks_steps_exactly_every_k_ticks(k):
    # Binary-exact robot: β = 0.125/16 = 2^-7 rad, Δt = 2^-10 s, so ω·Δt·k == β exactly.
    robot = RobotSpec(
        wheel_diameter_mm=32.0,
        step_size_mm=0.125,
        dt_s=2.0**-10,
        control_period_s=5 * 2.0**-10,
        motor_max_rad_s=8.0,
    )
    v_mm_s = robot.step_angle_rad / (k * robot.dt_s) * robot.wheel_radius_mm
    params = ControllerParams(v_max_mm_s=v_mm_s, v_r_mm_s=v_mm_s)
    result = simulate(
        [[0, 0], [1e4, 0]], start_pose=(0, 0, 0), robot=robot, params=params, max_duration_s=0.5
    )
    for column in ("steps_right", "steps_left"):
        steps, ticks = _step_ticks(result, column)
        assert np.all(steps[ticks] == 1)
        assert np.array_equal(ticks + 1, np.arange(k, len(steps) + 1, k))


def test_waypoints_inside_the_transition_circle_are_passed_at_one_instant():
    result = simulate([[0, 0], [10, 0], [20, 0], [300, 0]], start_pose=(0, 0, 0))
    arrivals = result.metrics["waypoint_arrival_s"]
    assert arrivals[:2] == [0.0, 0.0] and arrivals[2] > 0
    assert result.metrics["reached_goal"] is True
    assert result.column("waypoint_index")[0] == 3


def test_run_ends_when_the_last_waypoint_is_within_d_t():
    result = simulate([[0, 0], [300, 0]], start_pose=(0, 0, 0))
    x_end = result.column("x_mm")[-1]
    # Eq. (8) is tested at control instants, 5 ticks (at most 2 steps, 0.26 mm) apart.
    assert 300 - PAPER.d_t_mm <= x_end < 300 - PAPER.d_t_mm + 0.27
    assert result.metrics["duration_s"] == len(result.trace) / 1000
    assert result.metrics["waypoint_arrival_s"] == [result.metrics["duration_s"]]


def test_measured_velocity_error_on_a_straight_run_reflects_v_max_minus_v_r():
    result = simulate([[0, 0], [5000, 0]], start_pose=(0, 0, 0), max_duration_s=10.0)
    measured_speed = result.metrics["distance_travelled_mm"] / result.metrics["duration_s"]
    assert measured_speed == pytest.approx(41.0, abs=0.1)
    # A 50 ms window holds 15 or 16 steps (39.0 or 41.6 mm/s, error 1.0 or 1.6 mm/s), 16 in the
    # fraction f of windows where f is the fractional part of the mean step count.
    f = math.modf(50 * (2 * 41.0 / 40.0) * 0.001 / 0.0065)[0]
    expected = (1 - f) * 1.0 + f * 1.6
    assert result.metrics["avg_linear_velocity_error_mm_s"] == pytest.approx(expected, abs=0.01)
    wide = simulate(
        [[0, 0], [5000, 0]], start_pose=(0, 0, 0), max_duration_s=10.0, velocity_window_s=1.0
    )
    assert wide.metrics["avg_linear_velocity_error_mm_s"] == pytest.approx(1.0, abs=0.05)


@pytest.mark.parametrize("name", preset_names())
def test_the_papers_set_reaches_the_goal_on_every_preset(name):
    preset = get_preset(name)
    result = simulate(preset.waypoints, start_pose=preset.start_pose)
    m = result.metrics
    assert m["reached_goal"] is True
    assert len(m["waypoint_arrival_s"]) == len(preset.waypoints) - 1
    assert m["avg_cross_track_error_mm"] < 15.0
    assert m["distance_travelled_mm"] == pytest.approx(
        np.sum(np.abs(result.column("v_mm_s"))) * 0.001
    )


def test_timeout_reports_not_reached():
    result = simulate([[0, 0], [1000, 0]], start_pose=(0, 0, 0), max_duration_s=2.0)
    assert result.metrics["reached_goal"] is False
    assert result.metrics["duration_s"] == 2.0 and len(result.trace) == 2000


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"waypoints": [[0, 0]]}, "waypoints"),
        ({"waypoints": [[0, 0], [1, float("nan")]]}, "waypoints[1][1]"),
        ({"waypoints": [[0, 0], [2e5, 0]]}, "waypoints[1][0]"),
        ({"waypoints": [[0, 0], [1, 1]], "start_pose": [0, 0]}, "start_pose"),
        ({"waypoints": [[0, 0], [1, 1]], "velocity_window_s": 0.0}, "velocity_window_s"),
    ],
)
def test_bad_input_names_the_field(kwargs, field):
    waypoints = kwargs.pop("waypoints")
    with pytest.raises(InputError) as info:
        simulate(waypoints, **kwargs)
    assert info.value.field == field


# --- properties over random parameters and paths ---------------------------------------------

coordinate = st.floats(0, 600)
paths = st.lists(st.tuples(coordinate, coordinate), min_size=2, max_size=6).filter(
    lambda points: len(set(points)) > 1  # a zero-length path is refused
)
param_sets = st.builds(
    ControllerParams,
    k1=st.floats(0, 5),
    k2=st.floats(0, 5),
    k3=st.floats(0, 5),
    v_max_mm_s=st.floats(40, 100),
    omega_max_rad_s=st.floats(0.05, 0.75),
    v_r_mm_s=st.floats(10, 80),
    d_t_mm=st.floats(10, 60),
)


def _replay_posture(result):
    """Eq. (31) recomputed from the logged step counts alone."""
    robot = result.robot
    beta, dt = robot.step_angle_rad, robot.dt_s
    rate_r = np.diff(np.r_[0, result.column("steps_right")]) * beta / dt
    rate_l = np.diff(np.r_[0, result.column("steps_left")]) * beta / dt
    v = robot.wheel_diameter_mm / 4 * (rate_r + rate_l)
    omega = robot.wheel_diameter_mm / (2 * robot.track_width_mm) * (rate_r - rate_l)
    x0, y0, theta0 = result.start_pose
    theta = theta0 + np.cumsum(omega * dt)
    theta_before = np.r_[theta0, theta[:-1]]
    x = x0 + np.cumsum(v * np.cos(theta_before) * dt)
    y = y0 + np.cumsum(v * np.sin(theta_before) * dt)
    return x, y, theta, v, omega


@settings(max_examples=40)
@given(path=paths, params=param_sets, heading=st.floats(-math.pi, math.pi))
def test_invariants_hold_on_random_runs(path, params, heading):
    start = (path[0][0], path[0][1], heading)
    result = simulate(path, start_pose=start, params=params, max_duration_s=30.0)
    robot = result.robot
    v_cmd, omega_cmd = result.column("v_cmd_mm_s"), result.column("omega_cmd_rad_s")
    tol = 1e-9
    assert np.all(
        v_cmd + np.abs(robot.track_width_mm * omega_cmd / 2) <= robot.max_linear_mm_s + tol
    )
    assert np.all(np.abs(v_cmd) <= params.v_max_mm_s + tol)
    assert np.all(np.abs(omega_cmd) <= params.omega_max_rad_s + tol)
    right, left = wheel_rates(v_cmd, omega_cmd, robot.track_width_mm, robot.wheel_diameter_mm)
    assert np.all(np.abs(right) <= robot.motor_max_rad_s + tol)
    assert np.all(np.abs(left) <= robot.motor_max_rad_s + tol)
    for column in ("steps_right", "steps_left"):
        assert np.all(np.abs(np.diff(np.r_[0, result.column(column)])) <= 1)
    if len(result.trace):
        x, y, theta, v, omega = _replay_posture(result)
        np.testing.assert_allclose(result.column("x_mm"), x, atol=1e-6)
        np.testing.assert_allclose(result.column("y_mm"), y, atol=1e-6)
        np.testing.assert_allclose(result.column("theta_rad"), theta, atol=1e-9)
        np.testing.assert_allclose(result.column("v_mm_s"), v, atol=1e-9)
        np.testing.assert_allclose(result.column("omega_rad_s"), omega, atol=1e-9)
    again = simulate(path, start_pose=start, params=params, max_duration_s=30.0)
    assert np.array_equal(result.trace, again.trace) and result.metrics == again.metrics


@settings(max_examples=10)
@given(path=paths, sets=st.lists(param_sets, min_size=1, max_size=6))
def test_batched_run_equals_the_single_run_for_every_set(path, sets):
    batch = simulate_batch(path, sets)
    for i, params in enumerate(sets):
        assert batch.metrics(i) == simulate(path, params=params).metrics


def test_batch_accepts_an_array_of_parameter_rows():
    preset = get_preset("step")
    rows = np.array([PAPER.as_array(), ControllerParams(k1=1.0).as_array()])
    batch = simulate_batch(preset.waypoints, rows, start_pose=preset.start_pose)
    single = simulate(preset.waypoints, start_pose=preset.start_pose)
    assert batch.metrics(0) == single.metrics
    assert batch.metric("avg_cross_track_error_mm")[0] == single.metrics["avg_cross_track_error_mm"]
    assert batch.metrics(1) != single.metrics


def test_measured_velocity_per_tick_averages_to_the_kernels_metric():
    preset = get_preset("so")
    result = simulate(preset.waypoints, start_pose=preset.start_pose, velocity_window_s=0.1)
    measured = result.measured_velocity_mm_s()
    assert np.all(np.isnan(measured[:99])) and not np.any(np.isnan(measured[99:]))
    error = np.mean(np.abs(measured[99:] - PAPER.v_r_mm_s))
    assert error == pytest.approx(result.metrics["avg_linear_velocity_error_mm_s"], rel=1e-9)
    x, y = result.column("x_mm"), result.column("y_mm")
    assert measured[500] == pytest.approx(math.hypot(x[500] - x[400], y[500] - y[400]) / 0.1)
