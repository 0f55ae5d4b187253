"""Streaming to the browser: pose updates applied per second in the page during a realtime run
at 1×, and click-to-waypoint-drawn latency, with one headless Chromium at 640 × 480.

Starts `hilare serve` (temporary data dir), opens the scene, then
1. clicks CLICKS ground points one by one; each latency runs from the click's pointerup in the
   page to the first animation frame after the new waypoint's node reached the page;
2. plays the "so" preset in real time (speed 1) over REST and counts, for WINDOW_S seconds, the
   animation frames in which the robot node's position changed, and all frames as the baseline.

    python -m benchmarks.bench_stream    # from the repo root (it uses tests.support)

The last line: {"pose_hz": ..., "click_p50_ms": ...}.

Targets: pose_hz >= 50 (viser sends at most ~57 frames/s) and click_p50_ms <= 100.
"""

from __future__ import annotations

import json
import statistics
import sys
import tempfile
import time

import httpx

from tests.support.browser import chromium, click_ground, missing_browser, open_scene
from tests.support.server import serve
from tests.support.server import wait_until as poll

CLICKS = 15
WINDOW_S = 10.0
# Counts animation frames, and those in which the robot moved, until window.__bench.stop.
POSE_COUNTER_JS = """() => {
  const bench = window.__bench = {frames: 0, moved: 0, last: null, t0: performance.now()};
  const tick = () => {
    const p = window.__viserMutable.nodeRefFromName["/robot"].position;
    const key = p.x + "," + p.y;
    bench.frames += 1;
    if (key !== bench.last) { bench.moved += 1; bench.last = key; }
    bench.t1 = performance.now();
    if (!bench.stop) requestAnimationFrame(tick);
  };
  requestAnimationFrame(tick);
}"""
# Arms a watcher: the time of the next pointerup, and of the first frame after the waypoints
# node's message changed.
CLICK_WATCH_JS = """() => {
  const tree = window.__viserSceneTree;
  const before = tree.getState()["/path/waypoints"]?.message;
  const watch = window.__click = {up: null, drawn: null};
  const options = {once: true, capture: true};
  window.addEventListener("pointerup", (e) => { watch.up = e.timeStamp; }, options);
  const tick = () => {
    if (tree.getState()["/path/waypoints"]?.message !== before) {
      requestAnimationFrame(() => { watch.drawn = performance.now(); });
      return;
    }
    requestAnimationFrame(tick);
  };
  requestAnimationFrame(tick);
}"""


def click_latencies_ms(page, http: httpx.Client) -> list[float]:
    """Latency of each of CLICKS ground clicks on a grid of the platform [ms]."""
    latencies = []
    for i in range(CLICKS):
        point = (150.0 + 120.0 * (i % 6), 300.0 + 180.0 * (i // 6))
        page.evaluate(CLICK_WATCH_JS)
        click_ground(page, point)
        page.wait_for_function("() => window.__click.drawn !== null", timeout=30_000)
        watch = page.evaluate("() => window.__click")
        latencies.append(watch["drawn"] - watch["up"])
        page.wait_for_timeout(60)  # beyond the client's 20 ms click throttle
    assert len(http.get("api/scene").json()["waypoints"]) == CLICKS
    return latencies


def pose_rate(page, http: httpx.Client) -> tuple[float, float]:
    """(robot moves per second, animation frames per second) in the page during a 1× run."""
    run = http.post("api/runs", json={"preset": "so", "realtime": True, "speed": 1}).json()
    poll(lambda: http.get(run["url"]).json()["status"] == "running", "the run to start")
    time.sleep(1.0)  # past the first poses
    page.evaluate(POSE_COUNTER_JS)
    time.sleep(WINDOW_S)
    page.evaluate("() => { window.__bench.stop = true; }")
    bench = page.evaluate("() => window.__bench")
    http.post(f"{run['url']}/cancel")
    seconds = (bench["t1"] - bench["t0"]) / 1000.0
    return bench["moved"] / seconds, bench["frames"] / seconds


def main() -> int:
    reason = missing_browser()
    if reason:
        print(f"error: {reason}", file=sys.stderr)
        return 2
    with tempfile.TemporaryDirectory() as data_dir, serve(data_dir) as base, chromium() as browser:
        with httpx.Client(base_url=base, timeout=60) as http:
            page = open_scene(browser, base)
            http.put("api/scene", json={"waypoints": []})
            latencies = click_latencies_ms(page, http)
            pose_hz, fps = pose_rate(page, http)
    p50 = statistics.median(latencies)
    p95 = sorted(latencies)[int(0.95 * (len(latencies) - 1))]
    print(f"click -> waypoint drawn: p50 {p50:.1f} ms, p95 {p95:.1f} ms over {CLICKS} clicks")
    print(f"baseline: one animation frame {1000.0 / fps:.1f} ms (page at {fps:.1f} frames/s)")
    print(f"pose updates applied: {pose_hz:.1f} /s ({pose_hz / fps:.2f} of the page's frames)")
    print(json.dumps({"pose_hz": round(pose_hz, 1), "click_p50_ms": round(p50, 1)}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
