"""The live metrics of a disturbed realtime run are what its camera sees: at the last tick the
running averages equal the kernel's metrics (which measure on the camera's frames), and between
two frames the shown values do not change."""

from __future__ import annotations

import pytest

from app.playback import RunningMetrics, camera_every_ticks
from hilare_core.disturbance import PROFILES, DisturbanceProfile
from hilare_core.presets import get_preset
from hilare_core.simulate import simulate

PROFILES_UNDER_TEST = {
    "ideal": PROFILES["ideal"],
    "experiment": PROFILES["experiment"],
    "camera at 25 Hz, no noise": DisturbanceProfile(camera_rate_hz=25.0, slip_sigma=0.03),
    "noise at every tick": DisturbanceProfile(camera_noise_mm=0.5),
    "camera at 10 Hz with noise": DisturbanceProfile(camera_rate_hz=10.0, camera_noise_mm=0.2),
}


@pytest.mark.parametrize("preset_name", ["rectangle", "so"])
@pytest.mark.parametrize("name", list(PROFILES_UNDER_TEST))
def test_the_last_pose_averages_equal_the_runs_metrics(preset_name, name):
    preset = get_preset(preset_name)
    result = simulate(
        preset.waypoints,
        start_pose=preset.start_pose,
        disturbance=PROFILES_UNDER_TEST[name],
        seed=3,
    )
    n = len(result.trace)
    pose = RunningMetrics(result).pose(result, n - 1, n)
    metrics = result.metrics
    assert pose.avg_cross_track_error_mm == pytest.approx(
        metrics["avg_cross_track_error_mm"], rel=1e-12
    )
    assert pose.avg_linear_velocity_error_mm_s == pytest.approx(
        metrics["avg_linear_velocity_error_mm_s"], rel=1e-12
    )
    assert pose.disturbed == (name != "ideal")


def test_between_two_frames_the_shown_values_hold():
    preset = get_preset("so")
    result = simulate(
        preset.waypoints, start_pose=preset.start_pose, disturbance="experiment", seed=1
    )
    every = camera_every_ticks(result)
    assert every == 40  # 25 Hz at 1 kHz
    running = RunningMetrics(result)
    # Ticks 400 ... 439 see the frame of tick 400; tick 440 takes the next frame.
    held = [running.pose(result, 0, tick) for tick in range(400, 440)]
    assert len({p.cross_track_error_mm for p in held}) == 1
    assert len({p.linear_velocity_error_mm_s for p in held}) == 1
    following = running.pose(result, 0, 440)
    assert following.cross_track_error_mm != held[0].cross_track_error_mm
    # The robot's estimate and its true pose part.
    assert (following.x_mm, following.y_mm) != (following.true_x_mm, following.true_y_mm)


def test_an_ideal_run_has_no_camera():
    result = simulate([[0.0, 0.0], [200.0, 0.0]])
    assert camera_every_ticks(result) is None
    assert (
        camera_every_ticks(
            simulate([[0.0, 0.0], [200.0, 0.0]], disturbance={"camera_rate_hz": 1000.0})
        )
        is None
    )
