"""Realtime runs: pause, resume, cancel (log kept up to there), pose events to subscribers."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

from hilare_core.presets import get_preset
from hilare_core.simulate import simulate


@pytest.fixture
def events(client):
    """Every RunEvent the app's RunManager delivers, with its monotonic arrival time."""
    received: list[tuple[float, object]] = []
    lock = threading.Lock()

    def record(event) -> None:
        with lock:
            received.append((time.monotonic(), event))

    unsubscribe = client.app.state.runs.subscribe(record)
    yield received
    unsubscribe()


def poses(events, run_id):
    return [(t, e.pose) for t, e in list(events) if e.kind == "pose" and e.job_id == run_id]


def test_pause_resume_cancel_keeps_the_log_up_to_the_cancel(
    client, events, submit, wait_for_status, wait_until
):
    preset = get_preset("rectangle")
    full = simulate(preset.waypoints, start_pose=preset.start_pose)
    duration_s = full.metrics["duration_s"]
    created = submit(client, preset="rectangle", realtime=True, speed=1)
    url = created["url"]
    wait_until(lambda: poses(events, created["id"]), "the first pose")

    paused = client.post(f"{url}/pause")
    assert paused.status_code == 200 and paused.json()["status"] == "paused"
    assert client.get(url).json()["status"] == "paused"
    held_s = paused.json()["progress"] * duration_s
    time.sleep(0.3)
    assert client.get(url).json()["progress"] == paused.json()["progress"]
    assert all(pose.t_s <= held_s + 1e-9 for _, pose in poses(events, created["id"]))

    resumed = client.post(f"{url}/resume")
    assert resumed.status_code == 200 and resumed.json()["status"] == "running"
    wait_until(
        lambda: any(pose.t_s > held_s for _, pose in poses(events, created["id"])),
        "poses after resuming",
    )

    cancelled = client.post(f"{url}/cancel")
    assert cancelled.status_code == 200
    record = cancelled.json()
    assert record["status"] == "cancelled"
    assert record["error"] is None
    assert client.get(url).json()["status"] == "cancelled"

    rows = record["log_rows"]
    assert 0 < rows < len(full.trace)
    metrics = record["metrics"]
    assert metrics["reached_goal"] is False
    assert metrics["duration_s"] == pytest.approx(rows * 0.001)
    lines = client.get(f"{url}/log.csv").text.splitlines()
    assert len(lines) == rows + 1
    log = np.loadtxt(lines[1:], delimiter=",")
    np.testing.assert_allclose(log, full.trace[:rows], rtol=1e-11, atol=1e-9)
    # The playback stopped where the last pose was shown (or a frame later).
    last_pose = poses(events, created["id"])[-1][1]
    assert last_pose.t_s <= metrics["duration_s"] <= last_pose.t_s + 0.5


def test_realtime_run_plays_to_done_with_throttled_poses(
    client, settings, events, submit, wait_for_status
):
    started = time.monotonic()
    created = submit(client, preset="rectangle", realtime=True, speed=100)
    record = wait_for_status(client, created["url"], "done")
    elapsed = time.monotonic() - started
    metrics = record["metrics"]

    preset = get_preset("rectangle")
    assert metrics == simulate(preset.waypoints, start_pose=preset.start_pose).metrics
    shown = poses(events, created["id"])
    assert len(shown) >= 2
    # At most publish_hz poses per second of wall time (plus the first frame).
    assert len(shown) <= elapsed * settings.publish_hz + 1
    times = [pose.t_s for _, pose in shown]
    assert times == sorted(times)
    last = shown[-1][1]
    assert last.t_s == pytest.approx(metrics["duration_s"])
    assert last.progress == 1.0
    assert last.avg_cross_track_error_mm == pytest.approx(metrics["avg_cross_track_error_mm"])
    assert last.avg_linear_velocity_error_mm_s == pytest.approx(
        metrics["avg_linear_velocity_error_mm_s"]
    )
    assert last.waypoint_index == len(preset.waypoints) - 1
    trail = np.concatenate([pose.trail_xy_mm for _, pose in shown])
    np.testing.assert_array_equal(trail[-1], [last.x_mm, last.y_mm])
    assert np.all(np.hypot(*np.diff(trail, axis=0).T) < 5.0)  # a continuous trail

    kinds = [e.kind for _, e in list(events) if e.job_id == created["id"]]
    assert kinds[:2] == ["queued", "started"]
    assert kinds[-1] == "finished"
    assert set(kinds[2:-1]) == {"pose"}


def test_realtime_runs_play_one_at_a_time_and_queued_ones_cancel(client, submit, wait_for_status):
    first = submit(client, preset="rectangle", realtime=True, speed=1)
    second = submit(client, preset="step", realtime=True, speed=1)
    wait_for_status(client, first["url"], "running")
    assert client.get(second["url"]).json()["status"] == "queued"
    cancelled = client.post(f"{second['url']}/cancel").json()
    assert cancelled["status"] == "cancelled"
    assert cancelled["log_rows"] is None and cancelled["metrics"] is None
    assert client.get(f"{second['url']}/log.csv").status_code == 409
    assert client.post(f"{first['url']}/cancel").json()["status"] == "cancelled"


def test_actions_that_do_not_fit_the_status_are_409(client, submit, wait_for_status):
    batch = submit(client, preset="step")
    wait_for_status(client, batch["url"], "done")
    live = submit(client, preset="rectangle", realtime=True, speed=1)
    wait_for_status(client, live["url"], "running")
    before = client.get(live["url"]).json()

    cases = [
        ("post", f"{batch['url']}/pause"),
        ("post", f"{batch['url']}/resume"),
        ("post", f"{batch['url']}/cancel"),
        ("post", f"{live['url']}/resume"),
        ("delete", live["url"]),
    ]
    for method, url in cases:
        response = getattr(client, method)(url)
        assert response.status_code == 409, (method, url, response.text)
        assert isinstance(response.json()["detail"], str)
    assert client.get(batch["url"]).json()["status"] == "done"
    assert client.get(live["url"]).json()["status"] == "running"
    assert client.get(live["url"]).json()["created_at"] == before["created_at"]
    assert client.post(f"{live['url']}/cancel").status_code == 200
    assert client.post(f"{live['url']}/cancel").status_code == 409
    assert client.post(f"{live['url']}/pause").status_code == 409
