"""The Pareto front as a PNG, like the paper's Fig. 6 (matplotlib, the optional `plot` extra,
imported only when a plot is drawn)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

_LABELS = {
    "avg_cross_track_error_mm": "average cross-track error [mm]",
    "avg_linear_velocity_error_mm_s": "average linear velocity error [mm/s]",
    "avg_command_velocity_error_mm_s": "average command velocity error [mm/s]",
}


def plot_front(
    path: str | Path,
    front: Sequence[dict],
    *,
    reference: dict | None = None,
    reference_label: str = "(A) paper's parameter set",
    picked: dict | None = None,
    title: str = "",
) -> None:
    """Write the front (the non-empty `TuningResult.front`) to a PNG at path.

    Args:
        reference: a point to mark (e.g. `evaluate_params(paths, ControllerParams())`, the
            paper's set, marked (A) as in Fig. 6); None marks nothing.
        picked: the chosen front point, ringed.
    """
    from matplotlib.figure import Figure

    names = list(front[0]["objectives"])
    fig = Figure(figsize=(7.0, 5.0), dpi=120, layout="constrained")
    ax = fig.add_subplot()
    xs = [p["objectives"][names[0]] for p in front]
    ys = [p["objectives"][names[1]] for p in front]
    ax.plot(xs, ys, "o-", ms=4, lw=0.8, color="tab:blue", label=f"Pareto front ({len(front)})")
    if reference is not None:
        x, y = (reference["objectives"][n] for n in names)
        ax.plot([x], [y], "s", ms=8, color="tab:red", label=reference_label)
        ax.annotate("(A)", (x, y), textcoords="offset points", xytext=(6, 6), color="tab:red")
    if picked is not None:
        x, y = (picked["objectives"][n] for n in names)
        ax.plot([x], [y], "o", ms=12, mfc="none", mec="tab:green", mew=2, label="picked")
    ax.set_xlabel(_LABELS.get(names[0], names[0]))
    ax.set_ylabel(_LABELS.get(names[1], names[1]))
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend()
    fig.savefig(path)
