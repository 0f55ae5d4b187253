"""The scene as a scenario and back: the path and platform of the SceneModel, the gains of the
Gains tab, the disturbance and seed of the Realism tab (docs/scenarios.md)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import asdict, replace

import numpy as np

from app.scene.model import SceneModel
from app.scene.panels import Panel
from app.scene.panels.gains import GainsPanel
from app.scene.panels.realism import RealismPanel
from hilare_core.controller import ControllerParams
from hilare_core.errors import require
from hilare_core.scenario import Scenario


def scene_scenario(model: SceneModel, panels: Sequence[Panel] = ()) -> Scenario:
    """The current scene (waypoints, start pose, bounds, obstacles) and the Gains tab's values
    as a scenario; InputError while the scene has fewer than 2 waypoints."""
    state = model.snapshot()
    require(
        len(state.waypoints) >= 2,
        "waypoints",
        f"the scene has {len(state.waypoints)} waypoints; a scenario needs at least 2",
    )
    params = ControllerParams()
    realism: dict = {}
    for panel in panels:
        if isinstance(panel, GainsPanel):
            params = replace(params, **panel.params())
        elif isinstance(panel, RealismPanel):
            realism = panel.run_settings()
    return Scenario(
        waypoints=np.array(state.waypoints, dtype=np.float64),
        start_pose=state.start_pose,
        map=state.obstacle_map,
        params=params,
        **realism,
    )


def load_scene_scenario(
    model: SceneModel, scenario: Scenario, panels: Sequence[Panel] = ()
) -> dict:
    """Show the scenario: its path and platform in the model (undoable), its gains in the
    Gains tab, its disturbance and seed in the Realism tab; returns the scene document."""
    document = {
        "waypoints": scenario.waypoints.tolist(),
        "start_pose": None if scenario.start_pose is None else list(scenario.start_pose),
    }
    if scenario.map is not None:
        document.update(scenario.map.as_dict())
    stored = model.replace(document)
    gains: Mapping[str, float] = asdict(scenario.params)
    for panel in panels:
        if isinstance(panel, GainsPanel):
            panel.set_gains(gains)
        elif isinstance(panel, RealismPanel):
            for name, value in asdict(scenario.disturbance).items():
                panel.fields[name].value = value  # type: ignore[misc]  # viser's stubs
            panel.seed.value = scenario.seed  # type: ignore[misc]  # viser's stubs
    return stored
