import math

import numpy as np
import pytest

from footfall.client.body import scalar
from footfall.client.body.rotations import axis_rotation, euler_from_matrix, matrix_from_quaternion


def as_array(matrix):
    return np.array(matrix).reshape(3, 3)


def test_matrix_algebra_matches_numpy():
    rng = np.random.default_rng(0)
    a = axis_rotation(0, 0.3) @ axis_rotation(2, -1.1)
    b = axis_rotation(1, 0.8)
    v = tuple(rng.normal(size=3))
    ta, tb = tuple(a.reshape(-1)), tuple(b.reshape(-1))
    np.testing.assert_allclose(as_array(scalar.matmul(ta, tb)), a @ b)
    np.testing.assert_allclose(as_array(scalar.transpose_matmul(ta, tb)), a.T @ b)
    np.testing.assert_allclose(scalar.apply(ta, v), a @ v)
    np.testing.assert_allclose(scalar.apply_transpose(ta, v), a.T @ v)
    np.testing.assert_allclose(scalar.cross(v, (1.0, 2.0, 3.0)), np.cross(v, [1, 2, 3]))
    for axis in range(3):
        np.testing.assert_allclose(
            as_array(scalar.axis_rotation(axis, 0.4)), axis_rotation(axis, 0.4)
        )


def test_euler_and_quaternions_match_the_vectorized_versions():
    rotation = axis_rotation(1, 0.2) @ axis_rotation(0, -0.5) @ axis_rotation(2, 1.0)
    flat = tuple(rotation.reshape(-1))
    np.testing.assert_allclose(
        scalar.euler(flat, (1, 0, 2)), euler_from_matrix(rotation, (1, 0, 2))
    )
    q = (0.9, 0.1, -0.3, 0.2)
    np.testing.assert_allclose(
        as_array(scalar.from_quaternion(*q)), matrix_from_quaternion(np.array(q))
    )
    angles = scalar.joint_angles(flat, (1, 0, 2), (-1.0, 1.0, -1.0))
    np.testing.assert_allclose(
        as_array(scalar.joint_rotation((1, 0, 2), (-1.0, 1.0, -1.0), angles)), rotation, atol=1e-12
    )


def test_rotations_between_and_about_axes():
    start, end = scalar.unit((1.0, 2.0, 0.5)), scalar.unit((-0.3, 0.1, 1.0))
    np.testing.assert_allclose(
        scalar.apply(scalar.rotation_between(start, end), start), end, atol=1e-12
    )
    opposite = scalar.rotation_between((0.0, 0.0, 1.0), (0.0, 0.0, -1.0))
    np.testing.assert_allclose(
        scalar.apply(opposite, (0.0, 0.0, 1.0)), (0.0, 0.0, -1.0), atol=1e-12
    )
    turn = scalar.axis_angle_rotation((0.0, 0.0, 1.0), math.pi / 2)
    np.testing.assert_allclose(scalar.apply(turn, (1.0, 0.0, 0.0)), (0.0, 1.0, 0.0), atol=1e-12)


def test_mirroring_is_the_reflection_across_the_sagittal_plane():
    m = np.diag([1.0, -1.0, 1.0])
    rotation = axis_rotation(0, 0.3) @ axis_rotation(2, 0.7)
    np.testing.assert_allclose(
        as_array(scalar.mirror_matrix(tuple(rotation.reshape(-1)))), m @ rotation @ m
    )
    assert scalar.mirror_vector((1.0, 2.0, 3.0)) == (1.0, -2.0, 3.0)


@pytest.mark.parametrize(
    ("segments", "distance"),
    [
        (((0, 0, 0), (1, 0, 0), (0, 1, 0), (1, 1, 0)), 1.0),  # parallel
        (((0, 0, 0), (1, 0, 0), (0.5, -1, 1), (0.5, 1, 1)), 1.0),  # crossing above
        (((0, 0, 0), (1, 0, 0), (2, 0, 0), (3, 0, 0)), 1.0),  # collinear, apart
        (((0, 0, 0), (0, 0, 0), (0, 3, 4), (0, 3, 4)), 5.0),  # two points
    ],
)
def test_segment_distance(segments, distance):
    p1, q1, p2, q2 = (tuple(float(c) for c in point) for point in segments)
    assert scalar.segment_distance(p1, q1, p2, q2) == pytest.approx(distance)
