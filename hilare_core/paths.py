"""Waypoint lists: validation and the waypoint file formats (JSON and CSV)."""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path

import numpy as np

from hilare_core.errors import InputError, require, require_finite

MAX_WAYPOINTS = 10_000
MAX_COORDINATE_MM = 100_000.0


def validate_waypoints(waypoints, field: str = "waypoints", min_points: int = 2) -> np.ndarray:
    """The waypoints as a C-contiguous (n, 2) float array [mm], or InputError naming the rule.

    `min_points` is 2 for a path to run (it must then have a length > 0); an editor's
    unfinished path may have fewer points.
    """
    try:
        points = np.array(waypoints, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError(field, "must be a list of [x_mm, y_mm] pairs of numbers") from None
    if points.shape == (0,):
        points = points.reshape(0, 2)
    require(
        points.ndim == 2 and points.shape[1] == 2, field, "must be a list of [x_mm, y_mm] pairs"
    )
    require(
        len(points) >= min_points, field, f"needs at least {min_points} points, got {len(points)}"
    )
    require(
        len(points) <= MAX_WAYPOINTS,
        field,
        f"allows at most {MAX_WAYPOINTS} points, got {len(points)}",
    )
    bad = np.argwhere(~np.isfinite(points))
    if len(bad):
        i, j = bad[0]
        raise InputError(f"{field}[{i}][{j}]", f"must be finite, got {points[i, j]}")
    far = np.argwhere(np.abs(points) > MAX_COORDINATE_MM)
    if len(far):
        i, j = far[0]
        raise InputError(
            f"{field}[{i}][{j}]",
            f"must be within ±{MAX_COORDINATE_MM:g} mm, got {points[i, j]:g}",
        )
    require(
        min_points < 2 or bool(np.any(points != points[0])),
        field,
        "has zero length: all points are the same, so there is no path to follow",
    )
    return np.ascontiguousarray(points)


def validate_start_pose(start_pose, field: str = "start_pose") -> tuple[float, float, float]:
    """(x_mm, y_mm, theta_rad) as finite floats within the coordinate limit."""
    require(
        isinstance(start_pose, (list, tuple, np.ndarray)) and len(start_pose) == 3,
        field,
        "must be [x_mm, y_mm, theta_rad]",
    )
    x, y, theta = (require_finite(f"{field}[{i}]", v) for i, v in enumerate(start_pose))
    pose = (x, y, theta)
    for i in (0, 1):
        require(
            abs(pose[i]) <= MAX_COORDINATE_MM,
            f"{field}[{i}]",
            f"must be within ±{MAX_COORDINATE_MM:g} mm, got {pose[i]:g}",
        )
    return pose


def default_start_pose(waypoints: np.ndarray) -> tuple[float, float, float]:
    """Waypoint 0, heading at waypoint 1 (docs/architecture.md, "How the paper was read")."""
    (x0, y0), (x1, y1) = waypoints[0], waypoints[1]
    return float(x0), float(y0), math.atan2(y1 - y0, x1 - x0)


def parse_waypoints_json(
    text: str, source: str = "waypoints file"
) -> tuple[np.ndarray, tuple | None]:
    """(waypoints, start_pose or None) from the JSON waypoint-file format.

    The format is `{"waypoints": [[x, y], ...], "start_pose": [x, y, θ]}`, start_pose optional.
    """
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise InputError(source, f"is not valid JSON ({exc.msg} at line {exc.lineno})") from None
    require(isinstance(data, dict), source, 'must be a JSON object with a "waypoints" list')
    require("waypoints" in data, source, 'must have a "waypoints" list')
    points = validate_waypoints(data["waypoints"])
    pose = data.get("start_pose")
    return points, None if pose is None else validate_start_pose(pose)


def parse_waypoints_csv(text: str, source: str = "waypoints file") -> np.ndarray:
    """Waypoints from CSV text with a header row holding the columns x_mm,y_mm."""
    rows = list(csv.reader(io.StringIO(text)))
    require(bool(rows), source, "is empty; expected a header row x_mm,y_mm")
    header = [name.strip() for name in rows[0]]
    require(
        "x_mm" in header and "y_mm" in header,
        source,
        f"needs columns x_mm,y_mm in its header row, got {','.join(header)!r}",
    )
    ix, iy = header.index("x_mm"), header.index("y_mm")
    points = []
    for line_no, row in enumerate(rows[1:], start=2):
        if not any(cell.strip() for cell in row):
            continue
        require(len(row) > max(ix, iy), f"{source} line {line_no}", "has too few columns")
        points.append(
            [
                require_finite(f"{source} line {line_no} x_mm", row[ix]),
                require_finite(f"{source} line {line_no} y_mm", row[iy]),
            ]
        )
    return validate_waypoints(points)


def load_waypoints(path: str | Path) -> tuple[np.ndarray, tuple | None]:
    """(waypoints, start_pose or None) from a .json or .csv waypoint file."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(str(path), f"cannot be read ({exc.__class__.__name__})") from None
    if path.suffix.lower() == ".csv":
        return parse_waypoints_csv(text, str(path)), None
    return parse_waypoints_json(text, str(path))


def waypoints_document(waypoints: np.ndarray, start_pose) -> dict:
    """The JSON waypoint-file object for these waypoints and start pose."""
    doc = {"waypoints": np.asarray(waypoints, dtype=float).tolist()}
    if start_pose is not None:
        doc["start_pose"] = [float(v) for v in start_pose]
    return doc
