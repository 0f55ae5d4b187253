"""The Tune tab: tune the gains on the drawn path, watch the Pareto front grow, use a point."""

from __future__ import annotations

import threading

import numpy as np
import viser
import viser.uplot

from app.errors import Conflict
from app.jobs import ACTIVE_STATUSES, JobEvent, JobStatus
from app.records import FrontPoint, TuneRecord
from app.scene.panels import Panel, PanelContext
from app.scene.panels.charts import CHART_COMMON, axes, plot_data
from app.scene.panels.controls import button, notify
from app.scene.panels.gains import GainsPanel

DEFAULT_TUNE_EVALUATIONS = 400
TUNE_PARTICLES = 20


class TunePanel(Panel):
    title = "Tune"

    def __init__(self, ctx: PanelContext) -> None:
        super().__init__(ctx)
        gui = ctx.gui
        self._lock = threading.RLock()  # setting the front choice calls _on_pick here
        self._job: str | None = None  # the tuning job the tab shows
        self._front: list[FrontPoint] = []
        self.evaluations = gui.add_number(
            "Evaluations",
            DEFAULT_TUNE_EVALUATIONS,
            min=TUNE_PARTICLES,
            max=20_000,
            step=TUNE_PARTICLES,
        )
        self.tune_button = button(gui, "Tune", self._on_tune, icon=viser.Icon.CHART_DOTS)
        self.cancel_button = button(gui, "Cancel tuning", self._on_cancel, disabled=True)
        self.progress = gui.add_progress_bar(0.0)
        self.status = gui.add_markdown("Tunes k1, k2, k3, v_max, ω_max on the current path.")
        self.front_plot = gui.add_uplot(
            plot_data(np.zeros(0), np.zeros(0), np.zeros(0)),
            (
                viser.uplot.Series(label="avg cross-track error [mm]"),
                viser.uplot.Series(
                    label="avg velocity error [mm/s]",
                    stroke="#8c3cc8",
                    width=1,
                    points={"show": True, "size": 6},
                ),
                viser.uplot.Series(  # the picked point: NaN elsewhere, which uPlot skips
                    label="picked",
                    stroke="#f0a000",
                    width=0,
                    points={"show": True, "size": 13, "fill": "#f0a000"},
                ),
            ),
            title="Pareto front: velocity vs cross-track error",
            scales={"x": {"time": False}},
            axes=axes("avg cross-track error [mm]", "avg |v − v_r| [mm/s]"),
            aspect=1.2,
            **CHART_COMMON,
        )
        self.front_choice = gui.add_dropdown("Front point", ["–"], disabled=True)
        self.front_choice.on_update(self._on_pick)
        self.use_point_button = button(gui, "Use these gains", self._on_use_point, disabled=True)

    def start(self) -> None:
        self.ctx.tuner.subscribe(self.on_tune_event)

    def stop(self) -> None:
        self.ctx.tuner.unsubscribe(self.on_tune_event)

    def on_tune_event(self, event: JobEvent) -> None:
        """TuneManager events (its delivery thread): show the newest job's progress and front."""
        job: TuneRecord | None = event.record
        with self._lock:
            if event.kind == "started":
                self._job = event.job_id
            if event.job_id != self._job or job is None:
                return
            active = job.status in ACTIVE_STATUSES
            self.progress.value = 100.0 * min(1.0, job.progress)  # type: ignore[misc]
            self.tune_button.disabled = active
            self.cancel_button.disabled = not active
            self._show_front(job.front)
            if job.status == JobStatus.FAILED:
                self.status.content = f"**failed**: {job.error}"
            else:
                self.status.content = (
                    f"**{job.status}** · {job.evaluations} of {job.evaluations_total} "
                    f"evaluations · {len(job.front)} points on the front"
                )

    def _show_front(self, front: list[FrontPoint]) -> None:
        self._front = front
        if not front:
            return
        objectives = np.array([list(p.objectives.values()) for p in front])
        self.front_choice.options = [
            f"{i + 1}: {f[0]:.2f} mm, {f[1]:.2f} mm/s" for i, f in enumerate(objectives)
        ]
        self.front_choice.disabled = self.use_point_button.disabled = False
        self._show_picked()

    def picked(self) -> int | None:
        """Index of the front point chosen in the dropdown, or None."""
        head = self.front_choice.value.split(":")[0]
        return int(head) - 1 if head.isdigit() and int(head) <= len(self._front) else None

    def _on_pick(self, event) -> None:
        with self._lock:
            self._show_picked()

    def _show_picked(self) -> None:
        """The front, with the chosen point marked."""
        front = self._front
        if not front:
            return
        objectives = np.array([list(p.objectives.values()) for p in front])
        marker = np.full(len(front), np.nan)
        index = self.picked()
        if index is not None:
            marker[index] = objectives[index, 1]
        self.front_plot.data = plot_data(objectives[:, 0], objectives[:, 1], marker)

    def _on_tune(self, event) -> None:
        state = self.ctx.model.snapshot()
        self.ctx.tuner.submit(
            [list(p) for p in state.waypoints],
            start_pose=state.start_pose,
            source="gui",
            evaluations=int(self.evaluations.value),
            particles=TUNE_PARTICLES,
        )

    def _on_cancel(self, event) -> None:
        with self._lock:
            job_id = self._job
        if job_id is None:
            raise Conflict("no tuning is running")
        self.ctx.tuner.cancel(job_id)

    def _on_use_point(self, event) -> None:
        with self._lock:
            index = self.picked()
            if index is None:
                raise Conflict("pick a point of the front first")
            params = self._front[index].params
        self.ctx.panel(GainsPanel).set_gains(params)
        notify(event.client, "Gains set", "from the Pareto front; press Run to try them")
