"""POST /api/compare: controllers side by side as a job; its result is `hilare compare --json`."""

from __future__ import annotations

import json

import pytest

from hilare_core.cli import run as cli_run
from hilare_core.controllers import Controller
from hilare_core.simulate import simulate

L_PATH = [[0.0, 0.0], [150.0, 0.0], [150.0, 150.0]]


def _compare(client, submit, wait_for_status, **body) -> dict:
    created = submit(client, "/api/compare", **body)
    assert created["status"] == "queued" and created["url"] == f"/api/compare/{created['id']}"
    return wait_for_status(client, created["url"], "done", "failed")


def test_a_comparison_job_equals_hilare_compare_json(
    client, submit, wait_for_status, tmp_path, capsys
):
    body = {
        "waypoints": L_PATH,
        "controllers": ["kanayama", "pure_pursuit"],
        "params": {"lookahead_mm": 35.0, "v_r_mm_s": 45.0},
        "runs": 3,
        "disturbance": "experiment",
        "seed": 4,
    }
    record = _compare(client, submit, wait_for_status, **body)
    assert record["status"] == "done", record["error"]
    assert record["progress"] == 1.0
    assert record["controllers"] == [
        {"name": "kanayama"},
        {"name": "pure_pursuit", "lookahead_mm": 35.0},
    ]
    path = tmp_path / "l.json"
    path.write_text(json.dumps({"waypoints": L_PATH}))
    argv = ["compare", "--waypoints", str(path), "--controllers", "kanayama,pure_pursuit"]
    argv += ["--set", "lookahead_mm=35", "--set", "v_r_mm_s=45", "--runs", "3"]
    argv += ["--disturbance", "experiment", "--seed", "4", "--json"]
    capsys.readouterr()
    assert cli_run(argv) == 0
    assert record["result"] == json.loads(capsys.readouterr().out)
    assert [row["controller"] for row in record["result"]["controllers"]] == [
        "kanayama",
        "pure_pursuit",
    ]


def test_an_ideal_row_has_the_metrics_of_a_single_run(client, submit, wait_for_status):
    record = _compare(
        client, submit, wait_for_status, waypoints=L_PATH, controllers=["turn_then_go"], runs=2
    )
    (row,) = record["result"]["controllers"]
    single = simulate(L_PATH, controller=Controller("turn_then_go")).metrics
    assert row["mean"]["avg_cross_track_error_mm"] == single["avg_cross_track_error_mm"]
    assert row["mean"]["steps_right"] == single["steps_right"]
    mean = row["mean"]["avg_cross_track_error_mm"]
    assert row["ci95"]["avg_cross_track_error_mm"] == [mean, mean]  # 2 identical ideal runs
    assert row["reached_fraction"] == 1.0 and single["reached_goal"]


@pytest.mark.parametrize(
    ("body", "detail"),
    [
        ({"controllers": ["kanayama", "bang_bang"]}, "controllers: unknown controller 'bang_bang'"),
        ({"controllers": ["kanayama", "kanayama"]}, "controllers: lists a controller twice"),
        ({"controllers": []}, "controllers: names no controller"),
        (
            {"controllers": ["kanayama", "turn_then_go"], "params": {"lookahead_mm": 50.0}},
            "lookahead_mm: is a parameter of a controller not compared",
        ),
        (
            {"controllers": ["pure_pursuit"], "params": {"lookahead_mm": -1.0}},
            "lookahead_mm: must be in (0, 1000]",
        ),
        ({"params": {"k9": 1.0}}, "k9:"),
        ({"runs": 0}, "runs: must be an integer in [1, 500]"),
        ({"tune_evaluations": 10**6}, "tune_evaluations: must be an integer in [1, 20000]"),
        ({"disturbance": "stormy"}, "disturbance: unknown profile 'stormy'"),
        ({"disturbance": {"slip_sigma": "x"}}, "disturbance.slip_sigma: must be a number"),
        ({"preset": "no-such"}, "preset:"),
    ],
)
def test_bad_input_is_a_422_naming_the_field(client, body, detail):
    response = client.post("/api/compare", json={"waypoints": L_PATH, **body}
                           if "preset" not in body else body)  # fmt: skip
    assert response.status_code == 422, response.text
    assert response.json()["detail"].startswith(detail), response.json()
    assert client.get("/api/compare").json()["total"] == 0  # nothing stored


def test_list_and_cancel(client, submit, wait_for_status, wait_until):
    done = _compare(client, submit, wait_for_status, waypoints=L_PATH, controllers=["kanayama"])
    response = client.post(f"{done['url']}/cancel")
    assert response.status_code == 409
    long = submit(
        client,
        "/api/compare",
        waypoints=L_PATH,
        controllers=["pure_pursuit", "turn_then_go"],
        tuned=True,
        tune_evaluations=20_000,
    )
    wait_until(
        lambda: client.get(long["url"]).json()["status"] == "running", "the comparison to run"
    )
    cancelled = client.post(f"{long['url']}/cancel")
    assert cancelled.status_code == 200, cancelled.text
    assert cancelled.json()["status"] == "cancelled"
    listing = client.get("/api/compare").json()
    assert listing["total"] == 2
    assert [c["id"] for c in listing["comparisons"]] == [long["id"], done["id"]]
    assert client.get("/api/compare/nope").status_code == 404


@pytest.fixture(scope="module")
def scheduler():
    distributed = pytest.importorskip(
        "distributed", reason="dask/distributed not installed (pip install -e '.[cluster]')"
    )
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        yield cluster.scheduler_address


def test_comparison_experiment_and_tuning_jobs_on_a_dask_scheduler_equal_local_ones(
    settings, scheduler, submit, wait_for_status, wait_until, tmp_path
):
    from fastapi.testclient import TestClient

    from app.main import create_app

    compare = {"waypoints": L_PATH, "controllers": ["kanayama", "regulated_pure_pursuit"]}
    compare.update(runs=20, disturbance="experiment", seed=2)
    experiment = {"waypoints": L_PATH, "runs": 20, "seed": 5}
    tuning = {"waypoints": L_PATH, "evaluations": 40, "particles": 10, "seed": 3}
    answers = []
    for index, address in enumerate((None, scheduler)):
        where = settings.model_copy(
            update={"data_dir": tmp_path / f"data{index}", "dask_scheduler": address}
        )
        with TestClient(create_app(where)) as client:
            jobs = [submit(client, "/api/compare", **compare)]
            jobs.append(submit(client, "/api/experiments", **experiment))
            jobs.append(submit(client, "/api/tune", **tuning))
            records = [wait_for_status(client, job["url"], "done", "failed") for job in jobs]
            answers.append([r["result"] for r in records[:2]] + [records[2]["front"]])
    assert answers[0] == answers[1]
    distributed = pytest.importorskip("distributed")
    with distributed.Client(scheduler) as observer:  # the workers ran the kernel
        loaded = observer.run(lambda: "hilare_core.simulate" in __import__("sys").modules)
        assert len(loaded) == 2 and all(loaded.values())
        # The app closed its client at shutdown: the observer is the scheduler's only one.
        wait_until(
            lambda: (
                observer.run_on_scheduler(
                    lambda dask_scheduler: sorted(set(dask_scheduler.clients) - {"fire-and-forget"})
                )
                == [observer.id]
            ),
            "the app's client to close",
        )
    assert len(answers[0][0]["controllers"]) == 2 and answers[0][1]["runs"] == 20
    assert answers[0][2]  # a front


def test_serve_with_an_unreachable_scheduler_exits_2_naming_the_setting(
    tmp_path, capsys, monkeypatch
):
    pytest.importorskip("distributed", reason="dask/distributed not installed")
    from app.cli import register as register_serve
    from tests.support.server import free_port

    monkeypatch.setenv("HILARE_DASK_SCHEDULER", f"tcp://127.0.0.1:{free_port()}")
    argv = ["serve", "--port", str(free_port()), "--data-dir", str(tmp_path)]
    assert cli_run(argv, extra_subcommands=(register_serve,)) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: HILARE_DASK_SCHEDULER: cannot connect to tcp://127.0.0.1:")
    assert err.count("\n") == 1
