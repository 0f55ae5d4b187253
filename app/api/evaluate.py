"""POST /api/evaluate: score a recorded trajectory with the paper's metrics (docs/evaluate.md)."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter
from pydantic import BaseModel, ConfigDict, Field, StrictFloat

from app.errors import ERROR_RESPONSES
from hilare_core.controller import ControllerParams
from hilare_core.errors import require
from hilare_core.evaluate import (
    EVALUATION_PARAMS,
    Trajectory,
    default_switch_period_s,
    evaluate_trajectory,
    make_trajectory,
    parse_trajectory_csv,
)
from hilare_core.parameters import apply_assignments
from hilare_core.presets import get_preset
from hilare_core.robot import RobotSpec
from hilare_core.simulate import DEFAULT_VELOCITY_WINDOW_S

router = APIRouter(prefix="/api/evaluate", tags=["evaluate"])


class TrajectoryColumns(BaseModel):
    """Timestamped poses as columns of equal length; t_s strictly increasing."""

    model_config = ConfigDict(extra="forbid")

    t_s: list[StrictFloat] = Field(description="sample times [s]")
    x_mm: list[StrictFloat]
    y_mm: list[StrictFloat]
    theta_rad: list[StrictFloat] | None = None


class EvaluateRequest(BaseModel):
    """A trajectory (`trajectory` columns or `trajectory_csv` text) and the path it followed."""

    model_config = ConfigDict(
        extra="forbid",
        json_schema_extra={
            "examples": [
                {
                    "trajectory": {
                        "t_s": [0.0, 2.0, 4.0, 6.0],
                        "x_mm": [0.0, 80.0, 160.0, 240.0],
                        "y_mm": [0.0, 1.0, -1.0, 0.0],
                    },
                    "waypoints": [[0, 0], [240, 0]],
                },
                {
                    "trajectory_csv": "t_s,x_mm,y_mm\n0,0,0\n2,80,1\n4,160,-1\n6,240,0\n",
                    "preset": "so",
                },
            ]
        },
    )

    trajectory: TrajectoryColumns | None = Field(None, description="the samples as columns")
    trajectory_csv: str | None = Field(
        None, description="or the samples as CSV text, header t_s,x_mm,y_mm[,theta_rad]"
    )
    waypoints: list[tuple[StrictFloat, StrictFloat]] | None = Field(
        None, description="[[x_mm, y_mm], ...]; or give `preset`"
    )
    preset: str | None = Field(None, description="a preset name: its waypoints")
    start_pose: tuple[StrictFloat, StrictFloat, StrictFloat] | None = Field(
        None, description="the pose at t = 0 s; default: the first sample is the start"
    )
    params: dict[str, StrictFloat] = Field(
        default_factory=dict, description=f"{' and '.join(EVALUATION_PARAMS)} (default the paper's)"
    )
    velocity_window_s: StrictFloat = Field(
        DEFAULT_VELOCITY_WINDOW_S, description="trailing window of the measured velocity [s]"
    )
    switch_period_s: StrictFloat | None = Field(
        None,
        description="test the waypoint switch at multiples of this on the log's clock; default "
        "every sample, or the control period for this product's own run log",
    )

    def samples(self) -> Trajectory:
        """The validated trajectory (errors name the column and sample or CSV line)."""
        require(
            (self.trajectory is None) != (self.trajectory_csv is None),
            "trajectory",
            "give either trajectory (columns) or trajectory_csv (text), exactly one",
        )
        if self.trajectory_csv is not None:
            return parse_trajectory_csv(self.trajectory_csv, "trajectory_csv")
        columns = self.trajectory
        assert columns is not None
        return make_trajectory(columns.t_s, columns.x_mm, columns.y_mm, columns.theta_rad)


@router.post(
    "",
    responses={422: ERROR_RESPONSES[422]},
    summary="Score a recorded trajectory",
)
def evaluate(request: EvaluateRequest) -> dict[str, Any]:
    """The metrics of `hilare evaluate --json` for the same trajectory, path and options."""
    for name in request.params:
        require(
            name in EVALUATION_PARAMS,
            f"params.{name}",
            f"does not affect an evaluation; use {', '.join(EVALUATION_PARAMS)}",
        )
    trajectory = request.samples()
    waypoints: object = request.waypoints
    if request.preset is not None:
        require(request.waypoints is None, "preset", "give either waypoints or a preset, not both")
        waypoints = get_preset(request.preset).waypoints
    else:
        require(request.waypoints is not None, "waypoints", "are required unless a preset is given")
    _, params = apply_assignments(dict(request.params), RobotSpec(), ControllerParams())
    period = request.switch_period_s
    if period is None:
        period = default_switch_period_s(trajectory)
    score = evaluate_trajectory(
        trajectory,
        waypoints,
        start_pose=request.start_pose,
        params=params,
        velocity_window_s=request.velocity_window_s,
        switch_period_s=period,
    )
    return score.metrics
