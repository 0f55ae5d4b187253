"""The control panel: one module per tab, each a `Panel` subclass; `viser_scene.PANELS` lists
them in tab order. Adding a tab is adding a module here and its class to `PANELS`.

A panel builds its widgets in `__init__` (called inside its tab, so `ctx.gui` adds to it),
reads and edits the scene through the `PanelContext`, and may override:

- ``start()`` / ``stop()``: subscribe to (and leave) a manager's events;
- ``on_model_change(state, changed)``: the SceneModel changed (model lock held; be quick);
- ``tick()``: every `publisher.PLOT_HZ`, on the publisher thread (plots, texts, lists).

Widgets are global: every open browser tab shows and edits the same ones. Handlers run on
viser's thread pool; wrap them with `controls.button` / `controls.actions`, which turn bad input
and refused actions into a notification.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import ClassVar, TypeVar

import viser

from app.comparisons import ComparisonManager
from app.experiments import ExperimentManager
from app.runs import RunManager
from app.scene.layers import SceneLayers
from app.scene.model import SceneModel, SceneState
from app.scene.publisher import Publisher
from app.tuning_jobs import TuneManager

P = TypeVar("P", bound="Panel")


@dataclass
class PanelContext:
    """What a panel works with; `panels` holds the tabs built so far (see `panel`);
    `experiments` and `comparisons` are None in a scene built without them."""

    server: viser.ViserServer
    model: SceneModel
    runs: RunManager
    tuner: TuneManager
    layers: SceneLayers
    publisher: Publisher
    panels: list[Panel] = field(default_factory=list)
    experiments: ExperimentManager | None = None
    comparisons: ComparisonManager | None = None

    @property
    def gui(self) -> viser.GuiApi:
        return self.server.gui

    def panel(self, kind: type[P]) -> P:
        """The panel of class `kind` (LookupError if there is none)."""
        for panel in self.panels:
            if isinstance(panel, kind):
                return panel
        raise LookupError(f"no {kind.__name__} in the control panel")


class Panel:
    """A tab of the control panel; see the module docstring."""

    title: ClassVar[str]

    def __init__(self, ctx: PanelContext) -> None:
        self.ctx = ctx

    def start(self) -> None:
        """Called once every panel is built."""

    def stop(self) -> None:
        """Called before the server stops."""

    def on_model_change(self, state: SceneState, changed: frozenset) -> None:
        """The scene model changed (`changed`: model.PATH, OBSTACLES, EDIT, MODE)."""

    def tick(self) -> None:
        """Periodic refresh on the publisher thread."""


def build_panels(ctx: PanelContext, kinds: Iterable[type[Panel]]) -> list[Panel]:
    """One tab per panel class, in order, into ctx.panels."""
    tabs = ctx.gui.add_tab_group()
    for kind in kinds:
        with tabs.add_tab(kind.title):
            ctx.panels.append(kind(ctx))
    return ctx.panels
