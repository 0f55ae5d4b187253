"""Scenario files: a whole setup as one JSON document (docs/scenarios.md).

A scenario holds the path (waypoints, start pose), the platform (bounds, obstacles), the robot
and controller parameters, the control law, the disturbance profile and seed, and the velocity
window, under a `format_version`. Every key but
`format_version` and `waypoints` is optional and defaults to what `hilare simulate` uses; an
unknown key or field, or a newer format version, is an InputError naming it.

To add a key: give Scenario a field with a
default, parse it in `_KEYS` / `parse_scenario` and write it in `scenario_document`. Files
without the key keep loading, so the format version stays 1 while the new key is optional.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field, fields, replace
from pathlib import Path

import numpy as np

from hilare_core.controller import ControllerParams
from hilare_core.controllers import Controller, controller_spec
from hilare_core.disturbance import (
    PROFILES,
    DisturbanceProfile,
    disturbance_from_mapping,
    get_disturbance,
    validate_seed,
)
from hilare_core.errors import InputError, require, require_finite
from hilare_core.logs import write_atomic
from hilare_core.maps import ObstacleMap, parse_map
from hilare_core.paths import default_start_pose, validate_start_pose, validate_waypoints
from hilare_core.results import SimulationResult
from hilare_core.robot import RobotSpec
from hilare_core.simulate import DEFAULT_VELOCITY_WINDOW_S, simulate

FORMAT_VERSION = 1
# Every key of the document, in the order scenario_document writes them.
_KEYS = (
    "format_version",
    "name",
    "description",
    "bounds",
    "obstacles",
    "waypoints",
    "start_pose",
    "params",
    "controller",
    "robot",
    "disturbance",
    "seed",
    "velocity_window_s",
)


@dataclass(frozen=True)
class Scenario:
    """A whole setup: path, platform, robot, controller, measurement.

    Attributes:
        waypoints: (n, 2) waypoints [mm], read-only; waypoint 0 is the start of the path.
        start_pose: (x [mm], y [mm], θ [rad]), or None for waypoint 0 facing waypoint 1.
        map: the platform's bounds and obstacles [mm], or None (the default platform, no
            obstacles).
        params: controller gains and limits; robot: the robot (Table 1).
        controller: the control law and its own parameters (Kanayama's by default).
        disturbance: the error sources of the run (`ideal` by default); seed: its seed.
        velocity_window_s: trailing window of the measured linear velocity [s].
        name, description: free text.
    """

    waypoints: np.ndarray
    start_pose: tuple[float, float, float] | None = None
    map: ObstacleMap | None = None
    params: ControllerParams = field(default_factory=ControllerParams)
    controller: Controller = field(default_factory=Controller)
    robot: RobotSpec = field(default_factory=RobotSpec)
    disturbance: DisturbanceProfile = field(default_factory=DisturbanceProfile)
    seed: int = 0
    velocity_window_s: float = DEFAULT_VELOCITY_WINDOW_S
    name: str = ""
    description: str = ""

    def __post_init__(self) -> None:
        points = validate_waypoints(self.waypoints).copy()
        points.flags.writeable = False
        object.__setattr__(self, "waypoints", points)
        if self.start_pose is not None:
            object.__setattr__(self, "start_pose", validate_start_pose(self.start_pose))
        window = require_finite("velocity_window_s", self.velocity_window_s)
        require(window > 0, "velocity_window_s", f"must be > 0, got {window}")
        object.__setattr__(self, "velocity_window_s", window)
        object.__setattr__(self, "disturbance", get_disturbance(self.disturbance))
        object.__setattr__(self, "seed", validate_seed(self.seed))

    def resolved_start_pose(self) -> tuple[float, float, float]:
        """The start pose, or waypoint 0 facing waypoint 1 when none is set."""
        return default_start_pose(self.waypoints) if self.start_pose is None else self.start_pose

    def simulate(self) -> SimulationResult:
        """Run the scenario (`simulate` with its path, robot, params, disturbance and window)."""
        return simulate(
            self.waypoints,
            start_pose=self.resolved_start_pose(),
            robot=self.robot,
            params=self.params,
            velocity_window_s=self.velocity_window_s,
            disturbance=self.disturbance,
            seed=self.seed,
            controller=self.controller,
        )

    @classmethod
    def from_result(
        cls,
        result: SimulationResult,
        obstacle_map: ObstacleMap | None = None,
        name: str = "",
        description: str = "",
    ) -> Scenario:
        """The scenario that reproduces a run: path, start pose, robot, params, disturbance,
        seed, window."""
        return cls(
            waypoints=result.waypoints,
            start_pose=result.start_pose,
            map=obstacle_map,
            params=result.params,
            controller=result.controller,
            robot=result.robot,
            disturbance=result.disturbance,
            seed=result.seed,
            velocity_window_s=result.velocity_window_s,
            name=name,
            description=description,
        )


def parse_scenario(data, prefix: str = "") -> Scenario:
    """A Scenario from its JSON object, or InputError naming the key and the rule.

    prefix names the document in field names (e.g. "scenario" gives "scenario.params.k1").
    """
    dot = f"{prefix}." if prefix else ""
    require(isinstance(data, dict), prefix or "scenario", "must be a JSON object")
    for key in data:
        require(
            key in _KEYS, f"{dot}{key}", f"unknown scenario key; valid keys: {', '.join(_KEYS)}"
        )
    _check_version(data.get("format_version"), f"{dot}format_version")
    require("waypoints" in data, f"{dot}waypoints", "is required: [[x_mm, y_mm], ...]")
    obstacle_map = None
    if "bounds" in data or "obstacles" in data:
        platform = {key: data[key] for key in ("bounds", "obstacles") if key in data}
        obstacle_map = parse_map(platform, prefix)
    pose = data.get("start_pose")
    return Scenario(
        waypoints=validate_waypoints(data["waypoints"], f"{dot}waypoints"),
        start_pose=None if pose is None else validate_start_pose(pose, f"{dot}start_pose"),
        map=obstacle_map,
        params=_parse_fields(data.get("params", {}), ControllerParams(), f"{dot}params"),
        controller=parse_controller(data.get("controller", "kanayama"), f"{dot}controller"),
        robot=_parse_fields(data.get("robot", {}), RobotSpec(), f"{dot}robot"),
        disturbance=_parse_disturbance(data.get("disturbance", "ideal"), f"{dot}disturbance"),
        seed=validate_seed(data.get("seed", 0), f"{dot}seed"),
        velocity_window_s=require_finite(
            f"{dot}velocity_window_s", data.get("velocity_window_s", DEFAULT_VELOCITY_WINDOW_S)
        ),
        name=_text(data.get("name", ""), f"{dot}name"),
        description=_text(data.get("description", ""), f"{dot}description"),
    )


def _check_version(version, name: str) -> None:
    require(version is not None, name, f"is required ({FORMAT_VERSION} for this hilare)")
    require(
        isinstance(version, int) and not isinstance(version, bool) and version >= 1,
        name,
        f"must be a whole number >= 1, got {version!r}",
    )
    require(
        version <= FORMAT_VERSION,
        name,
        f"{version} is newer than this hilare reads ({FORMAT_VERSION}); upgrade hilare",
    )


def _parse_fields(values, default, name: str):
    """default with the fields of the JSON object values replaced; names the bad field."""
    require(isinstance(values, dict), name, "must be a JSON object of field: number")
    valid = [f.name for f in fields(default)]
    for key, value in values.items():
        require(key in valid, f"{name}.{key}", f"unknown field; valid fields: {', '.join(valid)}")
        require_finite(f"{name}.{key}", value)
    try:
        return replace(default, **values)
    except InputError as exc:
        raise InputError(f"{name}.{exc.field}", exc.rule) from None


def parse_controller(value, name: str) -> Controller:
    """{"name": law, parameter: value, ...} (or just the law's name) as a Controller."""
    if isinstance(value, str):
        value = {"name": value}
    require(isinstance(value, dict), name, 'must be {"name": law, parameter: value, ...}')
    values = dict(value)
    law = values.pop("name", None)
    require(isinstance(law, str), f"{name}.name", f"is required, a law's name, got {law!r}")
    controller_spec(law, f"{name}.name")
    for key, number in values.items():
        require_finite(f"{name}.{key}", number)
    try:
        return Controller(law, values)
    except InputError as exc:
        raise InputError(f"{name}.{exc.field}", exc.rule) from None


def _parse_disturbance(value, name: str) -> DisturbanceProfile:
    """A profile by name or as an object of its fields (a scenario never names a file)."""
    if isinstance(value, dict):
        return disturbance_from_mapping(value, name)
    require(isinstance(value, str), name, "must be a profile name or an object of its fields")
    require(value in PROFILES, name, f"unknown profile {value!r}; profiles: {', '.join(PROFILES)}")
    return PROFILES[value]


def _text(value, name: str) -> str:
    require(isinstance(value, str), name, f"must be a string, got {value!r}")
    return value


def scenario_document(scenario: Scenario) -> dict:
    """The scenario as its JSON object, every parameter written out (keys in _KEYS order)."""
    document: dict[str, object] = {"format_version": FORMAT_VERSION}
    if scenario.name:
        document["name"] = scenario.name
    if scenario.description:
        document["description"] = scenario.description
    if scenario.map is not None:
        document.update(scenario.map.as_dict())
    document["waypoints"] = scenario.waypoints.tolist()
    if scenario.start_pose is not None:
        document["start_pose"] = list(scenario.start_pose)
    document["params"] = asdict(scenario.params)
    document["controller"] = {"name": scenario.controller.name, **scenario.controller.values}
    document["robot"] = asdict(scenario.robot)
    document["disturbance"] = asdict(scenario.disturbance)
    document["seed"] = scenario.seed
    document["velocity_window_s"] = scenario.velocity_window_s
    return document


def scenario_json_text(scenario: Scenario) -> str:
    """The document as JSON text, one key a line and one waypoint or obstacle a line."""
    lines = []
    for key, value in scenario_document(scenario).items():
        if key in ("waypoints", "obstacles") and value:
            items = ",\n".join(f"    {json.dumps(item, ensure_ascii=False)}" for item in value)
            lines.append(f'  "{key}": [\n{items}\n  ]')
        else:
            lines.append(f"  {json.dumps(key)}: {json.dumps(value, ensure_ascii=False)}")
    return "{\n" + ",\n".join(lines) + "\n}\n"


def parse_scenario_json(text: str, source: str = "scenario") -> Scenario:
    """A Scenario from JSON text; errors are prefixed by source (e.g. the file name)."""
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise InputError(source, f"is not valid JSON ({exc.msg} at line {exc.lineno})") from None
    try:
        return parse_scenario(data)
    except InputError as exc:
        raise InputError(f"{source} {exc.field}", exc.rule) from None


def load_scenario(path: str | Path) -> Scenario:
    """A Scenario from a JSON file; errors name the file and the key."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(str(path), f"cannot be read ({exc.__class__.__name__})") from None
    return parse_scenario_json(text, str(path))


def save_scenario(scenario: Scenario, path: str | Path) -> None:
    """Write the scenario file atomically (scenario_json_text)."""
    write_atomic(path, scenario_json_text(scenario))
