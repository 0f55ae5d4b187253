"""Runs you can export, compare, reproduce and bring in over REST: the MCAP log, the comparison,
scenarios in and out of runs and the scene, and evaluation of a recorded trajectory."""

from __future__ import annotations

import csv
import io
import json
from dataclasses import asdict

import numpy as np
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

from hilare_core.cli import run as cli_run
from hilare_core.controllers import Controller
from hilare_core.disturbance import PROFILES
from hilare_core.simulate import simulate


def _csv_columns(text: str) -> dict[str, np.ndarray]:
    rows = list(csv.DictReader(io.StringIO(text)))
    return {key: np.array([float(r[key]) for r in rows]) for key in rows[0]}


def _done(client, submit, wait_for_status, **body) -> dict:
    return wait_for_status(client, submit(client, **body)["url"], "done")


def test_the_mcap_log_has_the_csv_logs_poses_and_the_runs_obstacles(
    client, submit, wait_for_status
):
    obstacles = [{"polygon": [[300.0, 300.0], [400.0, 300.0], [400.0, 400.0]]}]
    scenario = {
        "format_version": 1,
        "bounds": [0.0, 0.0, 1000.0, 800.0],
        "obstacles": obstacles,
        "waypoints": [[200.0, 200.0], [600.0, 200.0], [600.0, 500.0]],
    }
    record = _done(client, submit, wait_for_status, scenario=scenario)
    assert record["logs"]["mcap"] == f"{record['url']}/log.mcap"
    response = client.get(record["logs"]["mcap"])
    assert response.status_code == 200
    assert response.headers["content-type"] == "application/octet-stream"
    log = _csv_columns(client.get(record["logs"]["csv"]).text)

    reader = make_reader(io.BytesIO(response.content), decoder_factories=[DecoderFactory()])
    poses = [(m.log_time, d) for _, _, m, d in reader.iter_decoded_messages("/pose/estimated")]
    assert len(poses) == record["log_rows"] == len(log["t_s"])
    assert [t for t, _ in poses] == np.round(log["t_s"] * 1e9).astype(np.int64).tolist()
    np.testing.assert_allclose([p.pose.position.x * 1000 for _, p in poses], log["x_mm"], 1e-11)
    np.testing.assert_allclose([p.pose.position.y * 1000 for _, p in poses], log["y_mm"], 1e-11)
    reader = make_reader(io.BytesIO(response.content), decoder_factories=[DecoderFactory()])
    [(_, _, _, scene)] = reader.iter_decoded_messages("/scene/path")
    [entity] = [e for e in scene.entities if e.id == "obstacles"]
    corners = [(round(p.x * 1000, 6), round(p.y * 1000, 6)) for p in entity.lines[0].points]
    assert set(corners) == {(300.0, 300.0), (400.0, 300.0), (400.0, 400.0)}
    # A second download is the same file (written once, on first use).
    assert client.get(record["logs"]["mcap"]).content == response.content


def test_compare_gives_each_metric_and_its_difference_from_the_first_run(
    client, submit, wait_for_status
):
    a = _done(client, submit, wait_for_status, waypoints=[[0, 0], [300, 0]])
    b = _done(client, submit, wait_for_status, waypoints=[[0, 0], [300, 0]], params={"k2": 0.01})
    c = _done(client, submit, wait_for_status, preset="step")
    response = client.get(f"/api/runs/compare?ids={a['id']},{b['id']},{c['id']}")
    assert response.status_code == 200, response.text
    table = response.json()
    assert table["runs"] == [a["id"], b["id"], c["id"]] and table["reference"] == a["id"]
    for key in ("avg_cross_track_error_mm", "duration_s", "distance_travelled_mm"):
        values = [r["metrics"][key] for r in (a, b, c)]
        row = table["metrics"][key]
        assert row["values"] == values
        assert row["difference"] == [v - values[0] for v in values]
    assert table["metrics"]["reached_goal"]["difference"] is None


def test_compare_refuses_unknown_ids_and_fewer_than_two(client, submit, wait_for_status):
    a = _done(client, submit, wait_for_status, waypoints=[[0, 0], [100, 0]])
    missing = client.get(f"/api/runs/compare?ids={a['id']},nope")
    assert missing.status_code == 404 and "nope" in missing.json()["detail"]
    one = client.get(f"/api/runs/compare?ids={a['id']}")
    assert one.status_code == 422 and one.json()["detail"].startswith("ids: ")
    assert client.get("/api/runs/compare").status_code == 422


def test_scenario_to_run_to_scenario(client, submit, wait_for_status, capsys, tmp_path):
    scenario = {
        "format_version": 1,
        "name": "",
        "bounds": [0.0, 0.0, 900.0, 700.0],
        "obstacles": [{"circle": [450.0, 350.0, 40.0]}],
        "waypoints": [[100.0, 100.0], [500.0, 120.0], [520.0, 420.0]],
        "start_pose": [90.0, 95.0, 0.1],
        "params": {"k2": 2.5, "v_r_mm_s": 35.0},
        "robot": {"track_width_mm": 54.0},
        "disturbance": "experiment",
        "seed": 7,
        "velocity_window_s": 0.1,
    }
    record = _done(client, submit, wait_for_status, scenario=scenario)
    assert record["seed"] == 7 and record["disturbance"] == asdict(PROFILES["experiment"])
    assert record["waypoints"] == scenario["waypoints"]
    assert record["params"]["k2"] == 2.5 and record["params"]["track_width_mm"] == 54.0
    back = client.get(f"{record['url']}/scenario").json()
    for key in ("bounds", "obstacles", "waypoints", "start_pose", "velocity_window_s"):
        assert back[key] == scenario[key], key
    assert back["params"]["k2"] == 2.5 and back["params"]["v_r_mm_s"] == 35.0
    assert back["params"]["k1"] == 0.0247  # the paper's, not given
    assert back["robot"]["track_width_mm"] == 54.0
    assert back["seed"] == 7 and back["disturbance"] == asdict(PROFILES["experiment"])
    # The returned scenario makes the same run, and `hilare simulate --scenario` agrees.
    again = _done(client, submit, wait_for_status, scenario=back)
    assert again["metrics"] == record["metrics"]
    path = tmp_path / "scenario.json"
    path.write_text(json.dumps(back))
    assert cli_run(["simulate", "--scenario", str(path), "--json"]) == 0
    assert json.loads(capsys.readouterr().out) == record["metrics"]


def test_a_scenario_excludes_the_path_fields_and_errors_name_its_keys(client):
    ok = {"format_version": 1, "waypoints": [[0, 0], [100, 0]]}
    both = client.post("/api/runs", json={"scenario": ok, "preset": "so"})
    assert both.status_code == 422 and both.json()["detail"].startswith("preset: ")
    cases = {
        "scenario.params.k9": {**ok, "params": {"k9": 1.0}},
        "scenario.format_version": {**ok, "format_version": 99},
        "scenario.colour": {**ok, "colour": "red"},
        "scenario.controller.name": {**ok, "controller": {"name": "stanley"}},
        "scenario.controller.lookahead_mm": {
            **ok,
            "controller": {"name": "pure_pursuit", "lookahead_mm": -1},
        },
    }
    for field, document in cases.items():
        response = client.post("/api/runs", json={"scenario": document})
        assert response.status_code == 422, field
        assert response.json()["detail"].startswith(f"{field}: "), response.text


def test_a_scenarios_controller_drives_the_run(client, wait_for_status):
    law = {"name": "pure_pursuit", "lookahead_mm": 70.0}
    document = {"format_version": 1, "waypoints": [[0, 0], [300, 0]], "controller": law}
    run = client.post("/api/runs", json={"scenario": document}).json()
    record = wait_for_status(client, run["url"], "done")
    assert record["controller"] == law
    expected = simulate(
        [[0, 0], [300, 0]], controller=Controller("pure_pursuit", {"lookahead_mm": 70.0})
    )
    assert record["metrics"] == expected.metrics


def test_the_scene_as_a_scenario_and_back(client):
    scene = {
        "waypoints": [[100.0, 100.0], [400.0, 100.0], [400.0, 300.0]],
        "start_pose": None,
        "obstacles": [{"polygon": [[200.0, 200.0], [300.0, 200.0], [300.0, 260.0]]}],
        "bounds": [0.0, 0.0, 1000.0, 1500.0],
    }
    assert client.put("/api/scene", json=scene).status_code == 200
    document = client.get("/api/scene/scenario").json()
    assert document["format_version"] == 1
    assert {k: document.get(k) for k in ("waypoints", "obstacles", "bounds")} == {
        k: scene[k] for k in ("waypoints", "obstacles", "bounds")
    }
    assert document["params"]["d_t_mm"] == 27.0  # the Gains tab shows the paper's
    loaded = {
        **document,
        "waypoints": [[0.0, 0.0], [250.0, 0.0]],
        "start_pose": [0.0, 0.0, 0.5],
        "params": {"d_t_mm": 15.0},
    }
    answer = client.put("/api/scene/scenario", json=loaded)
    assert answer.status_code == 200, answer.text
    assert answer.json()["params"]["d_t_mm"] == 15.0
    assert client.get("/api/scene").json() == {
        **scene,
        "waypoints": [[0.0, 0.0], [250.0, 0.0]],
        "start_pose": [0.0, 0.0, 0.5],
    }
    bad = client.put("/api/scene/scenario", json={**loaded, "robot": {"wheels": 3}})
    assert bad.status_code == 422 and bad.json()["detail"].startswith("scenario.robot.wheels: ")


def test_evaluate_equals_the_cli_for_the_same_file(client, capsys, tmp_path):
    # A camera-like log: a 100 Hz, slightly irregular sampling of a straight run with a wobble.
    t = np.cumsum(np.full(400, 0.01) + 0.002 * np.sin(np.arange(400)))
    x, y = 40.0 * t, 3.0 * np.sin(t)
    text = "t_s,x_mm,y_mm\n" + "".join(
        f"{a!r},{b!r},{c!r}\n" for a, b, c in zip(t.tolist(), x.tolist(), y.tolist(), strict=True)
    )
    (tmp_path / "log.csv").write_text(text)
    waypoints = [[0.0, 0.0], [80.0, 0.0], [150.0, 0.0]]
    (tmp_path / "path.json").write_text(json.dumps({"waypoints": waypoints}))
    code = cli_run(
        ["evaluate", "--trajectory", str(tmp_path / "log.csv"), "--waypoints",
         str(tmp_path / "path.json"), "--start", "0", "0", "0", "--set", "d_t_mm=10", "--json"]
    )  # fmt: skip
    assert code == 0
    expected = json.loads(capsys.readouterr().out)
    body = {"waypoints": waypoints, "start_pose": [0, 0, 0], "params": {"d_t_mm": 10.0}}
    as_csv = client.post("/api/evaluate", json={**body, "trajectory_csv": text})
    assert as_csv.status_code == 200, as_csv.text
    assert as_csv.json() == expected
    columns = {"t_s": t.tolist(), "x_mm": x.tolist(), "y_mm": y.tolist()}
    as_columns = client.post("/api/evaluate", json={**body, "trajectory": columns})
    assert as_columns.json() == expected
    assert expected["reached_goal"] is True  # 40 mm/s × ~4 s passes the goal


def test_evaluate_of_a_runs_log_gives_the_runs_metrics(client, submit, wait_for_status):
    path, start = [[0.0, 0.0], [60.0, 0.0], [60.0, 30.0]], [0.0, -5.0, 0.2]
    record = _done(client, submit, wait_for_status, waypoints=path, start_pose=start)
    text = client.get(record["logs"]["csv"]).text
    assert len(text) < 1_000_000  # under the server's body limit
    response = client.post(
        "/api/evaluate", json={"trajectory_csv": text, "waypoints": path, "start_pose": start}
    )
    assert response.status_code == 200, response.text
    metrics = response.json()
    for key in ("avg_cross_track_error_mm", "max_cross_track_error_mm", "duration_s"):
        assert abs(metrics[key] - record["metrics"][key]) <= 1e-6 * abs(record["metrics"][key])
    assert metrics["reached_goal"] is record["metrics"]["reached_goal"] is True


def test_evaluate_errors_name_the_field(client):
    columns = {"t_s": [0.0, 1.0, 1.0], "x_mm": [0.0, 1.0, 2.0], "y_mm": [0.0, 0.0, 0.0]}
    body = {"trajectory": columns, "waypoints": [[0, 0], [10, 0]]}
    cases = {
        "trajectory.t_s[2]": body,
        "trajectory": {"waypoints": [[0, 0], [10, 0]]},
        "params.k1": {**body, "params": {"k1": 1.0}},
        "waypoints": {"trajectory": {**columns, "t_s": [0.0, 1.0, 2.0]}},
    }
    for field, request in cases.items():
        response = client.post("/api/evaluate", json=request)
        assert response.status_code == 422, field
        assert response.json()["detail"].startswith(f"{field}: "), response.text
