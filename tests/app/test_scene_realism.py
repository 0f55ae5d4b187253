"""The Realism tab in the real app (viser headless, no browser): the profile dropdown fills the
sigmas, typed values are checked with the field's rule, Run uses the profile and seed (the run
equals `simulate` with them) and draws the true and the estimated trail, and Run × N runs an
experiment equal to `run_monte_carlo`, drawing its true paths."""

from __future__ import annotations

from dataclasses import asdict

import numpy as np
import pytest

from app.scene.layers import EXPERIMENT_TRAIL_COLOR, TRAIL_COLOR, TRUE_TRAIL_COLOR
from app.scene.panels.realism import CUSTOM, RealismPanel
from app.scene.panels.run import RunPanel
from hilare_core.disturbance import PROFILES
from hilare_core.montecarlo import run_monte_carlo
from hilare_core.simulate import simulate
from tests.support.viser_handles import press

SHORT = [[200.0, 200.0], [420.0, 200.0], [420.0, 380.0]]


@pytest.fixture
def scene(client):
    return client.app.state.scene


@pytest.fixture
def realism(scene) -> RealismPanel:
    return next(p for p in scene.panels if isinstance(p, RealismPanel))


def color(cloud) -> tuple[int, ...]:
    """The colour of a one-colour point cloud."""
    return tuple(int(c) for c in np.reshape(cloud.colors, (-1, 3))[0])


def shown_fields(panel: RealismPanel) -> dict:
    return {name: handle.value for name, handle in panel.fields.items()}


def test_the_profile_dropdown_fills_the_sigmas(realism):
    assert realism.profile_choice.options == ("ideal", "experiment", CUSTOM)
    assert realism.profile_choice.value == "ideal"
    assert shown_fields(realism) == dict.fromkeys(asdict(PROFILES["ideal"]), 0.0)
    realism.profile_choice.value = "experiment"
    assert shown_fields(realism) == asdict(PROFILES["experiment"])
    realism.profile_choice.value = "ideal"
    assert shown_fields(realism) == dict.fromkeys(asdict(PROFILES["ideal"]), 0.0)
    realism.fields["slip_sigma"].value = 0.02
    assert realism.profile_choice.value == CUSTOM
    assert realism.run_settings()["disturbance"].slip_sigma == 0.02
    realism.fields["slip_sigma"].value = 0.0  # every field 0 again: that is `ideal`
    assert realism.profile_choice.value == "ideal"
    realism.profile_choice.value = "experiment"
    assert shown_fields(realism) == asdict(PROFILES["experiment"])
    assert realism.check.content == ""


def test_a_bad_sigma_shows_its_rule_and_run_submits_nothing(scene, realism):
    realism.fields["step_loss_probability"].value = 1.5
    assert realism.check.content == "**step_loss_probability**: must be in [0, 1], got 1.5"
    assert realism.profile_choice.value == CUSTOM
    realism.fields["step_loss_probability"].value = 0.01
    assert realism.check.content == ""
    realism.fields["slip_sigma"].value = 0.7
    assert realism.check.content.startswith("**slip_sigma**: must be <= 0.5")
    scene.model.replace({"waypoints": SHORT})
    run = next(p for p in scene.panels if isinstance(p, RunPanel))
    press(run.run_button)
    press(realism.run_n_button)
    assert scene.runs.list()[1] == 0
    assert scene.experiments.list()[1] == 0


def shows_done(run: RunPanel, run_id: str) -> bool:
    """The Run tab names this run, done: "run e5c572 · gui · … · **done**"."""
    title = run.metrics.content.split("\n")[0]
    return title.startswith(f"run {run_id[:6]} ") and title.endswith("· **done**")


def test_run_uses_the_profile_and_seed_and_draws_both_trails(scene, realism, wait_until):
    scene.model.replace({"waypoints": SHORT})
    realism.profile_choice.value = "experiment"
    realism.seed.value = 5
    run = next(p for p in scene.panels if isinstance(p, RunPanel))
    run.speed.value = 50
    press(run.run_button)
    records, total = scene.runs.list()
    assert total == 1
    record = scene.runs.get(records[0].id)
    assert record.seed == 5 and record.disturbance == asdict(PROFILES["experiment"])
    wait_until(lambda: shows_done(run, record.id), "the end of the run")
    expected = simulate(SHORT, disturbance="experiment", seed=5)
    assert scene.runs.get(record.id).metrics == expected.metrics
    nodes = scene.server.scene
    estimate = nodes.get_handle_by_name("/run/trail/0")
    true = nodes.get_handle_by_name("/run/true_trail/0")
    assert estimate is not None and true is not None
    assert color(estimate) == TRAIL_COLOR and color(true) == TRUE_TRAIL_COLOR


def test_an_ideal_run_draws_only_the_estimate(scene, realism, wait_until):
    scene.model.replace({"waypoints": SHORT})
    run = next(p for p in scene.panels if isinstance(p, RunPanel))
    run.speed.value = 50
    press(run.run_button)
    record = scene.runs.list()[0][0]
    wait_until(lambda: shows_done(run, record.id), "the end of the run")
    assert scene.server.scene.get_handle_by_name("/run/trail/0") is not None
    assert scene.server.scene.get_handle_by_name("/run/true_trail/0") is None


def test_run_times_n_equals_run_monte_carlo_and_draws_the_true_paths(scene, realism, wait_until):
    scene.model.replace({"waypoints": SHORT})
    realism.profile_choice.value = "experiment"
    realism.seed.value = 4
    realism.n_runs.value = 6
    press(realism.run_n_button)
    records, total = scene.experiments.list()
    assert total == 1 and records[0].source == "gui" and records[0].runs == 6
    wait_until(lambda: realism.summary.content.startswith("**done**"), "the experiment's summary")
    expected = run_monte_carlo(SHORT, disturbance="experiment", runs=6, seed=4).summary()
    assert scene.experiments.get(records[0].id).result == expected
    mean = expected["mean"]["avg_cross_track_error_mm"]
    low, high = expected["ci95"]["avg_cross_track_error_mm"]
    half = (high - low) / 2
    assert f"avg cross-track error **{mean:.3f} ± {half:.3f} mm**" in realism.summary.content
    wait_until(lambda: realism.drawn_trails == 6, "the six true paths")
    cloud = scene.server.scene.get_handle_by_name("/experiment/trails")
    assert cloud is not None and color(cloud) == EXPERIMENT_TRAIL_COLOR
    # Six paths of ~400 mm, thinned to a point every 4 mm or more.
    assert 6 * 50 < len(cloud.points) < 6 * 200
    # Another path clears them: they were the runs of the old one.
    scene.model.replace({"waypoints": [[100.0, 100.0], [300.0, 100.0]]})
    assert scene.server.scene.get_handle_by_name("/experiment/trails") is None
