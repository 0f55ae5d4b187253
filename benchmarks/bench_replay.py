"""Replay in the browser: pose updates applied per second in the page while a stored run
replays on the Replay tab, with one headless Chromium at 640 × 480.

Starts `hilare serve` (temporary data dir), simulates the "so" preset as a batch run, opens the
page link `/?run=ID`, presses Play on the Replay tab (5×, the so run then lasts ~13 s) and counts,
for WINDOW_S seconds, the animation frames in which the robot node's position changed, and all
animation frames as the baseline (the page's own frame rate).

    python -m benchmarks.bench_replay    # from the repo root (it uses tests.support)

The last line: {"replay_pose_hz": ..., "page_fps": ...}. Target: replay_pose_hz close to the
replay.s REPLAY_HZ (60) or to the page's frame rate if that is lower.
"""

from __future__ import annotations

import json
import sys
import tempfile
import time

import httpx

from app.scene.replay import REPLAY_HZ
from benchmarks.bench_stream import POSE_COUNTER_JS
from tests.support.browser import chromium, missing_browser, open_scene
from tests.support.server import serve, wait_until

WINDOW_S = 8.0


def replay_rate(browser, base: str, http: httpx.Client) -> tuple[float, float]:
    """(robot moves per second, animation frames per second) in the page during a replay."""
    url = http.post("api/runs", json={"preset": "so"}).json()["url"]
    wait_until(lambda: http.get(url).json()["status"] == "done", "the so run")
    page = open_scene(browser, f"{base}?run={url.rsplit('/', 1)[1]}")
    page.get_by_role("tab", name="Replay", exact=True).click()
    page.get_by_role("button", name="Play", exact=True).click()
    wait_until(lambda: page.get_by_text("playing").count(), "the replay to play")
    time.sleep(1.0)  # past the first frames
    page.evaluate(POSE_COUNTER_JS)
    time.sleep(WINDOW_S)
    page.evaluate("() => { window.__bench.stop = true; }")
    bench = page.evaluate("() => window.__bench")
    seconds = (bench["t1"] - bench["t0"]) / 1000.0
    return bench["moved"] / seconds, bench["frames"] / seconds


def main() -> int:
    reason = missing_browser()
    if reason:
        print(f"error: {reason}", file=sys.stderr)
        return 2
    with tempfile.TemporaryDirectory() as data_dir, serve(data_dir) as base, chromium() as browser:
        with httpx.Client(base_url=base, timeout=60) as http:
            pose_hz, fps = replay_rate(browser, base, http)
    print(f"baseline: the page draws {fps:.1f} frames/s; the replay publishes {REPLAY_HZ:g}/s")
    print(f"replay pose updates applied: {pose_hz:.1f} /s ({pose_hz / fps:.2f} of the frames)")
    print(json.dumps({"replay_pose_hz": round(pose_hz, 1), "page_fps": round(fps, 1)}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
