"""Freehand strokes: in Waypoints mode a shift-drag on the platform draws a line that becomes
waypoints on release (docs/strokes.md).

viser 1.1.1 reports no pointer moves on empty space (a plain drag there orbits the camera), so
`StrokeTool` lays an invisible (opacity 0) quad over the platform, ``/stroke/target``, whose
node drag events (`on_drag("left", modifier="shift")`: start, ~20 Hz updates, end) carry the
pointer. A plain drag still orbits, a click still adds a waypoint. Each update's pointer lies on
a camera-aligned plane; the ray from the camera through it meets the ground where the pointer
is. While drawing, the line so far is shown as ``/stroke/live``; at release
`hilare_core.strokes.stroke_to_waypoints` simplifies and resamples it and the waypoints are
appended to the path as one edit (one Undo removes the stroke).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Final

import numpy as np
import viser

from app.scene import geometry
from app.scene.layers import PENDING_COLOR, SceneLayers
from app.scene.model import SceneModel, SceneState
from app.scene.panels.controls import notify
from hilare_core.errors import InputError
from hilare_core.strokes import stroke_to_waypoints

STROKE_MODIFIER: Final = "shift"
# Pointer samples closer than this to the previous one are dropped [mm].
MIN_STEP_MM = 2.0
LIVE_WIDTH_MM = 3.0


class StrokeTool:
    """Turns shift-drags on the platform into appended waypoints; `settings()` gives
    (spacing_mm, tolerance_mm) at each release."""

    def __init__(
        self,
        layers: SceneLayers,
        model: SceneModel,
        settings: Callable[[], tuple[float, float]],
    ) -> None:
        self.layers = layers
        self.model = model
        self.settings = settings
        self._strokes: dict[int, list[tuple[float, float]]] = {}  # by client id
        self._target: tuple | None = None  # the bounds the target covers, if shown

    def show_target(self, state: SceneState) -> None:
        """The drag target over the platform in Waypoints mode; none in the other modes."""
        wanted = state.bounds if state.mode == "waypoints" else None
        if wanted == self._target:
            return
        self._target = wanted
        if wanted is None:
            self.layers.scene.remove_by_name("/stroke/target")
            return
        xmin, ymin, xmax, ymax = wanted
        corners = [(xmin, ymin), (xmax, ymin), (xmax, ymax), (xmin, ymax)]
        handle = self.layers.scene.add_mesh_simple(
            "/stroke/target",
            geometry.to_scene(corners, -0.5),
            np.array([[0, 1, 2], [0, 2, 3]]),
            opacity=0.0,  # hit by the pointer's ray, not seen (a hidden node is not hit)
            side="double",
            cast_shadow=False,
            receive_shadow=False,
        )
        handle.on_drag("left", modifier=STROKE_MODIFIER)(self._on_drag)

    async def _on_drag(self, event: viser.SceneNodeDragEvent) -> None:
        """On the event loop, so that a stroke's phases arrive in order."""
        camera = event.client.camera.position
        pointer = event.start_position if event.phase == "start" else event.end_position
        ground = geometry.dragged_ground_point(camera, pointer)
        if event.phase == "start":
            self._strokes[event.client_id] = []
        points = self._strokes.get(event.client_id)
        if points is None:
            return
        if ground is not None:
            ground = geometry.clamp_to_bounds(ground, self.model.snapshot().bounds)
            if not points or math.dist(points[-1], ground) >= MIN_STEP_MM:
                points.append(ground)
        if event.phase != "end":
            if len(points) >= 2:
                self.layers.band("/stroke/live", points, LIVE_WIDTH_MM, PENDING_COLOR, z_mm=2.0)
            return
        del self._strokes[event.client_id]
        self.layers.scene.remove_by_name("/stroke/live")
        self.finish(points, event.client)

    def finish(self, points: list[tuple[float, float]], client=None) -> int:
        """Append the stroke's waypoints to the path; a stroke too short to follow is dropped
        with a notification. Returns the number of waypoints added."""
        try:
            spacing_mm, tolerance_mm = self.settings()
            waypoints = stroke_to_waypoints(
                points, spacing_mm=spacing_mm, tolerance_mm=tolerance_mm, field="stroke"
            )
        except InputError as exc:
            notify(client, "Cannot do that", str(exc), color="red")
            return 0
        return self.model.append_waypoints(waypoints)
