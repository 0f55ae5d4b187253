"""A comparison's robots in the 3D scene: one e-puck and one trail per controller, each in its
own colour, replayed in step from the rows' recorded 1 ms traces.

Nodes: ``/compare/robots/<law>`` (a frame: body, heading marker) and
``/compare/trails/<law>/<chunk>`` (point clouds, thinned by `live.Trail`). Positions are the
true pose (what a camera over the platform sees; the estimate in ideal runs).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import shapely
import viser

from app.scene import geometry
from app.scene.geometry import to_scene
from app.scene.layers import LINE_Z_MM, TRAIL_DOT_MM, yaw_wxyz
from app.scene.live import Trail
from hilare_core.results import TRACE_COLUMNS, SimulationResult
from hilare_core.robot import EPUCK_RADIUS_MM

FRAME_HZ = 30.0  # replay frames per second of wall time
# One colour per law, in the order they are compared (colour-blind safe, Okabe-Ito).
COLORS: tuple[tuple[int, int, int], ...] = (
    (213, 94, 0),
    (0, 114, 178),
    (0, 158, 115),
    (204, 121, 167),
    (230, 159, 0),
    (86, 180, 233),
)
_POSE = [TRACE_COLUMNS.index(c) for c in ("true_x_mm", "true_y_mm", "true_theta_rad")]


def color_hex(color: Sequence[int]) -> str:
    return "#{:02x}{:02x}{:02x}".format(*color)


@dataclass(frozen=True)
class Replay:
    """The frames of a set of runs played in step at `speed` × real time, FRAME_HZ frames a
    second: frame k shows every run at simulated time k × speed / FRAME_HZ (a finished run
    stays at its end)."""

    names: tuple[str, ...]
    poses: tuple[np.ndarray, ...]  # per run, (ticks, 3) true x [mm], y [mm], θ [rad]
    dt_s: float
    speed: float

    @classmethod
    def of(cls, runs: Sequence[tuple[str, SimulationResult]], speed: float) -> Replay:
        return cls(
            names=tuple(name for name, _ in runs),
            poses=tuple(run.trace[:, _POSE] for _, run in runs),
            dt_s=runs[0][1].robot.dt_s,
            speed=speed,
        )

    @property
    def n_frames(self) -> int:
        """Frames until the longest run has ended (its last tick is the last frame)."""
        longest = max(len(p) for p in self.poses)
        return int(np.ceil((longest - 1) * self.dt_s * FRAME_HZ / self.speed)) + 1

    def tick_of(self, frame: int, run: int) -> int:
        """The trace row run `run` shows at `frame`."""
        tick = int(round(frame * self.speed / FRAME_HZ / self.dt_s))
        return min(tick, len(self.poses[run]) - 1)


class ComparisonLayer:
    """Draws and moves a comparison's robots and trails."""

    def __init__(self, server: viser.ViserServer) -> None:
        self.scene = server.scene
        self._trails: dict[str, Trail] = {}
        self._colors: dict[str, tuple[int, int, int]] = {}

    @property
    def drawn(self) -> bool:
        return bool(self._trails)

    def start(self, names: Sequence[str]) -> None:
        """Fresh robots (at the origin until placed) and empty trails for these laws; the run
        robot hides meanwhile."""
        self.clear()
        self._show_run_robot(False)
        body_v, body_f = geometry.prism_mesh(shapely.Point(0, 0).buffer(EPUCK_RADIUS_MM), 48.0)
        for index, name in enumerate(names):
            color = self._colors[name] = COLORS[index % len(COLORS)]
            self._trails[name] = Trail()
            frame = f"/compare/robots/{name}"
            self.scene.add_frame(frame, show_axes=False)
            self.scene.add_mesh_simple(
                f"{frame}/body", body_v, body_f, color=color, position=to_scene((0, 0), 2.0)
            )
            self.scene.add_box(
                f"{frame}/heading",
                color=(40, 40, 40),
                dimensions=(0.026, 0.01, 0.006),
                position=to_scene((20.0, 0.0), 53.0),
            )

    def show(self, replay: Replay, frame: int, previous: int | None = None) -> None:
        """Put every robot where it is at `frame`, and extend its trail with the positions
        passed since frame `previous` (all from the start when None)."""
        for run, name in enumerate(replay.names):
            tick = replay.tick_of(frame, run)
            start = 0 if previous is None else replay.tick_of(previous, run)
            x, y, theta = replay.poses[run][tick]
            robot = self.scene.get_handle_by_name(f"/compare/robots/{name}")
            if robot is not None:
                robot.position = to_scene((x, y))
                robot.wxyz = yaw_wxyz(theta)
            trail = self._trails[name]
            trail.extend(replay.poses[run][start : tick + 1, :2])
            for chunk, points in trail.take_dirty():
                node = f"/compare/trails/{name}/{chunk}"
                handle = self.scene.get_handle_by_name(node)
                if isinstance(handle, viser.PointCloudHandle):
                    handle.points = to_scene(points, LINE_Z_MM * 1.6)
                    continue
                self.scene.add_point_cloud(
                    node,
                    to_scene(points, LINE_Z_MM * 1.6),
                    colors=self._colors[name],
                    point_size=TRAIL_DOT_MM / geometry.MM_PER_M,
                    point_shape="circle",
                )

    def clear(self) -> None:
        """Remove the robots and trails; the run robot shows again."""
        self._trails.clear()
        self._colors.clear()
        self.scene.remove_by_name("/compare")
        self._show_run_robot(True)

    def _show_run_robot(self, visible: bool) -> None:
        robot = self.scene.get_handle_by_name("/robot")
        if robot is not None:
            robot.visible = visible
