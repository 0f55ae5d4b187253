"""POST /api/plan and the tuning jobs of /api/tune, round trip with small budgets."""

from __future__ import annotations

import threading

import pytest

from hilare_core.maps import parse_map
from hilare_core.planner import DEFAULT_MARGIN_MM, plan_path
from hilare_core.presets import get_preset
from hilare_core.robot import EPUCK_RADIUS_MM
from hilare_core.tuning import TUNED_FIELDS, run_tuning

PLAN_KEYS = {"waypoints", "length_mm", "min_clearance_mm", "planning_ms", "roadmap_nodes"}


@pytest.fixture
def problem(client) -> dict:
    """The prm preset's map with its first waypoint as start and its last as goal."""
    preset = client.get("/api/presets/prm").json()
    return {
        "map": preset["map"],
        "start": preset["waypoints"][0],
        "goal": preset["waypoints"][-1],
        "samples": 300,
        "seed": 4,
    }


def test_plan_round_trip_then_run_the_plan(client, problem, submit, wait_for_status):
    response = client.post("/api/plan", json=problem)
    assert response.status_code == 200, response.text
    plan = response.json()
    assert set(plan) == PLAN_KEYS
    expected = plan_path(
        parse_map(problem["map"]), problem["start"], problem["goal"], samples=300, seed=4
    )
    assert plan["waypoints"] == expected.waypoints.tolist()
    assert plan["waypoints"][0] == problem["start"]
    assert plan["waypoints"][-1] == problem["goal"]
    assert plan["length_mm"] == pytest.approx(expected.length_mm)
    assert plan["min_clearance_mm"] >= EPUCK_RADIUS_MM + DEFAULT_MARGIN_MM - 1e-6
    assert plan["roadmap_nodes"] == expected.roadmap_nodes

    run = submit(client, waypoints=plan["waypoints"])
    assert wait_for_status(client, run["url"], "done")["metrics"]["reached_goal"]


@pytest.mark.parametrize(
    ("change", "field"),
    [
        ({"map": {"bounds": [0, 0]}}, "map.bounds"),
        ({"map": {"bounds": [0, 0, 1000, 1500], "obstacles": [{"square": 1}]}}, "map.obstacles"),
        ({"start": [-50, 0]}, "start"),
        ({"goal": [500]}, "goal"),
        ({"start": ["10", "20"]}, "start[0]"),
        ({"samples": "500"}, "samples"),
        ({"samples": 0}, "samples"),
        ({"seed": -1}, "seed"),
        ({"margin_mm": -5}, "margin_mm"),
        ({"radius": 3}, "radius"),
    ],
)
def test_bad_plan_input_is_422_naming_the_field(client, problem, change, field):
    response = client.post("/api/plan", json={**problem, **change})
    assert response.status_code == 422, response.text
    assert response.json()["detail"].startswith(field), response.json()["detail"]


def test_tune_round_trip_equals_run_tuning(client, submit, wait_for_status):
    events = []
    lock = threading.Lock()

    def record(event) -> None:
        with lock:
            events.append(event)

    client.app.state.tuner.subscribe(record)
    options = {"algorithm": "mopso", "evaluations": 40, "particles": 10, "seed": 7}
    created = submit(client, "/api/tune", preset="step", **options)
    assert created["status"] == "queued"
    job = wait_for_status(client, created["url"], "done")

    preset = get_preset("step")
    expected = run_tuning([preset.waypoints], start_poses=[preset.start_pose], **options)
    assert job["front"] == expected.front
    assert job["hypervolume"] == expected.hypervolume
    assert job["reference_point"] == expected.reference_point
    assert (job["evaluations"], job["evaluations_total"], job["progress"]) == (40, 40, 1.0)
    assert (job["algorithm"], job["particles"], job["seed"]) == ("mopso", 10, 7)
    for point in job["front"]:
        assert set(point["params"]) == set(TUNED_FIELDS)
        assert set(point["objectives"]) == {
            "avg_cross_track_error_mm",
            "avg_linear_velocity_error_mm_s",
        }
    with lock:
        kinds = [e.kind for e in events if e.job_id == created["id"]]
    assert kinds[0] == "queued" and kinds[1] == "started" and kinds[-1] == "finished"
    assert "progress" in kinds
    assert client.get("/api/tune").json()["jobs"][0]["id"] == created["id"]


def test_tune_defaults_come_from_run_tuning(client, submit, wait_for_status):
    created = submit(client, "/api/tune", preset="step", evaluations=20, particles=10)
    job = client.get(created["url"]).json()
    assert (job["algorithm"], job["seed"]) == ("mopso", 0)
    assert job["velocity_metric"] == "avg_linear_velocity_error_mm_s"
    assert wait_for_status(client, created["url"], "done")["evaluations"] == 20


def test_a_running_tuning_can_be_cancelled_and_keeps_its_front(client, submit, wait_until):
    created = submit(client, "/api/tune", preset="step", evaluations=50_000, particles=10)
    wait_until(lambda: client.get(created["url"]).json()["evaluations"] >= 10, "an iteration")
    response = client.post(f"{created['url']}/cancel")
    assert response.status_code == 200
    job = response.json()
    assert job["status"] == "cancelled"
    assert 10 <= job["evaluations"] < 50_000
    assert job["progress"] < 1
    assert job["hypervolume"] is not None
    assert client.post(f"{created['url']}/cancel").status_code == 409
    assert client.get(created["url"]).json() == job


@pytest.mark.parametrize(
    ("body", "field"),
    [
        ({"preset": "step", "algorithm": "ga"}, "algorithm"),
        ({"preset": "step", "evaluations": 5, "particles": 10}, "evaluations"),
        ({"preset": "step", "evaluations": 10**9}, "evaluations"),
        ({"preset": "step", "particles": 2}, "particles"),
        ({"preset": "step", "seed": -1}, "seed"),
        ({"preset": "step", "seed": "1"}, "seed"),
        ({"waypoints": [["0", "0"], [100, 0]]}, "waypoints[0][0]"),
        ({"preset": "step", "velocity_metric": "speed"}, "velocity_metric"),
        ({"preset": "step", "waypoints": [[0, 0], [1, 0]]}, "preset"),
        ({"waypoints": [[0, 0]]}, "waypoints"),
        ({}, "waypoints"),
        ({"preset": "step", "budget": 3}, "budget"),
    ],
)
def test_bad_tune_input_is_422_naming_the_field(client, body, field):
    response = client.post("/api/tune", json=body)
    assert response.status_code == 422, response.text
    assert response.json()["detail"].startswith(field), response.json()["detail"]
    assert client.get("/api/tune").json()["total"] == 0
