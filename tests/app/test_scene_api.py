"""GET/PUT /api/scene, the client page at / and the websocket relay to viser, through the app."""

from __future__ import annotations

import socket

import pytest
import viser
from fastapi.testclient import TestClient

from app.main import create_app
from hilare_core.presets import get_preset

SCENE = {
    "waypoints": [[200, 200], [600, 200], [600, 500]],
    "start_pose": [200, 200, 0.0],
    "obstacles": [{"polygon": [[300, 300], [400, 300], [400, 400]]}, {"circle": [800, 900, 40]}],
    "bounds": [0, 0, 1000, 1500],
}


def test_the_scene_starts_empty_on_the_default_platform(client):
    assert client.get("/api/scene").json() == {
        "waypoints": [],
        "start_pose": None,
        "obstacles": [],
        "bounds": [0, 0, 1000, 1500],
    }


def test_put_replaces_the_scene_and_the_browser_model(client):
    answer = client.put("/api/scene", json=SCENE)
    assert answer.status_code == 200, answer.text
    assert answer.json() == SCENE
    assert client.get("/api/scene").json() == SCENE
    state = client.app.state.scene.model.snapshot()
    assert state.waypoints == ((200, 200), (600, 200), (600, 500))
    assert len(state.obstacle_map.obstacles) == 2
    # Optional fields take their defaults.
    minimal = client.put("/api/scene", json={"waypoints": [[1, 2]]}).json()
    assert minimal == {**SCENE, "waypoints": [[1, 2]], "start_pose": None, "obstacles": []}


def test_the_scene_feeds_a_run_request_unchanged(client, submit, wait_for_status):
    client.put("/api/scene", json=SCENE)
    scene = client.get("/api/scene").json()
    run = submit(client, waypoints=scene["waypoints"], start_pose=scene["start_pose"])
    record = wait_for_status(client, run["url"], "done")
    assert record["waypoints"] == scene["waypoints"]
    plan = client.post(
        "/api/plan",
        json={
            "map": {"bounds": scene["bounds"], "obstacles": scene["obstacles"]},
            "start": scene["waypoints"][0],
            "goal": scene["waypoints"][-1],
        },
    )
    assert plan.status_code == 200, plan.text


def test_bad_scenes_get_422_naming_the_field_and_change_nothing(client):
    client.put("/api/scene", json=SCENE)
    for body, field in [
        ({**SCENE, "waypoints": [[1, "x"]]}, "waypoints[0][1]"),
        ({**SCENE, "waypoints": [["10", "20"]]}, "waypoints[0][0]"),
        ({**SCENE, "bounds": [0, 0, "1000", 1500]}, "bounds[2]"),
        ({**SCENE, "waypoints": [[1e9, 2]]}, "waypoints[0][0]"),
        ({**SCENE, "start_pose": [1, 2]}, "start_pose"),
        ({**SCENE, "obstacles": [{"circle": [990, 900, 50]}]}, "obstacles[0]"),
        ({**SCENE, "obstacles": [{"polygon": [[0, 0], [9, 9], [9, 0], [0, 9]]}]}, "obstacles[0]"),
        ({**SCENE, "bounds": [0, 0, -5, 10]}, "bounds"),
        ({**SCENE, "colour": "red"}, "colour"),
        ({"start_pose": None}, "waypoints"),
    ]:
        answer = client.put("/api/scene", json=body)
        assert answer.status_code == 422, (body, answer.text)
        assert answer.json()["detail"].startswith(field), (field, answer.json())
    assert client.get("/api/scene").json() == SCENE


def test_the_client_page_is_served_at_the_root_and_the_landing_page_at_runs(client):
    page = client.get("/")
    assert page.status_code == 200
    assert page.headers["content-type"].startswith("text/html")
    assert "<title>Hilare</title>" in page.text
    landing = client.get("/runs")
    assert landing.status_code == 200 and 'href="/"' in landing.text


def test_the_websocket_relay_reaches_viser_with_its_subprotocol(client):
    protocol = f"viser-v{viser.__version__}"
    with client.websocket_connect("/", subprotocols=[protocol]) as socket:
        assert socket.accepted_subprotocol == protocol
        first = socket.receive_bytes()  # viser's scene replay, zstd-compressed msgpack
        assert len(first) > 100


def test_viser_listens_on_loopback_only(client):
    server = client.app.state.scene.server
    assert server.get_host() == "127.0.0.1"
    assert server.get_port() == client.app.state.scene.port > 0


def test_loading_a_preset_in_the_browser_model_shows_in_get(client):
    client.app.state.scene.model.load_preset("prm")
    scene = client.get("/api/scene").json()
    preset = get_preset("prm")
    assert scene["waypoints"] == preset.waypoints.tolist()
    assert scene["obstacles"] == preset.map["obstacles"]


def test_a_busy_viser_port_fails_the_startup(settings):
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        app = create_app(settings.model_copy(update={"viser_port": port}))
        with pytest.raises(RuntimeError, match=f"127.0.0.1:{port}"), TestClient(app):
            pass
