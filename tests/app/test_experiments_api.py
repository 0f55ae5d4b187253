"""Monte Carlo experiments through the REST API: the result equals `hilare montecarlo --json`
for the same inputs, progress events follow the job, listing, cancel (queued and running),
422 for bad input and 404 for unknown ids."""

from __future__ import annotations

import json
import threading
from dataclasses import asdict

import pytest

from app.experiments import MAX_EXPERIMENT_RUNS
from hilare_core.cli import run as cli_run
from hilare_core.disturbance import PROFILES, run_seeds
from hilare_core.presets import get_preset
from hilare_core.simulate import simulate

PATH = "/api/experiments"


def montecarlo_cli(capsys, *args: str) -> dict:
    assert cli_run(["montecarlo", *args, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


@pytest.fixture
def progress_events(client):
    """Every progress event of the app's ExperimentManager."""
    received: list = []
    lock = threading.Lock()

    def keep(event) -> None:
        if event.kind == "progress":
            with lock:
                received.append(event)

    unsubscribe = client.app.state.experiments.subscribe(keep)
    yield received
    unsubscribe()


def test_an_experiment_equals_the_cli_for_the_same_seed(
    client, submit, wait_for_status, capsys, progress_events
):
    created = submit(client, PATH, preset="rectangle", runs=25, disturbance="experiment", seed=3)
    assert created["url"] == f"{PATH}/{created['id']}" and created["status"] == "queued"
    record = wait_for_status(client, created["url"], "done")
    expected = montecarlo_cli(
        capsys, "--preset", "rectangle", "--runs", "25", "--disturbance", "experiment",
        "--seed", "3",
    )  # fmt: skip
    assert record["result"] == expected
    assert record["result"]["seeds"] == run_seeds(3, 25)
    assert record["runs_done"] == 25 and record["progress"] == 1.0
    assert record["disturbance"] == asdict(PROFILES["experiment"])
    assert record["preset"] == "rectangle" and record["seed"] == 3
    # Progress after chunks of runs (a waiting event is replaced by the next), up to all.
    done = [e.record.runs_done for e in progress_events if e.job_id == created["id"]]
    assert done and done == sorted(done) and done[-1] == 25


def test_a_one_run_experiment_is_the_single_run_of_its_seed(client, submit, wait_for_status):
    created = submit(client, PATH, preset="so", runs=1, disturbance="experiment", seed=5)
    result = wait_for_status(client, created["url"], "done")["result"]
    preset = get_preset("so")
    single = simulate(
        preset.waypoints,
        start_pose=preset.start_pose,
        disturbance="experiment",
        seed=result["seeds"][0],
    )
    for key, mean in result["mean"].items():
        assert mean == float(single.metrics[key]), key
    assert result["std"]["avg_cross_track_error_mm"] is None


def test_a_custom_profile_with_params_equals_the_cli(
    client, submit, wait_for_status, capsys, tmp_path
):
    profile = {"slip_sigma": 0.04, "start_heading_sigma_rad": 0.02}
    waypoints = [[200.0, 200.0], [500.0, 200.0], [500.0, 450.0]]
    created = submit(
        client,
        PATH,
        waypoints=waypoints,
        params={"k2": 2.5, "v_r_mm_s": 35.0},
        runs=12,
        disturbance=profile,
        seed=9,
    )
    record = wait_for_status(client, created["url"], "done")
    profile_file, path_file = tmp_path / "profile.json", tmp_path / "path.json"
    profile_file.write_text(json.dumps(profile))
    path_file.write_text(json.dumps({"waypoints": waypoints}))
    expected = montecarlo_cli(
        capsys, "--waypoints", str(path_file), "--set", "k2=2.5", "--set", "v_r_mm_s=35",
        "--runs", "12", "--disturbance", str(profile_file), "--seed", "9",
    )  # fmt: skip
    assert record["result"] == expected
    assert record["params"]["k2"] == 2.5


def test_experiments_are_listed_newest_first(client, submit, wait_for_status):
    first = submit(client, PATH, preset="step", runs=2, seed=1)
    second = submit(client, PATH, preset="step", runs=3, seed=2)
    wait_for_status(client, second["url"], "done")
    listing = client.get(PATH).json()
    assert listing["total"] == 2
    assert [e["id"] for e in listing["experiments"]] == [second["id"], first["id"]]
    assert listing["experiments"][0]["result"]["runs"] == 3


def test_a_queued_experiment_cancels_and_a_running_one_keeps_its_runs(
    client, submit, wait_for_status, wait_until
):
    running = submit(client, PATH, preset="prm", runs=MAX_EXPERIMENT_RUNS, seed=0)
    queued = submit(client, PATH, preset="step", runs=5, seed=0)
    cancelled = client.post(f"{queued['url']}/cancel")
    assert cancelled.status_code == 200 and cancelled.json()["status"] == "cancelled"
    assert cancelled.json()["result"] is None and cancelled.json()["runs_done"] == 0

    wait_until(lambda: client.get(running["url"]).json()["runs_done"] > 0, "a first chunk")
    response = client.post(f"{running['url']}/cancel")
    assert response.status_code == 200, response.text
    record = response.json()
    assert record["status"] == "cancelled" and record["error"] is None
    done = record["runs_done"]
    assert 0 < done < MAX_EXPERIMENT_RUNS
    assert record["result"]["runs"] == done
    assert record["result"]["seeds"] == run_seeds(0, done)
    again = client.post(f"{running['url']}/cancel")
    assert again.status_code == 409


@pytest.mark.parametrize(
    ("body", "detail"),
    [
        ({"runs": 0}, "runs: must be an integer in [1, 2000]"),
        ({"runs": MAX_EXPERIMENT_RUNS + 1}, "runs: must be an integer in [1, 2000]"),
        ({"runs": 2.5}, "runs: "),
        ({"disturbance": {"camera_noise_mm": -1}}, "disturbance.camera_noise_mm: must be >= 0"),
        ({"disturbance": "/etc/hostname"}, "disturbance: unknown profile"),
        ({"seed": -3}, "seed: must be in [0, 2^63 - 1]"),
        ({"params": {"k9": 1.0}}, "k9: "),
        ({"preset": "nope"}, "preset: "),
        ({"velocity_window_s": 0.0}, "velocity_window_s: "),
        ({"extra": 1}, "extra: "),
    ],
)
def test_bad_experiments_are_422_naming_the_field(client, body, detail):
    response = client.post(PATH, json={"preset": "step", **body})
    assert response.status_code == 422, response.text
    assert response.json()["detail"].startswith(detail), response.json()
    assert client.get(PATH).json()["total"] == 0


def test_unknown_experiments_are_404(client):
    assert client.get(f"{PATH}/nope").status_code == 404
    assert client.post(f"{PATH}/nope/cancel").status_code == 404
