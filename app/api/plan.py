"""POST /api/plan: PRM waypoints from start to goal around a map's obstacles."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter
from pydantic import BaseModel, ConfigDict, Field, StrictFloat, StrictInt

from app.errors import ERROR_RESPONSES
from hilare_core.maps import parse_map
from hilare_core.planner import plan_path

router = APIRouter(prefix="/api/plan", tags=["plan"])


class PlanRequest(BaseModel):
    """A planning problem; left-out options take `hilare plan`'s defaults."""

    model_config = ConfigDict(
        extra="forbid",
        json_schema_extra={
            "examples": [
                {
                    "map": {
                        "bounds": [0, 0, 1000, 1500],
                        "obstacles": [
                            {"polygon": [[300, 600], [700, 600], [700, 800], [300, 800]]}
                        ],
                    },
                    "start": [500, 200],
                    "goal": [500, 1300],
                    "samples": 500,
                    "seed": 1,
                }
            ]
        },
    )

    map: dict[str, Any] = Field(
        description='{"bounds": [xmin, ymin, xmax, ymax], "obstacles": [{"polygon": [[x, y], '
        '...]} | {"circle": [x, y, r]}]} [mm]'
    )
    start: tuple[StrictFloat, StrictFloat] = Field(description="[x_mm, y_mm]")
    goal: tuple[StrictFloat, StrictFloat] = Field(description="[x_mm, y_mm]")
    samples: StrictInt | None = Field(None, description="roadmap samples (default 1000)")
    seed: StrictInt | None = Field(None, description="sampling seed (default 0)")
    margin_mm: StrictFloat | None = Field(
        None, description="clearance beyond the robot radius [mm]"
    )


class PlanResponse(BaseModel):
    waypoints: list[tuple[float, float]] = Field(description="start first, goal last [mm]")
    length_mm: float
    min_clearance_mm: float = Field(description="robot centre to nearest obstacle or edge [mm]")
    planning_ms: float
    roadmap_nodes: int


@router.post(
    "", response_model=PlanResponse, responses={422: ERROR_RESPONSES[422]}, summary="Plan a path"
)
def plan(request: PlanRequest) -> dict:
    """Collision-free waypoints (422 naming the field if the map, start or goal is bad, or no
    path exists); submit them to POST /api/runs."""
    options = request.model_dump(include={"samples", "seed", "margin_mm"}, exclude_none=True)
    result = plan_path(parse_map(request.map, "map"), request.start, request.goal, **options)
    return result.as_dict()
