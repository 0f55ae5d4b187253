"""A word becomes one cursive stroke of waypoints from the Hershey script font, and runs."""

import numpy as np
import pytest
import shapely
import shapely.affinity
from HersheyFonts import HersheyFonts

from hilare_core.controller import ControllerParams
from hilare_core.errors import InputError
from hilare_core.paths import default_start_pose
from hilare_core.simulate import simulate
from hilare_core.text import text_stroke, text_waypoints


def font_glyph(char: str, font: str = "scripts"):
    """(strokes in font units with y up from the baseline, cap height in font units)."""
    fonts = HersheyFonts()
    fonts.load_default_font(font)
    glyph, options = fonts.all_glyphs[char], fonts.render_options
    strokes = [
        np.array([(x - glyph.left_offset, options.base_line - y) for x, y in s], dtype=float)
        for s in glyph.strokes
    ]
    return strokes, options.base_line - options.cap_line


def test_a_letter_is_its_glyph_scaled_to_the_height_and_placed_at_the_origin():
    strokes, cap = font_glyph("o")
    assert len(strokes) == 1  # the script o is one stroke
    line = text_stroke("o", height_mm=300, origin_mm=(50, 80))
    np.testing.assert_allclose(line, (50, 80) + strokes[0] * 300 / cap)


def test_height_and_origin_scale_and_move_the_whole_word():
    small = text_stroke("So", height_mm=200, origin_mm=(0, 0))
    large = text_stroke("So", height_mm=600, origin_mm=(100, -40))
    np.testing.assert_allclose(large, (100, -40) + 3 * small)


def test_letters_are_joined_in_writing_order():
    s_strokes, cap = font_glyph("S")
    o_strokes, _ = font_glyph("o")
    scale = 400 / cap
    line = text_stroke("So", height_mm=400, origin_mm=(0, 0))
    # The S is one stroke, then the o follows it, shifted by the S's advance width.
    np.testing.assert_allclose(line[: len(s_strokes[0])], s_strokes[0] * scale)
    fonts = HersheyFonts()
    fonts.load_default_font("scripts")
    advance = fonts.all_glyphs["S"].char_width
    o_drawn = (o_strokes[0] + (advance, 0)) * scale
    np.testing.assert_allclose(line[len(s_strokes[0]) :], o_drawn)


def test_the_i_dot_and_the_t_cross_are_left_out():
    for char, mark in (("i", 0), ("t", -1)):
        strokes, cap = font_glyph(char)
        scale = 20  # mm per font unit
        line = shapely.LineString(text_stroke(char, height_mm=cap * scale, origin_mm=(0, 0)))
        line = shapely.affinity.scale(line, 1 / scale, 1 / scale, origin=(0, 0))
        mark_points = shapely.points(strokes[mark])
        # Nowhere near the mark: every point of it is farther than a tenth of the cap height.
        assert shapely.distance(mark_points, line).min() > 0.1 * cap
        # ... and the rest of the glyph is all there.
        body = np.concatenate([s for k, s in enumerate(strokes) if k != mark % len(strokes)])
        assert shapely.distance(shapely.points(body), line).max() < 1e-9


def test_waypoints_are_one_stroke_within_the_spacing():
    waypoints = text_waypoints("hilt", height_mm=300, spacing_mm=50, tolerance_mm=2)
    gaps = np.hypot(*np.diff(waypoints, axis=0).T)
    assert gaps.max() <= 50 + 1e-9 and gaps.min() > 0
    line = text_stroke("hilt", height_mm=300)
    np.testing.assert_allclose(waypoints[[0, -1]], line[[0, -1]])
    assert shapely.distance(shapely.points(line), shapely.LineString(waypoints)).max() <= 2 + 1e-9


@pytest.mark.parametrize(("word", "height_mm"), [("So", 400), ("hilt", 250), ("joy", 300)])
def test_written_words_run_to_the_goal_with_the_papers_gains(word, height_mm):
    waypoints = text_waypoints(word, height_mm=height_mm)
    result = simulate(
        waypoints, start_pose=default_start_pose(waypoints), params=ControllerParams()
    )
    assert result.metrics["reached_goal"] is True
    assert result.metrics["max_cross_track_error_mm"] < ControllerParams().d_t_mm + 5


@pytest.mark.parametrize(
    ("word", "options", "field", "words"),
    [
        ("", {}, "word", "must not be empty"),
        ("   ", {}, "word", "must not be empty"),
        ("Sé", {}, "word", "'é'"),
        ("So", {"height_mm": 10}, "height_mm", "from 100 to 2000"),
        ("So", {"height_mm": float("inf")}, "height_mm", "finite"),
        ("So", {"font": "gothic"}, "font", "scripts, cursive"),
        ("So", {"origin_mm": (1, 2, 3)}, "origin_mm", "[x_mm, y_mm]"),
        ("So", {"spacing_mm": 0}, "spacing_mm", "from 5"),
        ("..", {}, "word", "draws nothing"),
    ],
)
def test_bad_input_names_the_field(word, options, field, words):
    with pytest.raises(InputError) as error:
        text_waypoints(word, **options)
    assert error.value.field == field and words in error.value.rule
