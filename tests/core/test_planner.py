"""The obstacle map and the PRM planner: map validation, collision-free paths (checked here
independently of the planner's own geometry), determinism, helpful errors, the `prm` preset
and `hilare plan`."""

import json
import math
import re

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from hilare_core.errors import InputError
from hilare_core.maps import CircleObstacle, ObstacleMap, load_map, parse_map
from hilare_core.metrics import path_length_mm
from hilare_core.paths import load_waypoints
from hilare_core.planner import (
    DEFAULT_MARGIN_MM,
    FreeSpace,
    plan_path,
    resample_path,
    roadmap_path,
    sample_free,
    shortcut_path,
    thin_path,
    tighten_path,
)
from hilare_core.presets import get_preset
from hilare_core.robot import EPUCK_RADIUS_MM
from hilare_core.simulate import simulate

CLEARANCE_MM = EPUCK_RADIUS_MM + DEFAULT_MARGIN_MM
PRM_START, PRM_GOAL = (200.0, 200.0), (700.0, 1400.0)


def _prm_map() -> ObstacleMap:
    return parse_map(get_preset("prm").map)


def _distances_mm(obstacle_map: ObstacleMap, geometry) -> np.ndarray:
    """Exact distance from geometry (one or an array) to each obstacle, shape (obstacles, ...),
    from the map's numbers alone: polygons from their vertices, circles as centre distance
    minus radius."""
    result = []
    for item in obstacle_map.as_dict()["obstacles"]:
        if "circle" in item:
            x, y, r = item["circle"]
            result.append(shapely.distance(shapely.Point(x, y), geometry) - r)
        else:
            result.append(shapely.distance(shapely.Polygon(item["polygon"]), geometry))
    return np.array(result)


def _assert_clear(obstacle_map: ObstacleMap, path: np.ndarray, clearance_mm: float) -> None:
    """Every segment keeps clearance_mm from every obstacle, every point from the edges."""
    tolerance = 1e-9 * max(1.0, clearance_mm)
    for a, b in zip(path[:-1], path[1:], strict=True):
        segment = shapely.LineString([a, b])
        assert np.all(_distances_mm(obstacle_map, segment) >= clearance_mm - tolerance), (a, b)
    xmin, ymin, xmax, ymax = obstacle_map.bounds
    assert np.all(path >= np.array([xmin, ymin]) + clearance_mm - tolerance)
    assert np.all(path <= np.array([xmax, ymax]) - clearance_mm + tolerance)


def _wall_map(gap_mm: float) -> ObstacleMap:
    """A wall across a 1000 × 1000 platform at y 450-550 with one gap of gap_mm at x = 500."""
    left, right = 500 - gap_mm / 2, 500 + gap_mm / 2
    return parse_map(
        {
            "bounds": [0, 0, 1000, 1000],
            "obstacles": [
                {"polygon": [[0, 450], [left, 450], [left, 550], [0, 550]]},
                {"polygon": [[right, 450], [1000, 450], [1000, 550], [right, 550]]},
            ],
        }
    )


# --- the map -----------------------------------------------------------------------------


def test_map_round_trips_through_its_json_format():
    data = {
        "bounds": [0, 0, 1000, 1500],
        "obstacles": [
            {"polygon": [[100, 100], [300, 100], [200, 250]]},
            {"circle": [600, 700, 50]},
        ],
    }
    obstacle_map = parse_map(data)
    assert obstacle_map.as_dict() == {
        "bounds": [0.0, 0.0, 1000.0, 1500.0],
        "obstacles": [
            {"polygon": [[100.0, 100.0], [300.0, 100.0], [200.0, 250.0]]},
            {"circle": [600.0, 700.0, 50.0]},
        ],
    }
    assert parse_map(json.loads(json.dumps(obstacle_map.as_dict()))) == obstacle_map
    assert parse_map({"bounds": [0, 0, 10, 10]}).obstacles == ()


def test_a_closing_vertex_is_dropped():
    square = [[1, 1], [4, 1], [4, 4], [1, 4], [1, 1]]
    obstacle_map = parse_map({"bounds": [0, 0, 5, 5], "obstacles": [{"polygon": square}]})
    assert obstacle_map.as_dict()["obstacles"][0]["polygon"] == square[:-1]


@pytest.mark.parametrize(
    "data, field, words",
    [
        ([1, 2], "map", "JSON object"),
        ({"obstacles": []}, "bounds", "required"),
        ({"bounds": [0, 0, 10]}, "bounds", "[xmin, ymin, xmax, ymax]"),
        ({"bounds": [0, 0, 10, "x"]}, "bounds[3]", "must be a number"),
        ({"bounds": [10, 0, 0, 10]}, "bounds", "xmin < xmax"),
        ({"bounds": [0, 0, 1e9, 10]}, "bounds[2]", "within ±100000 mm"),
        ({"bounds": [0, 0, 10, 10], "obstacle": []}, "obstacle", "unknown key"),
        ({"bounds": [0, 0, 10, 10], "obstacles": {}}, "obstacles", "list"),
        ({"bounds": [0, 0, 10, 10], "obstacles": [{"box": 1}]}, "obstacles[0]", "polygon"),
        (
            {"bounds": [0, 0, 10, 10], "obstacles": [{"circle": [5, 5, 1], "polygon": []}]},
            "obstacles[0]",
            "polygon",
        ),
        (
            {"bounds": [0, 0, 10, 10], "obstacles": [{"circle": [5, 5, 1]}, {"circle": [5, 5]}]},
            "obstacles[1].circle",
            "[x_mm, y_mm, radius_mm]",
        ),
        (
            {"bounds": [0, 0, 10, 10], "obstacles": [{"circle": [5, 5, 0]}]},
            "obstacles[0].circle[2]",
            "> 0",
        ),
        (
            {"bounds": [0, 0, 10, 10], "obstacles": [{"circle": [5, float("nan"), 1]}]},
            "obstacles[0].circle[1]",
            "finite",
        ),
        (
            {"bounds": [0, 0, 10, 10], "obstacles": [{"circle": [9, 5, 2]}]},
            "obstacles[0]",
            "reaches 1 mm beyond",
        ),
        (
            {"bounds": [0, 0, 10, 10], "obstacles": [{"polygon": [[1, 1], [2, 2]]}]},
            "obstacles[0].polygon",
            "3 to 1000",
        ),
        (
            {"bounds": [0, 0, 10, 10], "obstacles": [{"polygon": [[1, 1], [2, 2], [3, 3]]}]},
            "obstacles[0].polygon",
            "zero area",
        ),
        (
            {
                "bounds": [0, 0, 10, 10],
                "obstacles": [{"polygon": [[1, 1], [2, 1], [1, float("inf")]]}],
            },
            "obstacles[0].polygon[2][1]",
            "finite",
        ),
        (
            {
                "bounds": [0, 0, 10, 10],
                "obstacles": [{"polygon": [[1, 1], [4, 4], [4, 1], [1, 4]]}],
            },
            "obstacles[0].polygon",
            "Self-intersection",
        ),
        (
            {"bounds": [0, 0, 10, 10], "obstacles": [{"polygon": [[1, 1], [12, 1], [1, 5]]}]},
            "obstacles[0]",
            "reaches 2 mm beyond",
        ),
        (
            {"bounds": [0, 0, 10, 10], "obstacles": [{"polygon": [[1, 1], [2, 1], 7]}]},
            "obstacles[0].polygon[2]",
            "[x_mm, y_mm]",
        ),
        (
            {
                "bounds": [0, 0, 2000, 2000],
                "obstacles": [
                    {"polygon": [[1000 + math.cos(t), 1000 + math.sin(t)] for t in range(1001)]}
                ],
            },
            "obstacles[0].polygon",
            "at most 1000 vertices, got 1001",
        ),
        (
            {"bounds": [0, 0, 10, 10], "obstacles": [{"circle": [5, 5, 1]}] * 1001},
            "obstacles",
            "at most 1000",
        ),
    ],
)
def test_bad_maps_name_the_field_and_the_rule(data, field, words):
    with pytest.raises(InputError) as caught:
        parse_map(data)
    assert caught.value.field == field
    assert words in caught.value.rule


def test_map_field_names_carry_a_prefix_when_nested():
    with pytest.raises(InputError) as caught:
        parse_map({"bounds": [0, 0, 10, 10], "obstacles": [{"circle": [5, 5, -1]}]}, "map")
    assert caught.value.field == "map.obstacles[0].circle[2]"


def test_inflated_obstacles_cover_exactly_the_points_too_close_to_an_obstacle():
    obstacle_map = parse_map(
        {
            "bounds": [0, 0, 1000, 1000],
            "obstacles": [
                {"polygon": [[200, 200], [400, 200], [300, 380]]},
                {"circle": [700, 600, 90]},
            ],
        }
    )
    inflated = obstacle_map.inflated(EPUCK_RADIUS_MM, 20.0)
    points = np.random.default_rng(3).uniform(0, 1000, size=(20_000, 2))
    nearest = _distances_mm(obstacle_map, shapely.points(points)).min(axis=0)
    inside = shapely.intersects_xy(inflated, points[:, 0], points[:, 1])
    assert np.all(inside[nearest <= 57.0])
    # The polygons drawn around the true arcs stick out by less than 0.2 mm here.
    assert not np.any(inside[nearest > 57.2])
    assert obstacle_map.inflated(0.0, 0.0).area == pytest.approx(
        sum(g.area for g in obstacle_map.geometries)
    )


def test_a_circle_obstacle_contains_its_disc():
    disc = CircleObstacle(0.0, 0.0, 100.0).geometry()
    # Its edges touch the circle (up to rounding), so the polygon contains the disc.
    assert disc.contains(shapely.Point(0, 0).buffer(100.0 - 1e-9, quad_segs=256))
    assert not disc.contains(shapely.Point(0, 0).buffer(100.001, quad_segs=256))
    assert disc.area == pytest.approx(math.pi * 100.0**2, rel=2e-3)


def test_load_map_reads_a_map_or_a_document_holding_one(tmp_path):
    data = {"bounds": [0, 0, 100, 100], "obstacles": [{"circle": [50, 50, 10]}]}
    (tmp_path / "map.json").write_text(json.dumps(data))
    (tmp_path / "doc.json").write_text(json.dumps({"waypoints": [], "map": data}))
    assert load_map(tmp_path / "map.json") == load_map(tmp_path / "doc.json") == parse_map(data)
    (tmp_path / "bad.json").write_text("{")
    with pytest.raises(InputError, match="not valid JSON"):
        load_map(tmp_path / "bad.json")
    with pytest.raises(InputError, match="cannot read"):
        load_map(tmp_path / "missing.json")
    (tmp_path / "nested.json").write_text(json.dumps({"map": {"bounds": [0, 0, 1]}}))
    with pytest.raises(InputError) as caught:
        load_map(tmp_path / "nested.json")
    assert caught.value.field == "map.bounds"


# --- paths -------------------------------------------------------------------------------


def test_the_plan_reports_its_path_and_clears_the_inflated_obstacles():
    obstacle_map = _prm_map()
    result = plan_path(obstacle_map, PRM_START, PRM_GOAL, samples=800, seed=4)
    assert np.array_equal(result.waypoints[0], PRM_START)
    assert np.array_equal(result.waypoints[-1], PRM_GOAL)
    _assert_clear(obstacle_map, result.waypoints, CLEARANCE_MM)
    assert result.length_mm == pytest.approx(path_length_mm(result.waypoints))
    line = shapely.LineString(result.waypoints)
    edge = shapely.box(*obstacle_map.bounds).exterior.distance(line)
    exact = min(_distances_mm(obstacle_map, line).min(), edge)
    assert CLEARANCE_MM - 1e-6 <= result.min_clearance_mm <= exact + 1e-6
    assert exact - result.min_clearance_mm < 0.01 * CLEARANCE_MM
    assert result.roadmap_nodes == 802 and result.planning_ms > 0
    gaps = np.hypot(*np.diff(result.waypoints, axis=0).T)
    assert gaps.max() <= 100.0
    assert not result.waypoints.flags.writeable


def test_as_dict_is_exactly_the_documented_json_object():
    result = plan_path(_prm_map(), PRM_START, PRM_GOAL, samples=300)
    document = json.loads(json.dumps(result.as_dict()))
    assert set(document) == {
        "waypoints",
        "length_mm",
        "min_clearance_mm",
        "planning_ms",
        "roadmap_nodes",
    }
    assert document["waypoints"] == result.waypoints.tolist()
    assert all(len(point) == 2 for point in document["waypoints"])
    assert document["roadmap_nodes"] == 302


def test_same_seed_gives_the_same_path_and_the_global_rng_is_untouched():
    obstacle_map = _prm_map()
    np.random.seed(12345)
    state = np.random.get_state()
    first = plan_path(obstacle_map, PRM_START, PRM_GOAL, samples=600, seed=9)
    again = plan_path(obstacle_map, PRM_START, PRM_GOAL, samples=600, seed=9)
    assert np.array_equal(first.waypoints, again.waypoints)
    assert first.length_mm == again.length_mm
    assert first.min_clearance_mm == again.min_clearance_mm
    after = np.random.get_state()
    assert after[0] == state[0] and np.array_equal(after[1], state[1]) and after[2:] == state[2:]
    others = [plan_path(obstacle_map, PRM_START, PRM_GOAL, samples=600, seed=s) for s in (1, 2)]
    assert any(not np.array_equal(first.waypoints, o.waypoints) for o in others)


def test_an_open_platform_gives_the_straight_line():
    obstacle_map = parse_map({"bounds": [0, 0, 1000, 1000]})
    result = plan_path(obstacle_map, (100, 100), (900, 700), samples=50)
    assert result.length_mm == pytest.approx(1000.0)
    # On the line, evenly spaced, each gap well above d_T = 27 mm.
    dx, dy = (result.waypoints - (100, 100)).T
    assert np.abs(dx * 0.6 - dy * 0.8).max() < 1e-9
    gaps = np.hypot(*np.diff(result.waypoints, axis=0).T)
    assert gaps.min() == pytest.approx(gaps.max()) and 40 < gaps.min() <= 55


_ObstacleDraw = st.one_of(
    st.tuples(
        st.just("circle"),
        st.floats(100, 900),
        st.floats(100, 1100),
        st.floats(10, 90),
    ),
    st.tuples(
        st.just("box"),
        st.floats(100, 900),
        st.floats(100, 1100),
        st.floats(10, 90),
        st.floats(10, 90),
    ),
    st.tuples(
        st.just("triangle"),
        st.floats(100, 900),
        st.floats(100, 1100),
        st.floats(20, 90),
        st.floats(0, 2 * math.pi),
    ),
)


def _random_map(draws) -> ObstacleMap:
    obstacles = []
    for kind, x, y, *size in draws:
        if kind == "circle":
            obstacles.append({"circle": [x, y, size[0]]})
        elif kind == "box":
            w, h = size
            obstacles.append(
                {"polygon": [[x - w, y - h], [x + w, y - h], [x + w, y + h], [x - w, y + h]]}
            )
        else:
            r, turn = size
            obstacles.append(
                {
                    "polygon": [
                        [x + r * math.cos(turn + a), y + r * math.sin(turn + a)]
                        for a in (0, 2.2, 4.4)
                    ]
                }
            )
    return parse_map({"bounds": [0, 0, 1000, 1200], "obstacles": obstacles})


def _far_ends(free: FreeSpace, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """The lowest and the highest of 100 free points: a start and goal far apart."""
    points = sample_free(free, 100, np.random.default_rng(seed))
    return points[np.argmin(points[:, 1])], points[np.argmax(points[:, 1])]


@settings(max_examples=40)
@given(
    draws=st.lists(_ObstacleDraw, min_size=0, max_size=25),
    seed=st.integers(0, 2**32),
    margin=st.floats(0, 40),
    radius=st.floats(0, 60),
)
def test_every_segment_of_every_path_clears_the_inflated_obstacles(draws, seed, margin, radius):
    obstacle_map = _random_map(draws)
    start, goal = _far_ends(FreeSpace(obstacle_map, radius, margin), seed)
    try:
        result = plan_path(
            obstacle_map,
            start,
            goal,
            samples=300,
            seed=seed,
            margin_mm=margin,
            robot_radius_mm=radius,
        )
    except InputError as error:
        assert error.field == "path" and ("samples" in error.rule or "margin" in error.rule)
        return
    _assert_clear(obstacle_map, result.waypoints, radius + margin)
    assert np.array_equal(result.waypoints[0], start)
    assert np.array_equal(result.waypoints[-1], goal)
    assert result.min_clearance_mm >= radius + margin - 1e-6


@settings(max_examples=25)
@given(draws=st.lists(_ObstacleDraw, min_size=5, max_size=25), seed=st.integers(0, 2**32))
def test_shortcutting_and_every_later_step_never_lengthen_the_path(draws, seed):
    obstacle_map = _random_map(draws)
    free = FreeSpace(obstacle_map, EPUCK_RADIUS_MM, DEFAULT_MARGIN_MM)
    start, goal = _far_ends(free, seed)
    try:
        raw = roadmap_path(free, start, goal, 300, np.random.default_rng(seed))
    except InputError as error:
        assert error.field == "path"
        return
    _assert_clear(obstacle_map, raw, CLEARANCE_MM)
    short = shortcut_path(raw, free)
    # A subsequence of the roadmap path with the same ends, clear, and no longer.
    kept = [int(np.flatnonzero((raw == p).all(axis=1))[0]) for p in short]
    assert kept == sorted(kept) and kept[0] == 0 and kept[-1] == len(raw) - 1
    _assert_clear(obstacle_map, short, CLEARANCE_MM)
    steps = [raw, short]
    steps.append(resample_path(short, 55.0))
    assert path_length_mm(steps[-1]) == pytest.approx(path_length_mm(short), rel=1e-12)
    steps.append(thin_path(steps[-1], free, 40.0))
    steps.append(tighten_path(steps[-1], free))
    lengths = [path_length_mm(p) for p in steps]
    assert all(b <= a + 1e-9 for a, b in zip(lengths, lengths[1:], strict=False)), lengths
    _assert_clear(obstacle_map, steps[-1], CLEARANCE_MM)


def test_resampling_keeps_the_vertices_and_caps_the_spacing():
    path = np.array([[0.0, 0.0], [100.0, 0.0], [100.0, 30.0], [400.0, 30.0]])
    dense = resample_path(path, 55.0)
    assert all((dense == p).all(axis=1).any() for p in path)
    gaps = np.hypot(*np.diff(dense, axis=0).T)
    assert gaps.max() <= 55.0 and path_length_mm(dense) == pytest.approx(430.0)
    assert len(dense) == 1 + 2 + 1 + 6


# --- errors that help --------------------------------------------------------------------


def _moved_mm(rule: str) -> float:
    return float(re.search(r"move it at least ([0-9.]+) mm", rule).group(1))


def test_start_inside_an_obstacle_says_which_and_how_deep():
    obstacle_map = _prm_map()  # obstacles[2] is the circle (420, 850) r 80
    with pytest.raises(InputError) as caught:
        plan_path(obstacle_map, (430, 850), PRM_GOAL)
    assert caught.value.field == "start"
    rule = caught.value.rule
    assert "inside obstacles[2]" in rule
    assert "70.0 mm deep" in rule
    # The nearest free point: the inflated circle's edge, 80 + 62 - 10 = 132 mm away.
    assert _moved_mm(rule) == pytest.approx(132.0, abs=0.25)


def test_goal_inside_the_margin_says_how_far_it_is_and_must_move():
    obstacle_map = _prm_map()
    goal = (420 + 80 + 30, 850)  # 30 mm from the circle's edge, 62 needed
    with pytest.raises(InputError) as caught:
        plan_path(obstacle_map, PRM_START, goal)
    assert caught.value.field == "goal"
    rule = caught.value.rule
    assert "30.0 mm from obstacles[2]" in rule and "needs 62 mm" in rule
    assert _moved_mm(rule) == pytest.approx(32.0, abs=0.25)


def test_start_or_goal_off_the_platform_or_too_near_its_edge():
    obstacle_map = _prm_map()
    with pytest.raises(InputError) as caught:
        plan_path(obstacle_map, (-50, 200), PRM_GOAL)
    assert caught.value.field == "start" and "50.0 mm outside the platform bounds" in str(
        caught.value
    )
    with pytest.raises(InputError) as caught:
        plan_path(obstacle_map, PRM_START, (700, 1480))
    assert caught.value.field == "goal"
    assert "20.0 mm from the platform edge" in caught.value.rule
    assert "move it 42.0 mm inwards" in caught.value.rule


def test_no_path_through_a_gap_narrower_than_the_robot_says_so():
    obstacle_map = _wall_map(gap_mm=110.0)  # 110 mm < 2 × 62 mm
    with pytest.raises(InputError) as caught:
        plan_path(obstacle_map, (500, 300), (500, 700))
    assert caught.value.field == "path"
    assert "no path exists" in caught.value.rule and "smaller margin" in caught.value.rule
    # Without the margin it opens: 2 × 37 < 110, and the straight line is clear.
    result = plan_path(obstacle_map, (500, 300), (500, 700), margin_mm=0.0)
    _assert_clear(obstacle_map, result.waypoints, EPUCK_RADIUS_MM)
    assert result.length_mm == pytest.approx(400.0)


def test_a_roadmap_too_sparse_for_the_gap_suggests_more_samples():
    obstacle_map = _wall_map(gap_mm=250.0)
    with pytest.raises(InputError) as caught:
        plan_path(obstacle_map, (500, 200), (150, 800), samples=1)
    assert caught.value.field == "path"
    assert "more samples" in caught.value.rule and "smaller margin" in caught.value.rule
    result = plan_path(obstacle_map, (500, 200), (150, 800), samples=1000)
    _assert_clear(obstacle_map, result.waypoints, CLEARANCE_MM)


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"samples": 0}, "samples"),
        ({"samples": 2.5}, "samples"),
        ({"samples": True}, "samples"),
        ({"samples": 10**6}, "samples"),
        ({"seed": -1}, "seed"),
        ({"seed": 1.5}, "seed"),
        ({"margin_mm": float("nan")}, "margin_mm"),
        ({"margin_mm": -1.0}, "margin_mm"),
        ({"margin_mm": 600.0}, "margin_mm"),
        ({"robot_radius_mm": -5.0}, "robot_radius_mm"),
        ({"start": (1, 2, 3)}, "start"),
        ({"goal": ("x", 2)}, "goal[0]"),
        ({"goal": PRM_START}, "goal"),
    ],
)
def test_bad_arguments_name_the_field(kwargs, field):
    arguments = {"start": PRM_START, "goal": PRM_GOAL, **kwargs}
    with pytest.raises(InputError) as caught:
        plan_path(_prm_map(), **arguments)
    assert caught.value.field == field


def test_too_little_free_space_to_sample_says_so():
    # Free for a 40 mm robot: x, y <= 960 and x + y > 1834.4 + 40·√2, a triangle of 0.05 %.
    corner = [[0, 0], [1000, 0], [1000, 834.4], [834.4, 1000], [0, 1000]]
    obstacle_map = parse_map({"bounds": [0, 0, 1000, 1000], "obstacles": [{"polygon": corner}]})
    with pytest.raises(InputError) as caught:
        plan_path(obstacle_map, (955, 955), (950, 958), margin_mm=0.0, robot_radius_mm=40.0)
    assert caught.value.field == "map" and "too little to sample" in caught.value.rule


# --- the prm preset ----------------------------------------------------------------------


def test_prm_preset_is_planned_on_its_map_and_faces_waypoint_1():
    preset = get_preset("prm")
    obstacle_map = parse_map(preset.map)
    assert obstacle_map.bounds == (0.0, 0.0, 1000.0, 1500.0) and len(obstacle_map.obstacles) >= 4
    waypoints = preset.waypoints
    assert np.array_equal(waypoints[0], PRM_START) and np.array_equal(waypoints[-1], PRM_GOAL)
    assert 20 <= len(waypoints) <= 45
    gaps = np.hypot(*np.diff(waypoints, axis=0).T)
    assert gaps.min() > 27.0 * 1.4 and gaps.max() <= 100.0
    _assert_clear(obstacle_map, waypoints, CLEARANCE_MM)
    (x0, y0), (x1, y1) = waypoints[:2]
    assert preset.start_pose == (200.0, 200.0, pytest.approx(math.atan2(y1 - y0, x1 - x0)))
    # The straight line from start to goal is blocked: the obstacles are in the way.
    direct = shapely.LineString([PRM_START, PRM_GOAL])
    assert _distances_mm(obstacle_map, direct).min() < CLEARANCE_MM
    # The preset is the planner's output for its map with seed 0.
    again = plan_path(obstacle_map, PRM_START, PRM_GOAL, seed=0)
    assert np.array_equal(again.waypoints, waypoints)
    # Callers get their own map document.
    preset.map["obstacles"].clear()
    assert get_preset("prm").map["obstacles"]


def test_prm_preset_run_reaches_the_goal_without_touching_an_obstacle():
    preset = get_preset("prm")
    obstacle_map = parse_map(preset.map)
    result = simulate(preset.waypoints, start_pose=preset.start_pose)
    assert result.metrics["reached_goal"]
    trace = np.column_stack([result.column("x_mm"), result.column("y_mm")])
    nearest = _distances_mm(obstacle_map, shapely.points(trace)).min(axis=0)
    assert nearest.min() > EPUCK_RADIUS_MM
    xmin, ymin, xmax, ymax = obstacle_map.bounds
    assert np.all(trace >= np.array([xmin, ymin]) + EPUCK_RADIUS_MM)
    assert np.all(trace <= np.array([xmax, ymax]) - EPUCK_RADIUS_MM)


# --- hilare plan ---------------------------------------------------------------------------


@pytest.fixture
def map_file(tmp_path):
    path = tmp_path / "map.json"
    path.write_text(json.dumps(get_preset("prm").map))
    return path


def test_plan_json_prints_exactly_the_plan_object(cli, map_file):
    code, out, err = cli(
        "plan",
        "--map",
        str(map_file),
        "--start",
        "200",
        "200",
        "--goal",
        "700",
        "1400",
        "--samples",
        "700",
        "--seed",
        "3",
        "--json",
    )
    assert code == 0 and err == ""
    assert out.count("\n") == 1
    document = json.loads(out)
    expected = plan_path(_prm_map(), PRM_START, PRM_GOAL, samples=700, seed=3).as_dict()
    assert document.keys() == expected.keys()
    assert document["waypoints"] == expected["waypoints"]
    assert document["length_mm"] == expected["length_mm"]
    assert document["roadmap_nodes"] == 702


def test_plan_out_writes_a_waypoint_file_that_simulate_and_plan_read(cli, map_file, tmp_path):
    out_file = tmp_path / "planned" / "waypoints.json"
    code, out, _ = cli(
        "plan",
        "--map",
        str(map_file),
        "--start",
        "200",
        "200",
        "--goal",
        "700",
        "1400",
        "--margin",
        "30",
        "--out",
        str(out_file),
    )
    assert code == 0 and f"wrote {out_file}" in out
    waypoints, start_pose = load_waypoints(out_file)
    expected = plan_path(_prm_map(), PRM_START, PRM_GOAL, margin_mm=30.0)
    assert np.array_equal(waypoints, expected.waypoints)
    (x0, y0), (x1, y1) = waypoints[:2]
    assert start_pose == (200.0, 200.0, pytest.approx(math.atan2(y1 - y0, x1 - x0)))
    assert load_map(out_file) == _prm_map()
    code, out, _ = cli("simulate", "--waypoints", str(out_file), "--json")
    assert code == 0 and json.loads(out)["reached_goal"]


def test_presets_prm_json_prints_waypoints_start_pose_and_map(cli):
    code, out, _ = cli("presets", "prm", "--json")
    document = json.loads(out)
    preset = get_preset("prm")
    assert code == 0
    assert document == {
        "waypoints": preset.waypoints.tolist(),
        "start_pose": list(preset.start_pose),
        "map": preset.map,
    }


@pytest.mark.parametrize(
    "argv, words",
    [
        (["--start", "420", "850", "--goal", "700", "1400"], "start: (420, 850) is inside"),
        (["--start", "200", "200", "--goal", "700", "1600"], "goal: (700, 1600) is 100.0 mm"),
        (
            ["--start", "200", "200", "--goal", "700", "1400", "--samples", "0"],
            "--samples: must be",
        ),
        (["--start", "200", "200", "--goal", "700", "1400", "--samples", "x"], "invalid int"),
        (["--start", "200", "nan", "--goal", "700", "1400"], "start[1]: must be finite"),
        (
            ["--start", "200", "200", "--goal", "700", "1400", "--margin", "-1"],
            "--margin: must be >= 0",
        ),
        (["--start", "200", "200"], "--goal"),
    ],
)
def test_plan_bad_input_exits_2_with_one_line(cli, map_file, argv, words):
    code, out, err = cli("plan", "--map", str(map_file), *argv)
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and err.startswith("error: ") and words in err


def test_plan_bad_map_file_exits_2_with_one_line(cli, tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"bounds": [0, 0, 100, 100], "obstacles": [{"circle": [5, 5]}]}))
    for path, words in ((bad, "obstacles[0].circle"), (tmp_path / "none.json", "--map")):
        code, out, err = cli("plan", "--map", str(path), "--start", "1", "1", "--goal", "2", "2")
        assert code == 2 and out == "" and err.count("\n") == 1 and words in err
