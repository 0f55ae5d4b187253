"""Keyboard shortcuts for the scene page: viser 1.1.1 sends no key events to the server, so the
app adds a small script (`keys.js`) to viser's client page that POSTs each shortcut to
`/api/scene/key` on the same origin; the key becomes a SceneModel edit (docs/architecture.md).
"""

from __future__ import annotations

from pathlib import Path
from typing import Literal

from fastapi import APIRouter, Request, Response
from pydantic import BaseModel, ConfigDict, Field

from app.errors import ERROR_RESPONSES
from app.scene.model import SceneModel

SCRIPT = Path(__file__).with_name("keys.js")
# Added to the client page before </head>; relative, like the page's websocket.
SCRIPT_TAG = b'<script src="scene/keys.js" defer></script>'

router = APIRouter(tags=["scene"])


class KeyPress(BaseModel):
    """A shortcut pressed on the scene page."""

    model_config = ConfigDict(extra="forbid")

    key: Literal["undo", "delete", "escape"] = Field(
        description="undo: Ctrl+Z; delete: Delete/Backspace; escape: Esc"
    )


class KeyDone(BaseModel):
    key: str
    done: str = Field(description="what the key did, e.g. 'deleted waypoint 3', 'nothing to undo'")


def press_key(model: SceneModel, key: str) -> str:
    """Apply a shortcut to the scene; returns what it did."""
    if key == "undo":
        return "undone" if model.undo() else "nothing to undo"
    if key == "delete":
        return model.delete_key()
    return model.cancel()


@router.post(
    "/api/scene/key",
    response_model=KeyDone,
    responses={422: ERROR_RESPONSES[422]},
    summary="A keyboard shortcut of the scene page",
)
def post_key(press: KeyPress, request: Request) -> dict:
    """Undo, delete the selected obstacle or the last waypoint, or cancel a pending action."""
    return {"key": press.key, "done": press_key(request.app.state.scene.model, press.key)}


@router.get("/scene/keys.js", include_in_schema=False)
def keys_script() -> Response:
    return Response(SCRIPT.read_bytes(), media_type="text/javascript")
