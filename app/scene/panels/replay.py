"""The Replay tab: a stored run (or an uploaded trajectory) on a timeline: play, pause, speed
and a scrubber over its whole duration; the robot, trail, current waypoint with its d_T circle
and the error plots follow it. `/?run=ID` opens a run here (app.scene.relay)."""

from __future__ import annotations

import threading
import time

import numpy as np
import viser
import viser.uplot

from app.errors import Conflict, NotFound
from app.playback import TRAIL_STRIDE_TICKS
from app.run_request import RunEvent
from app.scene.live import Trail
from app.scene.panels import Panel, PanelContext
from app.scene.panels.controls import button
from app.scene.panels.past_runs import run_label
from app.scene.panels.run import plot_data
from app.scene.replay import (
    MAX_REPLAY_SPEED,
    REPLAY_HZ,
    ReplayClock,
    Timeline,
    Timelines,
    choices,
)

RUNS_LISTED = 20
# The plots' cursor (the end of the played curve) moves at most this often [Hz].
CURSOR_HZ = 4.0
# The scrubber follows a playing replay at most this often [Hz] (a GUI update re-renders the
# panel, which costs the page more than a moved node).
SCRUBBER_HZ = 10.0


def replay_text(timeline: Timeline, t_s: float, playing: bool, speed: float) -> str:
    """The status line: what plays, where it is, the sample shown."""
    i = timeline.index_at(t_s)
    k = int(timeline.waypoint_index[i])
    return (
        f"**{'playing' if playing else 'paused'}** {speed:g}× · {t_s:.2f} of "
        f"{timeline.duration_s:.2f} s · waypoint {k} of {len(timeline.waypoints) - 1}\n\n"
        f"{timeline.label}"
    )


class ReplayPanel(Panel):
    title = "Replay"

    def __init__(self, ctx: PanelContext) -> None:
        super().__init__(ctx)
        gui = ctx.gui
        self.timelines = Timelines(ctx.runs.result, lambda i: run_label(ctx.runs.get(i)))
        self._lock = threading.RLock()
        self._wake = threading.Event()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._clock = ReplayClock()
        self.timeline: Timeline | None = None
        self._dirty = threading.Event()  # the run list is stale
        self._dirty.set()
        self._options: dict[str, str] = {}
        self._echo = False  # the panel itself is moving the scrubber
        self._notice = ""  # shown above the status: why a link's run did not open
        self._live_id: str | None = None  # the realtime run being scrubbed while it plays
        self._drawn_index: int | None = None
        self._trail = Trail()
        self._target_index: int | None = None
        self._next_cursor = 0.0
        self.frames_drawn = 0

        self.choice = gui.add_dropdown("Recorded run", ["–"])
        self.load_button = button(gui, "Replay it", self._on_load, icon=viser.Icon.PLAYER_PLAY)
        self.play_button = button(
            gui, "Play", self._on_play, icon=viser.Icon.PLAYER_PLAY, disabled=True
        )
        self.speed = gui.add_slider(
            "Speed [×]", min=0.5, max=MAX_REPLAY_SPEED, step=0.5, initial_value=5.0
        )
        self.speed.on_update(self._on_speed)
        self.scrubber = gui.add_slider("Time [s]", min=0.0, max=1.0, step=0.01, initial_value=0.0)
        self.scrubber.disabled = True
        self.scrubber.on_update(self._on_scrub)
        self.live_button = button(gui, "Scrub the live run", lambda e: self.scrub_live())
        self.rejoin_button = button(gui, "Back to live", lambda e: self.rejoin(), disabled=True)
        self.status = gui.add_markdown("Choose a recorded run and press **Replay it**.")
        common: dict = dict(aspect=2.0, legend={"show": False})
        self._scales: dict = {"x": {"time": False, "auto": False, "range": [0.0, 1.0]}}
        empty = plot_data(np.zeros(0), np.zeros(0))
        axis = viser.uplot.Series(label="t [s]")
        self.cte_plot = gui.add_uplot(
            empty,
            (axis, viser.uplot.Series(label="", stroke="#dc283c", width=1.5)),
            title="Cross-track error [mm]",
            scales=self._scales,
            **common,
        )
        self.velocity_plot = gui.add_uplot(
            empty,
            (axis, viser.uplot.Series(label="", stroke="#2864dc", width=1.5)),
            title="Linear velocity error [mm/s]",
            scales=self._scales,
            **common,
        )

    # Lifecycle ------------------------------------------------------------------------------

    def start(self) -> None:
        self.ctx.runs.subscribe(self._on_run_event)
        self._thread = threading.Thread(target=self._loop, name="hilare-replay", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self.ctx.runs.unsubscribe(self._on_run_event)
        self._stop.set()
        self._wake.set()
        if self._thread is not None:
            self._thread.join()

    def tick(self) -> None:
        if self._dirty.is_set():
            self._dirty.clear()
            self.refresh()
        with self._lock:
            if self.timeline is None:
                return
            if self._live_id is not None:
                self._follow_live_edge()
            now = time.monotonic()
            t_s, playing = self._clock.position(now), self._clock.playing
            self.status.content = self._notice + replay_text(
                self.timeline, t_s, playing, self._clock.speed
            )
            self.play_button.label = "Pause" if playing else "Play"
            if now >= self._next_cursor:
                self._next_cursor = now + 1.0 / CURSOR_HZ
                self._draw_cursor(t_s)

    def _follow_live_edge(self) -> None:
        """The scrubber reaches as far as the live run has played (lock held)."""
        assert self.timeline is not None and self._live_id is not None
        try:
            _, played_s = self.ctx.runs.live(self._live_id)
        except Conflict:  # it has ended: the whole run is there
            played_s, self._live_id = self.timeline.duration_s, None
        self._clock.duration_s = played_s
        self.scrubber.max = max(played_s, 0.01)

    # Choosing and loading -------------------------------------------------------------------

    def refresh(self) -> None:
        """List the uploads and the newest runs that have a log."""
        records, _ = self.ctx.runs.list(limit=RUNS_LISTED)
        self._options = choices(records, self.timelines.uploads(), run_label)
        self.choice.options = list(self._options) or ["–"]

    def choose(self, key: str) -> None:
        """Select a run id or an upload key in the dropdown (listing it if needed)."""
        self.refresh()
        for label, option in self._options.items():
            if option == key:
                self.choice.value = label  # type: ignore[misc]  # viser's stubs
                return

    def load(self, key: str) -> Timeline:
        """Put the run (id) or upload (key) on the timeline, paused at its start."""
        timeline = self.timelines.get(key)
        with self._lock:
            self._live_id = None
            self._show(timeline, timeline.duration_s, 0.0)
        return timeline

    def scrub_live(self) -> Timeline:
        """Take the realtime run being played on the timeline, paused at its live edge: it can
        be scrubbed back over what it has played, and `rejoin` goes back to the live view."""
        run_id, _ = self.ctx.publisher.followed()
        result, played_s = self.ctx.runs.live(run_id)
        label = f"{run_label(self.ctx.runs.get(run_id))} (live)"
        timeline = Timeline.from_result(run_id, label, result)
        with self._lock:
            self._live_id = run_id
            self._show(timeline, played_s, played_s)
        return timeline

    def rejoin(self) -> None:
        """Back to the live view of the realtime run: the publisher draws it again."""
        with self._lock:
            self._clock.pause(time.monotonic())
            self._live_id = None
            self._unload()
        self.ctx.layers.scene.remove_by_name("/run/trail")
        self.ctx.publisher.hold(False)

    def _unload(self) -> None:
        self.timeline = None
        self.scrubber.disabled = self.play_button.disabled = self.rejoin_button.disabled = True
        self.status.content = "Choose a recorded run and press **Replay it**."

    def _show(self, timeline: Timeline, until_s: float, at_s: float) -> None:
        """Draw the timeline at at_s, scrubbable up to until_s (lock held); the live view
        holds off meanwhile."""
        self.ctx.publisher.hold(True)
        self.timeline = timeline
        self._notice = ""
        self._clock = ReplayClock(until_s)
        self._clock.set_speed(float(self.speed.value), time.monotonic())
        self._drawn_index = self._target_index = None
        own = self.ctx.model.snapshot().waypoints == tuple(map(tuple, timeline.waypoints))
        self.ctx.layers.start_run_layer(timeline.waypoints.tolist(), timeline.d_t_mm, own)
        self._trail = Trail()
        self._scales = {"x": {"time": False, "auto": False, "range": [0.0, timeline.duration_s]}}
        for plot in (self.cte_plot, self.velocity_plot):
            plot.scales = self._scales
        self.scrubber.max = max(until_s, 0.01)
        self.scrubber.disabled = False
        self.play_button.disabled = False
        self.rejoin_button.disabled = self.ctx.publisher.idle()
        self._clock.seek(at_s, time.monotonic())
        self._set_scrubber(at_s)
        self._draw(at_s)
        self._draw_cursor(at_s)

    def open(self, key: str) -> None:
        """Select and load a run from a link (`/?run=ID`); a bad id is said in the status."""
        try:
            self.load(key)
            self.choose(key)
        except (NotFound, Conflict) as exc:
            with self._lock:
                self._notice = f"Cannot replay run `{key}`: {exc}\n\n"
                self.status.content = self._notice

    def _on_load(self, event) -> None:
        key = self._options.get(self.choice.value)
        if key is None:
            raise NotFound("choose a recorded run first")
        self.load(key)

    # Controls ---------------------------------------------------------------------------------

    def play(self) -> None:
        with self._lock:
            self._clock.play(time.monotonic())
        self._wake.set()

    def pause(self) -> None:
        with self._lock:
            self._clock.pause(time.monotonic())
            self._set_scrubber(self._clock.position(time.monotonic()))

    def seek(self, t_s: float) -> None:
        """Show the timeline at t_s [s] (and play on from there if it plays)."""
        with self._lock:
            if self.timeline is None:
                return
            self._clock.seek(t_s, time.monotonic())
            self._draw(self._clock.position(time.monotonic()))
        self._wake.set()

    def position(self) -> float:
        with self._lock:
            return self._clock.position(time.monotonic())

    @property
    def playing(self) -> bool:
        with self._lock:
            return self._clock.playing

    def _on_play(self, event) -> None:
        if self.timeline is None:
            raise NotFound("replay a run first")
        (self.pause if self.playing else self.play)()

    def _on_speed(self, event) -> None:
        with self._lock:
            self._clock.set_speed(float(self.speed.value), time.monotonic())

    def _on_scrub(self, event) -> None:
        if not self._echo:
            self.seek(float(self.scrubber.value))

    def _set_scrubber(self, t_s: float) -> None:
        self._echo = True
        try:
            self.scrubber.value = round(t_s, 2)  # type: ignore[misc]  # viser's stubs
        finally:
            self._echo = False

    def _on_run_event(self, event: RunEvent) -> None:
        if event.kind in ("finished", "deleted", "started"):
            self._dirty.set()
        if event.kind == "deleted":
            self.timelines.forget(event.job_id)
        if event.kind == "started" and event.record is not None and event.record.realtime:
            with self._lock:  # a live run takes the robot and the run layer over
                self._clock.pause(time.monotonic())
                self._live_id = None
                self._unload()
            self.ctx.publisher.hold(False)

    # Drawing ----------------------------------------------------------------------------------

    def _loop(self) -> None:
        """Draw frames at REPLAY_HZ while playing, and the last one when it stops."""
        frame_s = 1.0 / REPLAY_HZ
        was_playing = False
        next_scrubber = 0.0
        while not self._stop.is_set():
            started = time.monotonic()
            with self._lock:
                if self.timeline is not None and (was_playing or self._clock.playing):
                    t_s = self._clock.position(started)
                    self._draw(t_s)
                    if started >= next_scrubber or not self._clock.playing:
                        next_scrubber = started + 1.0 / SCRUBBER_HZ
                        self._set_scrubber(t_s)
                was_playing = self.timeline is not None and self._clock.playing
            if not was_playing:
                self._wake.wait()
                self._wake.clear()
                continue
            self._stop.wait(max(0.0, frame_s - (time.monotonic() - started)))

    def _draw(self, t_s: float) -> None:
        """The robot, target and trail at t_s (call with the lock held)."""
        timeline = self.timeline
        assert timeline is not None
        i = timeline.index_at(t_s)
        if i == self._drawn_index:
            return
        layers = self.ctx.layers
        with layers.server.atomic():
            x, y = timeline.xy_mm[i]
            layers.place_robot(float(x), float(y), float(timeline.theta_rad[i]))
            if timeline.waypoint_index[i] != self._target_index:
                self._target_index = int(timeline.waypoint_index[i])
                layers.move_target(timeline.target(i))
            start = self._drawn_index
            if start is None or i < start:  # backwards: the trail up to here, afresh
                layers.scene.remove_by_name("/run/trail")
                self._trail = Trail()
                start = 0
            rows = np.append(np.arange(start, i, TRAIL_STRIDE_TICKS), i)
            self._trail.extend(timeline.xy_mm[rows])
            layers.draw_trail_chunks(self._trail.take_dirty())
        self._drawn_index = i
        self.frames_drawn += 1

    def _draw_cursor(self, t_s: float) -> None:
        """The error curves up to t_s: their end is the timeline's cursor."""
        timeline = self.timeline
        assert timeline is not None
        for plot, (t, v) in (
            (self.cte_plot, timeline.cross_track),
            (self.velocity_plot, timeline.velocity_error),
        ):
            k = int(np.searchsorted(t, t_s, side="right"))
            plot.data = plot_data(t[:k], v[:k])
