"""Driving the scene page in headless Chromium, for the browser tests, bench_stream and the
README screenshots: start `hilare serve`, open the page, click world points, read nodes.

Uses Debian's `chromium` through the Python `playwright` package (never `playwright install`,
which downloads); WebGL then runs on SwiftShader. Both are imported only when used. Positions
are in mm, like the rest of the app; the page's scene is in metres.

    python -m app.scene.browser screenshots static/screenshots   # the README's pictures
"""

from __future__ import annotations

import argparse
import contextlib
import shutil
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

import httpx

from app.scene.geometry import MM_PER_M

CHROMIUM_ARGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--enable-unsafe-swiftshader",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
)
VIEWPORT = {"width": 640, "height": 480}
# The "Software WebGL rendering detected" toast covers this much of the top left [px].
TOAST_PX = (300, 140)
READY_JS = """() => window.__viserPointer !== undefined
    && window.__viserPointer.hasSceneClickFilter()
    && !document.body.innerText.includes("Connecting")"""
# A scene point [m] to page pixels. The client adds half a pixel to the pointer position (it
# rays through pixel centres), so the point is moved back by that half pixel.
SCREEN_POINT_JS = """([x, y, z]) => {
  const m = window.__viserMutable, camera = m.camera, root = m.nodeRefFromName[""];
  root.updateWorldMatrix(true, false);
  camera.updateMatrixWorld();
  const p = new camera.position.constructor(x, y, z).applyMatrix4(root.matrixWorld).project(camera);
  const r = m.canvas.getBoundingClientRect();
  return [r.left + (p.x + 1) / 2 * r.width - 0.5, r.top + (1 - p.y) / 2 * r.height - 0.5];
}"""
NODE_POSITION_JS = """(name) => {
  const node = window.__viserMutable.nodeRefFromName[name];
  return node ? [node.position.x, node.position.y, node.position.z] : null;
}"""


def missing_browser() -> str | None:
    """Why the browser cannot run here, or None."""
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        return "the playwright Python package is not installed (pip install playwright)"
    if shutil.which("chromium") is None:
        return "no chromium on PATH (apt-get install -y chromium)"
    return None


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


@contextlib.contextmanager
def serve(data_dir: str | Path) -> Iterator[str]:
    """`hilare serve` in a subprocess on a free port; yields its base URL ("http://.../")."""
    port = free_port()
    command = [sys.executable, "-c", "from app.cli import main; main()", "serve"]
    process = subprocess.Popen(
        [*command, "--port", str(port), "--data-dir", str(data_dir)],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    base = f"http://127.0.0.1:{port}/"
    try:
        line = process.stdout.readline()
        if base not in line:
            raise RuntimeError(f"hilare serve did not start: {line}{process.stdout.read()}")
        yield base
    finally:
        process.terminate()
        try:
            process.wait(timeout=30)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()


@contextlib.contextmanager
def chromium() -> Iterator[object]:
    """A headless Debian Chromium (playwright Browser)."""
    from playwright.sync_api import sync_playwright

    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(
            executable_path=shutil.which("chromium"), args=list(CHROMIUM_ARGS)
        )
        try:
            yield browser
        finally:
            browser.close()


def open_scene(browser, url: str, viewport: dict | None = None, timeout_s: float = 60.0):
    """A new page on the scene, once it is connected and takes clicks (playwright Page)."""
    page = browser.new_page(viewport=viewport or VIEWPORT, accept_downloads=True)
    page.goto(url)
    page.wait_for_function(READY_JS, timeout=timeout_s * 1000)
    return page


def screen_point(page, xy_mm, z_mm: float = 0.0) -> tuple[float, float]:
    """Where the world point (x, y, z) [mm] is on the page [px]."""
    x, y = xy_mm
    return tuple(page.evaluate(SCREEN_POINT_JS, [x / MM_PER_M, y / MM_PER_M, z_mm / MM_PER_M]))


def click_ground(page, xy_mm) -> None:
    """A mouse click on the platform at (x, y) [mm]; refuses points under the WebGL toast."""
    px, py = screen_point(page, xy_mm)
    if px < TOAST_PX[0] and py < TOAST_PX[1]:
        raise ValueError(f"{xy_mm} is at ({px:.0f}, {py:.0f}) px, under the WebGL toast")
    page.mouse.click(px, py)


def choose(page, label: str, option: str) -> None:
    """Pick `option` in the panel's dropdown labelled `label`."""
    page.get_by_label(label, exact=True).click()
    page.get_by_role("option", name=option, exact=True).click()


def node_position_mm(page, name: str) -> tuple[float, float, float] | None:
    """A scene node's position [mm] in its parent's frame, or None if it is not in the page."""
    position = page.evaluate(NODE_POSITION_JS, name)
    return None if position is None else tuple(v * MM_PER_M for v in position)


def wait_until(condition, what: str, timeout_s: float = 60.0, poll_s: float = 0.05):
    """Poll condition() until it is truthy (and return it), or raise AssertionError."""
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        value = condition()
        if value:
            return value
        time.sleep(poll_s)
    raise AssertionError(f"timed out waiting for {what}")


def take_screenshots(out_dir: Path) -> list[Path]:
    """The README's pictures: the So run in progress, and a PRM plan around the obstacles."""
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
        page.screenshot(path=paths[1])
    return paths


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m app.scene.browser")
    sub = parser.add_subparsers(dest="command", required=True)
    shots = sub.add_parser("screenshots", help="take the README screenshots")
    shots.add_argument("out_dir", type=Path)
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
