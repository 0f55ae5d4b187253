"""A comparison as a PNG like the paper's Figs. 10-12: the trails over the path, the cross-track
error and the measured linear velocity against time, one colour per controller (matplotlib,
the optional `plot` extra, imported only when a plot is drawn)."""

from __future__ import annotations

from pathlib import Path

from hilare_core.controller_comparison import ComparisonResult

_COLOURS = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown")


def plot_comparison(path: str | Path, result: ComparisonResult, *, title: str = "") -> None:
    """Write the recorded run of each row of a (non-empty) comparison to a PNG at path."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(12.0, 5.5), dpi=110, layout="constrained")
    grid = fig.add_gridspec(2, 2, width_ratios=(1.0, 1.3))
    trails = fig.add_subplot(grid[:, 0])
    cte = fig.add_subplot(grid[0, 1])
    speed = fig.add_subplot(grid[1, 1], sharex=cte)
    trails.plot(*result.rows[0].run.waypoints.T, "o--", color="0.55", ms=3, lw=1, label="waypoints")
    for row, colour in zip(result.rows, _COLOURS * len(result.rows), strict=False):
        run = row.run
        t = run.column("t_s")
        trails.plot(
            run.column("x_mm"), run.column("y_mm"), color=colour, lw=1.2, label=row.controller
        )
        cte.plot(t, run.column("cross_track_error_mm"), color=colour, lw=0.8)
        speed.plot(t, run.measured_velocity_mm_s(), color=colour, lw=0.8)
    first = result.rows[0].run
    speed.axhline(first.params.v_r_mm_s, color="0.4", lw=0.8, ls=":", label="v_r")
    trails.set_aspect("equal", adjustable="datalim")
    trails.set_xlabel("x [mm]")
    trails.set_ylabel("y [mm]")
    trails.legend(fontsize="small")
    trails.grid(True, alpha=0.3)
    cte.set_ylabel("cross-track error [mm]")
    cte.grid(True, alpha=0.3)
    speed.set_ylabel(f"linear velocity [mm/s]\n(over {first.velocity_window_s:g} s)")
    speed.set_xlabel("time [s]")
    speed.set_ylim(0.0, 1.5 * max(r.run.params.v_r_mm_s for r in result.rows))
    speed.legend(fontsize="small", loc="lower right")
    speed.grid(True, alpha=0.3)
    fig.suptitle(title)
    fig.savefig(path)
