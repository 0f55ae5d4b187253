"""A word as one forward-drivable cursive stroke of waypoints, from a Hershey script font.

The glyphs come from the `hershey-fonts` package. Their strokes are joined in the font's
writing order into one line; dots and crossbars, which a hand adds after lifting the pen, are
dropped (docs/text.md gives the rule). The line is scaled so that a capital is `height_mm`
tall, placed with the start of its baseline at `origin_mm`, and made into waypoints by
`hilare_core.strokes.stroke_to_waypoints`.
"""

from __future__ import annotations

import numpy as np
import shapely
from HersheyFonts import HersheyFonts

from hilare_core.errors import require, require_finite
from hilare_core.strokes import DEFAULT_SPACING_MM, DEFAULT_TOLERANCE_MM, stroke_to_waypoints

# The single-line script faces of the Hershey set (its "scriptc" draws each line twice).
FONTS = ("scripts", "cursive")
DEFAULT_FONT = "scripts"
# Cap height [mm]: at 400 mm "So" is 650 x 400 mm (the `so` preset's word: 740 x 640 mm) and
# its smallest loops stay wider than the controller's transition circle (d_T = 27 mm).
DEFAULT_HEIGHT_MM = 400.0
HEIGHT_RANGE_MM = (100.0, 2000.0)
DEFAULT_ORIGIN_MM = (100.0, 400.0)
MAX_CHARACTERS = 40
# A stroke within a square this fraction of the cap height wide is a dot (i, j, punctuation);
# in both faces the dots are at most 10 % of the cap height across, every other stroke 19 %+.
DOT_FRACTION = 0.15


def text_stroke(
    word: str,
    *,
    height_mm: float = DEFAULT_HEIGHT_MM,
    origin_mm=DEFAULT_ORIGIN_MM,
    font: str = DEFAULT_FONT,
) -> np.ndarray:
    """The word as one joined polyline (n, 2) [mm] in writing order, before resampling.

    A capital is height_mm tall (baseline to cap line); the baseline starts at origin_mm
    (x, y), y pointing up. Raises InputError naming `word`, `height_mm`, `origin_mm` or `font`.
    """
    require(font in FONTS, "font", f"unknown font {font!r}; choose one of {', '.join(FONTS)}")
    require(isinstance(word, str) and word.strip() != "", "word", "must not be empty")
    require(
        len(word) <= MAX_CHARACTERS,
        "word",
        f"allows at most {MAX_CHARACTERS} characters, got {len(word)}",
    )
    height = require_finite("height_mm", height_mm)
    low, high = HEIGHT_RANGE_MM
    require(
        low <= height <= high, "height_mm", f"must be from {low:g} to {high:g} mm, got {height:g}"
    )
    require(
        isinstance(origin_mm, (list, tuple, np.ndarray)) and len(origin_mm) == 2,
        "origin_mm",
        "must be [x_mm, y_mm]",
    )
    origin = np.array([require_finite(f"origin_mm[{i}]", v) for i, v in enumerate(origin_mm)])

    fonts = HersheyFonts()
    fonts.load_default_font(font)
    missing = sorted({c for c in word if c not in fonts.all_glyphs})
    require(
        not missing,
        "word",
        f"font {font!r} has no glyph for {', '.join(map(repr, missing))}; it has the printable "
        "ASCII characters",
    )
    options = fonts.render_options
    cap_height = options.base_line - options.cap_line  # font units, y pointing down
    pieces, advance = [], 0.0
    for glyph in fonts.glyphs_for_text(word):
        # The font's own layout: each glyph starts where the previous one's width ends.
        strokes = [
            np.array([(advance + x - glyph.left_offset, options.base_line - y) for x, y in s])
            for s in glyph.strokes
        ]
        pieces.extend(pen_down_strokes(strokes, DOT_FRACTION * cap_height))
        advance += glyph.char_width
    require(bool(pieces), "word", f"{word!r} draws nothing (only spaces or dots)")
    return origin + height / cap_height * np.concatenate(pieces)


def pen_down_strokes(strokes: list[np.ndarray], dot_size: float) -> list[np.ndarray]:
    """One glyph's strokes without its pen-lift marks (docs/text.md): dots, strokes whose
    bounding box is narrower and lower than dot_size; and a crossbar, a last straight stroke
    crossing an earlier one (t, F)."""
    kept = [s for s in strokes if np.ptp(s, axis=0).max() >= dot_size]
    if len(kept) >= 2 and len(kept[-1]) == 2:
        bar, rest = shapely.LineString(kept[-1]), shapely.MultiLineString(kept[:-1])
        if bar.crosses(rest):
            kept.pop()
    return kept


def text_waypoints(
    word: str,
    *,
    height_mm: float = DEFAULT_HEIGHT_MM,
    origin_mm=DEFAULT_ORIGIN_MM,
    font: str = DEFAULT_FONT,
    spacing_mm: float = DEFAULT_SPACING_MM,
    tolerance_mm: float = DEFAULT_TOLERANCE_MM,
) -> np.ndarray:
    """Waypoints (m, 2) [mm] writing the word in one forward stroke; waypoint 0 is the first
    letter's entry. See text_stroke and stroke_to_waypoints for the arguments and errors."""
    line = text_stroke(word, height_mm=height_mm, origin_mm=origin_mm, font=font)
    return stroke_to_waypoints(line, spacing_mm=spacing_mm, tolerance_mm=tolerance_mm, field="word")
