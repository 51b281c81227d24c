"""Quaternion helpers (footfall.client.sources.rotations)."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from footfall.client.sources.rotations import (
    make_continuous,
    matrix_from_quaternion,
    quaternion_from_axis_angle,
    quaternion_from_matrix,
    quaternion_multiply,
    slerp,
    yaw_from_quaternion,
)

unit_quaternions = st.lists(st.floats(-1.0, 1.0), min_size=4, max_size=4).filter(
    lambda v: np.linalg.norm(v) > 0.1
)


@settings(max_examples=60, derandomize=True, deadline=None)
@given(unit_quaternions)
def test_matrix_round_trip(values: list[float]) -> None:
    q = np.array(values) / np.linalg.norm(values)
    q = q if q[0] >= 0 else -q
    matrix = matrix_from_quaternion(q)
    np.testing.assert_allclose(matrix @ matrix.T, np.eye(3), atol=1e-12)
    back = quaternion_from_matrix(matrix)
    np.testing.assert_allclose(abs(float(back @ q)), 1.0, atol=1e-9)


@settings(max_examples=40, derandomize=True, deadline=None)
@given(unit_quaternions, unit_quaternions)
def test_product_is_composition(a: list[float], b: list[float]) -> None:
    qa = np.array(a) / np.linalg.norm(a)
    qb = np.array(b) / np.linalg.norm(b)
    np.testing.assert_allclose(
        matrix_from_quaternion(quaternion_multiply(qa, qb)),
        matrix_from_quaternion(qa) @ matrix_from_quaternion(qb),
        atol=1e-12,
    )


def test_axis_angle_and_yaw() -> None:
    q = quaternion_from_axis_angle(np.array([0.0, 0.0, 2.0]), 0.5)
    np.testing.assert_allclose(yaw_from_quaternion(q), 0.5)
    matrix = matrix_from_quaternion(quaternion_from_axis_angle(np.array([1.0, 0, 0]), np.pi / 2))
    np.testing.assert_allclose(matrix @ [0, 1, 0], [0, 0, 1], atol=1e-12)


def test_slerp_halfway_and_shorter_arc() -> None:
    q0 = quaternion_from_axis_angle(np.array([0, 0, 1.0]), 0.0)
    q1 = -quaternion_from_axis_angle(np.array([0, 0, 1.0]), 1.0)
    half = slerp(q0, q1, 0.5)
    np.testing.assert_allclose(yaw_from_quaternion(half), 0.5)
    np.testing.assert_allclose(slerp(q0, q0, 0.3), q0)


def test_make_continuous_skips_nan_rows() -> None:
    q = np.tile([1.0, 0, 0, 0], (5, 1))
    q[1] = np.nan
    q[2] *= -1
    out = make_continuous(q)
    assert np.isnan(out[1]).all()
    np.testing.assert_array_equal(out[[0, 2, 3, 4]], np.tile([1.0, 0, 0, 0], (4, 1)))
