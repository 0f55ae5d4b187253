"""The app's error types and their HTTP answers; every answer is JSON ``{"detail": "..."}``.

Bad input is `hilare_core.errors.InputError` (422, detail ``"field: rule"``) wherever it is
found, in the core or here; request-body validation errors become the same one-line shape.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from pydantic import BaseModel

from hilare_core.errors import InputError


class NotFound(LookupError):
    """No run, tuning job or preset with that id or name (404)."""


class Conflict(Exception):
    """The action does not fit the current status (409)."""


class QueueFull(Exception):
    """The queue holds as many waiting items as it may (429)."""


class InsufficientStorage(Exception):
    """Storing the result would pass a disk limit of this server, or the disk is full (507)."""


class StorageUnavailable(Exception):
    """The database or the logs directory cannot be read or written (503)."""


class ErrorDetail(BaseModel):
    """The body of every error answer."""

    detail: str


ERROR_RESPONSES: dict[int | str, dict[str, Any]] = {
    code: {"model": ErrorDetail, "description": text}
    for code, text in (
        (404, "Unknown id or name"),
        (409, "The action does not fit the status"),
        (422, "Bad input; `detail` is `field: rule`"),
        (429, "The queue is full"),
        (503, "The database or the logs cannot be read or written"),
        (507, "The logs' disk quota would be passed, or the disk is full"),
    )
}


MAX_DETAIL_CHARS = 500  # an error never echoes more of the input than this
MAX_NAME_CHARS = 60


def excerpt(text: str, limit: int) -> str:
    """`text`, or its first `limit` characters and how many more there were."""
    return text if len(text) <= limit else f"{text[:limit]}… ({len(text) - limit} more chars)"


def _field_name(loc: tuple) -> str:
    """("body", "waypoints", 3, 1) -> "waypoints[3][1]"; ("query", "limit") -> "limit"."""
    parts = list(loc[1:]) if len(loc) > 1 and loc[0] in ("body", "query", "path") else list(loc)
    name = ""
    for part in parts:
        part = part if isinstance(part, int) else excerpt(str(part), MAX_NAME_CHARS)
        name += f"[{part}]" if isinstance(part, int) else (f".{part}" if name else str(part))
    return name or str(loc[0] if loc else "body")


def validation_detail(errors: Sequence[Any]) -> str:
    """Pydantic errors as one line: ``field: message; field: message``."""
    return "; ".join(
        f"body: {e['msg']} ({e['ctx']['error']})"
        if e["type"] == "json_invalid"
        else f"{_field_name(tuple(e['loc']))}: {e['msg']}"
        for e in errors
    )


def _json_error(status: int, detail: str) -> JSONResponse:
    return JSONResponse({"detail": excerpt(detail, MAX_DETAIL_CHARS)}, status_code=status)


def install_error_handlers(app: FastAPI) -> None:
    """Map the error types above, InputError and request validation errors to JSON answers."""

    @app.exception_handler(RequestValidationError)
    async def _invalid_request(_: Request, exc: RequestValidationError) -> JSONResponse:
        return _json_error(422, validation_detail(exc.errors()))

    @app.exception_handler(InputError)
    async def _bad_input(_: Request, exc: InputError) -> JSONResponse:
        return _json_error(422, str(exc))

    @app.exception_handler(NotFound)
    async def _not_found(_: Request, exc: NotFound) -> JSONResponse:
        return _json_error(404, str(exc))

    @app.exception_handler(Conflict)
    async def _conflict(_: Request, exc: Conflict) -> JSONResponse:
        return _json_error(409, str(exc))

    @app.exception_handler(QueueFull)
    async def _queue_full(_: Request, exc: QueueFull) -> JSONResponse:
        return _json_error(429, str(exc))

    @app.exception_handler(InsufficientStorage)
    async def _insufficient_storage(_: Request, exc: InsufficientStorage) -> JSONResponse:
        return _json_error(507, str(exc))

    @app.exception_handler(StorageUnavailable)
    async def _storage_unavailable(_: Request, exc: StorageUnavailable) -> JSONResponse:
        return _json_error(503, str(exc))
