"""Monte Carlo experiments: N disturbed runs of one controller on one path, in batches.

Run i's seed comes from the experiment's seed and i alone (`run_seeds`), so
`simulate(..., disturbance=profile, seed=result.seeds[i])` reproduces run i exactly, and two
experiments with the same seed draw the same robots (common random numbers).
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy import stats

from hilare_core.controller import ControllerParams
from hilare_core.controllers import Controller
from hilare_core.disturbance import DisturbanceProfile, get_disturbance, run_seeds, validate_seed
from hilare_core.errors import require
from hilare_core.metrics import METRIC_KEYS
from hilare_core.robot import RobotSpec
from hilare_core.simulate import DEFAULT_VELOCITY_WINDOW_S, simulate_batch

MAX_RUNS = 100_000
DEFAULT_CHUNK_RUNS = 200
# The metrics averaged over the runs: every scalar one (reached_goal counts as 0 or 1).
STATISTIC_KEYS = tuple(key for key in METRIC_KEYS if key != "waypoint_arrival_s")


@dataclass(frozen=True)
class MonteCarloProgress:
    """Runs done / total after a chunk; progress in [0, 1]."""

    runs_done: int
    runs_total: int
    progress: float


@dataclass(frozen=True)
class MonteCarloResult:
    """The runs of an experiment, in seed order.

    Attributes:
        seed: the experiment's seed; seeds: each run's seed (`simulate(seed=...)` reproduces it).
        disturbance: the profile of every run.
        metrics: each run's metrics, with the keys of `simulate(...).metrics`.
        drawn: each run's drawn values (true start pose, wheel diameters, track width).
        runs_requested: N asked for; fewer runs are present when cancelled.
        cancelled: True when the cancel flag stopped it between chunks.
    """

    seed: int
    seeds: list[int]
    disturbance: DisturbanceProfile
    metrics: list[dict]
    drawn: list[dict]
    runs_requested: int
    cancelled: bool = False

    def values(self, key: str) -> np.ndarray:
        """One metric of every run, shape (runs,)."""
        return np.array([float(m[key]) for m in self.metrics])

    def summary(self) -> dict:
        """{"runs", "reached_fraction", "mean", "std", "ci95", "seeds"}: over the runs, the mean,
        the sample standard deviation and the 95 % confidence interval of the mean (Student's t)
        of each key of STATISTIC_KEYS. std and ci95 are None with a single run."""
        n = len(self.metrics)
        mean: dict[str, float | None] = {}
        std: dict[str, float | None] = {}
        ci95: dict[str, list[float] | None] = {}
        t = stats.t.ppf(0.975, n - 1) if n > 1 else math.nan
        for key in STATISTIC_KEYS:
            values = self.values(key)
            average = float(np.mean(values)) if n else None
            mean[key] = average
            if n > 1 and average is not None:
                spread = float(np.std(values, ddof=1))
                std[key] = spread
                half = t * spread / math.sqrt(n)
                ci95[key] = [average - half, average + half]
            else:
                std[key] = ci95[key] = None
        return {
            "runs": n,
            "reached_fraction": mean["reached_goal"],
            "mean": mean,
            "std": std,
            "ci95": ci95,
            "seeds": self.seeds,
        }


def run_monte_carlo(
    waypoints,
    *,
    start_pose=None,
    robot: RobotSpec | None = None,
    params: ControllerParams | None = None,
    velocity_window_s: float = DEFAULT_VELOCITY_WINDOW_S,
    disturbance="experiment",
    runs: int = 100,
    seed: int = 0,
    chunk_runs: int = DEFAULT_CHUNK_RUNS,
    on_progress: Callable[[MonteCarloProgress], None] | None = None,
    cancel: threading.Event | None = None,
    controller: Controller | None = None,
    executor=None,
) -> MonteCarloResult:
    """Run `runs` disturbed runs of params on the waypoints, `chunk_runs` per batched call.

    Args:
        waypoints, start_pose, robot, params, velocity_window_s: as `simulate`.
        disturbance: the profile, as `simulate` takes it; default `experiment`.
        runs: number of runs, 1..MAX_RUNS; seed: the experiment's seed.
        on_progress: called after every chunk; cancel: checked before every chunk.
        controller: the control law; default Kanayama's Eq. (7).
        executor: where the chunks run (`hilare_core.executor`, e.g. a Dask cluster); default
            this process. The results are the same everywhere.
    """
    profile = get_disturbance(disturbance)
    seed = validate_seed(seed)
    require(
        isinstance(runs, (int, np.integer)) and 1 <= runs <= MAX_RUNS,
        "runs",
        f"must be an integer in [1, {MAX_RUNS}], got {runs!r}",
    )
    require(chunk_runs >= 1, "chunk_runs", f"must be >= 1, got {chunk_runs}")
    params = params or ControllerParams()
    seeds = run_seeds(seed, int(runs))
    metrics: list[dict] = []
    drawn: list[dict] = []
    cancelled = False
    for start in range(0, runs, chunk_runs):
        if cancel is not None and cancel.is_set():
            cancelled = True
            break
        chunk = seeds[start : start + chunk_runs]
        batch = simulate_batch(
            waypoints,
            [params] * len(chunk),
            start_pose=start_pose,
            robot=robot,
            velocity_window_s=velocity_window_s,
            disturbance=profile,
            seeds=chunk,
            controllers=controller,
            executor=executor,
        )
        metrics.extend(batch.metrics(i) for i in range(len(chunk)))
        drawn.extend(batch.drawn_values(i) for i in range(len(chunk)))
        if on_progress is not None:
            on_progress(MonteCarloProgress(len(metrics), runs, len(metrics) / runs))
    return MonteCarloResult(
        seed=seed,
        seeds=seeds[: len(metrics)],
        disturbance=profile,
        metrics=metrics,
        drawn=drawn,
        runs_requested=int(runs),
        cancelled=cancelled,
    )
