"""The tracking controller: posture error Eq. (5)-(6), Kanayama law Eq. (7), switch Eq. (8)."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
from numba import njit

from hilare_core.errors import require, require_finite, require_within

# Physically meaningful ranges (README, "Parameters"): gains up to 20 x Table 2's search range
# (0-5), beyond which every command saturates at a 1 mm error; speeds up to 10 m/s and turn
# rates up to 100 rad/s, far past any stepper-driven lab robot (the e-puck: 130 mm/s); d_T up
# to 10 m, a platform's size.
CONTROLLER_RANGES: dict[str, tuple[float, float]] = {
    "k1": (0.0, 100.0),
    "k2": (0.0, 100.0),
    "k3": (0.0, 100.0),
    "v_r_mm_s": (0.0, 10_000.0),
    "omega_r_rad_s": (-100.0, 100.0),
    "v_min_mm_s": (-10_000.0, 10_000.0),
    "v_max_mm_s": (-10_000.0, 10_000.0),
    "omega_min_rad_s": (0.0, 100.0),
    "omega_max_rad_s": (0.0, 100.0),
    "d_t_mm": (0.0, 10_000.0),
}


@dataclass(frozen=True)
class ControllerParams:
    """Gains, reference velocities and user limits; defaults are the paper's optimized set.

    Attributes:
        k1: gain on the along-track error x_e [1/s].
        k2: gain on v_r · y_e [1/mm²].
        k3: gain on v_r · sin θ_e [1/mm].
        v_r_mm_s: reference linear velocity v_r [mm/s], > 0.
        omega_r_rad_s: reference angular velocity ω_r [rad/s].
        v_min_mm_s, v_max_mm_s: user limits on the linear velocity [mm/s].
        omega_min_rad_s, omega_max_rad_s: user limits on |ω| [rad/s].
        d_t_mm: transition distance d_T of the waypoint switch [mm].
    """

    k1: float = 0.0247
    k2: float = 2.9671
    k3: float = 0.552
    v_r_mm_s: float = 40.0
    omega_r_rad_s: float = 0.0
    v_min_mm_s: float = 0.0
    v_max_mm_s: float = 41.0
    omega_min_rad_s: float = 0.0
    omega_max_rad_s: float = 0.747
    d_t_mm: float = 27.0

    def __post_init__(self) -> None:
        for name, value in asdict(self).items():
            object.__setattr__(self, name, require_finite(name, value))
        for name in ("k1", "k2", "k3", "omega_min_rad_s", "omega_max_rad_s"):
            value = getattr(self, name)
            require(value >= 0, name, f"must be >= 0, got {value}")
        require(self.v_r_mm_s > 0, "v_r_mm_s", f"must be > 0, got {self.v_r_mm_s}")
        require(self.d_t_mm > 0, "d_t_mm", f"must be > 0, got {self.d_t_mm}")
        # Before the v_min <= v_max check, so that a bad v_max is blamed on v_max itself.
        require(
            self.v_max_mm_s > 0,
            "v_max_mm_s",
            f"must be > 0 (the robot drives forward), got {self.v_max_mm_s}",
        )
        require(
            self.v_min_mm_s <= self.v_max_mm_s,
            "v_min_mm_s",
            f"must be <= v_max_mm_s ({self.v_max_mm_s}), got {self.v_min_mm_s}",
        )
        require(
            self.omega_min_rad_s <= self.omega_max_rad_s,
            "omega_min_rad_s",
            f"must be <= omega_max_rad_s ({self.omega_max_rad_s}), got {self.omega_min_rad_s}",
        )
        require_within(CONTROLLER_RANGES, self)

    def as_array(self) -> np.ndarray:
        """The fields in declaration order, as the kernel takes them."""
        return np.array([getattr(self, name) for name in CONTROLLER_FIELDS], dtype=np.float64)


CONTROLLER_FIELDS = tuple(ControllerParams.__dataclass_fields__)


@njit(cache=True)
def robot_frame(
    x_mm: float, y_mm: float, cos_theta: float, sin_theta: float, x_p_mm: float, y_p_mm: float
) -> tuple[float, float]:
    """(x_e, y_e) [mm]: the point p in the frame of the robot at (x, y) heading θ; Eq. (5)."""
    dx = x_p_mm - x_mm
    dy = y_p_mm - y_mm
    return cos_theta * dx + sin_theta * dy, -sin_theta * dx + cos_theta * dy


@njit(cache=True)
def posture_error(
    x_mm: float, y_mm: float, cos_theta: float, sin_theta: float, x_wk_mm: float, y_wk_mm: float
) -> tuple[float, float, float, float]:
    """(x_e, y_e, cos θ_e, sin θ_e) of waypoint k in the robot frame; Eq. (5) and (6).

    θ_e = θ_wk - θ with θ_wk the bearing of the waypoint (Eq. 6) enters Eq. (7) only through its
    cosine and sine, which are x_e / d and y_e / d (d the distance to the waypoint), so no angle
    is computed; θ_e = atan2(sin θ_e, cos θ_e) lies in [-π, π]. d must be > 0 (Eq. 8 switches
    the waypoint before the robot reaches it).
    """
    x_e, y_e = robot_frame(x_mm, y_mm, cos_theta, sin_theta, x_wk_mm, y_wk_mm)
    dx = x_wk_mm - x_mm
    dy = y_wk_mm - y_mm
    distance = math.sqrt(dx * dx + dy * dy)
    return x_e, y_e, x_e / distance, y_e / distance


@njit(cache=True)
def kanayama(
    x_e: float,
    y_e: float,
    cos_theta_e: float,
    sin_theta_e: float,
    v_r: float,
    omega_r: float,
    k1: float,
    k2: float,
    k3: float,
) -> tuple[float, float]:
    """Control velocities (v_c [mm/s], ω_c [rad/s]) of the Kanayama law; Eq. (7)."""
    v_c = v_r * cos_theta_e + k1 * x_e
    omega_c = omega_r + k2 * v_r * y_e + k3 * v_r * sin_theta_e
    return v_c, omega_c


@njit(cache=True)
def within_transition(
    x_mm: float, y_mm: float, x_wk_mm: float, y_wk_mm: float, d_t_mm: float
) -> bool:
    """True when waypoint k is within the transition circle, so the reference moves on; Eq. (8).

    sqrt(x_e² + y_e²) is the robot-to-waypoint distance whatever the heading; compared squared.
    """
    dx = x_wk_mm - x_mm
    dy = y_wk_mm - y_mm
    return dx * dx + dy * dy <= d_t_mm * d_t_mm
