"""Where batches of simulations run: this process, or the workers of a Dask cluster.

A batch is the keyword arguments of the batched kernel (`simulate._kernel_batch`): one path and
N rows of controller fields, law rows and seeds. `DaskExecutor` cuts the rows into chunks, runs each
chunk with the same kernel on a worker and concatenates the results in row order; every row is
an independent run, so the result equals a local run bit for bit (same machine type). Only numpy
arrays travel. Workers need hilare importable and a writable numba cache: the package's
`__pycache__`, or a directory given by NUMBA_CACHE_DIR in the worker's environment (see
README, "Running on a Dask cluster").
"""

from __future__ import annotations

import numpy as np

from hilare_core.errors import InputError, require

MIN_CHUNK_ROWS = 16
_ROW_ARGUMENTS = ("ctrl_sets", "law_sets", "max_ticks", "seeds")
Outputs = tuple[np.ndarray, np.ndarray, np.ndarray]  # summaries, arrivals, drawn


def run_chunk(batch: dict, numba_threads: int | None = None) -> Outputs:
    """(summaries, arrivals, drawn) of one batch by the batched kernel, in this process; with
    numba_threads, the kernel's thread count is set first (a Dask worker thread is one core)."""
    from hilare_core.simulate import _kernel_batch

    if numba_threads is not None:
        import numba

        numba.set_num_threads(min(numba_threads, numba.config.NUMBA_NUM_THREADS))  # type: ignore[attr-defined]
    return _kernel_batch(**batch)


class LocalExecutor:
    """Runs a batch in this process, on all its numba threads."""

    def run_batch(self, batch: dict) -> Outputs:
        return run_chunk(batch)

    def close(self) -> None:
        """Nothing to release."""


class DaskExecutor:
    """Runs a batch as chunks of rows on a Dask cluster.

    Args:
        scheduler: a scheduler address ("tcp://host:8786") or a `distributed.Client`.
        chunk_rows: rows per chunk (task); default two chunks per worker thread of the cluster,
            at least MIN_CHUNK_ROWS rows (larger chunks spend less on scheduling).
        numba_threads: numba threads per chunk on a worker (default 1: Dask's worker threads
            run chunks side by side).
    """

    def __init__(self, scheduler, *, chunk_rows: int | None = None, numba_threads: int = 1):
        try:
            from distributed import Client
        except ImportError:
            raise InputError(
                "scheduler", "needs dask and distributed: pip install 'hilare[cluster]'"
            ) from None
        require(
            chunk_rows is None or chunk_rows >= 1, "chunk_rows", f"must be >= 1, got {chunk_rows}"
        )
        self.chunk_rows = chunk_rows
        self.numba_threads = numba_threads
        self._owns_client = isinstance(scheduler, str)
        if self._owns_client:
            try:
                self.client = Client(scheduler, timeout=10)
            except (OSError, TimeoutError, ValueError) as exc:
                raise InputError("scheduler", f"cannot connect to {scheduler} ({exc})") from None
        else:
            self.client = scheduler

    def chunks(self, batch: dict) -> list[dict]:
        """The batch cut into chunks of at most chunk_rows rows, in row order."""
        n_rows = len(batch["ctrl_sets"])
        size = self.chunk_rows
        if size is None:
            threads = sum(self.client.nthreads().values()) or 1
            size = max(MIN_CHUNK_ROWS, -(-n_rows // (2 * threads)))
        return [
            {**batch, **{name: batch[name][start : start + size] for name in _ROW_ARGUMENTS}}
            for start in range(0, n_rows, size)
        ]

    def run_batch(self, batch: dict) -> Outputs:
        futures = [
            self.client.submit(run_chunk, chunk, self.numba_threads, pure=False)
            for chunk in self.chunks(batch)
        ]
        parts = self.client.gather(futures)
        summaries, arrivals, drawn = (np.concatenate([p[j] for p in parts]) for j in range(3))
        return summaries, arrivals, drawn

    def close(self) -> None:
        """Closes the client if this executor opened it."""
        if self._owns_client:
            self.client.close()
