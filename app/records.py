"""The records of jobs as the API shows them and as threads pass them around (typed, validated
from the stored rows): a run's summary and whole record, a tuning job's record."""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel, Field

from app.jobs import JobRecord


class RunSummary(JobRecord):
    """A run as GET /api/runs lists it."""

    realtime: bool
    speed: float
    preset: str | None
    metrics: dict[str, Any] | None = Field(
        description="same keys and values as `hilare simulate --json`; null until it ends"
    )
    log_rows: int | None = Field(description="rows (1 ms ticks) of the log; null: no log")
    logs: dict[str, str] | None = Field(description="URLs of the CSV, JSON and MCAP logs")
    progress: float | None = Field(description="0-1 while queued, running, paused, done")


class RunRecord(RunSummary):
    """The whole record: the summary plus the run's inputs as resolved."""

    waypoints: list[tuple[float, float]]
    start_pose: tuple[float, float, float]
    params: dict[str, float] = Field(description="every controller and robot field")
    velocity_window_s: float
    map: dict[str, Any] | None = Field(
        None, description="the platform's bounds and obstacles, for a run made from a scenario"
    )


class FrontPoint(BaseModel):
    params: dict[str, float] = Field(description="k1, k2, k3, v_max_mm_s, omega_max_rad_s")
    objectives: dict[str, float] = Field(description="avg cross-track [mm], velocity [mm/s] error")


class TuneRecord(JobRecord):
    """A tuning job: its request, progress and front."""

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
