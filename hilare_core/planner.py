"""Probabilistic roadmap (PRM) planning over an obstacle map, for the paper's §4.2.1 experiment.

`plan_path` samples the free space (seeded), joins each node to its k nearest neighbours by
collision-free straight edges, finds the shortest start-goal path on that roadmap, shortcuts
it, resamples it to waypoints about WAYPOINT_SPACING_MM apart (the paper's path has 28 over
about 1.5 m; the controller's switching distance d_T is 27 mm) and pulls them taut. Collision
checks are exact (shapely, vectorised) against the obstacles inflated once by robot radius +
margin; the margin leaves room for the controller's tracking error.
"""

from __future__ import annotations

import math
import numbers
import time
from dataclasses import dataclass

import numpy as np
import shapely
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra
from scipy.spatial import cKDTree

from hilare_core.errors import InputError, require, require_finite
from hilare_core.maps import ObstacleMap
from hilare_core.metrics import path_length_mm
from hilare_core.robot import EPUCK_RADIUS_MM

# Clearance beyond the robot radius: about twice the paper's measured average cross-track
# error on its planned path (12.88 mm, §4.2.1). Simulated runs stray ~5 mm towards obstacles.
DEFAULT_MARGIN_MM = 25.0
# Waypoints at most this far apart (the paper: 28 over ~1.5 m) and, where dropping one keeps
# the path clear, at least MIN_SPACING_MM apart: well above d_T = 27 mm.
WAYPOINT_SPACING_MM = 55.0
MIN_SPACING_MM = 40.0
NEIGHBOURS = 10  # k of the k-nearest connection (OMPL's PRM default too)
MAX_SAMPLES = 50_000
GRID_CELLS = 128  # cells along the longer side of the segment prefilter's grid
MIN_FREE_FRACTION = 1e-3  # less free space than this is refused rather than sampled for ages
MAX_DRAW = 1_000_000  # candidate samples drawn per round at most
TIGHTEN_SWEEPS = 4
# Tightening tries 1, 1/2, 1/4, ... of each waypoint's pull; the largest that stays clear wins.
TIGHTEN_HALVINGS = 4


@dataclass(frozen=True)
class PlanResult:
    """A planned path.

    Attributes:
        waypoints: (n, 2) waypoints [mm]; the first is the start, the last the goal.
        length_mm: length of the polyline through the waypoints [mm].
        min_clearance_mm: smallest distance from the path to an obstacle or the platform edge
            [mm] (robot centre to obstacle surface; at least robot radius + margin).
        planning_ms: wall-clock planning time [ms].
        roadmap_nodes: roadmap size: the free-space samples plus start and goal.
    """

    waypoints: np.ndarray
    length_mm: float
    min_clearance_mm: float
    planning_ms: float
    roadmap_nodes: int

    def as_dict(self) -> dict:
        """The JSON object of `hilare plan --json` and `POST /api/plan`."""
        return {
            "waypoints": self.waypoints.tolist(),
            "length_mm": self.length_mm,
            "min_clearance_mm": self.min_clearance_mm,
            "planning_ms": self.planning_ms,
            "roadmap_nodes": self.roadmap_nodes,
        }


class FreeSpace:
    """Where the robot's centre may be: the platform shrunk by the clearance, minus the
    obstacles inflated by it (clearance = robot radius + margin [mm]).

    A coarse grid marks the cells that the inflated obstacles' bounding boxes touch; segments
    whose bounding box meets no marked cell are clear without an exact check.
    """

    def __init__(self, obstacle_map: ObstacleMap, robot_radius_mm: float, margin_mm: float):
        self.obstacle_map = obstacle_map
        self.clearance_mm = robot_radius_mm + margin_mm
        xmin, ymin, xmax, ymax = obstacle_map.bounds
        c = self.clearance_mm
        self.box = (xmin + c, ymin + c, xmax - c, ymax - c)
        self.blocked = obstacle_map.inflated(robot_radius_mm, margin_mm)
        shapely.prepare(self.blocked)
        self._origin = np.array([xmin, ymin])
        self._cell_mm = max(xmax - xmin, ymax - ymin) / GRID_CELLS
        self._cells = np.ceil((np.array([xmax, ymax]) - self._origin) / self._cell_mm).astype(int)
        marked = np.zeros(self._cells[::-1] + 1, dtype=np.int32)
        parts = shapely.get_parts(self.blocked)
        for x0, y0, x1, y1 in shapely.bounds(parts[~shapely.is_empty(parts)]):
            (i0, j0), (i1, j1) = self._cell_of(np.array([[x0, y0], [x1, y1]]))
            marked[j0 : j1 + 1, i0 : i1 + 1] = 1
        self._marked_sum = np.pad(marked.cumsum(0).cumsum(1), ((1, 0), (1, 0)))

    def _cell_of(self, points: np.ndarray) -> np.ndarray:
        """(n, 2) grid cell (column, row) of each point, clipped to the grid."""
        cells = ((points - self._origin) / self._cell_mm).astype(np.intp)
        return np.clip(cells, 0, self._cells, out=cells)

    def clear_points(self, points: np.ndarray) -> np.ndarray:
        """(n,) True where the (n, 2) points [mm] are free."""
        x, y = points[:, 0], points[:, 1]
        xmin, ymin, xmax, ymax = self.box
        inside = (x >= xmin) & (x <= xmax) & (y >= ymin) & (y <= ymax)
        return inside & ~shapely.intersects_xy(self.blocked, x, y)

    def clear_segments(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """(m,) True where the straight segment a[i]-b[i] between free points stays free.

        (The usable box is convex, so only the obstacles need checking.)
        """
        (i0, j0), (i1, j1) = self._cell_of(np.minimum(a, b)).T, self._cell_of(np.maximum(a, b)).T
        s = self._marked_sum
        near = (s[j1 + 1, i1 + 1] - s[j0, i1 + 1] - s[j1 + 1, i0] + s[j0, i0]) > 0
        clear = np.ones(len(a), dtype=bool)
        lines = shapely.linestrings(np.stack([a[near], b[near]], axis=1))
        clear[near] = ~shapely.intersects(self.blocked, lines)
        return clear

    def require_free(self, point: np.ndarray, field: str) -> None:
        """InputError saying where the point is and how far it is from free space, unless free."""
        x, y = point
        c = self.clearance_mm
        needs = f"the robot's centre needs {c:g} mm (robot radius + margin)"
        bxmin, bymin, bxmax, bymax = self.obstacle_map.bounds
        outside = max(bxmin - x, bymin - y, x - bxmax, y - bymax)
        require(
            outside <= 0,
            field,
            f"({x:g}, {y:g}) is {outside:.1f} mm outside the platform bounds "
            f"[{bxmin:g}, {bymin:g}, {bxmax:g}, {bymax:g}]",
        )
        edge = min(x - bxmin, y - bymin, bxmax - x, bymax - y)
        require(
            edge >= c,
            field,
            f"({x:g}, {y:g}) is {edge:.1f} mm from the platform edge; {needs}: "
            f"move it {c - edge:.1f} mm inwards",
        )
        if self.clear_points(np.array([point]))[0]:
            return
        distances = [o.signed_distance_mm(x, y) for o in self.obstacle_map.obstacles]
        i = int(np.argmin(distances))
        where = (
            f"inside obstacles[{i}], {-distances[i]:.1f} mm deep"
            if distances[i] <= 0
            else f"{distances[i]:.1f} mm from obstacles[{i}]"
        )
        nearest_free = self.blocked.boundary.distance(shapely.Point(x, y))
        raise InputError(
            field,
            f"({x:g}, {y:g}) is {where}; {needs}: move it at least {nearest_free:.1f} mm "
            "to clear the inflated obstacles",
        )


def plan_path(
    obstacle_map: ObstacleMap,
    start,
    goal,
    *,
    samples: int = 1000,
    seed: int = 0,
    margin_mm: float = DEFAULT_MARGIN_MM,
    robot_radius_mm: float = EPUCK_RADIUS_MM,
) -> PlanResult:
    """Plan collision-free waypoints from start to goal with a PRM.

    Args:
        obstacle_map: the platform and its obstacles.
        start, goal: (x, y) [mm].
        samples: free-space roadmap nodes to sample (start and goal come on top).
        seed: seed of the sampling; the same inputs and seed give the same path.
        margin_mm: extra clearance beyond the robot radius [mm], room for tracking error.
        robot_radius_mm: radius of the robot's body [mm] (e-puck: 37).

    Raises:
        InputError: bad arguments, start or goal not free (says by how much), or no path.
    """
    t0 = time.perf_counter()
    free, start_xy, goal_xy = _check_problem(
        obstacle_map, start, goal, samples, seed, margin_mm, robot_radius_mm
    )
    raw = roadmap_path(free, start_xy, goal_xy, samples, np.random.default_rng(seed))
    spaced = resample_path(shortcut_path(raw, free), WAYPOINT_SPACING_MM)
    waypoints = tighten_path(thin_path(spaced, free, MIN_SPACING_MM), free)
    waypoints.setflags(write=False)
    return PlanResult(
        waypoints=waypoints,
        length_mm=path_length_mm(waypoints),
        min_clearance_mm=_clearance_mm(obstacle_map, waypoints),
        planning_ms=(time.perf_counter() - t0) * 1000.0,
        roadmap_nodes=samples + 2,
    )


def _check_problem(
    obstacle_map: ObstacleMap,
    start,
    goal,
    samples: int,
    seed: int,
    margin_mm: float,
    robot_radius_mm: float,
) -> tuple[FreeSpace, np.ndarray, np.ndarray]:
    """(FreeSpace, start, goal) after validating every argument of plan_path."""
    require(
        isinstance(samples, numbers.Integral)
        and not isinstance(samples, bool)
        and 1 <= samples <= MAX_SAMPLES,
        "samples",
        f"must be a whole number from 1 to {MAX_SAMPLES}, got {samples!r}",
    )
    require(
        isinstance(seed, numbers.Integral) and not isinstance(seed, bool) and seed >= 0,
        "seed",
        f"must be a whole number >= 0, got {seed!r}",
    )
    margin = require_finite("margin_mm", margin_mm)
    radius = require_finite("robot_radius_mm", robot_radius_mm)
    require(margin >= 0, "margin_mm", f"must be >= 0 mm, got {margin:g}")
    require(radius >= 0, "robot_radius_mm", f"must be >= 0 mm, got {radius:g}")
    points = []
    for name, value in (("start", start), ("goal", goal)):
        require(
            isinstance(value, (list, tuple, np.ndarray)) and len(value) == 2,
            name,
            "must be [x_mm, y_mm]",
        )
        points.append(np.array([require_finite(f"{name}[{i}]", v) for i, v in enumerate(value)]))
    start_xy, goal_xy = points
    require(not np.array_equal(start_xy, goal_xy), "goal", "must differ from start")
    xmin, ymin, xmax, ymax = obstacle_map.bounds
    require(
        2 * (radius + margin) < min(xmax - xmin, ymax - ymin),
        "margin_mm",
        f"robot radius + margin = {radius + margin:g} mm leaves no room on a "
        f"{xmax - xmin:g} × {ymax - ymin:g} mm platform",
    )
    free = FreeSpace(obstacle_map, radius, margin)
    free.require_free(start_xy, "start")
    free.require_free(goal_xy, "goal")
    return free, start_xy, goal_xy


def sample_free(free: FreeSpace, count: int, rng: np.random.Generator) -> np.ndarray:
    """count points [mm] drawn uniformly from the free space, shape (count, 2)."""
    xmin, ymin, xmax, ymax = free.box
    box = shapely.box(xmin, ymin, xmax, ymax)
    free_fraction = 1.0 - shapely.intersection(box, free.blocked).area / box.area
    require(
        free_fraction >= MIN_FREE_FRACTION,
        "map",
        f"only {100 * free_fraction:.2g}% of the usable platform is free at clearance "
        f"{free.clearance_mm:g} mm (robot radius + margin), too little to sample; "
        "try a smaller margin",
    )
    chunks, found = [], 0
    while found < count:
        draw = min(int(math.ceil((count - found) / free_fraction * 1.1)) + 16, MAX_DRAW)
        points = rng.uniform((xmin, ymin), (xmax, ymax), size=(draw, 2))
        points = points[free.clear_points(points)][: count - found]
        chunks.append(points)
        found += len(points)
    return np.concatenate(chunks)


def roadmap_path(
    free: FreeSpace, start: np.ndarray, goal: np.ndarray, samples: int, rng: np.random.Generator
) -> np.ndarray:
    """The shortest start-goal path on a k-nearest-neighbour roadmap, (n, 2) [mm].

    Nodes are start, goal and `samples` free points; each is joined to its NEIGHBOURS nearest
    nodes (start and goal to 4 × as many, and to each other) where the straight edge is free.
    """
    nodes = np.vstack([start, goal, sample_free(free, samples, rng)])
    n = len(nodes)
    tree = cKDTree(nodes)
    d_ends, j_ends = tree.query(nodes[:2], k=min(4 * NEIGHBOURS + 1, n))
    d_rest, j_rest = tree.query(nodes[2:], k=min(NEIGHBOURS + 1, n))
    # The start-goal edge first, then each node's list.
    i = np.concatenate(
        [[0], np.repeat([0, 1], j_ends.shape[1]), np.repeat(np.arange(2, n), j_rest.shape[1])]
    )
    j = np.concatenate([[1], j_ends.ravel(), j_rest.ravel()])
    length = np.concatenate([[math.dist(start, goal)], d_ends.ravel(), d_rest.ravel()])
    # i -> j is also j -> i when i is strictly nearer to j than j's farthest listed neighbour:
    # keep that edge once, from its lower end; and the start-goal edge only once.
    reach = np.concatenate([d_ends[:, -1], d_rest[:, -1]])
    listed = (i < j) | (length >= reach[j])
    listed[1:] &= (np.minimum(i, j) != 0)[1:] | (np.maximum(i, j) != 1)[1:]
    keep = np.flatnonzero((length > 0) & listed)
    keep = keep[free.clear_segments(nodes[i[keep]], nodes[j[keep]])]
    graph = coo_matrix((length[keep], (i[keep], j[keep])), shape=(n, n)).tocsr()
    distance, previous = dijkstra(graph, directed=False, indices=0, return_predecessors=True)
    if not np.isfinite(distance[1]):
        _raise_no_path(free, start, goal, samples)
    return nodes[_route(previous, 1)]


def _route(previous: np.ndarray, end: int) -> list[int]:
    """Node indices from node 0 to end along a dijkstra predecessor array."""
    route = [end]
    while route[-1] != 0:
        route.append(int(previous[route[-1]]))
    return route[::-1]


def _raise_no_path(free: FreeSpace, start: np.ndarray, goal: np.ndarray, samples: int) -> None:
    """InputError: start and goal in separate free regions, or else too sparse a roadmap."""
    xmin, ymin, xmax, ymax = free.box
    regions = shapely.get_parts(shapely.box(xmin, ymin, xmax, ymax).difference(free.blocked))
    start_in, goal_in = (
        set(np.flatnonzero(shapely.intersects_xy(regions, *p))) for p in (start, goal)
    )
    c = free.clearance_mm
    if start_in and goal_in and not start_in & goal_in:
        raise InputError(
            "path",
            f"no path exists: obstacles inflated by {c:g} mm (robot radius + margin) separate "
            "start from goal; a smaller margin (or robot radius) may open a gap",
        )
    raise InputError(
        "path",
        f"no path found on a roadmap of {samples} samples at clearance {c:g} mm; "
        "try more samples or a smaller margin",
    )


def shortcut_path(path: np.ndarray, free: FreeSpace) -> np.ndarray:
    """The path with waypoints dropped while the straight segment stays clear; never longer.

    From the start, the next waypoint kept is the farthest one in straight-line sight.
    """
    kept = [0]
    while kept[-1] < len(path) - 1:
        i = kept[-1]
        ahead = np.arange(i + 1, len(path))
        sight = free.clear_segments(np.broadcast_to(path[i], (len(ahead), 2)), path[ahead])
        kept.append(int(ahead[sight][-1]) if sight.any() else i + 1)
    return path[kept]


def tighten_path(path: np.ndarray, free: FreeSpace, sweeps: int = TIGHTEN_SWEEPS) -> np.ndarray:
    """The path with each inner waypoint pulled toward the midpoint of its neighbours as far as
    both of its segments stay clear (the odd ones, then the even ones, `sweeps` times).

    |a - v| + |v - b| is convex in v and smallest on the chord a-b, so no move lengthens the
    path; pulled toward the midpoint, the waypoints also stay evenly spaced.
    """
    pulls = 0.5 ** np.arange(TIGHTEN_HALVINGS)
    path = path.copy()
    for _ in range(sweeps):
        for first in (1, 2):
            k = np.arange(first, len(path) - 1, 2)
            if len(k) == 0:
                continue
            a, v, b = path[k - 1], path[k], path[k + 1]
            moved = v + pulls[:, None, None] * ((a + b) / 2 - v)
            ends = np.stack([np.broadcast_to(a, moved.shape), np.broadcast_to(b, moved.shape)])
            ok = free.clear_segments(ends.reshape(-1, 2), np.tile(moved.reshape(-1, 2), (2, 1)))
            ok = np.logical_and(*ok.reshape((2,) + moved.shape[:2]))
            pull = ok.argmax(axis=0)
            some = ok.any(axis=0)
            path[k[some]] = moved[pull[some], np.flatnonzero(some)]
    return path


def thin_path(path: np.ndarray, free: FreeSpace, min_spacing_mm: float) -> np.ndarray:
    """The path with waypoints nearer than min_spacing_mm [mm] to the previous one dropped
    (that one, or else the previous, if the segment replacing it stays clear); never longer."""

    def clear(a: np.ndarray, b: np.ndarray) -> bool:
        return bool(free.clear_segments(a[None], b[None])[0])

    kept = [path[0]]
    for k in range(1, len(path)):
        last = k == len(path) - 1
        if math.dist(kept[-1], path[k]) >= min_spacing_mm:
            kept.append(path[k])
        elif not last and clear(kept[-1], path[k + 1]):
            continue
        elif len(kept) > 1 and clear(kept[-2], path[k]):
            kept[-1] = path[k]
        else:
            kept.append(path[k])
    return np.array(kept)


def resample_path(path: np.ndarray, spacing_mm: float) -> np.ndarray:
    """The path with every segment cut into equal pieces of at most spacing_mm [mm]; its
    vertices are kept, so the shape and length do not change."""
    a, step = path[:-1], np.diff(path, axis=0)
    pieces = np.maximum(1, np.ceil(np.hypot(*step.T) / spacing_mm)).astype(int)
    segment = np.repeat(np.arange(len(a)), pieces)
    k = np.arange(len(segment)) - np.repeat(np.cumsum(pieces) - pieces, pieces)
    points = a[segment] + (k / pieces[segment])[:, None] * step[segment]
    return np.vstack([points, path[-1:]])


def _clearance_mm(obstacle_map: ObstacleMap, waypoints: np.ndarray) -> float:
    """Smallest distance [mm] from the polyline to an obstacle or the platform edge."""
    line = shapely.LineString(waypoints)
    edge = shapely.box(*obstacle_map.bounds).exterior
    obstacles = obstacle_map.geometries
    to_obstacles = shapely.distance(obstacles, line).min() if len(obstacles) else math.inf
    return float(min(to_obstacles, shapely.distance(edge, line)))
