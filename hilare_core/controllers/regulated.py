"""Regulated pure pursuit (Macenski, Singh, Martín, Ginés, Autonomous Robots 2023; Nav2's
nav2_regulated_pure_pursuit_controller): pure pursuit with a look-ahead proportional to the
speed and a linear velocity regulated down where the arc is tight and near the goal."""

from __future__ import annotations

import math

from hilare_core.controller import robot_frame
from hilare_core.controllers.jit import law_jit
from hilare_core.controllers.lookahead import arc_curvature, lookahead_point


@law_jit
def adaptive_lookahead(
    v_mm_s: float, lookahead_time_s: float, min_lookahead_mm: float, max_lookahead_mm: float
) -> float:
    """L = clamp(|v|·t_L, L_min, L_max) [mm] (Nav2 `use_velocity_scaled_lookahead_dist`)."""
    return min(max(abs(v_mm_s) * lookahead_time_s, min_lookahead_mm), max_lookahead_mm)


@law_jit
def curvature_regulation(v_mm_s: float, curvature: float, min_radius_mm: float) -> float:
    """v·r / r_min when the arc radius r = 1/|κ| is below r_min, else v [mm/s] (Nav2
    `curvatureConstraint`, `regulated_linear_scaling_min_radius`); r < r_min is |κ|·r_min > 1."""
    scale = abs(curvature) * min_radius_mm
    if scale > 1.0:
        return v_mm_s / scale
    return v_mm_s


@law_jit
def approach_regulation(
    v_mm_s: float, remaining_mm: float, approach_dist_mm: float, min_approach_mm_s: float
) -> float:
    """min(v, max(v·d / d_a, v_approach_min)) with d the path length left [mm] and d_a the
    approach distance (Nav2 `approachVelocityConstraint`); v itself when d >= d_a."""
    if remaining_mm >= approach_dist_mm:
        return v_mm_s
    return min(v_mm_s, max(v_mm_s * remaining_mm / approach_dist_mm, min_approach_mm_s))


@law_jit
def remaining_path_mm(x_mm, y_mm, waypoints, k, seg_len, enough_mm):
    """Path length [mm] from the robot over waypoint k to the goal, or a value >= enough_mm
    once it is known to reach that (the segments are summed from the goal back only so far)."""
    tail = 0.0
    j = waypoints.shape[0] - 1
    while j > k and tail < enough_mm:
        tail += seg_len[j]
        j -= 1
    if tail >= enough_mm:
        return tail
    dx = waypoints[k, 0] - x_mm
    dy = waypoints[k, 1] - y_mm
    return tail + math.sqrt(dx * dx + dy * dy)


@law_jit
def regulated_pure_pursuit(
    x_mm, y_mm, cos_theta, sin_theta, waypoints, k, seg_ux, seg_uy, seg_len, v_r, v_prev, law
):
    """Control velocities (v_c [mm/s], ω_c = v_c·κ [rad/s]) of regulated pure pursuit.

    law: the law row, law[1:8] = [t_L [s], L_min [mm], L_max [mm], r_min [mm], v_reg_min
    [mm/s], d_a [mm], v_approach_min [mm/s]]; v_prev is the last command (the speed the
    look-ahead scales with). v_c = approach(max(curvature(v_r), v_reg_min)) as in Nav2's
    `applyConstraints`.
    """
    lookahead = adaptive_lookahead(v_prev, law[1], law[2], law[3])
    gx, gy = lookahead_point(x_mm, y_mm, waypoints, k, seg_ux, seg_uy, seg_len, lookahead)
    x_g, y_g = robot_frame(x_mm, y_mm, cos_theta, sin_theta, gx, gy)
    curvature = arc_curvature(x_g, y_g)
    v = max(curvature_regulation(v_r, curvature, law[4]), law[5])
    remaining = remaining_path_mm(x_mm, y_mm, waypoints, k, seg_len, law[6])
    v = approach_regulation(v, remaining, law[6], law[7])
    return v, v * curvature
