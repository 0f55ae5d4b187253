"""Pure geometry of the browser scene: rays to ground points, obstacle hits, shapes [mm].

The platform lies in the plane z = 0. Positions here are in mm, like the core's; the viser
layer converts to the scene's metres with `to_scene` and back with `to_mm` and nowhere else.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import shapely

from hilare_core.errors import InputError, require

MM_PER_M = 1000.0
# Height of the extruded obstacles [mm].
OBSTACLE_HEIGHT_MM = 60.0
# Smallest side of a box obstacle drawn from two corners [mm].
MIN_BOX_SIDE_MM = 5.0


def to_scene(xy_mm, z_mm: float = 0.0) -> np.ndarray:
    """(..., 2) points [mm] as (..., 3) scene points [m] at height z_mm."""
    xy = np.asarray(xy_mm, dtype=np.float64)
    z = np.full(xy.shape[:-1] + (1,), z_mm)
    return np.concatenate([xy, z], axis=-1) / MM_PER_M


def to_mm(point_m: Sequence[float]) -> np.ndarray:
    """A scene point or vector [m] as mm."""
    return np.asarray(point_m, dtype=np.float64) * MM_PER_M


def ground_point(ray_origin_m, ray_direction_m, z_mm: float = 0.0) -> tuple[float, float] | None:
    """Where a scene ray [m] meets the plane z = z_mm: (x_mm, y_mm), or None if it never does.

    A ray that runs parallel to the plane or points away from it misses.
    """
    origin, direction = to_mm(ray_origin_m), np.asarray(ray_direction_m, dtype=np.float64)
    if abs(direction[2]) < 1e-12:
        return None
    t = (z_mm - origin[2]) / direction[2]
    if t <= 0:
        return None
    hit = origin + t * direction
    return float(hit[0]), float(hit[1])


def dragged_ground_point(camera_position_m, pointer_m) -> tuple[float, float] | None:
    """The ground point under a dragging pointer: the ray from the camera through the pointer's
    point on viser's camera-aligned drag plane (`SceneNodeDragEvent.end_position`) [m]."""
    camera = np.asarray(camera_position_m, dtype=np.float64)
    return ground_point(camera, np.asarray(pointer_m, dtype=np.float64) - camera)


def first_obstacle_hit(
    ray_origin_m,
    ray_direction_m,
    obstacles: Sequence[shapely.Geometry],
    height_mm: float = OBSTACLE_HEIGHT_MM,
) -> int | None:
    """Index of the first obstacle prism (footprint × [0, height_mm]) a scene ray meets, or None.

    The ray passes through the prisms' height band between its points at z = height_mm and
    z = 0; it hits a prism when that stretch, seen from above, meets the footprint. The first
    hit is the one met nearest the top of the band (the ray descends onto the platform).
    """
    hit = obstacle_hit(ray_origin_m, ray_direction_m, obstacles, height_mm)
    return None if hit is None else hit[0]


def obstacle_hit(
    ray_origin_m,
    ray_direction_m,
    obstacles: Sequence[shapely.Geometry],
    height_mm: float = OBSTACLE_HEIGHT_MM,
) -> tuple[int, tuple[float, float]] | None:
    """(index, (x, y) [mm] seen from above) of the first obstacle prism a scene ray meets (see
    `first_obstacle_hit`), or None: the point is where the ray enters the prism."""
    if not obstacles:
        return None
    top = ground_point(ray_origin_m, ray_direction_m, height_mm)
    bottom = ground_point(ray_origin_m, ray_direction_m, 0.0)
    if bottom is None:
        return None
    origin = to_mm(ray_origin_m)
    if top is None or origin[2] < height_mm:  # the camera is inside the band
        top = (float(origin[0]), float(origin[1]))
    stretch = shapely.LineString([top, bottom]) if top != bottom else shapely.Point(top)
    start = shapely.Point(top)
    best, best_distance, best_point = None, math.inf, top
    for i, footprint in enumerate(obstacles):
        crossing = shapely.intersection(footprint, stretch)
        if crossing.is_empty:
            continue
        distance = shapely.distance(start, crossing)
        if distance < best_distance:
            best, best_distance = i, distance
            best_point = shapely.shortest_line(start, crossing).coords[1]
    return None if best is None else (best, (float(best_point[0]), float(best_point[1])))


def box_from_corners(a: Sequence[float], b: Sequence[float]) -> dict:
    """An axis-aligned box obstacle {"polygon": [...]} with opposite corners a and b [mm]."""
    (x0, x1), (y0, y1) = sorted((a[0], b[0])), sorted((a[1], b[1]))
    require(
        min(x1 - x0, y1 - y0) >= MIN_BOX_SIDE_MM,
        "box",
        f"the corners must be at least {MIN_BOX_SIDE_MM:g} mm apart in x and in y, "
        f"got {x1 - x0:.1f} × {y1 - y0:.1f} mm",
    )
    return {"polygon": [[x0, y0], [x1, y0], [x1, y1], [x0, y1]]}


def heading_rad(a: Sequence[float], b: Sequence[float]) -> float:
    """Heading from point a towards point b [rad], or InputError if they coincide."""
    dx, dy = b[0] - a[0], b[1] - a[1]
    if dx == 0 and dy == 0:
        raise InputError("start_pose", "click a second point away from the start to aim it")
    return math.atan2(dy, dx)


def nearest_within(points: Sequence[Sequence[float]], p: Sequence[float], radius_mm: float):
    """Index of the point nearest p if it is within radius_mm, else None."""
    if len(points) == 0:
        return None
    distances = np.hypot(*(np.asarray(points, dtype=np.float64) - np.asarray(p)).T)
    i = int(np.argmin(distances))
    return i if distances[i] <= radius_mm else None


def inside_bounds(p: Sequence[float], bounds: Sequence[float]) -> bool:
    """True if p lies on the platform (xmin, ymin, xmax, ymax) [mm]."""
    xmin, ymin, xmax, ymax = bounds
    return xmin <= p[0] <= xmax and ymin <= p[1] <= ymax


def clamp_to_bounds(p: Sequence[float], bounds: Sequence[float]) -> tuple[float, float]:
    """p moved onto the platform, to its nearest point there."""
    xmin, ymin, xmax, ymax = bounds
    return float(min(max(p[0], xmin), xmax)), float(min(max(p[1], ymin), ymax))


def ribbon_mesh(
    points_mm, width_mm: float, z_mm: float = 0.0, closed: bool = False
) -> tuple[np.ndarray, np.ndarray]:
    """`bands_mesh` of the segments joining consecutive points [mm] (and last to first)."""
    points = np.asarray(points_mm, dtype=np.float64).reshape(-1, 2)
    if closed and len(points) > 2:
        points = np.vstack([points, points[:1]])
    return bands_mesh(np.stack([points[:-1], points[1:]], axis=1), width_mm, z_mm)


def bands_mesh(segments_mm, width_mm: float, z_mm: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """(vertices (4m, 3) [m], faces (2m, 3)): a flat band width_mm wide along each of the m
    (m, 2, 2) segments [mm] with length, at height z_mm; each runs half a width past its ends,
    so that the corners of a polyline close.

    Lines drawn as meshes: under software WebGL a fat line costs per segment on every frame."""
    segments = np.asarray(segments_mm, dtype=np.float64).reshape(-1, 2, 2)
    a, b = segments[:, 0], segments[:, 1]
    direction = b - a
    length = np.hypot(*direction.T)[:, None]
    keep = length[:, 0] > 0
    a, b = a[keep], b[keep]
    along = direction[keep] / length[keep] * (width_mm / 2)
    across = np.column_stack([-along[:, 1], along[:, 0]])
    corners = np.stack(
        [a - along - across, b + along - across, b + along + across, a - along + across], axis=1
    )
    base = 4 * np.arange(len(corners))[:, None]
    faces = np.concatenate([base + [0, 1, 2], base + [0, 2, 3]])
    return to_scene(corners.reshape(-1, 2), z_mm), faces.astype(np.int32)


def grid_segments(bounds: Sequence[float], step_mm: float) -> np.ndarray:
    """(m, 2, 2) segments [mm] of the lines x, y = k · step_mm across the platform."""
    xmin, ymin, xmax, ymax = bounds
    xs = np.arange(math.ceil(xmin / step_mm), math.floor(xmax / step_mm) + 1) * step_mm
    ys = np.arange(math.ceil(ymin / step_mm), math.floor(ymax / step_mm) + 1) * step_mm
    vertical = [((x, ymin), (x, ymax)) for x in xs]
    horizontal = [((xmin, y), (xmax, y)) for y in ys]
    return np.array(vertical + horizontal, dtype=np.float64).reshape(-1, 2, 2)


def circle_points(center_mm: Sequence[float], radius_mm: float, count: int = 48) -> np.ndarray:
    """(count, 2) points [mm] around a circle."""
    angles = np.linspace(0.0, 2.0 * math.pi, count, endpoint=False)
    return np.column_stack(
        [center_mm[0] + radius_mm * np.cos(angles), center_mm[1] + radius_mm * np.sin(angles)]
    )


def rings_of(geometry: shapely.Geometry) -> list[np.ndarray]:
    """The boundary rings of a (multi)polygon as (n, 2) arrays [mm], holes included."""
    rings = []
    for polygon in shapely.get_parts(geometry):
        if polygon.is_empty:
            continue
        rings.append(np.asarray(polygon.exterior.coords)[:-1])
        rings.extend(np.asarray(hole.coords)[:-1] for hole in polygon.interiors)
    return rings


def triangulate(geometry: shapely.Geometry) -> tuple[np.ndarray, np.ndarray]:
    """(vertices (n, 2) [mm], faces (m, 3)) covering a (multi)polygon, counter-clockwise."""
    vertices, faces = [], []
    offset = 0
    for triangle in shapely.get_parts(shapely.constrained_delaunay_triangles(geometry)):
        corners = np.asarray(triangle.exterior.coords)[:3]
        (ax, ay), (bx, by), (cx, cy) = corners
        if (bx - ax) * (cy - ay) - (by - ay) * (cx - ax) < 0:
            corners = corners[::-1]  # counter-clockwise: facing +z
        vertices.append(corners)
        faces.append([offset, offset + 1, offset + 2])
        offset += 3
    if not vertices:
        return np.zeros((0, 2)), np.zeros((0, 3), dtype=np.int32)
    return np.vstack(vertices), np.array(faces, dtype=np.int32)


def prism_mesh(footprint: shapely.Geometry, height_mm: float) -> tuple[np.ndarray, np.ndarray]:
    """(vertices (n, 3) [m], faces (m, 3)) of a footprint extruded from z = 0 to height_mm: its
    top and its walls (draw both sides of the faces; the bottom lies on the platform)."""
    top_xy, top_faces = triangulate(footprint)
    vertices, faces = [to_scene(top_xy, height_mm)], [top_faces]
    base = len(top_xy)
    for ring in rings_of(footprint):
        k = len(ring)
        following = np.roll(ring, -1, axis=0)
        vertices.append(
            np.concatenate(
                [
                    to_scene(ring),
                    to_scene(following),
                    to_scene(following, height_mm),
                    to_scene(ring, height_mm),
                ]
            )
        )
        i = base + np.arange(k)
        faces.append(np.column_stack([i, i + k, i + 2 * k]))
        faces.append(np.column_stack([i, i + 2 * k, i + 3 * k]))
        base += 4 * k
    return np.vstack(vertices), np.vstack(faces).astype(np.int32)
