"""/docs (Swagger UI) and /redoc (ReDoc) render in real headless Chromium with every request
outside the app's origin refused, as on a machine without internet."""

from __future__ import annotations

from urllib.parse import urlsplit

import pytest

pytestmark = pytest.mark.browser


@pytest.fixture
def offline_page(chromium, base_url: str):
    """A page that may load only from the app's origin; returns (page, refused requests as
    (resource type, URL))."""
    origin = urlsplit(base_url)[:2]
    refused: list[tuple[str, str]] = []
    page = chromium.new_page(viewport={"width": 1024, "height": 768})

    def only_the_app(route):
        if urlsplit(route.request.url)[:2] == origin:
            route.continue_()
        else:
            refused.append((route.request.resource_type, route.request.url))
            route.abort()

    page.route("**/*", only_the_app)
    yield page, refused
    page.close()


def test_swagger_ui_renders_the_operations_offline(offline_page, base_url: str):
    page, refused = offline_page
    page.goto(f"{base_url.rstrip('/')}/docs")
    operation = page.locator(".opblock-summary-path", has_text="/api/text")
    operation.first.wait_for(state="visible", timeout=60_000)
    assert page.locator(".opblock").count() >= 10
    assert "Hilare" in page.locator(".info .title").first.inner_text()
    assert refused == []


def test_redoc_renders_the_operations_offline(offline_page, base_url: str):
    page, refused = offline_page
    page.goto(f"{base_url.rstrip('/')}/redoc")
    heading = page.get_by_role("heading", name="Write a word")
    heading.first.wait_for(state="visible", timeout=60_000)
    assert page.get_by_role("heading", name="Plan a path").first.is_visible()
    # ReDoc's bundle links its "powered by" logo from its CDN; nothing it needs to render does.
    assert all(kind == "image" for kind, _ in refused), refused
