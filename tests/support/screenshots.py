"""The README's pictures, taken in headless Chromium against a real `hilare serve`:

python -m tests.support.screenshots static/screenshots
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import httpx

from tests.support.browser import (
    choose,
    chromium,
    click_ground,
    missing_browser,
    node_position_mm,
    open_scene,
)
from tests.support.server import serve, wait_until


def take_screenshots(out_dir: Path) -> list[Path]:
    """The README's pictures: the So run in progress, a PRM plan around the obstacles, and
    the Compare tab with three laws' robots driving the rectangle."""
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
        paths.append(out_dir / "prm-plan.png")  # after compare-tab.png
        page.screenshot(path=paths[2])
    return paths


def _compare_tab(page, http: httpx.Client, out_dir: Path) -> Path:
    """Three laws compared on the rectangle, their robots part way round."""
    rectangle = http.get("api/presets/rectangle").json()
    scene = {"waypoints": rectangle["waypoints"], "start_pose": rectangle["start_pose"]}
    assert http.put("api/scene", json=scene).status_code == 200
    page.get_by_role("tab", name="Compare", exact=True).click()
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
