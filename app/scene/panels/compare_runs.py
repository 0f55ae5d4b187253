"""The Compare tab: two or three recorded runs (or uploaded trajectories) over the path in
different colours, their metrics side by side with the differences from the first, their error
curves on shared plots (the same numbers as GET /api/runs/compare)."""

from __future__ import annotations

import threading

import numpy as np
import viser
import viser.uplot

from app.run_request import RunEvent
from app.scene import geometry
from app.scene.geometry import to_scene
from app.scene.layers import LINE_Z_MM, TRAIL_DOT_MM
from app.scene.live import Trail
from app.scene.panels import Panel, PanelContext
from app.scene.panels.controls import button
from app.scene.panels.past_runs import run_label
from app.scene.panels.replay import RUNS_LISTED, ReplayPanel
from app.scene.panels.run import plot_data
from app.scene.replay import Timeline, choices
from hilare_core.compare import compare_metrics
from hilare_core.errors import InputError

NONE = "–"
SLOTS = 3
COLORS = ((220, 40, 60), (40, 100, 220), (30, 160, 80))
HEX_COLORS = tuple("#{:02x}{:02x}{:02x}".format(*c) for c in COLORS)
GRID_POINTS = 400
# The metrics the table shows, with their labels.
TABLE_METRICS = {
    "avg_cross_track_error_mm": "avg cross-track [mm]",
    "max_cross_track_error_mm": "max cross-track [mm]",
    "avg_linear_velocity_error_mm_s": "avg velocity err [mm/s]",
    "duration_s": "duration [s]",
    "distance_travelled_mm": "travelled [mm]",
    "reached_goal": "reached goal",
}


def _cell(value) -> str:
    if value is None:
        return "–"
    if isinstance(value, bool):
        return "yes" if value else "no"
    return f"{value:.3f}" if isinstance(value, float) else str(value)


def _signed(value) -> str:
    return "–" if value is None else f"{value:+.3f}"


def comparison_table(timelines: list[Timeline]) -> str:
    """A markdown table: each metric of each run (A, B, C) and B - A, C - A."""
    names = "ABC"[: len(timelines)]
    table = compare_metrics({t.key: t.metrics for t in timelines})["metrics"]
    head = ["metric", *names, *(f"{n}−A" for n in names[1:])]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for key, label in TABLE_METRICS.items():
        row = table.get(key)
        if row is None:
            continue
        differences = row["difference"] or [None] * len(timelines)
        cells = [label, *map(_cell, row["values"]), *map(_signed, differences[1:])]
        lines.append("| " + " | ".join(cells) + " |")
    legend = " · ".join(f"**{n}** {t.label}" for n, t in zip(names, timelines, strict=True))
    return "\n".join(lines) + "\n\n" + legend


def shared_curves(curves: list[tuple[np.ndarray, np.ndarray]], points: int = GRID_POINTS):
    """(t, values...) on one time grid from 0 to the longest curve's end; a shorter curve holds
    its last value (uPlot needs one x axis for all series)."""
    end = max((float(t[-1]) for t, _ in curves if len(t)), default=1.0)
    grid = np.linspace(0.0, end, points)
    series = [np.interp(grid, t, v) if len(t) else np.zeros(points) for t, v in curves]
    return (grid, *series)


class CompareRunsPanel(Panel):
    title = "Compare"

    def __init__(self, ctx: PanelContext) -> None:
        super().__init__(ctx)
        gui = ctx.gui
        self._dirty = threading.Event()
        self._dirty.set()
        self._options: dict[str, str] = {}
        self.slots = [gui.add_dropdown(f"Run {name}", [NONE]) for name in "ABC"[:SLOTS]]
        self.compare_button = button(gui, "Compare", self._on_compare, icon=viser.Icon.CHART_LINE)
        button(gui, "Clear", lambda e: self.clear())
        self.table = gui.add_markdown("Choose two or three recorded runs and press **Compare**.")
        common: dict = dict(scales={"x": {"time": False}}, aspect=2.0, legend={"show": False})
        empty = (np.zeros(0), np.zeros(0))
        self.cte_plot = gui.add_uplot(
            plot_data(*empty), self._series(1), title="Cross-track error [mm]", **common
        )
        self.velocity_plot = gui.add_uplot(
            plot_data(*empty), self._series(1), title="Linear velocity error [mm/s]", **common
        )
        self.compared: list[Timeline] = []

    @staticmethod
    def _series(n: int) -> tuple:
        return (
            viser.uplot.Series(label="t [s]"),
            *(
                viser.uplot.Series(label="ABC"[i], stroke=HEX_COLORS[i], width=1.5)
                for i in range(n)
            ),
        )

    def start(self) -> None:
        self.ctx.runs.subscribe(self._on_run_event)

    def stop(self) -> None:
        self.ctx.runs.unsubscribe(self._on_run_event)

    def tick(self) -> None:
        if self._dirty.is_set():
            self._dirty.clear()
            self.refresh()

    def refresh(self) -> None:
        records, _ = self.ctx.runs.list(limit=RUNS_LISTED)
        timelines = self.ctx.panel(ReplayPanel).timelines
        self._options = choices(records, timelines.uploads(), run_label)
        for slot in self.slots:
            chosen = slot.value
            slot.options = [NONE, *self._options]
            if chosen in self._options:
                slot.value = chosen  # type: ignore[misc]  # viser's stubs

    def select(self, keys: list[str]) -> None:
        """Choose these run ids / upload keys in slots A, B, C."""
        self.refresh()
        by_key = {key: label for label, key in self._options.items()}
        for slot, key in zip(self.slots, [*keys, *[None] * SLOTS], strict=False):
            slot.value = by_key.get(key, NONE) if key else NONE  # type: ignore[misc]  # viser's stubs

    def compare(self, keys: list[str]) -> list[Timeline]:
        """Draw and tabulate these runs (2 or 3), the first the reference."""
        if not 2 <= len(keys) <= SLOTS:
            raise InputError("runs", f"choose 2 to {SLOTS} runs to compare, got {len(keys)}")
        timelines = [self.ctx.panel(ReplayPanel).timelines.get(key) for key in keys]
        self.clear()
        scene = self.ctx.layers.scene
        for i, timeline in enumerate(timelines):
            trail = Trail()
            trail.extend(timeline.xy_mm)
            scene.add_point_cloud(
                f"/compare/{i}",
                to_scene(trail.points(), LINE_Z_MM * (1.3 + 0.1 * i)),
                colors=COLORS[i],
                point_size=TRAIL_DOT_MM / geometry.MM_PER_M,
                point_shape="circle",
            )
        self.table.content = comparison_table(timelines)
        series = self._series(len(timelines))
        for plot, curves in (
            (self.cte_plot, [t.cross_track for t in timelines]),
            (self.velocity_plot, [t.velocity_error for t in timelines]),
        ):
            plot.series = series
            plot.data = shared_curves(curves)
        self.compared = timelines
        return timelines

    def clear(self) -> None:
        self.ctx.layers.scene.remove_by_name("/compare")
        self.compared = []

    def _on_compare(self, event) -> None:
        keys = [self._options[s.value] for s in self.slots if s.value in self._options]
        self.compare(list(dict.fromkeys(keys)))

    def _on_run_event(self, event: RunEvent) -> None:
        if event.kind in ("finished", "deleted"):
            self._dirty.set()
