"""The Files tab: the scene as a scenario file (download, upload) and a recorded trajectory
(a CSV of t_s,x_mm,y_mm[,theta_rad]) scored on the drawn path, then replayable and comparable
beside the simulated runs."""

from __future__ import annotations

from dataclasses import replace
from pathlib import PurePath

import numpy as np
import viser

from app.scene.panels import Panel, PanelContext
from app.scene.panels.compare_runs import CompareRunsPanel
from app.scene.panels.controls import button, guarded, notify
from app.scene.panels.gains import GainsPanel
from app.scene.panels.replay import ReplayPanel
from app.scene.replay import Timeline
from app.scene.scenario_io import load_scene_scenario, scene_scenario
from hilare_core.controller import ControllerParams
from hilare_core.errors import InputError, require
from hilare_core.evaluate import (
    default_switch_period_s,
    evaluate_trajectory,
    parse_trajectory_csv,
)
from hilare_core.scenario import parse_scenario_json, scenario_json_text

SCENARIO_FILE = "hilare-scenario.json"


def _text(name: str, content: bytes) -> str:
    try:
        return content.decode("utf-8")
    except UnicodeDecodeError:
        raise InputError(name, "is not UTF-8 text") from None


class FilesPanel(Panel):
    title = "Files"

    def __init__(self, ctx: PanelContext) -> None:
        super().__init__(ctx)
        gui = ctx.gui
        gui.add_markdown("**Scenario**: path, platform and gains as one file (docs/scenarios.md)")
        self.download_button = button(
            gui, "Download scenario", self._on_download, icon=viser.Icon.DOWNLOAD
        )
        self.scenario_upload = gui.add_upload_button(
            "Load scenario (JSON)", icon=viser.Icon.UPLOAD, mime_type=".json,application/json"
        )
        self.scenario_upload.on_upload(
            lambda e: guarded(
                e, lambda: self.load_scenario(e.target.value.name, e.target.value.content, e.client)
            )
        )
        gui.add_markdown(
            "**Recorded trajectory**: a CSV `t_s,x_mm,y_mm[,theta_rad]` (e.g. a camera's) "
            "scored on the drawn path with the d_T and v_r of the Gains tab (docs/evaluate.md)"
        )
        self.trajectory_upload = gui.add_upload_button(
            "Evaluate a trajectory (CSV)", icon=viser.Icon.FILE_UPLOAD, mime_type=".csv,text/csv"
        )
        self.trajectory_upload.on_upload(self._on_trajectory_upload)
        self.result = gui.add_markdown("")

    def scenario_text(self) -> str:
        """The scene as a scenario file's text."""
        return scenario_json_text(scene_scenario(self.ctx.model, self.ctx.panels))

    def load_scenario(self, name: str, content: bytes, client=None) -> None:
        """Show an uploaded scenario file (its path, platform and gains)."""
        scenario = parse_scenario_json(_text(name, content), name)
        load_scene_scenario(self.ctx.model, scenario, self.ctx.panels)
        notify(client, "Scenario loaded", f"{len(scenario.waypoints)} waypoints from {name}")

    def evaluate(self, name: str, content: bytes) -> Timeline:
        """Score an uploaded trajectory on the drawn path; it joins the Replay and Compare
        lists and is loaded for replay."""
        waypoints = np.array(self.ctx.model.snapshot().waypoints, dtype=np.float64)
        require(len(waypoints) >= 2, "waypoints", "draw or load the path the trajectory followed")
        trajectory = parse_trajectory_csv(_text(name, content), name)
        gains = self.ctx.panel(GainsPanel).params()
        params = replace(ControllerParams(), **gains)
        score = evaluate_trajectory(
            trajectory,
            waypoints,
            params=params,
            switch_period_s=default_switch_period_s(trajectory),
        )
        timeline = Timeline.from_trajectory(
            f"upload:{PurePath(name).name}",
            f"{PurePath(name).name} (uploaded)",
            trajectory,
            score,
            waypoints,
            params.d_t_mm,
            params.v_r_mm_s,
        )
        replay = self.ctx.panel(ReplayPanel)
        replay.timelines.add_upload(timeline)
        replay.load(timeline.key)
        replay.choose(timeline.key)
        self.ctx.panel(CompareRunsPanel).refresh()
        m = score.metrics
        self.result.content = (
            f"**{timeline.label}**: avg cross-track error "
            f"{m['avg_cross_track_error_mm']:.3f} mm, goal "
            f"{'reached' if m['reached_goal'] else 'not reached'} after {m['duration_s']:.2f} s; "
            "in the Replay and Compare tabs."
        )
        return timeline

    def _on_scenario_upload(self, event) -> None:
        uploaded = event.target.value
        guarded(event, lambda: self.load_scenario(uploaded.name, uploaded.content, event.client))

    def _on_trajectory_upload(self, event) -> None:
        uploaded = event.target.value
        guarded(event, lambda: self.evaluate(uploaded.name, uploaded.content))

    def _on_download(self, event) -> None:
        text = self.scenario_text()
        if event.client is not None:
            event.client.send_file_download(SCENARIO_FILE, text.encode(), save_immediately=True)
