"""The records of jobs as the API shows them and as threads pass them around (typed, validated
from the stored rows): a run's summary and whole record, a tuning job's record."""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel, Field

from app.jobs import JobRecord
from hilare_core.disturbance import DISTURBANCE_FIELDS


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
    seed: int = Field(0, description="the run's seed (its disturbance's random numbers)")


class RunRecord(RunSummary):
    """The whole record: the summary plus the run's inputs as resolved."""

    waypoints: list[tuple[float, float]]
    start_pose: tuple[float, float, float]
    params: dict[str, float] = Field(description="every controller and robot field")
    velocity_window_s: float
    disturbance: dict[str, float] = Field(
        default_factory=lambda: dict.fromkeys(DISTURBANCE_FIELDS, 0.0),
        description="every field of the run's disturbance profile (all 0: the ideal model)",
    )
    drawn: dict[str, float] | None = Field(
        None,
        description="what the seed drew: true start pose, wheel diameters [mm], track width "
        "[mm]; null until the run ends",
    )
    map: dict[str, Any] | None = Field(
        None, description="the platform's bounds and obstacles, for a run made from a scenario"
    )
    controller: dict[str, Any] = Field(
        default_factory=lambda: {"name": "kanayama"},
        description='the control law: {"name": law, its own parameters (defaults filled in)}',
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


class ExperimentRecord(JobRecord):
    """A Monte Carlo experiment: its request, progress and result."""

    preset: str | None
    waypoints: list[tuple[float, float]]
    start_pose: tuple[float, float, float]
    params: dict[str, float] = Field(description="every controller and robot field")
    velocity_window_s: float
    runs: int = Field(description="runs requested")
    seed: int = Field(description="the experiment's seed; run i's is `result.seeds[i]`")
    disturbance: dict[str, float] = Field(description="every field of the runs' profile")
    progress: float = Field(description="0-1")
    runs_done: int = Field(description="runs simulated so far")
    result: dict[str, Any] | None = Field(
        description="as `hilare montecarlo --json`: runs, reached_fraction, mean, std, ci95, "
        "seeds; null until it ends"
    )


class ComparisonRecord(JobRecord):
    """A comparison of control laws: its request, progress and result."""

    preset: str | None
    waypoints: list[tuple[float, float]]
    start_pose: tuple[float, float, float]
    controllers: list[dict[str, Any]] = Field(
        description='the laws compared, each {"name": law, its own parameters}'
    )
    params: dict[str, float] = Field(description="every shared controller and robot field")
    tuned: bool
    tune_evaluations: int
    runs: int = Field(description="runs per controller")
    seed: int
    disturbance: dict[str, float] = Field(description="every field of the runs' profile")
    progress: float = Field(description="0-1")
    result: dict[str, Any] | None = Field(
        description="as `hilare compare --json`: controllers [{controller, params, mean, ci95, "
        "reached_fraction}], runs, disturbance, seed, tuned, cancelled; null until it ends"
    )
