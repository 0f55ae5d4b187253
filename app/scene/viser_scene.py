"""Everything viser: the 3D scene, the control panel, pointer callbacks and the pose publisher.

`ViserScene(model, runs, tuner)` starts a `viser.ViserServer` on 127.0.0.1 (browsers reach it
only through the FastAPI relay, `app.scene.relay`), draws the `SceneModel` and redraws the parts
that change, turns clicks and drags into model edits, follows the realtime runs of the
`RunManager` and the jobs of the `TuneManager`: a publisher thread moves the robot at most
`publish_hz` times a second inside `server.atomic()` and refreshes plots and metrics at
`PLOT_HZ`. The scene is drawn to stay cheap under software WebGL (polylines as flat meshes, the
trail as point clouds, no shadows, no floor quad). Every GUI handle is global, so
all open tabs show and edit the same state. The scene is in metres; positions are converted
from the model's mm only here, through `geometry.to_scene` / `geometry.to_mm`.
"""

from __future__ import annotations

import contextlib
import functools
import io
import logging
import math
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import asdict

import numpy as np
import shapely
import viser
import viser.uplot

from app.errors import Conflict, NotFound, QueueFull
from app.jobs import ACTIVE_STATUSES, FINAL_STATUSES, JobEvent
from app.runs import MAX_SPEED, MIN_SPEED, RunEvent, RunManager
from app.scene import geometry
from app.scene.geometry import OBSTACLE_HEIGHT_MM, to_scene
from app.scene.live import Trail
from app.scene.model import EDIT, MODE, MODES, OBSTACLES, PATH, SceneModel, SceneState
from app.tuning_jobs import TuneManager
from hilare_core.controller import ControllerParams
from hilare_core.errors import InputError
from hilare_core.maps import EPUCK_RADIUS_MM
from hilare_core.planner import DEFAULT_MARGIN_MM
from hilare_core.presets import preset_names

logger = logging.getLogger(__name__)

PLOT_HZ = 8.0
TRAIL_HZ = 15.0
PANEL_WIDTH_PX = 290
SPEED_MAX_GUI = 50
DEFAULT_SPEED = 10
DEFAULT_TUNE_EVALUATIONS = 400
TUNE_PARTICLES = 20
RUNS_LISTED = 20
# Gains and limits shown in the panel, with their labels.
GAIN_FIELDS = {
    "k1": "k1 [1/s]",
    "k2": "k2 [1/mm²]",
    "k3": "k3 [1/mm]",
    "v_r_mm_s": "v_r [mm/s]",
    "v_max_mm_s": "v_max [mm/s]",
    "omega_max_rad_s": "ω_max [rad/s]",
    "d_t_mm": "d_T [mm]",
}

# Colours (RGB).
WAYPOINT_COLOR = (15, 55, 170)
FIRST_WAYPOINT_COLOR = (30, 170, 80)
PATH_COLOR = (90, 150, 240)
OBSTACLE_COLOR = (150, 120, 95)
SELECTED_COLOR = (240, 140, 30)
MARGIN_COLOR = (235, 120, 90)
TRAIL_COLOR = (220, 40, 60)
RUN_PATH_COLOR = (120, 120, 130)
PAST_TRAIL_COLOR = (150, 60, 200)
TARGET_COLOR = (250, 180, 0)
PENDING_COLOR = (240, 140, 30)
START_COLOR = (30, 170, 80)
GOAL_COLOR = (220, 40, 60)

# Sizes [mm].
BODY_RADIUS_MM = 35.0
WAYPOINT_RADIUS_MM = 8.0
LINE_Z_MM = 1.0
CELL_MM = 50.0
SECTION_MM = 250.0
TRAIL_DOT_MM = 3.5


@contextlib.contextmanager
def _quiet() -> Iterator[None]:
    """Hide viser's own banner (it advertises its private port) and its stop message."""
    with contextlib.redirect_stdout(io.StringIO()):
        yield


def _yaw_wxyz(theta_rad: float) -> tuple[float, float, float, float]:
    """Quaternion (w, x, y, z) of a rotation by theta about +z."""
    return (math.cos(theta_rad / 2), 0.0, 0.0, math.sin(theta_rad / 2))


def _plot_data(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """uPlot data of at least 2 points: an empty series becomes a flat placeholder (an empty
    chart loses its x scale for good), a single point is doubled."""
    if len(x) == 0:
        return np.array([0.0, 1.0]), np.zeros(2)
    return (np.repeat(x, 2), np.repeat(y, 2)) if len(x) == 1 else (x, y)


@functools.cache
def _waypoint_disc() -> tuple[np.ndarray, np.ndarray]:
    """(vertices, faces) of the 5 mm high disc that marks a waypoint (one mesh, batched)."""
    return geometry.prism_mesh(shapely.Point(0, 0).buffer(WAYPOINT_RADIUS_MM, quad_segs=4), 5.0)


def _fmt(value: float | None, unit: str, digits: int = 2) -> str:
    return "–" if value is None else f"{value:.{digits}f} {unit}"


class ViserScene:
    """The viser server, its scene and panel, bound to a SceneModel, a RunManager and a
    TuneManager."""

    def __init__(
        self,
        model: SceneModel,
        runs: RunManager,
        tuner: TuneManager,
        *,
        port: int = 0,
        publish_hz: float = 60.0,
    ) -> None:
        self.model = model
        self.runs = runs
        self.tuner = tuner
        self._requested_port = port
        self._frame_s = 1.0 / min(publish_hz, 60.0)
        self._stop = threading.Event()
        self._wake = threading.Event()  # a pose or status of the followed run has arrived
        self._publisher: threading.Thread | None = None
        self._tune_lock = threading.Lock()
        self._tune_job: str | None = None  # the tuning job the Tune tab shows
        self._front: list[dict] = []
        self._runs_dirty = threading.Event()
        self._shown_run: str | None = None  # the run the downloads and metrics refer to
        self._run_labels: dict[str, str] = {}
        self._obstacle_nodes = 0
        self._target_index: int | None = None
        self._start_drawn: tuple | None = None  # the start pose the arrow shows
        self._run_layer_drawn = False  # a run's trail or a past trail is in the scene
        self.server: viser.ViserServer | None = None

    # Lifecycle ------------------------------------------------------------------------------

    def start(self) -> None:
        """Start viser on 127.0.0.1, build scene and panel, follow the runs."""
        with _quiet():
            self.server = viser.ViserServer(
                host="127.0.0.1", port=self._requested_port, verbose=False
            )
        port = self.server.get_port()
        if self._requested_port and port != self._requested_port:
            with _quiet():
                self.server.stop()
            raise RuntimeError(
                f"viser could not bind 127.0.0.1:{self._requested_port} (it moved to {port})"
            )
        self.server.gui.configure_theme(
            control_width="medium", show_logo=False, show_share_button=False
        )
        self.server.gui.set_panel_label("Hilare")
        self.server.gui.main_panel.dock_right()
        self.server.gui.main_panel.set_width(PANEL_WIDTH_PX)
        self._build_panel()
        self._draw_static()
        self.server.scene.on_click()(self._on_scene_click)
        with self.model.lock:
            self.model.subscribe(self._on_model_change)
            self._on_model_change(frozenset({PATH, OBSTACLES, EDIT, MODE}))
        self.runs.subscribe(self._on_run_event)
        self.tuner.subscribe(self._on_tune_event)
        self._runs_dirty.set()
        self._publisher = threading.Thread(target=self._publish, name="hilare-scene", daemon=True)
        self._publisher.start()

    def stop(self) -> None:
        """Stop following runs and tuning jobs, end the publisher, stop viser."""
        self.runs.unsubscribe(self._on_run_event)
        self.tuner.unsubscribe(self._on_tune_event)
        self._stop.set()
        self._wake.set()
        if self._publisher is not None:
            self._publisher.join()
        if self.server is not None:
            with _quiet():
                self.server.stop()

    @property
    def port(self) -> int:
        """The port viser listens on (127.0.0.1 only)."""
        assert self.server is not None
        return self.server.get_port()

    # Drawing the editing state --------------------------------------------------------------

    def _draw_static(self) -> None:
        scene = self.server.scene
        scene.set_up_direction("+z")
        scene.world_axes.visible = False
        # Shadows and image-based lighting cost much of a frame under software WebGL, and a
        # view of a flat platform from above needs neither.
        scene.configure_default_lights(cast_shadow=False)
        scene.configure_environment_map(None)
        self._robot_nodes()

    def _draw_platform(self, state: SceneState) -> None:
        xmin, ymin, xmax, ymax = state.bounds
        h = ymax - ymin
        corners = [(xmin, ymin), (xmax, ymin), (xmax, ymax), (xmin, ymax)]
        # No floor mesh: the page is white already, and shading a quad that fills the view
        # would cost a large share of each frame under software WebGL.
        self.server.scene.add_frame("/platform", show_axes=False)
        for name, step, width, color in (
            ("/platform/cells", CELL_MM, 0.8, (218, 218, 214)),
            ("/platform/sections", SECTION_MM, 1.6, (160, 160, 160)),
        ):
            vertices, faces = geometry.bands_mesh(geometry.grid_segments(state.bounds, step), width)
            self.server.scene.add_mesh_simple(
                name, vertices, faces, color=color, cast_shadow=False, receive_shadow=False
            )
        self._band("/platform/edge", corners, 5.0, (90, 90, 90), closed=True, z_mm=0.2)
        for name, text, (x, y) in (
            ("/labels/origin", "0", (xmin, ymin)),
            ("/labels/x", f"x {xmax:g} mm", (xmax, ymin)),
            ("/labels/y", f"y {ymax:g} mm", (xmin, ymax)),
        ):
            self.server.scene.add_label(
                name, text, position=to_scene((x, y)), font_screen_scale=0.7
            )
        camera = self.server.initial_camera
        camera.look_at = to_scene([(xmin + xmax) / 2, ymin + 0.47 * h])
        camera.position = to_scene([(xmin + xmax) / 2, ymin + 0.02 * h], 0.8 * h)
        camera.up = (0.0, 0.0, 1.0)

    def _on_model_change(self, changed: frozenset) -> None:
        """Redraw what changed (called with the model lock held)."""
        state = self.model.snapshot()
        if OBSTACLES in changed:
            self._draw_platform(state)
            self._draw_obstacles(state)
        elif EDIT in changed:
            self._color_obstacles(state)
        if PATH in changed:
            self._draw_path(state)
        if EDIT in changed or MODE in changed:
            self._draw_pending(state)
            self._update_mode_panel(state)

    def _draw_path(self, state: SceneState) -> None:
        scene = self.server.scene
        points = np.array(state.waypoints, dtype=np.float64).reshape(-1, 2)
        if len(points) >= 2:
            self._band("/path/segments", points, 3.0, PATH_COLOR)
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
            handles.on_drag("left")(self._on_waypoint_drag)
        else:
            scene.remove_by_name("/path/waypoints")
        pose = state.shown_start_pose()
        idle = self.model.playback.status not in ACTIVE_STATUSES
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
        if idle and pose is not None and (moved or self._run_layer_drawn):
            self._place_robot(*pose)  # back to the start, ready for the next run
        if idle and self._run_layer_drawn:
            # The trail of a run on another path would only confuse: an edit clears it.
            self._run_layer_drawn = False
            scene.remove_by_name("/run")
            scene.remove_by_name("/past")

    def _draw_obstacles(self, state: SceneState) -> None:
        scene = self.server.scene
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

    def _band(
        self, name: str, points_mm, width_mm: float, color, closed: bool = False, z_mm=LINE_Z_MM
    ) -> None:
        """A polyline drawn as a flat band (`geometry.ribbon_mesh`), cheap to render."""
        vertices, faces = geometry.ribbon_mesh(points_mm, width_mm, z_mm, closed)
        self.server.scene.add_mesh_simple(
            name,
            vertices,
            faces,
            color=color,
            side="double",
            material="toon3",
            cast_shadow=False,
            receive_shadow=False,
        )

    def _color_obstacles(self, state: SceneState) -> None:
        for i in range(len(state.obstacle_map.obstacles)):
            handle = self.server.scene.get_handle_by_name(f"/obstacles/{i}")
            if handle is not None:
                handle.color = SELECTED_COLOR if state.selected == i else OBSTACLE_COLOR

    def _draw_pending(self, state: SceneState) -> None:
        scene = self.server.scene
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
            self._band("/edit/pending_lines", pending, 2.5, PENDING_COLOR, z_mm=1.5)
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

    # The robot and the run layer ------------------------------------------------------------

    def _robot_nodes(self) -> None:
        """The e-puck: 70 mm body, two wheels, a heading marker; its frame is /robot."""
        scene = self.server.scene
        scene.add_frame("/robot", show_axes=False)
        body_v, body_f = geometry.prism_mesh(shapely.Point(0, 0).buffer(BODY_RADIUS_MM), 48.0)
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

    def _place_robot(self, x_mm: float, y_mm: float, theta_rad: float) -> None:
        robot = self.server.scene.get_handle_by_name("/robot")
        if robot is not None:
            robot.position = to_scene((x_mm, y_mm))
            robot.wxyz = _yaw_wxyz(theta_rad)

    def _start_run_layer(self, record: dict) -> None:
        """A run started: its path, a fresh trail, the target marker."""
        scene = self.server.scene
        scene.remove_by_name("/run")
        scene.remove_by_name("/past")
        self._run_layer_drawn = True
        if [list(p) for p in self.model.snapshot().waypoints] != record["waypoints"]:
            # A path other than the one drawn (a REST run): show what it tracks.
            self._band("/run/path", record["waypoints"], 3.0, RUN_PATH_COLOR, z_mm=0.5)
        d_t = record["params"]["d_t_mm"]
        scene.add_frame("/run/target", show_axes=False)
        scene.add_icosphere(
            "/run/target/marker", radius=0.006, color=TARGET_COLOR, position=(0, 0, 0.006)
        )
        self._band(
            "/run/target/d_t",
            geometry.circle_points((0, 0), d_t),
            2.5,
            TARGET_COLOR,
            closed=True,
            z_mm=1.5,
        )

    def _draw_trail_chunks(self, chunks: list[tuple[int, np.ndarray]]) -> None:
        """Trail chunks as point clouds: under software WebGL a fat line costs per segment on
        every frame, a point cloud next to nothing once drawn; only the newest chunk is
        re-sent, and in place (`handle.points`): re-adding the node makes the client compile
        and link a new shader program, which costs SwiftShader frames."""
        for index, points in chunks:
            name = f"/run/trail/{index}"
            handle = self.server.scene.get_handle_by_name(name)
            if isinstance(handle, viser.PointCloudHandle):
                handle.points = to_scene(points, LINE_Z_MM * 1.5)
                continue
            self.server.scene.add_point_cloud(
                name,
                to_scene(points, LINE_Z_MM * 1.5),
                colors=TRAIL_COLOR,
                point_size=TRAIL_DOT_MM / geometry.MM_PER_M,
                point_shape="circle",
            )

    # The panel ------------------------------------------------------------------------------

    def _build_panel(self) -> None:
        gui = self.server.gui
        tabs = gui.add_tab_group()
        with tabs.add_tab("Path"):
            self._build_path_tab(gui)
        with tabs.add_tab("Run"):
            self._build_run_tab(gui)
        with tabs.add_tab("Gains"):
            self._build_gains_tab(gui)
        with tabs.add_tab("Tune"):
            self._build_tune_tab(gui)
        with tabs.add_tab("Runs"):
            self._build_runs_tab(gui)

    def _build_path_tab(self, gui: viser.GuiApi) -> None:
        self.preset = gui.add_dropdown("Preset", preset_names(), initial_value="so")
        self._button(gui, "Load preset", lambda e: self.model.load_preset(self.preset.value))
        self._actions(gui, "Mode", {m.capitalize(): self._mode_setter(m) for m in MODES})
        self.hint = gui.add_markdown("")
        with gui.add_folder("Waypoints") as self.waypoint_folder:
            self._actions(
                gui,
                "Edit",
                {
                    "Undo": lambda e: self.model.undo(),
                    "Clear": lambda e: self.model.clear_waypoints(),
                    "Close loop": lambda e: self.model.close_loop(),
                },
            )
            self._button(gui, "Set start pose", lambda e: self.model.begin_start_pose())
            upload = gui.add_upload_button(
                "Upload waypoints (JSON/CSV)",
                icon=viser.Icon.UPLOAD,
                mime_type=".json,.csv,application/json,text/csv",
            )
            upload.on_upload(self._on_upload)
        with gui.add_folder("Obstacles", visible=False) as self.obstacle_folder:
            self._actions(
                gui,
                "Shape",
                {
                    "Box": lambda e: self.model.set_obstacle_shape("box"),
                    "Polygon": lambda e: self.model.set_obstacle_shape("polygon"),
                },
            )
            self._actions(
                gui,
                "Edit",
                {
                    "Finish polygon": lambda e: self.model.finish_polygon(),
                    "Delete": lambda e: self.model.delete_selected(),
                    "Undo": lambda e: self.model.undo(),
                },
            )
        with gui.add_folder("Plan", visible=False) as self.plan_folder:
            self.samples = gui.add_number("PRM samples", 1000, min=10, max=50_000, step=10)
            self._button(gui, "Plan", self._on_plan, icon=viser.Icon.ROUTE_2)

    def _mode_setter(self, mode: str) -> Callable:
        return lambda event: self.model.set_mode(mode)

    def _build_run_tab(self, gui: viser.GuiApi) -> None:
        self.speed = gui.add_slider(
            "Speed [×]",
            min=int(MIN_SPEED),
            max=min(SPEED_MAX_GUI, int(MAX_SPEED)),
            step=1,
            initial_value=DEFAULT_SPEED,
        )
        self.run_button = self._button(gui, "Run", self._on_run, icon=viser.Icon.PLAYER_PLAY)
        self.pause_button = self._button(
            gui, "Pause", self._on_pause, icon=viser.Icon.PLAYER_PAUSE, disabled=True
        )
        self.stop_button = self._button(
            gui, "Stop", self._on_stop, icon=viser.Icon.PLAYER_STOP, disabled=True
        )
        self.metrics = gui.add_markdown("No run yet: draw or load a path, then press **Run**.")
        series = (
            viser.uplot.Series(label="t [s]"),
            viser.uplot.Series(label="", stroke="#dc283c", width=1.5),
        )
        common = dict(scales={"x": {"time": False}}, aspect=2.0, legend={"show": False})
        empty = _plot_data(np.zeros(0), np.zeros(0))
        self.cte_plot = gui.add_uplot(empty, series, title="Cross-track error [mm]", **common)
        self.velocity_plot = gui.add_uplot(
            empty,
            (series[0], viser.uplot.Series(label="", stroke="#2864dc", width=1.5)),
            title="Linear velocity error [mm/s]",
            **common,
        )
        self.download = self._actions(
            gui,
            "Download",
            {
                "CSV": lambda e: self._download(e, "csv"),
                "JSON": lambda e: self._download(e, "json"),
            },
        )
        self.download.visible = False

    def _build_gains_tab(self, gui: viser.GuiApi) -> None:
        defaults = ControllerParams()
        self.gains = {
            name: gui.add_number(
                label, getattr(defaults, name), step=0.0001 if name[0] == "k" else 0.1
            )
            for name, label in GAIN_FIELDS.items()
        }
        self._button(gui, "Reset to the paper's", lambda e: self._set_gains(asdict(defaults)))

    def _build_tune_tab(self, gui: viser.GuiApi) -> None:
        self.evaluations = gui.add_number(
            "Evaluations",
            DEFAULT_TUNE_EVALUATIONS,
            min=TUNE_PARTICLES,
            max=20_000,
            step=TUNE_PARTICLES,
        )
        self.tune_button = self._button(gui, "Tune", self._on_tune, icon=viser.Icon.CHART_DOTS)
        self.cancel_tune_button = self._button(
            gui, "Cancel tuning", self._on_cancel_tune, disabled=True
        )
        self.tune_progress = gui.add_progress_bar(0.0)
        self.tune_status = gui.add_markdown("Tunes k1, k2, k3, v_max, ω_max on the current path.")
        self.front_plot = gui.add_uplot(
            _plot_data(np.zeros(0), np.zeros(0)),
            (
                viser.uplot.Series(label="cross-track [mm]"),
                viser.uplot.Series(
                    label="velocity err [mm/s]",
                    stroke="#8c3cc8",
                    width=1,
                    points={"show": True, "size": 6},
                ),
            ),
            title="Pareto front: velocity vs cross-track error",
            scales={"x": {"time": False}},
            aspect=1.4,
            legend={"show": False},
        )
        self.front_choice = gui.add_dropdown("Front point", ["–"], disabled=True)
        self.use_point_button = self._button(
            gui, "Use these gains", self._on_use_point, disabled=True
        )

    def _build_runs_tab(self, gui: viser.GuiApi) -> None:
        self.runs_choice = gui.add_dropdown("Past run", ["–"])
        self._button(gui, "Show its trail", self._on_show_past, icon=viser.Icon.EYE)
        self._button(gui, "Hide trail", lambda e: self.server.scene.remove_by_name("/past"))
        self._button(gui, "Refresh", lambda e: self._runs_dirty.set(), icon=viser.Icon.REFRESH)
        gui.add_markdown("[All runs, logs and the REST API](/runs) · [API docs](/docs)")

    def _actions(
        self, gui: viser.GuiApi, label: str, actions: dict[str, Callable]
    ) -> viser.GuiButtonGroupHandle:
        """A row of buttons; each runs its action (guarded) when pressed."""
        group = gui.add_button_group(label, list(actions))
        group.on_click(lambda event: self._guard(event, lambda: actions[event.target.value](event)))
        return group

    def _button(
        self, gui: viser.GuiApi, label: str, action: Callable, *, disabled: bool = False, icon=None
    ) -> viser.GuiButtonHandle:
        button = gui.add_button(label, disabled=disabled, icon=icon)
        button.on_click(lambda event: self._guard(event, lambda: action(event)))
        return button

    def _guard(self, event, action: Callable[[], object]) -> None:
        """Run a GUI action; bad input and refused actions become a notification."""
        try:
            action()
        except (InputError, Conflict, NotFound, QueueFull) as exc:
            self._notify(event.client, "Cannot do that", str(exc), color="red")

    @staticmethod
    def _notify(client, title: str, body: str, color: str = "blue") -> None:
        if client is not None:
            client.add_notification(title, body, auto_close_seconds=6.0, color=color)

    def _update_mode_panel(self, state: SceneState) -> None:
        self.waypoint_folder.visible = state.mode == "waypoints"
        self.obstacle_folder.visible = state.mode == "obstacles"
        self.plan_folder.visible = state.mode == "plan"
        self.hint.content = f"**{state.mode.capitalize()}** · {self._hint(state)}"

    @staticmethod
    def _hint(state: SceneState) -> str:
        n = len(state.waypoints)
        if state.mode == "obstacles":
            if state.obstacle_shape == "polygon":
                return f"click vertices ({len(state.pending)} so far), then **Finish polygon**"
            if state.pending:
                return "click the opposite corner of the box"
            return "click two corners for a box; click an obstacle to select it"
        if state.mode == "plan":
            if state.plan_start is None or state.plan_goal is not None:
                return "click the start (or press **Plan** to plan between the path's ends)"
            return "click the goal, then press **Plan**"
        if state.setting_start:
            return "click where the robot starts" if not state.pending else "click where it faces"
        return f"{n} waypoints · click the ground to add one, drag one to move it"

    def _set_gains(self, values: dict) -> None:
        for name, handle in self.gains.items():
            if name in values:
                handle.value = float(values[name])

    # Pointer callbacks ----------------------------------------------------------------------

    async def _on_scene_click(self, event: viser.SceneClickEvent) -> None:
        """A scene click, on the event loop so that clicks apply in order (and quickly)."""
        try:
            self.model.click(event.ray_origin, event.ray_direction)
        except InputError as exc:
            self._notify(event.client, "Cannot do that", str(exc), color="red")

    async def _on_waypoint_drag(self, event: viser.SceneNodeDragEvent) -> None:
        index = event.instance_index
        ground = geometry.dragged_ground_point(event.client.camera.position, event.end_position)
        if index is not None and ground is not None:
            self.model.move_waypoint(index, ground, event.phase)

    def _on_upload(self, event) -> None:
        uploaded = event.target.value

        def load() -> None:
            n = self.model.load_file(uploaded.name, uploaded.content)
            self._notify(event.client, "Waypoints loaded", f"{n} waypoints from {uploaded.name}")

        self._guard(event, load)

    def _on_plan(self, event) -> None:
        result = self.model.plan(samples=int(self.samples.value))
        self._notify(
            event.client,
            "Planned",
            f"{len(result.waypoints)} waypoints, {result.length_mm:.0f} mm, clearance "
            f"{result.min_clearance_mm:.0f} mm, in {result.planning_ms:.0f} ms",
            color="green",
        )

    # Runs -----------------------------------------------------------------------------------

    def _params(self) -> dict[str, float]:
        return {name: float(handle.value) for name, handle in self.gains.items()}

    def _on_run(self, event) -> None:
        state = self.model.snapshot()
        self.runs.submit(
            [list(p) for p in state.waypoints],
            start_pose=state.start_pose,
            params=self._params(),
            realtime=True,
            speed=float(self.speed.value),
            source="gui",
        )

    def _followed(self) -> tuple[str, str]:
        """(id, status) of the run being played, or Conflict."""
        with self.model.lock:
            run_id, status = self.model.playback.run_id, self.model.playback.status
        if run_id is None or status in FINAL_STATUSES:
            raise Conflict("no run is playing")
        return run_id, status

    def _on_pause(self, event) -> None:
        run_id, status = self._followed()
        (self.runs.resume if status == "paused" else self.runs.pause)(run_id)

    def _on_stop(self, event) -> None:
        self.runs.cancel(self._followed()[0])

    def _download(self, event, fmt: str) -> None:
        if self._shown_run is None:
            raise Conflict("no run with a log yet")
        path = self.runs.log_path(self._shown_run, fmt)
        event.client.send_file_download(
            f"hilare-{self._shown_run}.{fmt}", path.read_bytes(), save_immediately=True
        )

    def _on_run_event(self, event: RunEvent) -> None:
        """RunManager events (its delivery thread): the followed run's go to the model and wake
        the publisher."""
        if self.model.on_run_event(event):
            self._wake.set()
        if event.kind in ("finished", "deleted", "started"):
            self._runs_dirty.set()

    def _on_show_past(self, event) -> None:
        run_id = self._run_labels.get(self.runs_choice.value)
        if run_id is None:
            raise NotFound("choose a past run first (Refresh lists them)")
        trail = Trail()
        trail.extend(self.runs.result(run_id).trace[:, 1:3])
        self.server.scene.add_point_cloud(
            "/past/trail",
            to_scene(trail.points(), LINE_Z_MM * 1.2),
            colors=PAST_TRAIL_COLOR,
            point_size=TRAIL_DOT_MM / geometry.MM_PER_M,
            point_shape="circle",
        )
        self._run_layer_drawn = True
        self._shown_run = run_id
        self.download.visible = True
        self.metrics.content = self._final_text(self.runs.get(run_id))

    def _refresh_runs_list(self) -> None:
        records, _ = self.runs.list(limit=RUNS_LISTED)
        labels = {}
        for r in records:
            if r.get("log_rows") is None:
                continue
            cte = (r.get("metrics") or {}).get("avg_cross_track_error_mm")
            label = (
                f"{r['created_at'][11:19]} {r['preset'] or r['source']} {r['status']}"
                f"{'' if cte is None else f' {cte:.2f} mm'} · {r['id'][:6]}"
            )
            labels[label] = r["id"]
        self._run_labels = labels
        self.runs_choice.options = list(labels) or ["–"]

    # Tuning ---------------------------------------------------------------------------------

    def _on_tune(self, event) -> None:
        state = self.model.snapshot()
        self.tuner.submit(
            [list(p) for p in state.waypoints],
            start_pose=state.start_pose,
            source="gui",
            evaluations=int(self.evaluations.value),
            particles=TUNE_PARTICLES,
        )

    def _on_cancel_tune(self, event) -> None:
        with self._tune_lock:
            job_id = self._tune_job
        if job_id is None:
            raise Conflict("no tuning is running")
        self.tuner.cancel(job_id)

    def _on_tune_event(self, event: JobEvent) -> None:
        """TuneManager events (its delivery thread): show the newest job's progress and front."""
        job = event.record
        with self._tune_lock:
            if event.kind == "started":
                self._tune_job = event.job_id
            if event.job_id != self._tune_job:
                return
            active = job["status"] in ACTIVE_STATUSES
            self.tune_progress.value = 100.0 * min(1.0, job["progress"] or 0.0)
            self.tune_button.disabled = active
            self.cancel_tune_button.disabled = not active
            self._show_front(job["front"])
            if job["status"] == "failed":
                self.tune_status.content = f"**failed**: {job['error']}"
            else:
                self.tune_status.content = (
                    f"**{job['status']}** · {job['evaluations']} of {job['evaluations_total']} "
                    f"evaluations · {len(job['front'])} points on the front"
                )

    def _show_front(self, front: list[dict]) -> None:
        self._front = front
        if not front:
            return
        objectives = np.array([list(p["objectives"].values()) for p in front])
        self.front_plot.data = _plot_data(objectives[:, 0], objectives[:, 1])
        self.front_choice.options = [
            f"{i + 1}: {f[0]:.2f} mm, {f[1]:.2f} mm/s" for i, f in enumerate(objectives)
        ]
        self.front_choice.disabled = self.use_point_button.disabled = False

    def _on_use_point(self, event) -> None:
        with self._tune_lock:
            index = int(self.front_choice.value.split(":")[0]) - 1
            params = self._front[index]["params"]
        self._set_gains(params)
        self._notify(event.client, "Gains set", "from the Pareto front; press Run to try them")

    # The publisher --------------------------------------------------------------------------

    def _publish(self) -> None:
        """Move the robot as soon as a pose arrives, but at most once per frame; extend the trail
        at TRAIL_HZ (a redrawn node costs the client more than a move), plots and text at
        PLOT_HZ."""
        last = next_trail = next_plot = 0.0
        while not self._stop.is_set():
            self._wake.wait(1.0 / PLOT_HZ)
            self._wake.clear()
            if self._stop.wait(max(0.0, last + self._frame_s - time.monotonic())):
                break
            try:
                last = now = time.monotonic()
                self._publish_frame()
                if now >= next_trail:
                    next_trail = now + 1.0 / TRAIL_HZ
                    self._publish_trail()
                if now >= next_plot:
                    next_plot = now + 1.0 / PLOT_HZ
                    self._publish_plots()
                if self._runs_dirty.is_set():
                    self._runs_dirty.clear()
                    self._refresh_runs_list()
            except Exception:
                logger.exception("scene publisher failed; going on")

    def _publish_frame(self) -> None:
        with self.model.lock:
            playback = self.model.playback
            restarted, record = playback.restarted, playback.record
            pose = playback.pose if playback.pose_dirty else None
            playback.restarted = playback.pose_dirty = False
        if restarted and record is not None:
            self._start_run_layer(record)
            self._target_index = None
        if pose is None:
            return
        with self.server.atomic():
            self._place_robot(pose.x_mm, pose.y_mm, pose.theta_rad)
            if pose.waypoint_index != self._target_index:
                self._target_index = pose.waypoint_index
                waypoints = record["waypoints"]
                target_node = self.server.scene.get_handle_by_name("/run/target")
                if target_node is not None:
                    target_node.position = to_scene(
                        waypoints[min(pose.waypoint_index, len(waypoints) - 1)]
                    )

    def _publish_trail(self) -> None:
        with self.model.lock:
            chunks = self.model.playback.trail.take_dirty()
        if chunks:
            with self.server.atomic():
                self._draw_trail_chunks(chunks)

    def _publish_plots(self) -> None:
        with self.model.lock:
            playback = self.model.playback
            if not (playback.plots_dirty or playback.status_dirty):
                return
            status_changed = playback.status_dirty
            playback.plots_dirty = playback.status_dirty = False
            record, pose = playback.record, playback.pose
            cte = playback.cross_track.arrays()
            velocity = playback.velocity.arrays()
        self.cte_plot.data = _plot_data(*cte)
        self.velocity_plot.data = _plot_data(*velocity)
        status = record["status"]
        if status_changed:
            active = status in ACTIVE_STATUSES
            self.pause_button.disabled = self.stop_button.disabled = not active
            self.pause_button.label = "Resume" if status == "paused" else "Pause"
            if status in FINAL_STATUSES and record.get("log_rows") is not None:
                self._shown_run = record["id"]
                self.download.visible = True
        if status in FINAL_STATUSES:
            self.metrics.content = self._final_text(record)
        elif pose is not None:
            self.metrics.content = self._live_text(status, pose)

    @staticmethod
    def _live_text(status: str, pose) -> str:
        return (
            f"**{status}** · {pose.t_s:.1f} s · waypoint {pose.waypoint_index} of "
            f"{pose.n_waypoints - 1}\n\n"
            f"cross-track error {_fmt(pose.cross_track_error_mm, 'mm')} "
            f"(avg {_fmt(pose.avg_cross_track_error_mm, 'mm')})\n\n"
            f"velocity error {_fmt(pose.linear_velocity_error_mm_s, 'mm/s')} "
            f"(avg {_fmt(pose.avg_linear_velocity_error_mm_s, 'mm/s')})"
        )

    @staticmethod
    def _final_text(record: dict) -> str:
        metrics = record.get("metrics")
        head = f"**{record['status']}**" + (f": {record['error']}" if record.get("error") else "")
        if not metrics:
            return head
        reached = "reached the goal" if metrics["reached_goal"] else "did not reach the goal"
        return (
            f"{head} · {metrics['duration_s']:.1f} s, {reached}\n\n"
            f"avg cross-track error **{metrics['avg_cross_track_error_mm']:.3f} mm** "
            f"(max {metrics['max_cross_track_error_mm']:.2f})\n\n"
            f"avg velocity error **{metrics['avg_linear_velocity_error_mm_s']:.3f} mm/s** "
            f"(command {metrics['avg_command_velocity_error_mm_s']:.3f})\n\n"
            f"path {metrics['path_length_mm']:.0f} mm, travelled "
            f"{metrics['distance_travelled_mm']:.0f} mm"
        )
