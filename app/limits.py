"""Bounds on what one request may cost: rows of a run's log, disk used by all logs, page offsets.

A run's rows are bounded before it is queued by its tick cap: it stops at its timeout
(2 × path length / v_r + 20 s) at the latest, so it logs at most timeout / dt_s + 1 rows. Its
files are estimated from that: the trace (`TRACE_COLUMNS` float64 values a row) plus the CSV
and JSON renderings (`RENDERED_BYTES_PER_ROW`, a little more than `hilare_core.logs` writes
for a row of the presets), so a run that would take the logs past the quota is refused up
front (507).
"""

from __future__ import annotations

import math
import os
from pathlib import Path

from app.errors import InsufficientStorage
from app.storage import guarded
from hilare_core.errors import require
from hilare_core.results import TRACE_COLUMNS

MAX_OFFSET = 1_000_000_000  # pages start at most this far in (SQLite's OFFSET is 64-bit)
TRACE_BYTES_PER_ROW = 8 * len(TRACE_COLUMNS)
# CSV and JSON bytes of one row of 15 columns: the presets take 117-144 B and 172-198 B, ideal
# or disturbed (12 significant digits)
RENDERED_BYTES_PER_ROW = 160 + 220
MIB = 1024 * 1024


def _mib(n_bytes: float) -> str:
    return f"{n_bytes / MIB:.0f} MiB"


def estimated_log_bytes(rows: int) -> int:
    """Disk a run of `rows` rows takes with its trace, CSV and JSON logs [bytes]."""
    return rows * (TRACE_BYTES_PER_ROW + RENDERED_BYTES_PER_ROW)


def used_bytes(logs_dir: Path) -> int:
    """Bytes of the files in the logs directory (a file renamed or removed while they are
    counted, such as a temporary file of an atomic write, counts for nothing)."""
    total = 0
    with guarded("read the logs directory"), os.scandir(logs_dir) as entries:
        for entry in entries:
            try:
                if entry.is_file(follow_symlinks=False):
                    total += entry.stat(follow_symlinks=False).st_size
            except FileNotFoundError:
                continue
    return total


class LogLimits:
    """The row cap of one run and the disk quota of all logs (`check` before queueing)."""

    def __init__(self, logs_dir: Path, max_rows: int, max_bytes: int) -> None:
        self.logs_dir, self.max_rows, self.max_bytes = Path(logs_dir), max_rows, max_bytes

    def check(self, timeout_s: float, dt_s: float) -> None:
        """InputError (422) if the run may log more rows than allowed; InsufficientStorage
        (507) if its logs could take the logs directory past the quota."""
        rows = math.ceil(timeout_s / dt_s) + 1
        require(
            rows <= self.max_rows,
            "waypoints",
            f"a run may log up to {rows} rows (timeout / dt_s), more than this server's limit "
            f"of {self.max_rows} rows (HILARE_MAX_RUN_ROWS)",
        )
        need, used = estimated_log_bytes(rows), used_bytes(self.logs_dir)
        if used + need > self.max_bytes:
            raise InsufficientStorage(
                f"logs: this run's logs may take up to {_mib(need)}, the logs already take "
                f"{_mib(used)} of this server's quota of {_mib(self.max_bytes)} "
                "(HILARE_MAX_LOG_BYTES); delete old runs to make room"
            )
