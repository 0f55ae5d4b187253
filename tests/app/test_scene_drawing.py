"""The Path tab's drawing tools and the keyboard shortcuts in the real app (headless viser, no
browser): Write and Import SVG replace the path or, given bad input, say which field is wrong
and leave it alone; a finished stroke is one edit; keys undo, delete and cancel."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely

from app.scene.panels.draw import DrawControls
from app.scene.panels.path import PathPanel
from hilare_core.errors import InputError
from hilare_core.text import text_waypoints
from tests.support.viser_handles import Notifications, press, upload

KEPT = [[200.0, 200.0], [320.0, 200.0], [320.0, 330.0]]
# A 100-unit square: fitted into the 1000 × 1500 mm platform less 100 mm a side it is 800 mm
# a side, centred at (500, 750); SVG's y points down, so its (0, 0) is the top left corner.
SQUARE_SVG = b'<svg xmlns="http://www.w3.org/2000/svg"><path d="M0 0 H100 V100 H0 Z"/></svg>'
SQUARE_MM = [(100.0, 1150.0), (900.0, 1150.0), (900.0, 350.0), (100.0, 350.0), (100.0, 1150.0)]


@pytest.fixture
def scene(client):
    return client.app.state.scene


@pytest.fixture
def draw(scene) -> DrawControls:
    return next(p for p in scene.panels if isinstance(p, PathPanel)).draw


def waypoints(scene) -> list[list[float]]:
    return [list(p) for p in scene.model.snapshot().waypoints]


def test_write_replaces_the_path_by_the_word_at_the_panels_height(scene, draw):
    scene.model.replace({"waypoints": KEPT})
    draw.word.value, draw.height.value = "Hi", 300.0
    client = Notifications()
    press(draw.write_button, client=client)
    written = np.array(waypoints(scene))
    expected = text_waypoints("Hi", height_mm=300.0)  # the core's word, with the defaults
    np.testing.assert_array_equal(written, expected)
    assert scene.model.snapshot().start_pose is None  # waypoint 0 facing waypoint 1
    assert written[:, 1].max() - written[:, 1].min() == pytest.approx(300.0, abs=1.0)
    assert (
        client.sent[-1]["title"] == "Written"
        and f"{len(expected)} waypoints" in (client.sent[-1]["body"])
    )
    scene.model.undo()
    assert waypoints(scene) == KEPT


@pytest.mark.parametrize(
    ("word", "height_mm", "field"),
    [("", 400.0, "word"), ("So", 50.0, "height_mm"), ("Mississippi", 400.0, "word")],
)
def test_write_with_bad_input_names_the_field_and_keeps_the_path(
    scene, draw, word, height_mm, field
):
    scene.model.replace({"waypoints": KEPT})
    draw.word.value, draw.height.value = word, height_mm
    client = Notifications()
    press(draw.write_button, client=client)
    assert waypoints(scene) == KEPT
    assert client.sent[-1]["color"] == "red" and client.sent[-1]["body"].startswith(f"{field}:")


def test_a_word_wider_than_the_platform_is_refused_with_its_extent(draw):
    with pytest.raises(InputError, match="leaves the 1000 × 1500 mm platform") as caught:
        draw.write("Mississippi", 400.0)
    assert caught.value.field == "word"


def test_an_svg_square_is_fitted_to_the_platform(scene, draw):
    client = Notifications()
    upload(draw.svg_upload, "square.svg", SQUARE_SVG, client)
    points = waypoints(scene)
    assert points[0] == pytest.approx(SQUARE_MM[0]) and points[-1] == pytest.approx(SQUARE_MM[0])
    square = shapely.LineString(SQUARE_MM)
    assert all(square.distance(shapely.Point(p)) < 1e-6 for p in points)
    for corner in SQUARE_MM[1:4]:
        assert min(math.dist(corner, p) for p in points) < 1e-6
    # Each 800 mm side in ceil(800 / 55) = 15 equal pieces, the closing point included.
    assert len(points) == 4 * 15 + 1
    assert client.sent[-1]["title"] == "SVG imported"


@pytest.mark.parametrize(
    ("content", "field"),
    [(b"<svg><oops", "svg"), (b"\xff\xfe not text", "drawing.svg"), (b"<svg/>", "svg")],
)
def test_a_bad_svg_names_the_field_and_keeps_the_path(scene, draw, content, field):
    scene.model.replace({"waypoints": KEPT})
    client = Notifications()
    upload(draw.svg_upload, "drawing.svg", content, client)
    assert waypoints(scene) == KEPT
    assert client.sent[-1]["color"] == "red" and client.sent[-1]["body"].startswith(f"{field}:")


def test_a_stroke_is_appended_as_one_edit_and_a_dot_is_dropped(scene, draw):
    scene.model.replace({"waypoints": KEPT[:1]})
    draw.spacing.value, draw.tolerance.value = 50.0, 2.0
    added = draw.strokes.finish([(300.0, 400.0), (500.0, 400.0)])
    # 200 mm at most 50 mm apart: 5 points, appended after the kept one.
    assert added == 5
    assert waypoints(scene) == [KEPT[0], *([300.0 + 50.0 * i, 400.0] for i in range(5))]
    assert draw.strokes.finish([(600.0, 600.0), (600.0, 600.0)]) == 0
    assert len(waypoints(scene)) == 6
    scene.model.undo()
    assert waypoints(scene) == KEPT[:1]


def test_a_spacing_out_of_range_is_refused_at_release(scene, draw):
    draw.spacing.value = 1.0
    client = Notifications()
    assert draw.strokes.finish([(300.0, 400.0), (500.0, 400.0)], client) == 0
    assert client.sent[-1]["body"].startswith("spacing_mm:") and waypoints(scene) == []


def test_the_stroke_target_is_in_the_scene_only_in_waypoints_mode(scene):
    path = next(p for p in scene.panels if isinstance(p, PathPanel))
    assert scene.server.scene.get_handle_by_name("/stroke/target") is not None
    press(path.mode, "Obstacles")
    assert scene.server.scene.get_handle_by_name("/stroke/target") is None
    press(path.mode, "Waypoints")
    assert scene.server.scene.get_handle_by_name("/stroke/target") is not None


def key(client, name: str) -> str:
    response = client.post("/api/scene/key", json={"key": name})
    assert response.status_code == 200, response.text
    return response.json()["done"]


def test_keys_undo_delete_and_cancel(client, scene):
    model = scene.model
    model.replace({"waypoints": KEPT})
    assert key(client, "delete") == "deleted waypoint 2"
    assert waypoints(scene) == KEPT[:2]
    assert key(client, "undo") == "undone"
    assert waypoints(scene) == KEPT
    model.replace(
        {"waypoints": KEPT, "obstacles": [{"polygon": [[600, 600], [700, 600], [700, 700]]}]}
    )
    model.set_mode("obstacles")
    model.click((0.66, 0.62, 1.0), (0.0, 0.0, -1.0))  # on the triangle: selects it
    assert model.snapshot().selected == 0
    assert key(client, "delete") == "deleted obstacle 0"
    assert model.snapshot().obstacle_map.obstacles == () and waypoints(scene) == KEPT
    model.click((0.3, 0.8, 1.0), (0.0, 0.0, -1.0))  # a box's first corner
    assert key(client, "escape") == "cancelled" and model.snapshot().pending == ()
    assert key(client, "escape") == "waypoints mode" and model.snapshot().mode == "waypoints"
    assert key(client, "escape") == "nothing to cancel"


def test_escape_drops_a_plan_start_without_its_goal(client, scene):
    scene.model.set_mode("plan")
    scene.model.click((0.3, 0.3, 1.0), (0.0, 0.0, -1.0))
    assert scene.model.snapshot().plan_start == pytest.approx((300.0, 300.0))
    assert key(client, "escape") == "cancelled"
    assert scene.model.snapshot().plan_start is None and scene.model.snapshot().mode == "plan"


def test_an_unknown_key_is_422_and_the_page_loads_the_key_script(client):
    response = client.post("/api/scene/key", json={"key": "ctrl+y"})
    assert response.status_code == 422 and response.json()["detail"].startswith("key")
    page = client.get("/").text
    assert '<script src="scene/keys.js" defer></script></head>' in page
    script = client.get("/scene/keys.js")
    assert script.status_code == 200 and script.headers["content-type"].startswith("text/javascr")
    assert "api/scene/key" in script.text
