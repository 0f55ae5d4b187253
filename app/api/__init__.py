"""REST routers under /api; each module defines `router`. Managers come from `app.state`."""

from __future__ import annotations

from fastapi import Request

from app.comparisons import ComparisonManager
from app.experiments import ExperimentManager
from app.runs import RunManager
from app.tuning_jobs import TuneManager


def run_manager(request: Request) -> RunManager:
    """The app's RunManager (a FastAPI dependency)."""
    return request.app.state.runs


def tune_manager(request: Request) -> TuneManager:
    """The app's TuneManager (a FastAPI dependency)."""
    return request.app.state.tuner


def experiment_manager(request: Request) -> ExperimentManager:
    """The app's ExperimentManager (a FastAPI dependency)."""
    return request.app.state.experiments


def comparison_manager(request: Request) -> ComparisonManager:
    """The app's ComparisonManager (a FastAPI dependency)."""
    return request.app.state.comparisons
