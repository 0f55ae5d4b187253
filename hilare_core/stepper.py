"""The 1 kHz stepper step generator, Eq. (25)-(30)."""

from __future__ import annotations

from numba import njit


@njit(cache=True)
def step_wheel(
    unmoved_rad: float, omega_wheel_rad_s: float, dt_s: float, beta_rad: float
) -> tuple[float, int]:
    """One tick of one wheel: (new unmoved angle [rad], step -1/0/+1); Eq. (26)-(29).

    The wheel's share of the tick, ω·Δt (Eq. 26 spread over the Δt ticks of T_lag), is added to
    the unmoved angle (Eq. 27); a step fires at +β, or a reverse step at -β (Eq. 28), and is
    subtracted (Eq. 29). At most one step per tick, whose period Δt = c / f is the timer's
    (Eq. 25).
    """
    unmoved = unmoved_rad + omega_wheel_rad_s * dt_s
    if unmoved >= beta_rad:
        return unmoved - beta_rad, 1
    if unmoved <= -beta_rad:
        return unmoved + beta_rad, -1
    return unmoved, 0


@njit(cache=True)
def stepped_rate(step: int, dt_s: float, beta_rad: float) -> float:
    """Actual wheel rate of a tick from its trigger: T·β / Δt [rad/s]; Eq. (30)."""
    return step * beta_rad / dt_s
