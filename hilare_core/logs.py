"""Run logs: one row per 1 ms tick, as CSV (header = TRACE_COLUMNS) or JSON (metadata + columns)."""

from __future__ import annotations

import io
import json
import os
import tempfile
from dataclasses import asdict
from pathlib import Path

import numpy as np

from hilare_core import __version__
from hilare_core.results import TRACE_COLUMNS, SimulationResult

_INTEGER_COLUMNS = frozenset({"steps_right", "steps_left", "waypoint_index"})
_CSV_FORMATS = ["%d" if name in _INTEGER_COLUMNS else "%.12g" for name in TRACE_COLUMNS]


def log_csv_text(result: SimulationResult) -> str:
    """The trace as CSV text: the TRACE_COLUMNS header row, then one row per tick."""
    buffer = io.StringIO()
    buffer.write(",".join(TRACE_COLUMNS) + "\n")
    if len(result.trace):
        np.savetxt(buffer, result.trace, fmt=_CSV_FORMATS, delimiter=",")
    return buffer.getvalue()


def log_metadata(result: SimulationResult) -> dict:
    """What produced the run: robot, params, start pose, waypoints, disturbance profile, seed,
    control law and what it drew, metrics, version."""
    return {
        "version": __version__,
        "robot": asdict(result.robot),
        "params": asdict(result.params),
        "start_pose": list(result.start_pose),
        "waypoints": result.waypoints.tolist(),
        "velocity_window_s": result.velocity_window_s,
        "disturbance": asdict(result.disturbance),
        "seed": result.seed,
        "controller": {"name": result.controller.name, **result.controller.values},
        "drawn": result.drawn_values,
        "metrics": result.metrics,
    }


def log_json_document(result: SimulationResult) -> dict:
    """The metadata plus every trace column as a list under `columns`."""
    columns = {}
    for i, name in enumerate(TRACE_COLUMNS):
        values = result.trace[:, i]
        columns[name] = (
            values.astype(np.int64).tolist() if name in _INTEGER_COLUMNS else values.tolist()
        )
    return {**log_metadata(result), "columns": columns}


def write_atomic(path: str | Path, data: str | bytes) -> None:
    """Write text (UTF-8) or bytes to path through a temporary file and a rename, so no half
    file is ever seen."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as handle:
            handle.write(data.encode("utf-8") if isinstance(data, str) else data)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_log_csv(result: SimulationResult, path: str | Path) -> None:
    """Write the CSV log atomically."""
    write_atomic(path, log_csv_text(result))


def write_log_json(result: SimulationResult, path: str | Path) -> None:
    """Write the JSON log atomically."""
    write_atomic(path, json.dumps(log_json_document(result)))
