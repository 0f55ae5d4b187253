"""Working with a Pareto front: choosing a point (paper §3: "by giving proper weightage", or the
knee) and placing another point against it."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from hilare_core.errors import InputError, require, require_finite
from hilare_core.tuning.mopso import dominates


def _objective_matrix(front: Sequence[dict]) -> tuple[list[str], np.ndarray]:
    require(len(front) > 0, "front", "is empty: no parameter set reached the goal")
    names = list(front[0]["objectives"])
    return names, np.array([[p["objectives"][n] for n in names] for p in front], dtype=float)


def _vector(field: str, value, names: list[str]) -> np.ndarray:
    """value (a {objective: number} mapping or a sequence in objective order) as an array."""
    if isinstance(value, Mapping):
        unknown = set(value) - set(names)
        require(not unknown, field, f"unknown objective(s) {sorted(unknown)}; use {names}")
        value = [value.get(n, 0.0) for n in names]
    try:
        items = list(value)
    except TypeError:
        raise InputError(field, f"must give one number per objective {names}") from None
    require(len(items) == len(names), field, f"must give one number per objective {names}")
    return np.array([require_finite(f"{field}[{i}]", v) for i, v in enumerate(items)])


def preference(
    names: Sequence[str],
    weights: Mapping[str, float] | Sequence[float] | np.ndarray | None = None,
    target: Mapping[str, float] | Sequence[float] | np.ndarray | None = None,
) -> tuple[np.ndarray | None, np.ndarray | None]:
    """(weights, target) checked against the objective names, as arrays (weights default to
    equal, target None unless given); InputError names what is wrong."""
    names = list(names)
    require(weights is None or target is None, "target", "give weights or target, not both")
    if target is not None:
        return None, _vector("target", target, names)
    w = np.ones(len(names)) if weights is None else _vector("weights", weights, names)
    require(bool(np.all(w >= 0) and np.any(w > 0)), "weights", "must be >= 0 and not all 0")
    return w, None


def pick_point(
    front: Sequence[dict],
    weights: Mapping[str, float] | Sequence[float] | np.ndarray | None = None,
    target: Mapping[str, float] | Sequence[float] | np.ndarray | None = None,
) -> dict:
    """The front point with the least weighted sum, or the one nearest a target.

    Objectives are first scaled to [0, 1] over the front, so weights are unitless and a target
    in mm and mm/s is measured with both axes on an equal footing.

    Args:
        front: points {"params": {...}, "objectives": {name: value}} as `TuningResult.front`.
        weights: >= 0, not all 0, one per objective ({name: weight} or in objective order;
            a mapping may omit names, meaning 0). Default: equal weights.
        target: a point in objective space ({name: value} or in objective order).

    Returns:
        The chosen element of front (give weights or target, not both).
    """
    names, F = _objective_matrix(front)
    w, goal = preference(names, weights, target)
    low, span = _scaling(F)
    scaled = (F - low) / span
    if goal is not None:
        return front[int(np.argmin(np.sum((scaled - (goal - low) / span) ** 2, axis=1)))]
    return front[int(np.argmin(scaled @ w))]


def _scaling(F: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(low, span) mapping each objective to [0, 1] over the front (a constant one to 0)."""
    low = F.min(axis=0)
    span = F.max(axis=0) - low
    span[span == 0.0] = 1.0
    return low, span


def knee_point(front: Sequence[dict]) -> dict:
    """The knee of the front: with the objectives scaled to [0, 1] over the front, the point
    furthest below the line through the two extreme points (least first, least second objective)
    (Das 1999, "On characterizing the knee of the Pareto curve"; docs/controllers.md).

    On a two-objective front scaled so, the extremes sit at (0, 1) and (1, 0), so the knee is
    also the point of least scaled sum, the equal-weights pick. A front of one point is its
    knee.
    """
    _, F = _objective_matrix(front)
    low, span = _scaling(F)
    scaled = (F - low) / span
    a = scaled[np.argmin(F[:, 0])]
    b = scaled[np.argmin(F[:, 1])]
    normal = np.array([b[1] - a[1], a[0] - b[0]])  # towards the origin's side of the line
    if not np.any(normal):
        return front[int(np.argmin(scaled.sum(axis=1)))]
    below = (scaled - a) @ normal
    return front[int(np.argmax(below))]


def compare_to_front(front: Sequence[dict], objectives: Mapping[str, float]) -> dict:
    """Where a point lies against the front: {"dominated_by": number of front points that
    dominate it, "dominates": number of front points it dominates}."""
    names, F = _objective_matrix(front)
    f = np.array([[objectives[n] for n in names]], dtype=float)
    return {
        "dominated_by": int(np.sum(dominates(F, f))),
        "dominates": int(np.sum(dominates(f, F))),
    }
