"""The Runs tab: stored runs' trails, each over its own path, with their metrics; the way to the
REST API."""

from __future__ import annotations

import threading

import viser

from app.errors import Conflict, NotFound
from app.records import RunRecord, RunSummary
from app.run_request import RunEvent
from app.scene.layers import PAST_RUN_COLORS
from app.scene.panels import Panel, PanelContext
from app.scene.panels.controls import button
from app.scene.panels.run import final_text, path_name, run_title

RUNS_LISTED = 20
# What PAST_RUN_COLORS look like, in the same order.
COLOR_NAMES = ("purple", "teal", "orange", "green", "pink")
NONE_SHOWN = "Show a run to draw its trail over its own path (faint)."


def run_label(record: RunSummary) -> str:
    """How a run is listed: start time, path (preset or waypoint count), source, status,
    cross-track error, id."""
    metrics = record.metrics or {}
    cte = metrics.get("avg_cross_track_error_mm")
    n_waypoints = metrics.get("n_waypoints")
    path = path_name(record.preset, n_waypoints) if n_waypoints else record.preset or "a path"
    return (
        f"{record.created_at[11:19]} {path} "
        f"{record.source} {record.status}{'' if cte is None else f' {cte:.2f} mm'} "
        f"· {record.id[:6]}"
    )


class PastRunsPanel(Panel):
    title = "Runs"

    def __init__(self, ctx: PanelContext) -> None:
        super().__init__(ctx)
        gui = ctx.gui
        self._lock = threading.Lock()
        self._dirty = threading.Event()  # the list is stale
        self._dirty.set()
        self._labels: dict[str, str] = {}
        self._shown: dict[str, RunRecord] = {}  # the runs drawn, in the order shown
        self.choice = gui.add_dropdown("Past run", ["–"])
        self.show_button = button(gui, "Show its trail", self._on_show, icon=viser.Icon.EYE)
        self.clear_button = button(gui, "Clear trails", self._on_clear)
        self.replay_button = button(gui, "Replay it", self._on_replay, icon=viser.Icon.PLAYER_PLAY)
        button(gui, "Refresh", lambda e: self._dirty.set(), icon=viser.Icon.REFRESH)
        self.shown = gui.add_markdown(NONE_SHOWN)
        gui.add_markdown("[All runs, logs and the REST API](/runs) · [API docs](/docs)")

    def start(self) -> None:
        self.ctx.runs.subscribe(self._on_run_event)

    def stop(self) -> None:
        self.ctx.runs.unsubscribe(self._on_run_event)

    def tick(self) -> None:
        if self._dirty.is_set():
            self._dirty.clear()
            self.refresh()

    def refresh(self) -> None:
        """List the newest runs that have a log."""
        summaries, _ = self.ctx.runs.list(limit=RUNS_LISTED)
        records = [self.ctx.runs.get(r.id) for r in summaries if r.log_rows is not None]
        labels = {run_label(r): r.id for r in records}
        with self._lock:
            self._labels = labels
            self.choice.options = list(labels) or ["–"]

    def _on_run_event(self, event: RunEvent) -> None:
        if event.kind in ("finished", "deleted", "started"):
            self._dirty.set()

    def _on_show(self, event) -> None:
        with self._lock:
            run_id = self._labels.get(self.choice.value)
            if run_id is None:
                raise NotFound("choose a past run first (Refresh lists them)")
            if run_id in self._shown:
                return
            if len(self._shown) == len(PAST_RUN_COLORS):
                raise Conflict(f"{len(PAST_RUN_COLORS)} runs are shown: Clear trails first")
            record = self.ctx.runs.get(run_id)
            trace = self.ctx.runs.result(run_id).trace
            colors = PAST_RUN_COLORS[len(self._shown)]
            self.ctx.layers.draw_past_run(run_id, record.waypoints, trace[:, 1:3], colors)
            self._shown[run_id] = record
            self._describe()

    def _on_clear(self, event) -> None:
        with self._lock:
            self.ctx.layers.clear_past_runs()
            self._shown.clear()
            self._describe()

    def _describe(self) -> None:
        """Which trail is which run, with its metrics (lock held)."""
        if not self._shown:
            self.shown.content = NONE_SHOWN
            return
        parts = [
            f"**{color}** trail: {run_title(record)}\n\n{final_text(record)}"
            for color, record in zip(COLOR_NAMES, self._shown.values(), strict=False)
        ]
        parts.append("Each is drawn over its own path (faint); the obstacles are the scene's.")
        self.shown.content = "\n\n".join(parts)

    def _on_replay(self, event) -> None:
        """Open the chosen run on the Replay tab's timeline."""
        from app.scene.panels.replay import ReplayPanel  # here: it imports this module

        run_id = self._labels.get(self.choice.value)
        if run_id is None:
            raise NotFound("choose a past run first (Refresh lists them)")
        replay = self.ctx.panel(ReplayPanel)
        replay.load(run_id)
        replay.choose(run_id)
