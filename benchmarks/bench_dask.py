"""Dask scale-out: a robust-tuning-style workload on 1 and 2 local worker processes.

The workload: CANDIDATES random parameter sets from Table 2's ranges, each run REPEATS times on
the `step` preset (the repeats stand for the disturbed runs of robust tuning; under the ideal
profile they are identical and cost the same), as one batch of the batched kernel. It runs in
this process on one numba thread (the in-run baseline), then on a `distributed.LocalCluster` of
1 and of 2 worker processes (one thread each) through `DaskExecutor`, with its default chunk size
and with 64-run chunks. Reported: runs/s, and the chunking overhead: (worker-seconds of wall
time - kernel seconds measured inside the chunks) / kernel seconds. Results are checked equal to
the local ones. Needs the `cluster` extra. Last line: JSON.
"""

from __future__ import annotations

import argparse
import json
import time

import numba
import numpy as np

from hilare_core.controller import ControllerParams
from hilare_core.executor import DaskExecutor, run_chunk
from hilare_core.presets import get_preset
from hilare_core.simulate import simulate_batch


def candidates(n: int, repeats: int, rng: np.random.Generator) -> list[ControllerParams]:
    """n Table-2 sets (ω_max from 0.3 rad/s, so most arrive), each repeated `repeats` times."""
    draws = rng.uniform([0, 0, 0, 40, 0.3], [5, 5, 5, 100, 0.75], size=(n, 5))
    sets = [
        ControllerParams(k1=a, k2=b, k3=c, v_max_mm_s=d, omega_max_rad_s=e)
        for a, b, c, d, e in draws
    ]
    return [p for p in sets for _ in range(repeats)]


def timed_chunk(batch: dict, numba_threads: int):
    """run_chunk with the kernel's own time [s] measured on the worker."""
    start = time.perf_counter()
    result = run_chunk(batch, numba_threads)
    return time.perf_counter() - start, result


class _Recorder:
    """An executor that runs locally and keeps the batch it was given."""

    def run_batch(self, batch: dict):
        self.batch = batch
        return run_chunk(batch)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--candidates", type=int, default=200)
    parser.add_argument("--repeats", type=int, default=20)
    args = parser.parse_args()
    from distributed import Client, LocalCluster

    preset = get_preset("step")
    rows = candidates(args.candidates, args.repeats, np.random.default_rng(0))
    n = len(rows)
    recorder = _Recorder()
    simulate_batch(preset.waypoints, rows[:8], start_pose=preset.start_pose)  # compile / load
    numba.set_num_threads(1)
    start = time.perf_counter()
    local = simulate_batch(preset.waypoints, rows, start_pose=preset.start_pose, executor=recorder)
    t_local = time.perf_counter() - start
    print(f"{n} runs ({args.candidates} candidates x {args.repeats}) on `step`")
    print(f"this process, 1 numba thread: {t_local:6.2f} s = {n / t_local:6.0f} runs/s (baseline)")
    figures: dict = {"runs": n, "local_1_thread_runs_per_s": round(n / t_local, 1)}
    for workers in (1, 2):
        with LocalCluster(
            n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None
        ) as cluster, Client(cluster) as client:  # fmt: skip
            client.gather([client.submit(timed_chunk, recorder.batch, 1, pure=False)])  # warm-up
            for label, size in (("default", None), ("64", 64)):
                chunks = DaskExecutor(client, chunk_rows=size).chunks(recorder.batch)
                start = time.perf_counter()
                parts = client.gather(
                    [client.submit(timed_chunk, c, 1, pure=False) for c in chunks]
                )
                wall = time.perf_counter() - start
                kernel = sum(p[0] for p in parts)
                summaries = np.concatenate([p[1][0] for p in parts])
                assert np.array_equal(summaries, local.summaries)
                overhead = (wall * workers - kernel) / kernel
                print(
                    f"dask, {workers} worker(s), {len(chunks):3d} chunks of "
                    f"{len(chunks[0]['ctrl_sets']):4d} runs: {wall:6.2f} s = {n / wall:6.0f} "
                    f"runs/s; kernel {kernel / len(chunks) * 1e3:6.0f} ms per chunk, chunking "
                    f"overhead {overhead:+.1%}; results equal the local ones"
                )
                key = f"dask_{workers}_workers_chunks_{label}"
                figures[f"{key}_runs_per_s"] = round(n / wall, 1)
                figures[f"{key}_overhead"] = round(overhead, 4)
                figures[f"{key}_rows"] = len(chunks[0]["ctrl_sets"])
    print(json.dumps(figures))


if __name__ == "__main__":
    main()
