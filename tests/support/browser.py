"""Driving the scene page in headless Chromium, for the browser tests, bench_stream and the
README screenshots: open the page, click world points, read nodes.

Uses Debian's `chromium` through the Python `playwright` package (never `playwright install`,
which downloads); WebGL then runs on SwiftShader. playwright is imported only when used.
Positions are in mm, like the rest of the app; the page's scene is in metres.
"""

from __future__ import annotations

import contextlib
import shutil
from collections.abc import Iterator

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
    close_notifications(page, timeout_s)
    return page


def close_notifications(page, timeout_s: float = 60.0) -> None:
    """Close the page's toasts: viser shows a new page the toast of the last file upload of any
    page too, and a toast takes the clicks meant for the scene under it."""
    close = page.locator(".mantine-Notification-closeButton")
    for _ in range(close.count()):
        close.first.click()
    page.wait_for_function(
        "() => !document.querySelector('.mantine-Notification-root')", timeout=timeout_s * 1000
    )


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


def drag_ground(page, points_mm, modifier: str = "Shift", on_the_way=None) -> None:
    """Press at the first of the (x, y) [mm] points, move through the others with `modifier`
    held, and release at the last; `on_the_way()` runs before the release (the button held)."""
    pixels = [screen_point(page, p) for p in points_mm]
    for px, py in pixels:
        if px < TOAST_PX[0] and py < TOAST_PX[1]:
            raise ValueError(f"({px:.0f}, {py:.0f}) px is under the WebGL toast")
    page.keyboard.down(modifier)
    try:
        page.mouse.move(*pixels[0])
        page.mouse.down()
        for px, py in pixels[1:]:
            page.mouse.move(px, py, steps=8)
            page.wait_for_timeout(60)  # paces the pointer for the client's ~20 Hz drag events
        if on_the_way is not None:
            on_the_way()
        page.mouse.up()
    finally:
        page.keyboard.up(modifier)


def text_field(page, label: str):
    """The panel's text input labelled `label` (viser's text label points at no input id, so
    it is found as the input in the label's row; a playwright Locator)."""
    return page.locator(f"xpath=//label[normalize-space()='{label}']/../../..//input").first
