"""What the scene shows of a realtime run while it plays: pose, trail, plot series, status.

`LivePlayback` is fed the RunManager's events and read by the scene's publisher; it holds no
lock of its own (its owner, `SceneModel`, does).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from app.playback import Pose
from app.records import RunRecord
from app.run_request import RunEvent

# Trail points closer than this to the previous one are dropped [mm] (the dots drawn are
# larger, so the trail looks continuous).
TRAIL_SPACING_MM = 1.5
# The trail is drawn as nodes of at most this many points, so that an update re-sends only the
# newest chunk.
TRAIL_CHUNK_POINTS = 64
# Plot series keep at most this many points; beyond it every other point is dropped.
MAX_PLOT_POINTS = 1200


class PlotSeries:
    """(t, value) pairs for a live plot, thinned to at most `max_points` by halving."""

    def __init__(self, max_points: int = MAX_PLOT_POINTS) -> None:
        self.max_points = max_points
        self._t: list[float] = []
        self._v: list[float] = []
        self._stride = 1
        self._skipped = 0

    def append(self, t: float, value: float) -> None:
        """Add a point (every `stride`-th once thinned)."""
        self._skipped += 1
        if self._skipped < self._stride:
            return
        self._skipped = 0
        self._t.append(t)
        self._v.append(value)
        if len(self._t) > self.max_points:
            self._t, self._v = self._t[::2], self._v[::2]
            self._stride *= 2

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        return np.array(self._t, dtype=np.float64), np.array(self._v, dtype=np.float64)

    def __len__(self) -> int:
        return len(self._t)


class Trail:
    """The positions a run has passed [mm], thinned by spacing and kept in chunks."""

    def __init__(self, spacing_mm: float = TRAIL_SPACING_MM, chunk: int = TRAIL_CHUNK_POINTS):
        self.spacing_mm = spacing_mm
        self.chunk = chunk
        self.chunks: list[list[tuple[float, float]]] = []
        self._dirty: set[int] = set()

    def extend(self, points_mm: np.ndarray) -> None:
        """Add positions in order; a full chunk starts the next one at its last point."""
        for x, y in np.asarray(points_mm, dtype=np.float64).reshape(-1, 2):
            if self.chunks:
                last = self.chunks[-1][-1]
                if np.hypot(x - last[0], y - last[1]) < self.spacing_mm:
                    continue
                if len(self.chunks[-1]) >= self.chunk:
                    self.chunks.append([last])
            else:
                self.chunks.append([])
            self.chunks[-1].append((float(x), float(y)))
            self._dirty.add(len(self.chunks) - 1)

    def take_dirty(self) -> list[tuple[int, np.ndarray]]:
        """(chunk index, (n, 2) points) of the chunks changed since the last call."""
        dirty = sorted(self._dirty)
        self._dirty.clear()
        return [(i, np.array(self.chunks[i])) for i in dirty]

    def mark_all_dirty(self) -> None:
        """Every chunk is to be drawn again."""
        self._dirty = set(range(len(self.chunks)))

    def points(self) -> np.ndarray:
        """All positions, (n, 2) [mm]."""
        joined = [p for i, chunk in enumerate(self.chunks) for p in chunk[1 if i else 0 :]]
        return np.array(joined, dtype=np.float64).reshape(-1, 2)


@dataclass
class LivePlayback:
    """The realtime run the scene follows (the newest to start) and what it has shown."""

    run_id: str | None = None
    record: RunRecord | None = None
    pose: Pose | None = None
    trail: Trail = field(default_factory=Trail)
    true_trail: Trail = field(default_factory=Trail)  # drawn only for a disturbed run
    cross_track: PlotSeries = field(default_factory=PlotSeries)
    velocity: PlotSeries = field(default_factory=PlotSeries)  # |v − v_r|, like the metric
    pose_dirty: bool = False
    plots_dirty: bool = False
    status_dirty: bool = False
    restarted: bool = False

    def apply(self, event: RunEvent) -> bool:
        """Take one RunManager event; True if it concerns the followed run (or starts one)."""
        if event.kind == "started" and event.record and event.record.realtime:
            self.run_id = event.job_id
            self.record = event.record
            self.pose = None
            self.trail = Trail()
            self.true_trail = Trail()
            self.cross_track = PlotSeries()
            self.velocity = PlotSeries()
            self.restarted = self.status_dirty = self.plots_dirty = True
            return True
        if event.job_id != self.run_id:
            return False
        if event.kind == "pose" and event.pose is not None:
            pose = event.pose
            self.pose = pose
            self.trail.extend(pose.trail_xy_mm)
            if pose.disturbed and pose.true_trail_xy_mm is not None:
                self.true_trail.extend(pose.true_trail_xy_mm)
            self.cross_track.append(pose.t_s, pose.cross_track_error_mm)
            if pose.linear_velocity_error_mm_s is not None:
                self.velocity.append(pose.t_s, abs(pose.linear_velocity_error_mm_s))
            self.pose_dirty = self.plots_dirty = True
        elif event.record is not None:
            self.record = event.record
            self.status_dirty = self.plots_dirty = True
        return True

    @property
    def status(self) -> str | None:
        return None if self.record is None else self.record.status
