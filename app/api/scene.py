"""GET and PUT /api/scene: the path and obstacles every open browser shows and edits; the same
as a scenario document at /api/scene/scenario."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, Request
from pydantic import BaseModel, ConfigDict, Field, StrictFloat

from app.errors import ERROR_RESPONSES
from app.scene.model import SceneModel
from app.scene.scenario_io import load_scene_scenario, scene_scenario
from hilare_core.maps import DEFAULT_PLATFORM_MM
from hilare_core.scenario import parse_scenario, scenario_document

router = APIRouter(prefix="/api/scene", tags=["scene"])


class Scene(BaseModel):
    """The editing state, in the shapes of the run request (`waypoints`, `start_pose`) and of
    the plan request's map (`obstacles`, `bounds`)."""

    model_config = ConfigDict(
        extra="forbid",
        json_schema_extra={
            "examples": [
                {
                    "waypoints": [[200, 200], [600, 200], [600, 500]],
                    "start_pose": [200, 200, 0],
                    "obstacles": [{"polygon": [[300, 300], [400, 300], [400, 400]]}],
                    "bounds": [0, 0, 1000, 1500],
                }
            ]
        },
    )

    waypoints: list[tuple[StrictFloat, StrictFloat]] = Field(
        description="[[x_mm, y_mm], ...]; waypoint 0 is the start (any number while editing)"
    )
    start_pose: tuple[StrictFloat, StrictFloat, StrictFloat] | None = Field(
        None, description="[x_mm, y_mm, theta_rad]; null: waypoint 0 facing waypoint 1"
    )
    obstacles: list[dict] = Field(
        default_factory=list,
        description='[{"polygon": [[x, y], ...]} | {"circle": [x, y, r]}] [mm], within bounds',
    )
    bounds: tuple[StrictFloat, StrictFloat, StrictFloat, StrictFloat] = Field(
        DEFAULT_PLATFORM_MM, description="the platform [xmin, ymin, xmax, ymax] [mm]"
    )


def _model(request: Request) -> SceneModel:
    return request.app.state.scene.model


@router.get("", response_model=Scene, summary="The scene the browsers show")
def get_scene(request: Request) -> dict:
    """Waypoints, start pose, obstacles and platform bounds as drawn in the browser."""
    return _model(request).document()


@router.put(
    "",
    response_model=Scene,
    responses={422: ERROR_RESPONSES[422]},
    summary="Replace the scene; every open browser redraws",
)
def put_scene(scene: Scene, request: Request) -> dict:
    """Replace path and obstacles (validated like run and plan requests; Undo restores the
    previous scene in the browser)."""
    return _model(request).replace(scene.model_dump())


def _panels(request: Request) -> list:
    return request.app.state.scene.panels


@router.get(
    "/scenario",
    responses={422: ERROR_RESPONSES[422]},
    summary="The scene as a scenario document",
)
def get_scene_scenario(request: Request) -> dict:
    """Path, start pose, bounds, obstacles and the Gains tab's values (docs/scenarios.md);
    422 while the scene has fewer than 2 waypoints."""
    return scenario_document(scene_scenario(_model(request), _panels(request)))


@router.put(
    "/scenario",
    responses={422: ERROR_RESPONSES[422]},
    summary="Load a scenario into the scene; every open browser redraws",
)
def put_scene_scenario(request: Request, document: dict[str, Any]) -> dict:
    """Show the scenario's path and platform and put its gains in the Gains tab; answers the
    scene as a scenario document (errors name `scenario.<key>`)."""
    scenario = parse_scenario(document, "scenario")
    load_scene_scenario(_model(request), scenario, _panels(request))
    return scenario_document(scene_scenario(_model(request), _panels(request)))
