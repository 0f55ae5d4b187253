"""RunManager: the one owner of run state; the REST API and the browser scene both go through it.

A run is *batch* (simulated as fast as the kernel goes, on one of `workers` threads) or
*realtime*: simulated whole by the kernel, then played back on the player thread at `speed` ×
real time, one realtime run at a time, so that pause, resume and cancel act on the playback. A
cancelled (or, at shutdown, interrupted) playback keeps its log up to the tick it had reached;
its metrics are those of the run cut at that tick (the kernel re-run for that many ticks, so the
log is the first rows of the full one, bit for bit). The rows played are also appended to a
partial trace as the playback goes (every `FLUSH_S` of wall time), so a server that is killed
leaves them: at the next start they become the `interrupted` run's log (with no metrics).

Its lifecycle (statuses, queue, cancel and wait, subscribers, stop) is `app.jobs.JobManager`'s;
runs add pause and resume (realtime runs only), delete, the stored result and its logs.

Interface (all methods are thread-safe; they raise `InputError` for bad input, `NotFound`,
`Conflict` for an action that does not fit the status and `QueueFull`, from `app.errors`)::

    manager = RunManager(storage, workers=2, queue_size=64, publish_hz=60)
    manager.start() / manager.stop()            # stop interrupts what is left and joins threads
    record = manager.submit(waypoints, start_pose=None, params={"k2": 3.0},
                            velocity_window_s=0.05, realtime=True, speed=10, source="gui",
                            disturbance="experiment", seed=7)
    # or manager.submit(preset="so", ...); record is the dict GET /api/runs/{id} returns
    manager.get(run_id); manager.list(limit=50, offset=0) -> (records, total)
    manager.pause(run_id); manager.resume(run_id); manager.cancel(run_id); manager.delete(run_id)
    manager.result(run_id) -> SimulationResult   # a stored run with its full trace (its trail)
    manager.live(run_id) -> (SimulationResult, played_s)   # a realtime run being played back
    manager.log_path(run_id, "csv" | "json" | "mcap") -> Path
    manager.scenario(run_id) -> Scenario       # the setup that reproduces a stored run
    unsubscribe = manager.subscribe(callback)   # or manager.unsubscribe(callback)

``callback(event: RunEvent)`` is called on the events thread, so it must be quick and lock what
it shares; an exception it raises is logged and dropped. Event kinds:

- ``queued``, ``started``, ``status`` (paused or resumed), ``finished`` (done, failed, cancelled,
  interrupted), ``deleted``: `event.record` is the record as `get` returns it (after
  ``deleted``: the last one).
- ``pose`` (realtime runs only, at most `publish_hz` per second, only when the played tick has
  moved): `event.pose` is an `app.playback.Pose`: the trace row of the tick reached, running
  averages of the run's metrics so far and `trail_xy_mm`, the positions passed since the
  previous pose event.
"""

from __future__ import annotations

import logging
import math
import time
from pathlib import Path

import numpy as np

from app.errors import Conflict, InsufficientStorage, StorageUnavailable
from app.jobs import (
    ACTIVE_STATUSES,
    FINAL_STATUSES,
    JobManager,
    JobStatus,
)
from app.limits import LogLimits
from app.playback import RunningMetrics
from app.records import RunRecord, RunSummary
from app.run_request import BATCH, REALTIME, Run, RunEvent, merge_poses, new_run
from app.storage import Storage
from hilare_core.controller import ControllerParams
from hilare_core.disturbance import get_disturbance
from hilare_core.logs import write_log_csv, write_log_json
from hilare_core.maps import ObstacleMap, parse_map
from hilare_core.mcap_log import write_log_mcap
from hilare_core.parameters import apply_assignments
from hilare_core.results import SimulationResult
from hilare_core.robot import RobotSpec
from hilare_core.scenario import Scenario, parse_controller

FLUSH_S = 0.5  # wall time between appends to a realtime run's partial trace
# Columns of GET /api/runs: the record without its (possibly long) inputs.
_SUMMARY_COLUMNS = (
    "id", "created_at", "started_at", "finished_at", "status", "source", "realtime",
    "speed", "preset", "metrics", "error", "log_rows", "seed",
)  # fmt: skip
_LOG_WRITERS = {"csv": write_log_csv, "json": write_log_json, "mcap": write_log_mcap}
# Columns NULL in runs stored before they existed.
_ADDED = frozenset({"seed", "disturbance", "controller"})

logger = logging.getLogger(__name__)


def _map(record: RunRecord) -> ObstacleMap | None:
    return None if record.map is None else parse_map(record.map, "map")


class RunManager(JobManager[Run, RunEvent, RunRecord]):
    """Batch workers, the realtime player, pause and resume, logs and deletion of runs."""

    table = "runs"
    noun = "run"
    queue_full = "the run queue is full ({waiting} runs waiting); retry later"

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
        super().__init__(
            storage, queue_size=queue_size, pools={BATCH: workers, REALTIME: 1}, merge=merge_poses
        )
        self._log_limits = log_limits
        self._frame_s = 1.0 / publish_hz
        self._max_run_duration_s = max_run_duration_s

    # Submitting and reading ----------------------------------------------------------------

    def submit(self, waypoints=None, **request) -> RunRecord:
        """Validate and queue a run (`app.run_request.new_run` gives the arguments); returns
        its record (status `queued`)."""
        run, row = new_run(
            waypoints,
            max_run_duration_s=self._max_run_duration_s,
            log_limits=self._log_limits,
            **request,
        )
        return self._enqueue(run, row)

    def result(self, run_id: str) -> SimulationResult:
        """A stored run with its logged trace (cut where a cancelled run stopped)."""
        record = self._with_log(run_id)
        robot, params = apply_assignments(record.params, RobotSpec(), ControllerParams())
        return SimulationResult(
            waypoints=np.array(record.waypoints, dtype=np.float64),
            start_pose=record.start_pose,
            robot=robot,
            params=params,
            velocity_window_s=record.velocity_window_s,
            trace=self._storage.load_trace(run_id),
            metrics=record.metrics or {},
            disturbance=get_disturbance(record.disturbance),
            seed=record.seed,
            drawn=record.drawn,
            controller=parse_controller(record.controller, "controller"),
        )

    def live(self, run_id: str) -> tuple[SimulationResult, float]:
        """A realtime run being played back: its simulated run and the seconds played so far
        (the scene scrubs back over them); Conflict for any other run."""
        with self._cond:
            run = self._active.get(run_id)
            if run is None or run.result is None:
                raise Conflict(f"run {run_id} is not being played back")
            return run.result, min(run.played(time.monotonic()), run.duration_s or 0.0)

    def log_path(self, run_id: str, fmt: str) -> Path:
        """The run's log as a "csv", "json" or "mcap" file, written by the core's writer on
        first use (the MCAP log with the run's obstacle map, when it has one)."""
        record = self._with_log(run_id)
        if fmt == "mcap":
            return self._storage.log_file(
                run_id, fmt, lambda path: write_log_mcap(self.result(run_id), path, _map(record))
            )
        return self._storage.log_file(
            run_id, fmt, lambda path: _LOG_WRITERS[fmt](self.result(run_id), path)
        )

    def scenario(self, run_id: str) -> Scenario:
        """The scenario that reproduces a stored run (path, platform, robot, params, window)."""
        return Scenario.from_result(self.result(run_id), _map(self.get(run_id)))

    # Control -------------------------------------------------------------------------------

    def pause(self, run_id: str) -> RunRecord:
        """Hold a running realtime run's playback."""
        with self._cond:
            run = self._realtime_run(run_id, "pause", {JobStatus.RUNNING})
            run.hold(time.monotonic())
            run.paused = True
            return self._set_status(run, JobStatus.PAUSED, "status")

    def resume(self, run_id: str) -> RunRecord:
        """Continue a paused run's playback."""
        with self._cond:
            run = self._active_job(run_id, "resume", {JobStatus.PAUSED})
            run.paused = False
            if run.duration_s is not None:
                run.anchor = time.monotonic()
            self._cond.notify_all()
            return self._set_status(run, JobStatus.RUNNING, "status")

    def delete(self, run_id: str) -> None:
        """Remove a finished run's record and log files."""
        record = self.get(run_id)
        if record.status not in FINAL_STATUSES:
            raise Conflict(f"run {run_id} is {record.status}; cancel it before deleting it")
        self._storage.delete_run(run_id)
        self._events.put(RunEvent("deleted", run_id, record))

    def start(self) -> None:
        """Recover the partial traces of runs a killed server left playing, then start."""
        for run_id in self._storage.partial_run_ids():
            row = self._storage.get("runs", run_id)
            if row is not None and row["status"] in ACTIVE_STATUSES and row["log_rows"] is None:
                rows = self._storage.recover_partial(run_id)
                self._storage.update("runs", run_id, log_rows=rows)
            else:
                self._storage.discard_partial(run_id)
        super().start()

    # Hooks of the job lifecycle ------------------------------------------------------------

    def _event(self, kind: str, job_id: str, record: RunRecord | None) -> RunEvent:
        return RunEvent(kind, job_id, record)

    def _list_columns(self) -> tuple[str, ...]:
        return _SUMMARY_COLUMNS

    def _request_cancel(self, job: Run) -> None:
        if not job.realtime:
            raise Conflict(f"run {job.id} is a running batch run; it cannot be cancelled")
        job.hold(time.monotonic())
        job.cancel_requested = True

    def _on_stop(self, job: Run) -> None:
        job.hold(time.monotonic())

    def _execute(self, job: Run) -> None:
        if job.realtime:
            self._play(job, job.simulate())
        else:
            self._finish(job, JobStatus.DONE, job.simulate())

    def _record(self, row: dict) -> RunRecord:
        return RunRecord.model_validate(self._public(row))

    def _summary(self, row: dict) -> RunSummary:
        return RunSummary.model_validate(self._public(row))

    def _public(self, row: dict) -> dict:
        """A stored row plus url, log links and progress."""
        run_id = row["id"]
        url = f"/api/runs/{run_id}"
        run = self._active.get(run_id)
        if row["status"] == JobStatus.DONE:
            progress: float | None = 1.0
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
        public = {**row, "url": url, "logs": logs, "progress": progress}
        # Runs stored before disturbances existed were ideal runs of seed 0 (the defaults).
        return {
            key: value for key, value in public.items() if value is not None or key not in _ADDED
        }

    # The player ----------------------------------------------------------------------------

    def _play(self, run: Run, result: SimulationResult) -> None:
        """Play the trace at speed × real time; publish a pose at most once per frame."""
        n_ticks = len(result.trace)
        dt_s = run.robot.dt_s
        metrics = RunningMetrics(result)
        with self._cond:
            run.duration_s = n_ticks * dt_s
            run.result = result
            if not run.paused and not run.cancel_requested:
                run.anchor = time.monotonic()
        shown = flushed = 0
        next_frame = next_flush = time.monotonic()
        while True:
            with self._cond:
                while True:
                    now = time.monotonic()
                    if run.cancel_requested:
                        outcome: JobStatus | None = JobStatus.CANCELLED
                    elif self._stopping:
                        outcome = JobStatus.INTERRUPTED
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
            if shown > flushed and now >= next_flush:
                flushed = self._flush(run, result.trace, flushed, shown)
                next_flush = now + FLUSH_S
            if ticks == n_ticks:
                outcome = JobStatus.DONE
                break
            next_frame = now + self._frame_s
        if outcome == JobStatus.DONE:
            self._finish(run, outcome, result)
            return
        # Keep the log up to the tick reached: the same run, cut there (at least one tick).
        ticks = max(1, ticks)
        cut = result if ticks == n_ticks else run.simulate(max_duration_s=(ticks - 0.5) * dt_s)
        interrupted = outcome == JobStatus.INTERRUPTED
        error = "the server stopped during the playback" if interrupted else None
        self._finish(run, outcome, cut, error=error)

    def _flush(self, run: Run, trace: np.ndarray, flushed: int, shown: int) -> int:
        """Append rows [flushed, shown) to the partial trace; the rows flushed after it (a
        storage fault is logged, and the rows are tried again at the next flush)."""
        try:
            self._storage.append_partial(run.id, trace[flushed:shown])
        except (StorageUnavailable, InsufficientStorage) as exc:
            logger.warning("run %s: %s", run.id, exc)
            return flushed
        return shown

    def _finish(
        self, run: Run, status: JobStatus, result: SimulationResult, error: str | None = None
    ) -> None:
        """Store the trace and the final status; wake whoever waits for the run."""
        fields = {}
        try:
            self._storage.save_trace(run.id, result.trace)
            fields = {
                "metrics": result.metrics,
                "log_rows": len(result.trace),
                "drawn": result.drawn_values,
            }
        except (StorageUnavailable, InsufficientStorage) as exc:
            logger.warning("run %s: %s", run.id, exc)
            status, error = JobStatus.FAILED, str(exc)
        if run.realtime:
            try:
                self._storage.discard_partial(run.id)
            except StorageUnavailable as exc:  # removed with the run, or at the next start
                logger.warning("run %s: %s", run.id, exc)
        with self._cond:
            try:
                self._set_final(run, status, error=error, **fields)
            except (StorageUnavailable, InsufficientStorage):
                if fields:  # no trace without the record that says it is there
                    self._storage.discard_trace(run.id)
                raise

    # Helpers (call with self._cond held) ---------------------------------------------------

    def _realtime_run(self, run_id: str, action: str, statuses) -> Run:
        run = self._active_job(run_id, action, statuses)
        if not run.realtime:
            raise Conflict(f"cannot {action} run {run_id}: it is a batch run, not a realtime one")
        return run

    def _with_log(self, run_id: str) -> RunRecord:
        record = self.get(run_id)
        if record.log_rows is None:
            raise Conflict(f"run {run_id} is {record.status} and has no log")
        return record
