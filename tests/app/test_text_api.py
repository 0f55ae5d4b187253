"""POST /api/text writes a word as waypoints that POST /api/runs runs to the goal."""

from __future__ import annotations

import pytest

from hilare_core.paths import default_start_pose
from hilare_core.text import text_waypoints


def test_a_word_comes_back_as_waypoints_and_start_pose_and_runs(client, submit, wait_for_status):
    response = client.post(
        "/api/text", json={"word": "So", "height_mm": 300, "origin_mm": [50, 80]}
    )
    assert response.status_code == 200, response.text
    body = response.json()
    expected = text_waypoints("So", height_mm=300, origin_mm=(50, 80))
    assert body["waypoints"] == expected.tolist()
    assert body["start_pose"] == list(default_start_pose(expected))
    created = submit(client, waypoints=body["waypoints"], start_pose=body["start_pose"])
    record = wait_for_status(client, created["url"], "done")
    assert record["metrics"]["reached_goal"] is True


def test_defaults_are_the_commands(client):
    body = client.post("/api/text", json={"word": "joy"}).json()
    assert body["waypoints"] == text_waypoints("joy").tolist()


@pytest.mark.parametrize(
    ("body", "field"),
    [
        ({}, "word"),
        ({"word": ""}, "word"),
        ({"word": "naïve"}, "word"),
        ({"word": 5}, "word"),
        ({"word": "So", "height_mm": 5000}, "height_mm"),
        ({"word": "So", "height_mm": "300"}, "height_mm"),
        ({"word": "So", "origin_mm": ["10", "20"]}, "origin_mm[0]"),
        ({"word": "So", "origin_mm": [10]}, "origin_mm[1]"),
        ({"word": "So", "font": "gothic"}, "font"),
        ({"word": "So", "spacing_mm": 0}, "spacing_mm"),
        ({"word": "So", "tolerance_mm": -1}, "tolerance_mm"),
        ({"word": "So", "size": 3}, "size"),
    ],
)
def test_bad_input_is_422_naming_the_field(client, body, field):
    response = client.post("/api/text", json=body)
    assert response.status_code == 422, response.text
    detail = response.json()["detail"]
    assert isinstance(detail, str) and detail.split(":")[0] == field, detail


def test_an_unknown_font_lists_the_valid_ones(client):
    detail = client.post("/api/text", json={"word": "So", "font": "gothic"}).json()["detail"]
    assert detail == "font: unknown font 'gothic'; choose one of scripts, cursive"
