"""The control-law control of the Gains tab: a law and its own parameters for the next run."""

from __future__ import annotations

import functools

import viser

from app.scene.panels.controls import notify
from hilare_core.controllers import CONTROLLER_NAMES, CONTROLLERS, Controller
from hilare_core.errors import InputError


class LawControl:
    """A dropdown of the laws and, below it, the chosen law's parameters (each checked with
    its own rule as it is typed: a value out of range is a red notification)."""

    def __init__(self, gui: viser.GuiApi) -> None:
        self.law = gui.add_dropdown("Control law", CONTROLLER_NAMES, initial_value="kanayama")
        self.values: dict[str, dict[str, viser.GuiNumberHandle]] = {}
        for name, spec in CONTROLLERS.items():
            self.values[name] = {}
            for parameter in spec.parameters:
                handle = gui.add_number(
                    parameter.name,
                    parameter.default,
                    max=parameter.maximum,
                    step=0.01,
                    hint=parameter.description,
                    visible=name == "kanayama",
                )
                handle.on_update(functools.partial(self._check, parameter=parameter))
                self.values[name][parameter.name] = handle
        self.law.on_update(lambda event: self._show())

    def controller(self) -> dict:
        """The chosen law as a run's `controller`: {"name": law, parameter: value, ...};
        InputError naming the parameter when a value breaks its rule."""
        name = self.law.value
        values = {key: float(handle.value) for key, handle in self.values[name].items()}
        law = Controller(name, values)
        return {"name": law.name, **law.values}

    def _show(self) -> None:
        for name, handles in self.values.items():
            for handle in handles.values():
                handle.visible = name == self.law.value

    @staticmethod
    def _check(event, parameter) -> None:
        try:
            parameter.check(float(event.target.value))
        except InputError as exc:
            notify(event.client, "Not a valid value", str(exc), color="red")
