"""Controller, control-law and robot parameters by field name (`k2=3.0`, `lookahead_mm=80`):
for the CLI, the REST API and the scene alike."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import replace

from hilare_core.controller import CONTROLLER_FIELDS, ControllerParams
from hilare_core.controllers import LAW_PARAMETERS, Controller, controller_spec
from hilare_core.errors import require
from hilare_core.robot import ROBOT_FIELDS, RobotSpec

PARAMETER_FIELDS = CONTROLLER_FIELDS + ROBOT_FIELDS


def apply_assignments(
    assignments: Mapping[str, float], robot: RobotSpec, params: ControllerParams
) -> tuple[RobotSpec, ControllerParams]:
    """robot and params with the named fields replaced; unknown names list the valid ones."""
    for name in assignments:
        require(
            name in PARAMETER_FIELDS,
            name,
            f"unknown parameter; valid names: {', '.join(PARAMETER_FIELDS)}",
        )
    robot_changes = {k: v for k, v in assignments.items() if k in ROBOT_FIELDS}
    params_changes = {k: v for k, v in assignments.items() if k in CONTROLLER_FIELDS}
    return replace(robot, **robot_changes), replace(params, **params_changes)


def controller_assignments(
    name: str, assignments: Mapping[str, float], field: str = "controller"
) -> tuple[Controller, dict[str, float]]:
    """The Controller `name` with its own parameters taken from assignments, and the other
    assignments; a parameter of another control law is refused, naming it."""
    spec = controller_spec(name, field)
    own = {k: v for k, v in assignments.items() if k in spec.parameter_names}
    for key in assignments:
        require(
            key in own or key not in LAW_PARAMETERS,
            key,
            f"is not a parameter of {name}; its parameters: "
            f"{', '.join(spec.parameter_names) or 'none'}",
        )
    return Controller(name, own), {k: v for k, v in assignments.items() if k not in own}
