"""The panels' uPlot charts: data that uPlot can always draw, labelled axes, and y ranges whose
ticks read well (no clipped top label, no two ticks both "0")."""

from __future__ import annotations

import math

import numpy as np
import viser
import viser.uplot

# [top, right, bottom, left] [px]: room above the top tick's label (viser's default is 0).
CHART_PADDING = (12, 24, 0, 0)
CHART_COMMON: dict = dict(legend={"show": False}, padding=CHART_PADDING)


def plot_data(x: np.ndarray, *ys: np.ndarray) -> tuple[np.ndarray, ...]:
    """uPlot data of at least 2 points: an empty series becomes a flat placeholder (an empty
    chart loses its x scale for good), a single point is doubled."""
    if len(x) == 0:
        return (np.array([0.0, 1.0]), *(np.zeros(2) for _ in ys))
    if len(x) == 1:
        return tuple(np.repeat(a, 2) for a in (x, *ys))
    return (x, *ys)


# Round numbers for the top of a y axis, × 10^k.
MANTISSAS = (1.0, 1.2, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0, 6.0, 8.0, 10.0)


def nice_ceil(value: float) -> float:
    """The smallest of MANTISSAS × 10^k that is >= value (> 0)."""
    exponent = math.floor(math.log10(value))
    for mantissa in MANTISSAS:
        nice = mantissa * 10.0**exponent
        if nice >= value * (1 - 1e-12):
            return nice
    raise AssertionError("unreachable")


def y_range(y: np.ndarray, min_span: float) -> tuple[float, float]:
    """(low, high) of a y axis showing every value of y: from 0 (or a round number below the
    lowest negative value) to a round number at least 5 % above the highest and at least
    min_span, so that a tiny range does not label several ticks with the same rounded number."""
    lowest = min(0.0, float(np.min(y))) if len(y) else 0.0
    highest = max(0.0, float(np.max(y))) if len(y) else 0.0
    low = 0.0 if lowest >= 0 else -nice_ceil(-lowest * 1.05)
    return low, nice_ceil(max(highest * 1.05, min_span))


def scales(y: tuple[float, float]) -> dict:
    """uPlot scales: a numeric x axis and the y axis fixed to `y`."""
    return {"x": {"time": False}, "y": {"auto": False, "range": [y[0], y[1]]}}


def axes(x_label: str, y_label: str) -> tuple[viser.uplot.Axis, viser.uplot.Axis]:
    """The x and y axes with their labels (units in brackets)."""
    return (viser.uplot.Axis(label=x_label), viser.uplot.Axis(label=y_label, size=56))
