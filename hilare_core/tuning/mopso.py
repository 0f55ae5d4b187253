"""MOPSO of Coello Coello, Pulido & Lechuga (2004) as a pymoo `Algorithm`.

C. A. Coello Coello, G. T. Pulido, M. S. Lechuga, "Handling multiple objectives with particle
swarm optimization", IEEE Trans. Evol. Comput. 8(3):256-279, 2004 — the method the paper's §3
tunes the controller with [20]. Section numbers below are Coello's.

The swarm keeps an external repository (archive) of the non-dominated solutions found so far. An
adaptive hypercube grid over the repository's objective values (§III-B) serves two ends: each
particle's leader is drawn by roulette over the occupied hypercubes with fitness x / (solutions
in the cube), so sparse regions lead more often; and a full repository drops solutions from the
most crowded hypercubes. A mutation operator (§III-D) perturbs one variable of a particle with a
probability and range that shrink as the run progresses.

Departures from Coello, each measured on ZDT1 and on the tuning problem (hypervolume at 20 000
evaluations, benchmarks/bench_tune.py): c1 = c2 = 1.5 rather than 1; mutation decays over the
whole run rather than its first half; a particle reaching a bound stops there rather than
bouncing back; and of the members of the most crowded hypercubes the one dropped is the one with
the least crowding distance rather than a random one, which keeps each objective's best.
"""

from __future__ import annotations

import numpy as np
from moocore import is_nondominated
from pymoo.core.algorithm import Algorithm
from pymoo.core.population import Population
from pymoo.util.display.multi import MultiObjectiveOutput

# Fitness numerator of a hypercube in the leader roulette, §III-B ("x > 1, here x = 10").
_CUBE_FITNESS = 10.0


def hypercube_indices(F: np.ndarray, n_divisions: int) -> np.ndarray:
    """The hypercube of each row of F on a grid spanning F's own range, shape (N,); §III-B.

    Each objective's [min, max] is cut into n_divisions equal intervals; the grid adapts because
    it is rebuilt from whatever set of points it is given.
    """
    lo = F.min(axis=0)
    span = F.max(axis=0) - lo
    span[span == 0.0] = 1.0
    coords = np.minimum((F - lo) / span * n_divisions, n_divisions - 1).astype(np.int64)
    return np.ravel_multi_index(coords.T, (n_divisions,) * F.shape[1])


def select_leaders(cells: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    """n repository indices: a hypercube by roulette with fitness x / occupancy, then a uniform
    member of it; §III-B, step 3(a)."""
    _, members_of, counts = np.unique(cells, return_inverse=True, return_counts=True)
    fitness = _CUBE_FITNESS / counts
    cube = rng.choice(len(counts), size=n, p=fitness / fitness.sum())
    by_cube = np.argsort(members_of, kind="stable")
    first = np.concatenate(([0], np.cumsum(counts)[:-1]))
    return by_cube[first[cube] + rng.integers(0, counts[cube])]


def truncate_crowded(
    F: np.ndarray, max_size: int, n_divisions: int, rng: np.random.Generator
) -> np.ndarray:
    """Indices of the rows of F kept when removing, one at a time, a solution from the most
    crowded hypercube until max_size remain; §III-B (repository full).

    Of the members of the most crowded hypercubes, the one removed is the one with the least
    crowding distance (Deb et al. 2002, over the solutions still kept; ties at random). The
    best and worst solution of each objective have an infinite distance and are never removed,
    so the front keeps its extent. F needs more than 2 × n_obj rows when more than max_size.
    """
    n, n_obj = F.shape
    _, cube_of = np.unique(hypercube_indices(F, n_divisions), return_inverse=True)
    occupancy = np.bincount(cube_of)
    span = F.max(axis=0) - F.min(axis=0)
    span[span == 0.0] = 1.0
    # Neighbours along each objective; removing a solution only changes its neighbours' share.
    before = np.empty((n, n_obj), dtype=np.int64)
    after = np.empty((n, n_obj), dtype=np.int64)
    for j, order in enumerate(np.argsort(F, axis=0, kind="stable").T):
        before[order, j] = np.concatenate(([-1], order[:-1]))
        after[order, j] = np.concatenate((order[1:], [-1]))
    share = np.where(
        (before >= 0) & (after >= 0),
        (F[after, np.arange(n_obj)] - F[before, np.arange(n_obj)]) / span,
        np.inf,
    )
    distance = share.sum(axis=1) / n_obj
    alive = np.ones(n, dtype=bool)
    for _ in range(n - max_size):
        removable = alive & np.isfinite(distance)
        crowding = np.where(removable, occupancy[cube_of], -1)
        crowded = crowding == crowding.max()
        closest = np.flatnonzero(crowded & (distance == distance[crowded].min()))
        victim = closest[rng.integers(len(closest))]
        alive[victim] = False
        occupancy[cube_of[victim]] -= 1
        for j in range(n_obj):
            lo, hi = before[victim, j], after[victim, j]
            after[lo, j], before[hi, j] = hi, lo
            for k in (lo, hi):
                if before[k, j] >= 0 and after[k, j] >= 0:
                    share[k, j] = (F[after[k, j], j] - F[before[k, j], j]) / span[j]
                    distance[k] = share[k].sum() / n_obj
    return np.flatnonzero(alive)


def dominates(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise Pareto dominance (minimisation): a[i] is no worse everywhere and better once."""
    return np.all(a <= b, axis=1) & np.any(a < b, axis=1)


class MOPSO(Algorithm):
    """Multi-objective PSO with a grid-managed external repository; Coello et al. (2004).

    Each iteration, particle i moves by v_i = W·v_i + c1·r1·(pbest_i - x_i) + c2·r2·(leader - x_i)
    with r1, r2 ~ U[0, 1] per variable (§III-C), is held within [xl, xu], and may be mutated.

    Args:
        pop_size: number of particles.
        archive_size: repository capacity (>= 2 × the number of objectives); default pop_size
            (the paper's "Pareto front of 50 particles", §3).
        n_divisions: hypercube divisions per objective (Coello: 30).
        inertia: W (Coello: 0.4).
        c1, c2: weights of the pulls towards the personal best and the leader (Coello: 1).
        mutation_rate: fraction of the run during which mutation acts (Coello: 0.5). At run
            progress p (the termination criterion's, in [0, 1]) a particle is mutated with
            probability m = (1 - p / mutation_rate)^1.5, over a range m × (xu - xl) centred on
            its position, in one random variable (§III-D).

    Unconstrained problems only. A position leaving [xl, xu] is set to the bound and that
    velocity component zeroed (Coello reverses it, which keeps particles off optima on a bound:
    ZDT1's, and ω_max = 0.75 rad/s, v_max = 40 mm/s in the tuning). `opt` is the repository.
    """

    def __init__(
        self,
        pop_size: int = 50,
        archive_size: int | None = None,
        n_divisions: int = 30,
        inertia: float = 0.4,
        c1: float = 1.5,
        c2: float = 1.5,
        mutation_rate: float = 1.0,
        output=None,
        **kwargs,
    ) -> None:
        super().__init__(output=output or MultiObjectiveOutput(), **kwargs)
        self.pop_size = int(pop_size)
        self.archive_size = int(archive_size or pop_size)
        self.n_divisions = int(n_divisions)
        self.inertia = float(inertia)
        self.c1 = float(c1)
        self.c2 = float(c2)
        self.mutation_rate = float(mutation_rate)
        # Arrays mirroring the swarm and the repository: pymoo's per-individual reads are slow.
        # Empty until the first population is evaluated.
        self.X = self.velocity = self.pbest_X = self.pbest_F = np.empty((0, 0))
        self.repository = Population.empty()
        self.repository_X = self.repository_F = np.empty((0, 0))

    def _setup(self, problem, **kwargs) -> None:
        if problem.n_ieq_constr or problem.n_eq_constr:
            raise ValueError("MOPSO handles unconstrained problems only")
        if self.archive_size < 2 * problem.n_obj:
            raise ValueError(f"archive_size must be >= 2 × n_obj ({2 * problem.n_obj})")
        self.repository = Population.empty()
        self.repository_X = np.empty((0, problem.n_var))
        self.repository_F = np.empty((0, problem.n_obj))

    def _initialize_infill(self) -> Population:
        xl, xu = self.problem.bounds()
        self.X = self.random_state.uniform(xl, xu, size=(self.pop_size, self.problem.n_var))
        self.velocity = np.zeros_like(self.X)
        return Population.new("X", self.X)

    def _initialize_advance(self, infills=None, **kwargs) -> None:
        self.X, F = infills.get("X", "F")
        self.pbest_X, self.pbest_F = self.X.copy(), F
        self._update_repository(infills, F)

    def _infill(self) -> Population:
        rng = self.random_state
        xl, xu = self.problem.bounds()
        X = self.X
        cells = hypercube_indices(self.repository_F, self.n_divisions)
        leaders = self.repository_X[select_leaders(cells, len(X), rng)]
        r1 = rng.random(X.shape)
        r2 = rng.random(X.shape)
        self.velocity = (
            self.inertia * self.velocity
            + self.c1 * r1 * (self.pbest_X - X)
            + self.c2 * r2 * (leaders - X)
        )
        X = X + self.velocity
        outside = (X < xl) | (X > xu)
        X = np.clip(X, xl, xu)
        self.velocity[outside] = 0.0
        self.X = self._mutate(X, xl, xu, rng)
        return Population.new("X", self.X)

    def _mutate(self, X: np.ndarray, xl: np.ndarray, xu: np.ndarray, rng) -> np.ndarray:
        """One variable of each selected particle redrawn near its value; §III-D."""
        progress = min(self.termination.perc / self.mutation_rate, 1.0)
        strength = (1.0 - progress) ** 1.5
        n, n_var = X.shape
        selected = rng.random(n) < strength
        var = rng.integers(0, n_var, size=n)
        draw = rng.random(n)
        rows = np.flatnonzero(selected)
        cols = var[rows]
        half_range = strength * (xu[cols] - xl[cols]) / 2.0
        lo = np.maximum(X[rows, cols] - half_range, xl[cols])
        hi = np.minimum(X[rows, cols] + half_range, xu[cols])
        X = X.copy()
        X[rows, cols] = lo + draw[rows] * (hi - lo)
        return X

    def _advance(self, infills=None, **kwargs) -> None:
        self.X, F = infills.get("X", "F")
        self._update_pbest(F)
        self._update_repository(infills, F)
        self.pop = infills

    def _update_pbest(self, F: np.ndarray) -> None:
        """Replace a personal best the new position dominates; if neither dominates, pick one at
        random; §III-C."""
        better, worse = dominates(F, self.pbest_F), dominates(self.pbest_F, F)
        coin = self.random_state.random(len(F)) < 0.5
        take = better | (~better & ~worse & coin)
        self.pbest_X = np.where(take[:, None], self.X, self.pbest_X)
        self.pbest_F = np.where(take[:, None], F, self.pbest_F)

    def _update_repository(self, infills: Population, F: np.ndarray) -> None:
        """Insert the non-dominated new solutions, drop the ones they dominate and the
        duplicates, then truncate from the most crowded hypercubes; §III-B."""
        merged = Population.merge(self.repository, infills)
        merged_X = np.vstack([self.repository_X, self.X])
        merged_F = np.vstack([self.repository_F, F])
        keep = np.flatnonzero(is_nondominated(merged_F, keep_weakly=False))
        if len(keep) > self.archive_size:
            keep = keep[
                truncate_crowded(
                    merged_F[keep], self.archive_size, self.n_divisions, self.random_state
                )
            ]
        self.repository = merged[keep]
        self.repository_X, self.repository_F = merged_X[keep], merged_F[keep]

    def _set_optimum(self) -> None:
        self.opt = self.repository
