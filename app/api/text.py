"""POST /api/text: a word in a Hershey script font as one cursive waypoint path."""

from __future__ import annotations

from fastapi import APIRouter
from pydantic import BaseModel, ConfigDict, Field, StrictFloat, StrictStr

from app.errors import ERROR_RESPONSES
from hilare_core.paths import default_start_pose
from hilare_core.strokes import DEFAULT_SPACING_MM, DEFAULT_TOLERANCE_MM
from hilare_core.text import (
    DEFAULT_FONT,
    DEFAULT_HEIGHT_MM,
    DEFAULT_ORIGIN_MM,
    FONTS,
    HEIGHT_RANGE_MM,
    text_waypoints,
)

router = APIRouter(prefix="/api/text", tags=["text"])


class TextRequest(BaseModel):
    """A word to write; left-out options take `hilare text`'s defaults."""

    model_config = ConfigDict(
        extra="forbid",
        json_schema_extra={"examples": [{"word": "So", "height_mm": 400, "origin_mm": [100, 400]}]},
    )

    word: StrictStr = Field(description="printable ASCII; i-dots and t-crosses are left out")
    height_mm: StrictFloat = Field(
        DEFAULT_HEIGHT_MM,
        description=f"height of a capital [mm], {HEIGHT_RANGE_MM[0]:g}-{HEIGHT_RANGE_MM[1]:g}",
    )
    origin_mm: tuple[StrictFloat, StrictFloat] = Field(
        DEFAULT_ORIGIN_MM, description="start of the baseline [x_mm, y_mm]"
    )
    font: StrictStr = Field(DEFAULT_FONT, description=f"one of {', '.join(FONTS)}")
    spacing_mm: StrictFloat = Field(
        DEFAULT_SPACING_MM, description="longest gap between waypoints [mm]"
    )
    tolerance_mm: StrictFloat = Field(
        DEFAULT_TOLERANCE_MM, description="simplification tolerance [mm]"
    )


class TextPath(BaseModel):
    """Waypoints and start pose in the shape of POST /api/runs and PUT /api/scene."""

    waypoints: list[tuple[float, float]] = Field(description="[[x_mm, y_mm], ...] in writing order")
    start_pose: tuple[float, float, float] = Field(description="waypoint 0, facing waypoint 1")


@router.post(
    "", response_model=TextPath, responses={422: ERROR_RESPONSES[422]}, summary="Write a word"
)
def write_text(request: TextRequest) -> dict:
    """The word as one forward-drivable stroke (422 naming the field for an empty word, a
    character the font lacks, a height out of range or an unknown font)."""
    waypoints = text_waypoints(**request.model_dump())
    return {"waypoints": waypoints.tolist(), "start_pose": default_start_pose(waypoints)}
