"""/api/tune: tuning jobs over the controller gains; their progress and Pareto front."""

from __future__ import annotations

from typing import Literal

from fastapi import APIRouter, Depends, Query, Response
from pydantic import BaseModel, ConfigDict, Field

from app.api import tune_manager
from app.errors import ERROR_RESPONSES
from app.limits import MAX_OFFSET
from app.tuning_jobs import TUNING_DEFAULTS, TuneManager

router = APIRouter(prefix="/api/tune", tags=["tune"])

Status = Literal["queued", "running", "done", "failed", "cancelled", "interrupted"]


def _default(name: str) -> str:
    return f"default {TUNING_DEFAULTS[name]!r}"


class TuneRequest(BaseModel):
    """A tuning job on one path (`waypoints` or a `preset`)."""

    model_config = ConfigDict(
        extra="forbid",
        json_schema_extra={
            "examples": [{"preset": "step", "algorithm": "mopso", "evaluations": 2000, "seed": 1}]
        },
    )

    waypoints: list[tuple[float, float]] | None = Field(None, description="[[x_mm, y_mm], ...]")
    preset: str | None = Field(None, description="a preset name (GET /api/presets)")
    start_pose: tuple[float, float, float] | None = Field(
        None, description="[x_mm, y_mm, theta_rad]"
    )
    algorithm: str | None = Field(
        None, description=f"mopso, nsga2 or mopso_cd; {_default('algorithm')}"
    )
    evaluations: int | None = Field(
        None, description=f"simulation budget; {_default('evaluations')}"
    )
    particles: int | None = Field(None, description=f"population size; {_default('particles')}")
    seed: int | None = Field(None, description=_default("seed"))
    velocity_metric: str | None = Field(
        None, description=f"second objective; {_default('velocity_metric')}"
    )


class TuneCreated(BaseModel):
    id: str
    status: Status
    url: str


class FrontPoint(BaseModel):
    params: dict[str, float] = Field(description="k1, k2, k3, v_max_mm_s, omega_max_rad_s")
    objectives: dict[str, float] = Field(description="avg cross-track [mm], velocity [mm/s] error")


class TuneRecord(BaseModel):
    id: str
    url: str
    status: Status
    source: Literal["api", "gui"]
    created_at: str
    started_at: str | None
    finished_at: str | None
    algorithm: str
    particles: int
    seed: int
    velocity_metric: str
    preset: str | None
    waypoints: list[tuple[float, float]]
    start_pose: tuple[float, float, float]
    progress: float = Field(description="0-1")
    evaluations: int = Field(description="simulations run so far")
    evaluations_total: int = Field(description="the budget")
    front: list[FrontPoint] = Field(description="non-dominated points, by cross-track error")
    hypervolume: float | None
    reference_point: dict[str, float] | None
    error: str | None


class TuneList(BaseModel):
    jobs: list[TuneRecord]
    total: int
    limit: int
    offset: int


Manager = Depends(tune_manager)


@router.post(
    "",
    status_code=201,
    response_model=TuneCreated,
    responses={422: ERROR_RESPONSES[422], 409: ERROR_RESPONSES[409], 429: ERROR_RESPONSES[429]},
    summary="Start a tuning job",
)
def submit_tuning(request: TuneRequest, response: Response, tuner: TuneManager = Manager) -> dict:
    """Queue a tuning job; poll its `url` for progress and the front."""
    record = tuner.submit(**request.model_dump(), source="api")
    response.headers["Location"] = record["url"]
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
def get_tuning(job_id: str, tuner: TuneManager = Manager) -> dict:
    return tuner.get(job_id)


@router.post(
    "/{job_id}/cancel",
    response_model=TuneRecord,
    responses={404: ERROR_RESPONSES[404], 409: ERROR_RESPONSES[409]},
    summary="Cancel a tuning job",
)
def cancel_tuning(job_id: str, tuner: TuneManager = Manager) -> dict:
    """Stop the job after its current iteration; it keeps the front found so far."""
    return tuner.cancel(job_id)
