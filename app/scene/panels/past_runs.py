"""The Runs tab: a stored run's trail and metrics, and the way to the REST API."""

from __future__ import annotations

import threading

import viser

from app.errors import NotFound
from app.records import RunSummary
from app.runs import RunEvent
from app.scene.panels import Panel, PanelContext
from app.scene.panels.controls import button
from app.scene.panels.run import RunPanel

RUNS_LISTED = 20


def run_label(record: RunSummary) -> str:
    """How a run is listed: start time, preset or source, status, cross-track error, id."""
    cte = (record.metrics or {}).get("avg_cross_track_error_mm")
    return (
        f"{record.created_at[11:19]} {record.preset or record.source} "
        f"{record.status}{'' if cte is None else f' {cte:.2f} mm'} · {record.id[:6]}"
    )


class PastRunsPanel(Panel):
    title = "Runs"

    def __init__(self, ctx: PanelContext) -> None:
        super().__init__(ctx)
        gui = ctx.gui
        self._dirty = threading.Event()  # the list is stale
        self._dirty.set()
        self._labels: dict[str, str] = {}
        self.choice = gui.add_dropdown("Past run", ["–"])
        self.show_button = button(gui, "Show its trail", self._on_show, icon=viser.Icon.EYE)
        button(gui, "Hide trail", lambda e: ctx.layers.hide_past_trail())
        self.replay_button = button(gui, "Replay it", self._on_replay, icon=viser.Icon.PLAYER_PLAY)
        button(gui, "Refresh", lambda e: self._dirty.set(), icon=viser.Icon.REFRESH)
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
        records, _ = self.ctx.runs.list(limit=RUNS_LISTED)
        labels = {run_label(r): r.id for r in records if r.log_rows is not None}
        self._labels = labels
        self.choice.options = list(labels) or ["–"]

    def _on_run_event(self, event: RunEvent) -> None:
        if event.kind in ("finished", "deleted", "started"):
            self._dirty.set()

    def _on_show(self, event) -> None:
        run_id = self._labels.get(self.choice.value)
        if run_id is None:
            raise NotFound("choose a past run first (Refresh lists them)")
        self.ctx.layers.draw_past_trail(self.ctx.runs.result(run_id).trace[:, 1:3])
        self.ctx.panel(RunPanel).show_record(self.ctx.runs.get(run_id))

    def _on_replay(self, event) -> None:
        """Open the chosen run on the Replay tab's timeline."""
        from app.scene.panels.replay import ReplayPanel  # here: it imports this module

        run_id = self._labels.get(self.choice.value)
        if run_id is None:
            raise NotFound("choose a past run first (Refresh lists them)")
        replay = self.ctx.panel(ReplayPanel)
        replay.load(run_id)
        replay.choose(run_id)
