"""The Run tab: run the drawn path in real time, pause, stop, live metrics and plots, logs
(CSV, JSON, MCAP)."""

from __future__ import annotations

import threading

import numpy as np
import viser
import viser.uplot

from app.errors import Conflict
from app.jobs import ACTIVE_STATUSES, FINAL_STATUSES, JobStatus
from app.playback import Pose
from app.records import RunRecord, RunSummary
from app.run_request import MAX_SPEED, MIN_SPEED, RunEvent
from app.scene.model import PATH
from app.scene.panels import Panel, PanelContext
from app.scene.panels.charts import CHART_COMMON, axes, plot_data, scales
from app.scene.panels.controls import actions, button
from app.scene.panels.gains import GainsPanel
from app.scene.panels.realism import run_settings
from app.scene.state import SceneState

SPEED_MAX_GUI = 50
DEFAULT_SPEED = 10
NO_RUN = "No run on this path yet: press **Run**."
# Smallest y span of the live charts [mm] and [mm/s] (see charts.scales).
MIN_SPAN = 1.0


def _fmt(value: float | None, unit: str, digits: int = 2) -> str:
    return "–" if value is None else f"{value:.{digits}f} {unit}"


def path_name(preset: str | None, n_waypoints: int) -> str:
    """A run's path as the panels name it: its preset, else "N waypoints"."""
    return preset or f"{n_waypoints} waypoints"


def run_title(record: RunRecord) -> str:
    """Which run a panel shows: "run e5c572 · gui · so · **done**"."""
    name = path_name(record.preset, len(record.waypoints))
    return f"run {record.id[:6]} · {record.source} · {name} · **{record.status}**"


def live_text(pose: Pose) -> str:
    """The metrics of a run while it plays; waypoint 0 is the start, so a 43-point path is
    driven through waypoints 1 to 42."""
    target = min(pose.waypoint_index, pose.n_waypoints - 1)
    velocity_error = pose.linear_velocity_error_mm_s
    return (
        f"{pose.t_s:.1f} s · heading to waypoint {target} of {pose.n_waypoints - 1} "
        "(0 is the start)\n\n"
        f"cross-track error {_fmt(pose.cross_track_error_mm, 'mm')} "
        f"(avg {_fmt(pose.avg_cross_track_error_mm, 'mm')})\n\n"
        f"velocity error |v − v_r| "
        f"{_fmt(None if velocity_error is None else abs(velocity_error), 'mm/s')} "
        f"(avg {_fmt(pose.avg_linear_velocity_error_mm_s, 'mm/s')})"
    )


def final_text(record: RunSummary) -> str:
    """The metrics of a run that has ended (its error if it failed)."""
    metrics = record.metrics
    head = f"error: {record.error}" if record.error else ""
    if not metrics:
        return head
    reached = "reached the goal" if metrics["reached_goal"] else "did not reach the goal"
    return (
        f"{metrics['duration_s']:.1f} s, {reached}\n\n"
        f"avg cross-track error **{metrics['avg_cross_track_error_mm']:.3f} mm** "
        f"(max {metrics['max_cross_track_error_mm']:.2f} mm)\n\n"
        f"avg velocity error |v − v_r| **{metrics['avg_linear_velocity_error_mm_s']:.3f} mm/s** "
        f"(command {metrics['avg_command_velocity_error_mm_s']:.3f} mm/s)\n\n"
        f"path {metrics['path_length_mm']:.0f} mm, travelled "
        f"{metrics['distance_travelled_mm']:.0f} mm"
    )


class RunPanel(Panel):
    """Shows one run at a time, the one the scene plays (a browser's or a REST realtime run),
    and names it; its text, plots and downloads all refer to it. A path edit while no run
    plays clears it. Run is disabled from the press until the run has ended."""

    title = "Run"

    def __init__(self, ctx: PanelContext) -> None:
        super().__init__(ctx)
        gui = ctx.gui
        self._lock = threading.Lock()
        self.shown_run: str | None = None  # the run the text, plots and downloads refer to
        self._submitted: str | None = None  # this tab's run, until it ends
        self._dismissed: str | None = None  # an ended run cleared by a path edit
        self._submitting = False
        self.speed = gui.add_slider(
            "Speed [×]",
            min=int(MIN_SPEED),
            max=min(SPEED_MAX_GUI, int(MAX_SPEED)),
            step=1,
            initial_value=DEFAULT_SPEED,
        )
        self.run_button = button(gui, "Run", self._on_run, icon=viser.Icon.PLAYER_PLAY)
        self.pause_button = button(
            gui, "Pause", self._on_pause, icon=viser.Icon.PLAYER_PAUSE, disabled=True
        )
        self.stop_button = button(
            gui, "Stop", self._on_stop, icon=viser.Icon.PLAYER_STOP, disabled=True
        )
        self.metrics = gui.add_markdown(NO_RUN)
        empty = plot_data(np.zeros(0), np.zeros(0))
        self.cte_plot = gui.add_uplot(
            empty,
            (viser.uplot.Series(label="t [s]"), viser.uplot.Series(stroke="#dc283c", width=1.5)),
            title="Cross-track error [mm]",
            scales=scales(MIN_SPAN),
            axes=axes("t [s]", "mm"),
            aspect=2.0,
            **CHART_COMMON,
        )
        self.velocity_plot = gui.add_uplot(
            empty,
            (viser.uplot.Series(label="t [s]"), viser.uplot.Series(stroke="#2864dc", width=1.5)),
            title="Linear velocity error |v − v_r| [mm/s]",
            scales=scales(MIN_SPAN),
            axes=axes("t [s]", "mm/s"),
            aspect=2.0,
            **CHART_COMMON,
        )
        self.download = actions(
            gui,
            "Download",
            {
                "CSV": lambda e: self._download(e, "csv"),
                "JSON": lambda e: self._download(e, "json"),
                "MCAP": lambda e: self._download(e, "mcap"),
            },
        )
        self.download.visible = False

    def start(self) -> None:
        self.ctx.runs.subscribe(self._on_run_event)

    def stop(self) -> None:
        self.ctx.runs.unsubscribe(self._on_run_event)

    def on_model_change(self, state: SceneState, changed: frozenset) -> None:
        """A new path: the results of a run on the old one no longer apply."""
        if PATH in changed and self.ctx.publisher.idle():
            with self._lock:
                if self.shown_run is not None:
                    self._dismissed, self.shown_run = self.shown_run, None
                    self.download.visible = False
                    self.metrics.content = NO_RUN
                    self.cte_plot.data = self.velocity_plot.data = plot_data(
                        np.zeros(0), np.zeros(0)
                    )

    def tick(self) -> None:
        """The followed run's name, plots, buttons and metrics, when they changed."""
        update = self.ctx.publisher.take_plot_update()
        if update is None:
            return
        record, status = update.record, update.record.status
        with self._lock:
            if update.status_changed:
                active = status in ACTIVE_STATUSES
                self.pause_button.disabled = self.stop_button.disabled = not active
                self.pause_button.label = "Resume" if status == JobStatus.PAUSED else "Pause"
                self._enable_run()
            if record.id == self._dismissed:  # the ended run a path edit has cleared
                return
            self.shown_run = record.id
            self.download.visible = status in FINAL_STATUSES and record.log_rows is not None
            self.cte_plot.data = plot_data(*update.cross_track)
            self.velocity_plot.data = plot_data(*update.velocity)
            if status in FINAL_STATUSES:
                body = final_text(record)
            else:
                body = "" if update.pose is None else live_text(update.pose)
            self.metrics.content = run_title(record) + (f"\n\n{body}" if body else "")

    def _enable_run(self) -> None:
        """Run is enabled when no run plays and this tab's last run has ended (lock held)."""
        self.run_button.disabled = (
            self._submitting or self._submitted is not None or not self.ctx.publisher.idle()
        )

    def _on_run_event(self, event: RunEvent) -> None:
        if event.kind in ("finished", "deleted"):
            with self._lock:
                if event.job_id == self._submitted:
                    self._submitted = None
                    self._enable_run()

    def _on_run(self, event) -> None:
        with self._lock:
            if self.run_button.disabled or self._submitting:
                raise Conflict("a run is playing: Stop it, or wait for its end")
            self._submitting = self.run_button.disabled = True  # no second click, no duplicate
        submitted = None
        try:
            state = self.ctx.model.snapshot()
            submitted = self.ctx.runs.submit(
                [list(p) for p in state.waypoints],
                start_pose=state.start_pose,
                params=self.ctx.panel(GainsPanel).params(),
                controller=self.ctx.panel(GainsPanel).law.controller(),
                realtime=True,
                speed=float(self.speed.value),
                source="gui",
                **run_settings(self.ctx),
                obstacle_map=state.obstacle_map,
            )
        finally:
            with self._lock:  # a run that ended already has had its "finished" event
                self._submitting = False
                if submitted is not None:
                    if self.ctx.runs.get(submitted.id).status in ACTIVE_STATUSES:
                        self._submitted = submitted.id
                self._enable_run()

    def _on_pause(self, event) -> None:
        run_id, status = self.ctx.publisher.followed()
        runs = self.ctx.runs
        (runs.resume if status == JobStatus.PAUSED else runs.pause)(run_id)

    def _on_stop(self, event) -> None:
        self.ctx.runs.cancel(self.ctx.publisher.followed()[0])

    def _download(self, event, fmt: str) -> None:
        if self.shown_run is None:
            raise Conflict("no run with a log yet")
        path = self.ctx.runs.log_path(self.shown_run, fmt)
        event.client.send_file_download(
            f"hilare-{self.shown_run}.{fmt}", path.read_bytes(), save_immediately=True
        )
