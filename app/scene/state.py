"""The browser scene's state as an immutable value, and a scene document parsed into it [mm]."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hilare_core.errors import require
from hilare_core.maps import DEFAULT_PLATFORM_MM, ObstacleMap, parse_map
from hilare_core.paths import default_start_pose, validate_start_pose, validate_waypoints

MODES = ("waypoints", "obstacles", "plan")
OBSTACLE_SHAPES = ("box", "polygon")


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
