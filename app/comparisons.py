"""ComparisonManager: control laws side by side on one path (`hilare compare` as a job).

A job runs `hilare_core.controller_comparison.run_comparison` on its own thread; after each
controller's tuning and runs its progress is stored and a ``progress`` event goes to the
subscribers. The result is `ComparisonResult.as_dict()`, the JSON of `hilare compare --json`
for the same inputs. The recorded run of each row (its 1 ms trace, for the scene) is kept in
memory for the last RECENT_RESULTS jobs. Cancelling a running job stops it after the current
controller and keeps the rows done. Its lifecycle is `app.jobs.JobManager`'s.

Interface (thread-safe; raises `InputError`, `NotFound`, `Conflict`, `QueueFull`)::

    comparisons = ComparisonManager(storage, queue_size=4, max_run_duration_s=900)
    comparisons.start() / comparisons.stop()
    record = comparisons.submit(preset="so", controllers=["kanayama", "pure_pursuit"])
    comparisons.get(job_id); comparisons.list(limit, offset); comparisons.cancel(job_id)
    comparisons.recorded_runs(job_id)   # ((controller, SimulationResult), ...) once done
"""

from __future__ import annotations

import uuid
from collections import OrderedDict
from collections.abc import Mapping, Sequence
from dataclasses import asdict

from app.disturbance_input import resolve_disturbance
from app.errors import NotFound
from app.jobs import (
    JobEvent,
    JobManager,
    RequestJob,
    bounded_int,
    check_source,
    merge_progress,
    resolve_runs,
)
from app.records import ComparisonRecord
from app.storage import Storage, now_iso
from hilare_core.controller import ControllerParams
from hilare_core.controller_comparison import (
    DEFAULT_TUNE_EVALUATIONS,
    ComparisonProgress,
    resolve_controllers,
    run_comparison,
)
from hilare_core.controllers import CONTROLLER_NAMES, Controller
from hilare_core.disturbance import get_disturbance, validate_seed
from hilare_core.errors import require
from hilare_core.parameters import apply_assignments
from hilare_core.results import SimulationResult
from hilare_core.robot import RobotSpec
from hilare_core.simulate import DEFAULT_VELOCITY_WINDOW_S

MAX_COMPARISON_RUNS = 500
MAX_COMPARISON_TUNE_EVALUATIONS = 20_000
RECENT_RESULTS = 8  # jobs whose recorded runs stay in memory


class ComparisonJob(RequestJob):
    """An active comparison and its validated request (as stored)."""


class ComparisonManager(JobManager[ComparisonJob, JobEvent, ComparisonRecord]):
    """The queue and worker thread of comparisons; their state lives in storage."""

    table = "comparisons"
    noun = "comparison"
    queue_full = "the comparison queue is full ({waiting} comparisons waiting)"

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
            storage, queue_size=queue_size, pools={"comparisons": 1}, merge=merge_progress
        )
        self._max_run_duration_s = max_run_duration_s
        self._executor = executor
        self._recent: OrderedDict[str, tuple[tuple[str, SimulationResult], ...]] = OrderedDict()

    def submit(
        self,
        waypoints=None,
        *,
        preset: str | None = None,
        start_pose=None,
        controllers: Sequence[str] = CONTROLLER_NAMES,
        params: Mapping[str, float] | None = None,
        tuned: bool = False,
        tune_evaluations: int = DEFAULT_TUNE_EVALUATIONS,
        runs: int = 1,
        disturbance="ideal",
        seed: int = 0,
        source: str = "api",
    ) -> ComparisonRecord:
        """Validate and queue a comparison; returns its record (status `queued`).

        Args:
            waypoints, preset, start_pose: the path, as `RunManager.submit`.
            controllers: law names, each at most once (default all).
            params: shared controller and robot fields, and the compared laws' own
                parameters, by name (`hilare compare --set`).
            tuned, tune_evaluations: tune each law first (budget 1 ...
                MAX_COMPARISON_TUNE_EVALUATIONS) and use its front's knee.
            runs: runs per controller, 1 ... MAX_COMPARISON_RUNS.
            disturbance: a profile name or a mapping of its fields; default `ideal`.
            seed: the seed of tuning and disturbances.
        """
        check_source(source)
        require(type(tuned) is bool, "tuned", f"must be true or false, got {tuned!r}")
        bounded_int("tune_evaluations", tune_evaluations, MAX_COMPARISON_TUNE_EVALUATIONS)
        bounded_int("runs", runs, MAX_COMPARISON_RUNS)
        profile = resolve_disturbance(disturbance)
        seed = validate_seed(seed)
        laws, shared = resolve_controllers(list(controllers), dict(params or {}))
        points, pose, robot, ctrl, _ = resolve_runs(
            waypoints,
            preset,
            start_pose,
            shared,
            DEFAULT_VELOCITY_WINDOW_S,
            self._max_run_duration_s,
        )
        request = {
            "preset": preset,
            "waypoints": points.tolist(),
            "start_pose": list(pose),
            "controllers": [{"name": law.name, **law.values} for law in laws],
            "params": {**asdict(ctrl), **asdict(robot)},
            "tuned": tuned,
            "tune_evaluations": tune_evaluations,
            "runs": runs,
            "seed": seed,
            "disturbance": asdict(profile),
        }
        job = ComparisonJob(id=str(uuid.uuid4()), pool="comparisons", request=request)
        row = {
            "id": job.id,
            "created_at": now_iso(),
            "source": source,
            "request": request,
            "progress": 0.0,
        }
        return self._enqueue(job, row)

    def recorded_runs(self, job_id: str) -> tuple[tuple[str, SimulationResult], ...]:
        """(controller name, its recorded run with the 1 ms trace) per row of a finished job
        among the last RECENT_RESULTS; NotFound otherwise."""
        with self._cond:
            if job_id not in self._recent:
                raise NotFound(f"no recorded runs of comparison {job_id!r} in memory")
            return self._recent[job_id]

    # Hooks of the job lifecycle ------------------------------------------------------------

    def _execute(self, job: ComparisonJob) -> None:
        request = job.request
        robot, params = apply_assignments(request["params"], RobotSpec(), ControllerParams())
        laws = [Controller(c["name"], {k: v for k, v in c.items() if k != "name"})
                for c in request["controllers"]]  # fmt: skip
        result = run_comparison(
            request["waypoints"],
            laws,
            start_pose=request["start_pose"],
            params=params,
            robot=robot,
            tuned=request["tuned"],
            tune_evaluations=request["tune_evaluations"],
            runs=request["runs"],
            disturbance=get_disturbance(request["disturbance"]),
            seed=request["seed"],
            executor=self._executor,
            on_progress=lambda progress: self._progress(job, progress),
            cancel=job.cancel,
        )
        status, error = self.ending(job, result.cancelled)
        with self._cond:
            if result.rows:
                self._recent[job.id] = tuple((row.controller, row.run) for row in result.rows)
                while len(self._recent) > RECENT_RESULTS:
                    self._recent.popitem(last=False)
            self._set_final(
                job,
                status,
                error=error,
                progress=len(result.rows) / len(laws),
                result=result.as_dict() if result.rows else None,
            )

    def _progress(self, job: ComparisonJob, progress: ComparisonProgress) -> None:
        with self._cond:
            self._set_status(job, job.status, "progress", progress=progress.progress)

    def _record(self, row: dict) -> ComparisonRecord:
        """A stored row as the API shows it: the request's fields flattened."""
        request = row.pop("request")
        return ComparisonRecord.model_validate(
            {**row, **request, "url": f"/api/compare/{row['id']}"}
        )
