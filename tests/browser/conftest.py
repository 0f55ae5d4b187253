"""Fixtures for the browser tests: one real `hilare serve` subprocess on a free port with a
temporary data dir, one headless Debian Chromium, and a fresh 640 × 480 page per test."""

from __future__ import annotations

from collections.abc import Iterator

import httpx
import pytest

from tests.support import browser as scene_browser
from tests.support.server import serve, wait_until


@pytest.fixture(scope="session")
def base_url(tmp_path_factory) -> Iterator[str]:
    with serve(tmp_path_factory.mktemp("data")) as base:
        yield base


@pytest.fixture(scope="session")
def http(base_url: str) -> Iterator[httpx.Client]:
    with httpx.Client(base_url=base_url, timeout=60) as client:
        yield client


@pytest.fixture(scope="session")
def chromium() -> Iterator[object]:
    reason = scene_browser.missing_browser()
    if reason:
        pytest.skip(f"browser tests need Chromium and playwright: {reason}")
    with scene_browser.chromium() as browser:
        yield browser


@pytest.fixture
def page(chromium, base_url: str, http: httpx.Client):
    """The scene in Waypoints mode, on an empty path (no obstacles, default platform)."""
    assert http.put("api/scene", json={"waypoints": []}).status_code == 200
    page = scene_browser.open_scene(chromium, base_url)
    page.get_by_role("button", name="Waypoints", exact=True).click()  # the mode is shared
    wait_until(lambda: page.get_by_text("Waypoints ·").count(), "Waypoints mode")
    yield page
    page.close()
