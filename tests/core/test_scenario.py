"""Scenario files: round trip scenario → run → scenario, defaults, errors naming the key,
the presets as shipped scenario files."""

import json
import math

import numpy as np
import pytest

from hilare_core.controller import ControllerParams
from hilare_core.controllers import Controller
from hilare_core.disturbance import DisturbanceProfile
from hilare_core.errors import InputError
from hilare_core.maps import parse_map
from hilare_core.planner import plan_path
from hilare_core.presets import get_preset, preset_names, preset_scenario
from hilare_core.robot import RobotSpec
from hilare_core.scenario import (
    Scenario,
    load_scenario,
    parse_scenario,
    parse_scenario_json,
    save_scenario,
    scenario_document,
)
from hilare_core.simulate import simulate

DOCUMENT = {
    "format_version": 1,
    "name": "l-turn",
    "description": "one left turn past a box",
    "bounds": [0.0, 0.0, 800.0, 600.0],
    "obstacles": [
        {"polygon": [[500.0, 50.0], [700.0, 50.0], [700.0, 150.0]]},
        {"circle": [200.0, 400.0, 40.0]},
    ],  # fmt: skip
    "waypoints": [[100.0, 100.0], [400.0, 100.0], [400.0, 400.0]],
    "start_pose": [100.0, 110.0, 0.1],
    "params": {**ControllerParams().__dict__, "k1": 0.5, "v_max_mm_s": 60.0},
    "controller": {"name": "pure_pursuit", "lookahead_mm": 60.0},
    "robot": {**RobotSpec().__dict__, "track_width_mm": 56.0},
    "disturbance": {**DisturbanceProfile().__dict__, "slip_sigma": 0.02, "camera_rate_hz": 25.0},
    "seed": 11,
    "velocity_window_s": 0.1,
}


def test_round_trip_scenario_run_scenario():
    scenario = parse_scenario(json.loads(json.dumps(DOCUMENT)))
    result = scenario.simulate()
    expected = simulate(
        [[100, 100], [400, 100], [400, 400]],
        start_pose=(100, 110, 0.1),
        params=ControllerParams(k1=0.5, v_max_mm_s=60),
        robot=RobotSpec(track_width_mm=56),
        velocity_window_s=0.1,
        disturbance=DisturbanceProfile(slip_sigma=0.02, camera_rate_hz=25.0),
        seed=11,
        controller=Controller("pure_pursuit", {"lookahead_mm": 60.0}),
    )
    assert result.metrics == expected.metrics and result.metrics["reached_goal"]
    again = Scenario.from_result(result, scenario.map, scenario.name, scenario.description)
    assert json.loads(json.dumps(scenario_document(again))) == DOCUMENT


def test_a_saved_file_reads_back_the_same(tmp_path):
    scenario = parse_scenario(DOCUMENT)
    path = tmp_path / "s.json"
    save_scenario(scenario, path)
    assert json.loads(path.read_text()) == DOCUMENT
    assert scenario_document(load_scenario(path)) == DOCUMENT


def test_the_cli_saves_the_runs_scenario_and_runs_it_again(cli, tmp_path):
    saved = tmp_path / "so-tuned.json"
    argv = ["simulate", "--preset", "so", "--set", "k1=0.5", "--velocity-window", "0.1"]
    code, first, _ = cli(*argv, "--save-scenario", str(saved), "--json")
    assert code == 0
    document = json.loads(saved.read_text())
    assert document["params"]["k1"] == 0.5 and document["velocity_window_s"] == 0.1
    assert document["name"] == "so" and document["start_pose"][2] == pytest.approx(
        math.atan2(1082 - 1030, 431 - 470)
    )
    code, second, _ = cli("simulate", "--scenario", str(saved), "--json")
    assert code == 0 and json.loads(second) == json.loads(first)
    # options override the file
    code, third, _ = cli("simulate", "--scenario", str(saved), "--set", "k1=0.0247", "--json")
    assert json.loads(third) != json.loads(first)


def test_a_minimal_document_takes_the_defaults():
    scenario = parse_scenario({"format_version": 1, "waypoints": [[0, 0], [300, 0]]})
    assert scenario.params == ControllerParams() and scenario.robot == RobotSpec()
    assert scenario.velocity_window_s == 0.05 and scenario.map is None
    assert scenario.start_pose is None and scenario.resolved_start_pose() == (0.0, 0.0, 0.0)
    assert not scenario.waypoints.flags.writeable
    document = scenario_document(scenario)
    assert "bounds" not in document and "start_pose" not in document and "name" not in document


def _with(**changes):
    document = json.loads(json.dumps(DOCUMENT))
    for key, value in changes.items():
        if value is None:
            del document[key]
        else:
            document[key] = value
    return document


@pytest.mark.parametrize(
    ("document", "field", "words"),
    [
        (_with(format_version=None), "format_version", "is required (1 for this hilare)"),
        (_with(format_version=2), "format_version", "2 is newer than this hilare reads (1)"),
        (_with(format_version="1"), "format_version", "must be a whole number >= 1, got '1'"),
        (_with(format_version=0), "format_version", "must be a whole number >= 1"),
        (_with(colour="red"), "colour", "unknown scenario key; valid keys: format_version,"),
        (_with(params={"k9": 1}), "params.k9", "unknown field; valid fields: k1, k2"),
        (_with(params={"k1": -1}), "params.k1", "must be >= 0"),
        (_with(params={"k1": "x"}), "params.k1", "must be a number"),
        (_with(params=[1]), "params", "must be a JSON object"),
        (_with(robot={"dt_s": 0.003}), "robot.control_period_s", "multiple of dt_s"),
        (_with(robot={"wheels": 3}), "robot.wheels", "unknown field"),
        (_with(bounds=None), "bounds", "is required"),
        (_with(obstacles=[{"square": 1}]), "obstacles[0]", ""),
        (_with(waypoints=None), "waypoints", "is required"),
        (_with(waypoints=[[0, 0]]), "waypoints", "needs at least 2 points"),
        (_with(start_pose=[1, 2]), "start_pose", "must be [x_mm, y_mm, theta_rad]"),
        (_with(velocity_window_s="wide"), "velocity_window_s", "must be a number"),
        (_with(velocity_window_s=-1), "velocity_window_s", "must be > 0"),
        (_with(name=5), "name", "must be a string"),
        (_with(disturbance="bumpy"), "disturbance", "unknown profile 'bumpy'"),
        (_with(disturbance={"slip": 0.1}), "disturbance.slip", "unknown field"),
        (_with(disturbance={"slip_sigma": -0.1}), "disturbance.slip_sigma", "must be"),
        (_with(seed=-1), "seed", "must be in [0, 2^63 - 1]"),
        (_with(controller="stanley"), "controller.name", "must be one of kanayama"),
        (_with(controller={"lookahead_mm": 9}), "controller.name", "is required"),
        (_with(controller={"name": "kanayama", "k9": 1}), "controller.k9", "not a parameter"),
        (
            _with(controller={"name": "pure_pursuit", "lookahead_mm": -1}),
            "controller.lookahead_mm",
            "must be in",
        ),
    ],
)
def test_a_wrong_key_or_version_names_it(document, field, words):
    with pytest.raises(InputError) as caught:
        parse_scenario(document)
    assert caught.value.field == field and words in caught.value.rule


def test_messages_name_the_file_or_the_request_field(cli, tmp_path):
    with pytest.raises(InputError, match=r"^scenario\.params\.k9: unknown field"):
        parse_scenario(_with(params={"k9": 1}), "scenario")
    with pytest.raises(InputError, match=r"^s\.json: is not valid JSON"):
        parse_scenario_json("{", "s.json")
    with pytest.raises(InputError, match=r"^scenario: must be a JSON object"):
        parse_scenario([1])
    path = tmp_path / "new.json"
    path.write_text(json.dumps(_with(format_version=3)))
    code, out, err = cli("simulate", "--scenario", str(path))
    assert code == 2 and out == ""
    expected = f"error: {path} format_version: 3 is newer than this hilare reads (1); upgrade"
    assert err == expected + " hilare\n"


@pytest.mark.parametrize("name", preset_names())
def test_every_preset_is_a_shipped_scenario_file(name):
    scenario = preset_scenario(name)
    preset = get_preset(name)
    assert scenario.name == preset.name == name and scenario.description == preset.description
    assert np.array_equal(scenario.waypoints, preset.waypoints)
    assert preset.start_pose == scenario.resolved_start_pose()
    assert scenario.params == ControllerParams() and scenario.robot == RobotSpec()
    preset.waypoints[0, 0] += 1.0  # a copy: the next caller gets the file's path
    assert get_preset(name).waypoints[0, 0] == scenario.waypoints[0, 0]


def test_the_prm_file_holds_the_seed_0_plan_on_its_map():
    preset = get_preset("prm")
    plan = plan_path(parse_map(preset.map), (200, 200), (700, 1400), seed=0)
    assert np.array_equal(preset.waypoints, plan.waypoints)
    assert len(preset.map["obstacles"]) == 6 and preset.map["bounds"] == [0, 0, 1000, 1500]
    assert [get_preset(n).map for n in ("step", "rectangle", "so")] == [None, None, None]


def test_a_preset_name_that_does_not_exist_lists_the_others():
    with pytest.raises(InputError, match="choose one of step, rectangle, prm, so"):
        preset_scenario("../etc")
