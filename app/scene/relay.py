"""The one URL: FastAPI serves viser's client page at `/` and relays its websocket to viser.

viser listens on 127.0.0.1 only, on a port of its own; browsers never reach it directly. The
client page (viser's single-file build) opens its websocket at the page's own URL, so the relay
is the websocket route `/`: it opens a connection to viser with the client's `viser-v<version>`
subprotocol, accepts the browser with the subprotocol viser chose, and copies messages both
ways until either side closes. The Host, token and Origin checks of `app.security` run before
the route; the relay itself caps how many websockets are open at once (`max_websockets`; more
are closed with 1008) and forwards only the browser messages the page needs
(`CLIENT_MESSAGE_TYPES`), never viser's share-URL requests, which would open a public tunnel.
"""

from __future__ import annotations

import asyncio
import contextlib
import functools
import gzip
from pathlib import Path

import msgspec
import viser
import websockets
from fastapi import APIRouter, Request, Response, WebSocket
from starlette.websockets import WebSocketDisconnect
from websockets.asyncio.client import connect

from app.scene import keys

CLIENT_PAGE = Path(viser.__file__).resolve().parent / "client" / "build" / "index.html"
SUBPROTOCOL_PREFIX = "viser-v"
MAX_MESSAGE_BYTES = 50 * 1024 * 1024  # viser's own limit

# The client -> server messages viser 1.1.1 handles (`register_handler` calls in viser's
# _gui_api.py, _scene_api.py and _viser.py), less ShareUrlRequest / ShareUrlDisconnect and the
# answers to server requests this app never makes (renders, local storage).
CLIENT_MESSAGE_TYPES = frozenset(
    {
        "ViewerCameraMessage",
        "ScenePointerMessage",
        "SceneNodeClickMessage",
        "SceneNodeDragMessage",
        "TransformControlsUpdateMessage",
        "TransformControlsDragStartMessage",
        "TransformControlsDragEndMessage",
        "GuiUpdateMessage",
        "GuiButtonHoldMessage",
        "GuiFormSubmitMessage",
        "GuiFormDirtyMessage",
        "FileTransferStartUpload",
        "FileTransferPart",
        "CommandTriggerMessage",
    }
)
POLICY_VIOLATION = 1008

router = APIRouter(include_in_schema=False)


class _Tagged(msgspec.Struct):
    """The one field of a viser message the relay reads (msgpack, other fields skipped)."""

    type: str


def message_type(data: bytes) -> str | None:
    """The `type` of a viser message, or None if `data` is not one."""
    try:
        return msgspec.msgpack.decode(data, type=_Tagged).type
    except msgspec.DecodeError:
        return None


class _Slots:
    """How many relay websockets are open, out of how many allowed."""

    def __init__(self, limit: int) -> None:
        self.limit, self.used = limit, 0


def _slots(app) -> _Slots:
    if not hasattr(app.state, "relay_slots"):
        app.state.relay_slots = _Slots(app.state.settings.max_websockets)
    return app.state.relay_slots


@functools.cache
def _client_page() -> tuple[bytes, bytes]:
    """viser's client page titled Hilare, with the keyboard shortcuts' script
    (`app.scene.keys`), plain and gzipped (read once)."""
    page = CLIENT_PAGE.read_bytes().replace(b"<title>Viser</title>", b"<title>Hilare</title>", 1)
    page = page.replace(b"</head>", keys.SCRIPT_TAG + b"</head>", 1)
    return page, gzip.compress(page, compresslevel=6)


@router.get("/")
def client_page(request: Request) -> Response:
    """The 3D scene and its control panel, full-window; `?run=ID` opens a stored run in the
    Replay tab (of every open page: the panel is shared)."""
    run_id = request.query_params.get("run")
    if run_id:
        request.app.state.scene.replay(run_id)
    plain, zipped = _client_page()
    headers = {"Cache-Control": "no-cache", "Vary": "Accept-Encoding"}
    if "gzip" in request.headers.get("accept-encoding", ""):
        headers["Content-Encoding"] = "gzip"
        return Response(zipped, media_type="text/html", headers=headers)
    return Response(plain, media_type="text/html", headers=headers)


@router.websocket("/")
async def relay_websocket(websocket: WebSocket) -> None:
    """Relay a browser's viser websocket to the viser server of this app."""
    slots = _slots(websocket.app)
    if slots.used >= slots.limit:
        await websocket.close(POLICY_VIOLATION, f"more than {slots.limit} scene connections")
        return
    slots.used += 1
    try:
        await _relay(websocket)
    finally:
        slots.used -= 1


async def _relay(websocket: WebSocket) -> None:
    requested = websocket.scope.get("subprotocols", [])
    offered = [p for p in requested if p.startswith(SUBPROTOCOL_PREFIX)]
    port = websocket.app.state.scene.port
    try:
        upstream = await connect(
            f"ws://127.0.0.1:{port}/",
            subprotocols=offered or None,
            max_size=MAX_MESSAGE_BYTES,
            compression=None,
            open_timeout=10,
        )
    except (OSError, websockets.InvalidHandshake, TimeoutError):
        await websocket.close(code=1011, reason="the scene server is not available")
        return
    async with upstream:
        await websocket.accept(subprotocol=upstream.subprotocol)
        to_viser = asyncio.create_task(_browser_to_viser(websocket, upstream))
        to_browser = asyncio.create_task(_viser_to_browser(upstream, websocket))
        await asyncio.wait({to_viser, to_browser}, return_when=asyncio.FIRST_COMPLETED)
        for task in (to_viser, to_browser):
            task.cancel()
        await asyncio.gather(to_viser, to_browser, return_exceptions=True)
    with contextlib.suppress(RuntimeError, WebSocketDisconnect):
        await websocket.close(code=upstream.close_code or 1000)


async def _browser_to_viser(websocket: WebSocket, upstream) -> None:
    with contextlib.suppress(WebSocketDisconnect, websockets.ConnectionClosed):
        while True:
            message = await websocket.receive()
            if message["type"] == "websocket.disconnect":
                return
            data = message.get("bytes")
            if data is not None and message_type(data) in CLIENT_MESSAGE_TYPES:
                await upstream.send(data)


async def _viser_to_browser(upstream, websocket: WebSocket) -> None:
    with contextlib.suppress(WebSocketDisconnect, websockets.ConnectionClosed, RuntimeError):
        async for data in upstream:
            if isinstance(data, bytes):
                await websocket.send_bytes(data)
            else:
                await websocket.send_text(data)
