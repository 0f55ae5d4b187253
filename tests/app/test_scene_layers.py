"""The scene's layers drawn into a real, headless viser server: which nodes exist, where."""

from __future__ import annotations

import math

import numpy as np
import pytest

from app.scene.layers import OBSTACLE_COLOR, PAST_RUN_COLORS, SELECTED_COLOR, SceneLayers
from app.scene.model import SceneState
from hilare_core.maps import DEFAULT_PLATFORM_MM, ObstacleMap, parse_map
from tests.support.server import free_port
from tests.support.viser_handles import headless_server

WAYPOINTS = ((200.0, 200.0), (600.0, 200.0), (600.0, 500.0))


@pytest.fixture
def layers():
    server = headless_server(free_port())
    layers = SceneLayers(server)
    layers.draw_static()
    yield layers
    server.stop()


def node(layers: SceneLayers, name: str):
    return layers.scene.get_handle_by_name(name)


def test_path_layer_draws_waypoints_segments_and_puts_the_robot_at_the_start(layers):
    layers.draw_path(SceneState(waypoints=WAYPOINTS), idle=True)
    discs = node(layers, "/path/waypoints")
    expected_m = np.array([[x / 1000, y / 1000, 0.0] for x, y in WAYPOINTS])
    assert np.allclose(discs.batched_positions, expected_m)
    assert node(layers, "/path/segments") is not None
    assert node(layers, "/path/start") is not None
    robot = node(layers, "/robot")
    assert np.allclose(robot.position, (0.2, 0.2, 0.0))
    # Waypoint 0 faces waypoint 1 along +x: no rotation.
    assert np.allclose(robot.wxyz, (1.0, 0.0, 0.0, 0.0))


def test_an_empty_path_removes_its_nodes(layers):
    layers.draw_path(SceneState(waypoints=WAYPOINTS), idle=True)
    layers.draw_path(SceneState(), idle=True)
    for name in ("/path/waypoints", "/path/segments", "/path/start"):
        assert node(layers, name) is None, name


def test_a_given_start_pose_turns_the_robot(layers):
    state = SceneState(waypoints=WAYPOINTS, start_pose=(300.0, 100.0, math.pi / 2))
    layers.draw_path(state, idle=True)
    robot = node(layers, "/robot")
    assert np.allclose(robot.position, (0.3, 0.1, 0.0))
    assert np.allclose(robot.wxyz, (math.cos(math.pi / 4), 0.0, 0.0, math.sin(math.pi / 4)))


def test_obstacles_are_drawn_selected_and_removed(layers):
    two = parse_map(
        {
            "bounds": list(DEFAULT_PLATFORM_MM),
            "obstacles": [
                {"circle": [300, 300, 50]},
                {"polygon": [[500, 500], [600, 500], [600, 600]]},
            ],
        }
    )
    layers.draw_obstacles(SceneState(obstacle_map=two, selected=1))
    assert tuple(node(layers, "/obstacles/0").color) == OBSTACLE_COLOR
    assert tuple(node(layers, "/obstacles/1").color) == SELECTED_COLOR
    assert node(layers, "/margin/fill") is not None
    layers.color_obstacles(SceneState(obstacle_map=two, selected=0))
    assert tuple(node(layers, "/obstacles/0").color) == SELECTED_COLOR
    one = parse_map(
        {"bounds": list(DEFAULT_PLATFORM_MM), "obstacles": [{"circle": [300, 300, 50]}]}
    )
    layers.draw_obstacles(SceneState(obstacle_map=one))
    assert node(layers, "/obstacles/1") is None and node(layers, "/obstacles/0") is not None
    layers.draw_obstacles(SceneState(obstacle_map=ObstacleMap(DEFAULT_PLATFORM_MM)))
    assert node(layers, "/obstacles/0") is None and node(layers, "/margin/fill") is None


def test_pending_clicks_and_plan_ends_follow_the_mode(layers):
    state = SceneState(
        mode="plan", pending=((100.0, 100.0), (200.0, 100.0)), plan_start=(50.0, 60.0)
    )
    layers.draw_pending(state)
    assert node(layers, "/edit/pending") is not None
    assert node(layers, "/edit/pending_lines") is not None
    assert np.allclose(node(layers, "/plan/start").position, (0.05, 0.06, 0.015))
    assert node(layers, "/plan/goal") is None
    layers.draw_pending(SceneState(mode="waypoints", plan_start=(50.0, 60.0)))
    for name in ("/edit/pending", "/edit/pending_lines", "/plan/start"):
        assert node(layers, name) is None, name


def test_a_run_layer_shows_a_foreign_path_and_an_edit_clears_it(layers):
    layers.start_run_layer([[0, 0], [500, 0]], d_t_mm=27.0, own_path=False)
    assert node(layers, "/run/path") is not None
    layers.move_target((500.0, 0.0))
    assert np.allclose(node(layers, "/run/target").position, (0.5, 0.0, 0.0))
    layers.draw_path(SceneState(waypoints=WAYPOINTS), idle=False)  # still playing: kept
    assert node(layers, "/run/target") is not None
    layers.draw_path(SceneState(waypoints=WAYPOINTS), idle=True)
    assert node(layers, "/run/target") is None and node(layers, "/run/path") is None
    layers.start_run_layer(WAYPOINTS, d_t_mm=27.0, own_path=True)
    assert node(layers, "/run/path") is None


def test_the_newest_trail_chunk_grows_in_place(layers):
    layers.start_run_layer(WAYPOINTS, d_t_mm=27.0, own_path=True)
    layers.draw_trail_chunks([(0, np.array([[0.0, 0.0], [10.0, 0.0]]))])
    first = node(layers, "/run/trail/0")
    layers.draw_trail_chunks([(0, np.array([[0.0, 0.0], [10.0, 0.0], [20.0, 0.0]]))])
    assert node(layers, "/run/trail/0") is first
    assert np.allclose(first.points[:, 0], [0.0, 0.01, 0.02], atol=1e-4)  # float16


def test_a_past_run_is_drawn_over_its_own_path_and_outlives_a_new_live_run(layers):
    layers.draw_past_run(
        "r1", WAYPOINTS, np.array([[0.0, 0.0], [100.0, 0.0], [200.0, 0.0]]), PAST_RUN_COLORS[0]
    )
    trail = node(layers, "/past/r1/trail")
    assert np.allclose(trail.points[:, 0], [0.0, 0.1, 0.2], atol=1e-3)  # float16
    assert node(layers, "/past/r1/path") is not None
    layers.start_run_layer(WAYPOINTS, d_t_mm=27.0, own_path=True)
    assert node(layers, "/past/r1/trail") is trail
    layers.clear_past_runs()
    assert node(layers, "/past/r1/trail") is None and node(layers, "/past/r1/path") is None
