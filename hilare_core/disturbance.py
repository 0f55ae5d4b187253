"""Disturbance profiles: what makes a run differ from the ideal model (docs/experiment.md).

The robot still localises itself by Eq. (31) from its commanded step counts; a profile sets how
the true motion departs from that estimate (start pose, wheel geometry, slip, lost steps) and how
an overhead camera measures it. `ideal` (every field 0) is the model of the paper's simulation;
`experiment` is calibrated to the paper's Table 3 (`benchmarks/calibrate_experiment.py`).
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, fields
from pathlib import Path

import numpy as np

from hilare_core.errors import InputError, require, require_finite

MAX_RELATIVE_SIGMA = 0.1  # wheel diameter and track: 10 σ before a wheel would vanish
MAX_SLIP_SIGMA = 0.5  # the uniform slip factor 1 ± √3·σ stays > 0
MAX_SEED = 2**63 - 1


@dataclass(frozen=True)
class DisturbanceProfile:
    """The error sources of one run, each drawn from the run's seed.

    Attributes:
        start_position_sigma_mm: standard deviation of the true start x and of the true start y
            around the nominal start the robot believes [mm].
        start_heading_sigma_rad: standard deviation of the true start heading [rad].
        wheel_diameter_sigma: relative standard deviation of each wheel's true diameter, drawn
            per wheel per run (systematic within the run).
        track_width_sigma: relative standard deviation of the true track width, per run.
        slip_sigma: relative standard deviation of each step's travel: the wheel rim moves
            (1 + ε) steps, ε uniform on [-√3·σ, √3·σ].
        step_loss_probability: probability that a commanded step does not move the wheel when
            the wheel turns at the motor's maximum rate; at a lower commanded rate ω it is
            scaled by |ω| / motor_max_rad_s (a stepper loses steps as its torque falls with
            speed).
        camera_rate_hz: rate of the overhead camera that measures the metrics [Hz]; 0 measures
            the true pose exactly at every tick.
        camera_noise_mm: standard deviation of the camera's x and y measurement noise [mm].
    """

    start_position_sigma_mm: float = 0.0
    start_heading_sigma_rad: float = 0.0
    wheel_diameter_sigma: float = 0.0
    track_width_sigma: float = 0.0
    slip_sigma: float = 0.0
    step_loss_probability: float = 0.0
    camera_rate_hz: float = 0.0
    camera_noise_mm: float = 0.0

    def __post_init__(self) -> None:
        for name, value in asdict(self).items():
            number = require_finite(name, value)
            require(number >= 0, name, f"must be >= 0, got {value!r}")
            object.__setattr__(self, name, number)
        for name in ("wheel_diameter_sigma", "track_width_sigma"):
            value = getattr(self, name)
            require(
                value <= MAX_RELATIVE_SIGMA,
                name,
                f"must be <= {MAX_RELATIVE_SIGMA} (relative), got {value!r}",
            )
        require(
            self.slip_sigma <= MAX_SLIP_SIGMA,
            "slip_sigma",
            f"must be <= {MAX_SLIP_SIGMA} (relative), got {self.slip_sigma!r}",
        )
        require(
            self.step_loss_probability <= 1.0,
            "step_loss_probability",
            f"must be in [0, 1], got {self.step_loss_probability!r}",
        )

    def as_array(self) -> np.ndarray:
        """The fields in declaration order, as the kernel takes them."""
        return np.array([getattr(self, name) for name in DISTURBANCE_FIELDS], dtype=np.float64)

    @property
    def is_ideal(self) -> bool:
        """True when every field is 0: the run is the ideal model's."""
        return not any(self.as_array())


DISTURBANCE_FIELDS = tuple(f.name for f in fields(DisturbanceProfile))
# What each run's seed draws, in the kernel's order: the true start pose and wheel geometry.
DRAWN_FIELDS = (
    "true_start_x_mm",
    "true_start_y_mm",
    "true_start_theta_rad",
    "wheel_diameter_right_mm",
    "wheel_diameter_left_mm",
    "track_width_mm",
)

PROFILES: dict[str, DisturbanceProfile] = {
    "ideal": DisturbanceProfile(),
    # Fitted to Table 3 by benchmarks/calibrate_experiment.py; the bounds each value keeps
    # within are in docs/experiment.md.
    "experiment": DisturbanceProfile(
        start_position_sigma_mm=2.0,
        start_heading_sigma_rad=0.026,
        wheel_diameter_sigma=0.001,
        track_width_sigma=0.005,
        slip_sigma=0.03,
        step_loss_probability=0.002,
        camera_rate_hz=25.0,
        camera_noise_mm=0.035,
    ),
}


def disturbance_from_mapping(data, field: str = "disturbance") -> DisturbanceProfile:
    """A profile from {field: value}; missing fields are 0, unknown ones are an InputError."""
    require(isinstance(data, dict), field, "must be an object {field: value}")
    for name in data:
        require(
            name in DISTURBANCE_FIELDS,
            f"{field}.{name}",
            f"unknown field; valid fields: {', '.join(DISTURBANCE_FIELDS)}",
        )
    try:
        return DisturbanceProfile(**data)
    except InputError as exc:
        raise InputError(f"{field}.{exc.field}", exc.rule) from None


def get_disturbance(spec, field: str = "disturbance") -> DisturbanceProfile:
    """A profile from a name of PROFILES, a JSON file of its fields, a mapping, or a profile.

    None is `ideal`.
    """
    if spec is None:
        return PROFILES["ideal"]
    if isinstance(spec, DisturbanceProfile):
        return spec
    if isinstance(spec, dict):
        return disturbance_from_mapping(spec, field)
    require(isinstance(spec, str), field, "must be a profile name, a file or an object")
    if spec in PROFILES:
        return PROFILES[spec]
    path = Path(spec)
    require(
        path.suffix == ".json" or path.is_file(),
        field,
        f"unknown profile {spec!r}; profiles: {', '.join(PROFILES)}, or a JSON file",
    )
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise InputError(field, f"cannot read {spec} ({exc.__class__.__name__})") from None
    except json.JSONDecodeError as exc:
        raise InputError(field, f"{spec} is not valid JSON ({exc.msg})") from None
    return disturbance_from_mapping(data, field)


def validate_seed(seed, field: str = "seed") -> int:
    """A seed as an int in [0, 2^63 - 1]."""
    require(
        isinstance(seed, (int, np.integer)) and not isinstance(seed, bool),
        field,
        f"must be an integer, got {seed!r}",
    )
    require(0 <= seed <= MAX_SEED, field, f"must be in [0, 2^63 - 1], got {seed}")
    return int(seed)


def run_seeds(seed: int, n_runs: int) -> list[int]:
    """The seeds of Monte Carlo runs 0..n-1 from one seed: run i's is the first 63 bits of
    numpy's SeedSequence(seed, spawn_key=(i,)), so it does not depend on n."""
    seed = validate_seed(seed)
    return [
        int(np.random.SeedSequence(seed, spawn_key=(i,)).generate_state(1, np.uint64)[0] >> 1)
        for i in range(n_runs)
    ]
