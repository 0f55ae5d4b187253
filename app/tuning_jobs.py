"""TuneManager: tuning jobs (MOPSO / NSGA2 over the controller gains) run one at a time.

A job runs `hilare_core.tuning.run_tuning` on its own thread; after every iteration its
progress, evaluations done, current front and hypervolume are stored (so GET shows the front
as it grows and a crash keeps what was found) and a ``progress`` event goes to subscribers.
Its lifecycle is `app.jobs.JobManager`'s (statuses ``queued -> running -> done | failed |
cancelled | interrupted``); cancelling a running job stops it after the current iteration and
keeps its front.

Interface (thread-safe; raises `InputError`, `NotFound`, `Conflict`, `QueueFull`)::

    tuner = TuneManager(storage, queue_size=4, max_evaluations=100_000, max_run_duration_s=900)
    tuner.start() / tuner.stop()
    job = tuner.submit(preset="step", algorithm="mopso", evaluations=2000, particles=50, seed=0)
    tuner.get(job_id); tuner.list(limit, offset); tuner.cancel(job_id)
    unsubscribe = tuner.subscribe(callback)   # callback(JobEvent) on the events thread

Event kinds: ``queued``, ``started``, ``progress``, ``finished``; `event.record` is the record as
`get` returns it (``front``: [{"params": {...}, "objectives": {...}}, ...]). A progress event
still waiting for delivery is replaced by the next one.
"""

from __future__ import annotations

import inspect
import uuid

from app.jobs import (
    JobEvent,
    JobManager,
    RequestJob,
    check_duration,
    check_source,
    merge_progress,
    resolve_path,
)
from app.records import TuneRecord
from app.storage import Storage, now_iso
from hilare_core.controller import ControllerParams
from hilare_core.errors import require
from hilare_core.tuning import TuningProgress, run_tuning, validate_tuning

# The options a job may set, with run_tuning's defaults for those it leaves out.
TUNING_DEFAULTS = {
    name: parameter.default
    for name, parameter in inspect.signature(run_tuning).parameters.items()
    if name in ("algorithm", "evaluations", "particles", "seed", "velocity_metric")
}


class TuneJob(RequestJob):
    """An active tuning job and its validated request (settings, path)."""


class TuneManager(JobManager[TuneJob, JobEvent, TuneRecord]):
    """The queue and worker thread of tuning jobs; the jobs' state lives in storage."""

    table = "tune_jobs"
    noun = "tuning job"
    queue_full = "the tuning queue is full ({waiting} jobs waiting)"

    def __init__(
        self,
        storage: Storage,
        *,
        queue_size: int = 4,
        max_evaluations: int = 100_000,
        max_run_duration_s: float = 900.0,
        executor=None,
    ) -> None:
        """executor: where the evaluations run (`hilare_core.executor`); None: this process."""
        super().__init__(storage, queue_size=queue_size, pools={"tune": 1}, merge=merge_progress)
        self._max_evaluations = max_evaluations
        self._max_run_duration_s = max_run_duration_s
        self._executor = executor

    def submit(
        self,
        waypoints=None,
        *,
        preset: str | None = None,
        start_pose=None,
        source: str = "api",
        **options,
    ) -> TuneRecord:
        """Validate and queue a tuning job on one path; returns its record (status `queued`).

        Args:
            waypoints, preset, start_pose: the path, as for `RunManager.submit`.
            options: algorithm, evaluations, particles, seed, velocity_metric of `run_tuning`;
                None or left out: run_tuning's defaults (TUNING_DEFAULTS).
        """
        check_source(source)
        for name in options:
            require(
                name in TUNING_DEFAULTS, name, f"unknown option; use {', '.join(TUNING_DEFAULTS)}"
            )
        settings = {
            n: d if options.get(n) is None else options[n] for n, d in TUNING_DEFAULTS.items()
        }
        points, pose = resolve_path(waypoints, preset, start_pose)
        check_duration(points, pose, ControllerParams().v_r_mm_s, self._max_run_duration_s)
        validate_tuning([points], start_poses=[pose], **settings)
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
        job = TuneJob(id=str(uuid.uuid4()), pool="tune", request=request)
        row = {
            "id": job.id,
            "created_at": now_iso(),
            "source": source,
            "request": request,
            "progress": 0.0,
            "evaluations_done": 0,
            "front": [],
        }
        return self._enqueue(job, row)

    # Hooks of the job lifecycle ------------------------------------------------------------

    def _execute(self, job: TuneJob) -> None:
        request = job.request
        settings = {name: request[name] for name in TUNING_DEFAULTS}
        result = run_tuning(
            [request["waypoints"]],
            start_poses=[request["start_pose"]],
            on_progress=lambda progress: self._progress(job, progress),
            cancel=job.cancel,
            executor=self._executor,
            **settings,
        )
        status, error = self.ending(job, result.cancelled)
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

    def _progress(self, job: TuneJob, progress: TuningProgress) -> None:
        with self._cond:
            self._set_status(
                job,
                job.status,
                "progress",
                progress=progress.progress,
                evaluations_done=progress.evaluations_done,
                front=progress.front,
                hypervolume=progress.hypervolume,
            )

    def _record(self, row: dict) -> TuneRecord:
        """A stored row as the API shows it: the request's fields flattened, `evaluations`
        done."""
        request = row.pop("request")
        done = row.pop("evaluations_done")
        return TuneRecord.model_validate(
            {
                **row,
                **request,
                "url": f"/api/tune/{row['id']}",
                "evaluations_total": request["evaluations"],
                "evaluations": done,
            }
        )
