"""GET /api/presets and /api/presets/{name}: the named example paths of hilare_core."""

from __future__ import annotations

from fastapi import APIRouter
from pydantic import BaseModel

from app.errors import ERROR_RESPONSES, NotFound
from hilare_core.errors import InputError
from hilare_core.paths import waypoints_document
from hilare_core.presets import get_preset, preset_names

router = APIRouter(prefix="/api/presets", tags=["presets"])


class PresetSummary(BaseModel):
    name: str
    description: str
    n_waypoints: int


class PresetDetail(BaseModel):
    """A preset in the waypoint file format (`hilare presets NAME --json`)."""

    name: str
    description: str
    waypoints: list[tuple[float, float]]
    start_pose: tuple[float, float, float]
    map: dict | None = None


@router.get("", response_model=list[PresetSummary], summary="List the presets")
def list_presets() -> list[dict]:
    """Every preset with its description and number of waypoints."""
    presets = [get_preset(name) for name in preset_names()]
    return [
        {"name": p.name, "description": p.description, "n_waypoints": len(p.waypoints)}
        for p in presets
    ]


@router.get(
    "/{name}",
    response_model=PresetDetail,
    response_model_exclude_none=True,
    responses={404: ERROR_RESPONSES[404]},
    summary="One preset's waypoints, start pose and (for planned paths) map",
)
def show_preset(name: str) -> dict:
    """Waypoints [mm], start pose [mm, mm, rad] and, for planned paths, the obstacle map."""
    try:
        preset = get_preset(name)
    except InputError as exc:
        raise NotFound(str(exc)) from None
    return {
        "name": preset.name,
        "description": preset.description,
        **waypoints_document(preset.waypoints, preset.start_pose),
        "map": preset.map,
    }
