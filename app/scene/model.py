"""The one owner of the browser scene's editing state (the run being played is the publisher's).

`SceneModel` holds the path (waypoints, start pose), the obstacle map, the editing mode and its
pending clicks and an undo stack, all behind one lock: viser runs its callbacks on a thread
pool and REST requests come on others. Every change is announced to the listeners, under the
lock, with the names of the parts that changed (`PATH`, `OBSTACLES`, `EDIT`, `MODE`); a
listener redraws them from `snapshot()`. Positions are in mm.
"""

from __future__ import annotations

import json
import threading
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import PurePath

import numpy as np

from app.scene import geometry
from hilare_core.errors import InputError, require
from hilare_core.maps import DEFAULT_PLATFORM_MM, ObstacleMap, parse_map
from hilare_core.paths import (
    default_start_pose,
    parse_waypoints_csv,
    parse_waypoints_json,
    validate_start_pose,
    validate_waypoints,
)
from hilare_core.planner import DEFAULT_MARGIN_MM, FreeSpace, PlanResult, plan_path
from hilare_core.presets import get_preset
from hilare_core.robot import EPUCK_RADIUS_MM

MODES = ("waypoints", "obstacles", "plan")
OBSTACLE_SHAPES = ("box", "polygon")
# A ground click this close to a waypoint is a press on its handle, not a new waypoint [mm].
PICK_RADIUS_MM = 12.0
UNDO_DEPTH = 200

PATH, OBSTACLES, EDIT, MODE = "path", "obstacles", "edit", "mode"
Listener = Callable[[frozenset], None]


@dataclass(frozen=True)
class SceneState:
    """An immutable view of the scene.

    Attributes:
        waypoints: (x, y) [mm] in order; waypoint 0 is the start.
        start_pose: (x [mm], y [mm], θ [rad]) or None: waypoint 0 facing waypoint 1.
        obstacle_map: the platform bounds and the obstacles.
        mode: one of MODES.
        obstacle_shape: what Obstacles-mode clicks draw, one of OBSTACLE_SHAPES.
        pending: clicks of an unfinished action: the box's first corner, the polygon's
            vertices, or the start position waiting for its heading.
        setting_start: the next Waypoints-mode clicks set the start pose.
        selected: index of the selected obstacle, or None.
        plan_start, plan_goal: the Plan-mode endpoints [mm] or None.
    """

    waypoints: tuple[tuple[float, float], ...] = ()
    start_pose: tuple[float, float, float] | None = None
    obstacle_map: ObstacleMap = ObstacleMap(DEFAULT_PLATFORM_MM)
    mode: str = "waypoints"
    obstacle_shape: str = "box"
    pending: tuple[tuple[float, float], ...] = ()
    setting_start: bool = False
    selected: int | None = None
    plan_start: tuple[float, float] | None = None
    plan_goal: tuple[float, float] | None = None

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        return self.obstacle_map.bounds

    def shown_start_pose(self) -> tuple[float, float, float] | None:
        """The start pose a run would use: the given one, or waypoint 0 facing waypoint 1."""
        if self.start_pose is not None:
            return self.start_pose
        if len(self.waypoints) >= 2:
            return default_start_pose(np.array(self.waypoints))
        return None

    def document(self) -> dict:
        """GET /api/scene: {"waypoints", "start_pose", "obstacles", "bounds"} [mm, rad]."""
        return {
            "waypoints": [list(p) for p in self.waypoints],
            "start_pose": None if self.start_pose is None else list(self.start_pose),
            "obstacles": self.obstacle_map.as_dict()["obstacles"],
            "bounds": list(self.bounds),
        }


def parse_scene(document: dict) -> tuple[np.ndarray, tuple | None, ObstacleMap]:
    """(waypoints, start_pose or None, obstacle map) of a scene document, validated by the core
    (errors name the field: "waypoints[3][1]", "obstacles[0].polygon", "bounds")."""
    require(isinstance(document, dict), "scene", "must be a JSON object")
    points = validate_waypoints(document.get("waypoints", []), min_points=0)
    pose = document.get("start_pose")
    pose = None if pose is None else validate_start_pose(pose)
    obstacle_map = parse_map(
        {
            "bounds": document.get("bounds", list(DEFAULT_PLATFORM_MM)),
            "obstacles": document.get("obstacles", []),
        }
    )
    return points, pose, obstacle_map


class SceneModel:
    """The editing state and the followed run, behind one lock; see the module docstring."""

    def __init__(self) -> None:
        self._lock = threading.RLock()
        self._state = SceneState()
        self._undo: list[tuple] = []
        self._listeners: list[Listener] = []

    # Reading and listening ------------------------------------------------------------------

    @property
    def lock(self) -> threading.RLock:
        """Held while the state changes and while listeners run; hold it to read several parts."""
        return self._lock

    def snapshot(self) -> SceneState:
        with self._lock:
            return self._state

    def document(self) -> dict:
        return self.snapshot().document()

    def subscribe(self, listener: Listener) -> None:
        """Call `listener(changed parts)` after every change (with the lock held)."""
        with self._lock:
            self._listeners.append(listener)

    def _set(self, changed: Sequence[str], undoable: bool = False, **fields) -> None:
        """Replace fields of the state (saving the path and obstacles for Undo), then notify."""
        if undoable:
            self._push_undo()
        self._state = replace(self._state, **fields)
        for listener in list(self._listeners):
            listener(frozenset(changed))

    def _push_undo(self) -> None:
        s = self._state
        self._undo.append((s.waypoints, s.start_pose, s.obstacle_map))
        del self._undo[:-UNDO_DEPTH]

    # Whole-scene changes ---------------------------------------------------------------------

    def replace(self, document: dict) -> dict:
        """Replace path and obstacles by a scene document (PUT /api/scene); returns it as stored."""
        points, pose, obstacle_map = parse_scene(document)
        with self._lock:
            self._set_path_and_map(points, pose, obstacle_map)
            return self._state.document()

    def load_preset(self, name: str) -> None:
        """The preset's waypoints, start pose and map (obstacles and bounds; default: none)."""
        preset = get_preset(name)
        obstacle_map = parse_map(preset.map) if preset.map else ObstacleMap(DEFAULT_PLATFORM_MM)
        with self._lock:
            self._set_path_and_map(preset.waypoints, preset.start_pose, obstacle_map)
            if preset.map:
                ends = tuple(map(tuple, preset.waypoints[[0, -1]].tolist()))
                self._set([EDIT], plan_start=ends[0], plan_goal=ends[1])

    def load_file(self, filename: str, content: bytes) -> int:
        """Waypoints (and start pose; and a "map" from JSON) from an uploaded waypoint file,
        .csv or .json; returns the number of waypoints."""
        try:
            text = content.decode("utf-8")
        except UnicodeDecodeError:
            raise InputError(filename, "is not UTF-8 text") from None
        if PurePath(filename).suffix.lower() == ".csv":
            points, pose, data = parse_waypoints_csv(text, filename), None, {}
        else:
            points, pose = parse_waypoints_json(text, filename)
            data = json.loads(text)
        with self._lock:
            obstacle_map = (
                parse_map(data["map"], "map") if "map" in data else self._state.obstacle_map
            )
            self._set_path_and_map(points, pose, obstacle_map)
        return len(points)

    def _set_path_and_map(self, points, pose, obstacle_map: ObstacleMap) -> None:
        self._set(
            [PATH, OBSTACLES, EDIT],
            undoable=True,
            waypoints=tuple(map(tuple, np.asarray(points, dtype=float).tolist())),
            start_pose=None if pose is None else tuple(pose),
            obstacle_map=obstacle_map,
            pending=(),
            setting_start=False,
            selected=None,
        )

    # Modes and buttons -----------------------------------------------------------------------

    def set_mode(self, mode: str) -> None:
        require(mode in MODES, "mode", f"must be one of {', '.join(MODES)}, got {mode!r}")
        with self._lock:
            if mode != self._state.mode:
                self._set([MODE, EDIT], mode=mode, pending=(), setting_start=False)

    def set_obstacle_shape(self, shape: str) -> None:
        require(
            shape in OBSTACLE_SHAPES,
            "shape",
            f"must be one of {', '.join(OBSTACLE_SHAPES)}, got {shape!r}",
        )
        with self._lock:
            self._set([EDIT], obstacle_shape=shape, pending=())

    def undo(self) -> bool:
        """Drop the last pending click, else restore the path and obstacles before the last
        edit; False if there was nothing to undo."""
        with self._lock:
            if self._state.pending:
                self._set([EDIT], pending=self._state.pending[:-1])
                return True
            if not self._undo:
                return False
            waypoints, pose, obstacle_map = self._undo.pop()
            self._set(
                [PATH, OBSTACLES, EDIT],
                waypoints=waypoints,
                start_pose=pose,
                obstacle_map=obstacle_map,
                selected=None,
            )
            return True

    def clear_waypoints(self) -> None:
        with self._lock:
            self._set([PATH, EDIT], undoable=True, waypoints=(), start_pose=None, pending=())

    def close_loop(self) -> None:
        """Append waypoint 0 after the last one, so the path ends where it starts."""
        with self._lock:
            points = self._state.waypoints
            require(len(points) >= 3, "waypoints", "need at least 3 points to close a loop")
            require(points[-1] != points[0], "waypoints", "the loop is already closed")
            self._set([PATH], undoable=True, waypoints=points + (points[0],))

    def begin_start_pose(self) -> None:
        """Waypoints mode: the next click sets the start position, the one after its heading."""
        with self._lock:
            self._set([MODE, EDIT], mode="waypoints", setting_start=True, pending=())

    def finish_polygon(self) -> None:
        """Add the polygon of the pending Obstacles-mode clicks."""
        with self._lock:
            vertices = self._state.pending
            require(
                self._state.obstacle_shape == "polygon" and len(vertices) >= 3,
                "polygon",
                f"click at least 3 vertices first, got {len(vertices)}",
            )
            self._add_obstacle({"polygon": [list(v) for v in vertices]})

    def delete_selected(self) -> None:
        with self._lock:
            s = self._state
            require(s.selected is not None, "obstacle", "select one first (click it)")
            kept = [o.as_dict() for i, o in enumerate(s.obstacle_map.obstacles) if i != s.selected]
            self._set_obstacles(kept)

    def move_waypoint(self, index: int, xy_mm: Sequence[float], phase: str) -> None:
        """Drag waypoint `index` to xy_mm (kept on the platform); "start" saves for Undo."""
        with self._lock:
            s = self._state
            if not 0 <= index < len(s.waypoints):
                return
            points = list(s.waypoints)
            points[index] = geometry.clamp_to_bounds(xy_mm, s.bounds)
            self._set([PATH], undoable=phase == "start", waypoints=tuple(points))

    def plan(self, samples: int = 1000, seed: int = 0) -> PlanResult:
        """PRM from the Plan start to the goal (default: the path's ends) around the obstacles;
        the plan replaces the waypoints. InputError (waypoints untouched) if it cannot."""
        with self._lock:
            s = self._state
            start = s.plan_start or (s.waypoints[0] if s.waypoints else None)
            goal = s.plan_goal or (s.waypoints[-1] if len(s.waypoints) >= 2 else None)
        if start is None:
            raise InputError("start", "click the start on the platform in Plan mode")
        if goal is None:
            raise InputError("goal", "click the goal on the platform in Plan mode")
        result = plan_path(s.obstacle_map, start, goal, samples=samples, seed=seed)
        with self._lock:
            self._set(
                [PATH, EDIT],
                undoable=True,
                waypoints=tuple(map(tuple, result.waypoints.tolist())),
                start_pose=None,
                plan_start=(start[0], start[1]),
                plan_goal=(goal[0], goal[1]),
            )
        return result

    # Clicks ----------------------------------------------------------------------------------

    def click(self, ray_origin_m: Sequence[float], ray_direction_m: Sequence[float]) -> str:
        """Apply a scene click (a ray in scene metres) by the mode's rules; returns what it did.

        A click that meets an obstacle selects it in Obstacles mode (when no shape is being
        drawn), is refused in Plan mode and ignored in Waypoints mode; it never adds a waypoint.
        Ground clicks off the platform are ignored. Raises InputError, changing nothing, for a
        click that completes a bad shape or a Plan start or goal where the robot cannot be.
        """
        with self._lock:
            s = self._state
            footprints = list(s.obstacle_map.geometries)
            hit_point = geometry.obstacle_hit(ray_origin_m, ray_direction_m, footprints)
            hit = None if hit_point is None else hit_point[0]
            ground = geometry.ground_point(ray_origin_m, ray_direction_m)
            if s.mode == "obstacles" and hit is not None and not s.pending:
                self._set([EDIT], selected=None if s.selected == hit else hit)
                return f"selected obstacle {hit}" if s.selected != hit else "deselected"
            if s.mode == "plan" and hit_point is not None:
                return self._plan_click(hit_point[1])  # refused: says how deep inside
            if hit is not None:
                return f"ignored: on obstacle {hit}"
            if ground is None or not geometry.inside_bounds(ground, s.bounds):
                return "ignored: off the platform"
            if s.mode == "obstacles":
                return self._obstacle_click(ground)
            if s.mode == "plan":
                return self._plan_click(ground)
            if s.setting_start:
                return self._start_pose_click(ground)
            if geometry.nearest_within(s.waypoints, ground, PICK_RADIUS_MM) is not None:
                return "ignored: on a waypoint"
            self._set([PATH], undoable=True, waypoints=s.waypoints + (ground,))
            return f"added waypoint {len(s.waypoints)}"

    def _obstacle_click(self, ground: tuple[float, float]) -> str:
        s = self._state
        if s.obstacle_shape == "polygon":
            self._set([EDIT], pending=s.pending + (ground,), selected=None)
            return f"polygon vertex {len(s.pending)}"
        if not s.pending:
            self._set([EDIT], pending=(ground,), selected=None)
            return "box corner 0"
        self._add_obstacle(geometry.box_from_corners(s.pending[0], ground))
        return f"added obstacle {len(s.obstacle_map.obstacles)}"

    def _add_obstacle(self, obstacle: dict) -> None:
        existing = [o.as_dict() for o in self._state.obstacle_map.obstacles]
        self._set_obstacles([*existing, obstacle])

    def _set_obstacles(self, obstacles: list[dict]) -> None:
        bounds = list(self._state.bounds)
        try:
            obstacle_map = parse_map({"bounds": bounds, "obstacles": obstacles})
        except InputError:
            self._set([EDIT], pending=())
            raise
        self._set(
            [OBSTACLES, EDIT], undoable=True, obstacle_map=obstacle_map, pending=(), selected=None
        )

    def _plan_click(self, ground: tuple[float, float]) -> str:
        """The Plan start, else the goal; InputError (the planner's, e.g. "start: (500, 600)
        is inside obstacles[0], …") if the robot's centre cannot be there."""
        s = self._state
        is_start = s.plan_start is None or s.plan_goal is not None
        free = FreeSpace(s.obstacle_map, EPUCK_RADIUS_MM, DEFAULT_MARGIN_MM)
        free.require_free(np.round(ground, 1), "start" if is_start else "goal")
        if is_start:
            self._set([EDIT], plan_start=ground, plan_goal=None)
            return "plan start"
        self._set([EDIT], plan_goal=ground)
        return "plan goal"

    def _start_pose_click(self, ground: tuple[float, float]) -> str:
        s = self._state
        if not s.pending:
            self._set([EDIT], pending=(ground,))
            return "start position"
        heading = geometry.heading_rad(s.pending[0], ground)
        self._set(
            [PATH, EDIT],
            undoable=True,
            start_pose=(*s.pending[0], heading),
            pending=(),
            setting_start=False,
        )
        return "start heading"

    # Drawing and keys ------------------------------------------------------------------------

    def append_waypoints(self, points) -> int:
        """Append (n, 2) points [mm] (a drawn stroke) as one edit: one Undo removes them all.
        Returns the number appended."""
        with self._lock:
            added = tuple(map(tuple, np.asarray(points, dtype=float).reshape(-1, 2).tolist()))
            self._set(
                [PATH, EDIT],
                undoable=True,
                waypoints=self._state.waypoints + added,
                pending=(),
                setting_start=False,
            )
            return len(added)

    def set_waypoints(self, points, field: str = "waypoints") -> int:
        """Replace the path by (n, 2) points [mm] (a written word, an SVG), start pose: waypoint
        0 facing waypoint 1. InputError naming `field` (path unchanged) if a point is off the
        platform. Returns the number of waypoints."""
        points = np.asarray(points, dtype=float).reshape(-1, 2)
        with self._lock:
            xmin, ymin, xmax, ymax = self._state.bounds
            low, high = points.min(axis=0), points.max(axis=0)
            require(
                low[0] >= xmin and low[1] >= ymin and high[0] <= xmax and high[1] <= ymax,
                field,
                f"spans x {low[0]:.0f} to {high[0]:.0f}, y {low[1]:.0f} to {high[1]:.0f} mm: "
                f"it leaves the {xmax - xmin:g} × {ymax - ymin:g} mm platform",
            )
            self._set(
                [PATH, EDIT],
                undoable=True,
                waypoints=tuple(map(tuple, points.tolist())),
                start_pose=None,
                pending=(),
                setting_start=False,
            )
            return len(points)

    def delete_key(self) -> str:
        """The Delete key: remove the selected obstacle, else the last waypoint."""
        with self._lock:
            s = self._state
            if s.selected is not None:
                self.delete_selected()
                return f"deleted obstacle {s.selected}"
            if not s.waypoints:
                return "nothing to delete"
            self._set([PATH, EDIT], undoable=True, waypoints=s.waypoints[:-1])
            return f"deleted waypoint {len(s.waypoints) - 1}"

    def cancel(self) -> str:
        """The Esc key: drop pending clicks (a box corner, polygon vertices, a start position, a
        Plan start without its goal) and the selection; with nothing pending, leave Obstacles
        or Plan mode for Waypoints mode."""
        with self._lock:
            s = self._state
            half_plan = s.plan_start is not None and s.plan_goal is None
            if s.pending or s.setting_start or s.selected is not None or half_plan:
                self._set(
                    [EDIT],
                    pending=(),
                    setting_start=False,
                    selected=None,
                    plan_start=None if half_plan else s.plan_start,
                )
                return "cancelled"
            if s.mode != "waypoints":
                self.set_mode("waypoints")
                return "waypoints mode"
            return "nothing to cancel"
