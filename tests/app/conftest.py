"""Fixtures for the app tests: settings on a temporary data dir, a TestClient with the app's
lifespan running (real SQLite file, real worker threads) and polling helpers."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from app.main import create_app
from app.settings import Settings
from tests.support.server import wait_until as _wait_until


def _wait_for_status(client: TestClient, url: str, *statuses: str) -> dict:
    def reached():
        record = client.get(url).json()
        return record if record["status"] in statuses else None

    return _wait_until(reached, f"{url} to become {' or '.join(statuses)}")


def _submit(client: TestClient, path: str = "/api/runs", **body) -> dict:
    response = client.post(path, json=body)
    assert response.status_code == 201, response.text
    return response.json()


@pytest.fixture(autouse=True)
def _testclient_host(monkeypatch):
    """TestClient sends ``Host: testserver``: a name the server accepts only when told."""
    monkeypatch.setenv("HILARE_ALLOWED_HOSTS", "testserver")


@pytest.fixture
def settings(tmp_path: Path) -> Settings:
    return Settings(data_dir=tmp_path / "data")


@pytest.fixture
def client(settings: Settings) -> Iterator[TestClient]:
    with TestClient(create_app(settings)) as test_client:
        yield test_client


@pytest.fixture
def wait_until():
    """wait_until(condition, what): poll until condition() is truthy (returned), or fail."""
    return _wait_until


@pytest.fixture
def wait_for_status():
    """wait_for_status(client, url, *statuses): poll GET url until its status is one of them."""
    return _wait_for_status


@pytest.fixture
def submit():
    """submit(client, path="/api/runs", **body): POST, assert 201, return the answer."""
    return _submit
