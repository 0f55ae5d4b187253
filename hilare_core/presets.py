"""Named example paths: the paper's step, rectangle and cursive "So" trajectories."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from hilare_core.errors import InputError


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


_BUILDERS: dict[str, Callable[[], Preset]] = {
    "step": _step,
    "rectangle": _rectangle,
}


def preset_names() -> list[str]:
    """The names of all presets."""
    return list(_BUILDERS)


def get_preset(name: str) -> Preset:
    """The preset called name, or InputError listing the valid names."""
    try:
        builder = _BUILDERS[name]
    except KeyError:
        raise InputError("preset", f"unknown preset {name!r}; choose one of {', '.join(_BUILDERS)}") from None
    return builder()
