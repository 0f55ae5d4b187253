"""A real `hilare serve` in a subprocess on a free port, and polling until a condition holds."""

from __future__ import annotations

import contextlib
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import TypeVar

# `hilare` with this interpreter (and its PYTHONPATH), so that the code under test runs, with
# `serve` given directly (an editable install's entry points may be older than the tree).
HILARE = (
    sys.executable,
    "-c",
    "import sys; from app.cli import register; from hilare_core.cli import run; "
    "sys.exit(run(sys.argv[1:], extra_subcommands=(register,)))",
)

T = TypeVar("T")


def free_port() -> int:
    """A TCP port on 127.0.0.1 that was free a moment ago."""
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def wait_until(
    condition: Callable[[], T], what: str, timeout_s: float = 60.0, poll_s: float = 0.01
) -> T:
    """Poll condition() until it is truthy (and return it), or raise AssertionError."""
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        value = condition()
        if value:
            return value
        time.sleep(poll_s)
    raise AssertionError(f"timed out waiting for {what}")


def _copy_lines(stream, path: Path) -> None:
    with open(path, "w", encoding="utf-8") as log:
        for line in stream:
            log.write(line)
            log.flush()


@contextlib.contextmanager
def serve(
    data_dir: str | Path,
    command: Sequence[str] = HILARE,
    env: dict | None = None,
    cwd: str | Path | None = None,
) -> Iterator[str]:
    """`command serve` on a free port; yields its base URL ("http://127.0.0.1:PORT/") once it
    has said so, and terminates it (SIGTERM, then SIGKILL after 30 s) at the end. What it
    prints after the first line goes to `serve.log` in data_dir (a pipe nobody reads would
    fill up and block the server)."""
    with serve_process(data_dir, command, env, cwd) as (_, base):
        yield base


@contextlib.contextmanager
def serve_process(
    data_dir: str | Path,
    command: Sequence[str] = HILARE,
    env: dict | None = None,
    cwd: str | Path | None = None,
    preexec_fn: Callable[[], None] | None = None,
) -> Iterator[tuple[subprocess.Popen, str]]:
    """`serve` yielding (the process, its base URL), for tests that signal it or limit it
    (`preexec_fn` runs in the child before `hilare` starts)."""
    port = free_port()
    process = subprocess.Popen(
        [*command, "serve", "--port", str(port), "--data-dir", str(data_dir)],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        env=env,
        cwd=cwd,
        preexec_fn=preexec_fn,
    )
    base = f"http://127.0.0.1:{port}/"
    try:
        assert process.stdout is not None
        line = process.stdout.readline()
        if base not in line:
            raise RuntimeError(f"hilare serve did not start: {line}{process.stdout.read()}")
        log_path = Path(data_dir) / "serve.log"
        drain = threading.Thread(target=_copy_lines, args=(process.stdout, log_path), daemon=True)
        drain.start()
        yield process, base
    finally:
        if process.poll() is None:
            process.terminate()
        try:
            process.wait(timeout=30)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()
