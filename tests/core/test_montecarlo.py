"""Monte Carlo experiments: run i is `simulate --seed seeds[i]`, statistics of those runs,
progress and cancel between chunks; `hilare montecarlo` and `hilare simulate --disturbance`."""

import json
import math
import threading

import numpy as np
import pytest
from scipy import stats

from hilare_core.disturbance import run_seeds
from hilare_core.metrics import METRIC_KEYS
from hilare_core.montecarlo import STATISTIC_KEYS, run_monte_carlo
from hilare_core.presets import get_preset
from hilare_core.simulate import simulate

RECTANGLE = get_preset("rectangle")


def _simulate_cli(cli, *argv):
    code, out, err = cli("simulate", "--preset", "rectangle", "--json", *argv)
    assert code == 0 and err == ""
    return json.loads(out)


def test_montecarlo_json_summarises_the_runs_simulate_reproduces(cli):
    code, out, err = cli(
        "montecarlo", "--preset", "rectangle", "--runs", "4", "--seed", "9", "--json"
    )
    assert code == 0 and err == "" and out.count("\n") == 1
    doc = json.loads(out)
    assert set(doc) == {"runs", "reached_fraction", "mean", "std", "ci95", "seeds"}
    assert doc["runs"] == 4 and doc["seeds"] == run_seeds(9, 4)
    runs = [
        _simulate_cli(cli, "--disturbance", "experiment", "--seed", str(seed))
        for seed in doc["seeds"]
    ]
    assert set(doc["mean"]) == set(STATISTIC_KEYS) == set(METRIC_KEYS) - {"waypoint_arrival_s"}
    for key in STATISTIC_KEYS:
        values = np.array([float(run[key]) for run in runs])
        assert doc["mean"][key] == pytest.approx(values.mean(), rel=1e-12, abs=1e-12)
        assert doc["std"][key] == pytest.approx(values.std(ddof=1), rel=1e-9, abs=1e-12)
        if values.std() > 0:
            low, high = stats.t.interval(0.95, 3, loc=values.mean(), scale=stats.sem(values))
            assert doc["ci95"][key] == pytest.approx([low, high], rel=1e-9)
    assert doc["reached_fraction"] == np.mean([run["reached_goal"] for run in runs])
    assert len({run["avg_cross_track_error_mm"] for run in runs}) == 4


def test_simulate_with_a_seed_reproduces_one_run_of_the_experiment(cli):
    result = run_monte_carlo(
        RECTANGLE.waypoints, start_pose=RECTANGLE.start_pose, runs=5, seed=3, chunk_runs=2
    )
    for i in (0, 4):
        assert (
            _simulate_cli(cli, "--disturbance", "experiment", "--seed", str(result.seeds[i]))
            == result.metrics[i]
        )
        single = simulate(
            RECTANGLE.waypoints,
            start_pose=RECTANGLE.start_pose,
            disturbance="experiment",
            seed=result.seeds[i],
        )
        assert single.drawn == result.drawn[i]


def test_simulate_prints_the_disturbance_and_the_ideal_profile_changes_nothing(cli, tmp_path):
    assert _simulate_cli(cli, "--disturbance", "ideal", "--seed", "5") == _simulate_cli(cli)
    code, out, _ = cli("simulate", "--preset", "rectangle", "--disturbance", "experiment")
    assert code == 0 and "final odometry error" in out and "true start" in out
    profile = tmp_path / "slip.json"
    profile.write_text(json.dumps({"slip_sigma": 0.05}))
    log = tmp_path / "run.csv"
    code, _, _ = cli(
        "simulate", "--preset", "rectangle", "--disturbance", str(profile), "--log-csv", str(log)
    )
    header = log.read_text().splitlines()[0].split(",")
    assert code == 0 and header[-3:] == ["true_x_mm", "true_y_mm", "true_theta_rad"]


def test_progress_is_reported_per_chunk_and_cancel_stops_between_chunks():
    seen = []
    cancel = threading.Event()

    def progress(p):
        seen.append((p.runs_done, p.runs_total, p.progress))
        if p.runs_done >= 4:
            cancel.set()

    result = run_monte_carlo(
        RECTANGLE.waypoints,
        start_pose=RECTANGLE.start_pose,
        runs=7,
        seed=1,
        chunk_runs=2,
        on_progress=progress,
        cancel=cancel,
    )
    assert seen == [(2, 7, 2 / 7), (4, 7, 4 / 7)]
    assert result.cancelled and len(result.metrics) == 4 and result.seeds == run_seeds(1, 4)
    assert result.summary()["runs"] == 4
    full = run_monte_carlo(RECTANGLE.waypoints, start_pose=RECTANGLE.start_pose, runs=7, seed=1)
    assert full.metrics[:4] == result.metrics and not full.cancelled


def test_a_single_run_has_no_spread():
    summary = run_monte_carlo(RECTANGLE.waypoints, start_pose=RECTANGLE.start_pose, runs=1)
    summary = summary.summary()
    assert summary["std"]["duration_s"] is None and summary["ci95"]["duration_s"] is None
    assert math.isfinite(summary["mean"]["avg_cross_track_error_mm"])


@pytest.mark.parametrize(
    ("argv", "words"),
    [
        (["montecarlo", "--preset", "so", "--runs", "0"], "runs: must be an integer"),
        (["montecarlo", "--preset", "so", "--disturbance", "wild"], "--disturbance: unknown"),
        (["montecarlo", "--preset", "so", "--seed", "-1"], "--seed: must be in"),
        (["simulate", "--preset", "so", "--disturbance", "/no/such.json"], "--disturbance"),
        (["simulate", "--preset", "so", "--seed", "2.5"], "--seed"),
    ],
)
def test_bad_experiment_input_exits_2_with_one_line(cli, argv, words):
    code, out, err = cli(*argv)
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and words in err


def test_a_bad_profile_file_names_the_field(cli, tmp_path):
    profile = tmp_path / "p.json"
    for content, words in (
        ({"slip_sigma": -1}, "slip_sigma: must be >= 0"),
        ({"step_loss_probability": 2}, "step_loss_probability: must be in [0, 1]"),
        ({"slip": 0.1}, "--disturbance.slip: unknown field"),
    ):
        profile.write_text(json.dumps(content))
        code, _, err = cli("simulate", "--preset", "so", "--disturbance", str(profile))
        assert code == 2 and err.count("\n") == 1 and words in err, err
