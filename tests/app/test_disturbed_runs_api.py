"""Disturbed runs through the REST API: the profile and seed are accepted, stored and returned
with what the seed drew; results and logs equal `hilare simulate --disturbance --seed`; bad
profiles are 422 naming the field; realtime disturbed runs pause and cancel keeping their log;
runs stored before disturbances existed still load."""

from __future__ import annotations

import json
import sqlite3
import threading
from dataclasses import asdict

import numpy as np
import pytest
from fastapi.testclient import TestClient

from app.main import create_app
from hilare_core.cli import run as cli_run
from hilare_core.disturbance import DISTURBANCE_FIELDS, DRAWN_FIELDS, PROFILES
from hilare_core.presets import get_preset
from hilare_core.results import TRACE_COLUMNS
from hilare_core.simulate import simulate

SHORT = [[200.0, 200.0], [420.0, 200.0], [420.0, 380.0]]


def cli_json(capsys, *args: str):
    assert cli_run(list(args)) == 0
    return json.loads(capsys.readouterr().out)


def test_a_named_profile_and_seed_are_stored_and_equal_the_cli(
    client, submit, wait_for_status, capsys, tmp_path
):
    created = submit(client, preset="rectangle", disturbance="experiment", seed=7)
    record = wait_for_status(client, created["url"], "done")
    assert record["seed"] == 7
    assert record["disturbance"] == asdict(PROFILES["experiment"])
    json_path = tmp_path / "cli.json"
    metrics = cli_json(
        capsys,
        "simulate",
        "--preset",
        "rectangle",
        "--disturbance",
        "experiment",
        "--seed",
        "7",
        "--json",
        "--log-json",
        str(json_path),
    )
    assert record["metrics"] == metrics
    cli_log = json.loads(json_path.read_text())
    assert record["drawn"] == cli_log["drawn"]
    assert set(record["drawn"]) == set(DRAWN_FIELDS)
    # The seed drew a robot off the nominal one, by a few σ at most.
    drawn, nominal = record["drawn"], get_preset("rectangle").start_pose
    assert drawn["true_start_x_mm"] != nominal[0]
    assert abs(drawn["true_start_x_mm"] - nominal[0]) < 5 * 2.0
    assert abs(drawn["wheel_diameter_right_mm"] / record["params"]["wheel_diameter_mm"] - 1) < 0.01
    assert client.get(record["logs"]["json"]).json() == cli_log


def test_a_profile_object_fills_the_missing_fields_with_zero(client, submit, wait_for_status):
    created = submit(client, waypoints=SHORT, disturbance={"slip_sigma": 0.05}, seed=3)
    record = wait_for_status(client, created["url"], "done")
    assert record["disturbance"] == {
        name: (0.05 if name == "slip_sigma" else 0.0) for name in DISTURBANCE_FIELDS
    }
    # Slip alone leaves the start pose and the geometry nominal.
    assert record["drawn"]["true_start_x_mm"] == 200.0
    assert record["drawn"]["track_width_mm"] == record["params"]["track_width_mm"]
    lines = client.get(record["logs"]["csv"]).text.splitlines()
    assert lines[0].split(",") == list(TRACE_COLUMNS) and len(TRACE_COLUMNS) == 15
    log = np.loadtxt(lines[1:], delimiter=",")
    true_xy = log[:, [TRACE_COLUMNS.index("true_x_mm"), TRACE_COLUMNS.index("true_y_mm")]]
    assert np.max(np.hypot(*(true_xy - log[:, 1:3]).T)) > 0.1  # slipping wheels drift off


def test_a_run_without_a_profile_is_ideal_and_seed_0(client, submit, wait_for_status):
    record = wait_for_status(client, submit(client, waypoints=SHORT)["url"], "done")
    assert record["seed"] == 0 and not any(record["disturbance"].values())
    assert record["drawn"]["true_start_x_mm"] == 200.0
    assert client.get("/api/runs").json()["runs"][0]["seed"] == 0


@pytest.mark.parametrize(
    ("body", "detail"),
    [
        ({"disturbance": {"slip_sigma": -0.1}}, "disturbance.slip_sigma: must be >= 0"),
        (
            {"disturbance": {"step_loss_probability": 1.5}},
            "disturbance.step_loss_probability: must be in [0, 1]",
        ),
        ({"disturbance": {"wheel_diameter_sigma": 0.5}}, "disturbance.wheel_diameter_sigma: "),
        ({"disturbance": {"slip": 0.1}}, "disturbance.slip: unknown field"),
        ({"disturbance": {"slip_sigma": "0.1"}}, "disturbance.slip_sigma: must be a number"),
        ({"disturbance": {"slip_sigma": True}}, "disturbance.slip_sigma: must be a number"),
        ({"disturbance": "wild"}, "disturbance: unknown profile 'wild'"),
        ({"disturbance": "/etc/hostname"}, "disturbance: unknown profile"),
        ({"disturbance": "profile.json"}, "disturbance: unknown profile"),
        ({"seed": -1}, "seed: must be in [0, 2^63 - 1]"),
        ({"seed": 2**63}, "seed: must be in [0, 2^63 - 1]"),
        ({"seed": 1.5}, "seed: "),
    ],
)
def test_bad_profiles_and_seeds_are_422_naming_the_field(client, body, detail):
    response = client.post("/api/runs", json={"waypoints": SHORT, **body})
    assert response.status_code == 422, response.text
    assert response.json()["detail"].startswith(detail), response.json()
    assert client.get("/api/runs").json()["total"] == 0


def test_a_disturbed_realtime_run_pauses_and_cancels_keeping_its_log(
    client, submit, wait_for_status, wait_until
):
    events: list = []
    lock = threading.Lock()

    def keep(event) -> None:
        with lock:
            events.append(event)

    unsubscribe = client.app.state.runs.subscribe(keep)
    preset = get_preset("so")
    full = simulate(
        preset.waypoints, start_pose=preset.start_pose, disturbance="experiment", seed=11
    )
    created = submit(client, preset="so", realtime=True, speed=2, disturbance="experiment", seed=11)
    url = created["url"]

    def poses():
        with lock:
            return [e.pose for e in events if e.kind == "pose" and e.job_id == created["id"]]

    wait_until(lambda: len(poses()) >= 3, "poses of the disturbed run")
    pose = poses()[-1]
    assert pose.disturbed
    row = full.trace[round(pose.t_s / 0.001) - 1]
    assert (pose.true_x_mm, pose.true_y_mm) == (row[12], row[13])
    assert (pose.x_mm, pose.y_mm) == (row[1], row[2])
    assert pose.true_trail_xy_mm.shape == pose.trail_xy_mm.shape
    assert client.post(f"{url}/pause").json()["status"] == "paused"
    assert client.post(f"{url}/resume").json()["status"] == "running"
    record = client.post(f"{url}/cancel").json()
    unsubscribe()
    assert record["status"] == "cancelled" and record["seed"] == 11
    rows = record["log_rows"]
    assert 0 < rows < len(full.trace)
    log = np.loadtxt(client.get(f"{url}/log.csv").text.splitlines()[1:], delimiter=",")
    np.testing.assert_allclose(log, full.trace[:rows], rtol=1e-11, atol=1e-9)
    assert client.get(url).json()["drawn"] == full.drawn_values


def test_runs_stored_before_disturbances_existed_still_load(settings, submit, wait_for_status):
    """A data dir whose runs table has no disturbance, seed or drawn column (as made before)."""
    settings.data_dir.mkdir(parents=True)
    db = sqlite3.connect(settings.data_dir / "hilare.sqlite3")
    db.execute(
        "CREATE TABLE runs (seq INTEGER PRIMARY KEY AUTOINCREMENT, id TEXT NOT NULL UNIQUE, "
        "created_at TEXT NOT NULL, started_at TEXT, finished_at TEXT, status TEXT NOT NULL, "
        "source TEXT NOT NULL, realtime INTEGER NOT NULL, speed REAL NOT NULL, preset TEXT, "
        "waypoints TEXT NOT NULL, start_pose TEXT NOT NULL, params TEXT NOT NULL, "
        "velocity_window_s REAL NOT NULL, metrics TEXT, error TEXT, log_rows INTEGER)"
    )
    db.execute(
        "INSERT INTO runs (id, created_at, status, source, realtime, speed, waypoints, "
        "start_pose, params, velocity_window_s) VALUES ('old', '2026-01-01T00:00:00.000+00:00', "
        "'failed', 'api', 0, 1.0, ?, ?, ?, 0.05)",
        (json.dumps(SHORT), json.dumps([200.0, 200.0, 0.0]), json.dumps({"k2": 3.0})),
    )
    db.commit()
    db.close()
    with TestClient(create_app(settings)) as client:
        old = client.get("/api/runs/old")
        assert old.status_code == 200, old.text
        assert old.json()["seed"] == 0 and not any(old.json()["disturbance"].values())
        assert old.json()["drawn"] is None
        assert client.get("/api/runs").json()["runs"][0]["seed"] == 0
        new = submit(client, waypoints=SHORT, disturbance="experiment", seed=2)
        assert wait_for_status(client, new["url"], "done")["seed"] == 2
