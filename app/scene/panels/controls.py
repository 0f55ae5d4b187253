"""Buttons whose handlers turn bad input and refused actions into a notification."""

from __future__ import annotations

from collections.abc import Callable

import viser

from app.errors import Conflict, NotFound, QueueFull
from hilare_core.errors import InputError

REFUSED = (InputError, Conflict, NotFound, QueueFull)


def notify(client, title: str, body: str, color: str = "blue") -> None:
    """A notification on the client that acted (none for a handler called without one)."""
    if client is not None:
        client.add_notification(title, body, auto_close_seconds=6.0, color=color)


def guarded(event, action: Callable[[], object]) -> None:
    """Run a GUI action; bad input and refused actions become a red notification."""
    try:
        action()
    except REFUSED as exc:
        notify(event.client, "Cannot do that", str(exc), color="red")


def button(
    gui: viser.GuiApi, label: str, action: Callable, *, disabled: bool = False, icon=None
) -> viser.GuiButtonHandle:
    """A button running action(event), guarded."""
    handle = gui.add_button(label, disabled=disabled, icon=icon)
    handle.on_click(lambda event: guarded(event, lambda: action(event)))
    return handle


def actions(
    gui: viser.GuiApi, label: str, choices: dict[str, Callable]
) -> viser.GuiButtonGroupHandle:
    """A row of buttons; each runs its action(event), guarded, when pressed."""
    group = gui.add_button_group(label, list(choices))
    group.on_click(lambda event: guarded(event, lambda: choices[event.target.value](event)))
    return group
