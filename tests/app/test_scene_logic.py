"""The browser scene's logic without a browser: rays to ground points, obstacle hits, mode
rules, undo, shapes, presets, files, the scene document and the live playback state."""

from __future__ import annotations

import math
import threading

import numpy as np
import pytest
import shapely

from app.jobs import JobStatus
from app.playback import Pose
from app.records import RunRecord
from app.run_request import RunEvent
from app.scene import geometry
from app.scene.live import LivePlayback, PlotSeries, Trail
from app.scene.model import EDIT, OBSTACLES, PATH, SceneModel
from hilare_core.errors import InputError
from hilare_core.maps import DEFAULT_PLATFORM_MM, parse_map
from hilare_core.presets import get_preset, preset_names

DOWN = (0.0, 0.0, -1.0)


def above(x_mm: float, y_mm: float, height_m: float = 1.0) -> tuple[float, float, float]:
    """A camera point [m] straight above (x_mm, y_mm)."""
    return (x_mm / 1000.0, y_mm / 1000.0, height_m)


def click_at(model: SceneModel, x_mm: float, y_mm: float) -> str:
    return model.click(above(x_mm, y_mm), DOWN)


BOX = {"polygon": [[400, 400], [500, 400], [500, 500], [400, 500]]}


def model_with_box() -> SceneModel:
    model = SceneModel()
    model.replace({"waypoints": [], "obstacles": [BOX]})
    return model


# Geometry -------------------------------------------------------------------------------------


def test_ground_point_of_vertical_and_oblique_rays():
    assert geometry.ground_point(above(300, 400), DOWN) == pytest.approx((300, 400))
    # From (0, 0, 1 m) towards +x at 45° down: meets the ground 1000 mm further along x.
    assert geometry.ground_point((0, 0, 1), (1, 0, -1)) == pytest.approx((1000, 0))
    # The plane z = 500 mm is met half way.
    assert geometry.ground_point((0, 0, 1), (1, 0, -1), z_mm=500) == pytest.approx((500, 0))


def test_rays_that_never_meet_the_ground():
    assert geometry.ground_point((0, 0, 1), (1, 0, 0)) is None
    assert geometry.ground_point((0, 0, 1), (0, 0, 1)) is None


def test_dragged_ground_point_follows_the_camera_ray():
    camera, pointer = (0.0, 0.0, 2.0), (0.25, 0.5, 1.0)  # half way down the ray
    assert geometry.dragged_ground_point(camera, pointer) == pytest.approx((500, 1000))


def test_first_obstacle_hit_top_side_and_miss():
    box = shapely.box(400, 400, 500, 500)
    assert geometry.first_obstacle_hit(above(450, 450), DOWN, [box]) == 0
    assert geometry.first_obstacle_hit(above(600, 450), DOWN, [box]) is None
    # A grazing ray whose ground point is beyond the box but which enters its wall.
    origin = (0.0, 0.45, 0.1)  # 100 mm high, heading +x, dropping 1 mm per 10 mm
    direction = (1.0, 0.0, -0.1)
    assert geometry.ground_point(origin, direction) == pytest.approx((1000, 450))
    assert geometry.first_obstacle_hit(origin, direction, [box]) == 0
    assert geometry.first_obstacle_hit(origin, direction, [box], height_mm=20) is None


def test_first_obstacle_hit_is_the_nearest_along_the_ray():
    near, far = shapely.box(300, 0, 350, 100), shapely.box(600, 0, 650, 100)
    # From 70 mm high, dropping 1 mm per 10 mm: 40 mm high at x = 300, 10 mm at x = 600.
    origin, direction = (0.0, 0.05, 0.07), (1.0, 0.0, -0.1)
    assert geometry.first_obstacle_hit(origin, direction, [far, near]) == 1
    assert geometry.first_obstacle_hit(origin, direction, [far]) == 0
    # From 100 mm high the ray is still above the near box (60 mm) where it passes it.
    assert geometry.first_obstacle_hit((0.0, 0.05, 0.1), direction, [far, near]) == 0


def test_box_from_two_corners_in_any_order():
    expected = {"polygon": [[100, 200], [300, 200], [300, 250], [100, 250]]}
    assert geometry.box_from_corners((100, 200), (300, 250)) == expected
    assert geometry.box_from_corners((300, 250), (100, 200)) == expected
    with pytest.raises(InputError, match="box"):
        geometry.box_from_corners((100, 200), (300, 202))


def test_prism_mesh_covers_the_footprint():
    vertices, faces = geometry.prism_mesh(shapely.box(0, 0, 100, 50), 60.0)
    top = vertices[faces[:2]]  # the first faces are the top's triangles
    assert np.allclose(top[..., 2], 0.06)
    areas = [shapely.Polygon(t[:, :2]).area for t in top]
    assert sum(areas) == pytest.approx(0.1 * 0.05)
    assert faces.max() < len(vertices)
    assert vertices[:, 2].min() == 0.0


def test_ribbon_mesh_bands_each_segment():
    vertices, faces = geometry.ribbon_mesh([(0, 0), (100, 0), (100, 50), (100, 50)], 4.0, z_mm=2)
    assert faces.shape == (4, 3) and vertices.shape == (8, 3)  # the repeated point adds none
    assert np.allclose(vertices[:, 2], 0.002)
    band = shapely.union_all([shapely.Polygon(vertices[f][:, :2] * 1000) for f in faces])
    assert band.area == pytest.approx(104 * 4 + 54 * 4 - 4 * 4, rel=1e-6)
    assert band.contains(shapely.LineString([(0, 0), (100, 0), (100, 50)]))
    closed, _ = geometry.ribbon_mesh([(0, 0), (100, 0), (100, 50)], 4.0, closed=True)
    assert len(closed) == 12
    assert geometry.ribbon_mesh([(5, 5)], 4.0)[1].shape == (0, 3)


def test_scene_units_convert_mm_to_metres_and_back():
    assert np.allclose(geometry.to_scene([(1000, 250)], 50), [(1.0, 0.25, 0.05)])
    assert np.allclose(geometry.to_mm((0.3, 0.4, 0.0)), (300, 400, 0))


# Waypoints mode --------------------------------------------------------------------------------


def test_ground_clicks_append_waypoints_in_order():
    model = SceneModel()
    assert [click_at(model, x, y) for x, y in [(100, 100), (300, 100), (300, 400)]] == [
        "added waypoint 0",
        "added waypoint 1",
        "added waypoint 2",
    ]
    assert model.document()["waypoints"] == [[100, 100], [300, 100], [300, 400]]


def test_clicks_on_obstacles_off_the_platform_or_on_a_waypoint_add_nothing():
    model = model_with_box()
    click_at(model, 100, 100)
    assert click_at(model, 450, 450) == "ignored: on obstacle 0"
    assert click_at(model, -50, 100) == "ignored: off the platform"
    assert click_at(model, 1000, 1600) == "ignored: off the platform"
    assert click_at(model, 105, 104) == "ignored: on a waypoint"
    assert model.document()["waypoints"] == [[100, 100]]


def test_undo_clear_and_close_loop():
    model = SceneModel()
    for x, y in [(100, 100), (300, 100), (300, 400)]:
        click_at(model, x, y)
    model.close_loop()
    assert model.document()["waypoints"][-1] == [100, 100]
    with pytest.raises(InputError, match="already closed"):
        model.close_loop()
    assert model.undo()
    assert len(model.document()["waypoints"]) == 3
    model.clear_waypoints()
    assert model.document()["waypoints"] == []
    assert model.undo()
    assert len(model.document()["waypoints"]) == 3
    for _ in range(3):
        assert model.undo()
    assert model.document()["waypoints"] == []
    assert not model.undo()


def test_close_loop_needs_three_points():
    model = SceneModel()
    click_at(model, 100, 100)
    click_at(model, 300, 100)
    with pytest.raises(InputError, match="at least 3"):
        model.close_loop()


def test_start_pose_from_two_clicks():
    model = SceneModel()
    click_at(model, 100, 100)
    click_at(model, 300, 100)
    assert model.snapshot().shown_start_pose() == pytest.approx((100, 100, 0))
    model.begin_start_pose()
    assert click_at(model, 50, 50) == "start position"
    assert click_at(model, 50, 150) == "start heading"
    assert model.document()["start_pose"] == pytest.approx([50, 50, math.pi / 2])
    assert len(model.document()["waypoints"]) == 2  # the clicks added no waypoints
    assert click_at(model, 500, 500) == "added waypoint 2"
    model.undo()
    model.undo()
    assert model.document()["start_pose"] is None


def test_dragging_a_waypoint_moves_it_on_the_platform_and_undo_restores_it():
    model = SceneModel()
    click_at(model, 100, 100)
    click_at(model, 300, 100)
    model.move_waypoint(1, (320, 150), "start")
    model.move_waypoint(1, (350, 200), "update")
    model.move_waypoint(1, (5000, -20), "end")
    assert model.document()["waypoints"][1] == [1000, 0]
    model.undo()
    assert model.document()["waypoints"][1] == [300, 100]


# Obstacles mode --------------------------------------------------------------------------------


def test_two_corner_clicks_make_a_box_and_a_click_on_it_selects_it():
    model = SceneModel()
    model.set_mode("obstacles")
    assert click_at(model, 600, 700) == "box corner 0"
    assert click_at(model, 700, 800) == "added obstacle 0"
    assert model.document()["obstacles"] == [
        {"polygon": [[600, 700], [700, 700], [700, 800], [600, 800]]}
    ]
    assert click_at(model, 650, 750) == "selected obstacle 0"
    assert model.snapshot().selected == 0
    model.delete_selected()
    assert model.document()["obstacles"] == []
    model.undo()
    assert len(model.document()["obstacles"]) == 1
    assert model.document()["waypoints"] == []


def test_polygon_from_clicks_and_finish():
    model = SceneModel()
    model.set_mode("obstacles")
    model.set_obstacle_shape("polygon")
    for x, y in [(100, 100), (300, 100)]:
        click_at(model, x, y)
    with pytest.raises(InputError, match="at least 3"):
        model.finish_polygon()
    assert model.undo()  # drops the last pending vertex, not an edit
    assert model.snapshot().pending == ((100, 100),)
    for x, y in [(300, 100), (200, 300)]:
        click_at(model, x, y)
    model.finish_polygon()
    assert model.document()["obstacles"] == [{"polygon": [[100, 100], [300, 100], [200, 300]]}]
    assert model.snapshot().pending == ()


def test_a_bad_shape_is_refused_and_changes_nothing():
    model = SceneModel()
    model.set_mode("obstacles")
    model.set_obstacle_shape("polygon")
    for x, y in [(100, 100), (300, 300), (300, 100), (100, 300)]:  # a bow tie
        click_at(model, x, y)
    with pytest.raises(InputError, match="simple polygon"):
        model.finish_polygon()
    assert model.document()["obstacles"] == []


def test_unknown_mode_and_shape_are_refused():
    model = SceneModel()
    with pytest.raises(InputError, match="mode"):
        model.set_mode("draw")
    with pytest.raises(InputError, match="shape"):
        model.set_obstacle_shape("star")


def test_switching_mode_drops_pending_clicks():
    model = SceneModel()
    model.set_mode("obstacles")
    click_at(model, 600, 700)
    model.set_mode("waypoints")
    model.set_mode("obstacles")
    assert click_at(model, 700, 800) == "box corner 0"


# Plan mode ---------------------------------------------------------------------------------------


def test_plan_mode_clicks_set_start_then_goal_and_plan_replaces_the_waypoints():
    model = model_with_box()
    click_at(model, 100, 100)
    model.set_mode("plan")
    with pytest.raises(InputError, match=r"start: \(450, 450\) is inside obstacles\[0\]"):
        click_at(model, 450, 450)
    assert click_at(model, 300, 300) == "plan start"
    assert click_at(model, 650, 650) == "plan goal"
    result = model.plan(samples=300)
    waypoints = np.array(model.document()["waypoints"])
    assert np.allclose(waypoints[[0, -1]], [(300, 300), (650, 650)])
    assert np.allclose(waypoints, result.waypoints)
    path = shapely.LineString(waypoints)
    assert path.distance(shapely.box(400, 400, 500, 500)) > 37
    model.undo()
    assert model.document()["waypoints"] == [[100, 100]]


def test_a_failed_plan_leaves_the_waypoints_untouched():
    model = model_with_box()
    click_at(model, 100, 100)
    click_at(model, 800, 800)
    model.set_mode("plan")
    click_at(model, 300, 300)
    with pytest.raises(InputError, match=r"goal: \(420, 380\) is 20\.0 mm from obstacles\[0\]"):
        click_at(model, 420, 380)  # within the clearance of the box: refused at once
    with pytest.raises(InputError, match="samples"):
        model.plan(samples=0)
    assert model.document()["waypoints"] == [[100, 100], [800, 800]]


def test_plan_defaults_to_the_path_ends_and_needs_them():
    with pytest.raises(InputError, match="start"):
        SceneModel().plan()
    model = model_with_box()
    click_at(model, 300, 300)
    click_at(model, 650, 650)
    model.plan(samples=300)
    assert model.document()["waypoints"][-1] == [650, 650]


# Presets, files, documents ------------------------------------------------------------------------


@pytest.mark.parametrize("name", preset_names())
def test_presets_load_waypoints_start_pose_and_map(name):
    model = model_with_box()
    model.load_preset(name)
    preset = get_preset(name)
    document = model.document()
    assert document["waypoints"] == preset.waypoints.tolist()
    assert document["start_pose"] == list(preset.start_pose)
    if preset.map:
        assert document["obstacles"] == preset.map["obstacles"]
        assert document["bounds"] == preset.map["bounds"]
        assert model.snapshot().plan_start == tuple(preset.waypoints[0])
    else:
        assert document["obstacles"] == []
        assert document["bounds"] == list(DEFAULT_PLATFORM_MM)


def test_unknown_preset_is_refused():
    with pytest.raises(InputError, match="unknown preset"):
        SceneModel().load_preset("spiral")


def test_waypoint_files_csv_and_json_with_a_map():
    model = SceneModel()
    assert model.load_file("path.csv", b"x_mm,y_mm\n100,100\n200,150\n") == 2
    assert model.document()["waypoints"] == [[100, 100], [200, 150]]
    text = (
        '{"waypoints": [[1, 2], [3, 4], [5, 6]], "start_pose": [1, 2, 0.5],'
        ' "map": {"bounds": [0, 0, 500, 500], "obstacles": [{"circle": [250, 250, 20]}]}}'
    )
    assert model.load_file("path.json", text.encode()) == 3
    document = model.document()
    assert document["start_pose"] == [1, 2, 0.5]
    assert document["obstacles"] == [{"circle": [250, 250, 20]}]
    assert document["bounds"] == [0, 0, 500, 500]


@pytest.mark.parametrize(
    ("name", "content", "match"),
    [
        ("path.csv", b"x,y\n1,2\n", "x_mm,y_mm"),
        ("path.json", b"{not json", "not valid JSON"),
        ("path.json", b'{"waypoints": [[1, 2]]}', "at least 2"),
        ("path.json", b"\xff\xfe", "UTF-8"),
    ],
)
def test_bad_waypoint_files_are_refused_and_change_nothing(name, content, match):
    model = SceneModel()
    click_at(model, 100, 100)
    with pytest.raises(InputError, match=match):
        model.load_file(name, content)
    assert model.document()["waypoints"] == [[100, 100]]


def test_document_round_trip_and_field_named_errors():
    model = SceneModel()
    document = {
        "waypoints": [[200, 200], [600, 200]],
        "start_pose": [200, 200, 0.1],
        "obstacles": [BOX, {"circle": [800, 900, 50]}],
        "bounds": [0, 0, 1000, 1200],
    }
    assert model.replace(document) == document
    assert model.document() == document
    for bad, field in [
        ({**document, "waypoints": [[1, 2, 3]]}, "waypoints"),
        ({**document, "waypoints": [[1, float("nan")]]}, "waypoints[0][1]"),
        ({**document, "start_pose": [1, 2]}, "start_pose"),
        ({**document, "obstacles": [{"circle": [990, 900, 50]}]}, "obstacles[0]"),
        ({**document, "bounds": [0, 0, -1, 10]}, "bounds"),
    ]:
        with pytest.raises(InputError) as caught:
            model.replace(bad)
        assert caught.value.field == field
        assert model.document() == document


def test_listeners_hear_which_parts_changed():
    model = SceneModel()
    heard = []
    model.subscribe(heard.append)
    click_at(model, 100, 100)
    model.set_mode("obstacles")
    click_at(model, 200, 200)
    click_at(model, 300, 300)
    assert heard[0] == {PATH}
    assert EDIT in heard[1]
    assert heard[-1] == {OBSTACLES, EDIT}


def test_concurrent_clicks_all_land():
    model = SceneModel()

    def clicks(row: int) -> None:
        for i in range(25):
            click_at(model, 20 + 30 * i, 20 + 100 * row)

    threads = [threading.Thread(target=clicks, args=(row,)) for row in range(8)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    waypoints = model.document()["waypoints"]
    assert len(waypoints) == 200
    assert len({tuple(p) for p in waypoints}) == 200


def test_the_prm_map_of_the_scene_parses_like_the_core():
    model = SceneModel()
    model.load_preset("prm")
    document = model.document()
    parsed = parse_map({"bounds": document["bounds"], "obstacles": document["obstacles"]})
    assert parsed == model.snapshot().obstacle_map


# Live playback -----------------------------------------------------------------------------------


def test_plot_series_thins_by_halving_and_keeps_order():
    series = PlotSeries(max_points=100)
    for i in range(1000):
        series.append(float(i), float(i))
    t, v = series.arrays()
    assert 50 <= len(t) <= 100
    assert np.all(np.diff(t) > 0)
    assert np.array_equal(t, v)


def test_trail_drops_close_points_and_chunks_with_overlap():
    trail = Trail(spacing_mm=1.0, chunk=4)
    trail.extend(np.array([[0, 0], [0.5, 0], [1, 0], [2, 0], [3, 0], [4, 0], [5, 0]]))
    assert [len(c) for c in trail.chunks] == [4, 3]
    assert trail.chunks[1][0] == trail.chunks[0][-1]
    assert [i for i, _ in trail.take_dirty()] == [0, 1]
    assert trail.take_dirty() == []
    assert np.array_equal(trail.points()[:, 0], [0, 1, 2, 3, 4, 5])


def _pose(t_s: float, x_mm: float) -> Pose:
    return Pose(
        t_s=t_s,
        x_mm=x_mm,
        y_mm=0.0,
        theta_rad=0.0,
        v_mm_s=40.0,
        omega_rad_s=0.0,
        waypoint_index=1,
        n_waypoints=2,
        cross_track_error_mm=0.5,
        avg_cross_track_error_mm=0.4,
        linear_velocity_error_mm_s=None if t_s < 0.05 else -1.0,
        avg_linear_velocity_error_mm_s=None if t_s < 0.05 else 1.0,
        command_velocity_error_mm_s=0.0,
        progress=0.5,
        trail_xy_mm=np.array([[x_mm - 5, 0.0], [x_mm, 0.0]]),
    )


def _record(run_id: str) -> RunRecord:
    """A running realtime run's record, as RunManager.get gives it."""
    return RunRecord(
        id=run_id,
        url=f"/api/runs/{run_id}",
        status=JobStatus.RUNNING,
        source="api",
        created_at="2026-01-01T00:00:00.000+00:00",
        started_at="2026-01-01T00:00:00.010+00:00",
        finished_at=None,
        error=None,
        realtime=True,
        speed=1.0,
        preset=None,
        metrics=None,
        log_rows=None,
        logs=None,
        progress=0.0,
        waypoints=[(0.0, 0.0), (100.0, 0.0)],
        start_pose=(0.0, 0.0, 0.0),
        params={"d_t_mm": 27.0},
        velocity_window_s=0.05,
    )


def test_playback_follows_the_newest_realtime_run():
    playback = LivePlayback()
    record = _record("a")
    batch = record.model_copy(update={"id": "batch", "realtime": False})
    assert not playback.apply(RunEvent("started", "batch", batch))
    assert playback.apply(RunEvent("started", "a", record))
    assert playback.apply(RunEvent("pose", "a", pose=_pose(0.01, 10)))
    assert playback.apply(RunEvent("pose", "a", pose=_pose(0.1, 20)))
    assert not playback.apply(RunEvent("pose", "other", pose=_pose(0.2, 90)))
    assert playback.pose.x_mm == 20
    assert len(playback.cross_track) == 2 and len(playback.velocity) == 1
    assert playback.velocity.arrays()[1].tolist() == [1.0]  # |v − v_r| of an error of −1 mm/s
    assert playback.apply(RunEvent("finished", "a", record.model_copy(update={"status": "done"})))
    assert playback.status == "done"
    assert playback.apply(RunEvent("started", "b", record.model_copy(update={"id": "b"})))
    assert playback.run_id == "b" and playback.pose is None and len(playback.cross_track) == 0
