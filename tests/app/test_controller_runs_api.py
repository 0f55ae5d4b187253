"""POST /api/runs with a `controller`: the law is stored, returned, simulated and logged."""

from __future__ import annotations

import pytest

from hilare_core.controllers import Controller
from hilare_core.simulate import simulate

L_PATH = [[0.0, 0.0], [150.0, 0.0], [150.0, 150.0]]


def test_a_run_of_another_law_stores_it_and_has_its_metrics(client, submit, wait_for_status):
    law = {"name": "pure_pursuit", "lookahead_mm": 50.0}
    created = submit(client, waypoints=L_PATH, controller=law)
    record = wait_for_status(client, created["url"], "done")
    assert record["controller"] == law
    expected = simulate(L_PATH, controller=Controller("pure_pursuit", {"lookahead_mm": 50.0}))
    assert record["metrics"] == expected.metrics
    kanayama = simulate(L_PATH).metrics
    assert record["metrics"]["avg_cross_track_error_mm"] != kanayama["avg_cross_track_error_mm"]
    log = client.get(f"{created['url']}/log.json").json()
    assert log["controller"] == law


def test_a_law_by_name_gets_its_default_parameters_and_kanayama_is_the_default(
    client, submit, wait_for_status
):
    named = submit(client, waypoints=L_PATH, controller="turn_then_go")
    plain = submit(client, waypoints=L_PATH)
    record = wait_for_status(client, named["url"], "done")
    assert record["controller"] == {
        "name": "turn_then_go",
        "heading_tolerance_rad": 0.05,
        "turn_gain_1_s": 5.0,
        "heading_gain_1_s": 2.0,
        "switch_dist_mm": 2.0,
    }
    assert wait_for_status(client, plain["url"], "done")["controller"] == {"name": "kanayama"}


@pytest.mark.parametrize(
    ("controller", "detail"),
    [
        ("bang_bang", "controller.name: must be one of kanayama, "),
        ({"lookahead_mm": 40.0}, "controller.name: is required"),
        ({"name": "pure_pursuit", "k1": 1.0}, "controller.k1: is not a parameter of pure_pursuit"),
        ({"name": "pure_pursuit", "lookahead_mm": 0.0}, "controller.lookahead_mm: must be in (0,"),
        ({"name": "turn_then_go", "turn_gain_1_s": "fast"}, "controller.turn_gain_1_s:"),
    ],
)
def test_a_bad_controller_is_a_422_naming_the_field(client, controller, detail):
    response = client.post("/api/runs", json={"waypoints": L_PATH, "controller": controller})
    assert response.status_code == 422, response.text
    assert response.json()["detail"].startswith(detail), response.json()
    assert client.get("/api/runs").json()["total"] == 0
