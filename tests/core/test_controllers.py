"""The control laws beside Kanayama: analytic cases, every preset, batched = single."""

import math

import numpy as np
import pytest

from hilare_core.controller import ControllerParams
from hilare_core.controllers import CONTROLLER_NAMES, LAW_SIZE, Controller, controller_from_row
from hilare_core.controllers.lookahead import arc_curvature, lookahead_point
from hilare_core.controllers.regulated import (
    adaptive_lookahead,
    approach_regulation,
    curvature_regulation,
)
from hilare_core.errors import InputError
from hilare_core.presets import get_preset, preset_names
from hilare_core.robot import RobotSpec
from hilare_core.simulate import simulate, simulate_batch


@pytest.mark.parametrize("name", CONTROLLER_NAMES)
@pytest.mark.parametrize("preset", preset_names())
def test_every_controller_reaches_the_goal_of_every_preset_with_its_defaults(name, preset):
    path = get_preset(preset)
    result = simulate(path.waypoints, start_pose=path.start_pose, controller=Controller(name))
    assert result.metrics["reached_goal"]
    assert len(result.metrics["waypoint_arrival_s"]) == len(path.waypoints) - 1
    final = result.trace[-1, 1:3]
    assert math.dist(final, path.waypoints[-1]) <= ControllerParams().d_t_mm


@pytest.mark.parametrize("name", CONTROLLER_NAMES)
def test_a_straight_segment_is_tracked_with_zero_cross_track_error(name):
    result = simulate(
        [[100, 100], [900, 100]], start_pose=(100, 100, 0), controller=Controller(name)
    )
    assert result.metrics["reached_goal"]
    assert np.all(result.column("y_mm") == 100.0)
    assert np.all(result.column("theta_rad") == 0.0)
    assert result.metrics["max_cross_track_error_mm"] == 0.0


def test_turn_then_go_turns_on_the_spot_while_its_heading_error_exceeds_the_tolerance():
    path = get_preset("so")
    controller = Controller("turn_then_go")
    tolerance = controller.values["heading_tolerance_rad"]
    result = simulate(path.waypoints, start_pose=path.start_pose, controller=controller)
    trace, every = result.trace, RobotSpec().control_every_ticks
    # Pose before each tick (row i of the trace is the pose after tick i).
    x = np.r_[path.start_pose[0], trace[:, 1]]
    y = np.r_[path.start_pose[1], trace[:, 2]]
    theta = np.r_[path.start_pose[2], trace[:, 3]]
    instants = np.arange(0, len(trace), every)
    target = path.waypoints[trace[instants, 10].astype(int)]
    bearing = np.arctan2(target[:, 1] - y[instants], target[:, 0] - x[instants])
    error = np.angle(np.exp(1j * (bearing - theta[instants])))
    clear = np.abs(np.abs(error) - tolerance) > 1e-9  # leave out rounding ties
    turning = instants[(np.abs(error) > tolerance) & clear]
    driving = instants[(np.abs(error) < tolerance) & clear]
    assert len(turning) > 100 and len(driving) > 100
    assert np.all(trace[turning, 6] == 0.0)
    assert np.all(trace[driving, 6] > 0.0)
    # A turn on the spot moves the centre by at most one wheel step (one wheel may step a tick
    # before the other): no translation beyond the stepper's resolution.
    step_mm = RobotSpec().step_size_mm
    is_turning = np.zeros(len(trace) + 1, dtype=bool)
    for tick in turning:
        is_turning[tick : tick + every] = True
    starts = np.flatnonzero(is_turning & ~np.r_[False, is_turning[:-1]])
    for start in starts:
        end = start + np.argmin(is_turning[start:])
        moved = np.hypot(x[start : end + 1] - x[start], y[start : end + 1] - y[start])
        assert moved.max() <= step_mm + 1e-9


def test_batched_rows_equal_single_runs_for_every_controller():
    path = get_preset("step")
    controllers = [
        Controller("kanayama"),
        Controller("pure_pursuit", {"lookahead_mm": 25.0}),
        Controller("pure_pursuit"),
        Controller("regulated_pure_pursuit", {"min_radius_mm": 250.0}),
        Controller("regulated_pure_pursuit"),
        Controller("turn_then_go", {"heading_tolerance_rad": 0.2}),
        Controller("turn_then_go"),
    ]
    params = [ControllerParams(omega_max_rad_s=0.5 + 0.03 * i) for i in range(len(controllers))]
    batch = simulate_batch(
        path.waypoints, params, start_pose=path.start_pose, controllers=controllers
    )
    for i, (p, c) in enumerate(zip(params, controllers, strict=True)):
        single = simulate(path.waypoints, start_pose=path.start_pose, params=p, controller=c)
        assert batch.metrics(i) == single.metrics


def test_controllers_differ_from_each_other():
    path = get_preset("rectangle")
    durations = {
        name: simulate(
            path.waypoints, start_pose=path.start_pose, controller=Controller(name)
        ).metrics["duration_s"]
        for name in CONTROLLER_NAMES
    }
    assert len(set(durations.values())) == len(CONTROLLER_NAMES)


def test_lookahead_point_intersects_the_circle_with_the_segment_ahead():
    waypoints = np.array([[0.0, 0.0], [100.0, 0.0], [100.0, 100.0]])
    ux, uy, length = np.array([0, 1, 0.0]), np.array([0, 0, 1.0]), np.array([0, 100, 100.0])
    # 10 mm off the first segment, L = 26: the point is sqrt(26² - 10²) = 24 mm further on.
    assert lookahead_point(0.0, 10.0, waypoints, 1, ux, uy, length, 26.0) == (24.0, 0.0)
    # Near the corner the circle reaches past waypoint 1 onto segment 2: (100, 6) at 10 mm from
    # (92, 0).
    gx, gy = lookahead_point(92.0, 0.0, waypoints, 1, ux, uy, length, 10.0)
    assert (gx, gy) == pytest.approx((100.0, 6.0))
    # The goal inside the circle: the goal.
    assert lookahead_point(100.0, 80.0, waypoints, 2, ux, uy, length, 50.0) == (100.0, 100.0)
    # Further than L from the path: waypoint k.
    assert lookahead_point(50.0, 60.0, waypoints, 1, ux, uy, length, 20.0) == (100.0, 0.0)


def test_arc_curvature_is_the_circle_through_robot_and_goal_point():
    # A circle of radius R tangent to the x axis at the origin, centre (0, R), holds (R, R).
    radius = 37.0
    assert arc_curvature(radius, radius) == pytest.approx(1.0 / radius)
    assert arc_curvature(radius, -radius) == pytest.approx(-1.0 / radius)
    assert arc_curvature(50.0, 0.0) == 0.0


def test_regulation_heuristics():
    assert adaptive_lookahead(40.0, 1.0, 30.0, 90.0) == 40.0
    assert adaptive_lookahead(10.0, 1.0, 30.0, 90.0) == 30.0
    assert adaptive_lookahead(-200.0, 1.0, 30.0, 90.0) == 90.0
    # Radius 50 mm below the 100 mm minimum: half speed; above: unchanged.
    assert curvature_regulation(40.0, 1 / 50.0, 100.0) == pytest.approx(20.0)
    assert curvature_regulation(40.0, -1 / 200.0, 100.0) == 40.0
    assert curvature_regulation(40.0, 0.0, 100.0) == 40.0
    # 30 of 60 mm left: half speed, but not below the approach minimum.
    assert approach_regulation(40.0, 30.0, 60.0, 5.0) == pytest.approx(20.0)
    assert approach_regulation(40.0, 3.0, 60.0, 5.0) == 5.0
    assert approach_regulation(40.0, 80.0, 60.0, 5.0) == 40.0


def test_controller_validation_names_the_field():
    with pytest.raises(InputError) as exc:
        Controller("stanley")
    assert exc.value.field == "controller"
    with pytest.raises(InputError) as exc:
        Controller("pure_pursuit", {"k1": 1.0})
    assert exc.value.field == "k1"
    with pytest.raises(InputError) as exc:
        Controller("pure_pursuit", {"lookahead_mm": 0.0})
    assert exc.value.field == "lookahead_mm"
    with pytest.raises(InputError) as exc:
        Controller("regulated_pure_pursuit", {"min_lookahead_mm": 95.0})
    assert exc.value.field == "min_lookahead_mm"


@pytest.mark.parametrize("name", CONTROLLER_NAMES)
def test_law_rows_round_trip(name):
    controller = Controller(name)
    row = controller.as_array()
    assert row.shape == (LAW_SIZE,)
    assert controller_from_row(row) == controller


def test_turn_then_go_reaches_each_corner_within_its_switch_distance():
    path = get_preset("step")
    controller = Controller("turn_then_go", {"switch_dist_mm": 3.0})
    result = simulate(path.waypoints, start_pose=path.start_pose, controller=controller)
    trace = result.trace
    x = np.r_[path.start_pose[0], trace[:, 1]]
    y = np.r_[path.start_pose[1], trace[:, 2]]
    arrivals = result.metrics["waypoint_arrival_s"]
    for i, t_s in enumerate(arrivals, start=1):
        tick = round(t_s * 1000)  # the control instant at which waypoint i was passed
        distance = math.hypot(x[tick] - path.waypoints[i, 0], y[tick] - path.waypoints[i, 1])
        limit = ControllerParams().d_t_mm if i == len(path.waypoints) - 1 else 3.0
        assert distance <= limit
    # It turns at the corners: with the d_T switch of the others it would leave each corner
    # 27 mm early and drift up to 27 mm off the next line.
    assert result.metrics["max_cross_track_error_mm"] < 5.0


@pytest.mark.parametrize(
    ("preset", "cte_mm", "velocity_mm_s", "duration_s"),
    [
        ("step", 6.32, 4.77, 30.3),
        ("rectangle", 4.34, 2.81, 34.3),
        ("so", 5.59, 1.42, 65.4),
        ("prm", 2.14, 1.00, 35.3),
    ],
)
def test_kanayama_still_gives_the_readmes_reproduction_table(
    preset, cte_mm, velocity_mm_s, duration_s
):
    # The README's "Reproduction" table, written before there were other laws; the default and
    # the explicit kanayama controller give the same run.
    path = get_preset(preset)
    default = simulate(path.waypoints, start_pose=path.start_pose)
    explicit = simulate(path.waypoints, start_pose=path.start_pose, controller=Controller())
    assert np.array_equal(default.trace, explicit.trace)
    m = default.metrics
    assert round(m["avg_cross_track_error_mm"], 2) == cte_mm
    assert round(m["avg_linear_velocity_error_mm_s"], 2) == velocity_mm_s
    assert round(m["duration_s"], 1) == duration_s
