"""Comparing controllers: figures equal to independent single runs, intervals, tuning, CLI."""

import json
import math
import threading

import numpy as np
import pytest

from hilare_core.controller import ControllerParams
from hilare_core.controller_comparison import COMPARED_METRICS, mean_and_ci95, run_comparison
from hilare_core.controllers import CONTROLLER_NAMES, Controller
from hilare_core.errors import InputError
from hilare_core.presets import get_preset
from hilare_core.simulate import simulate

L_PATH = np.array([[0.0, 0.0], [150.0, 0.0], [150.0, 150.0]])


def test_mean_and_ci95_is_the_student_t_interval():
    mean, (low, high) = mean_and_ci95(np.array([1.0, 2.0, 3.0]))
    # s = 1, t(0.975, 2) = 4.302653 (tables), half-width t·s/√3.
    assert mean == 2.0
    assert high - mean == pytest.approx(4.302653 / math.sqrt(3), rel=1e-6)
    assert mean - low == pytest.approx(high - mean)
    assert mean_and_ci95(np.array([0.1, 0.1, 0.1])) == (0.1, [0.1, 0.1])
    assert mean_and_ci95(np.array([5.0])) == (5.0, None)


def test_ideal_runs_equal_single_runs_with_zero_width_intervals():
    preset = get_preset("rectangle")
    result = run_comparison(
        preset.waypoints, list(CONTROLLER_NAMES), start_pose=preset.start_pose, runs=3
    )
    assert [row.controller for row in result.rows] == list(CONTROLLER_NAMES)
    for row in result.rows:
        single = simulate(
            preset.waypoints, start_pose=preset.start_pose, controller=Controller(row.controller)
        ).metrics
        assert row.reached_fraction == 1.0
        for metric in COMPARED_METRICS:
            assert row.mean[metric] == single[metric]
            assert row.ci95[metric] == [single[metric], single[metric]]
    pursuit = result.rows[1]
    assert pursuit.params == {
        "lookahead_mm": 40.0,
        "v_max_mm_s": ControllerParams().v_max_mm_s,
        "omega_max_rad_s": ControllerParams().omega_max_rad_s,
    }
    document = result.as_dict()
    assert set(document["controllers"][0]) == {
        "controller", "params", "mean", "ci95", "reached_fraction"
    }  # fmt: skip


def test_shared_fields_and_own_parameters_reach_the_runs():
    controllers = [Controller("pure_pursuit", {"lookahead_mm": 20.0}), Controller("turn_then_go")]
    shared = ControllerParams(v_r_mm_s=30.0, v_max_mm_s=35.0)
    result = run_comparison(L_PATH, controllers, params=shared)
    for row, controller in zip(result.rows, controllers, strict=True):
        expected = simulate(L_PATH, params=shared, controller=controller).metrics
        assert row.mean["duration_s"] == expected["duration_s"]
    assert result.rows[0].params["lookahead_mm"] == 20.0


def test_tuned_rows_use_the_knee_of_their_front_and_reproduce_it():
    result = run_comparison(
        L_PATH, ["pure_pursuit", "turn_then_go"], tuned=True, tune_evaluations=24,
        tune_particles=8,
    )  # fmt: skip
    for row in result.rows:
        assert row.front
        knee = [p for p in row.front if p["params"] == row.params]
        assert len(knee) == 1
        for metric, value in knee[0]["objectives"].items():
            assert row.mean[metric] == value


def test_progress_and_cancel_between_controllers():
    cancel = threading.Event()
    seen = []

    def on_progress(progress):
        seen.append((progress.controller, progress.stage, progress.progress))
        cancel.set()

    result = run_comparison(
        L_PATH, ["kanayama", "pure_pursuit", "turn_then_go"], on_progress=on_progress,
        cancel=cancel,
    )  # fmt: skip
    assert result.cancelled and [row.controller for row in result.rows] == ["kanayama"]
    assert seen == [("kanayama", "running", pytest.approx(1 / 3))]


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"controllers": []}, "controllers"),
        ({"controllers": ["kanayama", "kanayama"]}, "controllers"),
        ({"controllers": ["stanley"]}, "controller"),
        ({"runs": 0}, "runs"),
        ({"disturbance": "slip"}, "disturbance"),
    ],
)
def test_bad_input_names_the_field(kwargs, field):
    with pytest.raises(InputError) as exc:
        run_comparison(L_PATH, **{"controllers": ["kanayama"], **kwargs})
    assert exc.value.field == field


def test_cli_compare_json_and_plot(cli, tmp_path):
    pytest.importorskip("matplotlib", reason="the plot needs the optional matplotlib")
    plot = tmp_path / "compare.png"
    code, out, err = cli(
        "compare", "--preset", "step", "--controllers", "kanayama,turn_then_go", "--runs", "2",
        "--set", "heading_tolerance_rad=0.1", "--json", "--plot", str(plot),
    )  # fmt: skip
    assert code == 0, err
    document = json.loads(out)
    rows = document["controllers"]
    assert [r["controller"] for r in rows] == ["kanayama", "turn_then_go"]
    assert rows[1]["params"]["heading_tolerance_rad"] == 0.1
    preset = get_preset("step")
    expected = simulate(
        preset.waypoints, start_pose=preset.start_pose,
        controller=Controller("turn_then_go", {"heading_tolerance_rad": 0.1}),
    ).metrics  # fmt: skip
    assert rows[1]["mean"]["avg_cross_track_error_mm"] == expected["avg_cross_track_error_mm"]
    assert rows[1]["reached_fraction"] == 1.0
    assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize(
    "argv",
    [
        ["compare", "--preset", "step", "--controllers", "kanayama,stanley"],
        ["compare", "--preset", "step", "--disturbance", "slip"],
        ["compare", "--preset", "step", "--controllers", "kanayama", "--set", "lookahead_mm=9"],
        ["compare", "--preset", "step", "--runs", "0"],
    ],
)
def test_cli_compare_bad_input_exits_2_with_one_line(cli, argv):
    code, out, err = cli(*argv)
    assert code == 2 and out == "" and err.count("\n") == 1
