"""The Compare tab and the Gains tab's control law in the real app (viser headless, no
browser): widgets pressed as a client would press them submit jobs and runs, and a finished
comparison's robots drive the path in step."""

from __future__ import annotations

import numpy as np
import pytest

from app.records import ComparisonRecord
from app.scene.compare_layer import Replay
from app.scene.panels.compare import ComparePanel, table_text
from app.scene.panels.gains import GainsPanel
from app.scene.panels.run import RunPanel
from hilare_core.controllers import Controller
from hilare_core.simulate import simulate
from tests.support.viser_handles import press

L_PATH = [[200.0, 200.0], [320.0, 200.0], [320.0, 300.0]]


@pytest.fixture
def scene(client):
    return client.app.state.scene


def _panel(scene, kind):
    return next(p for p in scene.panels if isinstance(p, kind))


def test_run_uses_the_law_and_parameters_chosen_in_the_gains_tab(scene, wait_until):
    scene.model.replace({"waypoints": L_PATH})
    gains, run = _panel(scene, GainsPanel), _panel(scene, RunPanel)
    law = gains.law
    assert law.values["pure_pursuit"]["lookahead_mm"].visible is False
    law.law.value = "pure_pursuit"
    wait_until(lambda: law.values["pure_pursuit"]["lookahead_mm"].visible, "its parameter shown")
    assert not law.values["turn_then_go"]["turn_gain_1_s"].visible
    law.values["pure_pursuit"]["lookahead_mm"].value = 0.0  # the range is (0, 1000]
    run.speed.value = 50
    press(run.run_button)  # refused: a notification, no run
    assert scene.runs.list()[1] == 0
    law.values["pure_pursuit"]["lookahead_mm"].value = 55.0
    press(run.run_button)
    records, total = scene.runs.list()
    assert total == 1
    record = scene.runs.get(records[0].id)
    assert record.controller == {"name": "pure_pursuit", "lookahead_mm": 55.0}


def test_compare_replays_the_laws_robots_in_step_to_their_ends(scene, wait_until):
    scene.model.replace({"waypoints": L_PATH})
    panel = _panel(scene, ComparePanel)
    for name, check in panel.checks.items():
        check.value = name in ("kanayama", "turn_then_go")
    panel.speed.value = 50
    press(panel.compare_button)
    (record,), total = scene.comparisons.list()
    assert total == 1 and record.source == "gui"
    assert [c["name"] for c in record.controllers] == ["kanayama", "turn_then_go"]
    wait_until(lambda: panel.replay is not None, "the replay to start")
    replay = panel.replay
    wait_until(lambda: panel.frames_shown == replay.n_frames, "the replay to end")
    assert replay.names == ("kanayama", "turn_then_go")
    for name in replay.names:
        expected = simulate(L_PATH, start_pose=record.start_pose, controller=Controller(name))
        robot = scene.server.scene.get_handle_by_name(f"/compare/robots/{name}")
        end = expected.trace[-1]
        np.testing.assert_allclose(robot.position[:2], end[[12, 13]] / 1000.0, atol=1e-9)
        assert scene.server.scene.get_handle_by_name(f"/compare/trails/{name}/0") is not None
    wait_until(lambda: "| **turn_then_go** (blue) |" in panel.table.content, "the table")
    assert panel.table.content.startswith("**done** · 100%")
    assert not panel.progress.visible and not panel.compare_button.disabled


def test_compare_refuses_no_law_and_submits_nothing(scene):
    scene.model.replace({"waypoints": L_PATH})
    panel = _panel(scene, ComparePanel)
    for check in panel.checks.values():
        check.value = False
    press(panel.compare_button)
    assert scene.comparisons.list()[1] == 0


def test_replay_frames_step_simulated_time_at_the_speed():
    poses = (np.zeros((3001, 3)), np.zeros((1001, 3)))
    replay = Replay(names=("a", "b"), poses=poses, dt_s=0.001, speed=10.0)
    # 30 frames a second at 10 × real time: a frame is 1/3 s of simulated time.
    assert replay.tick_of(3, 0) == 1000 and replay.tick_of(1, 0) == 333
    assert replay.tick_of(9, 0) == 3000 and replay.tick_of(9, 1) == 1000  # b has ended
    assert replay.n_frames == 10  # frames 0 ... 9; the last shows 3 s


def test_the_table_shows_mean_and_half_width_per_law():
    def row(name, ci):
        return {
            "controller": name,
            "params": {"lookahead_mm": 40.0},
            "mean": {"avg_cross_track_error_mm": 1.5, "avg_linear_velocity_error_mm_s": 2.0,
                     "duration_s": 9.0},
            "ci95": {"avg_cross_track_error_mm": ci, "avg_linear_velocity_error_mm_s": None,
                     "duration_s": [9.0, 9.0]},
            "reached_fraction": 0.5,
        }  # fmt: skip

    record = ComparisonRecord.model_validate(
        {
            "id": "x", "url": "/api/compare/x", "status": "done", "source": "gui",
            "created_at": "t", "started_at": "t", "finished_at": "t", "error": None,
            "preset": None, "waypoints": L_PATH[:2], "start_pose": [0, 0, 0],
            "controllers": [{"name": "pure_pursuit"}], "params": {}, "tuned": False,
            "tune_evaluations": 1, "runs": 4, "seed": 0, "disturbance": {}, "progress": 1.0,
            "result": {"controllers": [row("pure_pursuit", [1.0, 2.0]), row("kanayama", None)],
                       "runs": 4, "tuned": False},
        }
    )  # fmt: skip
    text = table_text(record)
    assert "| **pure_pursuit** (orange) | 1.50 ± 0.50 | 2.00 | 9.0 | 50% |" in text
    assert "| **kanayama** (blue) | 1.50 | 2.00 | 9.0 | 50% |" in text
    assert "- pure_pursuit: lookahead_mm 40" in text


def test_an_edited_path_takes_the_comparison_robots_away(scene, wait_until):
    scene.model.replace({"waypoints": L_PATH})
    panel = _panel(scene, ComparePanel)
    panel.speed.value = 50
    press(panel.compare_button)
    wait_until(lambda: panel.replay is not None, "the replay to start")
    nodes = scene.server.scene
    assert nodes.get_handle_by_name("/compare/robots/kanayama") is not None
    assert nodes.get_handle_by_name("/robot").visible is False
    scene.model.replace({"waypoints": L_PATH[:2]})
    assert nodes.get_handle_by_name("/compare/robots/kanayama") is None
    assert nodes.get_handle_by_name("/robot").visible is True
