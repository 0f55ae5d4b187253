"""Turn then go: rotate on the spot towards the waypoint, then drive at v_r correcting the
heading — the plain way to drive a stepper robot along a polyline."""

from __future__ import annotations

import math

from numba import njit


@njit(cache=True)
def turn_then_go(
    cos_theta_e: float,
    sin_theta_e: float,
    v_r: float,
    tolerance_rad: float,
    turn_gain: float,
    heading_gain: float,
) -> tuple[float, float]:
    """Control velocities (v_c [mm/s], ω_c [rad/s]) from the heading error θ_e of Eq. (6).

    |θ_e| > tolerance: (0, k_turn·θ_e), a turn on the spot; else (v_r, k_head·θ_e).
    """
    theta_e = math.atan2(sin_theta_e, cos_theta_e)
    if abs(theta_e) > tolerance_rad:
        return 0.0, turn_gain * theta_e
    return v_r, heading_gain * theta_e
