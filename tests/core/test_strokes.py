"""A drawn polyline becomes waypoints: simplified within a tolerance, at most a spacing apart."""

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from hilare_core.errors import InputError
from hilare_core.strokes import stroke_to_waypoints


def test_a_densely_sampled_straight_line_becomes_evenly_spaced_waypoints():
    samples = np.column_stack([np.linspace(0, 300, 301), np.zeros(301)])
    waypoints = stroke_to_waypoints(samples, spacing_mm=55)
    # 300 mm in pieces of at most 55 mm: ceil(300 / 55) = 6 pieces of 50 mm.
    np.testing.assert_allclose(waypoints, [[x, 0] for x in range(0, 301, 50)], atol=1e-9)


def test_a_bump_within_the_tolerance_is_flattened_and_a_larger_one_kept():
    flat = stroke_to_waypoints([[0, 0], [100, 1.5], [200, 0]], spacing_mm=500, tolerance_mm=2)
    np.testing.assert_allclose(flat, [[0, 0], [200, 0]])
    kept = stroke_to_waypoints([[0, 0], [100, 5], [200, 0]], spacing_mm=500, tolerance_mm=2)
    np.testing.assert_allclose(kept, [[0, 0], [100, 5], [200, 0]])


def test_a_pointer_stroke_stays_within_tolerance_and_spacing():
    rng = np.random.default_rng(3)
    # A wobbly hand-drawn curve: 400 samples 2-4 mm apart with jitter.
    angle = np.cumsum(rng.normal(0, 0.08, 400))
    samples = np.cumsum(np.column_stack([np.cos(angle), np.sin(angle)]) * 3, axis=0) + 500
    waypoints = stroke_to_waypoints(samples, spacing_mm=40, tolerance_mm=3)
    gaps = np.hypot(*np.diff(waypoints, axis=0).T)
    assert gaps.max() <= 40 + 1e-9 and gaps.min() > 0
    np.testing.assert_array_equal(waypoints[0], samples[0])
    np.testing.assert_array_equal(waypoints[-1], samples[-1])
    line = shapely.LineString(waypoints)
    deviation = shapely.distance(shapely.points(samples), line).max()
    assert deviation <= 3 + 1e-9
    assert len(waypoints) < len(samples) / 4


COORDINATE = st.integers(-100_000, 100_000).map(lambda v: v / 100)  # [mm], 0.01 mm steps


@settings(max_examples=200, deadline=None)
@given(
    points=st.lists(st.tuples(COORDINATE, COORDINATE), min_size=2, max_size=60),
    spacing_mm=st.floats(5, 500),
    tolerance_mm=st.floats(0, 50),
)
def test_any_polyline_keeps_its_ends_the_spacing_and_the_tolerance(
    points, spacing_mm, tolerance_mm
):
    samples = np.array(points)
    if np.all(samples == samples[0]):
        return
    waypoints = stroke_to_waypoints(samples, spacing_mm=spacing_mm, tolerance_mm=tolerance_mm)
    np.testing.assert_array_equal(waypoints[[0, -1]], samples[[0, -1]])
    gaps = np.hypot(*np.diff(waypoints, axis=0).T)
    assert gaps.max() <= spacing_mm * (1 + 1e-9) and gaps.min() > 0
    distance = shapely.distance(shapely.points(samples), shapely.LineString(waypoints)).max()
    assert distance <= tolerance_mm + 1e-6


def test_repeated_samples_do_not_make_repeated_waypoints():
    waypoints = stroke_to_waypoints([[0, 0], [0, 0], [10, 0], [10, 0], [10, 10]])
    assert np.all(np.hypot(*np.diff(waypoints, axis=0).T) > 0)


@pytest.mark.parametrize(
    ("points", "options", "field"),
    [
        ([[0, 0]], {}, "points"),
        ([[5, 5], [5, 5], [5, 5]], {}, "points"),
        ([[0, 0], [1, float("nan")]], {}, "points[1][1]"),
        ("abc", {}, "points"),
        ([[0, 0], [100, 0]], {"spacing_mm": 0}, "spacing_mm"),
        ([[0, 0], [100, 0]], {"spacing_mm": 1000}, "spacing_mm"),
        ([[0, 0], [100, 0]], {"tolerance_mm": -1}, "tolerance_mm"),
        ([[0, 0], [100, 0]], {"tolerance_mm": "x"}, "tolerance_mm"),
    ],
)
def test_bad_input_names_the_field(points, options, field):
    with pytest.raises(InputError) as error:
        stroke_to_waypoints(points, **options)
    assert error.value.field == field
