"""GET /api/health."""

from __future__ import annotations

from fastapi import APIRouter, Request
from pydantic import BaseModel

from app.errors import ERROR_RESPONSES
from hilare_core import __version__

router = APIRouter(prefix="/api", tags=["health"])


class Health(BaseModel):
    status: str
    version: str


@router.get(
    "/health",
    response_model=Health,
    responses={503: ERROR_RESPONSES[503]},
    summary="Liveness, database and version",
)
def health(request: Request) -> dict:
    """``{"status": "ok", "version": ...}`` once a query of the runs database has answered;
    503 when the database cannot be read."""
    request.app.state.storage.ping()
    return {"status": "ok", "version": __version__}
