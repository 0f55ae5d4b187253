"""Tuning benchmark (issue 3): the paper-scale run and the three algorithms' fronts.

1. Wall time of `run_tuning` at the paper's scale (§3: 20 000 evaluations, 50 particles, step
   preset; MOPSO, seed 0, the faster of two runs), after a warm-up that loads the numba kernel,
   and a third run split into time in the batched simulator and time in the algorithm.
2. Hypervolume of MOPSO, NSGA2 and MOPSO_CD on the same budget, 3 seeds each, against one
   reference point: the nadir of the non-dominated union of all nine fronts plus 10 % of its
   range (tight, so differences between fronts show), and also against the runs' own
   (d_T, v_r) reference.
3. The MOPSO front of seed 0, and where the paper's parameter set lies against it.

Run: `python benchmarks/bench_tune.py [--evaluations N] [--seeds N]`. The last line printed is
one JSON object.
"""

from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np
from moocore import is_nondominated
from pymoo.indicators.hv import HV
from pymoo.termination.max_eval import MaximumFunctionCallTermination

from hilare_core.controller import ControllerParams
from hilare_core.presets import get_preset
from hilare_core.tuning import (
    ALGORITHMS,
    TuningProblem,
    compare_to_front,
    evaluate_params,
    run_tuning,
)
from hilare_core.tuning.problem import TUNED_FIELDS

PARTICLES = 50
TARGET_SECONDS = 6.0
TARGET_RATIO = 0.99


def _objectives(front: list[dict]) -> np.ndarray:
    return np.array([list(p["objectives"].values()) for p in front])


def _time_split(paths, poses, evaluations: int) -> tuple[float, float]:
    """(seconds in the batched simulator, seconds in the rest) of one MOPSO run, driven by
    ask / evaluate / tell as run_tuning drives it."""
    problem = TuningProblem(paths, poses)
    solver = ALGORITHMS["mopso"](PARTICLES)
    solver.setup(problem, termination=MaximumFunctionCallTermination(evaluations), seed=0)
    simulating = 0.0
    start = time.perf_counter()
    while solver.has_next():
        infills = solver.ask()
        tick = time.perf_counter()
        solver.evaluator.eval(problem, infills)
        simulating += time.perf_counter() - tick
        solver.tell(infills=infills)
    return simulating, time.perf_counter() - start - simulating


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--evaluations", type=int, default=20000)
    parser.add_argument("--seeds", type=int, default=3)
    args = parser.parse_args()
    preset = get_preset("step")
    paths, poses = [preset.waypoints], [preset.start_pose]

    run_tuning(paths, start_poses=poses, evaluations=PARTICLES, particles=PARTICLES)  # warm-up
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")

    fronts: dict[str, list] = {name: [] for name in ALGORITHMS}
    own_hv: dict[str, list] = {name: [] for name in ALGORITHMS}
    seconds = {}
    for name in ALGORITHMS:
        for seed in range(args.seeds):
            start = time.perf_counter()
            result = run_tuning(
                paths,
                start_poses=poses,
                algorithm=name,
                evaluations=args.evaluations,
                particles=PARTICLES,
                seed=seed,
            )
            seconds[name, seed] = time.perf_counter() - start
            fronts[name].append(result)
            own_hv[name].append(result.hypervolume)
            print(
                f"{name:9s} seed {seed}: {seconds[name, seed]:6.2f} s, {result.evaluations} "
                f"evaluations, {len(result.front)} points, hypervolume {result.hypervolume:.3f}"
            )

    paper_scale = fronts["mopso"][0]
    start = time.perf_counter()  # once more: the machine is shared, keep the faster
    run_tuning(paths, start_poses=poses, evaluations=args.evaluations, particles=PARTICLES)
    wall = min(seconds["mopso", 0], time.perf_counter() - start)
    simulating, rest = _time_split(paths, poses, args.evaluations)
    print(
        f"\npaper-scale run (mopso, {args.evaluations} evaluations, {PARTICLES} particles): "
        f"{wall:.2f} s; target <= {TARGET_SECONDS:g} s: "
        f"{'met' if wall <= TARGET_SECONDS else 'NOT met'}\n"
        f"  a run split: batched simulator {simulating:.2f} s, MOPSO and pymoo {rest:.2f} s "
        f"(load average now {os.getloadavg()[0]:.2f})"
    )

    union = np.vstack([_objectives(r.front) for runs in fronts.values() for r in runs])
    union = union[is_nondominated(union)]
    ideal, nadir = union.min(axis=0), union.max(axis=0)
    ref = nadir + 0.1 * (nadir - ideal)
    indicator = HV(ref_point=ref)
    tight = {
        n: [float(indicator(_objectives(r.front))) for r in runs] for n, runs in fronts.items()
    }
    mean = {n: float(np.mean(v)) for n, v in tight.items()}
    best = max(mean.values())
    print(f"\nhypervolume, reference {np.round(ref, 4).tolist()} (union nadir + 10 % of range):")
    for name in ALGORITHMS:
        print(
            f"  {name:9s} {mean[name]:8.4f} ± {np.std(tight[name]):.4f}  "
            f"({mean[name] / best:.2%} of best)  seeds {np.round(tight[name], 4).tolist()}"
        )
    own_ref = list(paper_scale.reference_point.values())
    print(f"hypervolume, the runs' own reference {own_ref}:")
    for name in ALGORITHMS:
        print(f"  {name:9s} {np.mean(own_hv[name]):8.3f} ± {np.std(own_hv[name]):.3f}")
    ratio = mean["mopso"] / best
    print(
        f"MOPSO / best = {ratio:.4f}; target >= {TARGET_RATIO}: "
        f"{'met' if ratio >= TARGET_RATIO else 'NOT met'}"
    )

    paper = evaluate_params(paths, ControllerParams(), start_poses=poses)
    place = compare_to_front(paper_scale.front, paper["objectives"])
    print(f"\nMOPSO front, seed 0 ({' '.join(TUNED_FIELDS)} -> CTE [mm], velocity error [mm/s]):")
    for point in paper_scale.front:
        values = list(point["params"].values()) + list(point["objectives"].values())
        print("  " + " ".join(f"{v:8.4f}" for v in values))
    cte, vel = paper["objectives"].values()
    print(
        f"paper's set: CTE {cte:.3f} mm, velocity error {vel:.3f} mm/s; dominated by "
        f"{place['dominated_by']} of {len(paper_scale.front)} front points"
    )

    print(
        json.dumps(
            {
                "seconds_20000_evals": round(wall, 3),
                "evaluations": args.evaluations,
                "simulator_seconds": round(simulating, 3),
                "algorithm_seconds": round(rest, 3),
                "hypervolume": {n: round(v, 5) for n, v in mean.items()},
                "hypervolume_reference_point": np.round(ref, 5).tolist(),
                "hypervolume_own_reference": {
                    n: round(float(np.mean(v)), 4) for n, v in own_hv.items()
                },
                "mopso_over_best": round(ratio, 5),
                "paper_point": {"objectives": paper["objectives"], **place},
            }
        )
    )


if __name__ == "__main__":
    main()
