"""The `experiment` profile against the paper's Table 3, and what each error source adds.

Runs Monte Carlo experiments (default 400 runs, seed 0) of the paper's parameter set on the
presets `rectangle`, `so` and `prm` and prints, per preset, Table 3's experiment, the ideal
model and the `experiment` profile (mean ± 95 % CI) of the average cross-track error and the
average linear velocity error; then the breakdown: the profile with each error source switched
off, and each source alone (measured exactly, without the camera). Last line: JSON.

    python benchmarks/calibrate_experiment.py [--runs 400] [--seed 0]
"""

from __future__ import annotations

import argparse
import json
from dataclasses import replace

from hilare_core.disturbance import PROFILES, DisturbanceProfile
from hilare_core.montecarlo import run_monte_carlo
from hilare_core.presets import get_preset

# Table 3 (paper §4): average cross-track error [mm], average linear velocity error [mm/s].
TABLE_3 = {"rectangle": (6.75, 2.91), "so": (9.45, 2.46), "prm": (12.88, 1.24)}
METRICS = ("avg_cross_track_error_mm", "avg_linear_velocity_error_mm_s")
# Error sources: the profile fields each one sets.
SOURCES = {
    "start position": ("start_position_sigma_mm",),
    "start heading": ("start_heading_sigma_rad",),
    "wheel diameters": ("wheel_diameter_sigma",),
    "track width": ("track_width_sigma",),
    "slip": ("slip_sigma",),
    "step loss": ("step_loss_probability",),
    "camera": ("camera_rate_hz", "camera_noise_mm"),
}
TOLERANCE = 0.25  # the calibration's goal: every figure within 25 % of Table 3


def figures(profile: DisturbanceProfile, runs: int, seed: int) -> dict:
    """{preset: {metric: (mean, ci half-width)}} of a Monte Carlo experiment per preset."""
    out = {}
    for name in TABLE_3:
        preset = get_preset(name)
        summary = run_monte_carlo(
            preset.waypoints,
            start_pose=preset.start_pose,
            disturbance=profile,
            runs=runs,
            seed=seed,
        ).summary()
        out[name] = {}
        for key in METRICS:
            mean, ci = summary["mean"][key], summary["ci95"][key]
            out[name][key] = (mean, 0.0 if ci is None else (ci[1] - ci[0]) / 2)
    return out


def _cells(result: dict) -> str:
    return "  ".join(
        f"{result[name][METRICS[0]][0]:6.2f} ±{result[name][METRICS[0]][1]:4.2f} "
        f"{result[name][METRICS[1]][0]:5.2f} ±{result[name][METRICS[1]][1]:4.2f}"
        for name in TABLE_3
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=400)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    experiment = PROFILES["experiment"]
    print(f"{args.runs} runs per figure, seed {args.seed}; paper's parameter set")
    print(f"experiment profile: {json.dumps(experiment.__dict__)}")
    header = "  ".join(f"{name + ' CTE mm':>13} {'vel mm/s':>11}" for name in TABLE_3)
    print(f"{'':<26}{header}")
    paper = "  ".join(f"{cte:13.2f} {vel:11.2f}" for cte, vel in TABLE_3.values())
    print(f"{'paper (Table 3)':<26}{paper}")
    ideal = figures(PROFILES["ideal"], 1, args.seed)
    print(f"{'ideal':<26}{_cells(ideal)}")
    fitted = figures(experiment, args.runs, args.seed)
    print(f"{'experiment':<26}{_cells(fitted)}")

    ratios = {
        f"{name}.{key}": fitted[name][key][0] / TABLE_3[name][j]
        for name in TABLE_3
        for j, key in enumerate(METRICS)
    }
    within = all(abs(r - 1) <= TOLERANCE for r in ratios.values())
    cte = [fitted[name][METRICS[0]][0] for name in ("prm", "so", "rectangle")]
    ranked = cte[0] > cte[1] > cte[2]
    print(
        "experiment / paper: "
        + ", ".join(f"{k} {v:.2f}" for k, v in ratios.items())
        + f"; all within {TOLERANCE:.0%}: {within}; CTE ranks prm > so > rectangle: {ranked}"
    )

    breakdown = {}
    print("\nbreakdown (mean CTE mm, mean velocity error mm/s):")
    for source, names in SOURCES.items():
        off = replace(experiment, **{n: 0.0 for n in names})
        alone = DisturbanceProfile(**{n: getattr(experiment, n) for n in names})
        for label, profile in ((f"without {source}", off), (f"{source} alone", alone)):
            result = figures(profile, args.runs, args.seed)
            breakdown[label] = {
                name: [round(result[name][key][0], 3) for key in METRICS] for name in TABLE_3
            }
            print(f"{label:<26}{_cells(result)}")
    print(
        json.dumps(
            {
                "runs": args.runs,
                "seed": args.seed,
                "profile": experiment.__dict__,
                "paper": TABLE_3,
                "ideal": {n: [round(ideal[n][k][0], 3) for k in METRICS] for n in TABLE_3},
                "experiment": {
                    n: [[round(v, 3) for v in fitted[n][k]] for k in METRICS] for n in TABLE_3
                },
                "within_tolerance": within,
                "cte_ranked_like_paper": ranked,
                "breakdown": breakdown,
            }
        )
    )


if __name__ == "__main__":
    main()
