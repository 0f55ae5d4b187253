"""The page tells the truth at the moment it matters, in real headless Chromium against a real
`hilare serve`: the waypoint count follows every click, the Run tab names the one run it shows
and forgets it on a new path, Run is disabled while its run plays, a Plan click inside an
obstacle is refused with the planner's words, a bad gain is refused as typed, a refused upload
does not claim success, and /runs asks before deleting."""

from __future__ import annotations

import contextlib

import pytest

from tests.support.browser import (
    choose,
    click_ground,
    node_position_mm,
    open_scene,
    screen_point,
)
from tests.support.server import wait_until

pytestmark = pytest.mark.browser

SHORT_PATH = {"waypoints": [[250, 300], [550, 300], [550, 600]]}
# 1800 mm at 40 mm/s: 45 s simulated, 4.5 s at the Run tab's default 10 × speed.
LONG_PATH = {"waypoints": [[200, 200], [1000, 200], [1000, 1200]]}


def waypoints(http) -> list[list[float]]:
    return http.get("api/scene").json()["waypoints"]


def newest_run(http) -> dict:
    return http.get("api/runs", params={"limit": 1}).json()["runs"][0]


def field(page, label: str):
    """The panel's text input labelled `label`."""
    return page.locator(f"xpath=//label[normalize-space(.)='{label}']/following::input[1]")


def test_the_hint_counts_the_waypoints_after_every_click(page, http):
    for n, point in enumerate([(300.0, 500.0), (600.0, 800.0), (750.0, 450.0)], start=1):
        click_ground(page, point)
        wait_until(lambda n=n: len(waypoints(http)) == n, f"waypoint {n}")
        hint = page.get_by_text(f"Waypoints · {n} waypoints ·")
        wait_until(hint.count, f"the hint saying {n} waypoints")


def test_the_run_tab_names_its_run_and_forgets_it_on_a_new_path(page, http):
    assert http.put("api/scene", json=SHORT_PATH).status_code == 200
    page.get_by_role("tab", name="Run", exact=True).click()
    page.get_by_role("button", name="Run", exact=True).click()
    wait_until(lambda: newest_run(http)["status"] == "done", "the run to finish")
    run = newest_run(http)
    assert run["source"] == "gui"
    title = f"run {run['id'][:6]} · gui · 3 waypoints · done"
    wait_until(lambda: page.get_by_text(title).count(), "the Run tab naming the run")
    assert http.put("api/scene", json={"waypoints": [[200, 200], [600, 200]]}).status_code == 200
    wait_until(lambda: page.get_by_text("No run on this path yet").count(), "the results cleared")
    assert page.get_by_text(title).count() == 0


def test_run_is_disabled_while_its_run_plays(page, http):
    assert http.put("api/scene", json=LONG_PATH).status_code == 200
    runs_before = http.get("api/runs").json()["total"]
    page.get_by_role("tab", name="Run", exact=True).click()
    run_button = page.get_by_role("button", name="Run", exact=True)
    run_button.click()
    wait_until(run_button.is_disabled, "Run disabled")
    run_button.click(force=True)  # a second click on the disabled button queues nothing
    wait_until(lambda: newest_run(http)["status"] == "running", "the run playing")
    assert run_button.is_disabled()
    page.get_by_role("button", name="Stop", exact=True).click()
    wait_until(lambda: newest_run(http)["status"] == "cancelled", "the run cancelled")
    wait_until(run_button.is_enabled, "Run enabled again")
    assert http.get("api/runs").json()["total"] == runs_before + 1


def test_a_plan_click_inside_an_obstacle_is_refused_and_changes_nothing(page, http):
    choose(page, "Preset", "prm")
    page.get_by_role("button", name="Load preset").click()
    wait_until(lambda: http.get("api/scene").json()["obstacles"], "the prm obstacles")
    before = waypoints(http)
    page.get_by_role("button", name="Plan", exact=True).click()
    wait_until(lambda: page.get_by_text("Plan ·").count(), "Plan mode")
    # The preset's ends are the Plan start and goal: a next click would be a new start.
    wait_until(lambda: node_position_mm(page, "/plan/goal"), "the preset's goal")
    page.mouse.click(*screen_point(page, (240, 470), z_mm=60.0))  # an obstacle's top
    wait_until(lambda: page.get_by_text("is inside obstacles[").count(), "the refusal")
    assert page.get_by_text("start: (").count()  # the planner's message names the field
    assert waypoints(http) == before
    start = node_position_mm(page, "/plan/start")
    assert abs(start[0] - before[0][0]) < 0.5 and abs(start[1] - before[0][1]) < 0.5
    assert node_position_mm(page, "/plan/goal") is not None


def test_an_invalid_gain_is_refused_as_typed_and_not_kept_across_page_loads(
    page, chromium, base_url
):
    page.get_by_role("tab", name="Gains", exact=True).click()
    k1 = field(page, "k1 [1/s]")
    wait_until(lambda: k1.input_value() == "0.0247", "the paper's k1")
    k1.fill("-5")
    wait_until(lambda: page.get_by_text("k1: must be >= 0").count(), "the rule")
    wait_until(lambda: k1.input_value() == "0.0247", "k1 back to its last valid value")
    k1.fill("0.03")
    wait_until(lambda: page.get_by_text("Differs from the paper's").count(), "the marker")
    k1.fill("abc")
    wait_until(lambda: page.get_by_text("k1: must be a number").count(), "the number rule")
    wait_until(lambda: k1.input_value() == "0.03", "k1 back to 0.03")
    k1.fill("")  # unfinished: left as it is until the next page load
    other = open_scene(chromium, base_url)
    try:
        other.get_by_role("tab", name="Gains", exact=True).click()
        wait_until(lambda: field(other, "k1 [1/s]").input_value() == "0.03", "0.03 on a load")
    finally:
        other.close()
        page.get_by_role("button", name="Reset to the paper's").click()
        wait_until(lambda: k1.input_value() == "0.0247", "the paper's k1 again")


def test_a_refused_upload_does_not_claim_it_was_uploaded(page, tmp_path):
    from playwright.sync_api import Error as PlaywrightError

    bad = tmp_path / "bad.csv"
    bad.write_text("x_mm,y_mm\n200,200\nnot,a number\n", encoding="utf-8")
    toast = page.locator(".mantine-Notification-root", has_text="Uploading bad.csv")
    refusal = page.get_by_text("Upload refused")
    page.locator("input[type=file][accept^='.json']").set_input_files(bad)
    wait_until(lambda: toast.count() or refusal.count(), "viser's upload toast")
    # Hovered, viser's toast does not close by itself: only the app can close it.
    with contextlib.suppress(PlaywrightError):
        toast.hover(timeout=5000)
    wait_until(refusal.count, "the refusal")
    success = page.get_by_text("File uploaded successfully.")
    wait_until(lambda: toast.count() == 0 and success.count() == 0, "the success toast closed")
    assert page.get_by_text("x_mm: must be a number").count()


def test_runs_page_delete_asks_first(chromium, base_url, http):
    run_id = http.post("api/runs", json=SHORT_PATH).json()["id"]
    wait_until(lambda: http.get(f"api/runs/{run_id}").json()["status"] == "done", "done")
    created = http.get(f"api/runs/{run_id}").json()
    runs_page = chromium.new_page()
    try:
        runs_page.goto(base_url + "runs")
        row = runs_page.locator("#runs tbody tr").first  # the newest
        wait_until(lambda: created["created_at"][11:19] in row.inner_text(), "the run listed")
        asked = []

        def answer(dialog, accept: bool) -> None:
            asked.append(dialog.message)
            dialog.accept() if accept else dialog.dismiss()

        runs_page.once("dialog", lambda d: answer(d, False))
        row.get_by_role("button", name="Delete").click()
        wait_until(lambda: asked, "the confirmation")
        assert "cannot be undone" in asked[0]
        assert http.get(f"api/runs/{created['id']}").status_code == 200
        runs_page.once("dialog", lambda d: answer(d, True))
        row.get_by_role("button", name="Delete").click()
        wait_until(lambda: http.get(f"api/runs/{created['id']}").status_code == 404, "the deletion")
    finally:
        runs_page.close()
