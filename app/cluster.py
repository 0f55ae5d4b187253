"""The executor of the server's batches: this process, or the Dask cluster of
``HILARE_DASK_SCHEDULER`` (one client for the app's lifetime; README, "Running on a Dask
cluster")."""

from __future__ import annotations

from app.settings import Settings
from hilare_core.errors import InputError

SETTING = "HILARE_DASK_SCHEDULER"


def open_executor(settings: Settings):
    """A DaskExecutor on settings.dask_scheduler, or None (batches run here) when unset;
    InputError naming HILARE_DASK_SCHEDULER when it cannot be reached."""
    if settings.dask_scheduler is None:
        return None
    from hilare_core.executor import DaskExecutor

    try:
        return DaskExecutor(settings.dask_scheduler)
    except InputError as exc:
        raise InputError(SETTING, exc.rule) from None
