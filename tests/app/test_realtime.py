"""Realtime runs: pause, resume, cancel (log kept up to there), pose events to subscribers."""

from __future__ import annotations

import math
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
    # Time passes (a batch run is simulated from start to end) and the playback stays put.
    wait_for_status(client, submit(client, preset="step")["url"], "done")
    assert client.get(url).json()["progress"] == paused.json()["progress"]
    assert all(pose.t_s <= held_s + 1e-9 for _, pose in poses(events, created["id"]))

    resumed = client.post(f"{url}/resume")
    assert resumed.status_code == 200 and resumed.json()["status"] == "running"
    wait_until(
        lambda: any(pose.t_s > held_s for _, pose in poses(events, created["id"])),
        "poses after resuming",
    )

    # Cancelled while paused, the run keeps the rows played up to the pause.
    paused_again = client.post(f"{url}/pause").json()
    cut_s = paused_again["progress"] * duration_s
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
    assert rows == math.floor(cut_s / 0.001 + 1e-6)
    assert all(pose.t_s <= metrics["duration_s"] for _, pose in poses(events, created["id"]))


def test_realtime_run_plays_to_done_with_throttled_poses(
    client, settings, events, submit, wait_for_status
):
    speed = 100
    created = submit(client, preset="rectangle", realtime=True, speed=speed)
    record = wait_for_status(client, created["url"], "done")
    metrics = record["metrics"]

    preset = get_preset("rectangle")
    assert metrics == simulate(preset.waypoints, start_pose=preset.start_pose).metrics
    shown = poses(events, created["id"])
    assert len(shown) >= 2
    # At most publish_hz poses a second: a frame (1 / publish_hz s) or more apart, so at
    # least speed / publish_hz s of the run apart (a tick less, where a frame's tick is cut;
    # the last pose is the run's end, which may come sooner).
    times = [pose.t_s for _, pose in shown]
    assert np.all(np.diff(times[:-1]) >= speed / settings.publish_hz - 0.001 - 1e-9)
    assert times[-1] > times[-2]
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
