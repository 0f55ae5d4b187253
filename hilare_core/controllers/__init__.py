"""The control laws beside Kanayama's Eq. (7): each a name, a kernel id and its own parameters
(names with units, validated ranges, Table-2-like tuning bounds). docs/controllers.md gives
their equations.

A `Controller` is a validated choice of law and parameter values; `as_array()` is the law row
the kernel takes ([id, parameters..., derived values, 0 padding], LAW_SIZE wide). The law
functions (one module per law) are compiled with `_nrt=False`: they allocate nothing, and
without numba's reference counting the path arrays cost nothing to pass (docs/controllers.md,
"In the kernel").
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from hilare_core.controllers.ids import (
    KANAYAMA_ID,
    PURE_PURSUIT_ID,
    REGULATED_PURE_PURSUIT_ID,
    TURN_THEN_GO_ID,
)
from hilare_core.errors import require, require_finite

# Table 2 of the paper: the ranges the paper tuned the Kanayama gains and user limits within.
TABLE2_BOUNDS: dict[str, tuple[float, float]] = {
    "k1": (0.0, 5.0),
    "k2": (0.0, 5.0),
    "k3": (0.0, 5.0),
    "v_max_mm_s": (40.0, 100.0),
    "omega_max_rad_s": (0.0, 0.75),
}
LIMIT_FIELDS = ("v_max_mm_s", "omega_max_rad_s")


@dataclass(frozen=True)
class Parameter:
    """One parameter of a control law.

    Attributes:
        name: its name, with the unit as suffix.
        default: the value used unless one is given.
        minimum, maximum: the valid range (minimum excluded when exclusive_minimum).
        tuning: (low, high) the tuning searches within.
        description: one line.
    """

    name: str
    default: float
    minimum: float
    maximum: float
    tuning: tuple[float, float]
    description: str
    exclusive_minimum: bool = False

    def check(self, value) -> float:
        """value as a float, or InputError(name, rule) when outside the range."""
        value = require_finite(self.name, value)
        low_ok = value > self.minimum if self.exclusive_minimum else value >= self.minimum
        bracket = "(" if self.exclusive_minimum else "["
        require(
            low_ok and value <= self.maximum,
            self.name,
            f"must be in {bracket}{self.minimum:g}, {self.maximum:g}], got {value:g}",
        )
        return value


@dataclass(frozen=True)
class ControllerSpec:
    """A control law: its name, kernel id, own parameters and the fields a tuning varies.

    Attributes:
        tuned: decision variables of `hilare tune --controller`: its own parameters plus
            ControllerParams fields (Kanayama's gains, the user limits v_max and ω_max).
        reference: what it follows.
    """

    name: str
    law_id: int
    parameters: tuple[Parameter, ...]
    tuned: tuple[str, ...]
    reference: str

    @property
    def parameter_names(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.parameters)

    def tuning_bounds(self) -> dict[str, tuple[float, float]]:
        """{tuned field: (low, high)}: the parameters' tuning ranges, Table 2 for the rest."""
        own = {p.name: p.tuning for p in self.parameters}
        return {name: own.get(name) or TABLE2_BOUNDS[name] for name in self.tuned}


CONTROLLERS: dict[str, ControllerSpec] = {
    spec.name: spec
    for spec in (
        ControllerSpec(
            "kanayama",
            KANAYAMA_ID,
            (),
            ("k1", "k2", "k3", "v_max_mm_s", "omega_max_rad_s"),
            "Kanayama et al. 1990 as the paper's Eq. (7); gains k1, k2, k3 in ControllerParams",
        ),
        ControllerSpec(
            "pure_pursuit",
            PURE_PURSUIT_ID,
            (
                Parameter(
                    "lookahead_mm",
                    40.0,
                    0.0,
                    1000.0,
                    (10.0, 150.0),
                    "look-ahead distance L to the goal point on the path [mm]",
                    True,
                ),
            ),
            ("lookahead_mm", *LIMIT_FIELDS),
            "Coulter, CMU-RI-TR-92-01 (1992)",
        ),
        ControllerSpec(
            "regulated_pure_pursuit",
            REGULATED_PURE_PURSUIT_ID,
            (
                Parameter(
                    "lookahead_time_s",
                    1.0,
                    0.0,
                    60.0,
                    (0.2, 4.0),
                    "look-ahead = speed × this time, within the two bounds below [s]",
                ),
                Parameter(
                    "min_lookahead_mm",
                    30.0,
                    0.0,
                    1000.0,
                    (10.0, 100.0),
                    "least look-ahead distance [mm]",
                    True,
                ),
                Parameter(
                    "max_lookahead_mm",
                    90.0,
                    0.0,
                    1000.0,
                    (30.0, 200.0),
                    "largest look-ahead distance [mm]",
                    True,
                ),
                Parameter(
                    "min_radius_mm",
                    100.0,
                    0.0,
                    10000.0,
                    (0.0, 400.0),
                    "arc radius below which the speed is scaled down by radius / this [mm]",
                ),
                Parameter(
                    "min_regulated_speed_mm_s",
                    15.0,
                    0.0,
                    1000.0,
                    (0.0, 40.0),
                    "least speed the curvature regulation leaves [mm/s]",
                ),
                Parameter(
                    "approach_dist_mm",
                    60.0,
                    0.0,
                    10000.0,
                    (0.0, 200.0),
                    "path length to the goal below which the speed is scaled down [mm]",
                ),
                Parameter(
                    "min_approach_speed_mm_s",
                    5.0,
                    0.0,
                    1000.0,
                    (0.0, 40.0),
                    "least speed near the goal [mm/s]",
                ),
            ),
            ("lookahead_time_s", "min_radius_mm", "approach_dist_mm", *LIMIT_FIELDS),
            "Macenski et al., Autonomous Robots 47 (2023); Nav2 nav2_regulated_pure_pursuit_"
            "controller (lookahead_time, min/max_lookahead_dist, regulated_linear_scaling_min_"
            "radius, regulated_linear_scaling_min_speed, approach_velocity_scaling_dist, "
            "min_approach_linear_velocity)",
        ),
        ControllerSpec(
            "turn_then_go",
            TURN_THEN_GO_ID,
            (
                Parameter(
                    "heading_tolerance_rad",
                    0.05,
                    0.0,
                    math.pi,
                    (0.01, 0.5),
                    "heading error above which the robot turns on the spot [rad]",
                    True,
                ),
                Parameter(
                    "turn_gain_1_s",
                    5.0,
                    0.0,
                    1000.0,
                    (0.5, 20.0),
                    "ω = this × heading error while turning on the spot [1/s]",
                    True,
                ),
                Parameter(
                    "heading_gain_1_s",
                    2.0,
                    0.0,
                    1000.0,
                    (0.0, 10.0),
                    "ω = this × sin(heading error) while driving [1/s]",
                ),
                Parameter(
                    "switch_dist_mm",
                    2.0,
                    0.0,
                    1000.0,
                    (0.5, 27.0),
                    "distance to an intermediate waypoint at which the next one becomes the "
                    "reference; the goal is reached within d_t_mm [mm]",
                    True,
                ),
            ),
            (
                "heading_tolerance_rad",
                "turn_gain_1_s",
                "heading_gain_1_s",
                "switch_dist_mm",
                *LIMIT_FIELDS,
            ),
            "the plain stepper-robot practice: drive to the corner, rotate in place, drive on",
        ),
    )
}
CONTROLLER_NAMES = tuple(CONTROLLERS)
# Values the kernel takes precomputed, after the parameters: {law: values -> [derived...]}.
_DERIVED = {"turn_then_go": lambda values: [math.cos(values["heading_tolerance_rad"])]}
LAW_SIZE = 1 + max(len(s.parameters) + (s.name in _DERIVED) for s in CONTROLLERS.values())
LAW_PARAMETERS = tuple(dict.fromkeys(n for s in CONTROLLERS.values() for n in s.parameter_names))


def controller_spec(name: str, field_name: str = "controller") -> ControllerSpec:
    """The spec of a controller name; InputError naming field_name when unknown."""
    require(
        name in CONTROLLERS,
        field_name,
        f"must be one of {', '.join(CONTROLLER_NAMES)}, got {name!r}",
    )
    return CONTROLLERS[name]


@dataclass(frozen=True)
class Controller:
    """A control law and its own parameter values (defaults filled in, ranges checked).

    Attributes:
        name: one of CONTROLLER_NAMES.
        values: {parameter name: value} of that law's parameters (none for kanayama, whose
            gains are ControllerParams' k1, k2, k3).
    """

    name: str = "kanayama"
    values: Mapping[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        spec = controller_spec(self.name)
        values = dict(self.values)
        for key in values:
            require(
                key in spec.parameter_names,
                key,
                f"is not a parameter of {self.name}; its parameters: "
                f"{', '.join(spec.parameter_names) or 'none'}",
            )
        checked = {p.name: p.check(values.get(p.name, p.default)) for p in spec.parameters}
        if self.name == "regulated_pure_pursuit":
            require(
                checked["min_lookahead_mm"] <= checked["max_lookahead_mm"],
                "min_lookahead_mm",
                f"must be <= max_lookahead_mm ({checked['max_lookahead_mm']:g}), "
                f"got {checked['min_lookahead_mm']:g}",
            )
        object.__setattr__(self, "values", checked)

    @property
    def spec(self) -> ControllerSpec:
        return CONTROLLERS[self.name]

    def as_array(self) -> np.ndarray:
        """The kernel's law row (LAW_SIZE): [law id, parameter values in spec order, values
        derived from them (turn_then_go: cos of its tolerance), zeros]."""
        values = list(self.values.values())
        if self.name in _DERIVED:
            values += _DERIVED[self.name](self.values)
        row = np.zeros(LAW_SIZE)
        row[0] = self.spec.law_id
        row[1 : 1 + len(values)] = values
        return row

    def as_dict(self) -> dict:
        """{"controller": name, **values}."""
        return {"controller": self.name, **self.values}


def controller_from_row(row) -> Controller:
    """The Controller of a law row (validated)."""
    ids = {spec.law_id: spec for spec in CONTROLLERS.values()}
    law_id = int(row[0])
    require(law_id == row[0] and law_id in ids, "controller", f"unknown law id {row[0]}")
    spec = ids[law_id]
    names = spec.parameter_names
    values = [float(v) for v in row[1 : 1 + len(names)]]
    return Controller(spec.name, dict(zip(names, values, strict=True)))


__all__ = [
    "CONTROLLERS",
    "CONTROLLER_NAMES",
    "LAW_PARAMETERS",
    "LAW_SIZE",
    "TABLE2_BOUNDS",
    "Controller",
    "ControllerSpec",
    "Parameter",
    "controller_from_row",
    "controller_spec",
]
