"""The Compare and Files tabs in the real app (headless viser, no browser): runs side by side
with their differences, the scene as a scenario file and back, an uploaded trajectory scored on
the drawn path and then replayed and compared beside a simulated run."""

from __future__ import annotations

import json

import numpy as np
import pytest

from app.scene.panels.compare_runs import CompareRunsPanel, shared_curves
from app.scene.panels.files import FilesPanel
from app.scene.panels.gains import GainsPanel
from app.scene.panels.replay import ReplayPanel
from hilare_core.errors import InputError
from tests.support.viser_handles import press

PATH = [[0.0, 0.0], [200.0, 0.0]]


def _panel(client, kind):
    return next(p for p in client.app.state.scene.panels if isinstance(p, kind))


def _done(client, submit, wait_for_status, **body) -> dict:
    return wait_for_status(client, submit(client, **body)["url"], "done")


def test_shared_curves_put_every_run_on_one_time_grid():
    t, a, b = shared_curves(
        [
            (np.array([0.0, 2.0]), np.array([0.0, 4.0])),
            (np.array([0.0, 1.0]), np.array([1.0, 1.0])),
        ],
        points=5,
    )
    assert t.tolist() == [0.0, 0.5, 1.0, 1.5, 2.0]
    assert a.tolist() == [0.0, 1.0, 2.0, 3.0, 4.0]
    assert b.tolist() == [1.0] * 5  # the shorter run holds its last value


def test_compare_draws_the_trails_and_tabulates_the_differences(client, submit, wait_for_status):
    a = _done(client, submit, wait_for_status, waypoints=PATH)
    b = _done(client, submit, wait_for_status, waypoints=PATH, start_pose=[0, 20, 0])
    compare = _panel(client, CompareRunsPanel)
    compare.select([a["id"], b["id"]])
    press(compare.compare_button)
    scene = client.app.state.scene.server.scene
    assert scene.get_handle_by_name("/compare/0") is not None
    assert scene.get_handle_by_name("/compare/1") is not None
    key = "avg_cross_track_error_mm"
    va, vb = a["metrics"][key], b["metrics"][key]
    row = next(line for line in compare.table.content.splitlines() if "avg cross-track" in line)
    assert row.split(" | ")[1:4] == [f"{va:.3f}", f"{vb:.3f}", f"{vb - va:+.3f} |"]
    assert vb > va  # started 20 mm off the line
    assert len(compare.cte_plot.data) == 3 and len(compare.cte_plot.series) == 3
    with pytest.raises(InputError):
        compare.compare([a["id"]])
    compare.clear()
    assert scene.get_handle_by_name("/compare/0") is None


def test_the_scene_as_a_scenario_file_and_back(client):
    files = _panel(client, FilesPanel)
    model = client.app.state.scene.model
    model.replace({"waypoints": [[10.0, 10.0], [300.0, 10.0]], "start_pose": [10, 10, 0.2]})
    _panel(client, GainsPanel).set_gains({"k2": 1.25})
    document = json.loads(files.scenario_text())
    assert document["waypoints"] == [[10.0, 10.0], [300.0, 10.0]]
    assert document["start_pose"] == [10.0, 10.0, 0.2] and document["params"]["k2"] == 1.25
    document.update(waypoints=[[0.0, 0.0], [100.0, 50.0], [0.0, 100.0]], params={"k2": 2.0})
    files.load_scenario("mine.json", json.dumps(document).encode())
    assert model.snapshot().waypoints == ((0.0, 0.0), (100.0, 50.0), (0.0, 100.0))
    assert _panel(client, GainsPanel).params()["k2"] == 2.0
    with pytest.raises(InputError) as bad:
        files.load_scenario("bad.json", json.dumps({**document, "params": {"k9": 1}}).encode())
    assert bad.value.field == "bad.json params.k9"


def test_an_uploaded_trajectory_is_scored_replayed_and_compared(client, submit, wait_for_status):
    # A camera at 10 Hz sees the robot 2 mm beside the line x = 0..200 at 40 mm/s.
    t = np.arange(1, 61) / 10.0
    text = "t_s,x_mm,y_mm\n" + "".join(f"{s:.1f},{40 * s:.1f},2.0\n" for s in t)
    client.app.state.scene.model.replace({"waypoints": PATH})
    timeline = _panel(client, FilesPanel).evaluate("camera.csv", text.encode())
    metrics = timeline.metrics
    assert metrics["avg_cross_track_error_mm"] == pytest.approx(2.0, abs=1e-12)
    assert metrics["max_cross_track_error_mm"] == pytest.approx(2.0, abs=1e-12)
    # d_T = 27 mm: the first sample within it of (200, 0) is x = 176 (t = 4.4 s), 4.3 s after
    # the first sample, the start.
    assert metrics["reached_goal"] is True and metrics["duration_s"] == pytest.approx(4.3)
    replay = _panel(client, ReplayPanel)
    assert replay.timeline is timeline and "camera.csv" in replay.choice.value
    replay.seek(2.0)
    robot = client.app.state.scene.server.scene.get_handle_by_name("/robot")
    np.testing.assert_allclose(np.asarray(robot.position[:2]) * 1000, [80.0, 2.0], atol=1e-9)
    run = _done(client, submit, wait_for_status, waypoints=PATH)
    compare = _panel(client, CompareRunsPanel)
    compared = compare.compare([run["id"], timeline.key])
    assert [c.key for c in compared] == [run["id"], "upload:camera.csv"]
    assert "camera.csv (uploaded)" in compare.table.content


def test_a_trajectory_needs_a_drawn_path(client):
    with pytest.raises(InputError) as refused:
        _panel(client, FilesPanel).evaluate("camera.csv", b"t_s,x_mm,y_mm\n0,0,0\n1,1,0\n")
    assert refused.value.field == "waypoints"
