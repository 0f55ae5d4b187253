"""Eq. (3)/(4) kinematics, Eq. (5)-(8) controller pieces and Eq. (9)-(30) constraint/step rules."""

import math

import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

from hilare_core.constraints import limit_angular, limit_linear, limit_motor
from hilare_core.controller import ControllerParams, kanayama, posture_error
from hilare_core.errors import InputError
from hilare_core.robot import RobotSpec, body_velocity, wheel_rates
from hilare_core.stepper import step_wheel

finite = st.floats(-1e3, 1e3, allow_nan=False)


@given(v=finite, omega=st.floats(-50, 50))
def test_wheel_rates_and_body_velocity_are_inverse(v, omega):
    right, left = wheel_rates(v, omega, 54.0, 40.0)
    v2, omega2 = body_velocity(right, left, 54.0, 40.0)
    assert v2 == pytest.approx(v, abs=1e-9)
    assert omega2 == pytest.approx(omega, abs=1e-9)


def test_wheel_rates_of_a_pure_forward_and_a_pure_turn():
    assert wheel_rates(40.0, 0.0, 54.0, 40.0) == (2.0, 2.0)
    right, left = wheel_rates(0.0, 1.0, 54.0, 40.0)
    assert right == pytest.approx(54.0 / 40.0) and left == pytest.approx(-54.0 / 40.0)


def test_posture_error_of_a_waypoint_ahead_and_to_the_left():
    # Facing +y, the waypoint 100 mm ahead: x_e = 100, y_e = 0, θ_e = 0.
    assert posture_error(0.0, 0.0, 0.0, 1.0, 0.0, 100.0) == pytest.approx((100, 0, 1, 0))
    # Facing +x, the waypoint 100 mm to the left: x_e = 0, y_e = 100, θ_e = π/2.
    assert posture_error(0.0, 0.0, 1.0, 0.0, 0.0, 100.0) == pytest.approx((0, 100, 0, 1))


@given(theta=st.floats(-20, 20), x=finite, y=finite)
def test_posture_error_cosine_and_sine_are_those_of_bearing_minus_heading(theta, x, y):
    assume(math.hypot(x, y) > 1e-3)
    x_e, y_e, cos_e, sin_e = posture_error(0.0, 0.0, math.cos(theta), math.sin(theta), x, y)
    theta_e = math.atan2(y, x) - theta  # Eq. (6) minus the heading
    assert cos_e == pytest.approx(math.cos(theta_e), abs=1e-9)
    assert sin_e == pytest.approx(math.sin(theta_e), abs=1e-9)
    assert math.hypot(x_e, y_e) == pytest.approx(math.hypot(x, y))


def test_kanayama_law_matches_eq_7_by_hand():
    v_c, omega_c = kanayama(10.0, 2.0, math.cos(0.3), math.sin(0.3), 40.0, 0.1, 0.5, 0.01, 0.2)
    assert v_c == pytest.approx(40.0 * math.cos(0.3) + 0.5 * 10.0)
    assert omega_c == pytest.approx(0.1 + 0.01 * 40.0 * 2.0 + 0.2 * 40.0 * math.sin(0.3))


@given(v_c=finite, lo=st.floats(-100, 100), span=st.floats(0, 100))
def test_linear_limit_clamps_to_the_user_range(v_c, lo, span):
    hi = lo + span
    assert limit_linear(v_c, lo, hi) == min(max(v_c, lo), hi)


@given(omega_c=st.floats(-1e4, 1e4), lo=st.floats(0, 2), span=st.floats(0, 2))
def test_angular_limit_clamps_the_magnitude_and_keeps_the_sign(omega_c, lo, span):
    hi = lo + span
    limited = limit_angular(omega_c, lo, hi)
    assert abs(limited) == min(max(abs(omega_c), lo), hi)
    assert math.copysign(1.0, limited) == (-1.0 if omega_c < 0 else 1.0)


@given(v=st.floats(-200, 200), omega=st.floats(-20, 20), a=st.floats(1, 200))
def test_motor_limit_keeps_wheels_within_a_and_keeps_the_curvature(v, omega, a):
    v_i, omega_i = limit_motor(v, omega, 54.0, a)
    assert abs(v_i) + abs(54.0 * omega_i / 2) <= a * (1 + 1e-12)
    # Eq. (23)/(24) scale both by the same factor: v·ω_i == v_i·ω (curvature kept).
    assert v * omega_i == pytest.approx(v_i * omega, rel=1e-9, abs=1e-9)


def test_motor_limit_scales_only_when_the_demand_exceeds_a():
    assert limit_motor(30.0, 0.5, 54.0, 65.0) == (30.0, 0.5)  # 30 + 13.5 <= 65
    v_i, omega_i = limit_motor(60.0, 1.0, 54.0, 65.0)  # 60 + 27 = 87 > 65
    assert v_i == pytest.approx(60.0 * 65.0 / 87.0)
    assert omega_i == pytest.approx(65.0 / 87.0)


def test_step_generator_fires_forward_and_reverse_steps_at_beta():
    beta = 0.0065
    assert step_wheel(0.006, 1.0, 0.001, beta) == pytest.approx((0.0005, 1))
    unmoved, step = step_wheel(-0.006, -1.0, 0.001, beta)
    assert step == -1 and unmoved == pytest.approx(-0.0005)
    assert step_wheel(0.001, 1.0, 0.001, beta) == pytest.approx((0.002, 0))


def test_robot_spec_derives_the_paper_quantities():
    robot = RobotSpec()
    assert robot.step_angle_rad == pytest.approx(0.0065)
    assert robot.max_linear_mm_s == pytest.approx(65.0)  # Eq. (17): 40 * 3.25 / 2
    assert robot.control_every_ticks == 5


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"track_width_mm": -1}, "track_width_mm"),
        ({"wheel_diameter_mm": float("nan")}, "wheel_diameter_mm"),
        ({"dt_s": 0.01}, "dt_s"),
        ({"control_period_s": 0.0055}, "control_period_s"),
        ({"motor_max_rad_s": 10.0}, "motor_max_rad_s"),
        ({"step_size_mm": "x"}, "step_size_mm"),
    ],
)
def test_impossible_robot_specs_name_the_field(kwargs, field):
    with pytest.raises(InputError) as info:
        RobotSpec(**kwargs)
    assert info.value.field == field
    assert str(info.value).startswith(f"{field}: ")


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"k1": -0.1}, "k1"),
        ({"v_min_mm_s": 50.0}, "v_min_mm_s"),
        ({"omega_min_rad_s": 1.0}, "omega_min_rad_s"),
        ({"v_r_mm_s": 0.0}, "v_r_mm_s"),
        ({"d_t_mm": float("inf")}, "d_t_mm"),
        ({"k2": float("nan")}, "k2"),
    ],
)
def test_impossible_controller_params_name_the_field(kwargs, field):
    with pytest.raises(InputError) as info:
        ControllerParams(**kwargs)
    assert info.value.field == field


def test_controller_defaults_are_the_papers_optimized_set():
    p = ControllerParams()
    assert (p.k1, p.k2, p.k3, p.v_max_mm_s, p.omega_max_rad_s) == (0.0247, 2.9671, 0.552, 41, 0.747)
    assert (p.v_r_mm_s, p.omega_r_rad_s, p.v_min_mm_s, p.omega_min_rad_s, p.d_t_mm) == (
        40,
        0,
        0,
        0,
        27,
    )
