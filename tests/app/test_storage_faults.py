"""Storage faults in the app: a logs directory that cannot be written, a damaged database. Every
fault answers JSON 503 (or 507) naming no absolute path, and changes nothing stored.

The tests run as root, whom file modes do not stop: the logs directory is made immutable with
`chattr +i` (ext4 and most local file systems; skipped where it is not supported), which stops
root from creating, renaming or removing files in it.
"""

from __future__ import annotations

import contextlib
import sqlite3
import subprocess
from collections.abc import Iterator
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from app.main import create_app
from app.storage import DATABASE_NAME, Storage

SHORT_PATH = {"waypoints": [[0, 0], [60, 0]]}


@contextlib.contextmanager
def immutable(directory: Path) -> Iterator[None]:
    """`directory` with no entry created, renamed or removed, even by root."""
    done = subprocess.run(["chattr", "+i", str(directory)], capture_output=True, text=True)
    if done.returncode != 0:
        pytest.skip(f"chattr +i is not supported here: {done.stderr.strip()}")
    try:
        yield
    finally:
        subprocess.run(["chattr", "-i", str(directory)], check=True)


def assert_storage_error(response, status: int, data_dir: Path) -> str:
    assert response.status_code == status, response.text
    assert response.headers["content-type"] == "application/json"
    detail = response.json()["detail"]
    assert str(data_dir.resolve()) not in detail and str(data_dir) not in detail
    return detail


def test_delete_with_logs_unwritable_keeps_record_and_trace(
    client, settings, submit, wait_for_status
):
    run = submit(client, **SHORT_PATH)
    wait_for_status(client, run["url"], "done")
    logs = settings.data_dir / "logs"
    trace = (logs / f"{run['id']}.npy").read_bytes()
    with immutable(logs):
        detail = assert_storage_error(client.delete(run["url"]), 503, settings.data_dir)
        assert detail.startswith("logs: cannot delete run")
    assert client.get(run["url"]).json()["status"] == "done"
    assert (logs / f"{run['id']}.npy").read_bytes() == trace
    assert sorted(p.name for p in logs.iterdir()) == [f"{run['id']}.npy"]
    # Writable again: the run goes, with its files.
    assert client.delete(run["url"]).status_code == 204
    assert client.get(run["url"]).status_code == 404
    assert list(logs.iterdir()) == []


def test_first_log_download_with_logs_unwritable_is_503_and_works_after(
    client, settings, submit, wait_for_status
):
    run = submit(client, **SHORT_PATH)
    done = wait_for_status(client, run["url"], "done")
    logs = settings.data_dir / "logs"
    with immutable(logs):
        detail = assert_storage_error(client.get(f"{run['url']}/log.csv"), 503, settings.data_dir)
        assert "csv log" in detail
    assert sorted(p.name for p in logs.iterdir()) == [f"{run['id']}.npy"]
    lines = client.get(f"{run['url']}/log.csv").text.splitlines()
    assert len(lines) == done["log_rows"] + 1


def test_a_run_whose_log_cannot_be_written_fails_naming_no_path(
    client, settings, submit, wait_for_status
):
    logs = settings.data_dir / "logs"
    with immutable(logs):
        run = submit(client, **SHORT_PATH)
        failed = wait_for_status(client, run["url"], "failed", "done")
    assert failed["status"] == "failed"
    assert failed["error"].startswith(f"logs: cannot write the log of run {run['id']}")
    assert "/" not in failed["error"]
    assert failed["log_rows"] is None and failed["logs"] is None
    assert client.get(f"{run['url']}/log.csv").status_code == 409
    assert list(logs.iterdir()) == []


def _fill(data_dir: Path, n_runs: int) -> None:
    """A database with `n_runs` records (several pages of table and index)."""
    storage = Storage(data_dir)
    for i in range(n_runs):
        storage.insert(
            "runs",
            {
                "id": f"run-{i:05d}-{'x' * 30}",
                "created_at": "2026-01-01T00:00:00.000+00:00",
                "status": "done",
                "source": "api",
                "realtime": False,
                "speed": 1.0,
                "waypoints": [[0, 0], [60, 0]],
                "start_pose": [0, 0, 0],
                "params": {},
                "velocity_window_s": 0.05,
            },
        )
    storage.close()


def _damage_index(database: Path) -> None:
    """Overwrite the root page of the runs table's id index with garbage."""
    db = sqlite3.connect(database)
    page_size = db.execute("PRAGMA page_size").fetchone()[0]
    (root,) = db.execute(
        "SELECT rootpage FROM sqlite_master WHERE type = 'index' AND tbl_name = 'runs'"
    ).fetchone()
    db.close()
    with open(database, "r+b") as handle:
        handle.seek((root - 1) * page_size)
        handle.write(bytes(range(256)) * (page_size // 256))


def test_a_damaged_index_makes_health_and_runs_answer_503(settings):
    _fill(settings.data_dir, 300)
    _damage_index(settings.data_dir / DATABASE_NAME)
    with TestClient(create_app(settings)) as client:
        assert_storage_error(client.get("/api/health"), 503, settings.data_dir)
        detail = assert_storage_error(client.get("/api/runs"), 503, settings.data_dir)
        assert detail.startswith("database: cannot ")
        assert DATABASE_NAME in detail


def test_health_answers_ok_after_a_real_query(client):
    assert client.get("/api/health").json()["status"] == "ok"


def test_a_full_database_refuses_a_run_with_507_and_stores_nothing(client, settings, submit):
    kept = submit(client, **SHORT_PATH)
    db = client.app.state.storage._db  # SQLite's own page limit: "database or disk is full"
    pages = db.execute("PRAGMA page_count").fetchone()[0]
    db.execute(f"PRAGMA max_page_count = {pages}")
    answers = [client.post("/api/runs", json={"preset": "so"}) for _ in range(40)]
    refused = next(a for a in answers if a.status_code != 201)
    detail = assert_storage_error(refused, 507, settings.data_dir)
    assert (
        detail
        == "database: cannot store the runs record: the disk is full; free some space and retry"
    )
    stored = [a.json()["id"] for a in answers if a.status_code == 201]
    db.execute("PRAGMA max_page_count = 1073741823")
    listing = client.get("/api/runs", params={"limit": 500}).json()
    assert {r["id"] for r in listing["runs"]} == {kept["id"], *stored}


def test_start_up_removes_killed_writes_and_finishes_killed_deletions(
    settings, submit, wait_for_status
):
    with TestClient(create_app(settings)) as first:
        kept = submit(first, **SHORT_PATH)
        gone = submit(first, **SHORT_PATH)
        for run in (kept, gone):
            wait_for_status(first, run["url"], "done")
        trace = first.get(f"{kept['url']}/log.csv").text
        first.app.state.storage.delete("runs", gone["id"])  # a deletion killed after the record
    logs = settings.data_dir / "logs"
    # As a killed server leaves them: write_atomic's temporary files, renamed-away files.
    (logs / f".{kept['id']}.csv.k2j4h1.tmp").write_bytes(b"x_mm,y_mm\n1,")
    (logs / f".{gone['id']}.json.8dh2k0.tmp").write_bytes(b"{")
    (logs / f"{kept['id']}.csv").rename(logs / f".{kept['id']}.csv.deleting")
    (logs / f"{gone['id']}.npy").rename(logs / f".{gone['id']}.npy.deleting")
    with TestClient(create_app(settings)) as second:
        assert sorted(p.name for p in logs.iterdir()) == sorted(
            [f"{kept['id']}.npy", f"{kept['id']}.csv"]
        )
        assert second.get(f"{kept['url']}/log.csv").text == trace
        assert second.get(gone["url"]).status_code == 404
