"""/api/tune: tuning jobs over the controller gains; their progress and Pareto front."""

from __future__ import annotations

from fastapi import APIRouter, Depends, Query, Response
from pydantic import BaseModel, ConfigDict, Field, StrictInt

from app.api import tune_manager
from app.api.models import JobCreated, PathSpec
from app.errors import ERROR_RESPONSES
from app.limits import MAX_OFFSET
from app.records import TuneRecord
from app.tuning_jobs import TUNING_DEFAULTS, TuneManager

router = APIRouter(prefix="/api/tune", tags=["tune"])


def _default(name: str) -> str:
    return f"default {TUNING_DEFAULTS[name]!r}"


class TuneRequest(PathSpec):
    """A tuning job on one path (`waypoints` or a `preset`)."""

    model_config = ConfigDict(
        extra="forbid",
        json_schema_extra={
            "examples": [{"preset": "step", "algorithm": "mopso", "evaluations": 2000, "seed": 1}]
        },
    )

    algorithm: str | None = Field(
        None, description=f"mopso, nsga2 or mopso_cd; {_default('algorithm')}"
    )
    evaluations: StrictInt | None = Field(
        None, description=f"simulation budget; {_default('evaluations')}"
    )
    particles: StrictInt | None = Field(
        None, description=f"population size; {_default('particles')}"
    )
    seed: StrictInt | None = Field(None, description=_default("seed"))
    velocity_metric: str | None = Field(
        None, description=f"second objective; {_default('velocity_metric')}"
    )


class TuneList(BaseModel):
    jobs: list[TuneRecord]
    total: int
    limit: int
    offset: int


Manager = Depends(tune_manager)


@router.post(
    "",
    status_code=201,
    response_model=JobCreated,
    responses={422: ERROR_RESPONSES[422], 409: ERROR_RESPONSES[409], 429: ERROR_RESPONSES[429]},
    summary="Start a tuning job",
)
def submit_tuning(
    request: TuneRequest, response: Response, tuner: TuneManager = Manager
) -> TuneRecord:
    """Queue a tuning job; poll its `url` for progress and the front."""
    record = tuner.submit(**request.model_dump(), source="api")
    response.headers["Location"] = record.url
    return record


@router.get("", response_model=TuneList, summary="List tuning jobs, newest first")
def list_tunings(
    limit: int = Query(20, ge=1, le=200),
    offset: int = Query(0, ge=0, le=MAX_OFFSET),
    tuner: TuneManager = Manager,
) -> dict:
    jobs, total = tuner.list(limit, offset)
    return {"jobs": jobs, "total": total, "limit": limit, "offset": offset}


@router.get(
    "/{job_id}",
    response_model=TuneRecord,
    responses={404: ERROR_RESPONSES[404]},
    summary="A tuning job's progress and front",
)
def get_tuning(job_id: str, tuner: TuneManager = Manager) -> TuneRecord:
    return tuner.get(job_id)


@router.post(
    "/{job_id}/cancel",
    response_model=TuneRecord,
    responses={404: ERROR_RESPONSES[404], 409: ERROR_RESPONSES[409]},
    summary="Cancel a tuning job",
)
def cancel_tuning(job_id: str, tuner: TuneManager = Manager) -> TuneRecord:
    """Stop the job after its current iteration; it keeps the front found so far."""
    return tuner.cancel(job_id)
