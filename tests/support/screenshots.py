"""The README's pictures, taken in headless Chromium against a real `hilare serve`:

python -m tests.support.screenshots static/screenshots
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
from pathlib import Path

import httpx

from app.records import RunSummary
from app.scene.panels.past_runs import run_label
from tests.support.browser import (
    choose,
    chromium,
    click_ground,
    drag_ground,
    missing_browser,
    node_position_mm,
    open_scene,
    text_field,
)
from tests.support.server import serve, wait_until

WAVE_T = [i / 24 for i in range(25)]
LOOP_A = [i * 1.9 * math.pi / 24 for i in range(25)]  # most of a circle, still being drawn


def take_screenshots(out_dir: Path) -> list[Path]:
    """The README's pictures: the So run in progress, the Controllers tab with three laws'
    robots driving the rectangle, a PRM plan around the obstacles, freehand strokes, a word
    written with *Write*, a stored So run on the replay timeline, and two So runs compared."""
    out_dir.mkdir(parents=True, exist_ok=True)
    viewport = {"width": 800, "height": 600}
    with tempfile.TemporaryDirectory() as data_dir, serve(data_dir) as base, chromium() as browser:
        http = httpx.Client(base_url=base, timeout=60)
        page = open_scene(browser, base, viewport)
        toast = page.get_by_text("Software WebGL rendering detected")
        toast.locator("xpath=../..").get_by_role("button").click()  # not what users see
        page.get_by_role("button", name="Load preset").click()  # "so" is preselected
        wait_until(lambda: len(http.get("api/scene").json()["waypoints"]) == 43, "the So path")
        page.get_by_role("tab", name="Run", exact=True).click()
        page.get_by_role("button", name="Run", exact=True).click()
        wait_until(
            lambda: (
                (r := http.get("api/runs", params={"limit": 1}).json()["runs"])
                and r[0]["status"] == "running"
                and r[0]["progress"] > 0.55
            ),
            "the So run to pass half way",
        )
        paths = [out_dir / "so-run.png"]
        page.screenshot(path=paths[0])
        page.get_by_role("button", name="Stop").click()
        wait_until(
            lambda: (
                http.get("api/runs", params={"limit": 1}).json()["runs"][0]["status"] == "cancelled"
            ),
            "the So run to stop",
        )
        paths.append(_compare_tab(page, http, out_dir))
        page.get_by_role("tab", name="Path").click()
        choose(page, "Preset", "prm")
        page.get_by_role("button", name="Load preset").click()
        page.get_by_role("button", name="Plan", exact=True).click()  # the mode
        wait_until(lambda: page.get_by_role("button", name="Plan", exact=True).count() == 2, "")
        for point in ((850.0, 150.0), (150.0, 1400.0)):  # start, goal
            click_ground(page, point)
            page.wait_for_timeout(200)
        page.get_by_role("button", name="Plan", exact=True).last.click()
        wait_until(
            lambda: http.get("api/scene").json()["waypoints"][0] != [200.0, 200.0], "the plan"
        )
        page.wait_for_timeout(1500)
        paths.append(out_dir / "prm-plan.png")
        page.screenshot(path=paths[-1])
        paths.append(out_dir / "freehand-stroke.png")
        _freehand(page, http, paths[-1])
        paths.append(out_dir / "written-so.png")
        _written(page, http, paths[-1])
        paths += replay_and_compare(page, http, out_dir)
    return paths


def _batch_run(http: httpx.Client, **body) -> RunSummary:
    url = http.post("api/runs", json=body).json()["url"]
    wait_until(lambda: http.get(url).json()["status"] == "done", "a batch run")
    return RunSummary.model_validate(http.get(url).json())


def replay_and_compare(page, http: httpx.Client, out_dir: Path) -> list[Path]:
    """The So run scrubbed to 60 % on the Replay tab; the paper's d_T against 60 mm."""
    page.get_by_role("tab", name="Path").click()
    page.get_by_role("button", name="Waypoints", exact=True).click()  # the mode
    choose(page, "Preset", "so")
    page.get_by_role("button", name="Load preset").click()
    paper = _batch_run(http, preset="so")
    soft = _batch_run(http, preset="so", params={"d_t_mm": 60.0})
    wait_until(lambda: page.get_by_text("Planned").count() == 0, "the plan's note to close")
    http.get("", params={"run": paper.id})  # the page link opens it in the Replay tab
    page.get_by_role("tab", name="Replay", exact=True).click()
    thumb = page.get_by_role("slider").last
    box = thumb.locator("xpath=ancestor::div[contains(@class, 'Slider-root')]").bounding_box()
    page.mouse.click(box["x"] + 0.6 * box["width"], box["y"] + box["height"] / 2)
    wait_until(lambda: float(thumb.get_attribute("aria-valuenow")) > 0, "the scrubbed time")
    page.wait_for_timeout(1500)
    paths = [out_dir / "replay-timeline.png"]
    page.screenshot(path=paths[0])
    page.get_by_role("tab", name="Compare", exact=True).click()
    choose(page, "Run A", run_label(paper))
    choose(page, "Run B", run_label(soft))
    page.get_by_role("button", name="Compare", exact=True).click()
    wait_until(lambda: page.get_by_text("B−A").count(), "the comparison table")
    page.wait_for_timeout(1500)
    paths.append(out_dir / "compare-runs.png")
    page.screenshot(path=paths[1])
    return paths


def _empty_waypoints_mode(page, http) -> None:
    assert http.put("api/scene", json={"waypoints": []}).status_code == 200
    page.get_by_role("button", name="Waypoints", exact=True).click()
    wait_until(lambda: page.get_by_text("Waypoints · 0 waypoints").count(), "an empty path")


def _freehand(page, http, path: Path) -> None:
    """A wave drawn with shift-drag, made waypoints, and a second stroke while it is drawn."""
    _empty_waypoints_mode(page, http)
    wave = [(150.0 + 700.0 * t, 350.0 + 140.0 * math.sin(4 * math.pi * t)) for t in WAVE_T]
    drag_ground(page, wave)
    wait_until(lambda: len(http.get("api/scene").json()["waypoints"]) > 10, "the wave")
    loop = [(500.0 + 220.0 * math.sin(a), 850.0 - 220.0 * math.cos(a)) for a in LOOP_A]

    def shoot() -> None:
        wait_until(lambda: node_position_mm(page, "/stroke/live") is not None, "the live stroke")
        page.wait_for_timeout(500)  # let software WebGL draw it
        page.screenshot(path=path)

    drag_ground(page, loop, on_the_way=shoot)


def _written(page, http, path: Path) -> None:
    """ "So" written by the Path tab's Write, the Draw folder in view."""
    _empty_waypoints_mode(page, http)
    text_field(page, "Word").fill("So")
    write = page.get_by_role("button", name="Write", exact=True)
    write.click()
    wait_until(lambda: len(http.get("api/scene").json()["waypoints"]) > 10, "the written word")
    write.scroll_into_view_if_needed()
    page.wait_for_timeout(1500)  # let software WebGL draw it
    page.screenshot(path=path)


def _compare_tab(page, http: httpx.Client, out_dir: Path) -> Path:
    """Three laws compared on the rectangle, their robots part way round."""
    rectangle = http.get("api/presets/rectangle").json()
    scene = {"waypoints": rectangle["waypoints"], "start_pose": rectangle["start_pose"]}
    assert http.put("api/scene", json=scene).status_code == 200
    page.get_by_role("tab", name="Controllers", exact=True).click()
    page.get_by_label("turn_then_go", exact=True).check()
    page.get_by_role("button", name="Compare", exact=True).click()
    wait_until(  # on the rectangle's second side
        lambda: (p := node_position_mm(page, "/compare/robots/kanayama")) and p[1] > 320.0,
        "the robots to be part way round",
    )
    path = out_dir / "compare-tab.png"
    page.screenshot(path=path)
    return path


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m tests.support.screenshots")
    parser.add_argument("out_dir", type=Path, help="where the PNG files go")
    args = parser.parse_args(argv)
    reason = missing_browser()
    if reason:
        print(f"error: {reason}", file=sys.stderr)
        return 2
    for path in take_screenshots(args.out_dir):
        print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
