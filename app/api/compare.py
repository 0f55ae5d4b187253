"""/api/compare: control laws side by side on one path, as `hilare compare`."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, Depends, Query, Response
from pydantic import BaseModel, ConfigDict, Field, StrictBool, StrictFloat, StrictInt, StrictStr

from app.api import comparison_manager
from app.api.models import JobCreated, PathSpec
from app.comparisons import MAX_COMPARISON_RUNS, MAX_COMPARISON_TUNE_EVALUATIONS, ComparisonManager
from app.errors import ERROR_RESPONSES
from app.limits import MAX_OFFSET
from app.records import ComparisonRecord
from hilare_core.controller_comparison import DEFAULT_TUNE_EVALUATIONS
from hilare_core.controllers import CONTROLLER_NAMES

router = APIRouter(prefix="/api/compare", tags=["compare"])


class ComparisonRequest(PathSpec):
    """A comparison on one path (`waypoints` or a `preset`), as `hilare compare`."""

    model_config = ConfigDict(
        extra="forbid",
        json_schema_extra={
            "examples": [
                {"preset": "so", "controllers": ["kanayama", "pure_pursuit"]},
                {
                    "preset": "rectangle",
                    "controllers": list(CONTROLLER_NAMES),
                    "params": {"lookahead_mm": 50.0},
                    "runs": 20,
                    "disturbance": "experiment",
                    "seed": 1,
                },
            ]
        },
    )

    controllers: list[StrictStr] = Field(
        default_factory=lambda: list(CONTROLLER_NAMES),
        description=f"the laws compared, of {', '.join(CONTROLLER_NAMES)} (default: all)",
    )
    params: dict[str, StrictFloat] = Field(
        default_factory=dict,
        description="shared controller and robot fields, and the compared laws' own "
        "parameters, by name, as `hilare compare --set`",
    )
    tuned: StrictBool = Field(False, description="tune each law first, use its front's knee")
    tune_evaluations: StrictInt = Field(
        DEFAULT_TUNE_EVALUATIONS,
        description="tuning budget per law",
        json_schema_extra={"minimum": 1, "maximum": MAX_COMPARISON_TUNE_EVALUATIONS},
    )
    runs: StrictInt = Field(
        1,
        description="runs per controller",
        json_schema_extra={"minimum": 1, "maximum": MAX_COMPARISON_RUNS},
    )
    disturbance: str | dict[str, Any] = Field(
        "ideal", description="a profile name (`ideal`, `experiment`) or an object of its fields"
    )
    seed: StrictInt = Field(0, description="the seed of tuning and of the runs' disturbances")


class ComparisonList(BaseModel):
    comparisons: list[ComparisonRecord]
    total: int
    limit: int
    offset: int


Manager = Depends(comparison_manager)


@router.post(
    "",
    status_code=201,
    response_model=JobCreated,
    responses={422: ERROR_RESPONSES[422], 409: ERROR_RESPONSES[409], 429: ERROR_RESPONSES[429]},
    summary="Start a comparison of controllers",
)
def submit_comparison(
    request: ComparisonRequest, response: Response, comparisons: ComparisonManager = Manager
) -> ComparisonRecord:
    """Queue a comparison; poll its `url` for `progress` and, once done, `result`."""
    record = comparisons.submit(**request.model_dump(), source="api")
    response.headers["Location"] = record.url
    return record


@router.get("", response_model=ComparisonList, summary="List comparisons, newest first")
def list_comparisons(
    limit: int = Query(20, ge=1, le=200),
    offset: int = Query(0, ge=0, le=MAX_OFFSET),
    comparisons: ComparisonManager = Manager,
) -> dict:
    records, total = comparisons.list(limit, offset)
    return {"comparisons": records, "total": total, "limit": limit, "offset": offset}


@router.get(
    "/{job_id}",
    response_model=ComparisonRecord,
    responses={404: ERROR_RESPONSES[404]},
    summary="A comparison's progress and result",
)
def get_comparison(job_id: str, comparisons: ComparisonManager = Manager) -> ComparisonRecord:
    """`result` is `hilare compare --json`'s for the same inputs, once the job has ended."""
    return comparisons.get(job_id)


@router.post(
    "/{job_id}/cancel",
    response_model=ComparisonRecord,
    responses={404: ERROR_RESPONSES[404], 409: ERROR_RESPONSES[409]},
    summary="Cancel a comparison",
)
def cancel_comparison(job_id: str, comparisons: ComparisonManager = Manager) -> ComparisonRecord:
    """Stop the job after the current controller; it keeps the rows done."""
    return comparisons.cancel(job_id)
