"""schemathesis against the live OpenAPI document of a real server (uvicorn on a free loopback
port, real SQLite file, real workers): for every operation, generated valid and invalid
requests must get no 5xx, only documented status codes and content types, and bodies that
match the documented schemas. Deterministic (derandomized) and bounded: `MAX_EXAMPLES` cases
per operation, small queues and run limits so generated runs stay short."""

from __future__ import annotations

import threading
import time
from collections import Counter
from collections.abc import Iterator

import pytest
import schemathesis
import uvicorn
from hypothesis import HealthCheck, settings
from schemathesis.checks import not_a_server_error
from schemathesis.specs.openapi.checks import (
    content_type_conformance,
    response_schema_conformance,
    status_code_conformance,
)

from app.cli import bind
from app.main import create_app
from app.settings import Settings

MAX_EXAMPLES = 70
CHECKS = [
    not_a_server_error,
    status_code_conformance,
    content_type_conformance,
    response_schema_conformance,
]


@pytest.fixture(scope="module")
def live_server(tmp_path_factory) -> Iterator[str]:
    """The app on uvicorn in a thread, on a free port of 127.0.0.1; yields its base URL."""
    settings = Settings(
        data_dir=tmp_path_factory.mktemp("schemathesis"),
        workers=1,
        queue_size=4,
        tune_queue_size=1,
        max_tune_evaluations=200,
        max_run_duration_s=60,
    )
    sock = bind("127.0.0.1", 0)
    port = sock.getsockname()[1]
    server = uvicorn.Server(
        uvicorn.Config(create_app(settings), log_level="warning", access_log=False)
    )
    thread = threading.Thread(target=server.run, kwargs={"sockets": [sock]}, daemon=True)
    thread.start()
    deadline = time.monotonic() + 60
    while not server.started:
        assert thread.is_alive() and time.monotonic() < deadline, "uvicorn did not start"
        time.sleep(0.01)
    try:
        yield f"http://127.0.0.1:{port}"
    finally:
        server.should_exit = True
        thread.join(60)
        sock.close()


@pytest.fixture(scope="module")
def api_schema(live_server: str):
    return schemathesis.openapi.from_url(f"{live_server}/openapi.json")


@pytest.fixture(scope="module")
def cases() -> Iterator[Counter]:
    """Cases sent per operation; the total is printed at the end (run with -s to see it)."""
    counter: Counter = Counter()
    yield counter
    print(f"\nschemathesis: {sum(counter.values())} cases over {len(counter)} operations")


schema = schemathesis.pytest.from_fixture("api_schema")


@schema.parametrize()
@settings(
    max_examples=MAX_EXAMPLES,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=list(HealthCheck),
)
def test_the_api_answers_as_its_schema_says(case, cases):
    cases[f"{case.method} {case.path}"] += 1
    case.call_and_validate(checks=CHECKS, timeout=60)
