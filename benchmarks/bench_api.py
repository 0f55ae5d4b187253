"""REST latency: POST /api/runs (batch, `rectangle`) until GET shows `done`, against a live server.

Starts `hilare serve` in a subprocess on a free port with a temporary data dir, warms it up,
then times RUNS sequential submissions: from just before the POST until the first GET that
reports `done` (polled every POLL_S over one keep-alive connection). The same run of the
kernel alone (`simulate`, in this process) is printed as the floor the server adds to.
Prints p50, p95, mean and max; last line: {"p50_ms", "p95_ms"}.

    python -m benchmarks.bench_api [--runs 100]    # from the repo root (tests.support)
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import tempfile
import time

import httpx

from hilare_core.presets import get_preset
from hilare_core.simulate import simulate
from tests.support.server import HILARE, free_port

WARMUP = 10
POLL_S = 0.001


def time_run(http: httpx.Client) -> float:
    """Milliseconds from POST to the first GET that says done."""
    t0 = time.perf_counter()
    created = http.post("/api/runs", json={"preset": "rectangle"})
    created.raise_for_status()
    url = created.json()["url"]
    while True:
        status = http.get(url).json()["status"]
        if status == "done":
            return (time.perf_counter() - t0) * 1000.0
        if status not in ("queued", "running"):
            raise RuntimeError(f"run ended as {status}")
        time.sleep(POLL_S)


def percentile(values: list[float], q: float) -> float:
    return statistics.quantiles(values, n=100, method="inclusive")[q - 1]


def kernel_ms() -> float:
    """Median time of the same simulation in this process [ms]."""
    preset = get_preset("rectangle")
    times = []
    for _ in range(WARMUP + 20):
        t0 = time.perf_counter()
        simulate(preset.waypoints, start_pose=preset.start_pose)
        times.append((time.perf_counter() - t0) * 1000.0)
    return statistics.median(times[WARMUP:])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=100)
    args = parser.parse_args()
    port = free_port()
    with tempfile.TemporaryDirectory() as data_dir:
        server = subprocess.Popen(
            [*HILARE, "serve"] + ["--port", str(port), "--data-dir", data_dir],
            stdout=subprocess.PIPE,
            text=True,
        )
        try:
            server.stdout.readline()
            with httpx.Client(base_url=f"http://127.0.0.1:{port}", timeout=30) as http:
                for _ in range(WARMUP):
                    time_run(http)
                latencies = [time_run(http) for _ in range(args.runs)]
        finally:
            server.terminate()
            server.wait(timeout=60)
    p50, p95 = percentile(latencies, 50), percentile(latencies, 95)
    print(f"POST /api/runs (batch, rectangle) until done, {args.runs} runs after {WARMUP} warm-up:")
    print(
        f"  p50 {p50:.1f} ms, p95 {p95:.1f} ms, mean {statistics.mean(latencies):.1f} ms, "
        f"max {max(latencies):.1f} ms"
    )
    print(f"  the simulation alone (kernel, this process): median {kernel_ms():.1f} ms")
    print(json.dumps({"p50_ms": round(p50, 2), "p95_ms": round(p95, 2)}))


if __name__ == "__main__":
    main()
