"""GET /api/health."""

from __future__ import annotations

from fastapi import APIRouter
from pydantic import BaseModel

from hilare_core import __version__

router = APIRouter(prefix="/api", tags=["health"])


class Health(BaseModel):
    status: str
    version: str


@router.get("/health", response_model=Health, summary="Liveness and version")
def health() -> dict:
    """``{"status": "ok", "version": ...}`` while the server runs."""
    return {"status": "ok", "version": __version__}
