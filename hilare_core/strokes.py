"""Drawn polylines (a pointer stroke, a font's glyphs, an SVG path) as waypoints the controller
tracks well: simplified within a tolerance, then resampled to a bounded spacing (docs/strokes.md).
"""

from __future__ import annotations

import numpy as np
import shapely

from hilare_core.errors import require, require_finite
from hilare_core.paths import validate_waypoints
from hilare_core.planner import WAYPOINT_SPACING_MM, resample_path

# The planner's spacing: the paper's planned path has 28 waypoints over ~1.5 m, the `so` preset
# about 60 mm between its 43 waypoints; both are tracked to a few mm with the paper's gains.
DEFAULT_SPACING_MM = WAYPOINT_SPACING_MM
# Below the average cross-track error the paper's gains reach on the presets (2-6 mm): the
# simplified line strays from the drawn one less than the robot strays from the waypoints.
DEFAULT_TOLERANCE_MM = 2.0
SPACING_RANGE_MM = (5.0, 500.0)
TOLERANCE_RANGE_MM = (0.0, 50.0)


def check_spacing(spacing_mm: float, tolerance_mm: float) -> tuple[float, float]:
    """(spacing_mm, tolerance_mm) as floats, or InputError naming the one out of range."""
    spacing = require_finite("spacing_mm", spacing_mm)
    tolerance = require_finite("tolerance_mm", tolerance_mm)
    for name, value, (low, high) in (
        ("spacing_mm", spacing, SPACING_RANGE_MM),
        ("tolerance_mm", tolerance, TOLERANCE_RANGE_MM),
    ):
        require(low <= value <= high, name, f"must be from {low:g} to {high:g} mm, got {value:g}")
    return spacing, tolerance


def drop_repeats(points: np.ndarray) -> np.ndarray:
    """The (n, 2) points without those equal to the point before them."""
    keep = np.concatenate([[True], np.any(np.diff(points, axis=0) != 0, axis=1)])
    return points[keep]


def stroke_to_waypoints(
    points,
    *,
    spacing_mm: float = DEFAULT_SPACING_MM,
    tolerance_mm: float = DEFAULT_TOLERANCE_MM,
    field: str = "points",
) -> np.ndarray:
    """Waypoints (m, 2) [mm] along a drawn polyline of (n, 2) samples [mm], in drawing order.

    The polyline is simplified (Douglas-Peucker: every dropped sample lies within tolerance_mm
    of the result), then each segment longer than spacing_mm is cut into equal pieces; the first
    and last samples are kept. Raises InputError naming `field`, `spacing_mm` or `tolerance_mm`.
    """
    spacing, tolerance = check_spacing(spacing_mm, tolerance_mm)
    line = drop_repeats(validate_waypoints(points, field))
    require(len(line) >= 2, field, "must cover some distance: all its points are equal")
    # preserve_topology=False: plain Douglas-Peucker; handwriting crosses itself on purpose.
    simple = shapely.simplify(shapely.LineString(line), tolerance, preserve_topology=False)
    return resample_path(drop_repeats(shapely.get_coordinates(simple)), spacing)
