"""Run logs: CSV with the exact header and one row per tick, JSON with metadata and columns."""

import csv
import io
import json

import numpy as np

from hilare_core.logs import log_csv_text, log_json_document, write_log_csv, write_log_json
from hilare_core.presets import get_preset
from hilare_core.simulate import simulate

HEADER = (
    "t_s,x_mm,y_mm,theta_rad,v_mm_s,omega_rad_s,v_cmd_mm_s,omega_cmd_rad_s,"
    "steps_right,steps_left,waypoint_index,cross_track_error_mm,"
    "true_x_mm,true_y_mm,true_theta_rad"
)


def _rectangle_run():
    preset = get_preset("rectangle")
    return simulate(preset.waypoints, start_pose=preset.start_pose)


def test_csv_has_the_header_and_one_row_per_tick(tmp_path):
    result = _rectangle_run()
    path = tmp_path / "run.csv"
    write_log_csv(result, path)
    lines = path.read_text().splitlines()
    assert lines[0] == HEADER
    assert len(lines) - 1 == len(result.trace) == round(result.metrics["duration_s"] * 1000)
    rows = list(csv.DictReader(io.StringIO(path.read_text())))
    last = rows[-1]
    assert float(last["t_s"]) == result.metrics["duration_s"]
    assert int(last["steps_right"]) == result.metrics["steps_right"]
    assert float(last["x_mm"]) == float(f"{result.column('x_mm')[-1]:.12g}")
    assert [int(r["waypoint_index"]) for r in rows[:1]] == [1]


def test_json_log_has_metadata_and_every_column(tmp_path):
    result = _rectangle_run()
    path = tmp_path / "run.json"
    write_log_json(result, path)
    doc = json.loads(path.read_text())
    assert set(doc) >= {
        "version",
        "robot",
        "params",
        "start_pose",
        "waypoints",
        "metrics",
        "columns",
    }
    assert list(doc["columns"]) == HEADER.split(",")
    assert all(len(v) == len(result.trace) for v in doc["columns"].values())
    assert doc["metrics"] == result.metrics
    assert doc["params"]["k2"] == 2.9671 and doc["robot"]["track_width_mm"] == 54.0
    assert np.array_equal(np.array(doc["columns"]["y_mm"]), result.column("y_mm"))
    assert doc == json.loads(json.dumps(log_json_document(result)))


def test_writes_leave_no_temporary_files(tmp_path):
    result = _rectangle_run()
    write_log_csv(result, tmp_path / "a.csv")
    write_log_csv(result, tmp_path / "a.csv")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.csv"]
    assert (tmp_path / "a.csv").read_text() == log_csv_text(result)


def test_a_disturbed_runs_log_records_its_profile_seed_and_draws():
    preset = get_preset("rectangle")
    result = simulate(
        preset.waypoints, start_pose=preset.start_pose, disturbance="experiment", seed=12
    )
    doc = json.loads(json.dumps(log_json_document(result)))
    assert doc["seed"] == 12 and doc["disturbance"]["camera_rate_hz"] == 25.0
    assert doc["drawn"] == result.drawn
    rows = list(csv.DictReader(io.StringIO(log_csv_text(result))))
    assert float(rows[-1]["true_x_mm"]) == float(f"{result.column('true_x_mm')[-1]:.12g}")
    assert float(rows[-1]["true_x_mm"]) != float(rows[-1]["x_mm"])
