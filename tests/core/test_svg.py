"""An SVG drawing's path becomes waypoints fitted to the platform."""

import numpy as np
import pytest
import shapely

from hilare_core.errors import InputError
from hilare_core.svg import svg_waypoints

SVG = '<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 400 400">{}</svg>'


def on_line(waypoints: np.ndarray, corners) -> float:
    """Largest distance [mm] from a waypoint to the polyline through corners."""
    return float(shapely.distance(shapely.points(waypoints), shapely.LineString(corners)).max())


def test_a_rectangle_path_is_fitted_centred_and_flipped():
    drawing = SVG.format('<path d="M 0 0 H 200 V 100 H 0 Z"/>')
    waypoints = svg_waypoints(drawing, bounds=(0, 0, 1000, 1500), margin_mm=100)
    # 200 × 100 into 800 × 1300: scale 4, 800 × 400 centred on (500, 750); SVG's y points down,
    # so its top-left corner (0, 0) lands top-left on the platform.
    corners = [(100, 950), (900, 950), (900, 550), (100, 550), (100, 950)]
    np.testing.assert_allclose(waypoints[[0, -1]], [corners[0], corners[-1]], atol=1e-9)
    for corner in corners:
        assert np.hypot(*(waypoints - corner).T).min() < 1e-9
    assert on_line(waypoints, corners) < 1e-9
    assert np.hypot(*np.diff(waypoints, axis=0).T).max() <= 55 + 1e-9


def test_transforms_apply_and_only_the_first_path_is_taken_by_default():
    drawing = SVG.format(
        '<g transform="translate(0 100)"><path d="M 0 0 L 100 0"/></g><path d="M 0 0 L 100 0"/>'
    )
    first = svg_waypoints(drawing, bounds=(0, 0, 1000, 1000), margin_mm=100)
    np.testing.assert_allclose(first[[0, -1]], [(100, 500), (900, 500)], atol=1e-9)
    both = svg_waypoints(drawing, bounds=(0, 0, 1000, 1000), margin_mm=100, all_paths=True)
    # The translated path is 100 units below the other: scale 8 -> it is 800 mm lower, and the
    # two are joined in document order: the lower one first.
    np.testing.assert_allclose(both[[0, -1]], [(100, 100), (900, 900)], atol=1e-9)
    assert on_line(both, [(100, 100), (900, 100), (100, 900), (900, 900)]) < 1e-9


def test_a_circle_element_counts_as_a_path():
    drawing = SVG.format('<circle cx="200" cy="200" r="50"/>')
    waypoints = svg_waypoints(drawing, bounds=(0, 0, 1000, 1000), margin_mm=100, tolerance_mm=1)
    radius = np.hypot(*(waypoints - (500, 500)).T)
    assert np.all(radius <= 400 + 1e-6) and np.all(radius >= 399)  # chords of a 400 mm circle


@pytest.mark.parametrize(
    ("text", "options", "field", "words"),
    [
        ("not an svg", {}, "svg", "is not valid SVG"),
        (SVG.format(""), {}, "svg", "has no path"),
        (SVG.format('<path d="M 10 10"/>'), {}, "svg", "has no path"),
        (SVG.format('<path d="M 0 0 L 9 9"/>'), {"margin_mm": 600}, "margin_mm", "leave room"),
        (SVG.format('<path d="M 0 0 L 9 9"/>'), {"bounds": (0, 0, 10)}, "bounds", "[xmin"),
        (SVG.format('<path d="M 0 0 L 9 9"/>'), {"spacing_mm": -1}, "spacing_mm", "from 5"),
    ],
)
def test_bad_input_names_the_problem(text, options, field, words):
    with pytest.raises(InputError) as error:
        svg_waypoints(text, **options)
    assert error.value.field == field and words in error.value.rule
