"""One lifecycle for every kind of job the server runs: runs, tuning jobs, and the kinds to come.

A `JobManager` owns its jobs' state: a bounded queue per worker pool, the worker threads, the
status changes (stored at once, so a crash loses nothing), cancel-and-wait, and the
subscribers, who get a `JobEvent` (on one delivery thread, `app.events.EventQueue`) for every
change. Statuses are `JobStatus`: ``queued -> running [<-> paused] -> done | failed | cancelled
| interrupted``; jobs still queued or running when the server stops (or crashed) end
``interrupted``. Every method is thread-safe (one re-entrant condition, `self._cond`) and raises
the `app.errors` exceptions (`NotFound`, `Conflict`, `QueueFull`) or `InputError`.

How to add a job kind (`app/experiments.py` is a short example):

1. A storage table with at least ``id, created_at, started_at, finished_at, status, source,
   error`` (`app.storage`).
2. A record model, a subclass of `JobRecord` (`app/records.py`: what GET answers and what
   events carry), and a subclass of `Job` with the job's validated inputs (and whatever state
   its worker shares with request threads, guarded by the manager's `_cond`).
3. A subclass of `JobManager` that sets `table`, `noun` and `queue_full`, passes its worker
   pools (`pools={"default": 1}`) to `__init__`, and implements:
   - ``submit(...)``: validate with the core (never by simulating), build the job and its row,
     return ``self._enqueue(job, row)``; use `resolve_path` / `check_duration` for a path
     given as waypoints or a preset, and `check_source` for "api" | "gui";
   - ``_execute(job)``: the work, on a worker thread; it ends the job with
     ``self._set_final(job, status, error, **fields)`` (with `_cond` held) and may publish
     progress with ``self._set_status(job, job.status, "progress", **fields)``; an exception
     fails the job;
   - ``_record(row)``: the stored row as the job's record model (a `JobRecord` subclass in
     `app.records`), and optionally ``_summary(row)``, ``_request_cancel(job)``
     (how a running job is told to stop; default: `job.cancel` is set, for workers that poll
     it) and ``_on_stop(job)`` (the same at shutdown).
4. A router in `app/api/` whose request model extends `app.api.models.PathSpec`, and the
   manager started and stopped in `app.main`'s lifespan.

See docs/architecture.md for the threads and who owns which state.
"""

from __future__ import annotations

import logging
import sqlite3
import threading
from collections import deque
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from enum import Enum
from typing import Any, ClassVar, Generic, Literal, TypeVar

import numpy as np
from pydantic import BaseModel

from app.errors import Conflict, InsufficientStorage, NotFound, QueueFull, StorageUnavailable
from app.events import EventQueue
from app.storage import Storage, now_iso, storage_error
from hilare_core.controller import ControllerParams
from hilare_core.errors import require, require_finite
from hilare_core.parameters import apply_assignments
from hilare_core.paths import default_start_pose, validate_start_pose, validate_waypoints
from hilare_core.presets import get_preset
from hilare_core.robot import RobotSpec
from hilare_core.run_inputs import timeout_s, validate_run_inputs

logger = logging.getLogger(__name__)


class JobStatus(str, Enum):
    """Where a job is; the values are what the API and storage show."""

    QUEUED = "queued"
    RUNNING = "running"
    PAUSED = "paused"
    DONE = "done"
    FAILED = "failed"
    CANCELLED = "cancelled"
    INTERRUPTED = "interrupted"

    def __str__(self) -> str:
        return self.value


STORAGE_ERRORS = (StorageUnavailable, InsufficientStorage)
ACTIVE_STATUSES = frozenset({JobStatus.QUEUED, JobStatus.RUNNING, JobStatus.PAUSED})
FINAL_STATUSES = frozenset(set(JobStatus) - ACTIVE_STATUSES)
SOURCES = ("api", "gui")


def job_error(exc: Exception, noun: str) -> str:
    """A failed job's `error`: the exception in one line, naming no absolute path (a file or
    database error says what could not be done, and why)."""
    if isinstance(exc, STORAGE_ERRORS):
        return str(exc)
    if isinstance(exc, (OSError, sqlite3.Error)):
        return str(storage_error(exc, f"finish the {noun}"))
    return f"{type(exc).__name__}: {exc}"


def check_source(source: str) -> None:
    """InputError unless source is one of SOURCES."""
    require(source in SOURCES, "source", f"must be one of {', '.join(SOURCES)}, got {source!r}")


def resolve_path(
    waypoints=None, preset: str | None = None, start_pose=None
) -> tuple[np.ndarray, tuple[float, float, float]]:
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


def resolve_runs(
    waypoints,
    preset: str | None,
    start_pose,
    assignments: Mapping[str, float] | None,
    velocity_window_s: float,
    max_run_duration_s: float,
) -> tuple[np.ndarray, tuple[float, float, float], RobotSpec, ControllerParams, float]:
    """(waypoints, start pose, robot, controller fields, velocity window) of a job's runs: the
    path resolved, the fields assigned by name, the duration and the run inputs checked by the
    core (nothing simulated)."""
    points, pose = resolve_path(waypoints, preset, start_pose)
    robot, ctrl = apply_assignments(dict(assignments or {}), RobotSpec(), ControllerParams())
    check_duration(points, pose, ctrl.v_r_mm_s, max_run_duration_s)
    window_s = require_finite("velocity_window_s", velocity_window_s)
    validate_run_inputs(points, pose, robot, ctrl, window_s)
    return points, pose, robot, ctrl, window_s


def bounded_int(name: str, value, high: int) -> int:
    """value, an integer in [1, high], or InputError naming `name`."""
    require(
        type(value) is int and 1 <= value <= high,
        name,
        f"must be an integer in [1, {high}], got {value!r}",
    )
    return value


class JobRecord(BaseModel):
    """What every job kind's record holds (a kind's record model, in app.records, adds its own
    fields); built from the stored row, so it is what GET answers."""

    id: str
    url: str
    status: JobStatus
    source: Literal["api", "gui"]
    created_at: str
    started_at: str | None
    finished_at: str | None
    error: str | None


@dataclass(frozen=True)
class JobEvent:
    """What subscribers receive: the event `kind`, the job id and the record as `get` returns it.

    Kinds: ``queued``, ``started``, ``status`` (paused or resumed), ``progress``, ``finished``
    (done, failed, cancelled, interrupted), ``deleted`` (the last record); a kind of job may
    add its own (runs: ``pose``, with no record).
    """

    kind: str
    job_id: str
    record: Any = None  # the job's record (a JobRecord subclass), or None


@dataclass(eq=False)
class Job:
    """An active job: its id, status and worker pool, and how it is told to stop."""

    id: str
    pool: str = "default"
    status: JobStatus = JobStatus.QUEUED
    cancel_requested: bool = False
    cancel: threading.Event = field(default_factory=threading.Event)  # stop when you can
    finished: threading.Event = field(default_factory=threading.Event)  # it has ended


@dataclass(eq=False)
class RequestJob(Job):
    """An active job whose validated request (as stored) is all its worker needs."""

    request: dict = field(default_factory=dict)


def merge_progress(last: JobEvent, new: JobEvent) -> JobEvent | None:
    """Event-queue merge of job events: a newer progress event of the same job replaces the
    older one still waiting."""
    same = last.kind == new.kind == "progress" and last.job_id == new.job_id
    return new if same else None


J = TypeVar("J", bound=Job)
E = TypeVar("E", bound=JobEvent)
R = TypeVar("R", bound="JobRecord")


class JobManager(Generic[J, E, R]):
    """Queues, worker threads, status changes and subscribers of one kind of job."""

    table: ClassVar[str]  # the storage table
    noun: ClassVar[str]  # in messages: "run", "tuning job"
    queue_full: ClassVar[str]  # the 429 message, formatted with {waiting}

    def __init__(
        self,
        storage: Storage,
        *,
        queue_size: int,
        pools: Mapping[str, int],
        merge: Callable[[E, E], E | None] = lambda last, new: None,
    ) -> None:
        """pools: worker threads per pool name; each pool has its own queue."""
        self._storage = storage
        self._queue_size = queue_size
        self._pools = dict(pools)
        self._cond = threading.Condition()  # re-entrant
        self._queues: dict[str, deque[J]] = {name: deque() for name in self._pools}
        self._active: dict[str, J] = {}
        self._threads: list[threading.Thread] = []
        self._stopping = False
        self._events: EventQueue[E] = EventQueue(f"hilare-{self.table}-events", merge)

    # Lifecycle -----------------------------------------------------------------------------

    def start(self) -> None:
        """Mark jobs a previous server left unfinished as interrupted; start the threads."""
        count = self._storage.interrupt_unfinished(
            self.table,
            [str(s) for s in ACTIVE_STATUSES],
            str(JobStatus.INTERRUPTED),
            now_iso(),
            f"the server stopped while the {self.noun.split()[-1]} was ",  # "run", "job"
        )
        if count:
            logger.info("%d unfinished %s records marked interrupted", count, self.table)
        self._events.start()
        for pool, n_threads in self._pools.items():
            for i in range(n_threads):
                thread = threading.Thread(
                    target=self._worker, args=(pool,), name=f"hilare-{pool}-{i}", daemon=True
                )
                thread.start()
                self._threads.append(thread)

    def stop(self) -> None:
        """Interrupt queued jobs, tell running ones to stop (`_on_stop`), join the threads."""
        with self._cond:
            self._stopping = True
            for queue in self._queues.values():
                for job in queue:
                    self._set_final(
                        job, JobStatus.INTERRUPTED, error="the server stopped before it started"
                    )
                queue.clear()
            for job in self._active.values():
                self._on_stop(job)
            self._cond.notify_all()
        for thread in self._threads:
            thread.join()
        self._threads.clear()
        self._events.close()

    # Reading -------------------------------------------------------------------------------

    def get(self, job_id: str) -> R:
        """The job's record as the API shows it."""
        row = self._storage.get(self.table, job_id)
        if row is None:
            raise NotFound(f"no {self.noun} {job_id!r}")
        with self._cond:
            return self._record(row)

    def list(self, limit: int = 50, offset: int = 0) -> tuple[list[Any], int]:
        """(records, or summaries, newest first; total number of jobs)."""
        rows, total = self._storage.page(self.table, limit, offset, self._list_columns())
        with self._cond:
            return [self._summary(row) for row in rows], total

    # Control -------------------------------------------------------------------------------

    def cancel(self, job_id: str) -> R:
        """Cancel a queued job, or ask a running one to stop and wait until it has."""
        with self._cond:
            job = self._active_job(job_id, "cancel", ACTIVE_STATUSES)
            if job.status == JobStatus.QUEUED:
                self._queues[job.pool].remove(job)
                return self._set_final(job, JobStatus.CANCELLED, error=None)
            self._request_cancel(job)
            self._cond.notify_all()
        job.finished.wait()
        record = self.get(job_id)
        if record.status != JobStatus.CANCELLED:
            raise Conflict(f"{self.noun} {job_id} ended as {record.status} before it was cancelled")
        return record

    # Subscribers ---------------------------------------------------------------------------

    def subscribe(self, callback: Callable[[E], None]) -> Callable[[], None]:
        """Call `callback(event)` for every event from now on; returns the unsubscriber.

        It runs on the delivery thread: it must be quick and lock what it shares; what it
        raises is logged and dropped.
        """
        self._events.subscribe(callback)
        return lambda: self.unsubscribe(callback)

    def unsubscribe(self, callback: Callable[[E], None]) -> None:
        """Stop calling `callback` (no error if it was not subscribed)."""
        self._events.unsubscribe(callback)

    # Hooks of a kind of job ----------------------------------------------------------------

    def _execute(self, job: J) -> None:
        """Do the job on a worker thread and end it with `_set_final`."""
        raise NotImplementedError

    def _record(self, row: dict) -> R:
        """A stored row as the API shows it (called with `_cond` held)."""
        raise NotImplementedError

    def _summary(self, row: dict) -> Any:
        """A row of `list` (its `_list_columns`) as the API lists it (`_cond` held)."""
        return self._record(row)

    def _list_columns(self) -> tuple[str, ...]:
        """The columns `list` reads."""
        return ("*",)

    def _request_cancel(self, job: J) -> None:
        """Ask a running job to stop (with `_cond` held); may raise Conflict."""
        job.cancel_requested = True
        job.cancel.set()

    def _on_stop(self, job: J) -> None:
        """The server stops: tell an active job to end as soon as it can (`_cond` held)."""
        job.cancel.set()

    def _event(self, kind: str, job_id: str, record: R | None) -> E:
        """The event subscribers receive for a status change."""
        return JobEvent(kind, job_id, record)  # type: ignore[return-value]

    # For subclasses ------------------------------------------------------------------------

    def _enqueue(self, job: J, row: dict) -> R:
        """Store a validated job and queue it in its pool; returns its record (`queued`)."""
        with self._cond:
            if self._stopping:
                raise Conflict("the server is shutting down")
            waiting = sum(len(queue) for queue in self._queues.values())
            if waiting >= self._queue_size:
                raise QueueFull(self.queue_full.format(waiting=waiting))
            self._storage.insert(self.table, {**row, "status": str(JobStatus.QUEUED)})
            self._active[job.id] = job
            self._queues[job.pool].append(job)
            self._cond.notify_all()
            return self._set_status(job, JobStatus.QUEUED, "queued")

    def _active_job(self, job_id: str, action: str, statuses) -> J:
        """The active job, or Conflict unless it is in one of `statuses` (`_cond` held)."""
        job = self._active.get(job_id)
        status = job.status if job else self.get(job_id).status
        if job is None or status not in statuses:
            raise Conflict(f"cannot {action} {self.noun} {job_id}: it is {status}")
        return job

    def _set_status(self, job: J, status: JobStatus, event: str, **fields) -> R:
        """Store the status and fields, publish `event` with the new record, return it
        (`_cond` held). A final status retires the job and wakes whoever waits for it."""
        job.status = status
        self._storage.update(self.table, job.id, status=str(status), **fields)
        if status in FINAL_STATUSES:
            del self._active[job.id]
            job.finished.set()
        record = self.get(job.id)
        self._events.put(self._event(event, job.id, record))
        return record

    def _set_final(self, job: J, status: JobStatus, error: str | None, **fields) -> R:
        """End the job: `finished` event, finished_at stamped (`_cond` held)."""
        return self._set_status(
            job, status, "finished", finished_at=now_iso(), error=error, **fields
        )

    @staticmethod
    def ending(job: J, cancelled: bool) -> tuple[JobStatus, str | None]:
        """(status, error) of a job whose work returned, `cancelled` if it stopped early: done,
        cancelled on request, or interrupted by the server stopping."""
        if not cancelled:
            return JobStatus.DONE, None
        if job.cancel_requested:
            return JobStatus.CANCELLED, None
        return JobStatus.INTERRUPTED, "the server stopped while the job was running"

    @property
    def stopping(self) -> bool:
        """The server is stopping (read with `_cond` held)."""
        return self._stopping

    # Threads -------------------------------------------------------------------------------

    def _worker(self, pool: str) -> None:
        queue = self._queues[pool]
        while True:
            with self._cond:
                while not queue and not self._stopping:
                    self._cond.wait()
                if self._stopping:
                    return
                job = queue.popleft()
                try:
                    self._set_status(job, JobStatus.RUNNING, "started", started_at=now_iso())
                except STORAGE_ERRORS as exc:
                    self._retire(job, exc)
                    continue
            try:
                self._execute(job)
            except Exception as exc:  # fail the job, not the thread
                logger.exception("%s %s failed", self.noun, job.id)
                with self._cond:
                    if not job.finished.is_set():
                        try:
                            self._set_final(job, JobStatus.FAILED, error=job_error(exc, self.noun))
                        except STORAGE_ERRORS as fault:
                            self._retire(job, fault)

    def _retire(self, job: J, exc: Exception) -> None:
        """Drop a job whose status cannot be stored (`_cond` held); its record keeps the last
        status stored, and the next start marks it interrupted."""
        logger.error("%s %s: %s", self.noun, job.id, exc)
        self._active.pop(job.id, None)
        job.finished.set()
