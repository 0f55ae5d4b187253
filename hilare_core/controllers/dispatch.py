"""The control law chosen by a law row [id, parameters...] inside the numba kernel."""

from __future__ import annotations

from numba import njit

from hilare_core.controllers.pure_pursuit import pure_pursuit
from hilare_core.controllers.regulated import regulated_pure_pursuit
from hilare_core.controllers.turn_then_go import turn_then_go

KANAYAMA_ID = 0
PURE_PURSUIT_ID = 1
REGULATED_PURE_PURSUIT_ID = 2
TURN_THEN_GO_ID = 3


@njit(cache=True)
def path_law(
    law, x_mm, y_mm, cos_theta, sin_theta, cos_e, sin_e, waypoints, k, seg_ux, seg_uy, seg_len,
    v_r, v_prev,
):  # fmt: skip
    """(v_c [mm/s], ω_c [rad/s]) of the law law[0] (not Kanayama, which the kernel calls
    directly) with parameters law[1:]; (cos θ_e, sin θ_e) towards waypoint k are Eq. (6)'s."""
    law_id = int(law[0])
    if law_id == PURE_PURSUIT_ID:
        return pure_pursuit(
            x_mm, y_mm, cos_theta, sin_theta, waypoints, k, seg_ux, seg_uy, seg_len, v_r, law[1]
        )
    if law_id == REGULATED_PURE_PURSUIT_ID:
        return regulated_pure_pursuit(
            x_mm, y_mm, cos_theta, sin_theta, waypoints, k, seg_ux, seg_uy, seg_len, v_r, v_prev,
            law[1:],
        )  # fmt: skip
    return turn_then_go(cos_e, sin_e, v_r, law[1], law[2], law[3])
