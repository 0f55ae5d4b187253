"""The Help tab: the editing modes, what the mouse does in each, and the keyboard shortcuts."""

from __future__ import annotations

from app.scene.panels import Panel, PanelContext

HELP = """
**Modes** (Path tab)

- *Waypoints*: click the ground to add a waypoint; drag a waypoint to move it;
  **shift-drag** draws a freehand stroke, appended as waypoints on release (spacing and
  tolerance under *Draw*); *Write* replaces the path by a word, *Import SVG* by a drawing.
- *Obstacles*: click two corners for a box, or click the vertices of a polygon then
  *Finish polygon*; click an obstacle to select it.
- *Plan*: click the start, then the goal, then press *Plan*.

**Mouse**

- drag on empty ground: orbit the camera; right-drag: pan; wheel: zoom.

**Keys** (not while typing in a field)

- **Ctrl+Z** (⌘Z): undo the last click or edit (a whole stroke at once)
- **Delete** / **Backspace**: delete the selected obstacle, else the last waypoint
- **Esc**: cancel a pending box, polygon, start pose or Plan start; then leave the mode
"""


class HelpPanel(Panel):
    title = "Help"

    def __init__(self, ctx: PanelContext) -> None:
        super().__init__(ctx)
        self.text = ctx.gui.add_markdown(HELP.strip())
