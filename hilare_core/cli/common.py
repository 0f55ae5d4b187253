"""Argument helpers shared by the subcommands."""

from __future__ import annotations

import json
import sys
from dataclasses import replace
from pathlib import Path

from hilare_core.controller import CONTROLLER_FIELDS, ControllerParams
from hilare_core.controllers import LAW_PARAMETERS, Controller, controller_spec
from hilare_core.errors import InputError, require, require_finite
from hilare_core.robot import ROBOT_FIELDS, RobotSpec

PARAMETER_FIELDS = CONTROLLER_FIELDS + ROBOT_FIELDS


def print_json(document) -> None:
    """One JSON object on stdout."""
    sys.stdout.write(json.dumps(document) + "\n")


def apply_assignments(
    assignments: dict[str, float], robot: RobotSpec, params: ControllerParams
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


def parse_set_options(options: list[str]) -> dict[str, float]:
    """`NAME=VALUE` strings as a dict of floats."""
    result = {}
    for option in options:
        name, sep, value = option.partition("=")
        require(bool(sep) and bool(name), "--set", f"expects NAME=VALUE, got {option!r}")
        result[name.strip()] = require_finite(name.strip(), value)
    return result


def controller_assignments(name: str, assignments: dict[str, float]) -> tuple[Controller, dict]:
    """The Controller `name` with its own parameters taken from assignments, and the other
    assignments; a parameter of another control law is refused, naming it."""
    spec = controller_spec(name, "--controller")
    own = {k: v for k, v in assignments.items() if k in spec.parameter_names}
    for key in assignments:
        require(
            key in own or key not in LAW_PARAMETERS,
            key,
            f"is not a parameter of {name}; its parameters: "
            f"{', '.join(spec.parameter_names) or 'none'}",
        )
    return Controller(name, own), {k: v for k, v in assignments.items() if k not in own}


def load_params_file(path: str) -> tuple[str | None, dict[str, float]]:
    """(controller name or None, parameter fields) from a JSON file: `{"controller": name,
    "params": {name: value}}` (a `hilare tune --pick-out` file) or a flat `{name: value}`."""
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
    except OSError as exc:
        raise InputError("--params", f"cannot read {path} ({exc.__class__.__name__})") from None
    except json.JSONDecodeError as exc:
        raise InputError("--params", f"{path} is not valid JSON ({exc.msg})") from None
    controller = data.pop("controller", None) if isinstance(data, dict) else None
    require(
        controller is None or isinstance(controller, str),
        "--params",
        f"{path}: controller must be a name",
    )
    if isinstance(data, dict) and isinstance(data.get("params"), dict):
        data = data["params"]
    require(isinstance(data, dict), "--params", f"{path} must hold a JSON object of parameters")
    return controller, {str(k): require_finite(str(k), v) for k, v in data.items()}


def scheduler_executor(address: str | None):
    """A DaskExecutor on the scheduler at address, or None (run here) when no address."""
    if address is None:
        return None
    from hilare_core.executor import DaskExecutor

    try:
        return DaskExecutor(address)
    except InputError as exc:
        raise InputError("--scheduler", exc.rule) from None
