"""Pressing viser GUI handles without a browser: call the callbacks a click would call."""

from __future__ import annotations

import viser
from viser._gui_handles import GuiEvent


def press(handle, value: str | None = None) -> None:
    """Press a button (or, with `value`, that button of a button group) as a client would,
    minus the client: its callbacks run here, in order, with `event.client` None."""
    if value is not None:
        assert value in handle.options, f"{value!r} is not one of {handle.options}"
        handle._impl.value = value
    for callback in list(handle._impl.update_cb):
        callback(GuiEvent(client=None, client_id=None, target=handle))


def headless_server(port: int) -> viser.ViserServer:
    """A viser server on 127.0.0.1 that no browser opens."""
    return viser.ViserServer(host="127.0.0.1", port=port, verbose=False)


def enter(handle, value) -> None:
    """Set an input's value as a client typing it would: the callbacks run here, in order,
    with `event.client` None."""
    handle._impl.value = value
    for callback in list(handle._impl.update_cb):
        callback(GuiEvent(client=None, client_id=None, target=handle))
