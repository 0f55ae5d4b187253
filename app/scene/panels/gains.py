"""The Gains tab: the controller's gains and limits, and the control law, the next run uses.

Each field is checked as it is typed, against the controller's own rules
(`hilare_core.controller.ControllerParams`): a value it refuses ("-5" for k1, "abc") brings a
notification with the rule and the field's last valid value back; an unfinished number ("",
"-", "1e") is left to finish, and goes back to the last valid value when a page loads. Runs
and tuning use the last valid values. A line under the fields names those that differ from
the paper's.
"""

from __future__ import annotations

import functools
import re
import threading
from collections.abc import Mapping
from dataclasses import asdict

from app.scene.panels import Panel, PanelContext
from app.scene.panels.controls import button, notify
from app.scene.panels.law import LawControl
from hilare_core.controller import ControllerParams
from hilare_core.errors import InputError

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
NUMBER = re.compile(r"[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?")
# What a number looks like while it is being typed: "", "-", ".", "1.", "1e", "1e-".
UNFINISHED = re.compile(r"[+-]?(\d*\.?\d*)([eE][+-]?)?")
PAPER = {name: getattr(ControllerParams(), name) for name in GAIN_FIELDS}


def shown(value: float) -> str:
    """A gain as its field shows it."""
    return f"{value:g}"


def differences(values: Mapping[str, float]) -> str:
    """The line naming the fields that differ from the paper's values."""
    changed = [
        f"{GAIN_FIELDS[name]} {shown(value)} (paper {shown(PAPER[name])})"
        for name, value in values.items()
        if value != PAPER[name]
    ]
    if not changed:
        return "All gains are the paper's."
    return "**Differs from the paper's:** " + "; ".join(changed)


class GainsPanel(Panel):
    title = "Gains"

    def __init__(self, ctx: PanelContext) -> None:
        super().__init__(ctx)
        self._lock = threading.RLock()  # setting a field calls _on_edit on this thread
        self._values = dict(PAPER)  # the last valid value of each field
        self.gains = {}
        for name, label in GAIN_FIELDS.items():
            handle = ctx.gui.add_text(label, shown(PAPER[name]))
            handle.on_update(functools.partial(self._on_edit, name=name))
            self.gains[name] = handle
        self.changed = ctx.gui.add_markdown(differences(self._values))
        self.law = LawControl(ctx.gui)
        self.reset_button = button(
            ctx.gui, "Reset to the paper's", lambda e: self.set_gains(asdict(ControllerParams()))
        )
        ctx.server.on_client_connect(lambda client: self._restore_unfinished())

    def params(self) -> dict[str, float]:
        """The last valid values, as a run's `params`."""
        with self._lock:
            return dict(self._values)

    def set_gains(self, values: Mapping[str, float]) -> None:
        """Show these values (fields not in GAIN_FIELDS are ignored); InputError if the
        controller refuses them."""
        with self._lock:
            new = {**self._values, **{k: float(v) for k, v in values.items() if k in GAIN_FIELDS}}
            ControllerParams(**new)
            self._values = new
            for name, handle in self.gains.items():
                handle.value = shown(new[name])  # type: ignore[misc]  # viser's stubs
            self.changed.content = differences(new)

    def _on_edit(self, event, name: str) -> None:
        """A field changed in a browser: take a valid value, refuse a bad one, wait for an
        unfinished one."""
        handle = self.gains[name]
        text = handle.value.strip()
        with self._lock:
            last = self._values[name]
            if NUMBER.fullmatch(text):
                try:
                    ControllerParams(**{**self._values, name: float(text)})
                except InputError as exc:
                    refused = str(exc)
                else:
                    self._values[name] = float(text)
                    self.changed.content = differences(self._values)
                    return
            elif UNFINISHED.fullmatch(text):
                return
            else:
                refused = f"{name}: must be a number, got {text!r}"
            handle.value = shown(last)  # type: ignore[misc]  # viser's stubs
        notify(
            event.client,
            f"{GAIN_FIELDS[name]} refused",
            f"{refused}; back to {shown(last)}",
            color="red",
        )

    def _restore_unfinished(self) -> None:
        """A page loads: fields left unfinished show their last valid value again."""
        with self._lock:
            for name, handle in self.gains.items():
                if not NUMBER.fullmatch(handle.value.strip()):
                    handle.value = shown(self._values[name])  # type: ignore[misc]  # viser's stubs
