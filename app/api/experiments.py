"""/api/experiments: Monte Carlo experiments, N disturbed runs with mean ± 95 % CI metrics."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, Depends, Query, Response
from pydantic import BaseModel, ConfigDict, Field, StrictFloat, StrictInt

from app.api import experiment_manager
from app.api.models import JobCreated, PathSpec
from app.errors import ERROR_RESPONSES
from app.experiments import DEFAULT_EXPERIMENT_RUNS, MAX_EXPERIMENT_RUNS, ExperimentManager
from app.limits import MAX_OFFSET
from app.records import ExperimentRecord
from hilare_core.simulate import DEFAULT_VELOCITY_WINDOW_S

router = APIRouter(prefix="/api/experiments", tags=["experiments"])


class ExperimentRequest(PathSpec):
    """An experiment on one path (`waypoints` or a `preset`), as `hilare montecarlo`."""

    model_config = ConfigDict(
        extra="forbid",
        json_schema_extra={
            "examples": [{"preset": "so", "runs": 200, "disturbance": "experiment", "seed": 0}]
        },
    )

    params: dict[str, StrictFloat] = Field(
        default_factory=dict,
        description="controller and robot fields by name, as `hilare montecarlo --set`",
    )
    velocity_window_s: StrictFloat = Field(
        DEFAULT_VELOCITY_WINDOW_S, description="trailing window of the measured velocity [s]"
    )
    runs: StrictInt = Field(
        DEFAULT_EXPERIMENT_RUNS,
        description="number of disturbed runs",
        json_schema_extra={"minimum": 1, "maximum": MAX_EXPERIMENT_RUNS},
    )
    disturbance: str | dict[str, Any] = Field(
        "experiment",
        description="a profile name (`ideal`, `experiment`) or an object of its fields",
    )
    seed: StrictInt = Field(0, description="the experiment's seed; run i's is result.seeds[i]")


class ExperimentList(BaseModel):
    experiments: list[ExperimentRecord]
    total: int
    limit: int
    offset: int


Manager = Depends(experiment_manager)
_ID_RESPONSES: dict[int | str, dict[str, Any]] = {404: ERROR_RESPONSES[404]}


@router.post(
    "",
    status_code=201,
    response_model=JobCreated,
    responses={422: ERROR_RESPONSES[422], 409: ERROR_RESPONSES[409], 429: ERROR_RESPONSES[429]},
    summary="Start a Monte Carlo experiment",
)
def submit_experiment(
    request: ExperimentRequest, response: Response, experiments: ExperimentManager = Manager
) -> ExperimentRecord:
    """Queue an experiment; poll its `url` for `progress` and, once done, `result`."""
    record = experiments.submit(**request.model_dump(), source="api")
    response.headers["Location"] = record.url
    return record


@router.get("", response_model=ExperimentList, summary="List experiments, newest first")
def list_experiments(
    limit: int = Query(20, ge=1, le=200),
    offset: int = Query(0, ge=0, le=MAX_OFFSET),
    experiments: ExperimentManager = Manager,
) -> dict:
    records, total = experiments.list(limit, offset)
    return {"experiments": records, "total": total, "limit": limit, "offset": offset}


@router.get(
    "/{job_id}",
    response_model=ExperimentRecord,
    responses=_ID_RESPONSES,
    summary="An experiment's progress and result",
)
def get_experiment(job_id: str, experiments: ExperimentManager = Manager) -> ExperimentRecord:
    """`result` is `hilare montecarlo --json`'s for the same inputs, once the job has ended."""
    return experiments.get(job_id)


@router.post(
    "/{job_id}/cancel",
    response_model=ExperimentRecord,
    responses={404: ERROR_RESPONSES[404], 409: ERROR_RESPONSES[409]},
    summary="Cancel an experiment",
)
def cancel_experiment(job_id: str, experiments: ExperimentManager = Manager) -> ExperimentRecord:
    """Stop the job before its next chunk of runs; it keeps the result of the runs done."""
    return experiments.cancel(job_id)
