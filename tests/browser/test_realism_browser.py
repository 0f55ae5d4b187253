"""The Realism tab in real headless Chromium against a real `hilare serve`: a run of the
`experiment` profile draws the robot's estimate and its true path as two trails in the page,
and Run × N draws the experiment's true paths."""

from __future__ import annotations

import pytest

from hilare_core.disturbance import PROFILES
from tests.support.browser import choose, node_position_mm
from tests.support.server import wait_until

pytestmark = pytest.mark.browser

SHORT_PATH = {"waypoints": [[250, 300], [550, 300], [550, 600]]}


def newest(http, path: str, key: str) -> dict | None:
    listed = http.get(path, params={"limit": 1}).json()[key]
    return listed[0] if listed else None


def newer(http, path: str, key: str, before: dict | None) -> dict | None:
    """The newest record if it is not `before` (what was newest before the click)."""
    latest = newest(http, path, key)
    return latest if latest and (before is None or latest["id"] != before["id"]) else None


def test_a_disturbed_run_draws_both_trails_and_run_times_n_its_true_paths(page, http):
    assert http.put("api/scene", json=SHORT_PATH).status_code == 200
    page.get_by_role("tab", name="Realism", exact=True).click()
    choose(page, "Profile", "experiment")
    try:
        page.get_by_role("tab", name="Run", exact=True).click()
        last_run = newest(http, "api/runs", "runs")  # another test's, in any order
        page.get_by_role("button", name="Run", exact=True).click()
        run = wait_until(lambda: newer(http, "api/runs", "runs", last_run), "the run")
        record = http.get(f"api/runs/{run['id']}").json()
        assert record["disturbance"] == {
            name: getattr(PROFILES["experiment"], name) for name in record["disturbance"]
        }
        wait_until(lambda: node_position_mm(page, "/run/trail/0"), "the estimate's trail")
        wait_until(lambda: node_position_mm(page, "/run/true_trail/0"), "the true trail")
        wait_until(lambda: http.get(record["url"]).json()["status"] == "done", "the run's end")

        page.get_by_role("tab", name="Realism", exact=True).click()
        last_job = newest(http, "api/experiments", "experiments")
        page.get_by_role("button", name="Run × N", exact=True).click()
        job = wait_until(lambda: newer(http, "api/experiments", "experiments", last_job), "the job")
        wait_until(lambda: http.get(job["url"]).json()["status"] == "done", "the experiment")
        wait_until(lambda: node_position_mm(page, "/experiment/trails"), "the true paths")
        wait_until(lambda: page.get_by_text("20 of 20 runs").count(), "the summary")
    finally:  # the panel is shared by every page: leave it as the other tests expect it
        page.get_by_role("tab", name="Realism", exact=True).click()
        choose(page, "Profile", "ideal")
        wait_until(
            lambda: page.get_by_label("slip σ [rel]", exact=True).input_value() == "0",
            "the ideal profile",
        )
