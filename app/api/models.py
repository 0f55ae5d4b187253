"""Request and response pieces every job kind's API shares: the path and the status."""

from __future__ import annotations

from pydantic import BaseModel, Field, StrictFloat

from app.jobs import JobStatus

Status = JobStatus  # serialised as its value: "queued", "running", ...


class PathSpec(BaseModel):
    """The path a job runs on: `waypoints` or a `preset`, and optionally a start pose."""

    waypoints: list[tuple[StrictFloat, StrictFloat]] | None = Field(
        None, description="[[x_mm, y_mm], ...]; waypoint 0 is the start. Or give `preset`."
    )
    preset: str | None = Field(None, description="a preset name (GET /api/presets)")
    start_pose: tuple[StrictFloat, StrictFloat, StrictFloat] | None = Field(
        None,
        description="[x_mm, y_mm, theta_rad]; default the preset's, or waypoint 0 facing 1",
    )


class JobCreated(BaseModel):
    """The answer to a job's POST: where to poll it."""

    id: str
    status: Status
    url: str
