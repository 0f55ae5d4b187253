"""Runs on a Dask cluster of 2 worker processes equal the local runs (extra `cluster`)."""

import numpy as np
import pytest

from hilare_core.controller import ControllerParams
from hilare_core.controller_comparison import run_comparison
from hilare_core.controllers import Controller
from hilare_core.montecarlo import run_monte_carlo
from hilare_core.presets import get_preset
from hilare_core.simulate import simulate_batch
from hilare_core.tuning import run_tuning

L_PATH = np.array([[0.0, 0.0], [150.0, 0.0], [150.0, 150.0]])


@pytest.fixture(scope="module")
def executor():
    # Imported here, not at collection, so the session's other tests never load distributed.
    distributed = pytest.importorskip(
        "distributed", reason="dask/distributed not installed (pip install -e '.[cluster]')"
    )
    from hilare_core.executor import DaskExecutor

    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster, distributed.Client(cluster) as client:  # fmt: skip
        yield DaskExecutor(client, chunk_rows=5)


def test_a_batch_in_chunks_on_two_workers_equals_the_local_batch(executor):
    preset = get_preset("step")
    rng = np.random.default_rng(1)
    params = [ControllerParams(omega_max_rad_s=w) for w in rng.uniform(0.3, 0.75, 12)]
    laws = [Controller(n) for n in ("kanayama", "pure_pursuit", "turn_then_go")] * 4
    disturbed = {"disturbance": "experiment", "seeds": list(range(12))}
    local = simulate_batch(
        preset.waypoints, params, start_pose=preset.start_pose, controllers=laws, **disturbed
    )
    remote = simulate_batch(
        preset.waypoints, params, start_pose=preset.start_pose, controllers=laws,
        executor=executor, **disturbed,
    )  # fmt: skip
    rows = {"ctrl_sets": np.zeros((12, 10)), "law_sets": np.zeros((12, 8))}
    rows.update(max_ticks=np.zeros(12), seeds=np.zeros(12))
    assert len(executor.chunks(rows)) == 3
    np.testing.assert_array_equal(remote.summaries, local.summaries)
    np.testing.assert_array_equal(remote.arrivals_s, local.arrivals_s)
    np.testing.assert_array_equal(remote.drawn, local.drawn)
    assert len(set(local.summaries[:, 0])) > 1  # the seeds drew different robots
    # The workers ran it: their processes have the kernel loaded.
    loaded = executor.client.run(
        lambda: "hilare_core.simulate" in __import__("sys").modules
    )  # fmt: skip
    assert len(loaded) == 2 and all(loaded.values())


def test_tuning_and_comparison_on_the_cluster_equal_local_ones(executor):
    options = {"evaluations": 24, "particles": 8, "seed": 3, "controller": "pure_pursuit"}
    local = run_tuning([L_PATH], **options)
    remote = run_tuning([L_PATH], executor=executor, **options)
    assert remote.front == local.front and remote.front
    local_cmp = run_comparison(L_PATH, ["kanayama", "turn_then_go"], runs=3)
    remote_cmp = run_comparison(L_PATH, ["kanayama", "turn_then_go"], runs=3, executor=executor)
    assert remote_cmp.as_dict() == local_cmp.as_dict()


def test_cli_scheduler_option_gives_the_local_figures(cli, executor):
    address = executor.client.scheduler.address
    argv = ["compare", "--preset", "rectangle", "--controllers", "kanayama,pure_pursuit", "--json"]
    code, local, _ = cli(*argv)
    assert code == 0
    code, remote, err = cli(*argv, "--scheduler", address)
    assert code == 0, err
    assert remote == local


def test_monte_carlo_on_the_cluster_equals_the_local_one(executor):
    options = {"runs": 9, "seed": 5, "chunk_runs": 4, "disturbance": "experiment"}
    local = run_monte_carlo(L_PATH, **options)
    remote = run_monte_carlo(L_PATH, executor=executor, **options)
    assert remote.summary() == local.summary() and remote.drawn == local.drawn
