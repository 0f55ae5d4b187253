"""Waypoint validation and the JSON/CSV waypoint files."""

import json

import numpy as np
import pytest

from hilare_core.errors import InputError
from hilare_core.paths import (
    load_waypoints,
    parse_waypoints_csv,
    parse_waypoints_json,
    validate_waypoints,
    waypoints_document,
)
from hilare_core.presets import get_preset, preset_names


def test_json_file_round_trips_waypoints_and_start_pose(tmp_path):
    path = tmp_path / "w.json"
    path.write_text(json.dumps(waypoints_document(np.array([[0, 0], [100, 50]]), (0, 0, 0.5))))
    points, pose = load_waypoints(path)
    assert points.tolist() == [[0, 0], [100, 50]] and pose == (0.0, 0.0, 0.5)


def test_json_start_pose_is_optional():
    points, pose = parse_waypoints_json('{"waypoints": [[1, 2], [3, 4]]}')
    assert points.shape == (2, 2) and pose is None


def test_csv_file_reads_the_named_columns_in_any_order(tmp_path):
    path = tmp_path / "w.csv"
    path.write_text("y_mm,x_mm\n2,1\n4,3\n\n")
    points, pose = load_waypoints(path)
    assert points.tolist() == [[1, 2], [3, 4]] and pose is None


@pytest.mark.parametrize(
    ("waypoints", "field", "words"),
    [
        ([[0, 0]], "waypoints", "at least 2"),
        ([[0, 0]] * 10_001, "waypoints", "at most 10000"),
        ([[0, 0], [float("inf"), 0]], "waypoints[1][0]", "finite"),
        ([[0, 0], [0, -100_001]], "waypoints[1][1]", "100000"),
        ([[0, 0, 0], [1, 1, 1]], "waypoints", "pairs"),
        ([["a", 0], [1, 1]], "waypoints", "numbers"),
        ("nope", "waypoints", "pairs"),
    ],
)
def test_bad_waypoints_are_rejected_with_the_field_and_rule(waypoints, field, words):
    with pytest.raises(InputError) as info:
        validate_waypoints(waypoints)
    assert info.value.field == field and words in info.value.rule


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ("{not json", "not valid JSON"),
        ("[1, 2]", "JSON object"),
        ('{"points": []}', '"waypoints"'),
        ('{"waypoints": [[0, 0], [1, 1]], "start_pose": [0, 0]}', "[x_mm, y_mm, theta_rad]"),
        ('{"waypoints": [[0, 0], [1, 1]], "start_pose": [0, 0, "x"]}', "number"),
    ],
)
def test_malformed_json_files_say_what_is_wrong(text, words):
    with pytest.raises(InputError) as info:
        parse_waypoints_json(text)
    assert words in str(info.value)


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ("", "empty"),
        ("x,y\n1,2\n", "x_mm,y_mm"),
        ("x_mm,y_mm\n1,2\n3,abc\n", "line 3 y_mm"),
        ("x_mm,y_mm\n1\n", "too few columns"),
        ("x_mm,y_mm\n1,2\n", "at least 2"),
    ],
)
def test_malformed_csv_files_say_what_is_wrong(text, words):
    with pytest.raises(InputError) as info:
        parse_waypoints_csv(text)
    assert words in str(info.value)


def test_unreadable_file_is_an_input_error(tmp_path):
    with pytest.raises(InputError, match="cannot be read"):
        load_waypoints(tmp_path / "missing.json")


@pytest.mark.parametrize("name", preset_names())
def test_presets_are_valid_paths_with_a_description(name):
    preset = get_preset(name)
    assert preset.name == name and len(preset.description) > 20
    validate_waypoints(preset.waypoints)
    assert tuple(preset.waypoints[0]) == preset.start_pose[:2]


def test_rectangle_is_the_papers_and_so_has_43_waypoints():
    rect = get_preset("rectangle")
    assert rect.waypoints.tolist() == [[200, 200], [600, 200], [600, 500], [200, 500], [200, 200]]
    assert rect.start_pose == (200.0, 200.0, 0.0)
    assert len(get_preset("so").waypoints) == 43


def test_step_is_a_staircase_of_at_least_three_steps():
    points = get_preset("step").waypoints
    moves = np.diff(points, axis=0)
    rises = [m for m in moves if m[0] == 0 and m[1] > 0]
    runs = [m for m in moves if m[1] == 0 and m[0] > 0]
    assert len(rises) >= 3 and len(runs) >= 3 and len(rises) + len(runs) == len(moves)


def test_so_is_one_forward_stroke_without_cusps():
    points = get_preset("so").waypoints
    headings = np.arctan2(*np.diff(points, axis=0)[:, ::-1].T)
    turns = np.angle(np.exp(1j * np.diff(headings)))
    assert np.max(np.abs(turns)) < np.radians(100)  # no reversal anywhere along the stroke
    spacing = np.hypot(*np.diff(points, axis=0).T)
    assert spacing.min() > 27.0  # wider than d_T, so no waypoint is skipped by construction


def test_unknown_preset_lists_the_valid_names():
    with pytest.raises(InputError) as info:
        get_preset("circle")
    assert info.value.field == "preset" and "rectangle" in info.value.rule
