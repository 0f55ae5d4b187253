"""Refused uploads: the error replaces viser's "File uploaded successfully." toast.

viser's client shows an upload's progress, then "File uploaded successfully.", in a toast
named "upload-<transfer id>" before the server has looked at the file; a file the app refuses
(too many waypoints, bad JSON) would get its error next to that claim. `UploadToasts` notes
each upload's transfer id as it starts, so that a refusal removes that toast first. This leans
on viser 1.1.1's messages (the pinned version): `FileTransferStartUpload` and
`RemoveNotificationMessage`.
"""

from __future__ import annotations

import threading
from collections.abc import Callable

import viser
from viser._messages import FileTransferStartUpload, RemoveNotificationMessage

from app.scene.panels.controls import REFUSED, notify


class UploadToasts:
    """The transfer id of each client's last upload per upload button."""

    def __init__(self, server: viser.ViserServer) -> None:
        self._lock = threading.Lock()
        self._transfers: dict[tuple[int, str], str] = {}
        server._websock_server.register_handler(FileTransferStartUpload, self._on_start)

    def _on_start(self, client_id: int, message: FileTransferStartUpload) -> None:
        with self._lock:
            self._transfers[client_id, message.source_component_uuid] = message.transfer_uuid

    def guarded(self, event, action: Callable[[], object]) -> None:
        """Run an upload's action; a refusal removes the upload's success toast and shows
        the error instead."""
        try:
            action()
        except REFUSED as exc:
            if event.client is not None:
                with self._lock:
                    transfer = self._transfers.pop((event.client_id, event.target._impl.uuid), None)
                if transfer is not None:
                    event.client._websock_connection.queue_message(
                        RemoveNotificationMessage(f"upload-{transfer}")
                    )
            notify(event.client, "Upload refused", str(exc), color="red")
