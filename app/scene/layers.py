"""What the 3D scene draws and how: platform, path, obstacles, pending clicks, robot and trails.

`SceneLayers(scene)` draws into a viser `SceneApi` under fixed node names (``/platform``,
``/path``, ``/obstacles``, ``/margin``, ``/edit``, ``/plan``, ``/robot``, ``/run``, ``/past``,
``/experiment``);
re-adding a name replaces its node. It is drawn to stay cheap under software WebGL: polylines
as flat band meshes, the trail as point clouds, no shadows, no floor quad. Positions come in mm
and are converted to the scene's metres only through `geometry.to_scene`.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Coroutine, Sequence
from typing import Any

import numpy as np
import shapely
import viser

from app.scene import geometry
from app.scene.geometry import OBSTACLE_HEIGHT_MM, to_scene
from app.scene.live import Trail
from app.scene.model import SceneState
from hilare_core.planner import DEFAULT_MARGIN_MM
from hilare_core.robot import EPUCK_RADIUS_MM

# Colours (RGB).
WAYPOINT_COLOR = (15, 55, 170)
FIRST_WAYPOINT_COLOR = (30, 170, 80)
PATH_COLOR = (90, 150, 240)
OBSTACLE_COLOR = (150, 120, 95)
SELECTED_COLOR = (240, 140, 30)
MARGIN_COLOR = (235, 120, 90)
TRAIL_COLOR = (220, 40, 60)  # the robot's estimate (Eq. 31), and every ideal run
TRUE_TRAIL_COLOR = (0, 150, 160)  # a disturbed run's true path
EXPERIMENT_TRAIL_COLOR = (150, 215, 220)  # the true paths of a Monte Carlo experiment, faint
RUN_PATH_COLOR = (120, 120, 130)
# Stored runs shown together, in turn: (trail, its own path drawn faintly).
PAST_RUN_COLORS = (
    ((150, 60, 200), (200, 170, 225)),
    ((0, 140, 140), (150, 205, 205)),
    ((210, 110, 0), (235, 195, 150)),
    ((60, 120, 40), (175, 205, 165)),
    ((200, 50, 120), (230, 170, 200)),
)
TARGET_COLOR = (250, 180, 0)
PENDING_COLOR = (240, 140, 30)
START_COLOR = (30, 170, 80)
GOAL_COLOR = (220, 40, 60)

# Sizes [mm].
WAYPOINT_RADIUS_MM = 8.0
LINE_Z_MM = 1.0
CELL_MM = 50.0
SECTION_MM = 250.0
TRAIL_DOT_MM = 3.5
EXPERIMENT_DOT_MM = 2.0


def yaw_wxyz(theta_rad: float) -> tuple[float, float, float, float]:
    """Quaternion (w, x, y, z) of a rotation by theta about +z."""
    return (math.cos(theta_rad / 2), 0.0, 0.0, math.sin(theta_rad / 2))


@functools.cache
def _waypoint_disc() -> tuple[np.ndarray, np.ndarray]:
    """(vertices, faces) of the 5 mm high disc that marks a waypoint (one mesh, batched)."""
    return geometry.prism_mesh(shapely.Point(0, 0).buffer(WAYPOINT_RADIUS_MM, quad_segs=4), 5.0)


class SceneLayers:
    """Draws the scene's layers; remembers only what it needs to skip redundant redraws."""

    def __init__(self, server: viser.ViserServer) -> None:
        self.server = server
        self.scene = server.scene
        # Called (on the event loop) when a waypoint is dragged.
        self.on_waypoint_drag: (
            Callable[[viser.SceneNodeDragEvent], Coroutine[Any, Any, None]] | None
        ) = None
        self._obstacle_nodes = 0
        self._start_drawn: tuple | None = None  # the start pose the arrow shows
        self.run_layer_drawn = False  # a run's trail or a past trail is in the scene

    # The platform and the editing state -----------------------------------------------------

    def draw_static(self) -> None:
        """Lights, up axis and the robot."""
        scene = self.scene
        scene.set_up_direction("+z")
        scene.world_axes.visible = False
        # Shadows and image-based lighting cost much of a frame under software WebGL, and a
        # view of a flat platform from above needs neither.
        scene.configure_default_lights(cast_shadow=False)
        scene.configure_environment_map(None)
        self._robot_nodes()

    def draw_platform(self, bounds: Sequence[float]) -> None:
        """Grid, edge, axis labels and the initial camera over the platform."""
        xmin, ymin, xmax, ymax = bounds
        h = ymax - ymin
        corners = [(xmin, ymin), (xmax, ymin), (xmax, ymax), (xmin, ymax)]
        # No floor mesh: the page is white already, and shading a quad that fills the view
        # would cost a large share of each frame under software WebGL.
        self.scene.add_frame("/platform", show_axes=False)
        for name, step, width, color in (
            ("/platform/cells", CELL_MM, 0.8, (218, 218, 214)),
            ("/platform/sections", SECTION_MM, 1.6, (160, 160, 160)),
        ):
            vertices, faces = geometry.bands_mesh(geometry.grid_segments(bounds, step), width)
            self.scene.add_mesh_simple(
                name, vertices, faces, color=color, cast_shadow=False, receive_shadow=False
            )
        self.band("/platform/edge", corners, 5.0, (90, 90, 90), closed=True, z_mm=0.2)
        for name, text, (x, y) in (
            ("/labels/origin", "0", (xmin, ymin)),
            ("/labels/x", f"x {xmax:g} mm", (xmax, ymin)),
            ("/labels/y", f"y {ymax:g} mm", (xmin, ymax)),
        ):
            self.scene.add_label(name, text, position=to_scene((x, y)), font_screen_scale=0.7)
        camera = self.server.initial_camera
        camera.look_at = to_scene([(xmin + xmax) / 2, ymin + 0.47 * h])
        camera.position = to_scene([(xmin + xmax) / 2, ymin + 0.02 * h], 0.8 * h)
        camera.up = (0.0, 0.0, 1.0)

    def draw_path(self, state: SceneState, idle: bool) -> None:
        """Path bands, waypoint discs and the start arrow; when no run is playing (`idle`) the
        robot goes back to the start and an old run's trail is cleared."""
        scene = self.scene
        points = np.array(state.waypoints, dtype=np.float64).reshape(-1, 2)
        if len(points) >= 2:
            self.band("/path/segments", points, 3.0, PATH_COLOR)
        else:
            scene.remove_by_name("/path/segments")
        if len(points):
            colors = np.tile(np.array(WAYPOINT_COLOR, dtype=np.uint8), (len(points), 1))
            colors[0] = FIRST_WAYPOINT_COLOR
            handles = scene.add_batched_meshes_simple(
                "/path/waypoints",
                *_waypoint_disc(),
                batched_wxyzs=np.tile([1.0, 0.0, 0.0, 0.0], (len(points), 1)),
                batched_positions=to_scene(points),
                batched_colors=colors,
                side="double",
                cast_shadow=False,
                receive_shadow=False,
            )
            if self.on_waypoint_drag is not None:
                handles.on_drag("left")(self.on_waypoint_drag)
        else:
            scene.remove_by_name("/path/waypoints")
        pose = state.shown_start_pose()
        moved = pose != self._start_drawn
        if moved:  # most edits leave the start: spare the client a redraw
            self._start_drawn = pose
            if pose is None:
                scene.remove_by_name("/path/start")
            else:
                x, y, theta = pose
                tip = (x + 60 * math.cos(theta), y + 60 * math.sin(theta))
                scene.add_arrows(
                    "/path/start",
                    to_scene([[(x, y), tip]], 8.0),
                    colors=START_COLOR,
                    shaft_radius=0.003,
                    head_radius=0.009,
                    head_length=0.018,
                )
        if idle and pose is not None and (moved or self.run_layer_drawn):
            self.place_robot(*pose)  # back to the start, ready for the next run
        if idle and self.run_layer_drawn:
            # The trail of a run on another path would only confuse: an edit clears it.
            self.clear_run_layers()

    def draw_obstacles(self, state: SceneState) -> None:
        """Extruded obstacles and the margin the robot's centre keeps from them."""
        scene = self.scene
        footprints = state.obstacle_map.geometries
        for i, footprint in enumerate(footprints):
            vertices, faces = geometry.prism_mesh(footprint, OBSTACLE_HEIGHT_MM)
            scene.add_mesh_simple(
                f"/obstacles/{i}",
                vertices,
                faces,
                color=SELECTED_COLOR if state.selected == i else OBSTACLE_COLOR,
                side="double",
                flat_shading=True,
            )
        for i in range(len(footprints), self._obstacle_nodes):
            scene.remove_by_name(f"/obstacles/{i}")
        self._obstacle_nodes = len(footprints)
        if len(footprints):
            margin = state.obstacle_map.inflated(EPUCK_RADIUS_MM, DEFAULT_MARGIN_MM)
            vertices, faces = geometry.triangulate(margin)
            scene.add_mesh_simple(
                "/margin/fill",
                to_scene(vertices, 0.3),
                faces,
                color=MARGIN_COLOR,
                opacity=0.18,
                side="double",
                cast_shadow=False,
                receive_shadow=False,
            )
        else:
            scene.remove_by_name("/margin")

    def color_obstacles(self, state: SceneState) -> None:
        """Recolour the obstacles for a new selection."""
        for i in range(len(state.obstacle_map.obstacles)):
            handle = self.scene.get_handle_by_name(f"/obstacles/{i}")
            if isinstance(handle, viser.MeshHandle):
                handle.color = SELECTED_COLOR if state.selected == i else OBSTACLE_COLOR

    def draw_pending(self, state: SceneState) -> None:
        """The clicks of an unfinished action, and the Plan mode's start and goal."""
        scene = self.scene
        pending = np.array(state.pending, dtype=np.float64).reshape(-1, 2)
        if len(pending):
            scene.add_point_cloud(
                "/edit/pending",
                to_scene(pending, 2.0),
                colors=PENDING_COLOR,
                point_size=0.012,
                point_shape="circle",
            )
        else:
            scene.remove_by_name("/edit/pending")
        if len(pending) >= 2:
            self.band("/edit/pending_lines", pending, 2.5, PENDING_COLOR, z_mm=1.5)
        else:
            scene.remove_by_name("/edit/pending_lines")
        for name, point, color in (
            ("/plan/start", state.plan_start, START_COLOR),
            ("/plan/goal", state.plan_goal, GOAL_COLOR),
        ):
            if point is None or state.mode != "plan":
                scene.remove_by_name(name)
            else:
                scene.add_cylinder(
                    name, radius=0.012, height=0.03, color=color, position=to_scene(point, 15.0)
                )

    def band(
        self, name: str, points_mm, width_mm: float, color, closed: bool = False, z_mm=LINE_Z_MM
    ) -> None:
        """A polyline drawn as a flat band (`geometry.ribbon_mesh`), cheap to render."""
        vertices, faces = geometry.ribbon_mesh(points_mm, width_mm, z_mm, closed)
        self.scene.add_mesh_simple(
            name,
            vertices,
            faces,
            color=color,
            side="double",
            material="toon3",
            cast_shadow=False,
            receive_shadow=False,
        )

    # The robot and the run layers -----------------------------------------------------------

    def _robot_nodes(self) -> None:
        """The e-puck: its body, two wheels, a heading marker; its frame is /robot."""
        scene = self.scene
        scene.add_frame("/robot", show_axes=False)
        body_v, body_f = geometry.prism_mesh(shapely.Point(0, 0).buffer(EPUCK_RADIUS_MM), 48.0)
        scene.add_mesh_simple(
            "/robot/body", body_v, body_f, color=(70, 150, 100), position=to_scene((0, 0), 2.0)
        )
        wheel_wxyz = (math.cos(math.pi / 4), math.sin(math.pi / 4), 0.0, 0.0)
        for side, y in (("left", 31.0), ("right", -31.0)):
            scene.add_cylinder(
                f"/robot/wheel_{side}",
                radius=0.02,
                height=0.008,
                color=(40, 40, 40),
                wxyz=wheel_wxyz,
                position=to_scene((0.0, y), 20.0),
            )
        scene.add_box(
            "/robot/heading",
            color=(230, 60, 40),
            dimensions=(0.026, 0.01, 0.006),
            position=to_scene((20.0, 0.0), 53.0),
        )

    def place_robot(self, x_mm: float, y_mm: float, theta_rad: float) -> None:
        """Move the robot's frame to (x, y) facing theta."""
        robot = self.scene.get_handle_by_name("/robot")
        if robot is not None:
            robot.position = to_scene((x_mm, y_mm))
            robot.wxyz = yaw_wxyz(theta_rad)

    def start_run_layer(self, waypoints: list, d_t_mm: float, own_path: bool) -> None:
        """A run started: a fresh trail, the target marker with its d_T circle, and the run's
        path unless it is the one drawn (`own_path`)."""
        self.clear_run_layers()
        self.run_layer_drawn = True
        if not own_path:  # a REST run: show what it tracks
            self.band("/run/path", waypoints, 3.0, RUN_PATH_COLOR, z_mm=0.5)
        self.scene.add_frame("/run/target", show_axes=False)
        self.scene.add_icosphere(
            "/run/target/marker", radius=0.006, color=TARGET_COLOR, position=(0, 0, 0.006)
        )
        self.band(
            "/run/target/d_t",
            geometry.circle_points((0, 0), d_t_mm),
            2.5,
            TARGET_COLOR,
            closed=True,
            z_mm=1.5,
        )

    def move_target(self, xy_mm: Sequence[float]) -> None:
        """Put the target marker on a waypoint."""
        target = self.scene.get_handle_by_name("/run/target")
        if target is not None:
            target.position = to_scene(xy_mm)

    def draw_trail_chunks(
        self,
        chunks: list[tuple[int, np.ndarray]],
        name: str = "/run/trail",
        color: tuple[int, int, int] = TRAIL_COLOR,
    ) -> None:
        """Trail chunks as point clouds: under software WebGL a fat line costs per segment on
        every frame, a point cloud next to nothing once drawn; only the newest chunk is
        re-sent, and in place (`handle.points`): re-adding the node makes the client compile
        and link a new shader program, which costs SwiftShader frames. `name`: the trail's
        node (``/run/trail`` the estimate, ``/run/true_trail`` a disturbed run's true path)."""
        for index, points in chunks:
            node = f"{name}/{index}"
            handle = self.scene.get_handle_by_name(node)
            if isinstance(handle, viser.PointCloudHandle):
                handle.points = to_scene(points, LINE_Z_MM * 1.5)
                continue
            self.scene.add_point_cloud(
                node,
                to_scene(points, LINE_Z_MM * 1.5),
                colors=color,
                point_size=TRAIL_DOT_MM / geometry.MM_PER_M,
                point_shape="circle",
            )

    def draw_past_run(
        self, key: str, waypoints_mm, positions_mm: np.ndarray, colors: tuple
    ) -> None:
        """A stored run under /past/{key}: its own path, faint, and its trail, (n, 2) positions
        [mm] thinned like a live one; `colors`: (trail, path), one of PAST_RUN_COLORS."""
        trail_color, path_color = colors
        self.band(f"/past/{key}/path", waypoints_mm, 2.0, path_color, z_mm=0.4)
        trail = Trail()
        trail.extend(positions_mm)
        self.scene.add_point_cloud(
            f"/past/{key}/trail",
            to_scene(trail.points(), LINE_Z_MM * 1.2),
            colors=trail_color,
            point_size=TRAIL_DOT_MM / geometry.MM_PER_M,
            point_shape="circle",
        )

    def draw_experiment_trails(self, trails: Sequence[np.ndarray]) -> None:
        """The true paths of an experiment's runs, (n_i, 2) positions [mm] each (already
        thinned), faint and under the live trails, as one point cloud."""
        points = np.concatenate([np.reshape(t, (-1, 2)) for t in trails] or [np.zeros((0, 2))])
        if not len(points):
            self.scene.remove_by_name("/experiment")
            return
        self.scene.add_point_cloud(
            "/experiment/trails",
            to_scene(points, LINE_Z_MM * 1.1),
            colors=EXPERIMENT_TRAIL_COLOR,
            point_size=EXPERIMENT_DOT_MM / geometry.MM_PER_M,
            point_shape="circle",
        )
        self.run_layer_drawn = True

    def clear_past_runs(self) -> None:
        self.scene.remove_by_name("/past")

    def clear_run_layers(self) -> None:
        """Remove the live run's layer and an experiment's trails (stored runs shown stay: they
        carry their own path)."""
        self.run_layer_drawn = False
        self.scene.remove_by_name("/run")
        self.scene.remove_by_name("/experiment")
