"""The scene in real headless Chromium against a real `hilare serve`: clicks become waypoints,
a run moves the robot in the page, its log downloads, PRM plans around the obstacles, and
several tabs and REST clients share one scene."""

from __future__ import annotations

import math

import pytest
import shapely

from hilare_core.maps import parse_map
from hilare_core.results import TRACE_COLUMNS
from hilare_core.robot import EPUCK_RADIUS_MM
from tests.support.browser import choose, click_ground, node_position_mm, open_scene, screen_point
from tests.support.server import wait_until

pytestmark = pytest.mark.browser

CLICKED = [(300.0, 500.0), (600.0, 800.0), (400.0, 1100.0)]
SHORT_PATH = {"waypoints": [[250, 300], [550, 300], [550, 600]]}


def waypoints(http) -> list[list[float]]:
    return http.get("api/scene").json()["waypoints"]


def newest_run(http) -> dict:
    return http.get("api/runs", params={"limit": 1}).json()["runs"][0]


def test_ground_clicks_become_waypoints_where_clicked(page, http):
    for i, point in enumerate(CLICKED):
        click_ground(page, point)
        wait_until(lambda n=i + 1: len(waypoints(http)) == n, f"waypoint {i}")
    for (x, y), (wx, wy) in zip(CLICKED, waypoints(http), strict=True):
        assert math.hypot(wx - x, wy - y) <= 5.0
    wait_until(lambda: node_position_mm(page, "/path/segments") is not None, "the segments")


def test_a_run_moves_the_robot_to_the_last_waypoint_and_its_csv_downloads(page, http):
    assert http.put("api/scene", json=SHORT_PATH).status_code == 200

    def at_the_start():  # the redrawn path puts the idle robot on its start pose
        position = node_position_mm(page, "/robot")
        return position if math.hypot(position[0] - 250, position[1] - 300) < 1.0 else None

    start = wait_until(at_the_start, "the robot at the start pose")
    page.get_by_role("tab", name="Run", exact=True).click()
    page.get_by_role("button", name="Run", exact=True).click()
    wait_until(lambda: node_position_mm(page, "/robot") != start, "the robot to move")
    wait_until(lambda: newest_run(http)["status"] == "done", "the run to finish")
    last = SHORT_PATH["waypoints"][-1]

    def near_the_end():
        x, y, _ = node_position_mm(page, "/robot")
        return math.hypot(x - last[0], y - last[1]) <= 30.0  # d_T = 27 mm

    wait_until(near_the_end, "the robot to end near the last waypoint")
    with page.expect_download() as download:
        page.get_by_role("button", name="CSV", exact=True).click()
    with open(download.value.path(), encoding="utf-8") as log:
        assert log.readline().strip() == ",".join(TRACE_COLUMNS)
    assert download.value.suggested_filename == f"hilare-{newest_run(http)['id']}.csv"


def test_prm_preset_then_plan_gives_waypoints_clear_of_the_obstacles(page, http):
    choose(page, "Preset", "prm")
    page.get_by_role("button", name="Load preset").click()
    wait_until(lambda: http.get("api/scene").json()["obstacles"], "the prm obstacles")
    before = waypoints(http)
    # A click on an obstacle's top (60 mm high) adds no waypoint: clicks apply in order, so
    # once the ground click after it has added its waypoint, the first one has been handled.
    page.mouse.click(*screen_point(page, (240, 470), z_mm=60.0))
    click_ground(page, (850.0, 150.0))
    after = wait_until(lambda: (w := waypoints(http)) != before and w, "the ground click")
    assert after[:-1] == before and math.dist(after[-1], (850.0, 150.0)) <= 5.0
    before = after
    page.get_by_role("button", name="Plan", exact=True).click()  # the mode (Plan tab shows)
    wait_until(lambda: page.get_by_text("Plan ·").count(), "Plan mode")
    start, goal = (850.0, 150.0), (850.0, 1300.0)
    click_ground(page, start)
    click_ground(page, goal)
    page.get_by_role("button", name="Plan", exact=True).last.click()
    planned = wait_until(lambda: (w := waypoints(http)) != before and w, "the plan")
    assert math.dist(planned[0], start) <= 5.0 and math.dist(planned[-1], goal) <= 5.0
    scene = http.get("api/scene").json()
    obstacles = parse_map({"bounds": scene["bounds"], "obstacles": scene["obstacles"]})
    path = shapely.LineString(planned)
    for footprint in obstacles.geometries:
        assert path.distance(footprint) >= EPUCK_RADIUS_MM


def test_two_tabs_share_the_scene_and_a_rest_run_plays_in_both(page, chromium, base_url, http):
    other = open_scene(chromium, base_url)
    try:
        click_ground(page, CLICKED[0])
        wait_until(lambda: len(waypoints(http)) == 1, "the first tab's click")
        click_ground(other, CLICKED[1])
        wait_until(lambda: len(waypoints(http)) == 2, "the second tab's click")
        for tab in (page, other):
            wait_until(lambda t=tab: node_position_mm(t, "/path/segments"), "both tabs' path")
        still = [node_position_mm(tab, "/robot") for tab in (page, other)]
        created = http.post("api/runs", json={**SHORT_PATH, "realtime": True, "speed": 20}).json()
        for tab, before in zip((page, other), still, strict=True):
            wait_until(lambda t=tab, b=before: node_position_mm(t, "/robot") != b, "the robot")
            wait_until(lambda t=tab: node_position_mm(t, "/run/trail/0"), "the trail")
        http.post(f"api/runs/{created['id']}/cancel")
    finally:
        other.close()


def test_obstacle_from_two_corners_select_delete_and_a_waypoint_upload(page, http, tmp_path):
    page.get_by_role("button", name="Obstacles", exact=True).click()
    # The mode applies on viser's thread pool, clicks on its event loop: wait for the mode.
    wait_until(lambda: page.get_by_text("Obstacles ·").count(), "Obstacles mode")
    click_ground(page, (250, 700))
    wait_until(lambda: page.get_by_text("click the opposite corner").count(), "the first corner")
    click_ground(page, (450, 850))
    box = wait_until(lambda: http.get("api/scene").json()["obstacles"], "the box")
    assert len(box) == 1
    corners = shapely.Polygon(box[0]["polygon"])
    assert shapely.Polygon([(250, 700), (450, 700), (450, 850), (250, 850)]).equals_exact(
        shapely.orient_polygons(corners), tolerance=5.0
    )
    page.mouse.click(*screen_point(page, (350, 775), z_mm=60.0))  # its top: select it
    wait_until(lambda: page.get_by_text("obstacle 0 selected").count(), "the selection")
    page.get_by_role("button", name="Delete", exact=True).click()
    wait_until(lambda: http.get("api/scene").json()["obstacles"] == [], "the deletion")
    page.get_by_role("button", name="Waypoints", exact=True).click()
    upload = tmp_path / "path.csv"
    upload.write_text("x_mm,y_mm\n200,200\n500,250\n700,600\n", encoding="utf-8")
    page.locator("input[type=file][accept^='.json']").set_input_files(upload)
    wait_until(lambda: waypoints(http) == [[200, 200], [500, 250], [700, 600]], "the upload")
