"""Bad input is 422 naming the field, unknown ids 404, a full queue 429 — never a 500, and a
rejected request changes nothing stored."""

from __future__ import annotations

import pytest
from fastapi.testclient import TestClient

from app.main import create_app
from app.settings import Settings

BAD_RUNS = [
    ({}, "waypoints"),
    ({"waypoints": [[0, 0]]}, "waypoints"),
    ({"waypoints": [[0, 0], [1]]}, "waypoints[1][1]"),
    ({"waypoints": [[0, 0], [1, "x"]]}, "waypoints[1][1]"),
    ({"waypoints": "abc"}, "waypoints"),
    ({"waypoints": [["10", "20"], [30, 40]]}, "waypoints[0][0]"),
    ({"preset": "step", "start_pose": [200, "200", 0]}, "start_pose[1]"),
    ({"preset": "step", "params": {"k1": "0.5"}}, "params.k1"),
    ({"preset": "step", "params": {"v_max_mm_s": -5}}, "v_max_mm_s"),
    ({"preset": "step", "velocity_window_s": "0.1"}, "velocity_window_s"),
    ({"preset": "step", "realtime": "yes"}, "realtime"),
    ({"waypoints": [[0, 0], [1e9, 0]]}, "waypoints[1][0]"),
    ({"waypoints": [[0, 0], [90000, 90000]]}, "waypoints"),  # longer than the duration limit
    ({"waypoints": [[0, 0], [1, 1]], "preset": "so"}, "preset"),
    ({"preset": "nope"}, "preset"),
    ({"preset": "step", "start_pose": [1, 2]}, "start_pose"),
    ({"preset": "step", "params": {"k9": 1}}, "k9"),
    ({"preset": "step", "params": {"k1": -1}}, "k1"),
    ({"preset": "step", "params": {"v_min_mm_s": 50}}, "v_min_mm_s"),
    ({"preset": "step", "params": {"dt_s": 0.003}}, "control_period_s"),
    ({"preset": "step", "params": {"k1": "fast"}}, "params.k1"),
    ({"preset": "step", "velocity_window_s": 0}, "velocity_window_s"),
    ({"preset": "step", "velocity_window_s": 11}, "velocity_window_s"),
    ({"preset": "step", "realtime": True, "speed": 0.5}, "speed"),
    ({"preset": "step", "realtime": True, "speed": 101}, "speed"),
    ({"preset": "step", "real_time": True}, "real_time"),
]


def assert_422(response, field: str) -> None:
    assert response.status_code == 422, response.text
    detail = response.json()["detail"]
    assert isinstance(detail, str)
    assert detail.split(":")[0].startswith(field), detail


@pytest.mark.parametrize(("body", "field"), BAD_RUNS)
def test_bad_run_input_is_422_naming_the_field(client, body, field):
    assert_422(client.post("/api/runs", json=body), field)


def test_malformed_json_and_non_finite_numbers_are_422(client):
    headers = {"content-type": "application/json"}
    assert_422(client.post("/api/runs", content=b"{not json", headers=headers), "body")
    nan = b'{"waypoints": [[0, 0], [NaN, 1]]}'
    assert_422(client.post("/api/runs", content=nan, headers=headers), "waypoints[1][0]")
    assert_422(client.get("/api/runs", params={"limit": 0}), "limit")
    assert_422(client.get("/api/runs", params={"offset": "x"}), "offset")


@pytest.mark.parametrize(
    "path",
    [
        "/api/runs/nope",
        "/api/runs/nope/log.csv",
        "/api/runs/nope/log.json",
        "/api/presets/nope",
        "/api/tune/nope",
    ],
)
def test_unknown_ids_are_404(client, path):
    response = client.get(path)
    assert response.status_code == 404
    assert "nope" in response.json()["detail"]


@pytest.mark.parametrize("action", ["pause", "resume", "cancel"])
def test_actions_on_unknown_runs_are_404(client, action):
    assert client.post(f"/api/runs/nope/{action}").status_code == 404
    assert client.delete("/api/runs/nope").status_code == 404
    assert client.post("/api/tune/nope/cancel").status_code == 404


def test_rejected_requests_change_nothing_stored(client, submit, wait_for_status):
    created = submit(client, preset="step")
    record = wait_for_status(client, created["url"], "done")
    before = client.get("/api/runs").json()
    for body, _ in BAD_RUNS:
        assert client.post("/api/runs", json=body).status_code == 422
    assert client.post(f"{created['url']}/pause").status_code == 409
    assert client.get("/api/runs").json() == before
    assert client.get(created["url"]).json() == record


def test_full_queue_is_429_and_stores_nothing(tmp_path, submit, wait_for_status):
    settings = Settings(data_dir=tmp_path / "data", queue_size=1)
    with TestClient(create_app(settings)) as client:
        playing = submit(client, preset="rectangle", realtime=True, speed=1)
        wait_for_status(client, playing["url"], "running")
        waiting = submit(client, preset="step", realtime=True, speed=1)
        for body in ({"preset": "step"}, {"preset": "step", "realtime": True}):
            response = client.post("/api/runs", json=body)
            assert response.status_code == 429
            assert "queue is full" in response.json()["detail"]
        listed = client.get("/api/runs").json()
        assert [r["id"] for r in listed["runs"]] == [waiting["id"], playing["id"]]
        # A place frees up once the waiting run leaves the queue.
        assert client.post(f"{waiting['url']}/cancel").status_code == 200
        assert client.post("/api/runs", json={"preset": "step"}).status_code == 201
        assert client.post(f"{playing['url']}/cancel").status_code == 200
