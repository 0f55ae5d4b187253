"""The robot: e-puck dimensions (Table 1) and the wheel/body kinematics, Eq. (3) and Eq. (4)."""

from __future__ import annotations

from dataclasses import asdict, dataclass

from numba import njit

from hilare_core.errors import require, require_finite, require_within

# Physically meaningful ranges (README, "Parameters"): from a 1 mm toy to a 10 m vehicle; a
# tick of 10 µs to 1 s (finer ticks multiply a run's log rows, coarser ones lose the steps).
ROBOT_RANGES: dict[str, tuple[float, float]] = {
    "track_width_mm": (1.0, 10_000.0),
    "wheel_diameter_mm": (1.0, 10_000.0),
    "step_size_mm": (1e-4, 100.0),
    "dt_s": (1e-5, 1.0),
    "control_period_s": (1e-5, 10.0),
}

# The e-puck's body radius [mm]: what the planner keeps off obstacles and the scene draws.
EPUCK_RADIUS_MM = 37.0


@dataclass(frozen=True)
class RobotSpec:
    """A stepper-driven differential-drive robot; defaults are the e-puck of Table 1.

    Attributes:
        track_width_mm: wheel track w_T [mm].
        wheel_diameter_mm: wheel diameter d_w [mm].
        step_size_mm: distance one motor step moves the wheel rim [mm].
        motor_max_rad_s: maximum wheel angular velocity ω_1max = ω_2max [rad/s].
        dt_s: step-generator and posture-update period Δt [s].
        control_period_s: control cycle T_lag [s]; a whole multiple of dt_s.
    """

    track_width_mm: float = 54.0
    wheel_diameter_mm: float = 40.0
    step_size_mm: float = 0.13
    motor_max_rad_s: float = 3.25
    dt_s: float = 0.001
    control_period_s: float = 0.005

    def __post_init__(self) -> None:
        for name, value in asdict(self).items():
            number = require_finite(name, value)
            require(number > 0, name, f"must be > 0, got {value!r}")
            object.__setattr__(self, name, number)
        require_within(ROBOT_RANGES, self)
        require(
            self.dt_s <= self.control_period_s,
            "dt_s",
            f"must be <= control_period_s ({self.control_period_s}), got {self.dt_s}",
        )
        ratio = self.control_period_s / self.dt_s
        require(
            abs(ratio - round(ratio)) < 1e-9,
            "control_period_s",
            f"must be a whole multiple of dt_s ({self.dt_s}), got {self.control_period_s}",
        )
        limit = self.step_angle_rad / self.dt_s
        require(
            self.motor_max_rad_s <= limit * (1 + 1e-12),
            "motor_max_rad_s",
            f"must be <= step angle / dt_s = {limit:.6g} rad/s (at most one step per tick), "
            f"got {self.motor_max_rad_s}",
        )

    @property
    def wheel_radius_mm(self) -> float:
        return self.wheel_diameter_mm / 2.0

    @property
    def step_angle_rad(self) -> float:
        """β: the wheel angle of one motor step [rad]."""
        return self.step_size_mm / self.wheel_radius_mm

    @property
    def control_every_ticks(self) -> int:
        """Number of Δt ticks in one control cycle T_lag."""
        return int(round(self.control_period_s / self.dt_s))

    @property
    def max_linear_mm_s(self) -> float:
        """a: the largest linear velocity the motors allow [mm/s]; Eq. (17)."""
        return motor_limit_mm_s(self.wheel_diameter_mm, self.motor_max_rad_s)


ROBOT_FIELDS = tuple(RobotSpec.__dataclass_fields__)


@njit(cache=True)
def motor_limit_mm_s(wheel_diameter_mm: float, motor_max_rad_s: float) -> float:
    """a = d_w · ω_max / 2 [mm/s]; Eq. (17)."""
    return wheel_diameter_mm * motor_max_rad_s / 2.0


@njit(cache=True)
def body_velocity(
    omega_right_rad_s: float,
    omega_left_rad_s: float,
    track_width_mm: float,
    wheel_diameter_mm: float,
) -> tuple[float, float]:
    """(v [mm/s], ω [rad/s]) of the body from the wheel rates (right, left); Eq. (3)."""
    v = wheel_diameter_mm / 4.0 * (omega_right_rad_s + omega_left_rad_s)
    omega = wheel_diameter_mm / (2.0 * track_width_mm) * (omega_right_rad_s - omega_left_rad_s)
    return v, omega


@njit(cache=True)
def wheel_rates(
    v_mm_s: float, omega_rad_s: float, track_width_mm: float, wheel_diameter_mm: float
) -> tuple[float, float]:
    """(right, left) wheel rates [rad/s] that give body velocity (v, ω); Eq. (4)."""
    right = (2.0 * v_mm_s + track_width_mm * omega_rad_s) / wheel_diameter_mm
    left = (2.0 * v_mm_s - track_width_mm * omega_rad_s) / wheel_diameter_mm
    return right, left
