"""The Run tab: run the drawn path in real time, pause, stop, live metrics and plots, logs
(CSV, JSON, MCAP)."""

from __future__ import annotations

import numpy as np
import viser
import viser.uplot

from app.errors import Conflict
from app.jobs import ACTIVE_STATUSES, FINAL_STATUSES, JobStatus
from app.playback import Pose
from app.records import RunSummary
from app.runs import MAX_SPEED, MIN_SPEED
from app.scene.panels import Panel, PanelContext
from app.scene.panels.controls import actions, button
from app.scene.panels.gains import GainsPanel
from app.scene.panels.realism import run_settings

SPEED_MAX_GUI = 50
DEFAULT_SPEED = 10


def plot_data(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """uPlot data of at least 2 points: an empty series becomes a flat placeholder (an empty
    chart loses its x scale for good), a single point is doubled."""
    if len(x) == 0:
        return np.array([0.0, 1.0]), np.zeros(2)
    return (np.repeat(x, 2), np.repeat(y, 2)) if len(x) == 1 else (x, y)


def _fmt(value: float | None, unit: str, digits: int = 2) -> str:
    return "–" if value is None else f"{value:.{digits}f} {unit}"


def live_text(status: str, pose: Pose) -> str:
    """The metrics line of a run while it plays."""
    return (
        f"**{status}** · {pose.t_s:.1f} s · waypoint {pose.waypoint_index} of "
        f"{pose.n_waypoints - 1}\n\n"
        f"cross-track error {_fmt(pose.cross_track_error_mm, 'mm')} "
        f"(avg {_fmt(pose.avg_cross_track_error_mm, 'mm')})\n\n"
        f"velocity error {_fmt(pose.linear_velocity_error_mm_s, 'mm/s')} "
        f"(avg {_fmt(pose.avg_linear_velocity_error_mm_s, 'mm/s')})"
    )


def final_text(record: RunSummary) -> str:
    """The status and metrics of a run that has ended."""
    metrics = record.metrics
    head = f"**{record.status}**" + (f": {record.error}" if record.error else "")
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


class RunPanel(Panel):
    title = "Run"

    def __init__(self, ctx: PanelContext) -> None:
        super().__init__(ctx)
        gui = ctx.gui
        self.shown_run: str | None = None  # the run the downloads and metrics refer to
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
        self.metrics = gui.add_markdown("No run yet: draw or load a path, then press **Run**.")
        series = (
            viser.uplot.Series(label="t [s]"),
            viser.uplot.Series(label="", stroke="#dc283c", width=1.5),
        )
        common: dict = dict(scales={"x": {"time": False}}, aspect=2.0, legend={"show": False})
        empty = plot_data(np.zeros(0), np.zeros(0))
        self.cte_plot = gui.add_uplot(empty, series, title="Cross-track error [mm]", **common)
        self.velocity_plot = gui.add_uplot(
            empty,
            (series[0], viser.uplot.Series(label="", stroke="#2864dc", width=1.5)),
            title="Linear velocity error [mm/s]",
            **common,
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

    def show_record(self, record: RunSummary) -> None:
        """Refer the metrics and the downloads to this finished run."""
        if record.log_rows is not None:
            self.shown_run = record.id
            self.download.visible = True
        self.metrics.content = final_text(record)

    def tick(self) -> None:
        """The followed run's plots, buttons and metrics, when they changed."""
        update = self.ctx.publisher.take_plot_update()
        if update is None:
            return
        self.cte_plot.data = plot_data(*update.cross_track)
        self.velocity_plot.data = plot_data(*update.velocity)
        record, status = update.record, update.record.status
        if update.status_changed:
            self.pause_button.disabled = self.stop_button.disabled = status not in ACTIVE_STATUSES
            self.pause_button.label = "Resume" if status == JobStatus.PAUSED else "Pause"
        if status in FINAL_STATUSES:
            if update.status_changed:
                self.show_record(record)
            else:
                self.metrics.content = final_text(record)
        elif update.pose is not None:
            self.metrics.content = live_text(status, update.pose)

    def _on_run(self, event) -> None:
        state = self.ctx.model.snapshot()
        self.ctx.runs.submit(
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
