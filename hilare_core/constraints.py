"""Input constraints on the control velocities, Eq. (9)-(24).

User limits (Eq. 9-16) clamp v and |ω|; the motor limit a (Eq. 17-22) then scales v and ω
together, keeping the curvature (Eq. 23-24, with Eq. 23's printed "- v_max" read as "- v_im",
see docs/architecture.md).
"""

from __future__ import annotations

from numba import njit


@njit(cache=True)
def alpha(m: float, n: float) -> float:
    """Condition parameter α(m, n): 0 if m <= n, else 1; Eq. (11)."""
    return 0.0 if m <= n else 1.0


@njit(cache=True)
def gamma(omega: float) -> float:
    """Sign parameter γ(ω): -1 if ω < 0, else 1; Eq. (14)."""
    return -1.0 if omega < 0.0 else 1.0


@njit(cache=True)
def limit_linear(v_c: float, v_min: float, v_max: float) -> float:
    """v_im: v_c held within [v_min, v_max]; Eq. (9), (10) combined as Eq. (15).

    Eq. (15)'s α-form adds and subtracts the limits; selecting the branch α picks gives the same
    value without that rounding.
    """
    if alpha(v_max, v_c) == 0.0:  # Eq. (9): v_c >= v_max
        return v_max
    if alpha(v_c, v_min) == 0.0:  # Eq. (10): v_c <= v_min
        return v_min
    return v_c


@njit(cache=True)
def limit_angular(omega_c: float, omega_min: float, omega_max: float) -> float:
    """ω_im: |ω_c| held within [ω_min, ω_max], sign kept; Eq. (12), (13) combined as Eq. (16)."""
    magnitude = abs(omega_c)
    if alpha(omega_max, magnitude) == 0.0:  # Eq. (12)
        magnitude = omega_max
    elif alpha(magnitude, omega_min) == 0.0:  # Eq. (13)
        magnitude = omega_min
    return gamma(omega_c) * magnitude


@njit(cache=True)
def limit_motor(
    v_im: float, omega_im: float, track_width_mm: float, a_mm_s: float
) -> tuple[float, float]:
    """(v_i, ω_i) scaled so that |v_i| + |w_T·ω_i/2| <= a; Eq. (22)-(24).

    When the sum exceeds a, both are multiplied by a / (|v_im| + |w_T·ω_im/2|) (see
    docs/architecture.md).
    |v_im| generalises Eq. (22) to reverse motion (v_min < 0); for v_im >= 0 it is the paper's.
    """
    demand = abs(v_im) + abs(track_width_mm * omega_im / 2.0)
    if alpha(demand, a_mm_s) == 0.0:
        return v_im, omega_im
    scale = a_mm_s / demand
    return v_im * scale, omega_im * scale
