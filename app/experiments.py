"""ExperimentManager: Monte Carlo experiments (N disturbed runs of one controller on one path).

A job runs `hilare_core.montecarlo.run_monte_carlo` on its own thread, CHUNK_RUNS runs per
batched call; after every chunk its progress is stored and a ``progress`` event goes to the
subscribers. The result is `MonteCarloResult.summary()`, the JSON of `hilare montecarlo --json`
for the same inputs. Its lifecycle is `app.jobs.JobManager`'s; cancelling a running job stops
it before its next chunk and keeps the summary of the runs done.

Interface (thread-safe; raises `InputError`, `NotFound`, `Conflict`, `QueueFull`)::

    experiments = ExperimentManager(storage, queue_size=4, max_run_duration_s=900)
    experiments.start() / experiments.stop()
    record = experiments.submit(preset="so", runs=200, disturbance="experiment", seed=0)
    experiments.get(job_id); experiments.list(limit, offset); experiments.cancel(job_id)
    unsubscribe = experiments.subscribe(callback)   # callback(JobEvent) on the events thread
"""

from __future__ import annotations

import uuid
from collections.abc import Mapping
from dataclasses import asdict

from app.disturbance_input import resolve_disturbance
from app.jobs import (
    JobEvent,
    JobManager,
    RequestJob,
    bounded_int,
    check_source,
    merge_progress,
    resolve_runs,
)
from app.records import ExperimentRecord
from app.storage import Storage, now_iso
from hilare_core.controller import ControllerParams
from hilare_core.disturbance import get_disturbance, validate_seed
from hilare_core.montecarlo import MonteCarloProgress, run_monte_carlo
from hilare_core.parameters import apply_assignments
from hilare_core.robot import RobotSpec
from hilare_core.simulate import DEFAULT_VELOCITY_WINDOW_S

MAX_EXPERIMENT_RUNS = 2000
DEFAULT_EXPERIMENT_RUNS = 100
CHUNK_RUNS = 10  # runs per batched call: the progress and cancel granularity


class ExperimentJob(RequestJob):
    """An active experiment and its validated request (as stored)."""


class ExperimentManager(JobManager[ExperimentJob, JobEvent, ExperimentRecord]):
    """The queue and worker thread of Monte Carlo experiments; their state lives in storage."""

    table = "experiments"
    noun = "experiment"
    queue_full = "the experiment queue is full ({waiting} experiments waiting)"

    def __init__(
        self,
        storage: Storage,
        *,
        queue_size: int = 4,
        max_run_duration_s: float = 900.0,
        executor=None,
    ) -> None:
        """executor: where the batches run (`hilare_core.executor`); None: this process."""
        super().__init__(
            storage, queue_size=queue_size, pools={"experiments": 1}, merge=merge_progress
        )
        self._max_run_duration_s = max_run_duration_s
        self._executor = executor

    def submit(
        self,
        waypoints=None,
        *,
        preset: str | None = None,
        start_pose=None,
        params: Mapping[str, float] | None = None,
        velocity_window_s: float = DEFAULT_VELOCITY_WINDOW_S,
        runs: int = DEFAULT_EXPERIMENT_RUNS,
        disturbance="experiment",
        seed: int = 0,
        source: str = "api",
    ) -> ExperimentRecord:
        """Validate and queue an experiment; returns its record (status `queued`).

        Args:
            waypoints, preset, start_pose, params, velocity_window_s: as `RunManager.submit`.
            runs: number of runs, 1 ... MAX_EXPERIMENT_RUNS.
            disturbance: a profile name or a mapping of its fields; default `experiment`.
            seed: the experiment's seed; run i's seed is `run_seeds(seed, runs)[i]`.
        """
        check_source(source)
        bounded_int("runs", runs, MAX_EXPERIMENT_RUNS)
        profile = resolve_disturbance(disturbance)
        seed = validate_seed(seed)
        points, pose, robot, ctrl, window_s = resolve_runs(
            waypoints, preset, start_pose, params, velocity_window_s, self._max_run_duration_s
        )
        request = {
            "preset": preset,
            "waypoints": points.tolist(),
            "start_pose": list(pose),
            "params": {**asdict(ctrl), **asdict(robot)},
            "velocity_window_s": window_s,
            "runs": runs,
            "seed": seed,
            "disturbance": asdict(profile),
        }
        job = ExperimentJob(id=str(uuid.uuid4()), pool="experiments", request=request)
        row = {
            "id": job.id,
            "created_at": now_iso(),
            "source": source,
            "request": request,
            "progress": 0.0,
            "runs_done": 0,
        }
        return self._enqueue(job, row)

    # Hooks of the job lifecycle ------------------------------------------------------------

    def _execute(self, job: ExperimentJob) -> None:
        request = job.request
        robot, params = apply_assignments(request["params"], RobotSpec(), ControllerParams())
        result = run_monte_carlo(
            request["waypoints"],
            start_pose=request["start_pose"],
            robot=robot,
            params=params,
            velocity_window_s=request["velocity_window_s"],
            disturbance=get_disturbance(request["disturbance"]),
            runs=request["runs"],
            seed=request["seed"],
            chunk_runs=CHUNK_RUNS,
            executor=self._executor,
            on_progress=lambda progress: self._progress(job, progress),
            cancel=job.cancel,
        )
        status, error = self.ending(job, result.cancelled)
        done = len(result.metrics)
        with self._cond:
            self._set_final(
                job,
                status,
                error=error,
                runs_done=done,
                progress=done / request["runs"],
                result=result.summary() if done else None,
            )

    def _progress(self, job: ExperimentJob, progress: MonteCarloProgress) -> None:
        with self._cond:
            self._set_status(
                job,
                job.status,
                "progress",
                progress=progress.progress,
                runs_done=progress.runs_done,
            )

    def _record(self, row: dict) -> ExperimentRecord:
        """A stored row as the API shows it: the request's fields flattened."""
        request = row.pop("request")
        return ExperimentRecord.model_validate(
            {**row, **request, "url": f"/api/experiments/{row['id']}"}
        )
