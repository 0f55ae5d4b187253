"""PRM planning speed and path length, against OMPL's PRM in the same run when it is installed.

On the `prm` preset's map and on a cluttered map (>= 20 obstacles), both from (200, 200) to
(700, 1400) with the default margin: `plan_path` time at 500 and 2000 samples, and the roadmap
path's length before and after shortcutting, over seeds 0-9. With the optional `ompl` package
(`pip install -e '.[bench]'`), OMPL's PRM (k = 10 nearest neighbours, as ours) solves the same
problem on a roadmap grown to the same node count, with the same exact shapely checks as Python
callbacks (state validity, and whole-segment motion validity so that OMPL does no extra state
checks along edges). OMPL's time covers inflating the obstacles, its setup, roadmap growth and
query; ours covers the whole `plan_path` (also validation, shortcutting, resampling and
tightening) and, separately, the roadmap and query alone. Times are medians. Last line: one
JSON object.
"""

from __future__ import annotations

import json
import math
import statistics
import time

import numpy as np
import shapely

from hilare_core.errors import InputError
from hilare_core.maps import ObstacleMap, parse_map
from hilare_core.metrics import path_length_mm
from hilare_core.planner import (
    DEFAULT_MARGIN_MM,
    NEIGHBOURS,
    FreeSpace,
    plan_path,
    roadmap_path,
    shortcut_path,
)
from hilare_core.presets import get_preset

START, GOAL = (200.0, 200.0), (700.0, 1400.0)
ROBOT_RADIUS_MM = 37.0
SEEDS = range(10)


def cluttered_map(seed: int = 7) -> ObstacleMap:
    """Boxes and discs, one per cell of a jittered 4 × 6 grid on 1000 × 1500 mm, less those
    too close to start or goal (22 remain)."""
    rng = np.random.default_rng(seed)
    obstacles = []
    for row in range(6):
        for col in range(4):
            cx = 125 + 250 * col + rng.uniform(-40, 40)
            cy = 125 + 250 * row + rng.uniform(-40, 40)
            size = rng.uniform(35, 60)
            if (row + col) % 2:
                obstacles.append({"circle": [cx, cy, size]})
            else:
                x0, y0, x1, y1 = cx - size, cy - size, cx + size, cy + size
                obstacles.append({"polygon": [[x0, y0], [x1, y0], [x1, y1], [x0, y1]]})
    every = parse_map({"bounds": [0, 0, 1000, 1500], "obstacles": obstacles})
    ends = shapely.points([START, GOAL])
    room = ROBOT_RADIUS_MM + DEFAULT_MARGIN_MM + 1
    kept = [
        o
        for o, g in zip(obstacles, every.geometries, strict=True)
        if shapely.distance(g, ends).min() > room
    ]
    return parse_map({"bounds": [0, 0, 1000, 1500], "obstacles": kept})


def ours(obstacle_map: ObstacleMap, samples: int) -> dict:
    """plan_path over SEEDS: median time, mean length, failures, and the roadmap alone."""
    free = FreeSpace(obstacle_map, ROBOT_RADIUS_MM, DEFAULT_MARGIN_MM)
    times, lengths, roadmap_times, before, after, failures = [], [], [], [], [], 0
    for seed in SEEDS:
        try:
            result = plan_path(obstacle_map, START, GOAL, samples=samples, seed=seed)
        except InputError:
            failures += 1
            continue
        times.append(result.planning_ms)
        lengths.append(result.length_mm)
        t0 = time.perf_counter()
        raw = roadmap_path(
            free, np.array(START), np.array(GOAL), samples, np.random.default_rng(seed)
        )
        roadmap_times.append((time.perf_counter() - t0) * 1000.0)
        before.append(path_length_mm(raw))
        after.append(path_length_mm(shortcut_path(raw, free)))
    return {
        "ms": statistics.median(times),
        "roadmap_ms": statistics.median(roadmap_times),
        "length_mm": statistics.fmean(lengths),
        "before_mm": statistics.fmean(before),
        "after_mm": statistics.fmean(after),
        "failures": failures,
        "nodes": samples + 2,
    }


def ompl_prm(
    obstacle_map: ObstacleMap, nodes: int
) -> tuple[float, float | None, float | None, int]:
    """OMPL PRM grown to `nodes` milestones (start and goal included): (time [ms], path length
    [mm], length after OMPL's PathSimplifier.simplifyMax [mm], milestones); no path: None."""
    from ompl import base as ob
    from ompl import geometric as og

    class SegmentValidator(ob.MotionValidator):
        def checkMotion(self, s1, s2):  # noqa: N802 - OMPL's name
            segment = shapely.LineString([(s1[0], s1[1]), (s2[0], s2[1])])
            return not shapely.intersects(blocked, segment)

    t0 = time.perf_counter()
    free = FreeSpace(obstacle_map, ROBOT_RADIUS_MM, DEFAULT_MARGIN_MM)
    blocked = free.blocked
    space = ob.RealVectorStateSpace(2)
    bounds = ob.RealVectorBounds(2)
    for axis in (0, 1):
        bounds.setLow(axis, free.box[axis])
        bounds.setHigh(axis, free.box[axis + 2])
    space.setBounds(bounds)
    si = ob.SpaceInformation(space)
    si.setStateValidityChecker(lambda s: not shapely.intersects_xy(blocked, s[0], s[1]))
    validator = SegmentValidator(si)
    si.setMotionValidator(validator)
    si.setup()
    start, goal = space.allocState(), space.allocState()
    start[0], start[1] = START
    goal[0], goal[1] = GOAL
    problem = ob.ProblemDefinition(si)
    problem.setStartAndGoalStates(start, goal)
    objective = ob.PathLengthOptimizationObjective(si)
    objective.setCostThreshold(ob.Cost(math.inf))  # the first solution ends the query
    problem.setOptimizationObjective(objective)
    planner = og.PRM(si)
    planner.setMaxNearestNeighbors(NEIGHBOURS)
    planner.setProblemDefinition(problem)
    planner.setup()
    planner.growRoadmapPtc(
        ob.PlannerTerminationCondition(lambda: planner.milestoneCount() >= nodes - 2)
    )
    planner.solve(ob.timedPlannerTerminationCondition(10.0))
    elapsed_ms = (time.perf_counter() - t0) * 1000.0
    if not problem.hasExactSolution():
        return elapsed_ms, None, None, planner.milestoneCount()
    path = problem.getSolutionPath()
    length = path.length()
    og.PathSimplifier(si).simplifyMax(path)
    return elapsed_ms, length, path.length(), planner.milestoneCount()


def theirs(obstacle_map: ObstacleMap, nodes: int) -> dict:
    """OMPL's PRM over as many runs as SEEDS: median time, mean lengths, failures."""
    runs = [ompl_prm(obstacle_map, nodes) for _ in SEEDS]
    solved = [r for r in runs if r[1] is not None]
    return {
        "ms": statistics.median(r[0] for r in runs),
        "length_mm": statistics.fmean(r[1] for r in solved) if solved else None,
        "simplified_mm": statistics.fmean(r[2] for r in solved) if solved else None,
        "failures": len(runs) - len(solved),
        "nodes": statistics.median(r[3] for r in runs),
    }


def ompl_available() -> bool:
    try:
        from ompl import util as ou
    except ImportError:
        return False
    ou.setLogLevel(ou.LOG_WARN)
    ou.RNG.setSeed(1)
    return True


def main() -> None:
    maps = {"prm": parse_map(get_preset("prm").map), "cluttered": cluttered_map()}
    has_ompl = ompl_available()
    if not has_ompl:
        print("ompl is not installed (pip install -e '.[bench]'): no OMPL comparison")
    figures = {}
    for name, obstacle_map in maps.items():
        print(f"{name} map, {len(obstacle_map.obstacles)} obstacles, seeds 0-{len(SEEDS) - 1}:")
        for samples in (500, 2000):
            a = ours(obstacle_map, samples)
            figures[(name, samples)] = a
            print(
                f"  {samples:>4} samples ({a['nodes']} nodes): plan_path {a['ms']:6.2f} ms "
                f"(roadmap + query {a['roadmap_ms']:6.2f} ms), path {a['length_mm']:7.1f} mm; "
                f"roadmap path {a['before_mm']:7.1f} mm -> {a['after_mm']:7.1f} mm shortcut; "
                f"{a['failures']} without a path"
            )
            if has_ompl:
                b = theirs(obstacle_map, a["nodes"])
                a["ompl"] = b
                lengths = (
                    f"path {b['length_mm']:7.1f} mm, {b['simplified_mm']:7.1f} mm simplified"
                    if b["length_mm"] is not None
                    else "no path"
                )
                print(
                    f"        OMPL PRM ({b['nodes']:.0f} nodes): {b['ms']:6.2f} ms, {lengths}; "
                    f"{b['failures']} without a path; time ours/OMPL {a['ms'] / b['ms']:.3f} "
                    f"(roadmap + query {a['roadmap_ms'] / b['ms']:.3f})"
                )
    headline = figures[("prm", 2000)]
    ompl = headline.get("ompl", {})
    print(
        json.dumps(
            {
                "ms_500": figures[("prm", 500)]["ms"],
                "ms_2000": headline["ms"],
                "length_mm": headline["length_mm"],
                "ompl_ms": ompl.get("ms"),
                "ompl_length_mm": ompl.get("length_mm"),
            }
        )
    )


if __name__ == "__main__":
    main()
