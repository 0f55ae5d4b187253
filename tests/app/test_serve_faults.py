"""`hilare serve` meeting faults for real: killed by SIGKILL mid realtime run and mid batch
burst, started on a damaged database, and run out of disk (a file size limit, RLIMIT_FSIZE, on
the server process, with SIGXFSZ ignored so that writes fail with EFBIG as on a full disk)."""

from __future__ import annotations

import resource
import signal
import sqlite3
from pathlib import Path

import httpx
import numpy as np
import pytest

from app.cli import register as register_serve
from app.storage import DATABASE_NAME
from hilare_core.cli import run as cli_run
from hilare_core.logs import log_csv_text
from hilare_core.presets import get_preset
from hilare_core.results import TRACE_COLUMNS
from hilare_core.simulate import simulate
from tests.app.test_storage_faults import _damage_index, _fill
from tests.support.server import free_port, serve_process, wait_until

ROW_BYTES = 8 * len(TRACE_COLUMNS)
SHORT_PATH = {"waypoints": [[0, 0], [60, 0]]}


def leftovers(logs: Path) -> list[str]:
    """Temporary, partial and half-deleted files in the logs directory."""
    return sorted(
        p.name for p in logs.iterdir() if p.name.startswith(".") or p.suffix == ".partial"
    )


def integrity(data_dir: Path) -> str:
    db = sqlite3.connect(data_dir / DATABASE_NAME)
    try:
        return db.execute("PRAGMA integrity_check").fetchone()[0]
    finally:
        db.close()


def wait_for(http: httpx.Client, url: str, *statuses: str) -> dict:
    def reached():
        record = http.get(url).json()
        return record if record["status"] in statuses else None

    return wait_until(reached, f"{url} to become {' or '.join(statuses)}")


def test_sigkill_mid_realtime_run_and_batch_burst(tmp_path, capsys):
    data = tmp_path / "data"
    logs = data / "logs"
    with serve_process(data) as (process, base), httpx.Client(base_url=base, timeout=60) as http:
        done_before = {}
        for _ in range(3):
            url = http.post("/api/runs", json=SHORT_PATH).json()["url"]
            wait_for(http, url, "done")
            done_before[url] = (http.get(f"{url}/log.csv").content, http.get(url).json())
        live = http.post("/api/runs", json={"preset": "rectangle", "realtime": True}).json()
        partial = logs / f"{live['id']}.partial"
        wait_until(lambda: partial.exists() and partial.stat().st_size >= ROW_BYTES, "a flush")
        burst = [http.post("/api/runs", json={"preset": "so"}).json()["url"] for _ in range(30)]
        before = http.get("/api/runs", params={"limit": 100}).json()
        process.kill()
        process.wait()
    assert process.returncode == -signal.SIGKILL
    flushed_rows = partial.stat().st_size // ROW_BYTES
    assert flushed_rows >= 1

    with serve_process(data) as (_, base), httpx.Client(base_url=base, timeout=60) as http:
        after = http.get("/api/runs", params={"limit": 100}).json()
        assert after["total"] == before["total"] == 3 + 1 + len(burst)
        for url, (csv, record) in done_before.items():
            assert http.get(url).json() == record
            assert http.get(f"{url}/log.csv").content == csv
        played = http.get(live["url"]).json()
        assert played["status"] == "interrupted"
        assert played["log_rows"] == flushed_rows
        preset = get_preset("rectangle")
        full = log_csv_text(simulate(preset.waypoints, start_pose=preset.start_pose))
        lines = http.get(f"{live['url']}/log.csv").text.splitlines()
        assert lines == full.splitlines()[: flushed_rows + 1]
        so = get_preset("so")
        so_rows = len(simulate(so.waypoints, start_pose=so.start_pose).trace)
        for url in burst:
            record = http.get(url).json()
            csv = http.get(f"{url}/log.csv")
            if record["status"] == "done":
                assert record["log_rows"] == so_rows
                assert len(csv.text.splitlines()) == so_rows + 1
            else:
                assert record["status"] == "interrupted"
                assert record["log_rows"] is None and csv.status_code == 409
        with capsys.disabled():
            print(
                "\nSIGKILL runs before:",
                _by_status(before["runs"]),
                "after:",
                _by_status(after["runs"]),
                f"realtime log rows kept: {flushed_rows}",
            )
    assert integrity(data) == "ok"
    assert leftovers(logs) == []


def _by_status(items: list[dict]) -> dict[str, int]:
    statuses: dict[str, int] = {}
    for item in items:
        statuses[item["status"]] = statuses.get(item["status"], 0) + 1
    return dict(sorted(statuses.items()))


def _truncate(database: Path) -> None:
    with open(database, "r+b") as handle:
        handle.truncate(database.stat().st_size // 2)


def _zero_header(database: Path) -> None:
    with open(database, "r+b") as handle:
        handle.write(bytes(100))


def _damage_pages(database: Path) -> None:
    size = database.stat().st_size
    with open(database, "r+b") as handle:
        handle.seek(size // 3)
        handle.write(np.random.default_rng(0).bytes(size // 3))


@pytest.mark.parametrize("damage", [_damage_pages, _truncate, _zero_header, _damage_index])
def test_serve_on_a_damaged_database_stops_with_one_line(tmp_path, capsys, damage):
    data = tmp_path / "data"
    _fill(data, 300)
    damage(data / DATABASE_NAME)
    argv = ["serve", "--port", str(free_port()), "--data-dir", str(data)]
    assert cli_run(argv, extra_subcommands=(register_serve,)) == 2
    out, err = capsys.readouterr()
    assert out == ""
    assert err.count("\n") == 1
    assert err.startswith(f"error: --data-dir: {data / DATABASE_NAME} is damaged (")
    assert "move it away" in err


def _limit_file_size(max_bytes: int):
    def limit() -> None:
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (max_bytes, max_bytes))

    return limit


def test_disk_full_refuses_cleanly_and_stores_nothing_half(tmp_path, capsys):
    data = tmp_path / "data"
    logs = data / "logs"
    limit = _limit_file_size(512 * 1024)  # a short run's trace fits, a preset's does not
    with serve_process(data, preexec_fn=limit) as (_, base):
        with httpx.Client(base_url=base, timeout=60) as http:
            small = http.post("/api/runs", json=SHORT_PATH).json()
            assert wait_for(http, small["url"], "done", "failed")["status"] == "done"
            big = http.post("/api/runs", json={"preset": "step"}).json()
            failed = wait_for(http, big["url"], "done", "failed")
            assert failed["status"] == "failed"
            assert failed["error"] == (
                f"logs: cannot write the log of run {big['id']}: the disk is full (File too large)"
            )
            assert failed["log_rows"] is None
            assert sorted(p.name for p in logs.iterdir()) == [f"{small['id']}.npy"]
            # The database's write-ahead log grows with every record until it cannot.
            answers = []
            while len(answers) < 2000:
                answer = http.post("/api/runs", json=SHORT_PATH)
                answers.append(answer)
                if answer.status_code != 201:
                    break
            refused = answers[-1]
            assert refused.status_code in (503, 507), refused.text
            assert refused.headers["content-type"] == "application/json"
            assert refused.json()["detail"].startswith("database: cannot store the runs record")
            assert str(data) not in refused.text
            accepted = [a.json()["id"] for a in answers if a.status_code == 201]
            with capsys.disabled():
                print(f"\ndisk full: {len(accepted)} runs accepted, then {refused.status_code}")
    with serve_process(data) as (_, base), httpx.Client(base_url=base, timeout=60) as http:
        listing = http.get("/api/runs", params={"limit": 500}).json()
        ids = {item["id"] for item in listing["runs"]}
        assert ids == {small["id"], big["id"], *accepted}
        for item in listing["runs"]:
            csv = http.get(f"/api/runs/{item['id']}/log.csv")
            if item["log_rows"] is None:
                assert csv.status_code == 409
                assert item["status"] in ("failed", "interrupted")
            else:
                assert len(csv.text.splitlines()) == item["log_rows"] + 1
        with_logs = {item["id"] for item in listing["runs"] if item["log_rows"] is not None}
    assert {p.stem for p in logs.glob("*.npy")} == with_logs
    assert integrity(data) == "ok"
    assert leftovers(logs) == []
