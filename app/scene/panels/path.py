"""The Path tab: presets, the editing mode (waypoints, obstacles, plan), file upload, PRM."""

from __future__ import annotations

from collections.abc import Callable

import viser

from app.scene.model import EDIT, MODE, PATH
from app.scene.panels import Panel, PanelContext
from app.scene.panels.controls import actions, button, notify
from app.scene.panels.draw import DrawControls
from app.scene.panels.uploads import guarded_upload
from app.scene.state import MODES, SceneState
from hilare_core.presets import preset_names


def hint(state: SceneState) -> str:
    """What the next click does in this state."""
    if state.mode == "obstacles":
        if state.obstacle_shape == "polygon":
            return f"click vertices ({len(state.pending)} so far), then **Finish polygon**"
        if state.pending:
            return "click the opposite corner of the box"
        if state.selected is not None:
            return f"obstacle {state.selected} selected: **Delete** removes it"
        return "click two corners for a box; click an obstacle to select it"
    if state.mode == "plan":
        if state.plan_start is None or state.plan_goal is not None:
            return "click the start (or press **Plan** to plan between the path's ends)"
        return "click the goal, then press **Plan**"
    if state.setting_start:
        return "click where the robot starts" if not state.pending else "click where it faces"
    return f"{len(state.waypoints)} waypoints · click the ground to add one, drag one to move it"


class PathPanel(Panel):
    title = "Path"

    def __init__(self, ctx: PanelContext) -> None:
        super().__init__(ctx)
        gui, model = ctx.gui, ctx.model
        self.preset = gui.add_dropdown("Preset", preset_names(), initial_value="so")
        button(gui, "Load preset", lambda e: model.load_preset(self.preset.value))
        self.mode = actions(gui, "Mode", {m.capitalize(): self._mode_setter(m) for m in MODES})
        self.hint = gui.add_markdown("")
        with gui.add_folder("Waypoints") as self.waypoint_folder:
            actions(
                gui,
                "Edit",
                {
                    "Undo": lambda e: model.undo(),
                    "Clear": lambda e: model.clear_waypoints(),
                    "Close loop": lambda e: model.close_loop(),
                },
            )
            button(gui, "Set start pose", lambda e: model.begin_start_pose())
            upload = gui.add_upload_button(
                "Upload waypoints (JSON/CSV)",
                icon=viser.Icon.UPLOAD,
                mime_type=".json,.csv,application/json,text/csv",
            )
            upload.on_upload(self._on_upload)
            self.draw = DrawControls(ctx)
        with gui.add_folder("Obstacles", visible=False) as self.obstacle_folder:
            actions(
                gui,
                "Shape",
                {
                    "Box": lambda e: model.set_obstacle_shape("box"),
                    "Polygon": lambda e: model.set_obstacle_shape("polygon"),
                },
            )
            actions(
                gui,
                "Edit",
                {
                    "Finish polygon": lambda e: model.finish_polygon(),
                    "Delete": lambda e: model.delete_selected(),
                    "Undo": lambda e: model.undo(),
                },
            )
        with gui.add_folder("Plan", visible=False) as self.plan_folder:
            self.samples = gui.add_number("PRM samples", 1000, min=10, max=50_000, step=10)
            button(gui, "Plan", self._on_plan, icon=viser.Icon.ROUTE_2)

    def on_model_change(self, state: SceneState, changed: frozenset) -> None:
        if changed & {EDIT, MODE, PATH}:  # PATH: the waypoint count
            self.waypoint_folder.visible = state.mode == "waypoints"
            self.obstacle_folder.visible = state.mode == "obstacles"
            self.plan_folder.visible = state.mode == "plan"
            self.hint.content = f"**{state.mode.capitalize()}** · {hint(state)}"
        self.draw.on_model_change(state, changed)

    def _mode_setter(self, mode: str) -> Callable:
        return lambda event: self.ctx.model.set_mode(mode)

    def _on_upload(self, event) -> None:
        uploaded = event.target.value

        def load() -> None:
            n = self.ctx.model.load_file(uploaded.name, uploaded.content)
            notify(event.client, "Waypoints loaded", f"{n} waypoints from {uploaded.name}")

        guarded_upload(event, load)

    def _on_plan(self, event) -> None:
        result = self.ctx.model.plan(samples=int(self.samples.value))
        notify(
            event.client,
            "Planned",
            f"{len(result.waypoints)} waypoints, {result.length_mm:.0f} mm, clearance "
            f"{result.min_clearance_mm:.0f} mm, in {result.planning_ms:.0f} ms",
            color="green",
        )
