"""The Compare tab: control laws side by side on the drawn path (a comparison job, as
`hilare compare`); once done, their robots drive the path at once, one colour per law, and a
table shows each law's metrics (mean ± 95 % CI half-width), reached fraction and gains.

The replay runs on a thread of its own at `compare_layer.FRAME_HZ`; a new comparison, or the
server stopping, ends it.
"""

from __future__ import annotations

import threading
from collections.abc import Callable

from app.jobs import FINAL_STATUSES, JobEvent, JobStatus
from app.records import ComparisonRecord
from app.scene.compare_layer import FRAME_HZ, ComparisonLayer, Replay
from app.scene.model import PATH, SceneState
from app.scene.panels import Panel, PanelContext
from app.scene.panels.controls import button
from app.scene.panels.gains import GainsPanel
from app.scene.panels.realism import run_settings
from hilare_core.controllers import CONTROLLER_NAMES
from hilare_core.errors import InputError, require

DEFAULT_CHECKED = ("kanayama", "pure_pursuit")
MAX_GUI_RUNS = 100
DEFAULT_SPEED = 10
# Names of compare_layer.COLORS, for the legend.
COLOR_NAMES = ("orange", "blue", "green", "pink", "yellow", "sky blue")
# The metrics the table shows: key, column head, digits.
TABLE_METRICS = (
    ("avg_cross_track_error_mm", "CTE mm", 2),
    ("avg_linear_velocity_error_mm_s", "vel. err mm/s", 2),
    ("duration_s", "time s", 1),
)


def _cell(row: dict, key: str, digits: int) -> str:
    mean, ci = row["mean"][key], row["ci95"][key]
    if ci is None or ci[1] == ci[0]:
        return f"{mean:.{digits}f}"
    return f"{mean:.{digits}f} ± {(ci[1] - ci[0]) / 2:.{digits}f}"


def table_text(record: ComparisonRecord) -> str:
    """The status line and, once there is a result, one table row per law in its colour."""
    head = f"**{record.status}** · {record.progress:.0%}"
    if record.error:
        head += f": {record.error}"
    if not record.result:
        return head
    result = record.result
    lines = [
        f"{head} · {result['runs']} run(s) per law, "
        + ("tuned (knee points)" if result["tuned"] else "default gains"),
        "",
        "| law | " + " | ".join(h for _, h, _ in TABLE_METRICS) + " | reached |",
        "|---|" + "---|" * (len(TABLE_METRICS) + 1),
    ]
    for index, row in enumerate(result["controllers"]):
        colour = COLOR_NAMES[index % len(COLOR_NAMES)]
        cells = " | ".join(_cell(row, key, digits) for key, _, digits in TABLE_METRICS)
        lines.append(
            f"| **{row['controller']}** ({colour}) | {cells} | {row['reached_fraction']:.0%} |"
        )
    lines.append("")
    for row in result["controllers"]:
        gains = ", ".join(f"{k} {v:.3g}" for k, v in row["params"].items())
        lines.append(f"- {row['controller']}: {gains}")
    return "\n".join(lines)


class ComparePanel(Panel):
    title = "Controllers"

    def __init__(self, ctx: PanelContext) -> None:
        super().__init__(ctx)
        gui = ctx.gui
        self.checks = {
            name: gui.add_checkbox(name, initial_value=name in DEFAULT_CHECKED)
            for name in CONTROLLER_NAMES
        }
        self.n_runs = gui.add_number("runs", 1, min=1, max=MAX_GUI_RUNS, step=1)
        self.tuned = gui.add_checkbox("tuned (MOPSO knee)", initial_value=False)
        self.speed = gui.add_slider("Speed [×]", min=1, max=50, step=1, initial_value=DEFAULT_SPEED)
        self.compare_button = button(gui, "Compare", self._on_compare)
        self.progress = gui.add_progress_bar(0.0, visible=False)
        self.table = gui.add_markdown(
            "Tick the laws to compare and press **Compare**: their robots then drive the drawn "
            "path at once, one colour per law."
        )
        self.layer = ComparisonLayer(ctx.server)
        self.comparison_id: str | None = None
        self.replay: Replay | None = None
        self.frames_shown = 0
        self._lock = threading.Lock()
        self._shown: ComparisonRecord | None = None
        self._dirty = False
        self._stale = False  # the path changed since the followed comparison was started
        self._replay_lock = threading.Lock()  # one replay started or ended at a time
        self._stop_replay = threading.Event()
        self._replay_thread: threading.Thread | None = None
        self._unsubscribe: Callable[[], None] | None = None

    def start(self) -> None:
        if self.ctx.comparisons is not None:
            self._unsubscribe = self.ctx.comparisons.subscribe(self.on_comparison_event)
        else:
            self.compare_button.disabled = True

    def stop(self) -> None:
        if self._unsubscribe is not None:
            self._unsubscribe()
        with self._replay_lock:
            self._end_replay()

    def on_model_change(self, state: SceneState, changed: frozenset) -> None:
        """An edited path takes the robots of a comparison on the old one away."""
        if PATH not in changed:
            return
        with self._lock:
            self._stale = True  # a comparison still running will not replay
        if self.layer.drawn:
            with self._replay_lock:
                self._end_replay()
                self.layer.clear()

    def chosen(self) -> list[str]:
        return [name for name, check in self.checks.items() if check.value]

    def _on_compare(self, event) -> None:
        comparisons = self.ctx.comparisons
        if comparisons is None:
            raise InputError("controllers", "this scene has no comparison manager")
        runs = self.n_runs.value
        require(float(runs).is_integer(), "runs", f"must be an integer, got {runs!r}")
        state = self.ctx.model.snapshot()
        # Both locks, so that the job's events (even its end) wait until it is the one followed
        # and the old robots are gone (lock order: the replay lock first).
        with self._replay_lock:
            with self._lock:
                record = comparisons.submit(
                    [list(p) for p in state.waypoints],
                    start_pose=state.start_pose,
                    controllers=self.chosen(),
                    params=self.ctx.panel(GainsPanel).params(),
                    tuned=bool(self.tuned.value),
                    runs=int(runs),
                    source="gui",
                    **run_settings(self.ctx),
                )
                self.comparison_id, self._stale = record.id, False
                self._shown, self._dirty = record, True
            self._end_replay()
            self.layer.clear()

    def on_comparison_event(self, event: JobEvent) -> None:
        """ComparisonManager events (its delivery thread): follow the job Compare started;
        once it has rows, replay them."""
        record = event.record
        with self._lock:
            if record is None or event.job_id != self.comparison_id:
                return
            self._shown, self._dirty = record, True
            stale = self._stale
        done = event.kind == "finished" and record.status == JobStatus.DONE
        if done and record.result and not stale:
            assert self.ctx.comparisons is not None
            self.play(Replay.of(self.ctx.comparisons.recorded_runs(record.id), self.speed.value))

    def play(self, replay: Replay) -> None:
        """Drive the robots of `replay` in step on the replay thread (ending any replay)."""
        with self._replay_lock:
            self._end_replay()
            with self.ctx.server.atomic():  # the robots appear where they start
                self.layer.start(replay.names)
                self.layer.show(replay, 0)
            self._stop_replay = stop = threading.Event()
            with self._lock:
                self.replay, self.frames_shown = replay, 1
            thread = threading.Thread(
                target=self._replay, args=(replay, stop), name="hilare-compare-replay", daemon=True
            )
            thread.start()
            self._replay_thread = thread

    def _replay(self, replay: Replay, stop: threading.Event) -> None:
        previous = 0
        for frame in range(1, replay.n_frames):
            if stop.wait(1.0 / FRAME_HZ):
                return
            with self.ctx.server.atomic():
                self.layer.show(replay, frame, previous)
            previous = frame
            with self._lock:
                self.frames_shown = frame + 1

    def _end_replay(self) -> None:
        """Stop the replay thread and wait for it (`_replay_lock` held)."""
        self._stop_replay.set()
        if self._replay_thread is not None:
            self._replay_thread.join()
            self._replay_thread = None

    def tick(self) -> None:
        """The followed comparison's progress and table, when they changed; a run playing
        ends the replay and takes its robots away."""
        if self.layer.drawn and not self.ctx.publisher.idle():
            with self._replay_lock:
                self._end_replay()
                self.layer.clear()
        with self._lock:
            record, dirty = self._shown, self._dirty
            self._dirty = False
        if record is None or not dirty:
            return
        finished = record.status in FINAL_STATUSES
        self.progress.visible = not finished
        self.progress.value = 100.0 * record.progress  # type: ignore[misc]  # viser's stubs
        self.compare_button.disabled = not finished
        self.table.content = table_text(record)
