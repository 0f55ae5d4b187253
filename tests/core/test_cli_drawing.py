"""`hilare text` and `hilare svg` write waypoint files that `hilare simulate` runs."""

import json

import pytest

from hilare_core.paths import default_start_pose, load_waypoints
from hilare_core.svg import svg_waypoints
from hilare_core.text import text_waypoints


def test_text_writes_so_and_simulate_runs_it_to_the_goal(cli, tmp_path):
    out = tmp_path / "so.json"
    code, printed, err = cli("text", "So", "--height-mm", "400", "--out", str(out))
    assert code == 0 and err == "" and printed.strip().endswith(f"wrote {out}")
    waypoints, start_pose = load_waypoints(out)
    expected = text_waypoints("So", height_mm=400)
    assert waypoints.tolist() == expected.tolist()
    assert start_pose == default_start_pose(expected)
    code, metrics, _ = cli("simulate", "--waypoints", str(out), "--json")
    assert code == 0 and json.loads(metrics)["reached_goal"] is True


def test_text_options_reach_the_core(cli, tmp_path):
    out = tmp_path / "w.json"
    argv = ["--height-mm", "250", "--origin", "50", "300", "--font", "cursive"]
    code, _, _ = cli("text", "hilt", *argv, "--spacing-mm", "40", "--out", str(out))
    assert code == 0
    expected = text_waypoints(
        "hilt", height_mm=250, origin_mm=(50, 300), font="cursive", spacing_mm=40
    )
    assert load_waypoints(out)[0].tolist() == expected.tolist()


def test_svg_writes_its_path_fitted_to_the_bounds(cli, tmp_path):
    drawing = tmp_path / "d.svg"
    drawing.write_text(
        '<svg xmlns="http://www.w3.org/2000/svg"><path d="M 0 0 C 50 80 100 -80 150 0"/></svg>'
    )
    out = tmp_path / "w.json"
    argv = ["svg", str(drawing), "--bounds", "0", "0", "800", "600", "--margin-mm", "80"]
    code, printed, _ = cli(*argv, "--out", str(out))
    assert code == 0 and f"wrote {out}" in printed
    expected = svg_waypoints(drawing.read_text(), bounds=(0, 0, 800, 600), margin_mm=80)
    assert load_waypoints(out)[0].tolist() == expected.tolist()
    code, metrics, _ = cli("simulate", "--waypoints", str(out), "--json")
    assert code == 0 and json.loads(metrics)["reached_goal"] is True


@pytest.mark.parametrize(
    ("argv", "words"),
    [
        (["text", "", "--out", "x.json"], "WORD: must not be empty"),
        (["text", "Sé", "--out", "x.json"], "WORD: font 'scripts' has no glyph for 'é'"),
        (["text", "So", "--height-mm", "5", "--out", "x.json"], "--height-mm: must be from 100"),
        (["text", "So", "--font", "gothic", "--out", "x.json"], "choose one of scripts, cursive"),
        (["text", "So", "--origin", "1", "nan", "--out", "x.json"], "--origin: must be finite"),
        (["text", "So"], "--out"),
        (["svg", "/nonexistent.svg", "--out", "x.json"], "cannot be read"),
    ],
)
def test_bad_input_exits_2_with_one_line(cli, argv, words):
    code, out, err = cli(*argv)
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and words in err


def test_an_svg_without_a_path_is_blamed_on_the_file(cli, tmp_path):
    drawing = tmp_path / "empty.svg"
    drawing.write_text('<svg xmlns="http://www.w3.org/2000/svg"><text>hi</text></svg>')
    code, _, err = cli("svg", str(drawing), "--out", str(tmp_path / "w.json"))
    assert (
        code == 2
        and err == f"error: {drawing}: has no path, or only paths of zero length, to follow\n"
    )
