"""Replay and scenario files in real headless Chromium against a real `hilare serve`: a stored
run opened by its page link and scrubbed puts the robot where the trace was at the scrubber's
time; a scenario file uploaded in the page runs and comes back as the same scenario."""

from __future__ import annotations

import csv
import io
import json
import math

import numpy as np
import pytest

from tests.support.browser import node_position_mm, open_scene
from tests.support.server import wait_until

pytestmark = pytest.mark.browser

PATH = [[250.0, 300.0], [550.0, 300.0], [550.0, 600.0]]


def _stored_run(http, **body) -> tuple[dict, dict[str, np.ndarray]]:
    url = http.post("api/runs", json=body).json()["url"]
    record = wait_until(lambda: (r := http.get(url).json())["status"] == "done" and r, "done")
    rows = list(csv.DictReader(io.StringIO(http.get(record["logs"]["csv"]).text)))
    return record, {key: np.array([float(r[key]) for r in rows]) for key in rows[0]}


def _on_the_trace(page, thumb, log) -> float | None:
    """The scrubber's time if the robot in the page is at the trace's sample of that time."""
    t = float(thumb.get_attribute("aria-valuenow"))
    row = int(np.flatnonzero(log["t_s"] <= t + 1e-9)[-1]) if t >= log["t_s"][0] else 0
    x, y, _ = node_position_mm(page, "/robot")
    return t if math.hypot(x - log["x_mm"][row], y - log["y_mm"][row]) < 0.01 else None


def test_scrubbing_a_linked_run_puts_the_robot_on_its_trace(chromium, base_url, http):
    record, log = _stored_run(http, waypoints=PATH)
    page = open_scene(chromium, f"{base_url}?run={record['id']}")
    try:
        page.get_by_role("tab", name="Replay", exact=True).click()
        duration = log["t_s"][-1]
        sliders = page.get_by_role("slider")

        def scrubber():
            for i in range(sliders.count()):
                maximum = sliders.nth(i).get_attribute("aria-valuemax")
                if maximum and abs(float(maximum) - duration) < 1e-6:
                    return sliders.nth(i)
            return None

        thumb = wait_until(scrubber, "the scrubber over the run's duration")
        box = thumb.locator("xpath=ancestor::div[contains(@class, 'Slider-root')]").bounding_box()
        page.mouse.click(box["x"] + 0.6 * box["width"], box["y"] + box["height"] / 2)
        t = wait_until(lambda: _on_the_trace(page, thumb, log), "the robot at the scrubbed time")
        assert 0.3 * duration < t < 0.9 * duration
        thumb.focus()
        page.keyboard.press("Home")
        wait_until(
            lambda: _on_the_trace(page, thumb, log) == 0.0, "the robot at the start of the run"
        )
        page.keyboard.press("End")
        wait_until(
            lambda: (_on_the_trace(page, thumb, log) or 0) >= duration - 0.01,
            "the robot at the end",
        )
        d_t = node_position_mm(page, "/run/target")
        assert d_t is not None and math.dist(d_t[:2], PATH[-1]) < 1e-6
    finally:
        page.close()


def test_a_scenario_uploaded_in_the_page_runs_and_comes_back(page, http, tmp_path):
    scenario = {
        "format_version": 1,
        "bounds": [0.0, 0.0, 1000.0, 1500.0],
        "obstacles": [],
        "waypoints": [[300.0, 400.0], [600.0, 400.0], [600.0, 700.0]],
        "start_pose": [300.0, 400.0, 0.0],
        "params": {"k2": 2.5, "v_r_mm_s": 45.0},
    }
    path = tmp_path / "mine.json"
    path.write_text(json.dumps(scenario))
    page.get_by_role("tab", name="Files", exact=True).click()
    with page.expect_file_chooser() as chooser:
        page.get_by_role("button", name="Load scenario (JSON)").click()
    chooser.value.set_files(str(path))
    wait_until(lambda: http.get("api/scene").json()["waypoints"] == scenario["waypoints"], "load")
    page.get_by_role("tab", name="Run", exact=True).click()
    page.get_by_role("button", name="Run", exact=True).click()
    newest = lambda: http.get("api/runs", params={"limit": 1}).json()["runs"]  # noqa: E731
    wait_until(lambda: newest() and newest()[0]["status"] == "done", "the run to finish")
    back = http.get(f"api/runs/{newest()[0]['id']}/scenario").json()
    for key in ("bounds", "obstacles", "waypoints", "start_pose"):
        assert back[key] == scenario[key]
    assert back["params"]["k2"] == 2.5 and back["params"]["v_r_mm_s"] == 45.0
    page.get_by_role("tab", name="Files", exact=True).click()
    with page.expect_download() as download:
        page.get_by_role("button", name="Download scenario").click()
    saved = json.loads(open(download.value.path(), encoding="utf-8").read())
    assert {k: saved[k] for k in scenario if k != "params"} == {
        k: v for k, v in scenario.items() if k != "params"
    }
    assert saved["params"]["k2"] == 2.5 and saved["params"]["v_r_mm_s"] == 45.0
