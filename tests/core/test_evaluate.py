"""Evaluating a recorded trajectory: hand-computed cases, the simulator's own logs, bad input."""

import json
import math

import numpy as np
import pytest

from hilare_core.controller import ControllerParams
from hilare_core.errors import InputError
from hilare_core.evaluate import (
    evaluate_trajectory,
    make_trajectory,
    parse_trajectory_csv,
    sampled_trajectory_metrics,
    switch_instants,
)
from hilare_core.logs import log_csv_text
from hilare_core.paths import waypoints_document
from hilare_core.presets import get_preset, preset_names
from hilare_core.simulate import simulate

LINE = np.array([[0.0, 0.0], [1000.0, 0.0]])


def test_straight_line_at_constant_speed_irregularly_sampled():
    # x = 30 t, 3 mm off the line, sampled at irregular times: CTE 3, measured speed 30 at every
    # sample whose window fits, so the velocity error is |30 - 40| = 10 whatever the spacing.
    t = np.array([0.0, 0.01, 0.05, 0.06, 0.2, 0.35, 0.4, 1.0, 3.0, 3.01, 3.2])
    xy = np.column_stack([30.0 * t, np.full_like(t, 3.0)])
    score = sampled_trajectory_metrics(t, xy, LINE, d_t_mm=27.0, v_r_mm_s=40.0)
    m = score.metrics
    assert m["avg_cross_track_error_mm"] == pytest.approx(3.0, rel=1e-12)
    assert m["max_cross_track_error_mm"] == pytest.approx(3.0, rel=1e-12)
    assert m["avg_linear_velocity_error_mm_s"] == pytest.approx(10.0, rel=1e-9)
    assert m["reached_goal"] is False and m["duration_s"] == pytest.approx(3.2)
    assert m["distance_travelled_mm"] == pytest.approx(96.0)
    assert m["waypoint_arrival_s"] == [] and m["avg_command_velocity_error_mm_s"] is None
    # the window (0.05 s) reaches back to t = 0 from t = 0.05 on: 0.01 has no measured speed
    assert np.isnan(score.measured_velocity_mm_s[1]) and score.measured_velocity_mm_s[2] == (
        pytest.approx(30.0)
    )


def test_each_sample_weighs_the_time_since_the_previous_one():
    # samples 1 s then 2 s after the previous one, 2 mm and 4 mm off the line
    t = np.array([0.0, 1.0, 3.0])
    xy = np.array([[0.0, 0.0], [10.0, 2.0], [20.0, -4.0]])
    m = sampled_trajectory_metrics(t, xy, LINE, d_t_mm=27.0, v_r_mm_s=40.0).metrics
    assert m["avg_cross_track_error_mm"] == pytest.approx((2.0 * 1 + 4.0 * 2) / 3)
    assert m["max_cross_track_error_mm"] == 4.0


def test_the_switch_passes_several_waypoints_and_scores_the_next_sample_on_the_new_segment():
    waypoints = np.array([[0.0, 0.0], [100.0, 0.0], [110.0, 0.0], [110.0, 100.0], [110.0, 120.0]])
    t = np.array([0.0, 1.0, 2.0, 3.0, 4.0, 5.0])
    xy = np.array(
        [[0.0, 0.0], [50.0, 5.0], [95.0, 1.0], [105.0, 60.0], [112.0, 105.0], [200.0, 0.0]]
    )
    score = sampled_trajectory_metrics(t, xy, waypoints, d_t_mm=27.0, v_r_mm_s=40.0)
    # at t = 2 waypoints 1 and 2 are both within 27 mm: passed at once; the sample at t = 3 is
    # scored against waypoint 3 (x = 110 line: 5 mm); at t = 4 waypoints 3 and 4 (the goal)
    assert score.waypoint_index.tolist() == [0, 1, 1, 3, 3, 0]
    assert score.n_scored == 4
    m = score.metrics
    assert m["waypoint_arrival_s"] == [2.0, 2.0, 4.0, 4.0] and m["reached_goal"] is True
    assert m["duration_s"] == 4.0
    assert m["avg_cross_track_error_mm"] == pytest.approx((5.0 + 1.0 + 5.0 + 2.0) / 4)
    assert np.isnan(score.cross_track_error_mm[5])


def test_a_switch_period_tests_the_switch_only_at_its_multiples():
    waypoints = np.array([[0.0, 0.0], [100.0, 0.0], [200.0, 0.0]])
    t = np.array([0.0, 0.004, 0.005, 0.006, 0.010])
    xy = np.array([[0.0, 0.0], [90.0, 0.0], [40.0, 0.0], [95.0, 0.0], [180.0, 0.0]])
    assert switch_instants(t, 0.005).tolist() == [True, False, True, False, True]
    every = sampled_trajectory_metrics(t, xy, waypoints, d_t_mm=27.0, v_r_mm_s=40.0)
    cycled = sampled_trajectory_metrics(
        t, xy, waypoints, d_t_mm=27.0, v_r_mm_s=40.0, instants=switch_instants(t, 0.005)
    )
    assert every.metrics["waypoint_arrival_s"] == [0.004, 0.010]
    assert cycled.metrics["waypoint_arrival_s"] == [] and not cycled.metrics["reached_goal"]


@pytest.mark.parametrize("name", preset_names())
def test_the_simulators_own_log_gives_the_runs_metrics(name):
    preset = get_preset(name)
    run = simulate(preset.waypoints, start_pose=preset.start_pose)
    trajectory = parse_trajectory_csv(log_csv_text(run))
    score = evaluate_trajectory(
        trajectory, preset.waypoints, start_pose=preset.start_pose, switch_period_s=0.005
    )
    assert score.metrics.keys() == run.metrics.keys()
    for key, expected in run.metrics.items():
        got = score.metrics[key]
        if isinstance(expected, list):
            assert got == pytest.approx(expected, rel=1e-6, abs=1e-9), key
        else:
            assert got == pytest.approx(expected, rel=1e-6), key
    assert score.waypoint_index[1:].tolist() == run.column("waypoint_index").astype(int).tolist()


def test_cli_evaluate_of_a_simulate_log_reproduces_simulate(cli, tmp_path):
    log, waypoints = tmp_path / "run.csv", tmp_path / "step.json"
    code, simulated, _ = cli("simulate", "--preset", "step", "--log-csv", str(log), "--json")
    assert code == 0
    preset = get_preset("step")
    waypoints.write_text(json.dumps(waypoints_document(preset.waypoints, None)))
    x, y, theta = (repr(v) for v in preset.start_pose)
    code, out, err = cli(
        "evaluate", "--trajectory", str(log), "--waypoints", str(waypoints), "--start", x, y,
        theta, "--json",
    )  # fmt: skip
    assert code == 0 and err == ""
    expected, got = json.loads(simulated), json.loads(out)
    assert got["reached_goal"] and got["duration_s"] == pytest.approx(expected["duration_s"])
    assert got["avg_cross_track_error_mm"] == pytest.approx(
        expected["avg_cross_track_error_mm"], rel=1e-6
    )
    assert got["avg_linear_velocity_error_mm_s"] == pytest.approx(
        expected["avg_linear_velocity_error_mm_s"], rel=1e-6
    )
    code, text, _ = cli("evaluate", "--trajectory", str(log), "--waypoints", str(waypoints))
    assert code == 0 and "reached the goal" in text and "cross-track error" in text


def test_d_t_and_v_r_change_the_evaluation(cli, tmp_path):
    log, waypoints = tmp_path / "line.csv", tmp_path / "line.csv.json"
    log.write_text("t_s,x_mm,y_mm\n0,0,3\n1,30,3\n2,60,3\n")
    waypoints.write_text(json.dumps({"waypoints": [[0, 0], [90, 0]]}))
    argv = ["evaluate", "--trajectory", str(log), "--waypoints", str(waypoints), "--json"]
    base = json.loads(cli(*argv)[1])
    wide = json.loads(cli(*argv, "--set", "d_t_mm=31", "--set", "v_r_mm_s=20")[1])
    assert not base["reached_goal"] and wide["reached_goal"]
    assert wide["avg_linear_velocity_error_mm_s"] == pytest.approx(10.0)
    assert base["avg_linear_velocity_error_mm_s"] == pytest.approx(10.0)
    assert wide["waypoint_arrival_s"] == [2.0]


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("t_s,x_mm,y_mm\n0,1,1\n0.5,2,2\n0.5,3,3\n", "traj.csv line 4 t_s: must be after"),
        ("t_s,x_mm,y_mm\n0,1,1\n0.5,nan,2\n", "traj.csv line 3 x_mm: must be finite"),
        ("t_s,x_mm,y_mm\n0,1,1\n\n0.5,2,x\n", "traj.csv line 4 y_mm: must be a number"),
        ("t_s,x_mm,y_mm,theta_rad\n0,1,1,0\n1,2,2,inf\n", "traj.csv line 3 theta_rad: must be fin"),
        ("t_s,x_mm\n0,1\n1,2\n", "traj.csv: needs columns t_s,x_mm,y_mm"),
        ("t_s,x_mm,y_mm\n0,1,1\n", "trajectory: needs at least 2 samples"),
        ("t_s,x_mm,y_mm\n0,1,1\n1,2\n", "traj.csv line 3: has too few columns"),
    ],
)
def test_bad_trajectories_name_the_row_and_field(text, message):
    with pytest.raises(InputError, match="^" + message.replace("(", r"\(")):
        parse_trajectory_csv(text, "traj.csv")


def test_bad_input_of_the_cli_is_one_line(cli, tmp_path):
    log, waypoints = tmp_path / "t.csv", tmp_path / "w.json"
    log.write_text("t_s,x_mm,y_mm\n0,0,0\n1,30,3\n")
    waypoints.write_text(json.dumps({"waypoints": [[0, 0], [90, 0]]}))
    argv = ["evaluate", "--trajectory", str(log), "--waypoints", str(waypoints)]
    code, out, err = cli(*argv, "--start", "0", "0", "0")
    assert code == 2 and out == "" and err.startswith("error: start_pose: is the pose at t = 0")
    code, _, err = cli(*argv, "--set", "k1=2")
    assert code == 2 and err == "error: k1: does not affect an evaluation; use d_t_mm, v_r_mm_s\n"
    code, _, err = cli(*argv, "--velocity-window", "0")
    assert code == 2 and err.startswith("error: velocity_window_s: must be > 0")
    code, _, err = cli("evaluate", "--trajectory", str(tmp_path / "none.csv"), "--waypoints", "x")
    assert code == 2 and err.count("\n") == 1


def test_arrays_from_a_request_are_named_by_index():
    with pytest.raises(InputError, match=r"^trajectory.y_mm\[1\]: must be finite"):
        make_trajectory([0, 1], [0, 1], [0, math.nan])
    with pytest.raises(InputError, match=r"^trajectory.x_mm: has 1 values, t_s has 2"):
        make_trajectory([0, 1], [0], [0, 1])
    params = ControllerParams(d_t_mm=5.0)
    score = evaluate_trajectory(
        make_trajectory([1.0, 2.0], [10.0, 20.0], [0.0, 0.0]), LINE, start_pose=(0, 0, 0),
        params=params,
    )  # fmt: skip
    assert score.metrics["distance_travelled_mm"] == 20.0 and score.n_scored == 2


def test_irregular_camera_samples_of_a_run_give_metrics_close_to_the_runs():
    # ~30 Hz samples at random instants of the 1 ms trace and at its last tick (the run stops
    # on arriving), the switch tested at every sample
    preset = get_preset("rectangle")
    run = simulate(preset.waypoints, start_pose=preset.start_pose)
    t = np.concatenate([[0.0], run.column("t_s")])
    xy = np.vstack([preset.start_pose[:2], run.trace[:, 1:3]])
    rng = np.random.default_rng(0)
    picked = rng.choice(np.arange(1, len(t)), len(t) // 33)
    keep = np.unique(np.concatenate([[0], picked, [len(t) - 1]]))
    assert np.diff(t[keep]).max() > 3 * np.diff(t[keep]).min()  # irregular
    m = sampled_trajectory_metrics(
        t[keep], xy[keep], preset.waypoints, d_t_mm=27.0, v_r_mm_s=40.0
    ).metrics
    expected = run.metrics
    assert m["reached_goal"]
    assert m["duration_s"] == pytest.approx(expected["duration_s"], abs=0.2)
    for key in ("avg_cross_track_error_mm", "avg_linear_velocity_error_mm_s"):
        assert m[key] == pytest.approx(expected[key], rel=0.1), key
    assert m["distance_travelled_mm"] == pytest.approx(expected["distance_travelled_mm"], rel=0.01)


def test_sampled_metrics_check_their_arrays():
    with pytest.raises(InputError, match=r"^trajectory.t_s\[2\]: must be after"):
        sampled_trajectory_metrics([0, 1, 1], [[0, 0]] * 3, LINE, d_t_mm=27, v_r_mm_s=40)
    with pytest.raises(InputError, match=r"^trajectory: positions must be \(n, 2\)"):
        sampled_trajectory_metrics([0, 1], [0, 1], LINE, d_t_mm=27, v_r_mm_s=40)
    with pytest.raises(InputError, match=r"^instants: must be 2 flags"):
        sampled_trajectory_metrics(
            [0, 1], [[0, 0], [1, 0]], LINE, d_t_mm=27, v_r_mm_s=40, instants=[True]
        )
    with pytest.raises(InputError, match=r"^d_t_mm: must be > 0"):
        sampled_trajectory_metrics([0, 1], [[0, 0], [1, 0]], LINE, d_t_mm=0, v_r_mm_s=40)
