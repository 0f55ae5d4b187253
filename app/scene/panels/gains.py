"""The Gains tab: the controller's gains and limits, and the control law, the next run uses."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict

from app.scene.panels import Panel, PanelContext
from app.scene.panels.controls import button
from app.scene.panels.law import LawControl
from hilare_core.controller import ControllerParams

# Gains and limits shown in the panel, with their labels.
GAIN_FIELDS = {
    "k1": "k1 [1/s]",
    "k2": "k2 [1/mm²]",
    "k3": "k3 [1/mm]",
    "v_r_mm_s": "v_r [mm/s]",
    "v_max_mm_s": "v_max [mm/s]",
    "omega_max_rad_s": "ω_max [rad/s]",
    "d_t_mm": "d_T [mm]",
}


class GainsPanel(Panel):
    title = "Gains"

    def __init__(self, ctx: PanelContext) -> None:
        super().__init__(ctx)
        defaults = ControllerParams()
        self.gains = {
            name: ctx.gui.add_number(
                label, getattr(defaults, name), step=0.0001 if name[0] == "k" else 0.1
            )
            for name, label in GAIN_FIELDS.items()
        }
        self.law = LawControl(ctx.gui)
        self.reset_button = button(
            ctx.gui, "Reset to the paper's", lambda e: self.set_gains(asdict(defaults))
        )

    def params(self) -> dict[str, float]:
        """The fields as a run's `params`."""
        return {name: float(handle.value) for name, handle in self.gains.items()}

    def set_gains(self, values: Mapping[str, float]) -> None:
        """Show these values (fields not in GAIN_FIELDS are ignored)."""
        for name, handle in self.gains.items():
            if name in values:
                handle.value = float(values[name])  # type: ignore[misc]  # viser's stubs
