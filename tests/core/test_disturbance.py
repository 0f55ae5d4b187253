"""Experiment mode in the kernel: the ideal profile is today's model, each error source moves
the true pose the way its physics says, the camera changes only what is measured."""

import hashlib
import json
import math
from pathlib import Path

import numpy as np
import pytest

from hilare_core.controller import ControllerParams
from hilare_core.disturbance import (
    DRAWN_FIELDS,
    PROFILES,
    DisturbanceProfile,
    get_disturbance,
    run_seeds,
)
from hilare_core.errors import InputError
from hilare_core.presets import get_preset, preset_names
from hilare_core.results import TRACE_COLUMNS
from hilare_core.robot import RobotSpec
from hilare_core.simulate import simulate, simulate_batch

REFERENCE = json.loads((Path(__file__).parent / "data" / "ideal_reference.json").read_text())
STRAIGHT = [[0.0, 0.0], [5000.0, 0.0]]
ROBOT = RobotSpec()
ESTIMATE = ["x_mm", "y_mm", "theta_rad"]
TRUE = ["true_x_mm", "true_y_mm", "true_theta_rad"]


def _columns(result, names):
    return np.column_stack([result.column(n) for n in names])


def _straight(profile: DisturbanceProfile, seed: int = 0, duration_s: float = 5.0):
    return simulate(
        STRAIGHT, start_pose=(0, 0, 0), max_duration_s=duration_s, disturbance=profile, seed=seed
    )


@pytest.mark.parametrize("name", preset_names())
def test_ideal_profile_reproduces_the_model_before_experiment_mode(name):
    """The reference was written by the kernel of the commit named in the file, before the true
    pose and the disturbances existed."""
    preset = get_preset(name)
    ref = REFERENCE["runs"][name]
    for kwargs in ({}, {"disturbance": "ideal", "seed": 987654321}):
        result = simulate(preset.waypoints, start_pose=preset.start_pose, **kwargs)
        metrics = dict(result.metrics)
        assert metrics.pop("final_odometry_error_mm") == 0.0
        assert metrics == ref["metrics"]
        original = np.ascontiguousarray(result.trace[:, :12])
        assert hashlib.sha256(original.tobytes()).hexdigest() == ref["trace_sha256"]
        assert np.array_equal(_columns(result, ESTIMATE), _columns(result, TRUE))
    batch = simulate_batch(
        preset.waypoints,
        [ControllerParams(k1=1.0, v_max_mm_s=60.0)],
        start_pose=preset.start_pose,
        disturbance="ideal",
        seeds=[42],
    )
    metrics = batch.metrics(0)
    assert metrics.pop("final_odometry_error_mm") == 0.0
    assert metrics == ref["batch_k1_1_vmax_60"]


def test_the_trace_grows_by_the_three_true_pose_columns():
    assert TRACE_COLUMNS[12:] == ("true_x_mm", "true_y_mm", "true_theta_rad")
    assert simulate(STRAIGHT, max_duration_s=0.1).trace.shape == (100, 15)


def test_a_camera_only_profile_changes_the_metrics_and_nothing_else():
    preset = get_preset("so")
    ideal = simulate(preset.waypoints, start_pose=preset.start_pose)
    exact_camera = DisturbanceProfile(camera_rate_hz=25.0)
    seen = simulate(preset.waypoints, start_pose=preset.start_pose, disturbance=exact_camera)
    noisy = simulate(
        preset.waypoints,
        start_pose=preset.start_pose,
        disturbance=DisturbanceProfile(camera_rate_hz=25.0, camera_noise_mm=0.5),
        seed=3,
    )
    for run in (seen, noisy):
        assert np.array_equal(run.trace, ideal.trace)
        for key in ("duration_s", "steps_right", "steps_left", "waypoint_arrival_s"):
            assert run.metrics[key] == ideal.metrics[key]
        assert run.metrics["final_odometry_error_mm"] == 0.0
    # The camera's 25 Hz frames are the poses after ticks 40, 80, ...; a 50 ms velocity window
    # is one frame (40 ms) at that rate.
    frames = ideal.trace[39::40]
    cte = frames[:, TRACE_COLUMNS.index("cross_track_error_mm")]
    assert seen.metrics["avg_cross_track_error_mm"] == pytest.approx(np.mean(cte), rel=1e-12)
    assert seen.metrics["max_cross_track_error_mm"] == np.max(cte)
    xy = np.vstack([preset.start_pose[:2], frames[:, 1:3]])
    speed = np.hypot(*np.diff(xy, axis=0).T) / 0.04
    expected = np.mean(np.abs(speed - ControllerParams().v_r_mm_s))
    assert seen.metrics["avg_linear_velocity_error_mm_s"] == pytest.approx(expected, rel=1e-12)
    assert (
        noisy.metrics["avg_linear_velocity_error_mm_s"]
        > seen.metrics["avg_linear_velocity_error_mm_s"]
    )


def test_a_larger_right_wheel_turns_the_robot_left_on_a_straight_run():
    profile = DisturbanceProfile(wheel_diameter_sigma=0.02)
    turned = 0
    for seed in run_seeds(1, 6):
        run = _straight(profile, seed)
        d_right = run.drawn["wheel_diameter_right_mm"]
        d_left = run.drawn["wheel_diameter_left_mm"]
        # The estimate drives straight, equal steps on both wheels; each step pair turns the
        # true robot by β·(d_R - d_L) / (2·w_T).
        assert np.all(run.column("y_mm") == 0.0)
        steps = run.metrics["steps_right"]
        assert run.metrics["steps_left"] == steps
        expected = steps * ROBOT.step_angle_rad * (d_right - d_left) / (2 * ROBOT.track_width_mm)
        assert run.column("true_theta_rad")[-1] == pytest.approx(expected, rel=1e-9)
        assert np.sign(run.column("true_y_mm")[-1]) == np.sign(d_right - d_left)
        turned += d_right > d_left
    assert 0 < turned < 6  # both directions were drawn


def test_a_start_heading_error_grows_the_cross_track_error_with_distance():
    run = _straight(DisturbanceProfile(start_heading_sigma_rad=0.02), seed=1)
    delta = run.drawn["true_start_theta_rad"]
    assert delta != 0.0 and run.drawn["true_start_x_mm"] == 0.0
    true_x, cte = run.column("true_x_mm"), run.column("cross_track_error_mm")
    # The robot keeps the heading it believes is 0: a straight line at δ from the path.
    np.testing.assert_allclose(cte, np.abs(true_x * math.tan(delta)), rtol=1e-9, atol=1e-9)
    assert np.all(np.diff(cte) >= 0.0) and cte[-1] > 2 * cte[len(cte) // 2] > 0.0


def test_lost_steps_shorten_the_travel_in_proportion_to_the_step_rate():
    run = _straight(DisturbanceProfile(step_loss_probability=0.5), seed=2)
    # On a straight run at v_max each wheel turns at 2·v_max / d_w; a step is lost with
    # probability 0.5 · that / motor_max_rad_s.
    rate = 2 * ControllerParams().v_max_mm_s / ROBOT.wheel_diameter_mm
    lost = 0.5 * rate / ROBOT.motor_max_rad_s
    travelled = run.column("true_x_mm")[-1] / run.column("x_mm")[-1]
    assert travelled == pytest.approx(1.0 - lost, abs=0.03)
    assert run.metrics["distance_travelled_mm"] < run.column("x_mm")[-1]


def test_slip_leaves_the_mean_travel_and_scatters_the_heading():
    runs = [_straight(DisturbanceProfile(slip_sigma=0.1), seed) for seed in range(4)]
    for run in runs:
        assert run.column("true_x_mm")[-1] == pytest.approx(run.column("x_mm")[-1], rel=0.01)
        assert run.column("true_theta_rad")[-1] != 0.0
    assert len({run.column("true_theta_rad")[-1] for run in runs}) == 4


def test_the_true_start_is_drawn_around_the_nominal_start():
    profile = DisturbanceProfile(
        start_position_sigma_mm=3.0,
        start_heading_sigma_rad=0.03,
        wheel_diameter_sigma=0.01,
        track_width_sigma=0.02,
    )
    seeds = run_seeds(11, 400)
    batch = simulate_batch(
        [[100, 100], [400, 100]],
        [ControllerParams()] * 400,
        start_pose=(100, 100, 0),
        disturbance=profile,
        seeds=seeds,
    )
    drawn = batch.drawn
    nominal = [100.0, 100.0, 0.0, 40.0, 40.0, 54.0]
    sigmas = [3.0, 3.0, 0.03, 0.4, 0.4, 1.08]
    # 400 draws: the mean is within 4 standard errors, the std within 20 %.
    for j, name in enumerate(DRAWN_FIELDS):
        assert abs(drawn[:, j].mean() - nominal[j]) < 4 * sigmas[j] / 20, name
        assert drawn[:, j].std() == pytest.approx(sigmas[j], rel=0.2), name
    assert abs(np.corrcoef(drawn[:, 3], drawn[:, 4])[0, 1]) < 0.2


def test_the_first_true_pose_starts_from_the_drawn_start():
    run = simulate(
        STRAIGHT,
        start_pose=(0, 0, 0),
        max_duration_s=0.2,
        disturbance=DisturbanceProfile(start_position_sigma_mm=5.0),
        seed=4,
    )
    x0, y0 = run.drawn["true_start_x_mm"], run.drawn["true_start_y_mm"]
    assert run.true_start_pose[:2] == (x0, y0) and (x0, y0) != (0.0, 0.0)
    assert np.all(run.column("true_y_mm") == y0)
    np.testing.assert_allclose(run.column("true_x_mm") - x0, run.column("x_mm"), atol=1e-9)
    final = math.hypot(x0, y0)
    assert run.metrics["final_odometry_error_mm"] == pytest.approx(final, rel=1e-9)


def test_seeds_reproduce_and_differ():
    preset = get_preset("rectangle")
    kwargs = {"start_pose": preset.start_pose, "disturbance": "experiment"}
    a = simulate(preset.waypoints, seed=7, **kwargs)
    b = simulate(preset.waypoints, seed=7, **kwargs)
    c = simulate(preset.waypoints, seed=8, **kwargs)
    assert np.array_equal(a.trace, b.trace) and a.metrics == b.metrics and a.drawn == b.drawn
    assert not np.array_equal(a.trace[:, 12:], c.trace[:, 12:]) and a.drawn != c.drawn


def test_switching_one_source_off_keeps_the_draws_of_the_others():
    preset = get_preset("rectangle")
    full = PROFILES["experiment"]
    without_slip = DisturbanceProfile(**{**full.__dict__, "slip_sigma": 0.0})
    a = simulate(preset.waypoints, start_pose=preset.start_pose, disturbance=full, seed=3)
    b = simulate(preset.waypoints, start_pose=preset.start_pose, disturbance=without_slip, seed=3)
    assert a.drawn == b.drawn


def test_batched_disturbed_runs_equal_the_single_runs():
    preset = get_preset("so")
    sets = [ControllerParams(), ControllerParams(k1=0.5), ControllerParams()]
    seeds = [5, 5, 2**63 - 1]
    batch = simulate_batch(
        preset.waypoints,
        sets,
        start_pose=preset.start_pose,
        disturbance="experiment",
        seeds=seeds,
    )
    for i, (params, seed) in enumerate(zip(sets, seeds, strict=True)):
        single = simulate(
            preset.waypoints,
            start_pose=preset.start_pose,
            params=params,
            disturbance="experiment",
            seed=seed,
        )
        assert batch.metrics(i) == single.metrics
        assert batch.drawn_values(i) == single.drawn
    assert batch.metrics(0) != batch.metrics(2)


def test_run_seeds_do_not_depend_on_the_number_of_runs():
    assert run_seeds(3, 5) == run_seeds(3, 8)[:5]
    assert len(set(run_seeds(3, 100))) == 100
    assert all(0 <= s < 2**63 for s in run_seeds(2**63 - 1, 10))


@pytest.mark.parametrize(
    ("spec", "field"),
    [
        ({"slip_sigma": -0.1}, "disturbance.slip_sigma"),
        ({"step_loss_probability": 1.5}, "disturbance.step_loss_probability"),
        ({"step_loss_probability": -0.01}, "disturbance.step_loss_probability"),
        ({"camera_rate_hz": float("nan")}, "disturbance.camera_rate_hz"),
        ({"wheel_diameter_sigma": 0.5}, "disturbance.wheel_diameter_sigma"),
        ({"start_heading_sigma_rad": "a lot"}, "disturbance.start_heading_sigma_rad"),
        ({"slipp_sigma": 0.1}, "disturbance.slipp_sigma"),
        ("realistic", "disturbance"),
        ([1, 2], "disturbance"),
    ],
)
def test_bad_profiles_name_the_field(spec, field):
    with pytest.raises(InputError) as info:
        get_disturbance(spec)
    assert info.value.field == field


def test_a_profile_file_is_read(tmp_path):
    path = tmp_path / "mine.json"
    path.write_text(json.dumps({"slip_sigma": 0.02, "camera_rate_hz": 30}))
    assert get_disturbance(str(path)) == DisturbanceProfile(slip_sigma=0.02, camera_rate_hz=30.0)
    (tmp_path / "bad.json").write_text("{")
    with pytest.raises(InputError, match="not valid JSON"):
        get_disturbance(str(tmp_path / "bad.json"))


@pytest.mark.parametrize("seed", [-1, 2**63, 1.5, "7", True])
def test_bad_seeds_name_the_field(seed):
    with pytest.raises(InputError) as info:
        simulate(STRAIGHT, max_duration_s=0.1, seed=seed)
    assert info.value.field == "seed"
