"""`hilare simulate` and `hilare presets` as a user runs them."""

import json
import subprocess
import sys

import pytest

from hilare_core.cli import SUBCOMMANDS, run
from hilare_core.controller import ControllerParams
from hilare_core.presets import get_preset
from hilare_core.robot import RobotSpec
from hilare_core.simulate import simulate


def test_simulate_json_prints_exactly_the_metrics(cli):
    code, out, err = cli("simulate", "--preset", "rectangle", "--json")
    assert code == 0 and err == ""
    preset = get_preset("rectangle")
    assert json.loads(out) == simulate(preset.waypoints, start_pose=preset.start_pose).metrics
    assert out.count("\n") == 1


def test_simulate_summary_is_readable(cli):
    code, out, _ = cli("simulate", "--preset", "step")
    assert code == 0 and "reached the goal" in out and "cross-track error" in out


def test_set_start_and_window_change_thecli(cli, tmp_path):
    waypoints = tmp_path / "w.csv"
    waypoints.write_text("x_mm,y_mm\n0,0\n400,0\n400,300\n")
    argv = ["simulate", "--waypoints", str(waypoints), "--json"]
    _, base, _ = cli(*argv)
    _, changed, _ = cli(
        *argv,
        "--set",
        "v_max_mm_s=60",
        "--set",
        "track_width_mm=60",
        "--start",
        "0",
        "10",
        "0.2",
        "--velocity-window",
        "0.2",
    )
    expected = simulate(
        [[0, 0], [400, 0], [400, 300]],
        start_pose=(0, 10, 0.2),
        velocity_window_s=0.2,
        params=ControllerParams(v_max_mm_s=60),
        robot=RobotSpec(track_width_mm=60),
    ).metrics
    assert json.loads(changed) == expected != json.loads(base)


def test_params_file_accepts_a_front_point(cli, tmp_path):
    params = tmp_path / "p.json"
    params.write_text(json.dumps({"params": {"k1": 1.5, "omega_max_rad_s": 0.5}}))
    _, out, _ = cli("simulate", "--preset", "step", "--params", str(params), "--json")
    preset = get_preset("step")
    expected = simulate(
        preset.waypoints,
        start_pose=preset.start_pose,
        params=ControllerParams(k1=1.5, omega_max_rad_s=0.5),
    ).metrics
    assert json.loads(out) == expected


def test_logs_are_written(cli, tmp_path):
    csv_path, json_path = tmp_path / "run.csv", tmp_path / "run.json"
    code, _, _ = cli(
        "simulate",
        "--preset",
        "rectangle",
        "--log-csv",
        str(csv_path),
        "--log-json",
        str(json_path),
    )
    assert code == 0
    assert csv_path.read_text().startswith("t_s,x_mm,y_mm,theta_rad,")
    assert json.loads(json_path.read_text())["metrics"]["reached_goal"] is True


@pytest.mark.parametrize(
    ("argv", "words"),
    [
        (["simulate"], "one of the arguments --preset --waypoints --scenario is required"),
        (["simulate", "--preset", "nope"], "unknown preset 'nope'"),
        (["simulate", "--preset", "so", "--set", "kk=1"], "valid names: k1, k2, k3"),
        (["simulate", "--preset", "so", "--set", "k1"], "NAME=VALUE"),
        (["simulate", "--preset", "so", "--set", "v_max_mm_s=-5"], "v_max_mm_s: must be > 0"),
        (["simulate", "--preset", "so", "--set", "v_min_mm_s=50"], "v_min_mm_s: must be <="),
        (["simulate", "--preset", "so", "--set", "dt_s=0.1"], "dt_s"),
        (["simulate", "--preset", "so", "--set", "k1=nan"], "k1: must be finite"),
        (["simulate", "--preset", "so", "--velocity-window", "0"], "velocity_window_s"),
        (["simulate", "--waypoints", "/nonexistent.json"], "cannot be read"),
        (["simulate", "--preset", "so", "--params", "/nonexistent.json"], "--params"),
        (["simulate", "--preset", "so", "--start", "1", "2"], "--start"),
        (["presets", "nope"], "unknown preset"),
        (["bogus"], "invalid choice"),
    ],
)
def test_bad_input_exits_2_with_one_line(cli, argv, words):
    code, out, err = cli(*argv)
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and words in err


def test_presets_list_and_show_in_the_waypoint_file_format(cli, tmp_path):
    code, out, _ = cli("presets")
    assert code == 0 and all(name in out for name in ("step", "rectangle", "so"))
    code, out, _ = cli("presets", "so", "--json")
    doc = json.loads(out)
    preset = get_preset("so")
    assert doc["waypoints"] == preset.waypoints.tolist()
    assert doc["start_pose"] == list(preset.start_pose)
    path = tmp_path / "so.json"
    path.write_text(out)
    _, via_file, _ = cli("simulate", "--waypoints", str(path), "--json")
    _, via_preset, _ = cli("simulate", "--preset", "so", "--json")
    assert json.loads(via_file) == json.loads(via_preset)


def test_the_command_runs_in_a_fresh_process():
    proc = subprocess.run(
        [
            sys.executable,
            "-c",
            "from hilare_core.cli import main; main()",
            "simulate",
            "--preset",
            "so",
            "--json",
        ],
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["n_waypoints"] == 43


def test_a_later_process_loads_the_kernel_from_the_numba_cache():
    code = (
        "from hilare_core.presets import get_preset\n"
        "from hilare_core.simulate import _kernel, simulate\n"
        "p = get_preset('step'); simulate(p.waypoints, start_pose=p.start_pose)\n"
        "print(sum(_kernel.stats.cache_hits.values()), sum(_kernel.stats.cache_misses.values()))"
    )
    for _ in range(2):  # the first may compile and write the cache; the second must load it
        proc = subprocess.run(
            [sys.executable, "-c", code], capture_output=True, text=True, check=True
        )
    hits, misses = map(int, proc.stdout.split())
    assert hits >= 1 and misses == 0


def test_a_reader_that_goes_away_ends_the_command_without_a_traceback():
    # `hilare presets so | head`: the reader closes the pipe; here before anything is written.
    proc = subprocess.Popen(
        [sys.executable, "-c", "from hilare_core.cli import main; main()", "presets", "so"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    proc.stdout.close()
    _, err = proc.communicate(timeout=120)
    assert err == b"" and proc.returncode == 141


@pytest.mark.parametrize("name", SUBCOMMANDS)
def test_every_subcommand_prints_its_help(name, capsys):
    with pytest.raises(SystemExit) as stopped:
        run([name, "--help"])
    assert stopped.value.code == 0
    assert capsys.readouterr().out.startswith(f"usage: hilare {name}")
