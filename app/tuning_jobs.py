"""TuneManager: tuning jobs (MOPSO / NSGA2 over the controller gains) run one at a time.

A job runs `hilare_core.tuning.run_tuning` on its own thread; after every iteration its
progress, evaluations done, current front and hypervolume are stored (so GET shows the front
as it grows and a crash keeps what was found) and a ``progress`` event goes to subscribers.
Statuses: ``queued -> running -> done | failed | cancelled | interrupted``; cancelling a running
job stops it after the current iteration and keeps its front.

Interface (thread-safe; raises `InputError`, `NotFound`, `Conflict`, `QueueFull`)::

    tuner = TuneManager(storage, queue_size=4, max_evaluations=100_000, max_run_duration_s=900)
    tuner.start() / tuner.stop()
    job = tuner.submit(preset="step", algorithm="mopso", evaluations=2000, particles=50, seed=0)
    tuner.get(job_id); tuner.list(limit, offset); tuner.cancel(job_id)
    unsubscribe = tuner.subscribe(callback)   # callback(TuneEvent) on the events thread

Event kinds: ``queued``, ``started``, ``progress``, ``finished``; `event.job` is the record as
`get` returns it (``front``: [{"params": {...}, "objectives": {...}}, ...]). A progress event
still waiting for delivery is replaced by the next one.
"""

from __future__ import annotations

import inspect
import logging
import threading
import uuid
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field

from app.errors import Conflict, NotFound, QueueFull
from app.events import EventQueue
from app.runs import SOURCES, check_duration, resolve_path
from app.storage import Storage, now_iso
from hilare_core.controller import ControllerParams
from hilare_core.errors import require
from hilare_core.tuning import TuningProgress, run_tuning

logger = logging.getLogger(__name__)

ACTIVE_STATUSES = ("queued", "running")
# The options a job may set, with run_tuning's defaults for those it leaves out.
TUNING_DEFAULTS = {
    name: parameter.default
    for name, parameter in inspect.signature(run_tuning).parameters.items()
    if name in ("algorithm", "evaluations", "particles", "seed", "velocity_metric")
}


@dataclass(frozen=True)
class TuneEvent:
    """What subscribers receive: `kind`, the job id and the job's record."""

    kind: str
    job_id: str
    job: dict


def _merge_progress(last: TuneEvent, new: TuneEvent) -> TuneEvent | None:
    same = last.kind == new.kind == "progress" and last.job_id == new.job_id
    return new if same else None


@dataclass
class _Job:
    id: str
    status: str
    request: dict
    cancel: threading.Event = field(default_factory=threading.Event)
    cancel_requested: bool = False
    finished: threading.Event = field(default_factory=threading.Event)


class TuneManager:
    """Queue and worker thread of tuning jobs; the jobs' state lives in storage."""

    def __init__(
        self,
        storage: Storage,
        *,
        queue_size: int = 4,
        max_evaluations: int = 100_000,
        max_run_duration_s: float = 900.0,
    ) -> None:
        self._storage = storage
        self._queue_size = queue_size
        self._max_evaluations = max_evaluations
        self._max_run_duration_s = max_run_duration_s
        self._cond = threading.Condition()
        self._queue: deque[_Job] = deque()
        self._active: dict[str, _Job] = {}
        self._stopping = False
        self._thread = threading.Thread(target=self._worker, name="hilare-tune", daemon=True)
        self._events = EventQueue("hilare-tune-events", _merge_progress)

    def start(self) -> None:
        """Mark jobs a previous server left unfinished as interrupted; start the thread."""
        self._storage.interrupt_unfinished(
            "tune_jobs", ACTIVE_STATUSES, now_iso(), "the server stopped while the job was "
        )
        self._events.start()
        self._thread.start()

    def stop(self) -> None:
        """Interrupt queued jobs and the running one (it keeps its front); join the threads."""
        with self._cond:
            self._stopping = True
            for job in self._queue:
                self._set_final(job, "interrupted", error="the server stopped before it started")
            self._queue.clear()
            for job in self._active.values():
                job.cancel.set()
            self._cond.notify_all()
        if self._thread.is_alive():
            self._thread.join()
        self._events.close()

    def submit(
        self,
        waypoints=None,
        *,
        preset: str | None = None,
        start_pose=None,
        source: str = "api",
        **options,
    ) -> dict:
        """Validate and queue a tuning job on one path; returns its record (status `queued`).

        Args:
            waypoints, preset, start_pose: the path, as for `RunManager.submit`.
            options: algorithm, evaluations, particles, seed, velocity_metric of `run_tuning`;
                None or left out: run_tuning's defaults (TUNING_DEFAULTS).
        """
        require(source in SOURCES, "source", f"must be one of {', '.join(SOURCES)}, got {source!r}")
        for name in options:
            require(
                name in TUNING_DEFAULTS, name, f"unknown option; use {', '.join(TUNING_DEFAULTS)}"
            )
        settings = {
            n: d if options.get(n) is None else options[n] for n, d in TUNING_DEFAULTS.items()
        }
        points, pose = resolve_path(waypoints, preset, start_pose)
        check_duration(points, pose, ControllerParams().v_r_mm_s, self._max_run_duration_s)
        # The core's own checks of every option: a tuning cancelled before its first iteration.
        stopped = threading.Event()
        stopped.set()
        run_tuning([points], start_poses=[pose], cancel=stopped, **settings)
        require(
            settings["evaluations"] <= self._max_evaluations,
            "evaluations",
            f"must be <= {self._max_evaluations} on this server, got {settings['evaluations']}",
        )
        request = {
            **settings,
            "preset": preset,
            "waypoints": points.tolist(),
            "start_pose": list(pose),
        }
        job = _Job(id=str(uuid.uuid4()), status="queued", request=request)
        row = {
            "id": job.id,
            "created_at": now_iso(),
            "status": "queued",
            "source": source,
            "request": request,
            "progress": 0.0,
            "evaluations_done": 0,
            "front": [],
        }
        with self._cond:
            if self._stopping:
                raise Conflict("the server is shutting down")
            if len(self._queue) >= self._queue_size:
                raise QueueFull(f"the tuning queue is full ({len(self._queue)} jobs waiting)")
            self._storage.insert("tune_jobs", row)
            self._active[job.id] = job
            self._queue.append(job)
            self._cond.notify_all()
            return self._update(job, "queued")

    def get(self, job_id: str) -> dict:
        """The job's record: inputs, status, progress, evaluations done, front, hypervolume."""
        row = self._storage.get("tune_jobs", job_id)
        if row is None:
            raise NotFound(f"no tuning job {job_id!r}")
        return _public(row)

    def list(self, limit: int = 50, offset: int = 0) -> tuple[list[dict], int]:
        """(job records newest first, total number of jobs)."""
        rows, total = self._storage.page("tune_jobs", limit, offset, ("*",))
        return [_public(row) for row in rows], total

    def cancel(self, job_id: str) -> dict:
        """Cancel a queued job, or stop a running one after its current iteration."""
        with self._cond:
            job = self._active.get(job_id)
            if job is None:
                raise Conflict(
                    f"cannot cancel tuning job {job_id}: it is {self.get(job_id)['status']}"
                )
            if job.status == "queued":
                self._queue.remove(job)
                return self._set_final(job, "cancelled", error=None)
            job.cancel_requested = True
            job.cancel.set()
        job.finished.wait()
        record = self.get(job_id)
        if record["status"] != "cancelled":
            raise Conflict(
                f"tuning job {job_id} ended as {record['status']} before it was cancelled"
            )
        return record

    def subscribe(self, callback: Callable[[TuneEvent], None]) -> Callable[[], None]:
        """Call `callback(TuneEvent)` for every job event from now on; returns the unsubscriber."""
        self._events.subscribe(callback)
        return lambda: self._events.unsubscribe(callback)

    def unsubscribe(self, callback: Callable[[TuneEvent], None]) -> None:
        """Stop calling `callback`."""
        self._events.unsubscribe(callback)

    def _worker(self) -> None:
        while True:
            with self._cond:
                while not self._queue and not self._stopping:
                    self._cond.wait()
                if self._stopping:
                    return
                job = self._queue.popleft()
                self._update(job, "started", status="running", started_at=now_iso())
            self._run(job)

    def _run(self, job: _Job) -> None:
        settings = {name: job.request[name] for name in TUNING_DEFAULTS}
        try:
            result = run_tuning(
                [job.request["waypoints"]],
                start_poses=[job.request["start_pose"]],
                on_progress=lambda progress: self._progress(job, progress),
                cancel=job.cancel,
                **settings,
            )
        except Exception as exc:
            logger.exception("tuning job %s failed", job.id)
            with self._cond:
                self._set_final(job, "failed", error=f"{type(exc).__name__}: {exc}")
            return
        if not result.cancelled:
            status, error = "done", None
        elif job.cancel_requested:
            status, error = "cancelled", None
        else:
            status, error = "interrupted", "the server stopped while the job was running"
        with self._cond:
            self._set_final(
                job,
                status,
                error=error,
                evaluations_done=result.evaluations,
                progress=min(1.0, result.evaluations / settings["evaluations"]),
                front=result.front,
                hypervolume=result.hypervolume,
                reference_point=result.reference_point,
            )

    def _progress(self, job: _Job, progress: TuningProgress) -> None:
        with self._cond:
            self._update(
                job,
                "progress",
                progress=progress.progress,
                evaluations_done=progress.evaluations_done,
                front=progress.front,
                hypervolume=progress.hypervolume,
            )

    # State (call with self._cond held) ----------------------------------------------------

    def _update(self, job: _Job, event: str, **fields) -> dict:
        """Store fields (and the status), publish `event` with the new record, return it."""
        job.status = fields.get("status", job.status)
        if fields:
            self._storage.update("tune_jobs", job.id, **fields)
        if job.status not in ACTIVE_STATUSES:
            del self._active[job.id]
            job.finished.set()
        record = self.get(job.id)
        self._events.put(TuneEvent(event, job.id, record))
        return record

    def _set_final(self, job: _Job, status: str, error: str | None, **fields) -> dict:
        return self._update(
            job, "finished", status=status, finished_at=now_iso(), error=error, **fields
        )


def _public(row: dict) -> dict:
    """A stored row as the API shows it: the request's fields flattened, `evaluations` done."""
    request = row.pop("request")
    done = row.pop("evaluations_done")
    return {
        **row,
        **request,
        "url": f"/api/tune/{row['id']}",
        "evaluations_total": request["evaluations"],
        "evaluations": done,
    }
