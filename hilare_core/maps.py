"""Obstacle maps: a rectangular platform with polygon and circle obstacles [mm].

The JSON format is ``{"bounds": [xmin, ymin, xmax, ymax], "obstacles": [{"polygon": [[x, y],
...]} | {"circle": [x, y, r]}]}``. `parse_map` validates it and names the offending field;
`ObstacleMap.inflated` gives the obstacles grown by the robot radius plus a safety margin, the
region the robot's centre must stay out of.
"""

from __future__ import annotations

import functools
import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import shapely

from hilare_core.errors import InputError, require, require_finite
from hilare_core.paths import MAX_COORDINATE_MM
from hilare_core.robot import EPUCK_RADIUS_MM

# The platform [xmin, ymin, xmax, ymax] [mm] of a map that gives none (the scene's default).
DEFAULT_PLATFORM_MM = (0.0, 0.0, 1000.0, 1500.0)
MAX_OBSTACLES = 1000
MAX_POLYGON_VERTICES = 1000
# Arcs (circles, rounded corners of inflated polygons) become polygons with this many segments
# per quarter turn, drawn around the true arc so that an approximation never lets a path closer.
QUAD_SEGS = 16
_ARC_SCALE = 1.0 / math.cos(math.pi / (4 * QUAD_SEGS))


@dataclass(frozen=True)
class PolygonObstacle:
    """A simple polygon; vertices [mm] in order, not closed."""

    vertices: tuple[tuple[float, float], ...]

    def geometry(self) -> shapely.Polygon:
        """The polygon as a shapely geometry."""
        return shapely.Polygon(self.vertices)

    def signed_distance_mm(self, x_mm: float, y_mm: float) -> float:
        """Distance [mm] from (x, y) to the polygon's edge; negative inside."""
        polygon, point = self.geometry(), shapely.Point(x_mm, y_mm)
        depth = polygon.exterior.distance(point)
        return -depth if polygon.contains(point) else depth

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """(xmin, ymin, xmax, ymax) [mm]."""
        xs = [x for x, _ in self.vertices]
        ys = [y for _, y in self.vertices]
        return min(xs), min(ys), max(xs), max(ys)

    def as_dict(self) -> dict:
        """The obstacle in the map's JSON format."""
        return {"polygon": [list(v) for v in self.vertices]}


@dataclass(frozen=True)
class CircleObstacle:
    """A disc of radius radius_mm centred on (x_mm, y_mm)."""

    x_mm: float
    y_mm: float
    radius_mm: float

    def geometry(self) -> shapely.Polygon:
        """The disc as a polygon that contains it (its edges touch the circle)."""
        return shapely.Point(self.x_mm, self.y_mm).buffer(
            self.radius_mm * _ARC_SCALE, quad_segs=QUAD_SEGS
        )

    def signed_distance_mm(self, x_mm: float, y_mm: float) -> float:
        """Distance [mm] from (x, y) to the circle; negative inside."""
        return math.hypot(x_mm - self.x_mm, y_mm - self.y_mm) - self.radius_mm

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """(xmin, ymin, xmax, ymax) [mm]."""
        r = self.radius_mm
        return self.x_mm - r, self.y_mm - r, self.x_mm + r, self.y_mm + r

    def as_dict(self) -> dict:
        """The obstacle in the map's JSON format."""
        return {"circle": [self.x_mm, self.y_mm, self.radius_mm]}


Obstacle = PolygonObstacle | CircleObstacle


@dataclass(frozen=True)
class ObstacleMap:
    """The platform bounds (xmin, ymin, xmax, ymax) [mm] and the obstacles on it."""

    bounds: tuple[float, float, float, float]
    obstacles: tuple[Obstacle, ...] = ()

    @functools.cached_property
    def geometries(self) -> np.ndarray:
        """One shapely polygon per obstacle, in map order (read-only)."""
        geometries = np.array([o.geometry() for o in self.obstacles], dtype=object)
        geometries.setflags(write=False)
        return geometries

    def inflated(
        self, robot_radius_mm: float = EPUCK_RADIUS_MM, margin_mm: float = 0.0
    ) -> shapely.Geometry:
        """The union of the obstacles grown by robot_radius_mm + margin_mm [mm].

        The robot's centre may go anywhere outside it without its body touching an obstacle
        (plus the margin). Rounded corners are drawn around the true arcs, so every point within
        the clearance of an obstacle is covered. An empty map gives an empty polygon.
        """
        clearance = robot_radius_mm + margin_mm
        require(clearance >= 0, "robot_radius_mm + margin_mm", f"must be >= 0, got {clearance:g}")
        grown = shapely.buffer(self.geometries, clearance * _ARC_SCALE, quad_segs=QUAD_SEGS)
        return shapely.union_all(grown) if len(grown) else shapely.Polygon()

    def as_dict(self) -> dict:
        """The map in its JSON format."""
        return {
            "bounds": list(self.bounds),
            "obstacles": [o.as_dict() for o in self.obstacles],
        }


def parse_map(data: dict, field: str = "") -> ObstacleMap:
    """An ObstacleMap from its JSON object, or InputError naming the field and the rule.

    Args:
        data: ``{"bounds": [xmin, ymin, xmax, ymax], "obstacles": [...]}`` [mm].
        field: prefix of the field names in errors (e.g. "map" gives "map.obstacles[2]").
    """
    prefix = f"{field}." if field else ""
    require(
        isinstance(data, dict),
        field or "map",
        'must be a JSON object {"bounds": [xmin, ymin, xmax, ymax], "obstacles": [...]}',
    )
    for key in data:
        require(
            key in ("bounds", "obstacles"),
            f"{prefix}{key}",
            "unknown key; a map has only bounds and obstacles",
        )
    require("bounds" in data, f"{prefix}bounds", "is required: [xmin, ymin, xmax, ymax] in mm")
    bounds = parse_bounds(data["bounds"], f"{prefix}bounds")
    items = data.get("obstacles", [])
    require(isinstance(items, list), f"{prefix}obstacles", "must be a list of obstacles")
    require(
        len(items) <= MAX_OBSTACLES,
        f"{prefix}obstacles",
        f"allows at most {MAX_OBSTACLES} obstacles, got {len(items)}",
    )
    obstacles = tuple(
        _parse_obstacle(item, bounds, f"{prefix}obstacles[{i}]") for i, item in enumerate(items)
    )
    return ObstacleMap(bounds, obstacles)


def load_map(path: str | Path, field: str = "--map") -> ObstacleMap:
    """The map in a JSON file: a map object, or any object holding one under "map"
    (such as the output of `hilare presets prm --json`)."""
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(field, f"cannot read {path} ({exc.__class__.__name__})") from None
    except json.JSONDecodeError as exc:
        raise InputError(
            field, f"{path} is not valid JSON ({exc.msg} at line {exc.lineno})"
        ) from None
    if isinstance(data, dict) and "bounds" not in data and "map" in data:
        return parse_map(data["map"], "map")
    return parse_map(data)


def _parse_numbers(value, count: int, field: str, shape: str) -> list[float]:
    require(isinstance(value, (list, tuple)) and len(value) == count, field, f"must be {shape}")
    numbers = [require_finite(f"{field}[{i}]", v) for i, v in enumerate(value)]
    for i, number in enumerate(numbers):
        require(
            abs(number) <= MAX_COORDINATE_MM,
            f"{field}[{i}]",
            f"must be within ±{MAX_COORDINATE_MM:g} mm, got {number:g}",
        )
    return numbers


def parse_bounds(value, field: str) -> tuple[float, float, float, float]:
    """(xmin, ymin, xmax, ymax) [mm] from a list of 4 numbers, or InputError naming field."""
    xmin, ymin, xmax, ymax = _parse_numbers(value, 4, field, "[xmin, ymin, xmax, ymax] in mm")
    require(xmin < xmax, field, f"needs xmin < xmax, got {xmin:g} and {xmax:g}")
    require(ymin < ymax, field, f"needs ymin < ymax, got {ymin:g} and {ymax:g}")
    return xmin, ymin, xmax, ymax


def _parse_obstacle(item, bounds: tuple, field: str) -> Obstacle:
    require(
        isinstance(item, dict) and len(item) == 1 and set(item) <= {"polygon", "circle"},
        field,
        'must be {"polygon": [[x, y], ...]} or {"circle": [x, y, r]}',
    )
    obstacle: Obstacle
    if "circle" in item:
        obstacle = _parse_circle(item["circle"], f"{field}.circle")
    else:
        obstacle = _parse_polygon(item["polygon"], f"{field}.polygon")
    _require_inside(obstacle, bounds, field)
    return obstacle


def _parse_circle(value, field: str) -> CircleObstacle:
    x, y, r = _parse_numbers(value, 3, field, "[x_mm, y_mm, radius_mm]")
    require(r > 0, f"{field}[2]", f"radius must be > 0 mm, got {r:g}")
    return CircleObstacle(x, y, r)


def _parse_polygon(value, field: str) -> PolygonObstacle:
    require(
        isinstance(value, (list, tuple)) and 3 <= len(value) <= MAX_POLYGON_VERTICES + 1,
        field,
        f"must be a list of 3 to {MAX_POLYGON_VERTICES} [x_mm, y_mm] vertices",
    )
    vertices = [
        tuple(_parse_numbers(v, 2, f"{field}[{i}]", "[x_mm, y_mm]")) for i, v in enumerate(value)
    ]
    if len(vertices) > 3 and vertices[0] == vertices[-1]:
        vertices.pop()
    require(
        len(vertices) <= MAX_POLYGON_VERTICES,
        field,
        f"allows at most {MAX_POLYGON_VERTICES} vertices, got {len(vertices)}",
    )
    polygon = shapely.Polygon(vertices)
    require(
        polygon.convex_hull.area > 0,
        field,
        "has zero area (its vertices are collinear or repeated)",
    )
    require(
        polygon.is_valid,
        field,
        f"must be a simple polygon (edges may not cross): {shapely.is_valid_reason(polygon)}",
    )
    return PolygonObstacle(tuple((x, y) for x, y in vertices))


def _require_inside(obstacle: Obstacle, bounds: tuple, field: str) -> None:
    xmin, ymin, xmax, ymax = bounds
    oxmin, oymin, oxmax, oymax = obstacle.bounds
    overhang = max(xmin - oxmin, ymin - oymin, oxmax - xmax, oymax - ymax)
    require(
        overhang <= 0,
        field,
        f"must lie within bounds [{xmin:g}, {ymin:g}, {xmax:g}, {ymax:g}]; "
        f"it reaches {overhang:.4g} mm beyond them",
    )
