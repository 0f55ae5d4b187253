"""Pressing viser GUI handles without a browser: call the callbacks a click would call."""

from __future__ import annotations

import viser
from viser._gui_handles import GuiEvent, UploadedFile


def press(handle, value: str | None = None, client=None) -> None:
    """Press a button (or, with `value`, that button of a button group) as a client would,
    minus the client: its callbacks run here, in order, with `event.client` None (or `client`,
    e.g. a `Notifications`)."""
    if value is not None:
        assert value in handle.options, f"{value!r} is not one of {handle.options}"
        handle._impl.value = value
    _fire(handle, client)


def headless_server(port: int) -> viser.ViserServer:
    """A viser server on 127.0.0.1 that no browser opens."""
    return viser.ViserServer(host="127.0.0.1", port=port, verbose=False)


class Notifications:
    """Stands in for the viser client of a GUI event: records the notifications it is sent."""

    def __init__(self) -> None:
        self.sent: list[dict] = []

    def add_notification(self, title: str, body: str, **options) -> None:
        self.sent.append({"title": title, "body": body, **options})


def upload(handle, name: str, content: bytes, client=None) -> None:
    """Upload a file to an upload button as a client would; its callbacks run here, in order."""
    handle._impl.value = UploadedFile(name=name, content=content)
    _fire(handle, client)


def _fire(handle, client) -> None:
    for callback in list(handle._impl.update_cb):
        callback(GuiEvent(client=client, client_id=None, target=handle))


def enter(handle, value) -> None:
    """Set an input's value as a client typing it would: the callbacks run here, in order,
    with `event.client` None."""
    handle._impl.value = value
    for callback in list(handle._impl.update_cb):
        callback(GuiEvent(client=None, client_id=None, target=handle))
