"""Running a tuning (paper §3): the algorithm chosen by name, an evaluation budget, a progress
callback after every iteration and a cancel flag checked between iterations."""

from __future__ import annotations

import threading
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass

import numpy as np
from moocore import is_nondominated
from pymoo.algorithms.moo.mopso_cd import MOPSO_CD
from pymoo.algorithms.moo.nsga2 import NSGA2
from pymoo.core.algorithm import Algorithm
from pymoo.indicators.hv import HV
from pymoo.termination.max_eval import MaximumFunctionCallTermination
from pymoo.util.archive import RandomTruncation

from hilare_core.controller import ControllerParams
from hilare_core.controllers import Controller
from hilare_core.errors import require
from hilare_core.tuning.mopso import MOPSO
from hilare_core.tuning.problem import UNREACHED_PENALTY, VELOCITY_METRICS, TuningProblem


class _SeededTruncation(RandomTruncation):
    """Random archive truncation drawing from a given generator."""

    def __init__(self, rng: np.random.Generator) -> None:
        self.rng = rng

    def __call__(self, sols, k):
        return self.rng.choice(sols, size=k, replace=False)


class SeededMOPSO_CD(MOPSO_CD):
    """pymoo's MOPSO_CD, reproducible under a seed.

    MOPSO_CD keeps its archive in `Algorithm.archive`, which `Algorithm.advance` then updates
    again, truncating it with an unseeded generator (pymoo 0.6.2), so seeded runs differ. Here
    that truncation draws from the run's seeded generator; the algorithm is otherwise unchanged.
    """

    def _update_archive(self, pop):
        archive = super()._update_archive(pop)
        archive.truncation = _SeededTruncation(self.random_state)
        return archive


ALGORITHMS: dict[str, Callable[[int], Algorithm]] = {
    "mopso": lambda particles: MOPSO(pop_size=particles, archive_size=particles),
    "nsga2": lambda particles: NSGA2(pop_size=particles),
    "mopso_cd": lambda particles: SeededMOPSO_CD(pop_size=particles, archive_size=particles),
}


@dataclass(frozen=True)
class TuningProgress:
    """The state after one iteration.

    Attributes:
        evaluations_done, evaluations_total: simulations run so far / budgeted.
        progress: evaluations_done / evaluations_total, capped at 1.
        front: the current front, as `TuningResult.front`.
        hypervolume: of the current front against `TuningResult.reference_point`.
    """

    evaluations_done: int
    evaluations_total: int
    progress: float
    front: list[dict]
    hypervolume: float


@dataclass(frozen=True)
class TuningResult:
    """A finished (or cancelled) tuning.

    Attributes:
        front: non-dominated points sorted by cross-track error, each {"params": {k1, k2, k3,
            v_max_mm_s, omega_max_rad_s}, "objectives": {avg_cross_track_error_mm [mm],
            <velocity metric> [mm/s]}}; only parameter sets that reached the goal on every path.
        cancelled: the cancel flag stopped the run before its budget.
        hypervolume: area [mm·mm/s] the front dominates up to reference_point.
        reference_point: {objective: value}: (d_T [mm], v_r [mm/s]) — a run whose average
            cross-track error exceeds the transition radius, or whose average velocity error
            equals the reference velocity, is worthless. Fixed per problem, so hypervolumes of
            different runs, seeds and algorithms compare.
        algorithm, seed: as given.
        evaluations: simulations run.
        paths: the tuning paths as {"waypoints": [[x, y], ...], "start_pose": [x, y, θ]}.
        robust: for a disturbed tuning, {"disturbance": {profile fields}, "monte_carlo": K,
            "seeds": the K run seeds}; None for the ideal model.
        controller: the control law tuned; front points' "params" are its tuned fields
            (`ControllerSpec.tuned`).
    """

    front: list[dict]
    cancelled: bool
    hypervolume: float
    reference_point: dict[str, float]
    algorithm: str
    seed: int
    evaluations: int
    paths: list[dict]
    robust: dict | None = None
    controller: str = "kanayama"

    def as_dict(self) -> dict:
        """The front.json document of `hilare tune --out`: `robust` only for a disturbed tuning,
        "controller" left out for Kanayama's law, as in the files written before there were
        other laws."""
        document = {
            "front": self.front,
            "algorithm": self.algorithm,
            "seed": self.seed,
            "evaluations": self.evaluations,
            "paths": self.paths,
            "hypervolume": self.hypervolume,
            "reference_point": self.reference_point,
            **({} if self.robust is None else {"robust": self.robust}),
        }
        if self.controller != "kanayama":
            document["controller"] = self.controller
        return document


def reference_point(problem: TuningProblem) -> np.ndarray:
    """(d_T [mm], v_r [mm/s]) of the problem's base controller; see TuningResult."""
    return np.array([problem.base.d_t_mm, problem.base.v_r_mm_s])


def front_of(problem: TuningProblem, X: np.ndarray, F: np.ndarray) -> list[dict]:
    """The non-dominated, goal-reaching points among (X, F), duplicates dropped, sorted by the
    first objective."""
    arrived = np.all(F < UNREACHED_PENALTY, axis=1)
    X, F = X[arrived], F[arrived]
    keep = is_nondominated(F, keep_weakly=False) if len(F) else np.zeros(0, dtype=bool)
    X, F = X[keep], F[keep]
    order = np.lexsort(F.T[::-1])
    return [problem.point(X[i], F[i]) for i in order]


def hypervolume(front: Sequence[dict], ref: np.ndarray) -> float:
    """Hypervolume of a front (list of point dicts) against ref, in objective units."""
    if not front:
        return 0.0
    F = np.array([list(p["objectives"].values()) for p in front])
    return float(HV(ref_point=ref)(F))


def evaluate_params(
    paths: list[np.ndarray],
    params: ControllerParams,
    *,
    start_poses: list | None = None,
    velocity_metric: str = VELOCITY_METRICS[0],
    disturbance=None,
    monte_carlo: int = 1,
    seed: int = 0,
    controller: Controller | None = None,
) -> dict | None:
    """One parameter set scored as the tuning scores it (e.g. the paper's set, marked in the
    front plot like Fig. 6): a front-style point, or None if it misses the goal on a path."""
    problem = TuningProblem(
        paths,
        start_poses,
        velocity_metric=velocity_metric,
        base=params,
        disturbance=disturbance,
        monte_carlo=monte_carlo,
        seed=seed,
        controller=controller,
    )
    x = problem.decision_vector(params)
    F = problem.objectives(problem.controller_matrix(x), problem.law_matrix(x))
    return None if F[0, 0] >= UNREACHED_PENALTY else problem.point(x, F[0])


def _require_int(field: str, value, minimum: int) -> int:
    require(
        isinstance(value, (int, np.integer)) and not isinstance(value, bool),
        field,
        f"must be an integer, got {value!r}",
    )
    require(value >= minimum, field, f"must be >= {minimum}, got {value}")
    return int(value)


def validate_tuning(
    paths: list[np.ndarray],
    *,
    start_poses: list | None = None,
    algorithm: str = "mopso",
    evaluations: int = 20000,
    particles: int = 50,
    seed: int = 0,
    bounds: dict | None = None,
    velocity_metric: str = "avg_linear_velocity_error_mm_s",
    disturbance=None,
    monte_carlo: int = 1,
    controller: str | Controller = "kanayama",
    base: ControllerParams | None = None,
    executor=None,
) -> TuningProblem:
    """The problem `run_tuning` would solve with these options, checked without simulating.

    Raises:
        InputError: as `run_tuning` does.
    """
    require(
        algorithm in ALGORITHMS,
        "algorithm",
        f"must be one of {', '.join(ALGORITHMS)}, got {algorithm!r}",
    )
    particles = _require_int("particles", particles, 4)
    _require_int("evaluations", evaluations, particles)
    seed = _require_int("seed", seed, 0)
    return TuningProblem(
        paths,
        start_poses,
        bounds=bounds,
        velocity_metric=velocity_metric,
        disturbance=disturbance,
        monte_carlo=monte_carlo,
        seed=seed,
        base=base,
        controller=controller,
        executor=executor,
    )


def run_tuning(
    paths: list[np.ndarray],
    *,
    start_poses: list | None = None,
    algorithm: str = "mopso",
    evaluations: int = 20000,
    particles: int = 50,
    seed: int = 0,
    bounds: dict | None = None,
    velocity_metric: str = "avg_linear_velocity_error_mm_s",
    on_progress: Callable[[TuningProgress], None] | None = None,
    cancel: threading.Event | None = None,
    disturbance=None,
    monte_carlo: int = 1,
    controller: str | Controller = "kanayama",
    base: ControllerParams | None = None,
    executor=None,
) -> TuningResult:
    """Tune a control law's fields for least cross-track and velocity error; paper §3.

    For Kanayama's law (the default) the fields are (k1, k2, k3, v_max, ω_max) within Table 2's
    ranges; for the others `ControllerSpec.tuned` within `ControllerSpec.tuning_bounds()`.

    Args:
        paths: (n, 2) waypoint arrays [mm]; objectives are means over them.
        start_poses: one (x [mm], y [mm], θ [rad]) or None per path.
        algorithm: "mopso" (Coello et al. 2004, the paper's [20]), "nsga2" or "mopso_cd".
        evaluations: budget of simulations; the run ends at the first iteration that reaches it
            (exactly the budget when it is a multiple of particles).
        particles: population size, and size of the front kept.
        seed: the run's only source of randomness; same inputs and seed give the same front.
        bounds: {field: (low, high)} replacing Table 2's range for some tuned fields.
        velocity_metric: second objective, "avg_linear_velocity_error_mm_s" (measured) or
            "avg_command_velocity_error_mm_s".
        on_progress: called after every iteration with a TuningProgress.
        cancel: when set, the run stops after the current iteration and returns what it has.
        disturbance, monte_carlo: robust tuning (see `TuningProblem`): every candidate's
            objectives are means over monte_carlo runs disturbed by the profile, with the same
            seeds (from `seed`) for every candidate. evaluations counts candidates.
        controller: the law tuned (a name, or a Controller giving its untuned parameters).
        base: the untuned controller fields (v_r, d_T, ...); default the paper's.
        executor: where the simulations run (`hilare_core.executor`); same front everywhere.

    Raises:
        InputError: naming the field, for an unknown algorithm, evaluations < particles, bad
            bounds, paths or start poses.
    """
    problem = validate_tuning(
        paths,
        start_poses=start_poses,
        algorithm=algorithm,
        evaluations=evaluations,
        particles=particles,
        seed=seed,
        bounds=bounds,
        velocity_metric=velocity_metric,
        disturbance=disturbance,
        monte_carlo=monte_carlo,
        controller=controller,
        base=base,
        executor=executor,
    )
    particles, evaluations, seed = int(particles), int(evaluations), int(seed)
    ref = reference_point(problem)
    solver = ALGORITHMS[algorithm](particles)
    cancelled = cancel is not None and cancel.is_set()
    if not cancelled:  # (pymoo's MOPSO_CD evaluates a population in setup)
        solver.setup(problem, termination=MaximumFunctionCallTermination(evaluations), seed=seed)
    while not cancelled and solver.has_next():
        solver.next()
        if on_progress is not None:
            front = front_of(problem, *solver.opt.get("X", "F"))
            done = solver.evaluator.n_eval
            on_progress(
                TuningProgress(
                    evaluations_done=done,
                    evaluations_total=evaluations,
                    progress=min(done / evaluations, 1.0),
                    front=front,
                    hypervolume=hypervolume(front, ref),
                )
            )
        cancelled = cancel is not None and cancel.is_set() and solver.has_next()
    front = [] if solver.opt is None else front_of(problem, *solver.opt.get("X", "F"))
    return TuningResult(
        front=front,
        cancelled=cancelled,
        hypervolume=hypervolume(front, ref),
        reference_point=dict(zip(problem.objective_names, ref.tolist(), strict=True)),
        algorithm=algorithm,
        seed=seed,
        evaluations=solver.evaluator.n_eval,
        paths=problem.path_documents(),
        robust=None
        if problem.disturbance.is_ideal and problem.monte_carlo == 1
        else {
            "disturbance": asdict(problem.disturbance),
            "monte_carlo": problem.monte_carlo,
            "seeds": problem.run_seeds,
        },
        controller=problem.controller.name,
    )
