"""Replay of recorded runs without a browser: the clock's arithmetic, the timeline's sample at a
time, and the Replay tab in the real app (headless viser) drawing a stored run's trace."""

from __future__ import annotations

import csv
import io

import numpy as np
import pytest

from app.errors import Conflict
from app.scene.geometry import MM_PER_M
from app.scene.panels.past_runs import PastRunsPanel
from app.scene.panels.replay import ReplayPanel
from app.scene.replay import ReplayClock, Timeline, thin
from tests.support.viser_handles import press


def test_the_clock_plays_at_its_speed_and_holds_at_the_end():
    clock = ReplayClock(duration_s=10.0)
    assert clock.position(5.0) == 0.0 and not clock.playing
    clock.set_speed(2.0, now=100.0)
    clock.play(now=100.0)
    assert clock.position(101.5) == 3.0
    clock.pause(now=102.0)
    assert clock.position(500.0) == 4.0
    clock.play(now=600.0)
    assert clock.position(603.0) == 10.0 and not clock.playing  # 4 + 3 × 2 > 10: held at the end
    clock.play(now=700.0)  # from the end: from the start again
    assert clock.position(701.0) == 2.0


def test_the_clock_seeks_and_changes_speed_where_it_is():
    clock = ReplayClock(duration_s=10.0)
    clock.play(now=0.0)
    clock.seek(7.5, now=1.0)
    assert clock.playing and clock.position(2.0) == 8.5
    clock.set_speed(0.5, now=2.0)
    assert clock.position(4.0) == 9.5
    clock.seek(-3.0, now=4.0)
    assert clock.position(4.0) == 0.0
    clock.seek(99.0, now=4.0)
    assert clock.position(4.0) == 10.0
    clock.set_speed(1000.0, now=4.0)
    assert clock.speed == 50.0


def _timeline(t_s) -> Timeline:
    n = len(t_s)
    t_s = np.asarray(t_s, dtype=float)
    return Timeline(
        key="k",
        label="k",
        t_s=t_s,
        xy_mm=np.column_stack([t_s * 10, np.zeros(n)]),
        theta_rad=np.zeros(n),
        waypoint_index=np.ones(n, dtype=np.int64),
        waypoints=np.array([[0.0, 0.0], [100.0, 0.0]]),
        d_t_mm=27.0,
        cross_track=(t_s, np.zeros(n)),
        velocity_error=(t_s, np.zeros(n)),
    )


def test_the_sample_at_a_time_is_the_last_one_not_after_it():
    timeline = _timeline([0.001, 0.002, 0.003, 0.010])
    assert [timeline.index_at(t) for t in (0.0, 0.001, 0.0025, 0.003, 0.0099, 0.01, 5.0)] == [
        0, 0, 1, 2, 2, 3, 3,
    ]  # fmt: skip
    assert timeline.target(2) == (100.0, 0.0)


def test_thin_drops_nan_and_keeps_at_most_the_points_asked():
    t = np.arange(1000.0)
    v = np.where(t < 100, np.nan, t)
    tt, vv = thin(t, v, points=300)
    assert np.all(np.isfinite(vv)) and len(tt) <= 300 and tt[0] == 100.0
    assert np.array_equal(tt, vv)


@pytest.fixture
def replay(client) -> ReplayPanel:
    return next(p for p in client.app.state.scene.panels if isinstance(p, ReplayPanel))


def _stored_run(client, submit, wait_for_status, **body):
    record = wait_for_status(client, submit(client, **body)["url"], "done")
    rows = list(csv.DictReader(io.StringIO(client.get(record["logs"]["csv"]).text)))
    log = {key: np.array([float(r[key]) for r in rows]) for key in rows[0]}
    return record, log


def _robot_mm(client) -> np.ndarray:
    robot = client.app.state.scene.server.scene.get_handle_by_name("/robot")
    return np.asarray(robot.position[:2]) * MM_PER_M


def test_scrubbing_a_stored_run_puts_the_robot_on_its_trace(
    client, submit, wait_for_status, replay
):
    record, log = _stored_run(
        client, submit, wait_for_status, waypoints=[[0, 0], [200, 0], [200, 150]]
    )
    replay.load(record["id"])
    assert replay.scrubber.max == pytest.approx(log["t_s"][-1])
    assert not replay.scrubber.disabled and not replay.playing
    for t in (2.5, 7.0, 1.0, log["t_s"][-1]):
        replay.scrubber.value = t  # as a browser's drag would
        row = int(np.flatnonzero(log["t_s"] <= t + 1e-12)[-1])
        np.testing.assert_allclose(_robot_mm(client), [log["x_mm"][row], log["y_mm"][row]])
        k = int(log["waypoint_index"][row])
        target = client.app.state.scene.server.scene.get_handle_by_name("/run/target")
        np.testing.assert_allclose(
            np.asarray(target.position[:2]) * MM_PER_M, record["waypoints"][k], atol=1e-9
        )
    trail = client.app.state.scene.server.scene.get_handle_by_name("/run/trail/0")
    assert trail is not None


def test_play_runs_to_the_end_and_stops_there(client, submit, wait_for_status, wait_until, replay):
    record, log = _stored_run(client, submit, wait_for_status, waypoints=[[0, 0], [60, 0]])
    replay.load(record["id"])
    replay.speed.value = 20.0
    press(replay.play_button)
    assert replay.playing
    wait_until(lambda: not replay.playing, "the replay to reach the end")
    assert replay.position() == pytest.approx(log["t_s"][-1])
    end = np.array([log["x_mm"][-1], log["y_mm"][-1]])
    wait_until(lambda: np.allclose(_robot_mm(client), end), "the robot at the last sample")
    wait_until(
        lambda: abs(replay.scrubber.value - log["t_s"][-1]) <= 0.005, "the scrubber at the end"
    )
    assert replay.frames_drawn > 2
    wait_until(lambda: replay.status.content.startswith("**paused**"), "the status")
    wait_until(lambda: len(replay.cte_plot.data[0]) > 2, "the played curve")
    assert replay.cte_plot.data[0][-1] <= log["t_s"][-1]


def test_the_runs_tab_opens_a_run_on_the_timeline(client, submit, wait_for_status, replay):
    record, log = _stored_run(client, submit, wait_for_status, waypoints=[[0, 0], [80, 0]])
    past = next(p for p in client.app.state.scene.panels if isinstance(p, PastRunsPanel))
    past.refresh()
    past.choice.value = next(o for o in past.choice.options if record["id"][:6] in o)
    press(past.replay_button)
    assert replay.timeline.key == record["id"] and replay.scrubber.max == log["t_s"][-1]


def test_a_page_link_opens_a_run_in_the_replay_tab(client, submit, wait_for_status, replay):
    record, _ = _stored_run(client, submit, wait_for_status, waypoints=[[0, 0], [50, 0]])
    assert client.get(f"/?run={record['id']}").status_code == 200
    assert replay.timeline is not None and replay.timeline.key == record["id"]
    assert record["id"][:6] in replay.choice.value
    assert client.get("/?run=nope").status_code == 200
    assert replay.status.content.startswith("Cannot replay run `nope`")


def test_a_live_run_is_scrubbed_back_then_rejoined(client, submit, wait_until, replay):
    created = submit(client, waypoints=[[0, 0], [400, 0]], realtime=True, speed=1.0)
    scene = client.app.state.scene

    def following() -> bool:
        try:
            return scene.publisher.followed()[0] == created["id"]
        except Conflict:  # not playing yet
            return False

    wait_until(following, "the live run")

    def played_s() -> float:
        try:
            return scene.runs.live(created["id"])[1]
        except Conflict:  # still being simulated
            return 0.0

    wait_until(lambda: played_s() > 1.0, "a second played")
    press(replay.live_button)
    assert replay.timeline.key == created["id"] and not replay.rejoin_button.disabled
    edge = replay.scrubber.max
    assert 1.0 < edge < 10.0 and replay.position() == pytest.approx(edge)
    result, _ = scene.runs.live(created["id"])
    replay.scrubber.value = 0.5
    row = int(np.flatnonzero(result.column("t_s") <= 0.5 + 1e-12)[-1])
    scrubbed = result.trace[row, 1:3]
    np.testing.assert_allclose(_robot_mm(client), scrubbed)
    # The live edge moves on while the robot stays where it was scrubbed to.
    wait_until(lambda: replay.scrubber.max > edge + 0.5, "the live edge to move on")
    np.testing.assert_allclose(_robot_mm(client), scrubbed)
    press(replay.rejoin_button)
    assert replay.timeline is None and replay.scrubber.disabled
    played = scene.runs.live(created["id"])[1]
    wait_until(lambda: _robot_mm(client)[0] > 40.0 * (played - 0.5), "the robot back at the run")
    client.post(f"/api/runs/{created['id']}/cancel")
