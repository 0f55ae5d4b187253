"""Access checks through the real app: Host names, Origin of state-changing requests and of
the scene websocket, the token (Bearer header, login cookie), the relay's message allow-list
and connection cap, and `hilare serve` refusing to listen off loopback without a token."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import threading

import msgspec
import pytest
import viser
from fastapi.testclient import TestClient
from starlette.websockets import WebSocketDisconnect
from viser import _messages

from app.main import create_app
from app.settings import Settings

HILARE = [sys.executable, "-c", "from hilare_core.cli import main; main()"]
PROTOCOL = f"viser-v{viser.__version__}"
EVIL = "http://evil.example"
RUN = {"waypoints": [[0, 0], [300, 0]]}


def _free_port() -> str:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return str(sock.getsockname()[1])


def _total_runs(client: TestClient) -> int:
    return client.get("/api/runs").json()["total"]


def _refused_websocket(client: TestClient, **headers) -> int:
    """The close code of a websocket the server refuses before accepting it."""
    with pytest.raises(WebSocketDisconnect) as refused:
        with client.websocket_connect("/", subprotocols=[PROTOCOL], headers=headers):
            pass
    return refused.value.code


# Host ----------------------------------------------------------------------------------------


def test_a_foreign_host_header_is_refused_with_400_and_stores_nothing(client):
    answer = client.post("/api/runs", json=RUN, headers={"Host": "evil.example"})
    assert answer.status_code == 400
    assert answer.json()["detail"].startswith("Host: evil.example")
    assert client.get("/api/health", headers={"Host": "evil.example:8000"}).status_code == 400
    assert _refused_websocket(client, host="evil.example") == 1008
    assert _total_runs(client) == 0


@pytest.mark.parametrize("host", ["127.0.0.1:8000", "localhost", "LOCALHOST.:80", "[::1]:8000"])
def test_loopback_host_names_are_served(client, host):
    assert client.get("/api/health", headers={"Host": host}).status_code == 200


def test_the_configured_host_and_extra_names_are_served(tmp_path):
    settings = Settings(data_dir=tmp_path, host="10.1.2.3", token="t", allowed_hosts=["lab-pc"])
    auth = {"Authorization": "Bearer t"}
    with TestClient(create_app(settings), headers=auth) as client:
        assert client.get("/api/health", headers={"Host": "10.1.2.3:8000"}).status_code == 200
        assert client.get("/api/health", headers={"Host": "lab-pc:8000"}).status_code == 200
        assert client.get("/api/health", headers={"Host": "10.1.2.4"}).status_code == 400


# Origin --------------------------------------------------------------------------------------


def test_state_changing_requests_from_a_foreign_origin_are_refused(client, submit, wait_for_status):
    run = submit(client, **RUN)
    wait_for_status(client, run["url"], "done")
    foreign = {"Origin": EVIL}
    answer = client.post("/api/runs", json=RUN, headers=foreign)
    assert answer.status_code == 403 and answer.json()["detail"].startswith(f"Origin: {EVIL}")
    assert client.delete(run["url"], headers=foreign).status_code == 403
    form = {**foreign, "Content-Type": "application/x-www-form-urlencoded"}
    assert client.post(f"{run['url']}/cancel", headers=form).status_code == 403
    assert (
        client.put("/api/scene", json={"waypoints": [[1, 2]]}, headers=foreign).status_code == 403
    )
    # nothing changed: one run, still there, the scene still empty
    assert _total_runs(client) == 1
    assert client.get(run["url"]).status_code == 200
    assert client.get("/api/scene").json()["waypoints"] == []


def test_a_cross_site_request_without_origin_is_refused(client):
    answer = client.post("/api/runs", json=RUN, headers={"Sec-Fetch-Site": "cross-site"})
    assert answer.status_code == 403
    assert _total_runs(client) == 0


def test_same_origin_scripts_and_reads_are_allowed(client):
    assert client.post("/api/runs", json=RUN, headers={"Origin": "http://testserver"}).is_success
    assert client.post("/api/runs", json=RUN).status_code == 201  # a script: no Origin
    assert client.get("/api/runs", headers={"Origin": EVIL}).status_code == 200  # no CORS
    assert _total_runs(client) == 2


def test_configured_origins_may_change_state(tmp_path):
    settings = Settings(data_dir=tmp_path, allowed_origins=["http://notebook.lab:8888/"])
    with TestClient(create_app(settings)) as client:
        ok = client.post("/api/runs", json=RUN, headers={"Origin": "http://notebook.lab:8888"})
        assert ok.status_code == 201
        other = client.post("/api/runs", json=RUN, headers={"Origin": "http://notebook.lab:8889"})
        assert other.status_code == 403


def test_the_scene_websocket_refuses_a_foreign_origin_and_accepts_its_own(client):
    assert _refused_websocket(client, origin=EVIL) == 1008
    assert _refused_websocket(client, origin="null") == 1008
    with client.websocket_connect(
        "/", subprotocols=[PROTOCOL], headers={"origin": "http://testserver"}
    ) as socket:
        assert socket.accepted_subprotocol == PROTOCOL


# Token ---------------------------------------------------------------------------------------


@pytest.fixture
def locked(tmp_path):
    """A client of an app with the token "s3cret" (it sends no token by itself)."""
    with TestClient(create_app(Settings(data_dir=tmp_path, token="s3cret"))) as client:
        yield client


def test_with_a_token_every_request_needs_it(locked):
    for method, path in (("get", "/api/health"), ("get", "/"), ("get", "/api/runs")):
        answer = locked.request(method, path)
        assert answer.status_code == 401, path
        assert answer.headers["www-authenticate"] == "Bearer"
    assert locked.post("/api/runs", json=RUN).status_code == 401
    wrong = {"Authorization": "Bearer s3cre"}
    assert locked.get("/api/health", headers=wrong).status_code == 401
    right = {"Authorization": "Bearer s3cret"}
    assert locked.get("/api/health", headers=right).status_code == 200
    assert locked.post("/api/runs", json=RUN, headers=right).status_code == 201
    assert _refused_websocket(locked) == 1008


def test_the_login_url_sets_a_strict_http_only_cookie_that_opens_everything(locked):
    assert locked.get("/login?token=wrong", follow_redirects=False).status_code == 401
    assert "hilare_session" not in locked.cookies
    login = locked.get("/login?token=s3cret", follow_redirects=False)
    assert login.status_code == 303 and login.headers["location"] == "/"
    cookie = login.headers["set-cookie"].lower()
    assert "httponly" in cookie and "samesite=strict" in cookie
    assert "s3cret" not in cookie  # the cookie holds a value derived from the token
    assert locked.get("/api/health").status_code == 200
    assert locked.get("/").status_code == 200
    with locked.websocket_connect("/", subprotocols=[PROTOCOL]) as socket:
        assert socket.accepted_subprotocol == PROTOCOL


# Relay ---------------------------------------------------------------------------------------


def _camera_message(x: float) -> bytes:
    """A client -> server ViewerCameraMessage as the browser encodes it (plain msgpack)."""
    return msgspec.msgpack.encode(
        {
            "type": "ViewerCameraMessage",
            "wxyz": [1.0, 0.0, 0.0, 0.0],
            "position": [x, 0.0, 1.0],
            "fov": 1.0,
            "near": 0.01,
            "far": 100.0,
            "image_height": 480,
            "image_width": 640,
            "look_at": [0.0, 0.0, 0.0],
            "up_direction": [0.0, 0.0, 1.0],
        }
    )


def test_the_relay_never_forwards_a_share_url_request(client):
    websock = client.app.state.scene.server._websock_server
    received: list[str] = []
    camera_seen = threading.Event()

    def record(_client_id, message) -> None:
        received.append(type(message).__name__)
        if isinstance(message, _messages.ViewerCameraMessage) and message.position[0] == 7.5:
            camera_seen.set()

    # viser's own share handlers are replaced first: if the relay ever let the request through,
    # the test must fail without opening a public tunnel
    for message_cls in (_messages.ShareUrlRequest, _messages.ShareUrlDisconnect):
        websock.unregister_handler(message_cls)
    for message_cls in (
        *(_messages.ShareUrlRequest, _messages.ShareUrlDisconnect),
        _messages.ViewerCameraMessage,
    ):
        websock.register_handler(message_cls, record)
    with client.websocket_connect("/", subprotocols=[PROTOCOL]) as socket:
        socket.send_bytes(msgspec.msgpack.encode({"type": "ShareUrlRequest"}))
        socket.send_bytes(msgspec.msgpack.encode({"type": "ShareUrlDisconnect"}))
        socket.send_bytes(b"\xc1 not msgpack")
        socket.send_bytes(_camera_message(7.5))
        # messages of one connection are handled in order: once the camera message is seen,
        # the share request before it would have been
        assert camera_seen.wait(30), received
    assert "ShareUrlRequest" not in received and "ShareUrlDisconnect" not in received


def test_the_relay_caps_open_connections_and_frees_a_slot_on_close(tmp_path):
    settings = Settings(data_dir=tmp_path, max_websockets=2)
    with TestClient(create_app(settings)) as client:
        with client.websocket_connect("/", subprotocols=[PROTOCOL]) as first:
            first.receive_bytes()
            with client.websocket_connect("/", subprotocols=[PROTOCOL]) as second:
                second.receive_bytes()
                assert _refused_websocket(client) == 1008
        with client.websocket_connect("/", subprotocols=[PROTOCOL]) as again:
            assert again.accepted_subprotocol == PROTOCOL


# hilare serve --------------------------------------------------------------------------------


def test_serve_refuses_to_listen_off_loopback_without_a_token(tmp_path):
    done = subprocess.run(
        [
            *HILARE,
            "serve",
            "--host",
            "0.0.0.0",
            "--port",
            _free_port(),
            "--data-dir",
            str(tmp_path),
        ],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert done.returncode == 2, done.stderr
    assert done.stderr.count("\n") == 1
    assert done.stderr.startswith("error: --token: required to listen on 0.0.0.0")
    assert done.stdout == ""


def test_serve_with_a_token_off_loopback_warns_and_prints_the_login_url(tmp_path):
    server = subprocess.Popen(
        [
            *HILARE,
            "serve",
            "--host",
            "0.0.0.0",
            "--port",
            _free_port(),
            "--data-dir",
            str(tmp_path),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "HILARE_TOKEN": "tok en/1"},
    )
    try:
        lines = [server.stdout.readline() for _ in range(3)]
    finally:
        server.send_signal(signal.SIGTERM)
        server.communicate(timeout=60)
    assert lines[0].startswith("warning: listening on 0.0.0.0: reachable from other machines")
    assert lines[1].startswith("Hilare is running at http://0.0.0.0:")
    assert lines[2].rstrip().endswith("/login?token=tok%20en/1"), lines
