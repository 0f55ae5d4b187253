"""The control panel's tabs in the real app (viser headless, no browser): buttons pressed as a
client would press them change the model, submit runs and tuning jobs, and the widgets show
what happened."""

from __future__ import annotations

import pytest

from app.jobs import JobEvent, JobStatus
from app.records import TuneRecord
from app.scene.panels.gains import GAIN_FIELDS, GainsPanel
from app.scene.panels.past_runs import PastRunsPanel
from app.scene.panels.path import PathPanel
from app.scene.panels.run import RunPanel
from app.scene.panels.tune import TunePanel
from hilare_core.controller import ControllerParams
from tests.support.viser_handles import press

SHORT = [[200.0, 200.0], [320.0, 200.0]]


@pytest.fixture
def scene(client):
    return client.app.state.scene


def test_the_tabs_are_built_in_order(scene):
    titles = [panel.title for panel in scene.panels]
    assert titles == [
        "Path", "Run", "Realism", "Gains", "Tune", "Runs", "Replay", "Compare", "Controllers",
        "Files", "Help",
    ]  # fmt: skip
    assert scene.publisher is not None and scene.layers is not None


def test_mode_buttons_switch_the_model_and_the_folders(scene):
    path = next(p for p in scene.panels if isinstance(p, PathPanel))
    mode_group = path.mode
    press(mode_group, "Obstacles")
    assert scene.model.snapshot().mode == "obstacles"
    assert path.obstacle_folder.visible and not path.waypoint_folder.visible
    assert path.hint.content.startswith("**Obstacles** · click two corners")
    press(mode_group, "Plan")
    assert path.plan_folder.visible and not path.obstacle_folder.visible
    press(mode_group, "Waypoints")
    assert (
        path.hint.content
        == "**Waypoints** · 0 waypoints · click the ground to add one, drag one to move it"
    )


def test_gains_reset_to_the_papers_values(scene):
    gains = next(p for p in scene.panels if isinstance(p, GainsPanel))
    gains.set_gains({"k2": 1.5, "d_t_mm": 40.0, "not_a_gain": 1.0})
    assert gains.params()["k2"] == 1.5 and gains.params()["d_t_mm"] == 40.0
    reset = gains.reset_button
    press(reset)
    paper = ControllerParams()
    assert gains.params() == {name: getattr(paper, name) for name in GAIN_FIELDS}


def test_run_refuses_an_empty_path_and_submits_nothing(scene):
    run = next(p for p in scene.panels if isinstance(p, RunPanel))
    press(run.run_button)
    assert scene.runs.list()[1] == 0


def test_run_plays_the_drawn_path_with_the_panels_gains(scene, client, wait_until):
    scene.model.replace({"waypoints": SHORT})
    gains = next(p for p in scene.panels if isinstance(p, GainsPanel))
    gains.set_gains({"v_r_mm_s": 45.0})
    run = next(p for p in scene.panels if isinstance(p, RunPanel))
    run.speed.value = 50
    press(run.run_button)
    records, total = scene.runs.list()
    assert total == 1 and records[0].source == "gui" and records[0].realtime
    record = scene.runs.get(records[0].id)
    assert record.params["v_r_mm_s"] == 45.0 and record.speed == 50.0
    title = f"run {record.id[:6]} · gui · 2 waypoints · **done**"
    wait_until(lambda: run.metrics.content.startswith(title), "the named metrics of the run")
    assert run.download.visible and run.shown_run == record.id
    assert run.pause_button.disabled and run.stop_button.disabled
    wait_until(lambda: not run.run_button.disabled, "Run enabled again")
    past = next(p for p in scene.panels if isinstance(p, PastRunsPanel))
    wait_until(lambda: any(record.id[:6] in o for o in past.choice.options), "the runs list")
    past.choice.value = next(o for o in past.choice.options if record.id[:6] in o)
    assert " 2 waypoints gui done " in past.choice.value
    press(past.show_button)
    assert scene.server.scene.get_handle_by_name(f"/past/{record.id}/trail") is not None
    assert scene.server.scene.get_handle_by_name(f"/past/{record.id}/path") is not None
    assert past.shown.content.startswith(f"**purple** trail: run {record.id[:6]} · gui")
    assert "avg cross-track error **" in past.shown.content


def test_a_tuning_front_fills_the_choice_and_its_gains_can_be_used(scene):
    tune = next(p for p in scene.panels if isinstance(p, TunePanel))
    front = [
        {
            "params": {"k1": 1.0, "k2": 2.0, "k3": 0.5, "v_max_mm_s": 60.0, "omega_max_rad_s": 2.0},
            "objectives": {"cte": 1.25, "vel": 3.5},
        },
    ]
    job = TuneRecord(
        id="job-1",
        url="/api/tune/job-1",
        status=JobStatus.RUNNING,
        source="api",
        created_at="2026-01-01T00:00:00.000+00:00",
        started_at="2026-01-01T00:00:00.010+00:00",
        finished_at=None,
        error=None,
        algorithm="mopso",
        particles=20,
        seed=0,
        velocity_metric="avg_linear_velocity_error_mm_s",
        preset=None,
        waypoints=SHORT,
        start_pose=(200.0, 200.0, 0.0),
        progress=0.5,
        evaluations=20,
        evaluations_total=40,
        front=front,
        hypervolume=None,
        reference_point=None,
    )
    tune.on_tune_event(JobEvent("started", "job-1", job))
    assert tune.progress.value == 50.0
    assert tune.tune_button.disabled and not tune.cancel_button.disabled
    assert tune.front_choice.options == ("1: 1.25 mm, 3.50 mm/s",)
    assert tune.status.content == "**running** · 20 of 40 evaluations · 1 points on the front"
    tune.front_choice.value = "1: 1.25 mm, 3.50 mm/s"
    press(tune.use_point_button)
    gains = next(p for p in scene.panels if isinstance(p, GainsPanel))
    assert gains.params()["k2"] == 2.0 and gains.params()["omega_max_rad_s"] == 2.0
    tune.on_tune_event(
        JobEvent(
            "finished", "job-1", job.model_copy(update={"status": JobStatus.DONE, "progress": 1.0})
        )
    )
    assert not tune.tune_button.disabled and tune.cancel_button.disabled


def test_the_hint_says_which_obstacle_is_selected(scene):
    path = next(p for p in scene.panels if isinstance(p, PathPanel))
    box = [[250, 700], [450, 700], [450, 850], [250, 850]]
    scene.model.replace({"waypoints": [], "obstacles": [{"polygon": box}]})
    press(path.mode, "Obstacles")
    assert scene.model.click((0.35, 0.775, 1.0), (0.0, 0.0, -1.0)) == "selected obstacle 0"
    assert path.hint.content == "**Obstacles** · obstacle 0 selected: **Delete** removes it"
