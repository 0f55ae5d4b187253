"""Pure pursuit: constant speed v_r along the arc to the look-ahead point (Coulter 1992)."""

from __future__ import annotations

from hilare_core.controller import robot_frame
from hilare_core.controllers.jit import law_jit
from hilare_core.controllers.lookahead import arc_curvature, lookahead_point


@law_jit
def pure_pursuit(
    x_mm, y_mm, cos_theta, sin_theta, waypoints, k, seg_ux, seg_uy, seg_len, v_r, lookahead_mm
):
    """Control velocities (v_c = v_r [mm/s], ω_c = v_r·κ [rad/s]), κ the curvature of the arc to
    the look-ahead point L = lookahead_mm ahead (Coulter 1992; the point in the robot frame by
    Eq. (5))."""
    gx, gy = lookahead_point(x_mm, y_mm, waypoints, k, seg_ux, seg_uy, seg_len, lookahead_mm)
    x_g, y_g = robot_frame(x_mm, y_mm, cos_theta, sin_theta, gx, gy)
    return v_r, v_r * arc_curvature(x_g, y_g)
