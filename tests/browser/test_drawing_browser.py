"""Drawing in real headless Chromium against a real `hilare serve`: a shift-drag stroke becomes
waypoints along it and one Undo removes it, Write "So" gives a path that runs to the goal, and
the keyboard shortcuts edit the scene."""

from __future__ import annotations

import math

import pytest
import shapely

from tests.support.browser import click_ground, drag_ground, node_position_mm, text_field
from tests.support.server import wait_until

pytestmark = pytest.mark.browser

STROKE = [(300.0, 400.0), (700.0, 400.0), (700.0, 900.0)]  # an L, 900 mm long
SPACING_MM = 55.0  # the panel's default


def waypoints(http) -> list[list[float]]:
    return http.get("api/scene").json()["waypoints"]


def test_a_shift_drag_stroke_becomes_waypoints_and_one_undo_removes_it(page, http):
    click_ground(page, (200.0, 250.0))
    before = wait_until(lambda: (w := waypoints(http)) and len(w) == 1 and w, "the click")

    def shown_while_drawing():
        wait_until(lambda: node_position_mm(page, "/stroke/live") is not None, "the live stroke")

    drag_ground(page, STROKE, on_the_way=shown_while_drawing)
    after = wait_until(lambda: (w := waypoints(http)) and len(w) > 1 and w, "the stroke")
    wait_until(lambda: node_position_mm(page, "/stroke/live") is None, "the live stroke gone")
    assert after[0] == before[0]
    stroke = after[1:]
    drawn = shapely.LineString(STROKE)
    # Screen pixels are a few mm on this platform view: the waypoints lie along the L...
    assert all(drawn.distance(shapely.Point(p)) <= 12.0 for p in stroke)
    assert math.dist(stroke[0], STROKE[0]) <= 12.0 and math.dist(stroke[-1], STROKE[-1]) <= 12.0
    # ... no more than the spacing apart, and no more of them than the spacing needs: each leg
    # in ceil(length / spacing) pieces, plus a point or two where the corner is rounded.
    gaps = [math.dist(a, b) for a, b in zip(stroke, stroke[1:], strict=False)]
    assert max(gaps) <= SPACING_MM + 1e-6
    assert math.ceil(400 / SPACING_MM) + math.ceil(500 / SPACING_MM) + 1 <= len(stroke) <= 22
    page.get_by_role("button", name="Undo", exact=True).first.click()
    wait_until(lambda: waypoints(http) == before, "one Undo to remove the whole stroke")


def test_ctrl_z_undoes_a_click_and_delete_removes_the_last_waypoint(page, http):
    for i, point in enumerate([(300.0, 500.0), (600.0, 800.0), (400.0, 1100.0)]):
        click_ground(page, point)
        wait_until(lambda n=i + 1: len(waypoints(http)) == n, f"waypoint {i}")
    first_two = waypoints(http)[:2]
    page.keyboard.press("Control+z")
    wait_until(lambda: waypoints(http) == first_two, "Ctrl+Z to undo the third click")
    page.keyboard.press("Delete")
    wait_until(lambda: waypoints(http) == first_two[:1], "Delete to remove the last waypoint")


def test_escape_cancels_a_pending_box_corner_then_leaves_obstacles_mode(page, http):
    page.get_by_role("button", name="Obstacles", exact=True).click()
    wait_until(lambda: page.get_by_text("Obstacles ·").count(), "Obstacles mode")
    click_ground(page, (300.0, 700.0))
    wait_until(lambda: page.get_by_text("opposite corner").count(), "the first corner")
    page.keyboard.press("Escape")
    wait_until(lambda: page.get_by_text("click two corners").count(), "the corner cancelled")
    page.keyboard.press("Escape")
    wait_until(lambda: page.get_by_text("Waypoints ·").count(), "Waypoints mode")
    assert http.get("api/scene").json()["obstacles"] == []


def test_write_so_makes_a_path_that_runs_to_the_goal(page, http):
    text_field(page, "Word").fill("So")
    page.get_by_role("button", name="Write", exact=True).click()
    written = wait_until(lambda: (w := waypoints(http)) and len(w) > 10 and w, "the word")
    xs, ys = zip(*written, strict=True)
    # The panel's defaults: a capital 400 mm high, the baseline from (100, 400) mm.
    assert max(ys) - min(ys) == pytest.approx(400.0, abs=25.0)
    assert min(xs) >= 100.0 - 25.0 and min(ys) >= 400.0 - 25.0
    page.get_by_role("tab", name="Run", exact=True).click()
    page.get_by_role("button", name="Run", exact=True).click()

    def finished():
        runs = http.get("api/runs", params={"limit": 1}).json()["runs"]
        return runs and runs[0]["status"] == "done" and runs[0]

    run = wait_until(finished, "the written path's run to finish", timeout_s=180)
    assert http.get(f"api/runs/{run['id']}").json()["waypoints"] == [list(p) for p in written]
    assert run["metrics"]["reached_goal"] is True
