"""/api/runs: submit runs (a path or a scenario), read them, their logs and scenarios, compare
them, pause, resume, cancel, delete."""

from __future__ import annotations

from dataclasses import asdict
from typing import Any

from fastapi import APIRouter, Depends, Query, Response
from fastapi.responses import FileResponse
from pydantic import BaseModel, ConfigDict, Field, StrictBool, StrictFloat, StrictInt

from app.api import run_manager
from app.api.models import JobCreated, PathSpec
from app.errors import ERROR_RESPONSES
from app.limits import MAX_OFFSET
from app.records import RunRecord, RunSummary
from app.run_request import MAX_SPEED, MIN_SPEED
from app.runs import RunManager
from hilare_core.compare import compare_metrics
from hilare_core.errors import InputError, require
from hilare_core.scenario import parse_scenario, scenario_document
from hilare_core.simulate import DEFAULT_VELOCITY_WINDOW_S

router = APIRouter(prefix="/api/runs", tags=["runs"])


class RunRequest(PathSpec):
    """A run: `waypoints` or a `preset`, optionally a start pose and parameter fields; or a
    whole `scenario` document."""

    model_config = ConfigDict(
        extra="forbid",
        json_schema_extra={
            "examples": [
                {"preset": "so"},
                {"scenario": {"format_version": 1, "waypoints": [[0, 0], [300, 0]]}},
                {
                    "waypoints": [[200, 200], [600, 200], [600, 500]],
                    "start_pose": [200, 200, 0],
                    "params": {"k2": 3.0, "v_r_mm_s": 40},
                    "realtime": True,
                    "speed": 10,
                },
                {"preset": "rectangle", "disturbance": "experiment", "seed": 7},
                {"preset": "so", "disturbance": {"slip_sigma": 0.05}, "seed": 1},
                {"preset": "so", "controller": {"name": "pure_pursuit", "lookahead_mm": 50}},
            ]
        },
    )

    params: dict[str, StrictFloat] = Field(
        default_factory=dict,
        description="controller and robot fields by name, as `hilare simulate --set NAME=VALUE`",
    )
    velocity_window_s: StrictFloat = Field(
        DEFAULT_VELOCITY_WINDOW_S, description="trailing window of the measured velocity [s]"
    )
    realtime: StrictBool = Field(False, description="play back at `speed` × real time")
    speed: StrictFloat = Field(
        1.0,
        description="× real time for realtime runs",
        json_schema_extra={"minimum": MIN_SPEED, "maximum": MAX_SPEED},
    )
    disturbance: str | dict[str, Any] | None = Field(
        None,
        description="the robot's errors: a profile name (`ideal`, `experiment`) or an object of "
        "its fields (missing ones 0), as `hilare simulate --disturbance`; default `ideal`",
    )
    seed: StrictInt = Field(0, description="the run's seed, 0 ... 2^63 - 1")
    controller: str | dict[str, Any] | None = Field(
        None,
        description="the control law: a name (`kanayama`, `pure_pursuit`, "
        '`regulated_pure_pursuit`, `turn_then_go`) or {"name": law, parameter: value, ...}, '
        "as a scenario's `controller` (docs/controllers.md); default `kanayama`",
    )

    scenario: dict[str, Any] | None = Field(
        None,
        description="a scenario document (docs/scenarios.md) instead of waypoints, preset, "
        "start_pose, params, velocity_window_s, disturbance, seed and controller",
    )

    def run_inputs(self) -> dict[str, Any]:
        """The path, parameters and platform of the run, from the fields or the scenario."""
        if self.scenario is None:
            return {
                "waypoints": self.waypoints,
                "preset": self.preset,
                "start_pose": self.start_pose,
                "params": self.params,
                "velocity_window_s": self.velocity_window_s,
                "disturbance": self.disturbance,
                "seed": self.seed,
                "controller": self.controller,
            }
        clash = sorted(_SCENARIO_EXCLUDES & self.model_fields_set)
        if clash:
            raise InputError(clash[0], "give either a scenario or this field, not both")
        scenario = parse_scenario(self.scenario, "scenario")
        return {
            "waypoints": scenario.waypoints,
            "start_pose": scenario.resolved_start_pose(),
            "params": {**asdict(scenario.params), **asdict(scenario.robot)},
            "velocity_window_s": scenario.velocity_window_s,
            "disturbance": scenario.disturbance,
            "seed": scenario.seed,
            "controller": {"name": scenario.controller.name, **scenario.controller.values},
            "obstacle_map": scenario.map,
        }


# Fields a scenario replaces.
_SCENARIO_EXCLUDES = frozenset(
    {
        "waypoints",
        "preset",
        "start_pose",
        "params",
        "velocity_window_s",
        "disturbance",
        "seed",
        "controller",
    }
)


class RunList(BaseModel):
    runs: list[RunSummary]
    total: int
    limit: int
    offset: int


Manager = Depends(run_manager)
_ID_RESPONSES: dict[int | str, dict[str, Any]] = {404: ERROR_RESPONSES[404]}
_CONTROL_RESPONSES: dict[int | str, dict[str, Any]] = {
    404: ERROR_RESPONSES[404],
    409: ERROR_RESPONSES[409],
}


@router.post(
    "",
    status_code=201,
    response_model=JobCreated,
    responses={code: ERROR_RESPONSES[code] for code in (409, 422, 429, 507)},
    summary="Submit a run",
)
def submit_run(request: RunRequest, response: Response, runs: RunManager = Manager) -> RunRecord:
    """Queue a batch or realtime run; poll its `url` until `status` is `done`."""
    record = runs.submit(
        **request.run_inputs(),
        realtime=request.realtime,
        speed=request.speed,
        source="api",
    )
    response.headers["Location"] = record.url
    return record


@router.get("", response_model=RunList, summary="List runs, newest first")
def list_runs(
    limit: int = Query(50, ge=1, le=500),
    offset: int = Query(0, ge=0, le=MAX_OFFSET),
    runs: RunManager = Manager,
) -> dict:
    """A page of run summaries (no inputs) and the total number of runs."""
    records, total = runs.list(limit, offset)
    return {"runs": records, "total": total, "limit": limit, "offset": offset}


class Comparison(BaseModel):
    """Runs side by side (hilare_core.compare.compare_metrics)."""

    runs: list[str]
    reference: str
    metrics: dict[str, dict[str, Any]] = Field(
        description='metric -> {"values", "difference", "relative_difference"}, in run order; '
        "differences from the reference (the first run), null for flags and lists"
    )


# Before /{run_id}: "compare" is not a run id.
@router.get(
    "/compare",
    response_model=Comparison,
    responses={404: ERROR_RESPONSES[404], 422: ERROR_RESPONSES[422]},
    summary="Compare the metrics of stored runs",
)
def compare_runs(
    ids: str = Query(
        description="two or more run ids, comma-separated; the first is the reference"
    ),
    runs: RunManager = Manager,
) -> dict:
    """Each metric of each run and its difference from the first run's."""
    wanted = [i.strip() for i in ids.split(",") if i.strip()]
    require(len(wanted) >= 2, "ids", f"needs at least 2 run ids, got {len(wanted)}")
    return compare_metrics({i: runs.get(i).metrics or {} for i in wanted})


@router.get("/{run_id}", response_model=RunRecord, responses=_ID_RESPONSES, summary="One run")
def get_run(run_id: str, runs: RunManager = Manager) -> RunRecord:
    """The whole record with `metrics` once the run has ended."""
    return runs.get(run_id)


@router.get(
    "/{run_id}/log.csv",
    response_class=FileResponse,
    responses={**_CONTROL_RESPONSES, 200: {"content": {"text/csv": {}}}},
    summary="The 1 ms log as CSV",
)
def get_log_csv(run_id: str, runs: RunManager = Manager) -> FileResponse:
    """One row per tick, the columns of `hilare simulate --log-csv`."""
    return FileResponse(
        runs.log_path(run_id, "csv"), media_type="text/csv", filename=f"hilare-{run_id}.csv"
    )


@router.get(
    "/{run_id}/log.json",
    response_class=FileResponse,
    responses={**_CONTROL_RESPONSES, 200: {"content": {"application/json": {}}}},
    summary="The 1 ms log as JSON",
)
def get_log_json(run_id: str, runs: RunManager = Manager) -> FileResponse:
    """The run's metadata plus every column, as `hilare simulate --log-json`."""
    return FileResponse(
        runs.log_path(run_id, "json"),
        media_type="application/json",
        filename=f"hilare-{run_id}.json",
    )


@router.get(
    "/{run_id}/log.mcap",
    response_class=FileResponse,
    responses={**_CONTROL_RESPONSES, 200: {"content": {"application/octet-stream": {}}}},
    summary="The run as MCAP, for Foxglove",
)
def get_log_mcap(run_id: str, runs: RunManager = Manager) -> FileResponse:
    """Poses, path, obstacles, velocities and errors, as `hilare simulate --log-mcap`."""
    return FileResponse(
        runs.log_path(run_id, "mcap"),
        media_type="application/octet-stream",
        filename=f"hilare-{run_id}.mcap",
    )


@router.get(
    "/{run_id}/scenario",
    responses=_CONTROL_RESPONSES,
    summary="The scenario that reproduces a run",
)
def get_run_scenario(run_id: str, runs: RunManager = Manager) -> dict:
    """A scenario document (docs/scenarios.md): POST it back as `{"scenario": ...}`."""
    return scenario_document(runs.scenario(run_id))


@router.post(
    "/{run_id}/pause",
    response_model=RunRecord,
    responses=_CONTROL_RESPONSES,
    summary="Pause a realtime run",
)
def pause_run(run_id: str, runs: RunManager = Manager) -> RunRecord:
    """Hold a running realtime run's playback (409 for other runs)."""
    return runs.pause(run_id)


@router.post(
    "/{run_id}/resume",
    response_model=RunRecord,
    responses=_CONTROL_RESPONSES,
    summary="Resume a paused run",
)
def resume_run(run_id: str, runs: RunManager = Manager) -> RunRecord:
    """Continue a paused run where it was."""
    return runs.resume(run_id)


@router.post(
    "/{run_id}/cancel",
    response_model=RunRecord,
    responses=_CONTROL_RESPONSES,
    summary="Cancel a queued or realtime run",
)
def cancel_run(run_id: str, runs: RunManager = Manager) -> RunRecord:
    """Cancel a queued run, or stop a realtime run keeping its log up to there."""
    return runs.cancel(run_id)


@router.delete(
    "/{run_id}", status_code=204, responses=_CONTROL_RESPONSES, summary="Delete a finished run"
)
def delete_run(run_id: str, runs: RunManager = Manager) -> Response:
    """Remove the record and its log files (409 while the run is active)."""
    runs.delete(run_id)
    return Response(status_code=204)
