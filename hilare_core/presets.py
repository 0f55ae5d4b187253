"""Named example paths: the paper's step, rectangle, cursive "So" and PRM-planned trajectories.

Each preset is a scenario file shipped in the package (`hilare_core/scenarios/NAME.json`,
docs/scenarios.md); `preset_scenario` loads it whole, `get_preset` gives its path and map.
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib import resources

import numpy as np

from hilare_core.errors import InputError
from hilare_core.scenario import Scenario, parse_scenario_json

# The presets in the order they are listed.
PRESET_NAMES = ("step", "rectangle", "prm", "so")


@dataclass(frozen=True)
class Preset:
    """A named path: waypoints [mm] (waypoint 0 is the start), a start pose and, for planned
    paths, the obstacle map it was planned on."""

    name: str
    description: str
    waypoints: np.ndarray
    start_pose: tuple[float, float, float]
    map: dict | None = None


def preset_names() -> list[str]:
    """The names of all presets."""
    return list(PRESET_NAMES)


def preset_scenario(name: str) -> Scenario:
    """The scenario file of the preset called name, or InputError listing the valid names.

    The `prm` preset's waypoints are the PRM plan from (200, 200) to (700, 1400) on its map
    with seed 0, stored so that the preset does not move when the planner changes.
    """
    if name not in PRESET_NAMES:
        raise InputError(
            "preset", f"unknown preset {name!r}; choose one of {', '.join(PRESET_NAMES)}"
        )
    text = resources.files("hilare_core.scenarios").joinpath(f"{name}.json").read_text("utf-8")
    return parse_scenario_json(text, f"preset {name}")


def get_preset(name: str) -> Preset:
    """The preset called name, or InputError listing the valid names."""
    scenario = preset_scenario(name)
    return Preset(
        name=scenario.name,
        description=scenario.description,
        waypoints=np.array(scenario.waypoints),
        start_pose=scenario.resolved_start_pose(),
        map=None if scenario.map is None else scenario.map.as_dict(),
    )
