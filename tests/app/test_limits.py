"""Bounded resources through the real app: body size, error excerpts, page offsets, parameter
ranges, zero-length paths, rows per run and the logs' disk quota."""

from __future__ import annotations

import json
import math

import pytest
from fastapi.testclient import TestClient

from app.limits import MAX_OFFSET, estimated_log_bytes
from app.main import create_app
from app.settings import Settings
from hilare_core.controller import ControllerParams
from hilare_core.paths import MAX_WAYPOINTS
from hilare_core.presets import get_preset
from hilare_core.robot import RobotSpec
from hilare_core.simulate import timeout_s

MIB = 1024 * 1024
BIG_RUN = {"waypoints": [[0, 0], [17000, 0]], "params": {"v_max_mm_s": 1}}


def _total_runs(client: TestClient) -> int:
    return client.get("/api/runs").json()["total"]


def _log_bytes(data_dir) -> int:
    logs = data_dir / "logs"
    return sum(path.stat().st_size for path in logs.iterdir() if path.is_file())


# Body size -----------------------------------------------------------------------------------


def test_a_body_over_the_default_1_mib_is_413_with_a_json_detail(client):
    body = b'{"waypoints": [' + b"[1, 2], " * (MIB // 8) + b"[3, 4]]}"
    answer = client.post("/api/runs", content=body, headers={"Content-Type": "application/json"})
    assert answer.status_code == 413
    assert answer.headers["content-type"] == "application/json"
    assert answer.json()["detail"] == (
        f"body: longer than this server's limit of {MIB} bytes (HILARE_MAX_BODY_BYTES)"
    )
    assert client.put("/api/scene", content=body).status_code == 413
    assert _total_runs(client) == 0


def test_a_streamed_body_without_length_is_cut_off_at_the_limit(tmp_path):
    def chunks():  # no Content-Length: the limit is counted as the chunks come in
        for _ in range(100):
            yield b" " * 1024

    with TestClient(create_app(Settings(data_dir=tmp_path, max_body_bytes=10 * 1024))) as client:
        answer = client.post(
            "/api/runs", content=chunks(), headers={"Content-Type": "application/json"}
        )
        assert answer.status_code == 413
        assert answer.json()["detail"].startswith("body: longer than this server's limit of 10240")
        assert _total_runs(client) == 0


def test_the_largest_path_at_full_precision_is_under_the_limit(client):
    body = {"waypoints": [[-99999.123456789 + i, 99999.123456789] for i in range(MAX_WAYPOINTS)]}
    assert len(json.dumps(body)) < MIB
    assert client.put("/api/scene", json=body).status_code == 200


# Error excerpts ------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "body",
    [
        {"x" * 1_000_000: 1},
        {"preset": "so", "params": {"k" * 1_000_000: 1.0}},
        {"preset": "y" * 1_000_000},
    ],
)
def test_a_huge_unknown_key_or_value_is_not_echoed_in_full(client, body):
    answer = client.post("/api/runs", json=body)
    assert answer.status_code in (404, 422), answer.text[:200]
    detail = answer.json()["detail"]
    assert len(detail) <= 600, len(detail)
    assert "more chars)" in detail


# Page offsets --------------------------------------------------------------------------------


@pytest.mark.parametrize("path", ["/api/runs", "/api/tune", "/api/experiments", "/api/compare"])
def test_offsets_past_the_bound_are_422_not_500(client, path):
    answer = client.get(path, params={"offset": "9223372036854775808"})
    assert answer.status_code == 422
    assert answer.json()["detail"].startswith("offset: ")
    assert client.get(path, params={"offset": MAX_OFFSET + 1}).status_code == 422
    last = client.get(path, params={"offset": MAX_OFFSET})
    assert last.status_code == 200 and last.json()["offset"] == MAX_OFFSET


# Parameter ranges and paths ------------------------------------------------------------------


@pytest.mark.parametrize(
    ("field", "value", "rule"),
    [
        ("k1", 1e308, "k1: must be between 0 and 100, got 1e+308"),
        ("k2", 1e308, "k2: must be between 0 and 100"),
        ("k3", 101, "k3: must be between 0 and 100"),
        ("v_max_mm_s", 1e308, "v_max_mm_s: must be between -10000 and 10000"),
        ("v_r_mm_s", 20_000, "v_r_mm_s: must be between 0 and 10000"),
        ("omega_max_rad_s", 1e308, "omega_max_rad_s: must be between 0 and 100"),
        ("d_t_mm", 1e308, "d_t_mm: must be between 0 and 10000"),
        ("track_width_mm", 1e308, "track_width_mm: must be between 1 and 10000"),
        ("track_width_mm", 0.5, "track_width_mm: must be between 1 and 10000"),
        ("wheel_diameter_mm", 1e308, "wheel_diameter_mm: must be between 1 and 10000"),
        ("step_size_mm", 1e308, "step_size_mm: must be between 0.0001 and 100"),
    ],
)
def test_gains_and_robot_fields_outside_physical_ranges_are_422(client, field, value, rule):
    answer = client.post("/api/runs", json={"preset": "so", "params": {field: value}})
    assert answer.status_code == 422
    assert answer.json()["detail"].startswith(rule)
    assert _total_runs(client) == 0


def test_a_zero_length_path_is_refused(client):
    answer = client.post("/api/runs", json={"waypoints": [[100, 100], [100, 100], [100, 100]]})
    assert answer.status_code == 422
    assert answer.json()["detail"] == (
        "waypoints: has zero length: all points are the same, so there is no path to follow"
    )
    assert _total_runs(client) == 0


# Rows per run and the disk quota -------------------------------------------------------------


def test_a_run_with_more_rows_than_the_cap_is_422(client):
    # 1 ms ticks of the So preset at a 10 µs tick: its timeout / 1e-5 s is far over 1 000 000
    params = {"dt_s": 1e-5, "control_period_s": 5e-5}
    answer = client.post("/api/runs", json={"preset": "so", "params": params})
    assert answer.status_code == 422
    detail = answer.json()["detail"]
    assert detail.startswith("waypoints: a run may log up to ")
    assert "limit of 1000000 rows (HILARE_MAX_RUN_ROWS)" in detail


def test_the_issue_s_870_000_row_run_is_within_the_row_cap_and_refused_by_a_small_quota(tmp_path):
    settings = Settings(data_dir=tmp_path, max_log_bytes=100 * MIB)
    with TestClient(create_app(settings)) as client:
        answer = client.post("/api/runs", json=BIG_RUN)
        assert answer.status_code == 507
        detail = answer.json()["detail"]
        assert detail.startswith("logs: this run's logs may take up to ")
        assert "quota of 100 MiB (HILARE_MAX_LOG_BYTES)" in detail
        assert _total_runs(client) == 0


def test_the_quota_counts_the_logs_already_on_disk(tmp_path, submit, wait_for_status):
    preset = get_preset("rectangle")
    longest_s = timeout_s(preset.waypoints, preset.start_pose, ControllerParams().v_r_mm_s)
    rows_cap = math.ceil(longest_s / RobotSpec().dt_s) + 1
    need = estimated_log_bytes(rows_cap)
    first_dir, second_dir = tmp_path / "first", tmp_path / "second"
    with TestClient(create_app(Settings(data_dir=first_dir))) as client:
        run = submit(client, preset="rectangle")
        record = wait_for_status(client, run["url"], "done")
        for fmt in ("csv", "json"):
            assert client.get(f"{run['url']}/log.{fmt}").status_code == 200
    used = _log_bytes(first_dir)
    # the estimate covers what a run really writes (trace, CSV and JSON)
    assert estimated_log_bytes(record["log_rows"]) >= used
    quota = need + used // 2
    with TestClient(create_app(Settings(data_dir=first_dir, max_log_bytes=quota))) as client:
        assert client.post("/api/runs", json={"preset": "rectangle"}).status_code == 507
        assert _total_runs(client) == 1
    with TestClient(create_app(Settings(data_dir=second_dir, max_log_bytes=quota))) as client:
        assert client.post("/api/runs", json={"preset": "rectangle"}).status_code == 201
