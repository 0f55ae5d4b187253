"""Turn then go: drive to each corner, rotate on the spot towards the next waypoint, then drive
at v_r correcting the heading — the plain way to drive a stepper robot along a polyline.

Its waypoint switch differs from the others' (documented in docs/controllers.md): the reference
moves on within switch_dist_mm of an intermediate waypoint (Eq. 8 with that distance), so the
robot turns at the corner; the goal still counts as reached within d_T.
"""

from __future__ import annotations

import math

from hilare_core.controllers.jit import law_jit


@law_jit
def turn_then_go(
    cos_theta_e: float,
    sin_theta_e: float,
    v_r: float,
    cos_tolerance: float,
    turn_gain: float,
    heading_gain: float,
) -> tuple[float, float]:
    """Control velocities (v_c [mm/s], ω_c [rad/s]) from the heading error θ_e of Eq. (6).

    |θ_e| > tolerance, i.e. cos θ_e < cos(tolerance): (0, k_turn·θ_e), a turn on the spot;
    else (v_r, k_head·sin θ_e), sin θ_e within a few per cent of θ_e under the tolerance.
    """
    if cos_theta_e < cos_tolerance:
        return 0.0, turn_gain * math.atan2(sin_theta_e, cos_theta_e)
    return v_r, heading_gain * sin_theta_e
