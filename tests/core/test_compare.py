"""Comparing runs: values side by side, differences from the reference, agreement figures."""

import math

import pytest

from hilare_core.compare import compare_metrics, relative_difference
from hilare_core.controller import ControllerParams
from hilare_core.errors import InputError
from hilare_core.metrics import METRIC_KEYS
from hilare_core.presets import get_preset
from hilare_core.simulate import simulate

A = {"avg_cross_track_error_mm": 4.0, "reached_goal": True, "steps_right": 100,
     "waypoint_arrival_s": [1.0, 2.0], "avg_command_velocity_error_mm_s": None}  # fmt: skip
B = {"avg_cross_track_error_mm": 5.0, "reached_goal": False, "steps_right": 90,
     "waypoint_arrival_s": [1.5], "avg_command_velocity_error_mm_s": 2.0}  # fmt: skip


def test_values_side_by_side_with_differences_from_the_first_run():
    table = compare_metrics({"a": A, "b": B})
    assert table["runs"] == ["a", "b"] and table["reference"] == "a"
    cte = table["metrics"]["avg_cross_track_error_mm"]
    assert cte == {"values": [4.0, 5.0], "difference": [0.0, 1.0],
                   "relative_difference": [0.0, 0.25]}  # fmt: skip
    assert table["metrics"]["steps_right"]["difference"] == [0, -10]
    assert table["metrics"]["reached_goal"] == {
        "values": [True, False], "difference": None, "relative_difference": None,
    }  # fmt: skip
    assert table["metrics"]["waypoint_arrival_s"]["values"] == [[1.0, 2.0], [1.5]]
    # the reference has no commanded velocity error (an evaluated log): nothing to subtract
    assert table["metrics"]["avg_command_velocity_error_mm_s"]["difference"] is None
    assert list(table["metrics"]) == list(METRIC_KEYS)


def test_another_reference_and_extra_keys():
    table = compare_metrics({"a": A, "b": B, "c": {**B, "true_cte_mm": 3.0}}, reference="b")
    cte = table["metrics"]["avg_cross_track_error_mm"]
    assert cte["difference"] == [-1.0, 0.0, 0.0] and cte["relative_difference"][0] == -0.2
    assert table["metrics"]["true_cte_mm"]["values"] == [None, None, 3.0]
    assert table["metrics"]["avg_command_velocity_error_mm_s"]["difference"] == [None, 0, 0]


def test_two_simulated_runs():
    preset = get_preset("rectangle")
    paper = simulate(preset.waypoints, start_pose=preset.start_pose).metrics
    fast = simulate(
        preset.waypoints, start_pose=preset.start_pose, params=ControllerParams(v_max_mm_s=60)
    ).metrics
    table = compare_metrics({"paper": paper, "fast": fast})
    duration = table["metrics"]["duration_s"]
    assert duration["values"] == [paper["duration_s"], fast["duration_s"]]
    assert duration["difference"][1] == pytest.approx(fast["duration_s"] - paper["duration_s"])


def test_bad_requests_name_the_field():
    with pytest.raises(InputError, match="^ids: needs at least 2 runs"):
        compare_metrics({"a": A})
    with pytest.raises(InputError, match="^reference: must be one of the compared runs"):
        compare_metrics({"a": A, "b": B}, reference="z")


def test_relative_difference_per_metric():
    d = relative_difference(A, B)
    assert d["avg_cross_track_error_mm"] == pytest.approx(0.2)
    assert d["steps_right"] == pytest.approx(0.1) and d["reached_goal"] == 1.0
    assert d["waypoint_arrival_s"] == math.inf and "avg_command_velocity_error_mm_s" not in d
    assert relative_difference({"x": 0.0, "w": [1.0, 4.0]}, {"x": 0.0, "w": [1.0, 5.0]}) == {
        "x": 0.0, "w": pytest.approx(0.2),
    }  # fmt: skip
