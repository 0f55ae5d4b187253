"""The Path tab's drawing tools: freehand strokes, a written word, an imported SVG.

`DrawControls(ctx)` adds, in the Waypoints folder: the spacing and tolerance every drawn line
is made into waypoints with (`hilare_core.strokes.stroke_to_waypoints`, docs/strokes.md), the
freehand `StrokeTool` (shift-drag on the platform), a word box with its height and *Write*
(`hilare_core.text.text_waypoints`, docs/text.md) and an SVG upload
(`hilare_core.svg.svg_waypoints`, fitted to the platform). Write and the SVG replace the path;
bad input becomes a notification naming the field, and the path stays as it was.
"""

from __future__ import annotations

import viser

from app.scene.freehand import StrokeTool
from app.scene.model import EDIT, MODE, OBSTACLES, SceneState
from app.scene.panels import PanelContext
from app.scene.panels.controls import button, guarded, notify
from hilare_core.errors import InputError
from hilare_core.strokes import (
    DEFAULT_SPACING_MM,
    DEFAULT_TOLERANCE_MM,
    SPACING_RANGE_MM,
    TOLERANCE_RANGE_MM,
    check_spacing,
)
from hilare_core.svg import svg_waypoints
from hilare_core.text import DEFAULT_HEIGHT_MM, HEIGHT_RANGE_MM, text_waypoints

FREEHAND_HELP = "**Shift-drag** on the platform draws a stroke; it becomes waypoints on release."


class DrawControls:
    """The drawing widgets of the Path tab (built inside its Waypoints folder)."""

    def __init__(self, ctx: PanelContext) -> None:
        self.ctx = ctx
        gui = ctx.gui
        with gui.add_folder("Draw"):
            gui.add_markdown(FREEHAND_HELP)
            self.spacing = gui.add_number(
                "Spacing (mm)",
                DEFAULT_SPACING_MM,
                min=SPACING_RANGE_MM[0],
                max=SPACING_RANGE_MM[1],
                step=1.0,
                hint="longest gap between the waypoints of a drawn line",
            )
            self.tolerance = gui.add_number(
                "Tolerance (mm)",
                DEFAULT_TOLERANCE_MM,
                min=TOLERANCE_RANGE_MM[0],
                max=TOLERANCE_RANGE_MM[1],
                step=0.5,
                hint="how far the waypoints may stray from the drawn line",
            )
            self.word = gui.add_text("Word", "So")
            self.height = gui.add_number(
                "Height (mm)",
                DEFAULT_HEIGHT_MM,
                min=HEIGHT_RANGE_MM[0],
                max=HEIGHT_RANGE_MM[1],
                step=10.0,
                hint="height of a capital letter",
            )
            self.write_button = button(gui, "Write", self._on_write, icon=viser.Icon.WRITING)
            self.all_paths = gui.add_checkbox(
                "All SVG paths", False, hint="join every path of the SVG, not just the first"
            )
            self.svg_upload = gui.add_upload_button(
                "Import SVG", icon=viser.Icon.VECTOR, mime_type=".svg,image/svg+xml"
            )
            self.svg_upload.on_upload(self._on_svg)
        self.strokes = StrokeTool(ctx.layers, ctx.model, self.settings)

    def settings(self) -> tuple[float, float]:
        """(spacing_mm, tolerance_mm) as set, checked by the core."""
        return check_spacing(self.spacing.value, self.tolerance.value)

    def on_model_change(self, state: SceneState, changed: frozenset) -> None:
        if MODE in changed or OBSTACLES in changed or EDIT in changed:
            self.strokes.show_target(state)

    def write(self, word: str, height_mm: float) -> int:
        """Replace the path by the word written `height_mm` high; returns the waypoint count."""
        spacing_mm, tolerance_mm = self.settings()
        points = text_waypoints(
            word, height_mm=height_mm, spacing_mm=spacing_mm, tolerance_mm=tolerance_mm
        )
        return self.ctx.model.set_waypoints(points, field="word")

    def import_svg(self, name: str, content: bytes) -> int:
        """Replace the path by the SVG's first path (or all paths), fitted to the platform."""
        try:
            text = content.decode("utf-8")
        except UnicodeDecodeError:
            raise InputError(name, "is not UTF-8 text") from None
        spacing_mm, tolerance_mm = self.settings()
        points = svg_waypoints(
            text,
            bounds=self.ctx.model.snapshot().bounds,
            all_paths=bool(self.all_paths.value),
            spacing_mm=spacing_mm,
            tolerance_mm=tolerance_mm,
        )
        return self.ctx.model.set_waypoints(points, field=name)

    def _on_write(self, event) -> None:
        word, height_mm = self.word.value, self.height.value
        n = self.write(word, height_mm)
        notify(event.client, "Written", f"{word!r}: {n} waypoints, {height_mm:g} mm high")

    def _on_svg(self, event) -> None:
        uploaded = event.target.value

        def load() -> None:
            n = self.import_svg(uploaded.name, uploaded.content)
            notify(event.client, "SVG imported", f"{n} waypoints from {uploaded.name}")

        guarded(event, load)
