"""The Compare tab in real headless Chromium against a real `hilare serve`: a comparison of two
laws puts two robots in the page, and both drive."""

from __future__ import annotations

import math

import pytest

from tests.support.browser import node_position_mm
from tests.support.server import wait_until

pytestmark = pytest.mark.browser

# About 1.4 m of path: some 35 s of simulated time, 3.5 s of replay at the default 10 ×.
LONG_PATH = {"waypoints": [[200, 200], [700, 200], [700, 600], [300, 600], [300, 400]]}
LAWS = ("kanayama", "pure_pursuit")  # the tab's default choice


def test_a_comparison_of_two_laws_drives_two_robots_in_the_page(page, http):
    assert http.put("api/scene", json=LONG_PATH).status_code == 200
    page.get_by_role("tab", name="Controllers", exact=True).click()
    page.get_by_role("button", name="Compare", exact=True).click()
    job = wait_until(
        lambda: (
            (listed := http.get("api/compare", params={"limit": 1}).json()["comparisons"])
            and listed[0]
        ),
        "the comparison job",
    )
    assert [c["name"] for c in http.get(job["url"]).json()["controllers"]] == list(LAWS)
    nodes = [f"/compare/robots/{name}" for name in LAWS]
    first = [wait_until(lambda n=n: node_position_mm(page, n), f"{n} in the page") for n in nodes]
    for node, start in zip(nodes, first, strict=True):
        wait_until(
            lambda node=node, start=start: math.dist(node_position_mm(page, node), start) > 20.0,
            f"{node} to drive",
        )
    wait_until(lambda: page.get_by_text("reached", exact=True).count(), "the metrics table")
