"""Runs side by side: their metrics and each one's difference from a reference run."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from hilare_core.errors import require
from hilare_core.metrics import METRIC_KEYS


def compare_metrics(runs: Mapping[str, Mapping], reference: str | None = None) -> dict:
    """The metrics of two or more runs side by side, with differences from the reference.

    Args:
        runs: run id -> its metrics (the keys of `simulate(...).metrics` or of an evaluation),
            in the order to show them.
        reference: the run the others are compared to; default the first.

    Returns `{"runs": [ids], "reference": id, "metrics": {key: {"values": [...],
    "difference": [...], "relative_difference": [...]}}}`, lists in run order. For a number,
    difference is value - reference value and relative_difference that over |reference value|
    (None where a value is missing or the reference is 0); a flag or a list (reached_goal,
    waypoint_arrival_s) has values only (differences None). Keys: METRIC_KEYS first, then any
    other key some run has, sorted.
    """
    ids = list(runs)
    require(len(ids) >= 2, "ids", f"needs at least 2 runs to compare, got {len(ids)}")
    reference = ids[0] if reference is None else reference
    require(reference in runs, "reference", f"must be one of the compared runs, got {reference!r}")
    extra = sorted({key for m in runs.values() for key in m} - set(METRIC_KEYS))
    table: dict[str, dict] = {}
    for key in (*METRIC_KEYS, *extra):
        values: list = [runs[i].get(key) for i in ids]
        base: Any = runs[reference].get(key)
        difference: list | None = None
        relative: list | None = None
        if _is_number(base) and any(_is_number(v) for v in values):
            difference = [v - base if _is_number(v) else None for v in values]
            relative = [None if d is None or base == 0 else d / abs(base) for d in difference]
        table[key] = {"values": values, "difference": difference, "relative_difference": relative}
    return {"runs": ids, "reference": reference, "metrics": table}


def relative_difference(a: Mapping, b: Mapping) -> dict[str, float]:
    """|a - b| / max(|a|, |b|) per metric both have as numbers (0 where both are 0); a flag
    counts 0 when equal and 1 when not, a list (waypoint_arrival_s) its largest element's
    difference, inf if the lengths differ. For agreement figures (e.g. evaluate vs simulate)."""
    out = {}
    for key in a.keys() & b.keys():
        x, y = a[key], b[key]
        if x is None or y is None:
            continue
        if isinstance(x, list):
            if len(x) != len(y):
                out[key] = math.inf
                continue
            out[key] = max((_relative(p, q) for p, q in zip(x, y, strict=True)), default=0.0)
        else:
            out[key] = _relative(float(x), float(y))
    return out


def _is_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _relative(x: float, y: float) -> float:
    scale = max(abs(x), abs(y))
    return abs(x - y) / scale if scale > 0 else 0.0
