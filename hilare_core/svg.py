"""An SVG drawing as waypoints: its first path (or all of them, joined), fitted to the platform.

Parsed with `svgelements` (transforms applied; rect, circle, polyline ... count as paths). The
subpaths of a path, and with `all_paths` the paths one after another, are joined in document
order by straight segments into one line; y is flipped (SVG's points down, the platform's up);
the drawing is scaled uniformly and centred to fit the bounds less the margin, then made into
waypoints by `hilare_core.strokes.stroke_to_waypoints` (docs/strokes.md).
"""

from __future__ import annotations

import io
import math
from xml.etree.ElementTree import ParseError

import numpy as np
import svgelements

from hilare_core.errors import InputError, require, require_finite
from hilare_core.maps import DEFAULT_PLATFORM_MM, parse_bounds
from hilare_core.strokes import DEFAULT_SPACING_MM, DEFAULT_TOLERANCE_MM, stroke_to_waypoints

# Room at the edge for the robot's 37 mm radius and its tracking error.
DEFAULT_MARGIN_MM = 100.0
# Curves are sampled this finely (a fraction of the drawing's size) before simplification.
SAMPLES_PER_SIZE = 2000
MAX_SVG_BYTES = 2_000_000


def svg_polyline(text: str, *, all_paths: bool = False) -> np.ndarray:
    """The drawing's line (n, 2) in SVG user units, y down, before fitting.

    Raises InputError("svg", ...) for text that is not SVG or has no path of any length.
    """
    require(isinstance(text, str), "svg", "must be the text of an SVG file")
    require(
        len(text.encode("utf-8")) <= MAX_SVG_BYTES,
        "svg",
        f"allows at most {MAX_SVG_BYTES // 1000} kB",
    )
    try:
        document = svgelements.SVG.parse(io.StringIO(text))
        paths = [
            svgelements.Path(e) for e in document.elements() if isinstance(e, svgelements.Shape)
        ]
        paths = [p for p in paths if p.length() > 0]
    except (ParseError, ValueError, TypeError, IndexError) as exc:
        raise InputError("svg", f"is not valid SVG ({exc})") from None
    require(bool(paths), "svg", "has no path, or only paths of zero length, to follow")
    chosen = paths if all_paths else paths[:1]
    boxes = np.array([p.bbox() for p in chosen])
    size = np.max(boxes[:, 2:], axis=0) - np.min(boxes[:, :2], axis=0)
    step = size.max() / SAMPLES_PER_SIZE
    pieces = []
    for path in chosen:
        for segment in path:
            if isinstance(segment, svgelements.Move) or segment.end is None:
                continue
            count = max(2, math.ceil(segment.length() / step) + 1)
            pieces.append(np.asarray(segment.npoint(np.linspace(0.0, 1.0, count)), dtype=float))
    return np.concatenate(pieces)


def fit_to_bounds(line: np.ndarray, bounds, margin_mm: float) -> np.ndarray:
    """The line (y down) flipped to y up, scaled uniformly and centred in bounds less margin."""
    xmin, ymin, xmax, ymax = parse_bounds(bounds, "bounds")
    margin = require_finite("margin_mm", margin_mm)
    room = np.array([xmax - xmin, ymax - ymin]) - 2 * margin
    require(
        margin >= 0 and room.min() > 0,
        "margin_mm",
        f"must be >= 0 and leave room on the {xmax - xmin:g} × {ymax - ymin:g} mm bounds, "
        f"got {margin:g}",
    )
    flipped = line * np.array([1.0, -1.0])
    low, high = flipped.min(axis=0), flipped.max(axis=0)
    size = high - low
    scale = np.min(room[size > 0] / size[size > 0])
    centre = np.array([xmin + xmax, ymin + ymax]) / 2
    return centre + scale * (flipped - (low + high) / 2)


def svg_waypoints(
    text: str,
    *,
    bounds=DEFAULT_PLATFORM_MM,
    margin_mm: float = DEFAULT_MARGIN_MM,
    all_paths: bool = False,
    spacing_mm: float = DEFAULT_SPACING_MM,
    tolerance_mm: float = DEFAULT_TOLERANCE_MM,
) -> np.ndarray:
    """Waypoints (m, 2) [mm] following the SVG's first path (all paths with all_paths), fitted
    to bounds (xmin, ymin, xmax, ymax) [mm] less margin_mm on every side.

    Raises InputError naming `svg`, `bounds`, `margin_mm`, `spacing_mm` or `tolerance_mm`.
    """
    line = fit_to_bounds(svg_polyline(text, all_paths=all_paths), bounds, margin_mm)
    return stroke_to_waypoints(line, spacing_mm=spacing_mm, tolerance_mm=tolerance_mm, field="svg")
