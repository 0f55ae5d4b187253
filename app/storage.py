"""Embedded storage in the data dir: SQLite (WAL) for run and tuning-job records, files for logs.

Layout of the data dir::

    hilare.sqlite3        tables `runs`, `tune_jobs`, `experiments`, `comparisons` (JSON in
                          the text columns)
    logs/<run id>.npy     the full 1 ms trace (ticks × TRACE_COLUMNS, float64), written atomically
    logs/<run id>.csv     the CSV log, rendered from the trace on first download (atomically)
    logs/<run id>.json    the JSON log, likewise
    logs/<run id>.mcap    the MCAP log (hilare_core.mcap_log), likewise

The trace is kept in binary so that a run is `done` as soon as it is simulated; the CSV and JSON
logs are rendered by `hilare_core.logs` from it, byte for byte what `hilare simulate` writes.
One connection serves all threads behind a lock; every statement commits on its own.
"""

from __future__ import annotations

import io
import json
import sqlite3
import threading
from collections.abc import Callable, Iterable
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

from hilare_core.logs import write_atomic

DATABASE_NAME = "hilare.sqlite3"
LOG_FORMATS = ("csv", "json", "mcap")

_SCHEMA = """
CREATE TABLE IF NOT EXISTS runs (
    seq INTEGER PRIMARY KEY AUTOINCREMENT,
    id TEXT NOT NULL UNIQUE,
    created_at TEXT NOT NULL,
    started_at TEXT,
    finished_at TEXT,
    status TEXT NOT NULL,
    source TEXT NOT NULL,
    realtime INTEGER NOT NULL,
    speed REAL NOT NULL,
    preset TEXT,
    waypoints TEXT NOT NULL,
    start_pose TEXT NOT NULL,
    params TEXT NOT NULL,
    velocity_window_s REAL NOT NULL,
    metrics TEXT,
    error TEXT,
    log_rows INTEGER
);
CREATE TABLE IF NOT EXISTS tune_jobs (
    seq INTEGER PRIMARY KEY AUTOINCREMENT,
    id TEXT NOT NULL UNIQUE,
    created_at TEXT NOT NULL,
    started_at TEXT,
    finished_at TEXT,
    status TEXT NOT NULL,
    source TEXT NOT NULL,
    request TEXT NOT NULL,
    progress REAL NOT NULL,
    evaluations_done INTEGER NOT NULL,
    front TEXT NOT NULL,
    hypervolume REAL,
    reference_point TEXT,
    error TEXT
);
CREATE TABLE IF NOT EXISTS experiments (
    seq INTEGER PRIMARY KEY AUTOINCREMENT,
    id TEXT NOT NULL UNIQUE,
    created_at TEXT NOT NULL,
    started_at TEXT,
    finished_at TEXT,
    status TEXT NOT NULL,
    source TEXT NOT NULL,
    request TEXT NOT NULL,
    progress REAL NOT NULL,
    runs_done INTEGER NOT NULL,
    result TEXT,
    error TEXT
);
CREATE TABLE IF NOT EXISTS comparisons (
    seq INTEGER PRIMARY KEY AUTOINCREMENT,
    id TEXT NOT NULL UNIQUE,
    created_at TEXT NOT NULL,
    started_at TEXT,
    finished_at TEXT,
    status TEXT NOT NULL,
    source TEXT NOT NULL,
    request TEXT NOT NULL,
    progress REAL NOT NULL,
    result TEXT,
    error TEXT
);
"""
# Columns added to a table after its first release: (table, column, SQL type); a data dir made
# before gets them (NULL in its old rows) when it is opened.
_ADDED_COLUMNS = (
    ("runs", "disturbance", "TEXT"),
    ("runs", "seed", "INTEGER"),
    ("runs", "drawn", "TEXT"),
    ("runs", "map", "TEXT"),
    ("runs", "controller", "TEXT"),
)
_JSON_COLUMNS = frozenset(
    {
        "waypoints", "start_pose", "params", "metrics", "request", "front", "reference_point",
        "disturbance", "drawn", "result", "map", "controller",
    }
)  # fmt: skip
_BOOL_COLUMNS = frozenset({"realtime"})
_TABLES = frozenset({"runs", "tune_jobs", "experiments", "comparisons"})


def now_iso() -> str:
    """The current UTC time as stored in the records, ISO 8601 to the millisecond."""
    return datetime.now(timezone.utc).isoformat(timespec="milliseconds")


def _encode(column: str, value):
    if column in _JSON_COLUMNS and value is not None:
        return json.dumps(value)
    if column in _BOOL_COLUMNS:
        return int(value)
    return value


def _decode(row: sqlite3.Row) -> dict:
    record = {}
    for column in row.keys():
        value = row[column]
        if column in _JSON_COLUMNS and value is not None:
            value = json.loads(value)
        elif column in _BOOL_COLUMNS:
            value = bool(value)
        record[column] = value
    record.pop("seq", None)
    return record


class Storage:
    """Run, tuning-job and experiment records plus run logs under one data dir; safe to share
    by threads."""

    def __init__(self, data_dir: str | Path) -> None:
        self.data_dir = Path(data_dir)
        self.logs_dir = self.data_dir / "logs"
        self.logs_dir.mkdir(parents=True, exist_ok=True)
        self._lock = threading.Lock()
        self._db = sqlite3.connect(
            self.data_dir / DATABASE_NAME, check_same_thread=False, isolation_level=None
        )
        self._db.row_factory = sqlite3.Row
        self._db.execute("PRAGMA journal_mode=WAL")
        self._db.execute("PRAGMA synchronous=NORMAL")
        self._db.executescript(_SCHEMA)
        for table, column, kind in _ADDED_COLUMNS:
            present = {row["name"] for row in self._db.execute(f"PRAGMA table_info({table})")}
            if column not in present:
                self._db.execute(f"ALTER TABLE {table} ADD COLUMN {column} {kind}")

    def close(self) -> None:
        """Close the database (the WAL is checkpointed)."""
        with self._lock:
            self._db.close()

    # Records -------------------------------------------------------------------------------

    def insert(self, table: str, record: dict) -> None:
        """Add one record (a dict of column values)."""
        columns = list(record)
        sql = (
            f"INSERT INTO {self._table(table)} ({', '.join(columns)}) "
            f"VALUES ({', '.join('?' for _ in columns)})"
        )
        with self._lock:
            self._db.execute(sql, [_encode(c, record[c]) for c in columns])

    def update(self, table: str, record_id: str, **fields) -> None:
        """Set some columns of one record."""
        sql = (
            f"UPDATE {self._table(table)} SET {', '.join(f'{c} = ?' for c in fields)} WHERE id = ?"
        )
        with self._lock:
            self._db.execute(sql, [*(_encode(c, v) for c, v in fields.items()), record_id])

    def get(self, table: str, record_id: str) -> dict | None:
        """One record, or None."""
        with self._lock:
            row = self._db.execute(
                f"SELECT * FROM {self._table(table)} WHERE id = ?", (record_id,)
            ).fetchone()
        return None if row is None else _decode(row)

    def page(self, table: str, limit: int, offset: int, columns: Iterable[str]) -> tuple[list, int]:
        """(records newest first, total count); only the given columns."""
        table = self._table(table)
        with self._lock:
            rows = self._db.execute(
                f"SELECT {', '.join(columns)} FROM {table} ORDER BY seq DESC LIMIT ? OFFSET ?",
                (limit, offset),
            ).fetchall()
            total = self._db.execute(f"SELECT COUNT(*) FROM {table}").fetchone()[0]
        return [_decode(row) for row in rows], total

    def delete(self, table: str, record_id: str) -> None:
        """Remove one record."""
        with self._lock:
            self._db.execute(f"DELETE FROM {self._table(table)} WHERE id = ?", (record_id,))

    def interrupt_unfinished(
        self, table: str, statuses: Iterable[str], interrupted: str, finished_at: str, error: str
    ) -> int:
        """Set every record in one of `statuses` to status `interrupted`, its error to `error`
        followed by the old status; returns how many."""
        statuses = list(statuses)
        with self._lock:
            cursor = self._db.execute(
                f"UPDATE {self._table(table)} SET status = ?, finished_at = ?, "
                f"error = ? || status WHERE status IN ({', '.join('?' for _ in statuses)})",
                (interrupted, finished_at, error, *statuses),
            )
        return cursor.rowcount

    @staticmethod
    def _table(name: str) -> str:
        if name not in _TABLES:
            raise ValueError(f"unknown table {name!r}")
        return name

    # Logs ----------------------------------------------------------------------------------

    def trace_path(self, run_id: str) -> Path:
        return self.logs_dir / f"{run_id}.npy"

    def save_trace(self, run_id: str, trace: np.ndarray) -> None:
        """Write the trace as .npy through a temporary file and a rename (no half file)."""
        buffer = io.BytesIO()
        np.save(buffer, trace, allow_pickle=False)
        write_atomic(self.trace_path(run_id), buffer.getvalue())

    def load_trace(self, run_id: str) -> np.ndarray:
        """The trace written by `save_trace`."""
        return np.load(self.trace_path(run_id), allow_pickle=False)

    def log_file(self, run_id: str, fmt: str, write: Callable[[Path], None]) -> Path:
        """logs/<run id>.<fmt>; `write(path)` (an atomic writer) makes it unless it exists."""
        if fmt not in LOG_FORMATS:
            raise ValueError(f"unknown log format {fmt!r}")
        path = self.logs_dir / f"{run_id}.{fmt}"
        if not path.exists():
            write(path)
        return path

    def delete_logs(self, run_id: str) -> None:
        """Remove the trace and any rendered logs of a run."""
        for path in (
            self.trace_path(run_id),
            *(self.logs_dir / f"{run_id}.{f}" for f in LOG_FORMATS),
        ):
            path.unlink(missing_ok=True)
