from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from footfall.solver.polygons import (
    contains,
    convex_hull,
    exit_fraction_halfplanes,
    halfplanes,
    polygons_overlap,
    project_inside,
    segment_exit_fraction,
    sole_halfplanes,
    sole_polygon,
)

SQUARE = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
PROPERTY = settings(max_examples=60, derandomize=True, deadline=None)

coordinates = st.floats(min_value=-5.0, max_value=5.0, allow_nan=False, width=64)
point_clouds = arrays(np.float64, st.tuples(st.integers(3, 30), st.just(2)), elements=coordinates)


def random_convex(seed: int, count: int = 12) -> np.ndarray:
    rng = np.random.default_rng(seed)
    angles = np.sort(rng.uniform(0.0, 2.0 * np.pi, count))
    radii = rng.uniform(0.5, 1.5)
    centre = rng.uniform(-2.0, 2.0, 2)
    ellipse = np.column_stack((radii * np.cos(angles), rng.uniform(0.3, 1.0) * np.sin(angles)))
    return convex_hull(centre + ellipse)


# --- convex_hull ------------------------------------------------------------


def test_hull_of_square_with_inner_and_edge_points_is_the_square() -> None:
    points = np.vstack((SQUARE, [[0.5, 0.5], [0.5, 0.0], [1.0, 0.25], [0.0, 0.0]]))
    hull = convex_hull(points)
    np.testing.assert_allclose(hull, SQUARE)


@PROPERTY
@given(point_clouds)
def test_hull_is_convex_ccw_without_collinear_vertices_and_covers_every_point(
    points: np.ndarray,
) -> None:
    hull = convex_hull(points)
    if hull.shape[0] < 3:
        return  # collinear cloud: nothing more to check here
    edges = np.roll(hull, -1, axis=0) - hull
    following = np.roll(edges, -1, axis=0)
    turns = edges[:, 0] * following[:, 1] - edges[:, 1] * following[:, 0]
    assert np.all(turns > 0.0)
    normals, offsets = halfplanes(hull)
    assert np.all(points @ normals.T <= offsets + 1e-9)
    # hull vertices are input points
    assert all(np.any(np.all(points == vertex, axis=1)) for vertex in hull)


def test_hull_of_collinear_points_is_the_two_extremes() -> None:
    points = np.array([[0.0, 0.0], [2.0, 2.0], [1.0, 1.0], [0.5, 0.5]])
    np.testing.assert_allclose(convex_hull(points), [[0.0, 0.0], [2.0, 2.0]])
    np.testing.assert_allclose(convex_hull(np.array([[1.0, 2.0], [1.0, 2.0]])), [[1.0, 2.0]])


def test_hull_rejects_nan_and_bad_shapes() -> None:
    with pytest.raises(ValueError, match=r"^points: expected finite coordinates, got NaN or inf$"):
        convex_hull(np.array([[0.0, np.nan], [1.0, 0.0], [0.0, 1.0]]))
    with pytest.raises(ValueError, match=r"^points: expected an \(N, 2\) array, got shape \(3,\)$"):
        convex_hull(np.zeros(3))


# --- halfplanes ---------------------------------------------------------------


def test_halfplanes_of_unit_square() -> None:
    normals, offsets = halfplanes(SQUARE)
    np.testing.assert_allclose(normals, [[0, -1], [1, 0], [0, 1], [-1, 0]], atol=1e-15)
    np.testing.assert_allclose(offsets, [0, 1, 1, 0], atol=1e-15)


@pytest.mark.parametrize(
    ("vertices", "message"),
    [
        (SQUARE[::-1], "vertices: expected counter-clockwise vertices, got clockwise order"),
        (
            np.array([[0.0, 0.0], [1.0, 0.0], [0.4, 0.4], [1.0, 1.0], [0.0, 1.0]]),
            "vertices: expected a convex polygon, got a right turn at vertex 2",
        ),
        (
            np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]]),
            "vertices: expected a polygon of non-zero area, got area 0 m^2",
        ),
        (
            np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 0.0], [0.0, 1.0]]),
            "vertices: expected a polygon with distinct consecutive vertices, got a repeated "
            "vertex in [[0.0, 0.0], [1.0, 0.0], [1.0, 0.0], [0.0, 1.0]]",
        ),
        (np.array([[0.0, 0.0], [1.0, 0.0]]), "vertices: expected at least 3 points, got 2"),
        (
            np.array([[0.0, 0.0], [1.0, np.inf], [0.0, 1.0]]),
            "vertices: expected finite coordinates, got NaN or inf",
        ),
    ],
)
def test_halfplanes_rejects_bad_polygons(vertices: np.ndarray, message: str) -> None:
    with pytest.raises(ValueError, match="^" + __import__("re").escape(message) + "$"):
        halfplanes(vertices)


def test_halfplanes_rejects_a_pentagram_that_only_turns_left() -> None:
    angles = np.pi / 2 + 4 * np.pi / 5 * np.arange(5)
    star = np.column_stack((np.cos(angles), np.sin(angles)))
    with pytest.raises(
        ValueError, match=r"^vertices: expected a convex polygon winding once, got a total turn"
    ):
        halfplanes(star)


# --- contains ---------------------------------------------------------------


def test_contains_is_strict_and_honours_the_margin() -> None:
    points = np.array([[0.5, 0.5], [1.0, 0.5], [0.95, 0.5], [2.0, 2.0], [np.nan, 0.5]])
    assert contains(SQUARE, points).tolist() == [True, False, True, False, False]
    assert contains(SQUARE, points, margin=0.1).tolist() == [True, False, False, False, False]
    assert contains(SQUARE, np.zeros((2, 3, 2))).shape == (2, 3)


def test_contains_rejects_a_bad_point_shape() -> None:
    with pytest.raises(ValueError, match=r"^points: expected shape \(\.\.\., 2\), got \(3,\)$"):
        contains(SQUARE, np.zeros(3))


# --- project_inside ---------------------------------------------------------


def test_project_inside_keeps_inner_points_and_moves_outer_ones() -> None:
    np.testing.assert_allclose(project_inside(SQUARE, [0.3, 0.6], margin=0.1), [0.3, 0.6])
    np.testing.assert_allclose(project_inside(SQUARE, [0.5, -1.0], margin=0.1), [0.5, 0.1])
    np.testing.assert_allclose(project_inside(SQUARE, [3.0, 4.0], margin=0.1), [0.9, 0.9])


@PROPERTY
@given(st.integers(0, 10_000), st.tuples(coordinates, coordinates), st.floats(0.0, 0.2))
def test_projection_is_the_nearest_point_of_the_shrunk_polygon(
    seed: int, point: tuple[float, float], margin: float
) -> None:
    polygon = random_convex(seed)
    normals, offsets = halfplanes(polygon)
    target = np.array(point)
    projected = project_inside(polygon, target, margin)
    assert np.all(normals @ projected <= offsets - margin + 1e-9)
    # no sampled point of the shrunk polygon is closer
    rng = np.random.default_rng(seed)
    low, high = polygon.min(axis=0), polygon.max(axis=0)
    samples = rng.uniform(low, high, (4000, 2))
    inside = np.all(samples @ normals.T <= offsets - margin, axis=1)
    if np.any(inside):
        nearest = np.min(np.linalg.norm(samples[inside] - target, axis=1))
        assert np.linalg.norm(projected - target) <= nearest + 1e-9


def test_project_inside_rejects_a_margin_that_leaves_nothing() -> None:
    with pytest.raises(
        ValueError,
        match=r"^margin: expected less than the polygon's inradius, got 0\.6 m "
        r"\(the shrunk polygon is empty\)$",
    ):
        project_inside(SQUARE, [2.0, 2.0], margin=0.6)
    with pytest.raises(ValueError, match=r"^margin: expected a finite distance >= 0 in m, got -1"):
        project_inside(SQUARE, [2.0, 2.0], margin=-1.0)


# --- segment_exit_fraction --------------------------------------------------


def test_exit_fraction_on_the_square() -> None:
    assert segment_exit_fraction(SQUARE, [0.5, 0.5], [2.5, 0.5]) == pytest.approx(0.25)
    assert segment_exit_fraction(SQUARE, [0.5, 0.5], [0.5, 0.75]) == 1.0
    assert segment_exit_fraction(SQUARE, [0.5, 0.5], [-0.5, 1.5]) == pytest.approx(0.5)


def test_exit_fraction_is_zero_from_outside_even_heading_back_in() -> None:
    # documented: 0.0 when start is already outside (was 1.0 for a segment back into it)
    assert segment_exit_fraction(SQUARE, [2.0, 0.5], [0.5, 0.5]) == 0.0
    assert segment_exit_fraction(SQUARE, [2.0, 0.5], [3.0, 0.5]) == 0.0
    normals, offsets = halfplanes(SQUARE)
    ends = np.array([[0.5, 0.5], [-3.0, 0.5], [1.5, 0.5]])
    np.testing.assert_array_equal(
        exit_fraction_halfplanes(normals, offsets, np.array([1.5, 0.5]), ends), 0.0
    )
    # a start on the boundary itself (rounding) still leaves where it heads out
    assert segment_exit_fraction(SQUARE, [1.0, 0.5], [0.0, 0.5]) == 1.0


@PROPERTY
@given(st.integers(0, 10_000), st.tuples(coordinates, coordinates))
def test_exit_point_lies_on_the_boundary(seed: int, end: tuple[float, float]) -> None:
    polygon = random_convex(seed)
    normals, offsets = halfplanes(polygon)
    start = polygon.mean(axis=0)
    finish = np.array(end)
    fraction = segment_exit_fraction(polygon, start, finish)
    point = start + fraction * (finish - start)
    slack = normals @ point - offsets
    if fraction < 1.0:
        assert np.max(slack) == pytest.approx(0.0, abs=1e-9)
    else:
        assert np.all(slack <= 1e-12)
    batched = exit_fraction_halfplanes(normals, offsets, start, np.array([finish, start]))
    assert batched[0] == pytest.approx(fraction)
    assert batched[1] == 1.0


# --- sole_polygon -----------------------------------------------------------


def test_sole_polygon_is_a_rotated_ccw_rectangle() -> None:
    sole = sole_polygon(np.array([1.0, 2.0]), math.pi / 2, 0.25, 0.1)
    np.testing.assert_allclose(sole.mean(axis=0), [1.0, 2.0])
    np.testing.assert_allclose(sole[0], [1.05, 1.875])  # rear right corner, heading +y
    normals, offsets = halfplanes(sole)
    widths = offsets + offsets[[2, 3, 0, 1]]
    np.testing.assert_allclose(np.sort(widths), [0.1, 0.1, 0.25, 0.25])


def test_polygons_overlap_by_separating_axes() -> None:
    unit = sole_polygon(np.zeros(2), 0.0, 1.0, 1.0)
    assert polygons_overlap(unit, sole_polygon(np.array([0.9, 0.0]), 0.0, 1.0, 1.0))
    assert not polygons_overlap(unit, sole_polygon(np.array([1.2, 0.3]), 0.0, 1.0, 1.0))
    touching = sole_polygon(np.array([1.0, 0.0]), 0.0, 1.0, 1.0)
    assert not polygons_overlap(unit, touching)
    assert polygons_overlap(unit, touching, gap=0.01)  # closer than the gap
    # a diamond whose bounding box overlaps the square's but which only a
    # diagonal axis (its own edge normal) separates
    diamond = sole_polygon(np.array([1.05, 1.05]), math.pi / 4, 1.0, 1.0)
    assert not polygons_overlap(unit, diamond)
    assert polygons_overlap(unit, sole_polygon(np.array([0.8, 0.8]), math.pi / 4, 1.0, 1.0))
    # symmetric in its arguments
    assert polygons_overlap(diamond, unit) == polygons_overlap(unit, diamond)
    with pytest.raises(ValueError, match="counter-clockwise"):
        polygons_overlap(unit[::-1], diamond)


def test_sole_polygon_rejects_bad_sizes() -> None:
    with pytest.raises(ValueError, match=r"^width: expected a positive size in m, got 0\.0$"):
        sole_polygon(np.zeros(2), 0.0, 0.25, 0.0)
    with pytest.raises(ValueError, match=r"^yaw: expected a finite angle in rad, got nan$"):
        sole_polygon(np.zeros(2), math.nan, 0.25, 0.1)


def test_plain_float_polygon_paths_equal_the_array_paths():
    # the planner's small polygons take plain-float twins of two helpers;
    # same operations in the same order: the same answers, bit for bit
    from footfall.solver.polygons import (
        PLAIN_FLOAT_MAX_EDGES,
        _nearest_on_boundary_numpy,
        _nearest_on_boundary_plain,
        _offset_vertices_numpy,
        _offset_vertices_plain,
    )

    rng = np.random.default_rng(5)
    none_count = 0
    for trial in range(400):
        count = int(rng.integers(3, PLAIN_FLOAT_MAX_EDGES + 1))
        polygon = random_convex(trial, count)
        normals, offsets = halfplanes(polygon)
        for margin in (0.0, float(rng.uniform(0.0, 0.6)), 2.0):
            plain = _offset_vertices_plain(normals, offsets - margin)
            array = _offset_vertices_numpy(normals, offsets - margin)
            assert (plain is None) == (array is None)
            if plain is None:
                none_count += 1
            else:
                assert np.array_equal(plain, array)
        points = np.vstack([rng.uniform(-3.0, 3.0, (8, 2)), polygon[:2],
                            0.5 * (polygon[0] + polygon[1])])
        for point in points:
            assert np.array_equal(_nearest_on_boundary_plain(polygon, point),
                                  _nearest_on_boundary_numpy(polygon, point))
    assert none_count > 0  # a shrink that makes an edge vanish was among them


@pytest.mark.parametrize("yaw", [0.0, 0.7, -2.5, math.pi])
def test_sole_halfplanes_are_the_halfplanes_of_the_sole_polygon(yaw):
    centre = np.array([0.3, -1.2])
    normals, offsets = halfplanes(sole_polygon(centre, yaw, 0.25, 0.10))
    fast_normals, fast_offsets = sole_halfplanes(centre, yaw, 0.25, 0.10)
    np.testing.assert_allclose(fast_normals, normals, atol=1e-12)
    np.testing.assert_allclose(fast_offsets, offsets, atol=1e-12)
