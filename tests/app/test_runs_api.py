"""Batch runs through the REST API: results equal `hilare simulate`, logs, listing, deleting."""

from __future__ import annotations

import json
import math

from hilare_core import __version__
from hilare_core.cli import run as cli_run
from hilare_core.presets import get_preset, preset_names
from hilare_core.results import TRACE_COLUMNS


def simulate_cli(capsys, tmp_path, *args: str) -> tuple[dict, bytes, dict]:
    """(metrics, CSV log bytes, JSON log) of `hilare simulate ARGS`."""
    csv_path, json_path = tmp_path / "cli.csv", tmp_path / "cli.json"
    code = cli_run(
        ["simulate", *args, "--json", "--log-csv", str(csv_path), "--log-json", str(json_path)]
    )
    assert code == 0
    metrics = json.loads(capsys.readouterr().out)
    return metrics, csv_path.read_bytes(), json.loads(json_path.read_text())


def test_batch_preset_run_equals_the_cli(client, submit, wait_for_status, capsys, tmp_path):
    created = submit(client, preset="rectangle")
    assert created["status"] == "queued"
    assert created["url"] == f"/api/runs/{created['id']}"
    record = wait_for_status(client, created["url"], "done")
    metrics, csv_bytes, json_log = simulate_cli(capsys, tmp_path, "--preset", "rectangle")

    assert record["metrics"] == metrics
    csv = client.get(f"{created['url']}/log.csv")
    assert csv.status_code == 200
    assert csv.headers["content-type"].startswith("text/csv")
    lines = csv.text.splitlines()
    assert lines[0] == ",".join(TRACE_COLUMNS)
    assert len(lines) - 1 == record["log_rows"] == round(metrics["duration_s"] / 0.001)
    assert csv.content == csv_bytes
    log = client.get(record["logs"]["json"])
    assert log.headers["content-type"].startswith("application/json")
    assert log.json() == json_log
    assert len(log.json()["columns"]["t_s"]) == record["log_rows"]


def test_batch_run_with_waypoints_pose_and_params_equals_the_cli(
    client, submit, wait_for_status, capsys, tmp_path
):
    waypoints = [[0.0, 0.0], [300.0, 50.0], [350.0, 300.0], [100.0, 250.0]]
    params = {"k2": 2.5, "v_r_mm_s": 35.0, "v_max_mm_s": 38.0, "track_width_mm": 53.0}
    created = submit(
        client,
        waypoints=waypoints,
        start_pose=[-10.0, 5.0, 0.3],
        params=params,
        velocity_window_s=0.1,
    )
    record = wait_for_status(client, created["url"], "done")
    path = tmp_path / "path.json"
    path.write_text(json.dumps({"waypoints": waypoints}))
    sets = [f"--set={name}={value}" for name, value in params.items()]
    metrics, csv_bytes, _ = simulate_cli(
        capsys, tmp_path, "--waypoints", str(path), "--start", "-10", "5", "0.3",
        "--velocity-window", "0.1", *sets,
    )  # fmt: skip
    assert record["metrics"] == metrics
    assert client.get(record["logs"]["csv"]).content == csv_bytes
    assert record["waypoints"] == waypoints
    assert record["start_pose"] == [-10.0, 5.0, 0.3]
    assert record["velocity_window_s"] == 0.1
    assert {name: record["params"][name] for name in params} == params
    assert record["params"]["k1"] == 0.0247  # the paper's default where not set


def test_record_fields(client, submit, wait_for_status):
    created = submit(client, waypoints=[[0, 0], [0, 200]])
    record = wait_for_status(client, created["url"], "done")
    assert record["id"] == created["id"]
    assert record["source"] == "api"
    assert record["realtime"] is False
    assert record["preset"] is None
    assert record["error"] is None
    assert record["progress"] == 1.0
    assert record["start_pose"] == [0.0, 0.0, math.pi / 2]  # waypoint 0 facing waypoint 1
    assert record["created_at"] <= record["started_at"] <= record["finished_at"]
    assert record["metrics"]["reached_goal"] is True


def test_list_is_newest_first_and_paged(client, submit, wait_for_status):
    ids = [submit(client, preset="step")["id"] for _ in range(3)]
    for run_id in ids:
        wait_for_status(client, f"/api/runs/{run_id}", "done")
    page = client.get("/api/runs").json()
    assert page["total"] == 3
    assert [r["id"] for r in page["runs"]] == ids[::-1]
    assert "waypoints" not in page["runs"][0]
    assert page["runs"][0]["metrics"]["n_waypoints"] == 7
    second = client.get("/api/runs", params={"limit": 1, "offset": 1}).json()
    assert [r["id"] for r in second["runs"]] == [ids[1]]
    assert (second["total"], second["limit"], second["offset"]) == (3, 1, 1)


def test_delete_removes_record_and_log_files(client, settings, submit, wait_for_status):
    keep = submit(client, preset="step")
    gone = submit(client, preset="rectangle")
    wait_for_status(client, keep["url"], "done")
    wait_for_status(client, gone["url"], "done")
    assert client.get(f"{gone['url']}/log.csv").status_code == 200
    assert any(settings.data_dir.glob(f"logs/{gone['id']}.*"))

    assert client.delete(gone["url"]).status_code == 204
    assert client.get(gone["url"]).status_code == 404
    assert client.get(f"{gone['url']}/log.csv").status_code == 404
    assert client.delete(gone["url"]).status_code == 404
    assert not any(settings.data_dir.glob(f"logs/{gone['id']}*"))
    assert [r["id"] for r in client.get("/api/runs").json()["runs"]] == [keep["id"]]
    assert client.get(f"{keep['url']}/log.csv").status_code == 200


def test_health_presets_page_and_docs(client):
    assert client.get("/api/health").json() == {"status": "ok", "version": __version__}
    listed = client.get("/api/presets").json()
    assert [p["name"] for p in listed] == preset_names()
    for item in listed:
        preset = get_preset(item["name"])
        assert item["n_waypoints"] == len(preset.waypoints)
        detail = client.get(f"/api/presets/{item['name']}").json()
        assert detail["waypoints"] == preset.waypoints.tolist()
        assert detail["start_pose"] == list(preset.start_pose)
        assert detail.get("map") == preset.map
    page = client.get("/runs")
    assert page.status_code == 200 and "<title>Hilare</title>" in page.text
    assert client.get("/static/app.js").status_code == 200
    assert client.get("/docs").status_code == 200
    paths = client.get("/openapi.json").json()["paths"]
    for path in ("/api/runs", "/api/runs/{run_id}/log.csv", "/api/plan", "/api/tune/{job_id}"):
        assert path in paths
