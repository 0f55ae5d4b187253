"""The Realism tab: the robot's errors (a disturbance profile and a seed) that Run uses, and
"Run × N", a Monte Carlo experiment whose N true paths are drawn faintly with the metrics'
mean ± 95 % CI (docs/experiment.md).

A disturbed run draws two trails: the robot's own estimate (Eq. 31 from its step counts, red)
and its true path (teal); the robot is drawn where it truly is, and the live plots show what the
overhead camera sees.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import asdict

import numpy as np
import viser

from app.jobs import FINAL_STATUSES, JobEvent, JobStatus
from app.records import ExperimentRecord
from app.scene.live import Trail
from app.scene.panels import Panel, PanelContext
from app.scene.panels.controls import button
from app.scene.panels.gains import GainsPanel
from hilare_core.controller import ControllerParams
from hilare_core.disturbance import (
    PROFILES,
    DisturbanceProfile,
)
from hilare_core.errors import InputError, require
from hilare_core.parameters import apply_assignments
from hilare_core.robot import RobotSpec
from hilare_core.simulate import simulate

CUSTOM = "custom"
DEFAULT_PROFILE = "ideal"  # as REST and `hilare simulate`
DEFAULT_RUNS = 20
MAX_GUI_RUNS = 200
# Run × N draws the true paths of at most this many runs, each thinned to this spacing [mm].
MAX_DRAWN_TRAILS = 50
EXPERIMENT_TRAIL_SPACING_MM = 4.0
# The fields as the panel labels them.
FIELD_LABELS = {
    "start_position_sigma_mm": "start σ [mm]",
    "start_heading_sigma_rad": "heading σ [rad]",
    "wheel_diameter_sigma": "wheel Ø σ [rel]",
    "track_width_sigma": "track σ [rel]",
    "slip_sigma": "slip σ [rel]",
    "step_loss_probability": "step loss P",
    "camera_rate_hz": "camera [Hz]",
    "camera_noise_mm": "camera noise [mm]",
}
LEGEND = (
    "Trails: **red** the robot's own estimate (Eq. 31), **teal** its true path, "
    "**pale teal** the true paths of Run × N. The plots show what the camera sees."
)
# The metrics Run × N shows, with their units.
SHOWN_METRICS = (
    ("avg_cross_track_error_mm", "avg cross-track error", "mm"),
    ("avg_linear_velocity_error_mm_s", "avg velocity error", "mm/s"),
    ("final_odometry_error_mm", "final odometry error", "mm"),
)


def run_settings(ctx: PanelContext) -> dict:
    """`disturbance` and `seed` of the Realism tab for a run (none without the tab)."""
    panel = next((p for p in ctx.panels if isinstance(p, RealismPanel)), None)
    return {} if panel is None else panel.run_settings()


def summary_text(record: ExperimentRecord) -> str:
    """An experiment's status and, once it has a result, the mean ± 95 % CI of its metrics."""
    head = f"**{record.status}** · {record.runs_done} of {record.runs} runs"
    if record.error:
        head += f": {record.error}"
    result = record.result
    if not result:
        return head
    lines = [f"{head} · {result['reached_fraction']:.0%} reached the goal"]
    for key, label, unit in SHOWN_METRICS:
        mean, ci = result["mean"][key], result["ci95"][key]
        spread = "" if ci is None else f" ± {(ci[1] - ci[0]) / 2:.3f}"
        lines.append(f"{label} **{mean:.3f}{spread} {unit}**")
    return "\n\n".join(lines)


class RealismPanel(Panel):
    title = "Realism"

    def __init__(self, ctx: PanelContext) -> None:
        super().__init__(ctx)
        gui = ctx.gui
        self._lock = threading.Lock()
        self._filling = False  # the panel itself is setting the fields
        self.profile_choice = gui.add_dropdown(
            "Profile", (*PROFILES, CUSTOM), initial_value=DEFAULT_PROFILE
        )
        self.seed = gui.add_number("Seed", 0, min=0, step=1)
        initial = PROFILES[DEFAULT_PROFILE]
        with gui.add_folder("Error sources"):
            self.fields = {
                name: gui.add_number(label, getattr(initial, name), min=0.0, step=0.0001)
                for name, label in FIELD_LABELS.items()
            }
        self.check = gui.add_markdown("")
        self.legend = gui.add_markdown(LEGEND)
        self.n_runs = gui.add_number("N runs", DEFAULT_RUNS, min=1, max=MAX_GUI_RUNS, step=1)
        self.run_n_button = button(gui, "Run × N", self._on_run_n, icon=viser.Icon.CHART_DOTS)
        self.progress = gui.add_progress_bar(0.0, visible=False)
        self.summary = gui.add_markdown("")
        self.experiment_id: str | None = None  # the job Run × N follows
        self._shown: ExperimentRecord | None = None  # newest record, for tick()
        self._dirty = False
        self.drawn_trails = 0  # true paths drawn by the last Run × N
        self._unsubscribe: Callable[[], None] | None = None
        self.profile_choice.on_update(lambda _: self._on_profile())
        for handle in self.fields.values():
            handle.on_update(lambda _: self._on_field())

    # The settings Run uses ----------------------------------------------------------------------

    def profile(self) -> DisturbanceProfile:
        """The profile the fields show; InputError naming the field when one is bad."""
        values = {name: handle.value for name, handle in self.fields.items()}
        return DisturbanceProfile(**values)

    def run_settings(self) -> dict:
        """`disturbance` and `seed` for RunManager.submit (InputError if a field is bad)."""
        seed = self.seed.value
        require(float(seed).is_integer(), "seed", f"must be an integer, got {seed!r}")
        return {"disturbance": self.profile(), "seed": int(seed)}

    def _on_profile(self) -> None:
        """A named profile fills the fields; `custom` keeps them."""
        name = self.profile_choice.value
        if name == CUSTOM or self._filling:
            return
        with self._lock:
            self._filling = True
            try:
                for field, value in asdict(PROFILES[name]).items():
                    self.fields[field].value = value  # type: ignore[misc]  # viser's stubs
            finally:
                self._filling = False
        self._validate()

    def _on_field(self) -> None:
        """A field typed: check it, and the profile becomes `custom` unless it is a named one."""
        if self._filling:
            return
        profile = self._validate()
        if profile is None:
            named = CUSTOM
        else:
            named = next((n for n, p in PROFILES.items() if p == profile), CUSTOM)
        if self.profile_choice.value != named:
            with self._lock:
                self._filling = True
                try:
                    self.profile_choice.value = named  # type: ignore[misc]  # viser's stubs
                finally:
                    self._filling = False

    def _validate(self) -> DisturbanceProfile | None:
        """Show the broken field's rule (or nothing) and return the profile, or None."""
        try:
            profile = self.profile()
        except InputError as exc:
            self.check.content = f"**{exc.field}**: {exc.rule}"
            return None
        self.check.content = ""
        return profile

    # Run × N -------------------------------------------------------------------------------

    def start(self) -> None:
        if self.ctx.experiments is not None:
            self._unsubscribe = self.ctx.experiments.subscribe(self.on_experiment_event)
        else:
            self.run_n_button.disabled = True

    def stop(self) -> None:
        if self._unsubscribe is not None:
            self._unsubscribe()

    def _on_run_n(self, event) -> None:
        experiments = self.ctx.experiments
        if experiments is None:
            raise InputError("runs", "this scene has no experiment manager")
        runs = self.n_runs.value
        require(float(runs).is_integer(), "runs", f"must be an integer, got {runs!r}")
        state = self.ctx.model.snapshot()
        record = experiments.submit(
            [list(p) for p in state.waypoints],
            start_pose=state.start_pose,
            params=self.ctx.panel(GainsPanel).params(),
            runs=int(runs),
            source="gui",
            **self.run_settings(),
        )
        with self._lock:
            self.experiment_id = record.id
            self._shown, self._dirty = record, True
        self.ctx.layers.draw_experiment_trails([])
        self.drawn_trails = 0

    def on_experiment_event(self, event: JobEvent) -> None:
        """ExperimentManager events (its delivery thread): follow the job Run × N started; once
        done, draw its true paths on a thread of their own."""
        record = event.record
        with self._lock:
            if record is None or event.job_id != self.experiment_id:
                return
            self._shown, self._dirty = record, True
        if event.kind == "finished" and record.status == JobStatus.DONE and record.result:
            threading.Thread(
                target=self._draw_trails, args=(record,), name="hilare-mc-trails", daemon=True
            ).start()

    def _draw_trails(self, record: ExperimentRecord) -> None:
        """Re-simulate up to MAX_DRAWN_TRAILS of the runs (a seed reproduces its run) and draw
        their true paths, thinned."""
        robot, params = apply_assignments(record.params, RobotSpec(), ControllerParams())
        profile = DisturbanceProfile(**record.disturbance)
        trails = []
        for seed in (record.result or {}).get("seeds", [])[:MAX_DRAWN_TRAILS]:
            result = simulate(
                np.array(record.waypoints),
                start_pose=record.start_pose,
                robot=robot,
                params=params,
                velocity_window_s=record.velocity_window_s,
                disturbance=profile,
                seed=seed,
            )
            trail = Trail(spacing_mm=EXPERIMENT_TRAIL_SPACING_MM)
            trail.extend(result.trace[:, 12:14])
            trails.append(trail.points())
        with self._lock:
            if record.id != self.experiment_id:
                return  # a newer Run × N has started
            self.ctx.layers.draw_experiment_trails(trails)
            self.drawn_trails = len(trails)

    def tick(self) -> None:
        """The followed experiment's progress and summary, when they changed."""
        with self._lock:
            record, dirty = self._shown, self._dirty
            self._dirty = False
        if record is None or not dirty:
            return
        finished = record.status in FINAL_STATUSES
        self.progress.visible = not finished
        self.progress.value = 100.0 * record.progress  # type: ignore[misc]  # viser's stubs
        self.run_n_button.disabled = not finished
        self.summary.content = summary_text(record)
