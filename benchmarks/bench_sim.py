"""Simulation speed: ns per simulated tick per parameter set, single and batched.

Runs the numba kernel on the `step` preset with the paper's set (single, full trace) and with
N = 50 and N = 1000 random sets from Table 2's ranges (batched, metrics only), the same 1000 sets
disturbed by the `experiment` profile (one seed each), and the same kernel as plain Python
(`py_func`) on a shorter run as the in-run baseline. Then the cost per tick of each control law
(one thread, no trace, best of 7) on the `so` and `step` presets, against Kanayama's measured in
the same run. Last line: JSON.
"""

from __future__ import annotations

import json
import time

import numpy as np

from hilare_core.controller import ControllerParams
from hilare_core.controllers import CONTROLLER_NAMES, Controller
from hilare_core.disturbance import run_seeds
from hilare_core.presets import get_preset
from hilare_core.results import TRACE_COLUMNS
from hilare_core.robot import RobotSpec
from hilare_core.simulate import simulate, simulate_batch


def table2_sets(n: int, rng: np.random.Generator) -> list[ControllerParams]:
    """n random parameter sets from Table 2's ranges, other fields the paper's."""
    low = np.array([0, 0, 0, 40, 0])
    high = np.array([5, 5, 5, 100, 0.75])
    draws = rng.uniform(low, high, size=(n, 5))
    return [
        ControllerParams(k1=a, k2=b, k3=c, v_max_mm_s=d, omega_max_rad_s=e)
        for a, b, c, d, e in draws
    ]


def best_of(repeats: int, fn) -> float:
    """The shortest wall time of `repeats` calls [s]."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def main() -> None:
    preset = get_preset("step")
    waypoints, start = preset.waypoints, preset.start_pose
    single = simulate(waypoints, start_pose=start)  # compiles or loads the cache
    ticks = len(single.trace)
    t_single = best_of(20, lambda: simulate(waypoints, start_pose=start))
    ns_single = t_single / ticks * 1e9
    print(
        f"single run, full trace: {ticks} ticks in {t_single * 1e3:.2f} ms "
        f"= {ns_single:.2f} ns/tick; real-time factor {ticks * 1e-3 / t_single:.0f}x"
    )

    rng = np.random.default_rng(0)
    ns_batched = {}
    for n in (50, 1000):
        sets = table2_sets(n, rng)
        batch = simulate_batch(waypoints, sets, start_pose=start)
        total_ticks = float(np.sum(np.round(batch.metric("duration_s") * 1000)))
        elapsed = best_of(
            3 if n == 1000 else 10, lambda s=sets: simulate_batch(waypoints, s, start_pose=start)
        )
        ns_batched[n] = elapsed / total_ticks * 1e9
        print(
            f"batched N={n}: {total_ticks:.0f} ticks in {elapsed * 1e3:.1f} ms "
            f"= {ns_batched[n]:.2f} ns/tick/set (wall, both cores)"
        )

    sets = table2_sets(1000, np.random.default_rng(1))
    seeds = run_seeds(0, len(sets))
    ns_pair = {"ideal": np.inf, "experiment": np.inf}
    for _ in range(3):  # alternate, so both see the same machine load
        for profile in ns_pair:
            start_time = time.perf_counter()
            batch = simulate_batch(
                waypoints, sets, start_pose=start, disturbance=profile, seeds=seeds
            )
            elapsed = time.perf_counter() - start_time
            total_ticks = float(np.sum(np.round(batch.metric("duration_s") * 1000)))
            ns_pair[profile] = min(ns_pair[profile], elapsed / total_ticks * 1e9)
    ratio = ns_pair["experiment"] / ns_pair["ideal"]
    print(
        f"batched N=1000, disturbed by `experiment`: {ns_pair['experiment']:.2f} ns/tick/set "
        f"vs {ns_pair['ideal']:.2f} ideal on the same sets and seeds: {ratio:.2f}x"
    )

    from hilare_core import simulate as sim_module

    python_ticks = 2000
    args = sim_module.kernel_arguments(
        waypoints, start, RobotSpec(), ControllerParams(), 0.05, max_duration_s=python_ticks / 1000
    )
    t_python = best_of(1, lambda: sim_module._kernel.py_func(**args))
    t_numba = best_of(20, lambda: sim_module._kernel(**args))
    speedup = t_python / t_numba
    print(
        f"plain Python kernel on {python_ticks} ticks: {t_python * 1e9 / python_ticks:.0f} "
        f"ns/tick; numba {t_numba * 1e9 / python_ticks:.1f} ns/tick; speed-up {speedup:.0f}x"
    )
    per_law = controller_costs(sim_module)
    print(
        json.dumps(
            {
                "ns_per_tick_by_controller": per_law,
                "ns_per_tick_single": round(ns_single, 3),
                "ns_per_tick_batched": round(ns_batched[1000], 3),
                "ns_per_tick_batched_n50": round(ns_batched[50], 3),
                "ns_per_tick_batched_disturbed": round(ns_pair["experiment"], 3),
                "disturbed_over_ideal": round(ratio, 3),
                "realtime_factor": round(ticks * 1e-3 / t_single, 1),
                "speedup_vs_python": round(speedup, 1),
            }
        )
    )


def controller_costs(sim_module) -> dict[str, dict[str, float]]:
    """{preset: {controller: ns per tick}} of one metrics-only run on one thread."""
    costs: dict[str, dict[str, float]] = {}
    for name in ("so", "step"):
        preset = get_preset(name)
        costs[name] = {}
        for law in CONTROLLER_NAMES:
            args = sim_module.kernel_arguments(
                preset.waypoints, preset.start_pose, RobotSpec(), ControllerParams(), 0.05,
                controller=Controller(law),
            )  # fmt: skip
            args["trace"] = np.empty((0, len(TRACE_COLUMNS)))
            ticks = round(sim_module._kernel(**args)[1][4] * 1000)
            elapsed = best_of(7, lambda a=args: sim_module._kernel(**a))
            costs[name][law] = round(elapsed / ticks * 1e9, 3)
        base = costs[name]["kanayama"]
        print(
            f"{name}: ns/tick per controller (one thread): "
            + ", ".join(f"{law} {ns:.2f} ({ns / base:.2f}x)" for law, ns in costs[name].items())
        )
    return costs


if __name__ == "__main__":
    main()
