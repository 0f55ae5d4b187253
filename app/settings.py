"""Server settings, from the environment (prefix ``HILARE_``) or from `hilare serve` options."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

from pydantic import Field, field_validator
from pydantic_settings import BaseSettings, NoDecode, SettingsConfigDict

_APP_DIR = Path(__file__).resolve().parent
# Installed from a wheel, static/ is the package directory app/static; in a source tree (or an
# editable install) it is the top-level static/ beside app/.
STATIC_DIR = _APP_DIR / "static" if (_APP_DIR / "static").is_dir() else _APP_DIR.parent / "static"


class Settings(BaseSettings):
    """Everything `create_app` needs; e.g. ``HILARE_PORT=9000`` sets `port`.

    Attributes:
        host, port: where `hilare serve` listens (loopback by default).
        data_dir: holds the SQLite database and the run logs.
        queue_size: runs that may wait to start (batch and realtime together); more get 429.
        workers: threads simulating batch runs (realtime runs play one at a time on their own).
        publish_hz: pose events per second during realtime playback (at most 60).
        max_run_duration_s: longest simulated run accepted [s]; a run's duration is bounded by
            its timeout, 2 × path length / v_r + 20 s.
        tune_queue_size: tuning jobs that may wait while one runs; more get 429.
        max_tune_evaluations: largest evaluation budget of a tuning job.
        experiment_queue_size: Monte Carlo experiments that may wait while one runs.
        static_dir: the landing page and its assets.
        viser_port: the browser scene's viser server, on 127.0.0.1 only (0: any free port);
            browsers reach it through the app's own port.
        token: when set, every request and the websocket need it (``Authorization: Bearer``
            or the cookie set by ``/login?token=...``); required off loopback.
        allowed_origins: origins besides the page's own that may change state or open the
            websocket (comma-separated in ``HILARE_ALLOWED_ORIGINS``).
        allowed_hosts: Host header names besides the loopback names and `host` (e.g. the
            machine's DNS name on a network; comma-separated in ``HILARE_ALLOWED_HOSTS``).
        max_body_bytes: largest request body accepted, checked before parsing; more get 413.
        max_websockets: scene websockets open at once; more are closed at once (1008).
        max_run_rows: most log rows (ticks) one run may have: its timeout / dt_s + 1.
        max_log_bytes: disk quota of the run logs; a run whose log would pass it gets 507.
        comparison_queue_size: comparisons of controllers that may wait while one runs.
        dask_scheduler: a Dask scheduler address (``tcp://host:8786``); when set, the batches
            of experiments, comparisons and tuning jobs run on its workers (extra `cluster`).
    """

    model_config = SettingsConfigDict(env_prefix="HILARE_")

    host: str = "127.0.0.1"
    port: int = Field(8000, ge=1, le=65535)
    data_dir: Path = Path("./hilare-data")
    queue_size: int = Field(64, ge=1, le=10_000)
    workers: int = Field(2, ge=1, le=64)
    publish_hz: float = Field(60.0, gt=0, le=60)
    max_run_duration_s: float = Field(900.0, gt=0, le=86_400)
    tune_queue_size: int = Field(4, ge=1, le=100)
    max_tune_evaluations: int = Field(100_000, ge=1)
    experiment_queue_size: int = Field(4, ge=1, le=100)
    static_dir: Path = STATIC_DIR
    viser_port: int = Field(0, ge=0, le=65535)
    token: str | None = Field(None, min_length=1)
    allowed_origins: Annotated[list[str], NoDecode] = []
    allowed_hosts: Annotated[list[str], NoDecode] = []
    max_body_bytes: int = Field(1024 * 1024, ge=1024)
    max_websockets: int = Field(16, ge=1, le=1000)
    max_run_rows: int = Field(1_000_000, ge=1)
    max_log_bytes: int = Field(4 * 1024**3, ge=1)
    comparison_queue_size: int = Field(4, ge=1, le=100)
    dask_scheduler: str | None = Field(None, min_length=1)

    @field_validator("allowed_origins", "allowed_hosts", mode="before")
    @classmethod
    def _split_commas(cls, value):
        """``"a, b"`` (from the environment) -> ``["a", "b"]``."""
        if isinstance(value, str):
            return [item.strip() for item in value.split(",") if item.strip()]
        return value
