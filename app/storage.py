"""Embedded storage in the data dir: SQLite (WAL) for run and tuning-job records, files for logs.

Layout of the data dir::

    hilare.sqlite3        tables `runs`, `tune_jobs`, `experiments`, `comparisons` (JSON in
                          the text columns)
    logs/<run id>.npy     the full 1 ms trace (ticks × TRACE_COLUMNS, float64), written atomically
    logs/<run id>.csv     the CSV log, rendered from the trace on first download (atomically)
    logs/<run id>.json    the JSON log, likewise
    logs/<run id>.mcap    the MCAP log (hilare_core.mcap_log), likewise
    logs/<run id>.partial the rows a realtime run has played so far (raw float64, TRACE_COLUMNS
                          a row), appended as it plays; made the trace if the server dies

The trace is kept in binary so that a run is `done` as soon as it is simulated; the CSV and JSON
logs are rendered by `hilare_core.logs` from it, byte for byte what `hilare simulate` writes.
One connection serves all threads behind a lock; every statement commits on its own.

Faults: every database or file error becomes `StorageUnavailable` (503: cannot be read or
written, damaged) or `InsufficientStorage` (507: disk full, file size limit), with a detail that
names no absolute path. At start-up the temporary files of killed writes are removed, and
`check_database` refuses a damaged database. A run is deleted with its files or not at all
(`delete_run`).
"""

from __future__ import annotations

import contextlib
import errno
import io
import json
import logging
import os
import sqlite3
import threading
from collections.abc import Callable, Iterable, Iterator
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

from app.errors import InsufficientStorage, StorageUnavailable
from hilare_core.logs import write_atomic
from hilare_core.results import TRACE_COLUMNS

DATABASE_NAME = "hilare.sqlite3"
LOG_FORMATS = ("csv", "json", "mcap")
_FULL_ERRNOS = frozenset({errno.ENOSPC, errno.EFBIG, errno.EDQUOT})
_TEMP_GLOB = ".*.tmp"  # hilare_core.logs.write_atomic's temporary files
_TRASH_SUFFIX = ".deleting"  # a file of a run being deleted
_ROW_BYTES = 8 * len(TRACE_COLUMNS)

logger = logging.getLogger(__name__)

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


def storage_error(exc: Exception, what: str) -> Exception:
    """The 503 or 507 error for a database or file error met while doing `what`; its detail
    names no absolute path (an OSError says only its reason)."""
    if isinstance(exc, OSError):
        reason = exc.strerror or type(exc).__name__
        if exc.errno in _FULL_ERRNOS:
            return InsufficientStorage(f"logs: cannot {what}: the disk is full ({reason})")
        return StorageUnavailable(f"logs: cannot {what} ({reason})")
    if "full" in str(exc):  # SQLITE_FULL: "database or disk is full"
        return InsufficientStorage(
            f"database: cannot {what}: the disk is full; free some space and retry"
        )
    return StorageUnavailable(
        f"database: cannot {what} ({exc}); check {DATABASE_NAME} in the data dir"
    )


@contextlib.contextmanager
def guarded(what: str) -> Iterator[None]:
    """Turn database and file errors inside the block into `storage_error`s."""
    try:
        yield
    except sqlite3.IntegrityError:
        raise
    except (sqlite3.OperationalError, sqlite3.DatabaseError, OSError) as exc:
        raise storage_error(exc, what) from exc


def check_database(data_dir: str | Path) -> None:
    """Raise StorageUnavailable with one line naming the file and what to do if the database
    in `data_dir` is damaged (SQLite's integrity check: pages, header, indexes)."""
    path = Path(data_dir) / DATABASE_NAME
    if not path.exists():
        return
    problem = None
    try:
        db = sqlite3.connect(f"{path.resolve().as_uri()}?mode=ro", uri=True)
        try:
            rows = db.execute("PRAGMA integrity_check(1)").fetchall()
        finally:
            db.close()
        if rows != [("ok",)]:
            lines = [line for line in str(rows[0][0]).splitlines() if not line.startswith("***")]
            problem = " ".join(lines)[:200]
    except sqlite3.DatabaseError as exc:
        problem = str(exc)
    if problem is not None:
        raise StorageUnavailable(
            f"{path} is damaged ({problem}); move it away (with its -wal and -shm files) to "
            "start with an empty database, or restore it from a backup"
        )


class Storage:
    """Run, tuning-job and experiment records plus run logs under one data dir; safe to share
    by threads."""

    def __init__(self, data_dir: str | Path) -> None:
        self.data_dir = Path(data_dir)
        self.logs_dir = self.data_dir / "logs"
        self._lock = threading.Lock()
        with guarded("open the data dir"):
            self.logs_dir.mkdir(parents=True, exist_ok=True)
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
            self._clean_logs_dir()

    def _clean_logs_dir(self) -> None:
        """Remove the temporary files of killed writes; finish or undo killed deletions (a
        run's files are put back while its record exists)."""
        for tmp in self.logs_dir.glob(_TEMP_GLOB):
            tmp.unlink(missing_ok=True)
            logger.info("removed %s, left by an interrupted write", tmp.name)
        for trash in self.logs_dir.glob(f".*{_TRASH_SUFFIX}"):
            name = trash.name[1 : -len(_TRASH_SUFFIX)]
            if self.get("runs", name.rsplit(".", 1)[0]) is None:
                trash.unlink(missing_ok=True)
            else:
                os.replace(trash, self.logs_dir / name)

    def ping(self) -> None:
        """A real query of the runs table (and its index); StorageUnavailable if it fails."""
        with self._lock, guarded("read the runs"):
            self._db.execute("SELECT id FROM runs ORDER BY id DESC LIMIT 1").fetchall()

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
        with self._lock, guarded(f"store the {table} record"):
            self._db.execute(sql, [_encode(c, record[c]) for c in columns])

    def update(self, table: str, record_id: str, **fields) -> None:
        """Set some columns of one record."""
        sql = (
            f"UPDATE {self._table(table)} SET {', '.join(f'{c} = ?' for c in fields)} WHERE id = ?"
        )
        with self._lock, guarded(f"update the {table} record"):
            self._db.execute(sql, [*(_encode(c, v) for c, v in fields.items()), record_id])

    def get(self, table: str, record_id: str) -> dict | None:
        """One record, or None."""
        with self._lock, guarded(f"read the {table} record"):
            row = self._db.execute(
                f"SELECT * FROM {self._table(table)} WHERE id = ?", (record_id,)
            ).fetchone()
        return None if row is None else _decode(row)

    def page(self, table: str, limit: int, offset: int, columns: Iterable[str]) -> tuple[list, int]:
        """(records newest first, total count); only the given columns."""
        table = self._table(table)
        with self._lock, guarded(f"list the {table}"):
            rows = self._db.execute(
                f"SELECT {', '.join(columns)} FROM {table} ORDER BY seq DESC LIMIT ? OFFSET ?",
                (limit, offset),
            ).fetchall()
            total = self._db.execute(f"SELECT COUNT(*) FROM {table}").fetchone()[0]
        return [_decode(row) for row in rows], total

    def delete(self, table: str, record_id: str) -> None:
        """Remove one record."""
        with self._lock, guarded(f"delete the {table} record"):
            self._db.execute(f"DELETE FROM {self._table(table)} WHERE id = ?", (record_id,))

    def interrupt_unfinished(
        self, table: str, statuses: Iterable[str], interrupted: str, finished_at: str, error: str
    ) -> int:
        """Set every record in one of `statuses` to status `interrupted`, its error to `error`
        followed by the old status; returns how many."""
        statuses = list(statuses)
        with self._lock, guarded(f"mark unfinished {table} interrupted"):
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
        with guarded(f"write the log of run {run_id}"):
            write_atomic(self.trace_path(run_id), buffer.getvalue())

    def load_trace(self, run_id: str) -> np.ndarray:
        """The trace written by `save_trace`."""
        with guarded(f"read the log of run {run_id}"):
            return np.load(self.trace_path(run_id), allow_pickle=False)

    def partial_path(self, run_id: str) -> Path:
        return self.logs_dir / f"{run_id}.partial"

    def append_partial(self, run_id: str, rows: np.ndarray) -> None:
        """Append trace rows to the run's partial trace (flushed to the OS, so that a killed
        server leaves them)."""
        with guarded(f"write the log of run {run_id}"):
            with open(self.partial_path(run_id), "ab") as handle:
                start = handle.tell()
                try:
                    handle.write(np.ascontiguousarray(rows, dtype=np.float64).tobytes())
                    handle.flush()
                except OSError:
                    handle.truncate(start)  # whole rows only
                    raise

    def recover_partial(self, run_id: str) -> int | None:
        """Make a partial trace left by a killed server the run's trace (whole rows only);
        its number of rows, or None if there is none."""
        path = self.partial_path(run_id)
        if not path.exists():
            return None
        with guarded(f"recover the log of run {run_id}"):
            rows = path.stat().st_size // _ROW_BYTES
            trace = np.fromfile(path, dtype=np.float64, count=rows * len(TRACE_COLUMNS))
        self.save_trace(run_id, trace.reshape(rows, len(TRACE_COLUMNS)))
        self.discard_partial(run_id)
        return rows

    def partial_run_ids(self) -> list[str]:
        """Runs with a partial trace in the logs directory."""
        return [path.stem for path in self.logs_dir.glob("*.partial")]

    def discard_trace(self, run_id: str) -> None:
        """Remove a trace whose record could not be stored (a failure is logged)."""
        try:
            self.trace_path(run_id).unlink(missing_ok=True)
        except OSError as exc:
            logger.warning("run %s: cannot remove its trace (%s)", run_id, exc.strerror)

    def discard_partial(self, run_id: str) -> None:
        with guarded(f"remove the partial log of run {run_id}"):
            self.partial_path(run_id).unlink(missing_ok=True)

    def log_file(self, run_id: str, fmt: str, write: Callable[[Path], None]) -> Path:
        """logs/<run id>.<fmt>; `write(path)` (an atomic writer) makes it unless it exists."""
        if fmt not in LOG_FORMATS:
            raise ValueError(f"unknown log format {fmt!r}")
        path = self.logs_dir / f"{run_id}.{fmt}"
        if not path.exists():
            with guarded(f"write the {fmt} log of run {run_id}"):
                write(path)
        return path

    def delete_run(self, run_id: str) -> None:
        """Remove a run's record and its files together, or neither: the files are renamed
        out of the way first, then the record is deleted, then the files; a failure puts the
        files back (and raises StorageUnavailable or InsufficientStorage)."""
        names = (f"{run_id}.npy", f"{run_id}.partial", *(f"{run_id}.{f}" for f in LOG_FORMATS))
        moved: list[tuple[Path, Path]] = []
        with guarded(f"delete run {run_id}"):
            try:
                for name in names:
                    path = self.logs_dir / name
                    if path.exists():
                        trash = self.logs_dir / f".{name}{_TRASH_SUFFIX}"
                        os.replace(path, trash)
                        moved.append((path, trash))
                with self._lock:
                    self._db.execute("DELETE FROM runs WHERE id = ?", (run_id,))
            except BaseException:
                for path, trash in reversed(moved):
                    os.replace(trash, path)
                raise
        for _, trash in moved:
            try:
                trash.unlink()
            except OSError:  # removed at the next start-up
                logger.warning("could not remove %s", trash.name)
