"""The panels say what is true right now (headless viser, no browser): the Run tab names the one
run it shows and forgets it on a new path, Run cannot queue a duplicate, gains are checked as
typed, Plan clicks where the robot cannot be are refused with the planner's words, the charts'
axes read well, and stored runs are drawn over their own paths, side by side."""

from __future__ import annotations

import math

import numpy as np
import pytest

from app.playback import Pose
from app.records import FrontPoint
from app.scene.geometry import MM_PER_M
from app.scene.panels.gains import GainsPanel
from app.scene.panels.past_runs import NONE_SHOWN, PastRunsPanel
from app.scene.panels.path import PathPanel
from app.scene.panels.run import NO_RUN, RunPanel, live_text
from app.scene.panels.tune import TunePanel
from hilare_core.errors import InputError
from tests.support.viser_handles import enter, press

SHORT = [[200.0, 200.0], [320.0, 200.0]]
# 600 mm at 40 mm/s: 15 s of simulated time, ≥ 15 s of wall time at speed 1.
LONG = [[200.0, 200.0], [800.0, 200.0]]
BOX = {"polygon": [[400, 400], [500, 400], [500, 500], [400, 500]]}


@pytest.fixture
def scene(client):
    return client.app.state.scene


def panel(scene, kind):
    return next(p for p in scene.panels if isinstance(p, kind))


def click_from_above(scene, x_mm: float, y_mm: float) -> str:
    return scene.model.click((x_mm / MM_PER_M, y_mm / MM_PER_M, 1.0), (0.0, 0.0, -1.0))


def test_the_hint_counts_waypoints_after_every_click(scene):
    hint = panel(scene, PathPanel).hint
    for n, x in enumerate((200.0, 300.0, 400.0), start=1):
        click_from_above(scene, x, 300.0)
        assert hint.content.startswith(f"**Waypoints** · {n} waypoints ·")


def test_the_live_text_counts_waypoints_from_the_start_as_0():
    pose = Pose(
        t_s=12.0,
        x_mm=0.0,
        y_mm=0.0,
        theta_rad=0.0,
        v_mm_s=40.0,
        omega_rad_s=0.0,
        waypoint_index=21,
        n_waypoints=43,
        cross_track_error_mm=0.5,
        avg_cross_track_error_mm=0.25,
        linear_velocity_error_mm_s=-1.5,
        avg_linear_velocity_error_mm_s=1.0,
        command_velocity_error_mm_s=0.0,
        progress=0.5,
        trail_xy_mm=np.zeros((1, 2)),
    )
    text = live_text(pose)
    assert "heading to waypoint 21 of 42 (0 is the start)" in text
    assert "|v − v_r| 1.50 mm/s" in text


def test_a_plan_click_inside_an_obstacle_is_refused_and_changes_nothing(scene):
    scene.model.replace({"waypoints": LONG, "obstacles": [BOX]})
    scene.model.set_mode("plan")
    before = scene.model.snapshot()
    with pytest.raises(InputError, match=r"^start: \(450, 450\) is inside obstacles\[0\], 50\.0"):
        click_from_above(scene, 450.0, 450.0)  # the middle of the 100 mm box, on its top
    # 30 mm from the box: inside the robot's clearance (37 mm radius + 25 mm margin).
    with pytest.raises(InputError, match=r"^start: \(530, 450\) is 30\.0 mm from obstacles\[0\]"):
        click_from_above(scene, 530.0, 450.0)
    assert scene.model.snapshot() == before
    assert click_from_above(scene, 200.0, 700.0) == "plan start"
    with pytest.raises(InputError, match=r"^goal: \(450, 450\) is inside obstacles\[0\]"):
        click_from_above(scene, 450.0, 450.0)
    state = scene.model.snapshot()
    assert state.plan_start == (200.0, 700.0) and state.plan_goal is None
    assert state.waypoints == before.waypoints


def test_a_new_path_clears_the_finished_runs_results(scene, wait_until):
    scene.model.replace({"waypoints": SHORT})
    run = panel(scene, RunPanel)
    run.speed.value = 50
    press(run.run_button)
    wait_until(lambda: "· **done**" in run.metrics.content, "the run's end")
    assert run.download.visible
    assert len(run.cte_plot.data[0]) > 2
    scene.model.replace({"waypoints": LONG})
    assert run.metrics.content == NO_RUN
    assert run.shown_run is None and not run.download.visible
    assert np.array_equal(run.cte_plot.data[0], [0.0, 1.0])  # the empty chart's placeholder
    assert np.array_equal(run.cte_plot.data[1], [0.0, 0.0])


def test_run_is_disabled_while_its_run_plays_and_a_second_press_queues_nothing(scene, wait_until):
    scene.model.replace({"waypoints": LONG})
    run = panel(scene, RunPanel)
    run.speed.value = 1
    press(run.run_button)
    assert run.run_button.disabled
    press(run.run_button)
    records, total = scene.runs.list()
    assert total == 1
    wait_until(lambda: "· **running**" in run.metrics.content, "the run playing")
    assert run.run_button.disabled and not run.stop_button.disabled
    press(run.stop_button)
    wait_until(lambda: not run.run_button.disabled, "Run enabled after the stop")
    assert scene.runs.get(records[0].id).status == "cancelled"


def test_a_refused_gain_goes_back_to_its_last_valid_value(scene):
    gains = panel(scene, GainsPanel)
    k1 = gains.gains["k1"]
    assert gains.changed.content == "All gains are the paper's."
    enter(k1, "0.03")
    assert gains.params()["k1"] == 0.03
    assert gains.changed.content == "**Differs from the paper's:** k1 [1/s] 0.03 (paper 0.0247)"
    for refused in ("-5", "abc", "1e400", "nan"):
        enter(k1, refused)
        assert k1.value == "0.03" and gains.params()["k1"] == 0.03, refused
    enter(gains.gains["v_r_mm_s"], "0")  # the controller needs v_r > 0
    assert gains.gains["v_r_mm_s"].value == "40" and gains.params()["v_r_mm_s"] == 40.0
    for unfinished in ("", "-", "1e"):
        enter(k1, unfinished)  # left to finish; runs keep the last valid value
        assert k1.value == unfinished and gains.params()["k1"] == 0.03
    press(gains.reset_button)
    assert k1.value == "0.0247" and gains.changed.content == "All gains are the paper's."


def test_the_pareto_chart_marks_the_picked_point(scene):
    tune = panel(scene, TunePanel)
    front = [
        FrontPoint(params={"k1": 0.1 * i}, objectives={"cte": c, "vel": v})
        for i, (c, v) in enumerate(((0.5, 4.0), (1.0, 2.0), (2.0, 1.0)))
    ]
    with tune._lock:
        tune._show_front(front)
    tune.front_choice.value = "2: 1.00 mm, 2.00 mm/s"
    x, y, picked = tune.front_plot.data
    assert x.tolist() == [0.5, 1.0, 2.0] and y.tolist() == [4.0, 2.0, 1.0]
    assert math.isnan(picked[0]) and picked[1] == 2.0 and math.isnan(picked[2])
    assert [axis["label"] for axis in tune.front_plot.axes] == [
        "avg cross-track error [mm]",
        "avg |v − v_r| [mm/s]",
    ]


def test_two_stored_runs_are_drawn_side_by_side_and_cleared(scene, wait_until):
    ids = [scene.runs.submit(path).id for path in (SHORT, LONG)]
    wait_until(lambda: all(scene.runs.get(i).status == "done" for i in ids), "the two runs")
    past = panel(scene, PastRunsPanel)
    past.refresh()
    for run_id in ids:
        past.choice.value = next(o for o in past.choice.options if run_id[:6] in o)
        press(past.show_button)
    nodes = scene.server.scene
    for run_id in ids:
        assert nodes.get_handle_by_name(f"/past/{run_id}/trail") is not None
    first, second = (nodes.get_handle_by_name(f"/past/{i}/trail") for i in ids)
    assert not np.array_equal(first.colors, second.colors)
    assert f"**purple** trail: run {ids[0][:6]} · api · 2 waypoints" in past.shown.content
    assert f"**teal** trail: run {ids[1][:6]} · api · 2 waypoints" in past.shown.content
    press(past.clear_button)
    assert all(nodes.get_handle_by_name(f"/past/{i}/trail") is None for i in ids)
    assert past.shown.content == NONE_SHOWN
