"""`hilare serve` for real: a subprocess on a free port, spoken to over HTTP, stopped by
SIGTERM; a busy port fails at once."""

from __future__ import annotations

import signal
import socket
import subprocess
import time
from pathlib import Path

import httpx

from app.cli import register as register_serve
from app.settings import Settings
from hilare_core.cli import run as cli_run
from hilare_core.results import TRACE_COLUMNS
from tests.support.server import HILARE, free_port


def test_serve_answers_http_and_stops_cleanly_on_sigterm(tmp_path):
    port = free_port()
    server = subprocess.Popen(
        [*HILARE, "serve", "--port", str(port), "--data-dir", str(tmp_path / "data")],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        line = server.stdout.readline()
        base = f"http://127.0.0.1:{port}"
        assert f"{base}/" in line, line + server.stderr.read()
        with httpx.Client(base_url=base, timeout=30) as http:
            assert http.get("/api/health").json()["status"] == "ok"
            assert http.get("/").status_code == 200
            created = http.post("/api/runs", json={"preset": "rectangle"})
            assert created.status_code == 201
            url = created.json()["url"]
            deadline = time.monotonic() + 60
            while (record := http.get(url).json())["status"] != "done":
                assert time.monotonic() < deadline, record
                time.sleep(0.02)
            csv = http.get(f"{url}/log.csv").text.splitlines()
            assert csv[0] == ",".join(TRACE_COLUMNS)
            assert len(csv) == record["log_rows"] + 1
            live = http.post("/api/runs", json={"preset": "rectangle", "realtime": True})
            live_url = live.json()["url"]
            while http.get(live_url).json()["status"] != "running":
                assert time.monotonic() < deadline
                time.sleep(0.02)
        server.send_signal(signal.SIGTERM)
        out, err = server.communicate(timeout=60)
        assert server.returncode == 0, err
        assert out == "" and err == ""
    finally:
        if server.poll() is None:
            server.kill()
            server.wait()
    assert (tmp_path / "data" / "hilare.sqlite3").exists()


def test_serve_on_a_busy_port_exits_2_with_one_line(tmp_path, capsys):
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        code = cli_run(
            ["serve", "--port", str(port), "--data-dir", str(tmp_path)],
            extra_subcommands=(register_serve,),
        )
    assert code == 2
    err = capsys.readouterr().err
    assert err == f"error: --port: 127.0.0.1:{port} is already in use\n"


def test_serve_rejects_bad_settings_in_one_line(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("HILARE_WORKERS", "zero")
    code = cli_run(["serve", "--data-dir", str(tmp_path)], extra_subcommands=(register_serve,))
    assert code == 2
    assert capsys.readouterr().err.startswith("error: HILARE_WORKERS: ")
    monkeypatch.delenv("HILARE_WORKERS")
    code = cli_run(["serve", "--port", "70000"], extra_subcommands=(register_serve,))
    assert code == 2
    assert capsys.readouterr().err.startswith("error: --port: ")


def test_settings_come_from_hilare_environment_variables(monkeypatch):
    defaults = Settings()
    assert (defaults.host, defaults.port, defaults.data_dir) == (
        "127.0.0.1",
        8000,
        Path("hilare-data"),
    )
    monkeypatch.setenv("HILARE_PORT", "9123")
    monkeypatch.setenv("HILARE_QUEUE_SIZE", "3")
    assert (Settings().port, Settings().queue_size) == (9123, 3)
