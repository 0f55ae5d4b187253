"""The live view of realtime runs: it follows the RunManager and moves the robot in the scene.

`Publisher` owns the `LivePlayback` of the run it follows (the newest realtime run to start),
behind its own lock: the RunManager's events thread feeds it, and its own thread draws it: the
robot as soon as a pose arrives but at most once per frame (`publish_hz`, ≤ 60), the trail at
TRAIL_HZ (a redrawn node costs the client more than a move), and every PLOT_HZ it calls the
panels' `tick()`, where they read `take_plot_update()` and refresh their texts and plots.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from app.errors import Conflict
from app.jobs import ACTIVE_STATUSES, FINAL_STATUSES
from app.playback import Pose
from app.records import RunRecord
from app.run_request import RunEvent
from app.runs import RunManager
from app.scene.layers import TRUE_TRAIL_COLOR, SceneLayers
from app.scene.live import LivePlayback

logger = logging.getLogger(__name__)

PLOT_HZ = 8.0
TRAIL_HZ = 15.0


@dataclass(frozen=True)
class PlotUpdate:
    """What changed in the followed run since the last `take_plot_update`.

    Attributes:
        record: the run's record (as RunManager.get returns it).
        pose: its newest pose, or None before the first.
        cross_track, velocity: (t [s], value) arrays of the live plots.
        status_changed: the record's status changed.
    """

    record: RunRecord
    pose: Pose | None
    cross_track: tuple[np.ndarray, np.ndarray]
    velocity: tuple[np.ndarray, np.ndarray]
    status_changed: bool


class Publisher:
    """Follows realtime runs and draws them through `SceneLayers`."""

    def __init__(
        self,
        layers: SceneLayers,
        runs: RunManager,
        *,
        publish_hz: float = 60.0,
        drawn_waypoints: Callable[[], list] = list,
    ) -> None:
        """drawn_waypoints(): the path the scene shows, [[x, y], ...] [mm]; a run on another
        path gets its own path drawn."""
        self._layers = layers
        self._runs = runs
        self._drawn_waypoints = drawn_waypoints
        self._frame_s = 1.0 / min(publish_hz, 60.0)
        self._lock = threading.Lock()
        self._playback = LivePlayback()
        self._stop = threading.Event()
        self._wake = threading.Event()  # a pose or status of the followed run has arrived
        self._thread: threading.Thread | None = None
        self._ticks: Sequence[Callable[[], None]] = ()
        self._target_index: int | None = None
        self._held = False  # the Replay tab is scrubbing the followed run: draw nothing

    def hold(self, held: bool) -> None:
        """Stop drawing the followed run (the Replay tab scrubs it), or draw it again, whole:
        the caller has removed what it drew of the trail."""
        with self._lock:
            self._held = held
            if not held:
                playback = self._playback
                playback.trail.mark_all_dirty()
                playback.true_trail.mark_all_dirty()
                playback.pose_dirty = playback.pose is not None
                self._target_index = None
        self._wake.set()

    def start(self, ticks: Sequence[Callable[[], None]] = ()) -> None:
        """Follow the runs; call each of `ticks` at PLOT_HZ on the publisher thread."""
        self._ticks = tuple(ticks)
        self._runs.subscribe(self._on_run_event)
        self._thread = threading.Thread(target=self._publish, name="hilare-scene", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._runs.unsubscribe(self._on_run_event)
        self._stop.set()
        self._wake.set()
        if self._thread is not None:
            self._thread.join()

    # Reading the followed run ---------------------------------------------------------------

    def idle(self) -> bool:
        """No followed run is queued, running or paused."""
        with self._lock:
            return self._playback.status not in ACTIVE_STATUSES

    def followed(self) -> tuple[str, str]:
        """(id, status) of the run being played, or Conflict."""
        with self._lock:
            run_id, status = self._playback.run_id, self._playback.status
        if run_id is None or status is None or status in FINAL_STATUSES:
            raise Conflict("no run is playing")
        return run_id, status

    def take_plot_update(self) -> PlotUpdate | None:
        """The followed run's plots, pose and record if they changed since the last call."""
        with self._lock:
            playback = self._playback
            if playback.record is None or not (playback.plots_dirty or playback.status_dirty):
                return None
            update = PlotUpdate(
                record=playback.record,
                pose=playback.pose,
                cross_track=playback.cross_track.arrays(),
                velocity=playback.velocity.arrays(),
                status_changed=playback.status_dirty,
            )
            playback.plots_dirty = playback.status_dirty = False
        return update

    # Threads --------------------------------------------------------------------------------

    def _on_run_event(self, event: RunEvent) -> None:
        """RunManager events (its delivery thread): the followed run's wake the publisher."""
        with self._lock:
            concerned = self._playback.apply(event)
        if concerned:
            self._wake.set()

    def _publish(self) -> None:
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
                    for tick in self._ticks:
                        tick()
            except Exception:
                logger.exception("scene publisher failed; going on")

    def _publish_frame(self) -> None:
        with self._lock:
            if self._held:
                return
            playback = self._playback
            restarted, record = playback.restarted, playback.record
            pose = playback.pose if playback.pose_dirty else None
            playback.restarted = playback.pose_dirty = False
        if restarted and record is not None:
            own = self._drawn_waypoints() == [list(p) for p in record.waypoints]
            self._layers.start_run_layer(record.waypoints, record.params["d_t_mm"], own)
            self._target_index = None
        if pose is None or record is None:
            return
        with self._layers.server.atomic():
            self._layers.place_robot(*pose.robot_pose())  # a disturbed run's true pose
            if pose.waypoint_index != self._target_index:
                self._target_index = pose.waypoint_index
                waypoints = record.waypoints
                self._layers.move_target(waypoints[min(pose.waypoint_index, len(waypoints) - 1)])

    def _publish_trail(self) -> None:
        with self._lock:
            if self._held:
                chunks, true_chunks = [], []
            else:
                chunks = self._playback.trail.take_dirty()
                true_chunks = self._playback.true_trail.take_dirty()
        if chunks or true_chunks:
            with self._layers.server.atomic():
                self._layers.draw_trail_chunks(chunks)
                self._layers.draw_trail_chunks(true_chunks, "/run/true_trail", TRUE_TRAIL_COLOR)
