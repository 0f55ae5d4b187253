"""Refused uploads: the error replaces viser's "File uploaded successfully." toast.

viser's client shows an upload's progress, then "File uploaded successfully.", in a toast of
its own before the server has looked at the file, and gives the server no handle on it; a file
the app refuses (too many waypoints, bad CSV) would get its error next to that claim. So a
refusal first has the client close that toast (a short script through viser's
`RunJavascriptMessage`, viser 1.1.1 as pinned, that finds the toast by its text), then shows
the error.
"""

from __future__ import annotations

import json
from collections.abc import Callable

from viser._messages import RunJavascriptMessage

from app.scene.panels.controls import REFUSED, notify

# Closes the upload toast of file NAME whenever it says it succeeded, for 5 s: it may not be
# drawn yet, and the client's last progress update may draw it again after a close.
CLOSE_UPLOAD_TOAST_JS = """
const title = "Uploading " + NAME + " (", end = Date.now() + 5000;
const sweep = () => {
  for (const toast of document.querySelectorAll(".mantine-Notification-root")) {
    const text = toast.innerText;
    if (text.includes(title) && text.includes("File uploaded successfully.")) {
      toast.querySelector(".mantine-Notification-closeButton")?.click();
    }
  }
  if (Date.now() < end) setTimeout(sweep, 25);
};
sweep();
"""


def guarded_upload(event, action: Callable[[], object]) -> None:
    """Run an upload's action; a refusal closes the upload's success toast and shows the
    error instead."""
    try:
        action()
    except REFUSED as exc:
        if event.client is not None:
            name = json.dumps(event.target.value.name)
            source = CLOSE_UPLOAD_TOAST_JS.replace("NAME", name)
            event.client._websock_connection.queue_message(RunJavascriptMessage(source))
        notify(event.client, "Upload refused", str(exc), color="red")
