"""A run as an MCAP file for Foxglove: poses, the path and obstacles, velocities, errors.

Foxglove's well-known schemas (`foxglove.PoseInFrame`, `foxglove.SceneUpdate`) come from the
`foxglove-sdk` package, the file is written by the `mcap` package's writer. Foxglove works in
metres: positions are the log's millimetres / 1000 in a `platform` frame (z up, the platform at
z = 0), headings quaternions about z. Message times are the run's time from its start (t = 0 at
the epoch). Every 1 ms tick is kept, nothing is decimated.

Channels (topic: schema, messages):
- `/pose/estimated`: foxglove.PoseInFrame, one a tick, the dead-reckoned pose of Eq. (31);
- `/pose/true`: foxglove.PoseInFrame, one a tick, when the trace has the true pose;
- `/scene/path`: foxglove.SceneUpdate, once at t = 0: waypoints, segments, start arrow, obstacles;
- `/scene/target`: foxglove.SceneUpdate at every waypoint switch: the current waypoint's d_T disc;
- `/velocity`: hilare.Velocity (JSON), one a tick: stepped and commanded v and ω, step counts;
- `/error`: hilare.Error (JSON), one a tick: cross-track error, measured velocity and errors.
The run's inputs and metrics are the metadata record `hilare.run` and the attachment `run.json`.
"""

from __future__ import annotations

import io
import json
import math
from pathlib import Path

import numpy as np
from foxglove.messages import (
    ArrowPrimitive,
    Color,
    CylinderPrimitive,
    LinePrimitive,
    LinePrimitiveLineType,
    Point3,
    Pose,
    PoseInFrame,
    Quaternion,
    SceneEntity,
    SceneUpdate,
    SpherePrimitive,
    Timestamp,
    Vector3,
)
from mcap.writer import Writer

from hilare_core import __version__
from hilare_core.logs import log_metadata, write_atomic
from hilare_core.maps import CircleObstacle, ObstacleMap
from hilare_core.results import SimulationResult

FRAME = "platform"
POSE_TOPICS = {
    "/pose/estimated": ("x_mm", "y_mm", "theta_rad"),
    "/pose/true": ("true_x_mm", "true_y_mm", "true_theta_rad"),
}
# The numbers of the JSON channels, in message order.
VELOCITY_FIELDS = (
    "v_mm_s",
    "omega_rad_s",
    "v_cmd_mm_s",
    "omega_cmd_rad_s",
    "steps_right",
    "steps_left",
)
ERROR_FIELDS = (
    "cross_track_error_mm",
    "waypoint_index",
    "measured_velocity_mm_s",
    "linear_velocity_error_mm_s",
    "command_velocity_error_mm_s",
)
_INTEGER_FIELDS = frozenset({"steps_right", "steps_left", "waypoint_index"})
_NS_PER_S = 1_000_000_000
_WAYPOINT_COLOR = Color(r=0.1, g=0.45, b=0.9, a=1.0)
_OBSTACLE_COLOR = Color(r=0.85, g=0.3, b=0.2, a=0.6)
_TARGET_COLOR = Color(r=1.0, g=0.75, b=0.0, a=0.35)


def log_mcap_bytes(result: SimulationResult, obstacle_map: ObstacleMap | None = None) -> bytes:
    """The run as an MCAP file's bytes (see the module docstring for its channels).

    Args:
        result: a run with its trace (`simulate`).
        obstacle_map: the obstacles the run was planned around, drawn in `/scene/path`.
    """
    buffer = io.BytesIO()
    writer = Writer(buffer)
    writer.start(profile="", library=f"hilare {__version__}")
    times_ns = np.round(result.column("t_s") * _NS_PER_S).astype(np.int64).tolist()

    pose_schema = _register_foxglove_schema(writer, PoseInFrame)
    for topic, names in POSE_TOPICS.items():
        columns = _columns(result, names)
        if columns is not None:
            channel = writer.register_channel(topic, "protobuf", pose_schema)
            for t, (x, y, theta) in zip(times_ns, columns, strict=True):
                writer.add_message(channel, t, _pose(t, x, y, theta).encode(), t)

    scene_schema = _register_foxglove_schema(writer, SceneUpdate)
    path = writer.register_channel("/scene/path", "protobuf", scene_schema)
    writer.add_message(path, 0, _path_scene(result, obstacle_map).encode(), 0)
    target = writer.register_channel("/scene/target", "protobuf", scene_schema)
    for t, k in _switches(result, times_ns):
        writer.add_message(target, t, _target_scene(result, t, k).encode(), t)

    velocities = {name: result.column(name) for name in VELOCITY_FIELDS}
    _add_json_channel(writer, "/velocity", "hilare.Velocity", velocities, times_ns)
    _add_json_channel(writer, "/error", "hilare.Error", _error_columns(result), times_ns)

    metadata = log_metadata(result)
    if obstacle_map is not None:
        metadata["map"] = obstacle_map.as_dict()
    writer.add_metadata("hilare.run", {key: json.dumps(value) for key, value in metadata.items()})
    writer.add_attachment(
        create_time=0,
        log_time=0,
        name="run.json",
        media_type="application/json",
        data=json.dumps(metadata).encode("utf-8"),
    )
    writer.finish()
    return buffer.getvalue()


def write_log_mcap(
    result: SimulationResult, path: str | Path, obstacle_map: ObstacleMap | None = None
) -> None:
    """Write the MCAP log atomically (see log_mcap_bytes)."""
    write_atomic(path, log_mcap_bytes(result, obstacle_map))


def _register_foxglove_schema(writer: Writer, message_type) -> int:
    schema = message_type.get_schema()
    return writer.register_schema(schema.name, schema.encoding, schema.data)


def _columns(result: SimulationResult, names: tuple[str, ...]) -> list | None:
    """Rows of the named trace columns as Python lists, or None if the trace lacks one."""
    try:
        return np.column_stack([result.column(name) for name in names]).tolist()
    except (KeyError, ValueError):
        return None


def _timestamp(t_ns: int) -> Timestamp:
    return Timestamp(t_ns // _NS_PER_S, t_ns % _NS_PER_S)


def _yaw(theta_rad: float) -> Quaternion:
    return Quaternion(x=0.0, y=0.0, z=math.sin(theta_rad / 2), w=math.cos(theta_rad / 2))


def _point(x_mm: float, y_mm: float, z_mm: float = 0.0) -> Point3:
    return Point3(x=x_mm / 1000, y=y_mm / 1000, z=z_mm / 1000)


def _at(x_mm: float, y_mm: float, theta_rad: float = 0.0, z_mm: float = 0.0) -> Pose:
    return Pose(
        position=Vector3(x=x_mm / 1000, y=y_mm / 1000, z=z_mm / 1000), orientation=_yaw(theta_rad)
    )


def _pose(t_ns: int, x_mm: float, y_mm: float, theta_rad: float) -> PoseInFrame:
    return PoseInFrame(timestamp=_timestamp(t_ns), frame_id=FRAME, pose=_at(x_mm, y_mm, theta_rad))


def _path_scene(result: SimulationResult, obstacle_map: ObstacleMap | None) -> SceneUpdate:
    """Waypoints (10 mm spheres), the segments, the start arrow and the obstacles' outlines."""
    stamp = _timestamp(0)
    waypoints = result.waypoints.tolist()
    x0, y0, theta0 = result.start_pose
    entities = [
        SceneEntity(
            timestamp=stamp,
            frame_id=FRAME,
            id="path",
            spheres=[
                SpherePrimitive(
                    pose=_at(x, y), size=Vector3(x=0.01, y=0.01, z=0.01), color=_WAYPOINT_COLOR
                )
                for x, y in waypoints
            ],  # fmt: skip
            lines=[
                LinePrimitive(
                    type=LinePrimitiveLineType.LineStrip,
                    pose=_at(0.0, 0.0),
                    thickness=0.002,
                    points=[_point(x, y) for x, y in waypoints],
                    color=_WAYPOINT_COLOR,
                )
            ],
        ),
        SceneEntity(
            timestamp=stamp,
            frame_id=FRAME,
            id="start",
            arrows=[
                ArrowPrimitive(
                    pose=_at(x0, y0, theta0),
                    shaft_length=0.04,
                    shaft_diameter=0.004,
                    head_length=0.015,
                    head_diameter=0.012,
                    color=_WAYPOINT_COLOR,
                )
            ],
        ),
    ]
    if obstacle_map is not None:
        entities.append(_obstacles_entity(obstacle_map, stamp))
    return SceneUpdate(entities=entities)


def _obstacles_entity(obstacle_map: ObstacleMap, stamp: Timestamp) -> SceneEntity:
    """Circles as 30 mm high cylinders, polygons as closed outlines."""
    circles, outlines = [], []
    for obstacle in obstacle_map.obstacles:
        if isinstance(obstacle, CircleObstacle):
            diameter = 2 * obstacle.radius_mm / 1000
            circles.append(
                CylinderPrimitive(
                    pose=_at(obstacle.x_mm, obstacle.y_mm, z_mm=15.0),
                    size=Vector3(x=diameter, y=diameter, z=0.03),
                    bottom_scale=1.0,
                    top_scale=1.0,
                    color=_OBSTACLE_COLOR,
                )
            )
        else:
            outlines.append(
                LinePrimitive(
                    type=LinePrimitiveLineType.LineLoop,
                    pose=_at(0.0, 0.0),
                    thickness=0.004,
                    points=[_point(x, y) for x, y in obstacle.vertices],
                    color=_OBSTACLE_COLOR,
                )
            )
    return SceneEntity(
        timestamp=stamp, frame_id=FRAME, id="obstacles", cylinders=circles, lines=outlines
    )


def _switches(result: SimulationResult, times_ns: list[int]) -> list[tuple[int, int]]:
    """(time [ns], waypoint) at the first tick and at every tick the current waypoint changes."""
    index = result.column("waypoint_index").astype(np.int64)
    if len(index) == 0:
        return []
    changes = [0, *(np.flatnonzero(np.diff(index)) + 1).tolist()]
    return [(times_ns[i], int(index[i])) for i in changes]


def _target_scene(result: SimulationResult, t_ns: int, waypoint: int) -> SceneUpdate:
    x, y = result.waypoints[waypoint].tolist()
    diameter = 2 * result.params.d_t_mm / 1000
    disc = CylinderPrimitive(
        pose=_at(x, y, z_mm=0.5),
        size=Vector3(x=diameter, y=diameter, z=0.001),
        bottom_scale=1.0,
        top_scale=1.0,
        color=_TARGET_COLOR,
    )
    entity = SceneEntity(timestamp=_timestamp(t_ns), frame_id=FRAME, id="target", cylinders=[disc])
    return SceneUpdate(entities=[entity])


def _error_columns(result: SimulationResult) -> dict[str, np.ndarray]:
    measured = result.measured_velocity_mm_s()
    v_r = result.params.v_r_mm_s
    return {
        "cross_track_error_mm": result.column("cross_track_error_mm"),
        "waypoint_index": result.column("waypoint_index"),
        "measured_velocity_mm_s": measured,
        "linear_velocity_error_mm_s": np.abs(measured - v_r),
        "command_velocity_error_mm_s": np.abs(result.column("v_cmd_mm_s") - v_r),
    }


def _add_json_channel(
    writer: Writer,
    topic: str,
    schema_name: str,
    columns: dict[str, np.ndarray],
    times_ns: list[int],
) -> None:
    """One JSON message a tick holding one value of each column (null where undefined, e.g.
    the measured velocity before the window has filled)."""
    fields = tuple(columns)
    properties = {
        name: {"type": "integer" if name in _INTEGER_FIELDS else ["number", "null"]}
        for name in fields
    }
    schema = {"type": "object", "title": schema_name, "properties": properties}
    schema_id = writer.register_schema(schema_name, "jsonschema", json.dumps(schema).encode())
    channel = writer.register_channel(topic, "json", schema_id)
    # A %-template per row: several times faster than json.dumps of a dict, same text.
    template = "{" + ",".join(f'"{name}":%s' for name in fields) + "}"
    rows = zip(*(_json_numbers(name, column) for name, column in columns.items()), strict=True)
    for t, row in zip(times_ns, rows, strict=True):
        writer.add_message(channel, t, (template % row).encode(), t)


def _json_numbers(name: str, column: np.ndarray) -> list[str]:
    """The column's values as JSON number texts (repr of a float round-trips; NaN is null)."""
    if name in _INTEGER_FIELDS:
        return [str(v) for v in column.astype(np.int64).tolist()]
    return ["null" if v != v else repr(v) for v in column.tolist()]
