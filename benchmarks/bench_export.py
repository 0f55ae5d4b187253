"""Run exports and evaluation: MCAP size and write time, evaluate's agreement with simulate.

Writes the `so` run as MCAP and, as the in-run baseline, as the CSV log (best of 3 each); then
evaluates every preset's own CSV log with `evaluate_trajectory` and reports the largest relative
difference from the run's metrics, and the time to parse and score the `so` log. Last line: JSON.
"""

from __future__ import annotations

import json
import tempfile
import time
from pathlib import Path

from hilare_core.compare import relative_difference
from hilare_core.evaluate import evaluate_trajectory, parse_trajectory_csv
from hilare_core.logs import log_csv_text, write_log_csv
from hilare_core.mcap_log import write_log_mcap
from hilare_core.presets import get_preset, preset_names
from hilare_core.robot import RobotSpec
from hilare_core.simulate import simulate


def best_of(repeats: int, fn) -> float:
    """The shortest wall time of `repeats` calls [s]."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def main() -> None:
    runs = {}
    for name in preset_names():
        preset = get_preset(name)
        runs[name] = (preset, simulate(preset.waypoints, start_pose=preset.start_pose))
    so = runs["so"][1]
    with tempfile.TemporaryDirectory() as folder:
        mcap_path, csv_path = Path(folder) / "so.mcap", Path(folder) / "so.csv"
        t_mcap = best_of(3, lambda: write_log_mcap(so, mcap_path))
        t_csv = best_of(3, lambda: write_log_csv(so, csv_path))
        mcap_mb, csv_mb = mcap_path.stat().st_size / 1e6, csv_path.stat().st_size / 1e6
    print(
        f"so run, {len(so.trace)} ticks: MCAP {mcap_mb:.2f} MB in {t_mcap:.2f} s; "
        f"CSV log {csv_mb:.2f} MB in {t_csv:.2f} s"
    )

    agreement = {}
    period = RobotSpec().control_period_s
    for name, (preset, run) in runs.items():
        text = log_csv_text(run)
        score = evaluate_trajectory(
            parse_trajectory_csv(text),
            preset.waypoints,
            start_pose=preset.start_pose,
            switch_period_s=period,
        )
        differences = relative_difference(run.metrics, score.metrics)
        agreement[name] = max(differences.values())
        print(f"evaluate {name:<10} max relative difference from simulate {agreement[name]:.1e}")
    so_text = log_csv_text(so)
    t_eval = best_of(
        3,
        lambda: evaluate_trajectory(
            parse_trajectory_csv(so_text),
            runs["so"][0].waypoints,
            start_pose=runs["so"][0].start_pose,
            switch_period_s=period,
        ),
    )
    print(f"evaluate so log (parse + score): {t_eval:.2f} s")
    print(
        json.dumps(
            {
                "so_ticks": len(so.trace),
                "mcap_mb": round(mcap_mb, 3),
                "mcap_write_s": round(t_mcap, 3),
                "csv_mb": round(csv_mb, 3),
                "csv_write_s": round(t_csv, 3),
                "evaluate_max_relative_difference": agreement,
                "evaluate_so_s": round(t_eval, 3),
            }
        )
    )


if __name__ == "__main__":
    main()
