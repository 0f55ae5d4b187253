"""The FastAPI app: `create_app(settings)`; its lifespan opens storage and runs the managers."""

from __future__ import annotations

import asyncio
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager

from fastapi import FastAPI
from fastapi.responses import FileResponse
from fastapi.staticfiles import StaticFiles
from fastapi_offline import FastAPIOffline

from app.api import compare, evaluate, experiments, health, plan, presets, runs, scene, text, tune
from app.cluster import open_executor
from app.comparisons import ComparisonManager
from app.errors import install_error_handlers
from app.experiments import ExperimentManager
from app.limits import LogLimits
from app.openapi import install_openapi
from app.runs import RunManager
from app.scene import keys, relay
from app.scene.model import SceneModel
from app.scene.viser_scene import ViserScene
from app.security import install_security
from app.settings import Settings
from app.storage import Storage
from app.tuning_jobs import TuneManager
from hilare_core import __version__

DESCRIPTION = """Simulate the Kanayama waypoint controller on a stepper-driven e-puck
(Mathew & Hiremath 2018). Units are mm, s, rad. Errors are JSON `{"detail": "..."}`:
422 bad input (`field: rule`), 404 unknown id, 409 wrong status, 429 queue full,
503 database or logs unreadable or unwritable, 507 disk full or the logs' quota."""


def create_app(settings: Settings | None = None, executor=None) -> FastAPI:
    """The app for these settings (default: from the environment); nothing starts until its
    lifespan does, which opens the data dir and starts, then stops and joins, the workers.

    executor: the batches' executor opened already (`hilare serve` connects to
    HILARE_DASK_SCHEDULER before start-up); default `open_executor(settings)` at start-up.
    The app closes it at shutdown."""
    settings = settings or Settings()

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        cluster = executor if executor is not None else open_executor(settings)
        storage = Storage(settings.data_dir)
        manager = RunManager(
            storage,
            workers=settings.workers,
            queue_size=settings.queue_size,
            publish_hz=settings.publish_hz,
            max_run_duration_s=settings.max_run_duration_s,
            log_limits=LogLimits(storage.logs_dir, settings.max_run_rows, settings.max_log_bytes),
        )
        tuner = TuneManager(
            storage,
            queue_size=settings.tune_queue_size,
            max_evaluations=settings.max_tune_evaluations,
            max_run_duration_s=settings.max_run_duration_s,
            executor=cluster,
        )
        experimenter = ExperimentManager(
            storage,
            queue_size=settings.experiment_queue_size,
            max_run_duration_s=settings.max_run_duration_s,
            executor=cluster,
        )
        comparisons = ComparisonManager(
            storage,
            queue_size=settings.comparison_queue_size,
            max_run_duration_s=settings.max_run_duration_s,
            executor=cluster,
        )
        manager.start()
        tuner.start()
        experimenter.start()
        comparisons.start()
        app.state.runs, app.state.tuner = manager, tuner
        app.state.storage = storage
        app.state.experiments = experimenter
        app.state.comparisons = comparisons
        app.state.scene = ViserScene(
            SceneModel(),
            manager,
            tuner,
            port=settings.viser_port,
            publish_hz=settings.publish_hz,
            experiments=experimenter,
            comparisons=comparisons,
        )
        try:
            app.state.scene.start()
            yield
        finally:
            await asyncio.to_thread(comparisons.stop)
            await asyncio.to_thread(experimenter.stop)
            await asyncio.to_thread(tuner.stop)
            await asyncio.to_thread(manager.stop)
            app.state.scene.stop()
            storage.close()
            if cluster is not None:
                cluster.close()

    # /docs and /redoc with Swagger UI's and ReDoc's assets served by the app, not a CDN.
    app = FastAPIOffline(
        title="Hilare", version=__version__, description=DESCRIPTION, lifespan=lifespan
    )
    app.state.settings = settings
    install_error_handlers(app)
    install_security(app, settings)
    install_openapi(app)
    modules = (health, presets, runs, experiments, compare, plan, tune, scene, text, evaluate, keys)
    for module in (*modules, relay):
        app.include_router(module.router)
    index = settings.static_dir / "index.html"

    @app.get("/runs", include_in_schema=False)
    def landing_page() -> FileResponse:
        return FileResponse(index)

    app.mount("/static", StaticFiles(directory=settings.static_dir), name="static")
    return app
