"""Tuning each control law over its own bounds, and the knee of a front."""

import json
import math

import numpy as np
import pytest

from hilare_core.controller import ControllerParams
from hilare_core.controllers import CONTROLLERS, Controller
from hilare_core.errors import InputError
from hilare_core.presets import get_preset
from hilare_core.simulate import simulate
from hilare_core.tuning import knee_point, run_tuning

L_PATH = np.array([[0.0, 0.0], [150.0, 0.0], [150.0, 150.0]])


def _point(cte, vel):
    return {"params": {}, "objectives": {"cte": cte, "vel": vel}}


def test_knee_is_the_point_furthest_below_the_line_through_the_extremes():
    front = [_point(0.0, 10.0), _point(2.0, 3.0), _point(5.0, 1.0), _point(10.0, 0.0)]
    # Scaled: (0, 1), (0.2, 0.3), (0.5, 0.1), (1, 0); the line x + y = 1; distances below it
    # (1 - x - y) / sqrt(2): 0, 0.5 / sqrt(2), 0.4 / sqrt(2), 0.
    assert knee_point(front) is front[1]
    assert knee_point([front[2]]) is front[2]
    assert knee_point([front[0], front[3]]) in (front[0], front[3])


@pytest.mark.parametrize("name", ["pure_pursuit", "regulated_pure_pursuit", "turn_then_go"])
def test_a_controllers_front_varies_its_own_fields_within_its_bounds(name):
    spec = CONTROLLERS[name]
    result = run_tuning([L_PATH], evaluations=48, particles=12, controller=name)
    assert result.controller == name and result.front
    assert result.as_dict()["controller"] == name
    bounds = spec.tuning_bounds()
    for point in result.front:
        assert list(point["params"]) == list(spec.tuned)
        for field, value in point["params"].items():
            low, high = bounds[field]
            assert low <= value <= high
        own = {k: v for k, v in point["params"].items() if k in spec.parameter_names}
        rest = {k: v for k, v in point["params"].items() if k not in own}
        run = simulate(
            L_PATH, params=ControllerParams(**rest), controller=Controller(name, own)
        ).metrics
        assert run["reached_goal"]
        for metric, value in point["objectives"].items():
            assert run[metric] == value


def test_bounds_are_checked_against_the_controllers_fields():
    with pytest.raises(InputError) as exc:
        run_tuning([L_PATH], evaluations=8, particles=4, controller="pure_pursuit",
                   bounds={"k1": (0, 1)})  # fmt: skip
    assert exc.value.field == "bounds.k1"
    with pytest.raises(InputError) as exc:
        run_tuning([L_PATH], evaluations=8, particles=4, controller="pure_pursuit",
                   bounds={"lookahead_mm": (-5, 50)})  # fmt: skip
    assert exc.value.field == "bounds.lookahead_mm"


def test_cli_tune_a_controller_pick_the_knee_and_simulate_it(cli, tmp_path):
    pick_file = tmp_path / "params.json"
    code, out, err = cli(
        "tune", "--preset", "rectangle", "--controller", "pure_pursuit", "--evaluations", "24",
        "--particles", "8", "--pick", "knee", "--pick-out", str(pick_file), "--json",
    )  # fmt: skip
    assert code == 0, err
    printed = json.loads(out)
    assert printed["controller"] == "pure_pursuit" and printed["paper_point"] is None
    picked = json.loads(pick_file.read_text())
    assert picked["controller"] == "pure_pursuit"
    assert knee_point(printed["front"]) == printed["picked"]
    code, out, _ = cli("simulate", "--preset", "rectangle", "--params", str(pick_file), "--json")
    metrics = json.loads(out)
    assert code == 0
    assert {k: metrics[k] for k in picked["objectives"]} == picked["objectives"]
    # The simulate run is the pure-pursuit one: the same look-ahead through --set agrees.
    look = picked["params"]["lookahead_mm"]
    preset = get_preset("rectangle")
    direct = simulate(
        preset.waypoints,
        start_pose=preset.start_pose,
        params=ControllerParams(
            v_max_mm_s=picked["params"]["v_max_mm_s"],
            omega_max_rad_s=picked["params"]["omega_max_rad_s"],
        ),
        controller=Controller("pure_pursuit", {"lookahead_mm": look}),
    )
    assert math.isclose(direct.metrics["duration_s"], metrics["duration_s"], abs_tol=0)


def test_cli_refuses_a_parameter_of_another_controller(cli):
    code, _, err = cli("simulate", "--preset", "step", "--set", "lookahead_mm=50")
    assert code == 2 and err.startswith("error: lookahead_mm:") and err.count("\n") == 1
