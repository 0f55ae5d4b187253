"""Replaying recorded runs: a run's stored trace as a `Timeline`, the `ReplayClock` that plays
it, and the `Timelines` the Replay and Compare tabs choose from.

A timeline is read from the stored 1 ms trace (no re-simulation) or from an uploaded
trajectory scored by `hilare_core.evaluate`; the scene draws it at most at REPLAY_HZ, each
frame showing the trace row at the clock's time, so what the page receives is the trace
decimated to its frame rate. Nothing here touches viser: the panels draw.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from app.records import RunSummary
from hilare_core.evaluate import SampledScore, Trajectory
from hilare_core.results import SimulationResult

# Frames drawn per second while a timeline plays (viser sends at most ~57 frames/s).
REPLAY_HZ = 60.0
# The error curves of a timeline keep at most this many points.
CURVE_POINTS = 600
MIN_REPLAY_SPEED, MAX_REPLAY_SPEED = 0.1, 50.0
# Stored runs' timelines kept in memory, the most recently chosen.
CACHED_TIMELINES = 8


def thin(t_s: np.ndarray, values: np.ndarray, points: int = CURVE_POINTS):
    """(t, value) without NaN values, at most `points` of them, evenly strided."""
    keep = np.isfinite(values)
    t_s, values = t_s[keep], values[keep]
    stride = max(1, math.ceil(len(t_s) / points))
    return t_s[::stride], values[::stride]


@dataclass(frozen=True)
class Timeline:
    """A recorded run to replay or compare, sample by sample.

    Attributes:
        key: the run id, or `upload:<file name>` for an uploaded trajectory.
        label: how the Replay and Compare tabs list it.
        t_s: (n,) sample times [s], increasing.
        xy_mm: (n, 2) positions [mm]; theta_rad: (n,) headings [rad].
        waypoint_index: (n,) the reference waypoint k of each sample.
        waypoints: (m, 2) the path [mm]; d_t_mm: its switching distance d_T.
        cross_track: (t [s], e [mm]) thinned; velocity_error: (t [s], v - v_r [mm/s]) thinned.
        metrics: the run's metrics (keys of `hilare simulate --json`).
    """

    key: str
    label: str
    t_s: np.ndarray
    xy_mm: np.ndarray
    theta_rad: np.ndarray
    waypoint_index: np.ndarray
    waypoints: np.ndarray
    d_t_mm: float
    cross_track: tuple[np.ndarray, np.ndarray]
    velocity_error: tuple[np.ndarray, np.ndarray]
    metrics: dict = field(default_factory=dict)

    @property
    def duration_s(self) -> float:
        return float(self.t_s[-1])

    def index_at(self, t_s: float) -> int:
        """The last sample at or before t_s (the first one before it starts)."""
        i = int(np.searchsorted(self.t_s, t_s + 1e-12, side="right")) - 1
        return min(max(i, 0), len(self.t_s) - 1)

    def target(self, index: int) -> tuple[float, float]:
        """The waypoint sample `index` steers to [mm]."""
        k = min(int(self.waypoint_index[index]), len(self.waypoints) - 1)
        return float(self.waypoints[k, 0]), float(self.waypoints[k, 1])

    @classmethod
    def from_result(cls, key: str, label: str, result: SimulationResult) -> Timeline:
        """A stored run's timeline from its trace."""
        t_s = result.column("t_s")
        velocity = result.measured_velocity_mm_s() - result.params.v_r_mm_s
        return cls(
            key=key,
            label=label,
            t_s=t_s,
            xy_mm=np.column_stack([result.column("x_mm"), result.column("y_mm")]),
            theta_rad=result.column("theta_rad"),
            waypoint_index=result.column("waypoint_index").astype(np.int64),
            waypoints=np.asarray(result.waypoints, dtype=np.float64),
            d_t_mm=result.params.d_t_mm,
            cross_track=thin(t_s, result.column("cross_track_error_mm")),
            velocity_error=thin(t_s, velocity),
            metrics=dict(result.metrics),
        )

    @classmethod
    def from_trajectory(
        cls,
        key: str,
        label: str,
        trajectory: Trajectory,
        score: SampledScore,
        waypoints: np.ndarray,
        d_t_mm: float,
        v_r_mm_s: float,
    ) -> Timeline:
        """An uploaded trajectory scored by `evaluate_trajectory` (without a start pose, so its
        per-point arrays are the samples'); a log without headings faces its motion."""
        xy = trajectory.xy_mm
        theta = trajectory.theta_rad
        if theta is None:
            step = np.diff(xy, axis=0, append=xy[-1:] + (xy[-1:] - xy[-2:-1]))
            theta = np.unwrap(np.arctan2(step[:, 1], step[:, 0]))
        index = np.maximum(score.waypoint_index, 1)
        return cls(
            key=key,
            label=label,
            t_s=trajectory.t_s,
            xy_mm=xy,
            theta_rad=theta,
            waypoint_index=index,
            waypoints=np.asarray(waypoints, dtype=np.float64),
            d_t_mm=d_t_mm,
            cross_track=thin(trajectory.t_s, score.cross_track_error_mm),
            velocity_error=thin(trajectory.t_s, score.measured_velocity_mm_s - v_r_mm_s),
            metrics=dict(score.metrics),
        )


class ReplayClock:
    """Where a replay is in its timeline: play, pause, speed, seek; `now` is monotonic time.

    Not thread-safe by itself: its owner locks it.
    """

    def __init__(self, duration_s: float = 0.0) -> None:
        self.duration_s = duration_s
        self.speed = 1.0
        self._position_s = 0.0  # at `_anchor`, or where it is held
        self._anchor: float | None = None  # monotonic time it started playing; None: held

    @property
    def playing(self) -> bool:
        return self._anchor is not None

    def position(self, now: float) -> float:
        """The timeline's time [s] at `now`; reaching the end holds it there."""
        if self._anchor is None:
            return self._position_s
        t = self._position_s + (now - self._anchor) * self.speed
        if t >= self.duration_s:
            self._position_s, self._anchor = self.duration_s, None
            return self.duration_s
        return t

    def play(self, now: float) -> None:
        """Play from where it is (from the start once it has reached the end)."""
        if self._anchor is None:
            if self._position_s >= self.duration_s:
                self._position_s = 0.0
            self._anchor = now

    def pause(self, now: float) -> None:
        self._position_s = self.position(now)
        self._anchor = None

    def seek(self, t_s: float, now: float) -> None:
        """Jump to t_s (clamped to the timeline), playing on if it played."""
        self._position_s = min(max(float(t_s), 0.0), self.duration_s)
        if self._anchor is not None:
            self._anchor = now

    def set_speed(self, speed: float, now: float) -> None:
        """× real time, MIN_REPLAY_SPEED to MAX_REPLAY_SPEED; the position is kept."""
        self._position_s = self.position(now)
        if self._anchor is not None:
            self._anchor = now
        self.speed = min(max(float(speed), MIN_REPLAY_SPEED), MAX_REPLAY_SPEED)


class Timelines:
    """The timelines to choose from: stored runs (read from the RunManager when chosen) and
    uploaded trajectories (kept in memory until the server stops); thread-safe."""

    def __init__(
        self, result: Callable[[str], SimulationResult], label: Callable[[str], str]
    ) -> None:
        """result(run_id): the stored run; label(run_id): how to list it."""
        self._result = result
        self._label = label
        self._lock = threading.Lock()
        self._uploads: dict[str, Timeline] = {}
        self._cache: dict[str, Timeline] = {}

    def add_upload(self, timeline: Timeline) -> None:
        with self._lock:
            self._uploads[timeline.key] = timeline

    def uploads(self) -> list[Timeline]:
        with self._lock:
            return list(self._uploads.values())

    def get(self, key: str) -> Timeline:
        """The timeline of a run id or an upload key (NotFound / Conflict from the manager)."""
        with self._lock:
            found = self._uploads.get(key) or self._cache.get(key)
        if found is not None:
            return found
        timeline = Timeline.from_result(key, self._label(key), self._result(key))
        with self._lock:
            kept = list(self._cache.items())[: CACHED_TIMELINES - 1]
            self._cache = {key: timeline, **dict(kept)}
        return timeline

    def forget(self, key: str) -> None:
        """Drop a deleted run from the cache."""
        with self._lock:
            self._cache.pop(key, None)


def choices(records: list[RunSummary], uploads: list[Timeline], label) -> dict[str, str]:
    """Dropdown label -> key: uploads first, then the stored runs that have a log."""
    options = {f"upload · {t.label}": t.key for t in uploads}
    options.update({label(r): r.id for r in records if r.log_rows is not None})
    return options
