"""RunManager: the one owner of run state; the REST API and the browser scene both go through it.

A run is *batch* (simulated as fast as the kernel goes, on one of `workers` threads) or
*realtime*: simulated whole by the kernel, then played back on the player thread at `speed` ×
real time, one realtime run at a time, so that pause, resume and cancel act on the playback. A
cancelled (or, at shutdown, interrupted) playback keeps its log up to the tick it had reached;
its metrics are those of the run cut at that tick (the kernel re-run for that many ticks, so the
log is the first rows of the full one, bit for bit).

Statuses: ``queued -> running [<-> paused] -> done | failed | cancelled | interrupted``; a
queued run may also be cancelled, and runs left queued, running or paused when the server stops
are ``interrupted`` (also after a crash, when the next server starts).

Interface (all methods are thread-safe; they raise `InputError` for bad input, `NotFound`,
`Conflict` for an action that does not fit the status and `QueueFull`, from `app.errors`)::

    manager = RunManager(storage, workers=2, queue_size=64, publish_hz=60)
    manager.start() / manager.stop()            # stop interrupts what is left and joins threads
    record = manager.submit(waypoints, start_pose=None, params={"k2": 3.0},
                            velocity_window_s=0.05, realtime=True, speed=10, source="gui")
    # or manager.submit(preset="so", ...); record is the dict GET /api/runs/{id} returns
    manager.get(run_id); manager.list(limit=50, offset=0) -> (records, total)
    manager.pause(run_id); manager.resume(run_id); manager.cancel(run_id); manager.delete(run_id)
    manager.result(run_id) -> SimulationResult   # a stored run with its full trace (its trail)
    manager.log_path(run_id, "csv" | "json") -> Path
    unsubscribe = manager.subscribe(callback)   # or manager.unsubscribe(callback)

``callback(event: RunEvent)`` is called on the thread that caused the event (a request thread, a
worker or the player), so it must be quick and lock what it shares; an exception it raises is
logged and dropped. Event kinds:

- ``queued``, ``started``, ``status`` (paused or resumed), ``finished`` (done, failed, cancelled,
  interrupted), ``deleted``: `event.run` is the record as `get` returns it (after ``deleted``:
  the last one).
- ``pose`` (realtime runs only, at most `publish_hz` per second, only when the played tick has
  moved): `event.pose` is a `Pose`: the trace row of the tick reached, running averages of the
  run's metrics so far and `trail_xy_mm`, the positions passed since the previous pose event.
"""

from __future__ import annotations

import logging
import math
import threading
import time
import uuid
from collections import deque
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np

from app.errors import Conflict, NotFound, QueueFull
from app.events import EventQueue
from app.limits import LogLimits
from app.storage import Storage, now_iso
from hilare_core.cli.common import apply_assignments
from hilare_core.controller import ControllerParams
from hilare_core.errors import require, require_finite
from hilare_core.logs import write_log_csv, write_log_json
from hilare_core.paths import default_start_pose, validate_start_pose, validate_waypoints
from hilare_core.presets import get_preset
from hilare_core.robot import RobotSpec
from hilare_core.simulate import DEFAULT_VELOCITY_WINDOW_S, SimulationResult, simulate, timeout_s

logger = logging.getLogger(__name__)

ACTIVE_STATUSES = ("queued", "running", "paused")
FINAL_STATUSES = ("done", "failed", "cancelled", "interrupted")
SOURCES = ("api", "gui")
MIN_SPEED = 1.0
MAX_SPEED = 100.0
# Pose events carry the positions passed since the previous event, one every this many ticks.
TRAIL_STRIDE_TICKS = 10
# Columns of GET /api/runs: the record without its (possibly long) inputs.
_SUMMARY_COLUMNS = (
    "id", "created_at", "started_at", "finished_at", "status", "source", "realtime",
    "speed", "preset", "metrics", "error", "log_rows",
)  # fmt: skip
_LOG_WRITERS = {"csv": write_log_csv, "json": write_log_json}


def resolve_path(waypoints=None, preset: str | None = None, start_pose=None) -> tuple:
    """(waypoints (n, 2) [mm], start pose) from waypoints or a preset name, validated.

    The start pose defaults to the preset's, else to waypoint 0 facing waypoint 1.
    """
    if preset is not None:
        require(waypoints is None, "preset", "give either waypoints or a preset, not both")
        chosen = get_preset(preset)
        waypoints = chosen.waypoints
        start_pose = chosen.start_pose if start_pose is None else start_pose
    require(waypoints is not None, "waypoints", "are required unless a preset is given")
    points = validate_waypoints(waypoints)
    pose = default_start_pose(points) if start_pose is None else validate_start_pose(start_pose)
    return points, pose


def check_duration(points: np.ndarray, start_pose, v_r_mm_s: float, limit_s: float) -> None:
    """InputError unless a run on this path ends (at its timeout at the latest) within limit_s."""
    longest = timeout_s(points, start_pose, v_r_mm_s)
    require(
        longest <= limit_s,
        "waypoints",
        f"a run may last up to {longest:.0f} s (2 × path length / v_r + 20 s), longer than "
        f"this server's limit of {limit_s:g} s",
    )


@dataclass(frozen=True)
class Pose:
    """Where a realtime run is: the trace row of tick `t_s / dt_s` plus metrics so far.

    Attributes:
        t_s, x_mm, y_mm, theta_rad, v_mm_s, omega_rad_s, cross_track_error_mm: the trace row.
        waypoint_index: the current reference waypoint k (1 ... n_waypoints - 1).
        n_waypoints: waypoints in the path.
        avg_cross_track_error_mm: mean cross-track error up to this tick [mm].
        linear_velocity_error_mm_s: measured minus reference velocity, v_measured - v_r, with
            v_measured over the run's trailing velocity window [mm/s]; None until the window
            has filled.
        avg_linear_velocity_error_mm_s: mean |v_measured - v_r| so far [mm/s]; None likewise.
        command_velocity_error_mm_s: v_cmd - v_r, the constrained command's error [mm/s].
        progress: fraction of the run played, 0-1.
        trail_xy_mm: (m, 2) positions [mm] since the previous pose event, this one included.
    """

    t_s: float
    x_mm: float
    y_mm: float
    theta_rad: float
    v_mm_s: float
    omega_rad_s: float
    waypoint_index: int
    n_waypoints: int
    cross_track_error_mm: float
    avg_cross_track_error_mm: float
    linear_velocity_error_mm_s: float | None
    avg_linear_velocity_error_mm_s: float | None
    command_velocity_error_mm_s: float
    progress: float
    trail_xy_mm: np.ndarray

    def as_dict(self) -> dict:
        """JSON-ready: the trail as a list of [x, y]."""
        return {**asdict(self), "trail_xy_mm": self.trail_xy_mm.tolist()}


@dataclass(frozen=True)
class RunEvent:
    """What subscribers receive: `kind`, the run id and either the record or a pose."""

    kind: str
    run_id: str
    run: dict | None = None
    pose: Pose | None = None


class _RunningMetrics:
    """Per-tick running values of a simulated run's metrics, for the pose events.

    The velocity error is the core's `measured_velocity_mm_s` (design.md §4.7) minus v_r; the
    averages at the last tick equal the run's metrics.
    """

    def __init__(self, result: SimulationResult) -> None:
        ticks = np.arange(1, len(result.trace) + 1)
        v_r = result.params.v_r_mm_s
        self.avg_cte = np.cumsum(result.column("cross_track_error_mm")) / ticks
        self.command_error = result.column("v_cmd_mm_s") - v_r
        measured = result.measured_velocity_mm_s()
        # Row i is tick i + 1; the leading NaN rows are the ticks before the window filled.
        self.first_velocity_row = int(np.count_nonzero(np.isnan(measured)))
        error = measured[self.first_velocity_row :] - v_r
        self.velocity_error = error
        self.avg_velocity_error = np.cumsum(np.abs(error)) / np.arange(1, len(error) + 1)

    def pose(self, result: SimulationResult, shown: int, ticks: int) -> Pose:
        """The pose at `ticks` played, with the trail since `shown` ticks."""
        row = result.trace[ticks - 1]
        j = ticks - 1 - self.first_velocity_row
        trail_rows = np.append(np.arange(shown, ticks - 1, TRAIL_STRIDE_TICKS), ticks - 1)
        return Pose(
            t_s=float(row[0]),
            x_mm=float(row[1]),
            y_mm=float(row[2]),
            theta_rad=float(row[3]),
            v_mm_s=float(row[4]),
            omega_rad_s=float(row[5]),
            waypoint_index=int(row[10]),
            n_waypoints=len(result.waypoints),
            cross_track_error_mm=float(row[11]),
            avg_cross_track_error_mm=float(self.avg_cte[ticks - 1]),
            linear_velocity_error_mm_s=float(self.velocity_error[j]) if j >= 0 else None,
            avg_linear_velocity_error_mm_s=float(self.avg_velocity_error[j]) if j >= 0 else None,
            command_velocity_error_mm_s=float(self.command_error[ticks - 1]),
            progress=ticks / len(result.trace),
            trail_xy_mm=result.trace[trail_rows, 1:3],
        )


@dataclass
class _Run:
    """An active run: its inputs and, for realtime runs, the playback clock."""

    id: str
    status: str
    realtime: bool
    speed: float
    waypoints: np.ndarray
    start_pose: tuple[float, float, float]
    robot: RobotSpec
    params: ControllerParams
    velocity_window_s: float
    paused: bool = False
    cancel_requested: bool = False
    played_s: float = 0.0  # simulated time played before `anchor`
    anchor: float | None = None  # monotonic time the playback last started; None when held
    duration_s: float | None = None  # of the simulated run, once known
    finished: threading.Event = field(default_factory=threading.Event)

    def played(self, now: float) -> float:
        """Simulated seconds played at monotonic time `now`."""
        if self.anchor is None:
            return self.played_s
        return self.played_s + (now - self.anchor) * self.speed

    def hold(self, now: float) -> None:
        """Stop the playback clock where it is."""
        self.played_s = self.played(now)
        self.anchor = None

    def simulate(self, max_duration_s: float | None = None) -> SimulationResult:
        return simulate(
            self.waypoints,
            start_pose=self.start_pose,
            robot=self.robot,
            params=self.params,
            velocity_window_s=self.velocity_window_s,
            max_duration_s=max_duration_s,
        )


def _merge_poses(last: RunEvent, new: RunEvent) -> RunEvent | None:
    """Two poses of one run waiting for delivery become the newer with both trails."""
    if not (last.pose and new.pose and last.run_id == new.run_id):
        return None
    trail = np.concatenate([last.pose.trail_xy_mm, new.pose.trail_xy_mm])
    return replace(new, pose=replace(new.pose, trail_xy_mm=trail))


class RunManager:
    """Queue, worker threads, realtime player, status changes and subscribers of all runs."""

    def __init__(
        self,
        storage: Storage,
        *,
        workers: int = 2,
        queue_size: int = 64,
        publish_hz: float = 60.0,
        max_run_duration_s: float = 900.0,
        log_limits: LogLimits | None = None,
    ) -> None:
        self._storage = storage
        self._log_limits = log_limits
        self._n_workers = workers
        self._queue_size = queue_size
        self._frame_s = 1.0 / publish_hz
        self._max_run_duration_s = max_run_duration_s
        self._cond = threading.Condition()
        self._batch: deque[_Run] = deque()
        self._realtime: deque[_Run] = deque()
        self._active: dict[str, _Run] = {}
        self._threads: list[threading.Thread] = []
        self._stopping = False
        self._events = EventQueue("hilare-run-events", _merge_poses)

    # Lifecycle -----------------------------------------------------------------------------

    def start(self) -> None:
        """Mark runs a previous server left unfinished as interrupted; start the threads."""
        count = self._storage.interrupt_unfinished(
            "runs", ACTIVE_STATUSES, now_iso(), "the server stopped while the run was "
        )
        if count:
            logger.info("%d unfinished runs marked interrupted", count)
        self._events.start()
        targets = [self._batch_worker] * self._n_workers + [self._player]
        for i, target in enumerate(targets):
            thread = threading.Thread(target=target, name=f"hilare-run-{i}", daemon=True)
            thread.start()
            self._threads.append(thread)

    def stop(self) -> None:
        """Interrupt queued runs and the playback, let workers finish their run, join threads."""
        with self._cond:
            self._stopping = True
            left = [*self._batch, *self._realtime]
            self._batch.clear()
            self._realtime.clear()
            for run in left:
                self._set_final(run, "interrupted", error="the server stopped before it started")
            for run in self._active.values():
                run.hold(time.monotonic())
            self._cond.notify_all()
        for thread in self._threads:
            thread.join()
        self._threads.clear()
        self._events.close()

    # Submitting and reading ----------------------------------------------------------------

    def submit(
        self,
        waypoints=None,
        *,
        preset: str | None = None,
        start_pose=None,
        params: Mapping[str, float] | None = None,
        velocity_window_s: float = DEFAULT_VELOCITY_WINDOW_S,
        realtime: bool = False,
        speed: float = 1.0,
        source: str = "api",
    ) -> dict:
        """Validate and queue a run; returns its record (status `queued`).

        Args:
            waypoints: (n, 2) waypoints [mm], or None with `preset`.
            preset: a preset name; its waypoints and (unless `start_pose` is given) start pose.
            start_pose: (x [mm], y [mm], θ [rad]); default waypoint 0 facing waypoint 1.
            params: controller and robot fields by name (`hilare simulate --set`).
            velocity_window_s: trailing window of the measured linear velocity [s].
            realtime: play back at `speed` × real time (1-100) instead of as fast as possible.
            source: "api" or "gui".
        """
        require(source in SOURCES, "source", f"must be one of {', '.join(SOURCES)}, got {source!r}")
        speed = require_finite("speed", speed)
        require(
            MIN_SPEED <= speed <= MAX_SPEED,
            "speed",
            f"must be between {MIN_SPEED:g} and {MAX_SPEED:g} (× real time), got {speed:g}",
        )
        points, pose = resolve_path(waypoints, preset, start_pose)
        robot, ctrl = apply_assignments(dict(params or {}), RobotSpec(), ControllerParams())
        check_duration(points, pose, ctrl.v_r_mm_s, self._max_run_duration_s)
        if self._log_limits is not None:
            self._log_limits.check(timeout_s(points, pose, ctrl.v_r_mm_s), robot.dt_s)
        run = _Run(
            id=str(uuid.uuid4()),
            status="queued",
            realtime=bool(realtime),
            speed=speed,
            waypoints=points,
            start_pose=pose,
            robot=robot,
            params=ctrl,
            velocity_window_s=require_finite("velocity_window_s", velocity_window_s),
        )
        # The core's own checks of everything else (the velocity window): a one-tick run.
        run.simulate(max_duration_s=robot.dt_s / 2)
        row = {
            "id": run.id,
            "created_at": now_iso(),
            "status": "queued",
            "source": source,
            "realtime": run.realtime,
            "speed": speed,
            "preset": preset,
            "waypoints": points.tolist(),
            "start_pose": list(pose),
            "params": {**asdict(ctrl), **asdict(robot)},
            "velocity_window_s": run.velocity_window_s,
        }
        with self._cond:
            if self._stopping:
                raise Conflict("the server is shutting down")
            waiting = len(self._batch) + len(self._realtime)
            if waiting >= self._queue_size:
                raise QueueFull(f"the run queue is full ({waiting} runs waiting); retry later")
            self._storage.insert("runs", row)
            self._active[run.id] = run
            (self._realtime if run.realtime else self._batch).append(run)
            self._cond.notify_all()
            record = self._public(self._storage.get("runs", run.id))
            self._events.put(RunEvent("queued", run.id, run=record))
        return record

    def get(self, run_id: str) -> dict:
        """The run's record: inputs, status, timestamps, metrics, error, log links, progress."""
        row = self._storage.get("runs", run_id)
        if row is None:
            raise NotFound(f"no run {run_id!r}")
        with self._cond:
            return self._public(row)

    def list(self, limit: int = 50, offset: int = 0) -> tuple[list[dict], int]:
        """(run summaries newest first, total number of runs); summaries omit the inputs."""
        rows, total = self._storage.page("runs", limit, offset, _SUMMARY_COLUMNS)
        with self._cond:
            return [self._public(row) for row in rows], total

    def result(self, run_id: str) -> SimulationResult:
        """A stored run with its logged trace (cut where a cancelled run stopped)."""
        record = self._with_log(run_id)
        robot, params = apply_assignments(record["params"], RobotSpec(), ControllerParams())
        return SimulationResult(
            waypoints=np.array(record["waypoints"], dtype=np.float64),
            start_pose=tuple(record["start_pose"]),
            robot=robot,
            params=params,
            velocity_window_s=record["velocity_window_s"],
            trace=self._storage.load_trace(run_id),
            metrics=record["metrics"],
        )

    def log_path(self, run_id: str, fmt: str) -> Path:
        """The run's log as a "csv" or "json" file, written by hilare_core.logs on first use."""
        self._with_log(run_id)
        return self._storage.log_file(
            run_id, fmt, lambda path: _LOG_WRITERS[fmt](self.result(run_id), path)
        )

    # Control -------------------------------------------------------------------------------

    def pause(self, run_id: str) -> dict:
        """Hold a running realtime run's playback."""
        with self._cond:
            run = self._active_run(run_id, "pause", ("running",), realtime_only=True)
            run.hold(time.monotonic())
            run.paused = True
            return self._set_status(run, "paused", event="status")

    def resume(self, run_id: str) -> dict:
        """Continue a paused run's playback."""
        with self._cond:
            run = self._active_run(run_id, "resume", ("paused",))
            run.paused = False
            if run.duration_s is not None:
                run.anchor = time.monotonic()
            self._cond.notify_all()
            return self._set_status(run, "running", event="status")

    def cancel(self, run_id: str) -> dict:
        """Cancel a queued run, or a realtime run's playback (its log is kept up to there)."""
        with self._cond:
            run = self._active_run(run_id, "cancel", ACTIVE_STATUSES)
            if run.status == "queued":
                (self._realtime if run.realtime else self._batch).remove(run)
                return self._set_final(run, "cancelled", error=None)
            if not run.realtime:
                raise Conflict(f"run {run_id} is a running batch run; it cannot be cancelled")
            run.hold(time.monotonic())
            run.cancel_requested = True
            self._cond.notify_all()
        run.finished.wait()
        record = self.get(run_id)
        if record["status"] != "cancelled":
            raise Conflict(f"run {run_id} ended as {record['status']} before it was cancelled")
        return record

    def delete(self, run_id: str) -> None:
        """Remove a finished run's record and log files."""
        record = self.get(run_id)
        if record["status"] not in FINAL_STATUSES:
            raise Conflict(f"run {run_id} is {record['status']}; cancel it before deleting it")
        self._storage.delete("runs", run_id)
        self._storage.delete_logs(run_id)
        self._events.put(RunEvent("deleted", run_id, run=record))

    # Subscribers ---------------------------------------------------------------------------

    def subscribe(self, callback: Callable[[RunEvent], None]) -> Callable[[], None]:
        """Call `callback(event)` for every run event from now on; returns the unsubscriber."""
        self._events.subscribe(callback)
        return lambda: self.unsubscribe(callback)

    def unsubscribe(self, callback: Callable[[RunEvent], None]) -> None:
        """Stop calling `callback` (no error if it was not subscribed)."""
        self._events.unsubscribe(callback)

    # Threads -------------------------------------------------------------------------------

    def _next(self, queue: deque[_Run]) -> _Run | None:
        """Wait for the next run of `queue` and mark it running; None when stopping."""
        with self._cond:
            while not queue and not self._stopping:
                self._cond.wait()
            if self._stopping:
                return None
            run = queue.popleft()
            self._set_status(run, "running", event="started", started_at=now_iso())
        return run

    def _batch_worker(self) -> None:
        while (run := self._next(self._batch)) is not None:
            self._guarded(run, lambda r: self._finish(r, "done", r.simulate()))

    def _player(self) -> None:
        while (run := self._next(self._realtime)) is not None:
            self._guarded(run, lambda r: self._play(r, r.simulate()))

    def _guarded(self, run: _Run, work: Callable[[_Run], None]) -> None:
        """work(run); whatever goes wrong fails that run, not the thread."""
        try:
            work(run)
        except Exception as exc:
            logger.exception("run %s failed", run.id)
            if not run.finished.is_set():
                self._finish(run, "failed", None, error=f"{type(exc).__name__}: {exc}")

    def _play(self, run: _Run, result: SimulationResult) -> None:
        """Play the trace at speed × real time; publish a pose at most once per frame."""
        n_ticks = len(result.trace)
        dt_s = run.robot.dt_s
        metrics = _RunningMetrics(result)
        with self._cond:
            run.duration_s = n_ticks * dt_s
            if not run.paused and not run.cancel_requested:
                run.anchor = time.monotonic()
        shown = 0
        next_frame = time.monotonic()
        while True:
            with self._cond:
                while True:
                    now = time.monotonic()
                    if run.cancel_requested:
                        outcome = "cancelled"
                    elif self._stopping:
                        outcome = "interrupted"
                    elif not run.paused and now >= next_frame:
                        outcome = None
                    else:
                        self._cond.wait(None if run.paused else next_frame - now)
                        continue
                    break
                ticks = min(n_ticks, math.floor(run.played(now) / dt_s + 1e-9))
            if outcome is not None:
                break
            if ticks > shown:
                self._events.put(RunEvent("pose", run.id, pose=metrics.pose(result, shown, ticks)))
                shown = ticks
            if ticks == n_ticks:
                outcome = "done"
                break
            next_frame = now + self._frame_s
        if outcome == "done":
            self._finish(run, outcome, result)
            return
        # Keep the log up to the tick reached: the same run, cut there (at least one tick).
        ticks = max(1, ticks)
        cut = result if ticks == n_ticks else run.simulate(max_duration_s=(ticks - 0.5) * dt_s)
        error = "the server stopped during the playback" if outcome == "interrupted" else None
        self._finish(run, outcome, cut, error=error)

    def _finish(
        self, run: _Run, status: str, result: SimulationResult | None, error: str | None = None
    ) -> None:
        """Store the trace and the final status; wake whoever waits for the run."""
        fields = {}
        if result is not None:
            try:
                self._storage.save_trace(run.id, result.trace)
                fields = {"metrics": result.metrics, "log_rows": len(result.trace)}
            except OSError as exc:
                logger.exception("run %s: cannot write its log", run.id)
                status, error = "failed", f"cannot write the log: {exc}"
        with self._cond:
            self._set_final(run, status, error=error, **fields)

    # State (call with self._cond held) ----------------------------------------------------

    def _active_run(
        self, run_id: str, action: str, statuses: tuple[str, ...], realtime_only: bool = False
    ) -> _Run:
        run = self._active.get(run_id)
        status = run.status if run else self.get(run_id)["status"]
        if run is None or status not in statuses:
            raise Conflict(f"cannot {action} run {run_id}: it is {status}")
        if realtime_only and not run.realtime:
            raise Conflict(f"cannot {action} run {run_id}: it is a batch run, not a realtime one")
        return run

    def _set_status(self, run: _Run, status: str, event: str, **fields) -> dict:
        """Store the status (and fields), publish `event` with the new record, return it."""
        run.status = status
        self._storage.update("runs", run.id, status=status, **fields)
        if status in FINAL_STATUSES:
            del self._active[run.id]
            run.finished.set()
        record = self._public(self._storage.get("runs", run.id))
        self._events.put(RunEvent(event, run.id, run=record))
        return record

    def _set_final(self, run: _Run, status: str, error: str | None, **fields) -> dict:
        return self._set_status(
            run, status, event="finished", finished_at=now_iso(), error=error, **fields
        )

    def _public(self, row: dict) -> dict:
        """A stored row as the API shows it: plus url, log links and progress; no `seq`."""
        run_id = row["id"]
        url = f"/api/runs/{run_id}"
        run = self._active.get(run_id)
        if row["status"] == "done":
            progress = 1.0
        elif run is not None and run.duration_s:
            progress = min(1.0, run.played(time.monotonic()) / run.duration_s)
        elif row["status"] in ACTIVE_STATUSES:
            progress = 0.0
        else:
            progress = None
        logs = (
            {fmt: f"{url}/log.{fmt}" for fmt in _LOG_WRITERS}
            if row["log_rows"] is not None
            else None
        )
        return {**row, "url": url, "logs": logs, "progress": progress}

    def _with_log(self, run_id: str) -> dict:
        record = self.get(run_id)
        if record["log_rows"] is None:
            raise Conflict(f"run {run_id} is {record['status']} and has no log")
        return record
