"""The panels' uPlot charts: data that uPlot can always draw, labelled axes, and y ranges whose
ticks read well (no clipped top label, no two ticks both "0")."""

from __future__ import annotations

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


def scales(min_span: float) -> dict:
    """uPlot scales: a numeric x axis; a y axis from 0 (lower only for negative values) to 10 %
    above the highest value, and at least to `min_span`, so that a tiny or empty range does not
    label several ticks with the same rounded number. A fixed uPlot range config (soft limits),
    so the chart is never rebuilt for a new range (a rebuild loses its x scale)."""
    return {
        "x": {"time": False},
        "y": {
            "range": {
                "min": {"pad": 0.0, "soft": 0.0, "mode": 1},
                "max": {"pad": 0.1, "soft": min_span, "mode": 1},
            }
        },
    }


def axes(x_label: str, y_label: str) -> tuple[viser.uplot.Axis, viser.uplot.Axis]:
    """The x and y axes with their labels (units in brackets)."""
    return (viser.uplot.Axis(label=x_label), viser.uplot.Axis(label=y_label, size=56))
