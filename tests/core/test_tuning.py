"""Tuning (issue 3): the problem, MOPSO (Coello et al. 2004), the runner, picking, `hilare tune`.

Budgets are small so the file stays fast; quality at the paper's budget is in
benchmarks/bench_tune.py.
"""

import json
import threading
from dataclasses import replace

import numpy as np
import pytest
from pymoo.indicators.hv import HV
from pymoo.optimize import minimize
from pymoo.problems import get_problem
from pymoo.termination.max_eval import MaximumFunctionCallTermination

from hilare_core.controller import ControllerParams
from hilare_core.errors import InputError
from hilare_core.presets import get_preset
from hilare_core.simulate import simulate
from hilare_core.tuning import (
    ALGORITHMS,
    MOPSO,
    TUNED_FIELDS,
    UNREACHED_PENALTY,
    TuningProblem,
    compare_to_front,
    evaluate_params,
    pick_point,
    run_tuning,
)
from hilare_core.tuning.mopso import dominates, select_leaders, truncate_crowded

# A short L-shaped path: one turn, a few seconds of simulated time per run.
L_PATH = np.array([[0.0, 0.0], [150.0, 0.0], [150.0, 150.0]])


def _tune(**kwargs):
    kwargs = {"evaluations": 120, "particles": 12, **kwargs}
    return run_tuning([L_PATH], **kwargs)


def _objectives(front):
    return np.array([list(p["objectives"].values()) for p in front])


@pytest.fixture(scope="module")
def step_result():
    preset = get_preset("step")
    return run_tuning(
        [preset.waypoints], start_poses=[preset.start_pose], evaluations=160, particles=16
    )


# --- the problem -------------------------------------------------------------------------------


def test_a_run_that_misses_the_goal_is_dominated_by_every_run_that_arrives():
    preset = get_preset("step")
    problem = TuningProblem([preset.waypoints], [preset.start_pose])
    arrive = problem.controller_matrix([[0.0247, 2.9671, 0.552, 41.0, 0.747], [1, 1, 1, 60, 0.5]])
    # omega_max = 0: drives straight past the first corner and never turns.
    stuck = problem.controller_matrix([[0.0247, 2.9671, 0.552, 41.0, 0.0]])
    F = problem.objectives(np.vstack([arrive, stuck]))
    assert np.all(F[:2] < 100.0)
    assert np.all(dominates(F[:2], F[2:]))
    # It reached waypoint 1 only: the other five 200 mm segments are left, plus a tie-break
    # below the shortest segment (200 mm) from its own errors.
    assert np.all((F[2] > UNREACHED_PENALTY + 1000.0) & (F[2] < UNREACHED_PENALTY + 1200.0))


def test_among_failing_runs_the_one_that_got_further_dominates():
    preset = get_preset("step")
    problem = TuningProblem([preset.waypoints], [preset.start_pose])
    # omega_max 0 or 0.05 rad/s: lost after waypoint 1; 0.2 rad/s: lost before the goal
    X = [[0.0247, 2.9671, 0.552, 41.0, w] for w in (0.0, 0.0, 0.05, 0.2)]
    X[1][0] = 1.0  # same waypoint as X[0], different errors
    F = problem.objectives(problem.controller_matrix(X))
    assert np.all(F > UNREACHED_PENALTY)
    left = np.floor((F[:, 0] - UNREACHED_PENALTY) / 200.0) * 200.0
    np.testing.assert_array_equal(left, [1000.0, 1000.0, 1000.0, 200.0])
    assert not np.array_equal(F[0], F[1])
    for i, j in [(a, b) for a in range(4) for b in range(4) if left[a] < left[b]]:
        assert dominates(F[i : i + 1], F[j : j + 1])[0]


def test_objectives_are_the_metrics_of_simulate_and_the_mean_over_paths():
    other = np.array([[0.0, 0.0], [0.0, 200.0], [200.0, 200.0]])
    problem = TuningProblem([L_PATH, other])
    params = ControllerParams(k1=0.5, k2=2.0, k3=1.0, v_max_mm_s=50.0, omega_max_rad_s=0.6)
    F = problem.objectives([params])[0]
    runs = [simulate(p, params=params).metrics for p in (L_PATH, other)]
    assert F[0] == pytest.approx(np.mean([m["avg_cross_track_error_mm"] for m in runs]), rel=1e-15)
    assert F[1] == pytest.approx(
        np.mean([m["avg_linear_velocity_error_mm_s"] for m in runs]), rel=1e-15
    )


def test_command_velocity_metric_can_be_the_second_objective():
    problem = TuningProblem([L_PATH], velocity_metric="avg_command_velocity_error_mm_s")
    x = [0.5, 2.0, 1.0, 50.0, 0.6]
    metrics = simulate(L_PATH, params=problem.params(x)).metrics
    assert (
        problem.objectives(problem.controller_matrix(x))[0, 1]
        == (metrics["avg_command_velocity_error_mm_s"])
    )


# --- MOPSO's parts -----------------------------------------------------------------------------


def test_truncation_keeps_the_size_and_empties_the_crowded_cell_first():
    # (the cluster's corner point (0, 1) is the front's best f1: kept)
    rng = np.random.default_rng(0)
    crowded = np.column_stack([np.linspace(0.0, 0.01, 20), np.linspace(1.0, 0.99, 20)])
    sparse = np.column_stack([np.linspace(0.1, 1.0, 10), np.linspace(0.9, 0.0, 10)])
    F = np.vstack([crowded, sparse])
    keep = truncate_crowded(F, 15, 10, rng)
    assert len(keep) == 15 and len(set(keep)) == 15
    assert set(range(20, 30)) <= set(keep)


def test_truncation_drops_the_least_crowding_distance_and_keeps_the_extremes():
    rng = np.random.default_rng(0)
    F = np.array([[0.0, 1.0], [0.012, 0.988], [0.02, 0.98], [0.5, 0.5], [1.0, 0.0]])
    # (0, 1), (0.012, 0.988), (0.02, 0.98) share a cube; (0, 1) is the best f1
    assert sorted(truncate_crowded(F, 4, 10, rng)) == [0, 2, 3, 4]
    assert sorted(truncate_crowded(F, 3, 10, rng)) == [0, 3, 4]


def test_leaders_come_from_sparse_hypercubes_more_often():
    rng = np.random.default_rng(1)
    cells = np.array([0] * 9 + [1])  # nine solutions share a cube, one is alone
    picks = select_leaders(cells, 20000, rng)
    # roulette with fitness 10/9 : 10/1 -> the lone solution leads 9 times in 10
    assert np.mean(picks == 9) == pytest.approx(0.9, abs=0.01)
    assert set(np.unique(picks)) == set(range(10))


def test_archive_never_exceeds_its_size_and_positions_stay_in_bounds():
    problem = get_problem("zdt1", n_var=5)
    algorithm = MOPSO(pop_size=30, archive_size=10)
    algorithm.setup(problem, termination=MaximumFunctionCallTermination(1500), seed=3)
    sizes = []
    while algorithm.has_next():
        infills = algorithm.ask()
        X = infills.get("X")
        assert np.all(X >= problem.xl) and np.all(X <= problem.xu)
        algorithm.evaluator.eval(problem, infills)
        algorithm.tell(infills=infills)
        sizes.append(len(algorithm.repository))
    assert max(sizes) == 10 and len(sizes) == 50
    F = algorithm.opt.get("F")
    assert not np.any([np.any(dominates(F, f[None])) for f in F])


def test_mopso_gets_close_to_the_known_zdt1_optimum():
    problem = get_problem("zdt1")
    indicator = HV(ref_point=np.array([1.1, 1.1]))
    best = indicator(problem.pareto_front(2000))
    result = minimize(problem, MOPSO(pop_size=100), MaximumFunctionCallTermination(20000), seed=1)
    assert indicator(result.F) >= 0.96 * best  # 0.97-0.975 over seeds 0-2; NSGA2 gets 0.99


# --- run_tuning --------------------------------------------------------------------------------


@pytest.mark.parametrize("algorithm", list(ALGORITHMS))
def test_front_is_non_dominated_within_bounds_and_reaches_the_goal(algorithm):
    bounds = {"k1": (0.0, 1.0), "v_max_mm_s": (40.0, 60.0)}
    result = _tune(algorithm=algorithm, bounds=bounds)
    assert 0 < len(result.front) <= 12 and not result.cancelled
    F = _objectives(result.front)
    for f in F:
        assert not np.any(dominates(F, f[None]))
    assert np.all(np.diff(F[:, 0]) >= 0)
    limits = {**{"k2": (0, 5), "k3": (0, 5), "omega_max_rad_s": (0, 0.75)}, **bounds}
    for point in result.front:
        assert list(point["params"]) == list(TUNED_FIELDS)
        for name, value in point["params"].items():
            assert limits[name][0] <= value <= limits[name][1]
    assert np.all(F < 1000.0)  # no penalised run
    assert result.evaluations == 120


@pytest.mark.parametrize("algorithm", list(ALGORITHMS))
def test_a_seed_gives_the_same_front_twice(algorithm):
    # 6 particles for 30 iterations: the archives fill and get truncated (where pymoo's own
    # MOPSO_CD draws from an unseeded generator)
    first = _tune(algorithm=algorithm, seed=7, particles=6, evaluations=180).as_dict()
    for _ in range(2):
        assert _tune(algorithm=algorithm, seed=7, particles=6, evaluations=180).as_dict() == first
    assert _tune(algorithm=algorithm, seed=8, particles=6, evaluations=180).as_dict() != first


def test_progress_every_iteration_ends_with_the_result():
    seen = []
    result = _tune(on_progress=seen.append)
    assert [p.evaluations_done for p in seen] == list(range(12, 121, 12))
    assert all(p.evaluations_total == 120 for p in seen)
    assert seen[-1].progress == 1.0 and seen[0].progress == pytest.approx(0.1)
    assert seen[-1].front == result.front and seen[-1].hypervolume == result.hypervolume
    assert result.hypervolume > 0.0


def test_cancel_in_a_callback_stops_before_the_next_iteration():
    cancel = threading.Event()
    seen = []

    def on_progress(p):
        seen.append(p)
        if len(seen) == 3:
            cancel.set()

    result = _tune(on_progress=on_progress, cancel=cancel)
    assert result.cancelled and len(seen) == 3
    assert result.evaluations == seen[-1].evaluations_done == 36
    assert result.front == seen[-1].front


def test_cancel_from_another_thread_stops_within_one_iteration():
    cancel, started = threading.Event(), threading.Event()
    flag_at_callback = []

    def on_progress(p):
        flag_at_callback.append(cancel.is_set())
        started.set()

    box = {}
    worker = threading.Thread(
        target=lambda: box.update(
            r=_tune(evaluations=12000, on_progress=on_progress, cancel=cancel)
        )
    )
    worker.start()
    assert started.wait(60)
    cancel.set()
    worker.join(60)
    result = box["r"]
    # the iteration running when the flag was set may finish; no further one starts
    assert result.cancelled and flag_at_callback.count(True) <= 1
    assert result.evaluations == 12 * len(flag_at_callback) < 12000


@pytest.mark.parametrize("algorithm", list(ALGORITHMS))
def test_cancel_before_start_evaluates_nothing(algorithm):
    cancel = threading.Event()
    cancel.set()
    result = _tune(algorithm=algorithm, cancel=cancel)
    assert result.cancelled and result.evaluations == 0 and result.front == []
    assert result.hypervolume == 0.0


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"algorithm": "pso"}, "algorithm"),
        ({"evaluations": 10, "particles": 12}, "evaluations"),
        ({"particles": 2.5}, "particles"),
        ({"seed": -1}, "seed"),
        ({"bounds": {"k1": (2.0, 1.0)}}, "bounds.k1"),
        ({"bounds": {"k1": (-1.0, 1.0)}}, "bounds.k1"),
        ({"bounds": {"d_t_mm": (1.0, 2.0)}}, "bounds.d_t_mm"),
        ({"bounds": {"k2": "wide"}}, "bounds.k2"),
        ({"velocity_metric": "speed"}, "velocity_metric"),
        ({"start_poses": [None, None]}, "start_poses"),
        ({"start_poses": [(0.0, 0.0)]}, "start_poses[0]"),
    ],
)
def test_bad_input_names_the_field(kwargs, field):
    with pytest.raises(InputError) as info:
        _tune(**kwargs)
    assert info.value.field == field


@pytest.mark.parametrize(
    ("paths", "field"),
    [
        ([], "paths"),
        ([[[0.0, 0.0]]], "paths[0]"),
        ([L_PATH, [[0.0, 0.0], [90_000.0, 0.0]]], "paths[1]"),  # longer than the longest run
    ],
)
def test_bad_paths_are_refused_before_any_simulation(paths, field):
    with pytest.raises(InputError) as info:
        run_tuning(paths, evaluations=12, particles=12)
    assert info.value.field == field


def test_as_dict_is_the_front_json_document(step_result):
    doc = step_result.as_dict()
    assert list(doc) == [
        "front",
        "algorithm",
        "seed",
        "evaluations",
        "paths",
        "hypervolume",
        "reference_point",
    ]
    assert json.loads(json.dumps(doc)) == doc
    assert doc["reference_point"] == {
        "avg_cross_track_error_mm": 27.0,
        "avg_linear_velocity_error_mm_s": 40.0,
    }
    preset = get_preset("step")
    assert doc["paths"] == [
        {"waypoints": preset.waypoints.tolist(), "start_pose": list(preset.start_pose)}
    ]
    for point in doc["front"]:
        assert list(point["objectives"]) == list(doc["reference_point"])


def test_every_front_point_reproduces_its_objectives_through_simulate(step_result):
    preset = get_preset("step")
    for point in step_result.front:
        params = replace(ControllerParams(), **point["params"])
        metrics = simulate(preset.waypoints, start_pose=preset.start_pose, params=params).metrics
        assert metrics["reached_goal"]
        assert {k: metrics[k] for k in point["objectives"]} == point["objectives"]


# --- picking a point ---------------------------------------------------------------------------


def test_pick_by_weights_and_by_target(step_result):
    front = step_result.front
    F = _objectives(front)
    assert pick_point(front, weights=[1, 0]) is front[int(np.argmin(F[:, 0]))]
    assert (
        pick_point(front, weights={"avg_linear_velocity_error_mm_s": 1.0})
        is front[int(np.argmin(F[:, 1]))]
    )
    assert pick_point(front, target=F[3]) is front[3]
    assert pick_point(front) in front


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"weights": [1, 1], "target": [1, 1]}, "target"),
        ({"weights": [0, 0]}, "weights"),
        ({"weights": [1, -1]}, "weights"),
        ({"weights": [1]}, "weights"),
        ({"weights": {"speed": 1}}, "weights"),
        ({"target": [1, float("nan")]}, "target[1]"),
    ],
)
def test_pick_rejects_bad_preferences(step_result, kwargs, field):
    with pytest.raises(InputError) as info:
        pick_point(step_result.front, **kwargs)
    assert info.value.field == field


def test_pick_from_an_empty_front_says_so():
    with pytest.raises(InputError, match="front"):
        pick_point([])


def test_the_papers_set_is_placed_against_the_front(step_result):
    preset = get_preset("step")
    paper = evaluate_params([preset.waypoints], ControllerParams(), start_poses=[preset.start_pose])
    assert paper["params"] == {
        "k1": 0.0247,
        "k2": 2.9671,
        "k3": 0.552,
        "v_max_mm_s": 41.0,
        "omega_max_rad_s": 0.747,
    }
    metrics = simulate(preset.waypoints, start_pose=preset.start_pose).metrics
    assert paper["objectives"]["avg_cross_track_error_mm"] == metrics["avg_cross_track_error_mm"]
    place = compare_to_front(step_result.front, paper["objectives"])
    assert place["dominated_by"] + place["dominates"] <= len(step_result.front)
    assert compare_to_front(step_result.front, step_result.front[0]["objectives"]) == {
        "dominated_by": 0,
        "dominates": 0,
    }


# --- hilare tune -------------------------------------------------------------------------------


def test_cli_pick_out_feeds_simulate_and_reproduces_the_objectives(cli, tmp_path):
    front_file, pick_file = tmp_path / "front.json", tmp_path / "params.json"
    code, out, err = cli(
        "tune",
        "--preset",
        "step",
        "--evaluations",
        "60",
        "--particles",
        "12",
        "--out",
        str(front_file),
        "--pick-out",
        str(pick_file),
        "--weights",
        "1",
        "2",
        "--json",
    )
    assert code == 0 and "evaluations" in err
    assert f"wrote {front_file}" in err and f"wrote {pick_file}" in err
    printed = json.loads(out)
    document = json.loads(front_file.read_text())
    assert {k: printed[k] for k in document} == document
    assert printed["paper_point"]["params"]["k2"] == 2.9671
    picked = json.loads(pick_file.read_text())
    assert picked == printed["picked"] and picked in document["front"]

    code, out, _ = cli("simulate", "--preset", "step", "--params", str(pick_file), "--json")
    metrics = json.loads(out)
    assert code == 0
    assert {k: metrics[k] for k in picked["objectives"]} == picked["objectives"]


def test_cli_text_output_lists_the_front_and_the_papers_set(cli, tmp_path):
    waypoints = tmp_path / "l.json"
    waypoints.write_text(json.dumps({"waypoints": L_PATH.tolist()}))
    code, out, _ = cli(
        "tune", "--waypoints", str(waypoints), "--evaluations", "24", "--particles", "12"
    )
    assert code == 0
    assert "mopso, seed 0: finished, 24 evaluations" in out
    assert "paper's set" in out and "picked #" in out


def test_cli_plot_writes_a_png(cli, tmp_path):
    pytest.importorskip("matplotlib")
    png = tmp_path / "front.png"
    code, out, _ = cli("tune", "--evaluations", "24", "--particles", "12", "--plot", str(png))
    assert code == 0 and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert out.splitlines()[-1] == f"wrote {png}"


@pytest.mark.parametrize(
    "argv",
    [
        ["--algorithm", "pso"],
        ["--evaluations", "10"],
        ["--evaluations", "ten"],
        ["--particles", "1"],
        ["--bound", "k1", "3", "1"],
        ["--bound", "k9", "0", "1"],
        ["--bound", "k1", "0", "inf"],
        ["--preset", "nowhere"],
        ["--waypoints", "/nonexistent/w.json"],
        ["--out", "/nonexistent/dir/front.json"],
        ["--weights", "0", "0"],
        ["--weights", "1", "1", "--target", "1", "1"],
    ],
)
def test_cli_bad_input_exits_2_with_one_stderr_line(cli, argv):
    code, out, err = cli("tune", *argv)
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and err.startswith("error: ")


# --- robust tuning -----------------------------------------------------------------------------


def test_robust_objectives_are_means_over_the_same_k_disturbed_runs():
    preset = get_preset("rectangle")
    paths, poses = [L_PATH, preset.waypoints], [None, preset.start_pose]
    problem = TuningProblem(paths, poses, disturbance="experiment", monte_carlo=3, seed=4)
    candidates = [ControllerParams(), ControllerParams(k1=0.8, v_max_mm_s=60.0)]
    F = problem.objectives(candidates + [candidates[0]])
    for i, params in enumerate(candidates):
        per_path = []
        for waypoints, pose in zip(paths, poses, strict=True):
            runs = [
                simulate(
                    waypoints, start_pose=pose, params=params, disturbance="experiment", seed=s
                ).metrics
                for s in problem.run_seeds
            ]
            assert all(run["reached_goal"] for run in runs)
            per_path.append([np.mean([run[m] for run in runs]) for m in problem.objective_names])
        np.testing.assert_allclose(F[i], np.mean(per_path, axis=0), rtol=1e-12)
    assert np.array_equal(F[0], F[2])  # the same seeds for every candidate
    ideal = TuningProblem(paths, poses).objectives(candidates)
    assert not np.allclose(F[:2], ideal)


def test_robust_tuning_records_its_profile_and_seeds(cli, tmp_path):
    front_file = tmp_path / "front.json"
    code, out, _ = cli(
        "tune",
        "--preset",
        "rectangle",
        "--evaluations",
        "24",
        "--particles",
        "12",
        "--disturbance",
        "experiment",
        "--monte-carlo",
        "2",
        "--out",
        str(front_file),
        "--json",
    )
    assert code == 0
    printed = json.loads(out)
    robust = json.loads(front_file.read_text())["robust"]
    assert robust["monte_carlo"] == 2 and len(robust["seeds"]) == 2
    assert robust["disturbance"]["camera_rate_hz"] == 25.0
    problem = TuningProblem(
        [get_preset("rectangle").waypoints],
        [get_preset("rectangle").start_pose],
        disturbance="experiment",
        monte_carlo=2,
    )
    expected = problem.objectives([ControllerParams()])[0]
    assert list(printed["paper_point"]["objectives"].values()) == expected.tolist()
    code, _, err = cli("tune", "--monte-carlo", "0")
    assert code == 2 and "--monte-carlo" in err
