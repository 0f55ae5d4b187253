"""MCAP export read back with the `mcap` reader: channels, schemas, counts, poses = the CSV's."""

import contextlib
import csv
import json
import math

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

from hilare_core.cli import run
from hilare_core.mcap_log import write_log_mcap
from hilare_core.simulate import simulate

POSE_SCHEMA = "foxglove.PoseInFrame"
SCENE_SCHEMA = "foxglove.SceneUpdate"


def _read_csv(path):
    with open(path, newline="") as handle:
        rows = list(csv.DictReader(handle))
    return {name: np.array([float(r[name]) for r in rows]) for name in rows[0]}


@pytest.fixture(scope="module")
def rectangle_run(tmp_path_factory):
    """`hilare simulate --preset rectangle` with its CSV and MCAP logs and its --json output."""
    folder = tmp_path_factory.mktemp("mcap")
    paths = {"csv": folder / "run.csv", "mcap": folder / "run.mcap", "json": folder / "m.json"}
    out = folder / "stdout"
    with open(out, "w") as handle, contextlib.redirect_stdout(handle):
        code = run(
            ["simulate", "--preset", "rectangle", "--log-csv", str(paths["csv"]),
             "--log-mcap", str(paths["mcap"]), "--json"]
        )  # fmt: skip
    assert code == 0
    return paths, json.loads(out.read_text()), _read_csv(paths["csv"])


def _messages(path, topic):
    with open(path, "rb") as handle:
        reader = make_reader(handle, decoder_factories=[DecoderFactory()])
        return [(m.log_time, d) for _, _, m, d in reader.iter_decoded_messages(topics=[topic])]


def _raw(path, topic):
    with open(path, "rb") as handle:
        reader = make_reader(handle)
        return [(m.log_time, m.data) for _, _, m in reader.iter_messages(topics=[topic])]


def test_channels_schemas_and_counts(rectangle_run):
    paths, _, log = rectangle_run
    n = len(log["t_s"])
    switches = 1 + int(np.count_nonzero(np.diff(log["waypoint_index"])))
    with open(paths["mcap"], "rb") as handle:
        summary = make_reader(handle).get_summary()
    channels = {
        c.topic: (summary.schemas[c.schema_id].name, c.message_encoding,
                  summary.statistics.channel_message_counts[c.id])
        for c in summary.channels.values()
    }  # fmt: skip
    assert channels == {
        "/pose/estimated": (POSE_SCHEMA, "protobuf", n),
        "/pose/true": (POSE_SCHEMA, "protobuf", n),
        "/scene/path": (SCENE_SCHEMA, "protobuf", 1),
        "/scene/target": (SCENE_SCHEMA, "protobuf", switches),
        "/velocity": ("hilare.Velocity", "json", n),
        "/error": ("hilare.Error", "json", n),
    }
    assert switches == 4  # the rectangle's four sides


def test_poses_equal_the_csv_log_in_metres_and_quaternions(rectangle_run):
    paths, _, log = rectangle_run
    poses = _messages(paths["mcap"], "/pose/estimated")
    times = np.array([t for t, _ in poses])
    assert times.tolist() == np.round(log["t_s"] * 1e9).astype(np.int64).tolist()
    x = np.array([p.pose.position.x for _, p in poses]) * 1000
    y = np.array([p.pose.position.y for _, p in poses]) * 1000
    qz = np.array([p.pose.orientation.z for _, p in poses])
    qw = np.array([p.pose.orientation.w for _, p in poses])
    assert {p.frame_id for _, p in poses} == {"platform"}
    np.testing.assert_allclose(x, log["x_mm"], rtol=1e-11, atol=1e-9)
    np.testing.assert_allclose(y, log["y_mm"], rtol=1e-11, atol=1e-9)
    np.testing.assert_allclose(qz**2 + qw**2, 1.0, rtol=1e-12)
    heading = 2 * np.arctan2(qz, qw)
    np.testing.assert_allclose(np.cos(heading), np.cos(log["theta_rad"]), atol=1e-9)
    np.testing.assert_allclose(np.sin(heading), np.sin(log["theta_rad"]), atol=1e-9)
    stamp = poses[-1][1].timestamp
    assert stamp.seconds * 10**9 + stamp.nanos == times[-1]


def test_a_disturbed_runs_true_pose_is_its_own_channel(tmp_path):
    csv_path, mcap_path = tmp_path / "run.csv", tmp_path / "run.mcap"
    code = run(
        ["simulate", "--preset", "rectangle", "--disturbance", "experiment", "--seed", "3",
         "--log-csv", str(csv_path), "--log-mcap", str(mcap_path), "--json"]
    )  # fmt: skip
    assert code == 0
    log = _read_csv(csv_path)
    true = _messages(mcap_path, "/pose/true")
    x = np.array([p.pose.position.x for _, p in true]) * 1000
    y = np.array([p.pose.position.y for _, p in true]) * 1000
    np.testing.assert_allclose(x, log["true_x_mm"], rtol=1e-11, atol=1e-9)
    np.testing.assert_allclose(y, log["true_y_mm"], rtol=1e-11, atol=1e-9)
    assert np.max(np.hypot(log["true_x_mm"] - log["x_mm"], log["true_y_mm"] - log["y_mm"])) > 1.0


def test_velocities_and_errors_are_the_logs_numbers(rectangle_run):
    paths, metrics, log = rectangle_run
    velocity = [json.loads(data) for _, data in _raw(paths["mcap"], "/velocity")]
    for name in ("v_mm_s", "omega_rad_s", "v_cmd_mm_s", "omega_cmd_rad_s"):
        np.testing.assert_allclose([m[name] for m in velocity], log[name], rtol=1e-11)
    assert velocity[-1]["steps_right"] == metrics["steps_right"]
    errors = [json.loads(data) for _, data in _raw(paths["mcap"], "/error")]
    np.testing.assert_allclose(
        [m["cross_track_error_mm"] for m in errors], log["cross_track_error_mm"], rtol=1e-10
    )
    # the 0.05 s window needs 50 ticks back, the start pose counting as tick 0
    assert errors[48]["measured_velocity_mm_s"] is None
    i = 1000
    moved = math.hypot(log["x_mm"][i] - log["x_mm"][i - 50], log["y_mm"][i] - log["y_mm"][i - 50])
    assert errors[i]["measured_velocity_mm_s"] == pytest.approx(moved / 0.05, rel=1e-9)
    assert errors[i]["linear_velocity_error_mm_s"] == pytest.approx(abs(moved / 0.05 - 40.0))
    measured = [
        m["linear_velocity_error_mm_s"] for m in errors if m["measured_velocity_mm_s"] is not None
    ]
    assert np.mean(measured) == pytest.approx(metrics["avg_linear_velocity_error_mm_s"])


def test_the_runs_inputs_and_metrics_are_metadata_and_an_attachment(rectangle_run):
    paths, metrics, _ = rectangle_run
    with open(paths["mcap"], "rb") as handle:
        reader = make_reader(handle)
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}
        attachments = {a.name: a for a in reader.iter_attachments()}
    run = metadata["hilare.run"]
    assert json.loads(run["metrics"]) == metrics
    assert json.loads(run["start_pose"]) == [200.0, 200.0, 0.0]
    assert json.loads(run["params"])["d_t_mm"] == 27.0
    document = json.loads(attachments["run.json"].data)
    assert attachments["run.json"].media_type == "application/json"
    assert document["waypoints"] == [[200, 200], [600, 200], [600, 500], [200, 500], [200, 200]]
    assert document["metrics"] == metrics and "map" not in document


def test_path_scene_has_the_waypoints_and_target_discs_follow_the_switch(rectangle_run):
    paths, _, log = rectangle_run
    [(t, scene)] = _messages(paths["mcap"], "/scene/path")
    entities = {e.id: e for e in scene.entities}
    assert t == 0 and set(entities) == {"path", "start"}
    centres = [(s.pose.position.x, s.pose.position.y) for s in entities["path"].spheres]
    assert centres == [(0.2, 0.2), (0.6, 0.2), (0.6, 0.5), (0.2, 0.5), (0.2, 0.2)]
    targets = _messages(paths["mcap"], "/scene/target")
    discs = [(s.entities[0].cylinders[0].pose.position.x, s.entities[0].cylinders[0].size.x)
             for _, s in targets]  # fmt: skip
    assert discs == [(0.6, 0.054), (0.6, 0.054), (0.2, 0.054), (0.2, 0.054)]
    first_of_side_3 = int(np.argmax(log["waypoint_index"] == 3))
    assert targets[2][0] == round(log["t_s"][first_of_side_3] * 1e9)


def test_a_planned_run_draws_its_obstacles(cli, tmp_path):
    path = tmp_path / "prm.mcap"
    code, _, _ = cli("simulate", "--preset", "prm", "--log-mcap", str(path))
    assert code == 0
    [(_, scene)] = _messages(path, "/scene/path")
    obstacles = next(e for e in scene.entities if e.id == "obstacles")
    # the prm map: four polygons and two circles of radius 80 and 70 mm
    assert len(obstacles.lines) == 4 and [len(line.points) for line in obstacles.lines] == [
        4, 4, 4, 3,
    ]  # fmt: skip
    assert sorted(round(c.size.x, 6) for c in obstacles.cylinders) == [0.14, 0.16]
    with open(path, "rb") as handle:
        topics = {c.topic for c in make_reader(handle).get_summary().channels.values()}
    assert {"/pose/true", "/pose/estimated"} <= topics


def test_a_run_cut_before_the_velocity_window_has_no_measured_velocity(tmp_path):
    path = tmp_path / "short.mcap"
    write_log_mcap(simulate([[0, 0], [300, 0]], max_duration_s=0.01), path)
    errors = [json.loads(data) for _, data in _raw(path, "/error")]
    assert len(errors) == 10 and {e["measured_velocity_mm_s"] for e in errors} == {None}
    assert len(_raw(path, "/pose/estimated")) == 10 and len(_raw(path, "/scene/target")) == 1
