"""The browser scene: a viser server on 127.0.0.1 with its layers, panels and publisher.

`ViserScene(model, runs, tuner)` starts a `viser.ViserServer` on 127.0.0.1 (browsers reach it
only through the FastAPI relay, `app.scene.relay`), and wires its parts:

- `layers.SceneLayers` draws the `SceneModel` and redraws what changes;
- `panels` (one module per tab, `panels.PANELS`) build the control panel;
- `publisher.Publisher` follows the realtime runs and moves the robot;
- scene clicks and waypoint drags become model edits.

Every GUI handle is global, so all open tabs show and edit the same state. See
docs/architecture.md for the threads and who owns which state.
"""

from __future__ import annotations

import contextlib
import io
from collections.abc import Iterator

import viser

from app.comparisons import ComparisonManager
from app.experiments import ExperimentManager
from app.runs import RunManager
from app.scene import geometry
from app.scene.layers import SceneLayers
from app.scene.model import EDIT, MODE, OBSTACLES, PATH, SceneModel
from app.scene.panels import Panel, PanelContext, build_panels
from app.scene.panels.compare import ComparePanel
from app.scene.panels.compare_runs import CompareRunsPanel
from app.scene.panels.controls import notify
from app.scene.panels.files import FilesPanel
from app.scene.panels.gains import GainsPanel
from app.scene.panels.help import HelpPanel
from app.scene.panels.past_runs import PastRunsPanel
from app.scene.panels.path import PathPanel
from app.scene.panels.realism import RealismPanel
from app.scene.panels.replay import ReplayPanel
from app.scene.panels.run import RunPanel
from app.scene.panels.tune import TunePanel
from app.scene.publisher import Publisher
from app.tuning_jobs import TuneManager
from hilare_core.errors import InputError

PANEL_WIDTH_PX = 290
# The control panel's tabs, in order.
PANELS: tuple[type[Panel], ...] = (
    PathPanel,
    RunPanel,
    RealismPanel,
    GainsPanel,
    TunePanel,
    PastRunsPanel,
    ReplayPanel,
    CompareRunsPanel,
    ComparePanel,
    FilesPanel,
    HelpPanel,
)


@contextlib.contextmanager
def _quiet() -> Iterator[None]:
    """Hide viser's own banner (it advertises its private port) and its stop message."""
    with contextlib.redirect_stdout(io.StringIO()):
        yield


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
        panels: tuple[type[Panel], ...] = PANELS,
        experiments: ExperimentManager | None = None,
        comparisons: ComparisonManager | None = None,
    ) -> None:
        self.model = model
        self.experiments = experiments
        self.comparisons = comparisons
        self.runs = runs
        self.tuner = tuner
        self._requested_port = port
        self._publish_hz = publish_hz
        self._panel_kinds = panels
        self.server: viser.ViserServer | None = None
        self.layers: SceneLayers | None = None
        self.publisher: Publisher | None = None
        self.panels: list[Panel] = []

    def start(self) -> None:
        """Start viser on 127.0.0.1, build scene and panel, follow the runs."""
        with _quiet():
            server = viser.ViserServer(host="127.0.0.1", port=self._requested_port, verbose=False)
        self.server = server
        port = server.get_port()
        if self._requested_port and port != self._requested_port:
            with _quiet():
                server.stop()
            raise RuntimeError(
                f"viser could not bind 127.0.0.1:{self._requested_port} (it moved to {port})"
            )
        server.gui.configure_theme(control_width="medium", show_logo=False, show_share_button=False)
        server.gui.set_panel_label("Hilare")
        server.gui.main_panel.dock_right()
        server.gui.main_panel.set_width(PANEL_WIDTH_PX)
        layers = self.layers = SceneLayers(server)
        layers.on_waypoint_drag = self._on_waypoint_drag
        self.publisher = Publisher(
            layers,
            self.runs,
            publish_hz=self._publish_hz,
            drawn_waypoints=lambda: [list(p) for p in self.model.snapshot().waypoints],
        )
        ctx = PanelContext(
            server,
            self.model,
            self.runs,
            self.tuner,
            layers,
            self.publisher,
            experiments=self.experiments,
            comparisons=self.comparisons,
        )
        self.panels = build_panels(ctx, self._panel_kinds)
        layers.draw_static()
        server.scene.on_click()(self._on_scene_click)  # type: ignore[arg-type]  # async is fine
        with self.model.lock:
            self.model.subscribe(self._on_model_change)
            self._on_model_change(frozenset({PATH, OBSTACLES, EDIT, MODE}))
        for panel in self.panels:
            panel.start()
        self.publisher.start(ticks=[panel.tick for panel in self.panels])

    def stop(self) -> None:
        """Stop the panels and the publisher, then viser."""
        for panel in self.panels:
            panel.stop()
        if self.publisher is not None:
            self.publisher.stop()
        if self.server is not None:
            with _quiet():
                self.server.stop()

    @property
    def port(self) -> int:
        """The port viser listens on (127.0.0.1 only)."""
        assert self.server is not None
        return self.server.get_port()

    def replay(self, run_id: str) -> None:
        """Open a stored run in the Replay tab (the page link `/?run=ID`)."""
        for panel in self.panels:
            if isinstance(panel, ReplayPanel):
                panel.open(run_id)

    def _on_model_change(self, changed: frozenset) -> None:
        """Redraw what changed (called with the model lock held)."""
        assert self.layers is not None and self.publisher is not None
        state = self.model.snapshot()
        if OBSTACLES in changed:
            self.layers.draw_platform(state.bounds)
            self.layers.draw_obstacles(state)
        elif EDIT in changed:
            self.layers.color_obstacles(state)
        if PATH in changed:
            self.layers.draw_path(state, idle=self.publisher.idle())
        if EDIT in changed or MODE in changed:
            self.layers.draw_pending(state)
        for panel in self.panels:
            panel.on_model_change(state, changed)

    async def _on_scene_click(self, event: viser.SceneClickEvent) -> None:
        """A scene click, on the event loop so that clicks apply in order (and quickly)."""
        try:
            self.model.click(event.ray_origin, event.ray_direction)
        except InputError as exc:
            notify(event.client, "Cannot do that", str(exc), color="red")

    async def _on_waypoint_drag(self, event: viser.SceneNodeDragEvent) -> None:
        index = event.instance_index
        ground = geometry.dragged_ground_point(event.client.camera.position, event.end_position)
        if index is not None and ground is not None:
            self.model.move_waypoint(index, ground, event.phase)
