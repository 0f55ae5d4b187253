"""Named example paths: the paper's step, rectangle, cursive "So" and PRM-planned trajectories."""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from hilare_core.errors import InputError
from hilare_core.maps import ObstacleMap, parse_map
from hilare_core.paths import default_start_pose
from hilare_core.planner import PlanResult, plan_path


@dataclass(frozen=True)
class Preset:
    """A named path: waypoints [mm] (waypoint 0 is the start), a start pose and, for planned
    paths, the obstacle map it was planned on."""

    name: str
    description: str
    waypoints: np.ndarray
    start_pose: tuple[float, float, float]
    map: dict | None = None


def _step() -> Preset:
    corners = [(200, 200), (400, 200), (400, 400), (600, 400), (600, 600), (800, 600), (800, 800)]
    return Preset(
        "step",
        "A staircase of three 200 mm steps from (200, 200) to (800, 800), the kind of "
        "step-shaped path the paper tunes on (§3, Fig. 7).",
        np.array(corners, dtype=float),
        (200.0, 200.0, 0.0),
    )


def _rectangle() -> Preset:
    corners = [(200, 200), (600, 200), (600, 500), (200, 500), (200, 200)]
    return Preset(
        "rectangle",
        "The paper's 400 × 300 mm rectangle (§4.2.2), once round from (200, 200) heading +x.",
        np.array(corners, dtype=float),
        (200.0, 200.0, 0.0),
    )


def _so() -> Preset:
    # One forward stroke: the S from its top right, a loop under it, then the o clockwise with
    # an exit tail; 43 waypoints like the paper's hand-drawn word (§4.2.3).
    stroke = [
        (470, 1030),
        (431, 1082),
        (371, 1108),
        (305, 1106),
        (249, 1074),
        (225, 1013),
        (245, 952),
        (295, 909),
        (354, 881),
        (411, 847),
        (456, 799),
        (478, 737),
        (474, 672),
        (444, 614),
        (391, 575),
        (328, 555),
        (262, 553),
        (205, 582),
        (152, 611),
        (120, 557),
        (146, 499),
        (206, 472),
        (272, 471),
        (337, 479),
        (401, 498),
        (461, 525),
        (514, 564),
        (546, 621),
        (565, 684),
        (600, 739),
        (661, 760),
        (718, 730),
        (738, 668),
        (721, 605),
        (671, 564),
        (607, 569),
        (567, 619),
        (569, 684),
        (604, 739),
        (664, 766),
        (729, 776),
        (795, 773),
        (860, 760),
    ]
    points = np.array(stroke, dtype=float)
    return Preset(
        "so",
        'The cursive word "So" as one connected stroke of 43 waypoints, drivable forward '
        "(the paper's cursive-script experiment, §4.2.3).",
        points,
        default_start_pose(points),
    )


@functools.lru_cache(maxsize=1)
def _prm_plan() -> tuple[ObstacleMap, PlanResult]:
    """The prm platform and its PRM path, planned once (seed 0); both are immutable."""
    obstacle_map = parse_map(
        {
            "bounds": [0, 0, 1000, 1500],
            "obstacles": [
                {"polygon": [[100, 420], [380, 420], [380, 520], [100, 520]]},
                {"polygon": [[620, 300], [760, 300], [760, 440], [620, 440]]},
                {"circle": [420, 850, 80]},
                {"circle": [800, 780, 70]},
                {"polygon": [[520, 1080], [760, 1080], [760, 1180], [520, 1180]]},
                {"polygon": [[130, 1120], [300, 1230], [130, 1300]]},
            ],
        }
    )
    return obstacle_map, plan_path(obstacle_map, (200, 200), (700, 1400), seed=0)


def _prm() -> Preset:
    obstacle_map, plan = _prm_plan()
    return Preset(
        "prm",
        "The paper's autonomous run (§4.2.1): PRM waypoints from (200, 200) to (700, 1400) "
        f"around six obstacles on a 1000 × 1500 mm platform ({plan.length_mm:.0f} mm).",
        plan.waypoints,
        default_start_pose(plan.waypoints),
        obstacle_map.as_dict(),
    )


_BUILDERS: dict[str, Callable[[], Preset]] = {
    "step": _step,
    "rectangle": _rectangle,
    "prm": _prm,
    "so": _so,
}


def preset_names() -> list[str]:
    """The names of all presets."""
    return list(_BUILDERS)


def get_preset(name: str) -> Preset:
    """The preset called name, or InputError listing the valid names."""
    try:
        builder = _BUILDERS[name]
    except KeyError:
        raise InputError(
            "preset", f"unknown preset {name!r}; choose one of {', '.join(_BUILDERS)}"
        ) from None
    return builder()
