"""Storage across restarts: a second app on the same data dir has the runs, logs and tuning
jobs; what was running when the server stopped (or died) is `interrupted`."""

from __future__ import annotations

from fastapi.testclient import TestClient

from app.main import create_app
from app.storage import Storage


def test_runs_and_logs_survive_a_restart(settings, submit, wait_for_status):
    with TestClient(create_app(settings)) as first:
        batch = submit(first, preset="step")
        done = wait_for_status(first, batch["url"], "done")
        csv = first.get(f"{batch['url']}/log.csv").content
        live = submit(first, preset="rectangle", realtime=True, speed=1)
        wait_for_status(first, live["url"], "running")
        cancelled = first.post(f"{live['url']}/cancel").json()
        listed = first.get("/api/runs").json()

    with TestClient(create_app(settings)) as second:
        assert second.get("/api/runs").json() == listed
        assert second.get(batch["url"]).json() == done
        assert second.get(live["url"]).json() == cancelled
        assert second.get(f"{batch['url']}/log.csv").content == csv
        log = second.get(f"{live['url']}/log.json").json()
        assert len(log["columns"]["t_s"]) == cancelled["log_rows"]
        assert log["metrics"] == cancelled["metrics"]


def test_runs_left_by_a_shutdown_are_interrupted(settings, submit, wait_for_status, wait_until):
    with TestClient(create_app(settings)) as first:
        playing = submit(first, preset="rectangle", realtime=True, speed=1)
        queued = submit(first, preset="step", realtime=True, speed=1)
        wait_until(lambda: first.get(playing["url"]).json()["progress"], "the playback to start")

    with TestClient(create_app(settings)) as second:
        stopped = second.get(playing["url"]).json()
        assert stopped["status"] == "interrupted"
        assert "stopped" in stopped["error"]
        assert stopped["log_rows"] > 0
        assert stopped["metrics"]["reached_goal"] is False
        lines = second.get(f"{playing['url']}/log.csv").text.splitlines()
        assert len(lines) == stopped["log_rows"] + 1
        never = second.get(queued["url"]).json()
        assert never["status"] == "interrupted"
        assert never["log_rows"] is None
        assert second.get(f"{queued['url']}/log.csv").status_code == 409
        # Interrupted runs can be deleted; new runs work as before.
        assert second.delete(queued["url"]).status_code == 204
        fresh = submit(second, preset="step")
        assert wait_for_status(second, fresh["url"], "done")["metrics"]["reached_goal"]


def test_runs_left_by_a_crash_are_interrupted_at_the_next_start(settings, submit, wait_for_status):
    with TestClient(create_app(settings)) as first:
        run = submit(first, preset="step")
        wait_for_status(first, run["url"], "done")
    storage = Storage(settings.data_dir)  # as a server that died mid-run leaves it
    storage.update("runs", run["id"], status="running", finished_at=None, metrics=None)
    storage.close()

    with TestClient(create_app(settings)) as second:
        record = second.get(run["url"]).json()
        assert record["status"] == "interrupted"
        assert record["error"] == "the server stopped while the run was running"
        assert record["finished_at"] is not None


def test_a_tuning_job_left_by_a_shutdown_keeps_its_front(settings, submit, wait_until):
    with TestClient(create_app(settings)) as first:
        job = submit(first, "/api/tune", preset="step", evaluations=100_000, particles=10, seed=3)
        wait_until(lambda: first.get(job["url"]).json()["evaluations"] >= 20, "two iterations")

    with TestClient(create_app(settings)) as second:
        record = second.get(job["url"]).json()
        assert record["status"] == "interrupted"
        assert 20 <= record["evaluations"] < 100_000
        assert 0 < record["progress"] < 1
        assert record["front"] and record["hypervolume"] > 0
