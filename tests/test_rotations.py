import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from footfall.client.body import rotations as rotations_module
from footfall.client.body.kinematics import KINEMATICS_COMPILED
from footfall.client.body.rotations import (
    _quaternion_shepperd,
    _quaternions_about_heading_numpy,
    _shepperd_one,
    axis_rotation,
    elementary_rotations,
    euler_from_matrix,
    matrix_from_quaternion,
    quaternion_from_matrix,
    quaternions_about_heading,
    rotation_angle,
    rotation_between,
    rotation_vector,
    two_axis_from_matrix,
    yaw_of,
)

SEQUENCES = [(0, 1, 2), (0, 2, 1), (1, 0, 2), (1, 2, 0), (2, 0, 1), (2, 1, 0)]


def test_elementary_rotations_follow_the_right_hand_rule():
    quarter = np.pi / 2
    np.testing.assert_allclose(axis_rotation(2, quarter) @ [1, 0, 0], [0, 1, 0], atol=1e-15)
    np.testing.assert_allclose(axis_rotation(0, quarter) @ [0, 1, 0], [0, 0, 1], atol=1e-15)
    np.testing.assert_allclose(axis_rotation(1, quarter) @ [0, 0, 1], [1, 0, 0], atol=1e-15)
    batch = elementary_rotations(np.array([0, 1, 2]), np.array([0.1, 0.2, 0.3]))
    np.testing.assert_allclose(batch[1], axis_rotation(1, 0.2))


@pytest.mark.parametrize("axes", SEQUENCES)
def test_euler_angles_round_trip_for_every_tait_bryan_sequence(axes):
    rng = np.random.default_rng(0)
    angles = rng.uniform(-1.5, 1.5, (50, 3)) * np.array([2.0, 1.0, 2.0])
    matrices = elementary_rotations(np.array(axes)[None, :], angles)
    rotation = matrices[:, 0] @ matrices[:, 1] @ matrices[:, 2]
    np.testing.assert_allclose(euler_from_matrix(rotation, axes), angles, atol=1e-12)
    two = matrices[:, 0] @ matrices[:, 1]
    np.testing.assert_allclose(two_axis_from_matrix(two, axes[:2]), angles[:, :2], atol=1e-12)


def test_repeated_axes_are_rejected():
    with pytest.raises(ValueError) as error:
        euler_from_matrix(np.eye(3), (0, 0, 1))
    assert str(error.value) == "axes: expected three distinct axes, got (0, 0, 1)"


@settings(max_examples=50, derandomize=True, deadline=None)
@given(
    st.lists(st.floats(-1.0, 1.0), min_size=4, max_size=4).filter(lambda v: np.linalg.norm(v) > 0.1)
)
def test_quaternions_round_trip_through_matrices(values):
    q = np.array(values) / np.linalg.norm(values)
    q = q if q[0] >= 0 else -q
    rotation = matrix_from_quaternion(q)
    np.testing.assert_allclose(rotation @ rotation.T, np.eye(3), atol=1e-12)
    back = quaternion_from_matrix(rotation)
    assert np.allclose(back, q, atol=1e-9) or np.allclose(back, -q, atol=1e-9)


def test_half_turns_give_their_quaternions():
    for axis in range(3):
        q = quaternion_from_matrix(axis_rotation(axis, np.pi))
        expected = np.zeros(4)
        expected[1 + axis] = 1.0
        np.testing.assert_allclose(np.abs(q), expected, atol=1e-9)


def test_rotation_vector_angle_and_yaw():
    rotation = axis_rotation(2, 0.7) @ axis_rotation(1, 0.0)
    np.testing.assert_allclose(rotation_vector(rotation), [0.0, 0.0, 0.7], atol=1e-12)
    assert rotation_angle(rotation) == pytest.approx(0.7)
    assert yaw_of(rotation) == pytest.approx(0.7)
    np.testing.assert_allclose(rotation_vector(np.eye(3)), np.zeros(3), atol=1e-12)


def test_rotation_between_takes_one_direction_to_another():
    rng = np.random.default_rng(1)
    for _ in range(20):
        a, b = rng.normal(size=(2, 3))
        a /= np.linalg.norm(a)
        b /= np.linalg.norm(b)
        np.testing.assert_allclose(rotation_between(a, b) @ a, b, atol=1e-12)
    flip = rotation_between(np.array([0.0, 0.0, 1.0]), np.array([0.0, 0.0, -1.0]))
    np.testing.assert_allclose(flip @ [0.0, 0.0, 1.0], [0.0, 0.0, -1.0], atol=1e-12)
    np.testing.assert_allclose(flip @ flip.T, np.eye(3), atol=1e-12)


@pytest.mark.parametrize("yaw", [0.0, 3.0, -2.5, 10.0])
def test_quaternions_about_a_heading_equal_the_plain_conversion(yaw):
    rng = np.random.default_rng(5)
    q = rng.normal(size=(40, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    q *= np.sign(q[:, :1])
    np.testing.assert_allclose(
        quaternions_about_heading(matrix_from_quaternion(q), yaw), q, atol=1e-12
    )


needs_kernel = pytest.mark.skipif(
    not KINEMATICS_COMPILED, reason="client/body/_kinematics.c is not built"
)


def large_turns(rng, count, yaw):
    """``(count, 3, 3)`` rotations, mostly past 145 degrees from the heading ``yaw``.

    Random ones, exact half turns about random axes, half turns about the
    coordinate axes after a turn to the heading or away from it, and turns
    near 145 degrees (w ~ 0.3, where the trace formula hands over to Shepperd).
    """
    rotations = np.empty((count, 3, 3))
    for index in range(count):
        kind = index % 5
        if kind == 0:
            rotations[index] = matrix_from_quaternion(rng.normal(size=4))
        elif kind == 1:
            axis = rng.normal(size=3)
            axis /= np.linalg.norm(axis)
            rotations[index] = 2.0 * np.outer(axis, axis) - np.eye(3)
        elif kind == 2:
            heading = yaw + rng.choice([0.0, np.pi])
            rotations[index] = axis_rotation(2, heading) @ axis_rotation(
                int(rng.integers(0, 3)), np.pi
            )
        elif kind == 3:
            axis = rng.normal(size=3)
            axis /= np.linalg.norm(axis)
            angle = 2.0 * np.arccos(0.3) + rng.uniform(-1e-3, 1e-3)
            turn = np.concatenate([[np.cos(0.5 * angle)], np.sin(0.5 * angle) * axis])
            rotations[index] = axis_rotation(2, yaw) @ matrix_from_quaternion(turn)
        else:
            rotations[index] = axis_rotation(2, yaw + np.pi) @ matrix_from_quaternion(
                np.concatenate([[1.0], rng.normal(0.0, 0.2, 3)])
            )
    return rotations


@needs_kernel
def test_compiled_quaternions_about_heading_give_the_numpy_twin_s_to_the_last_bit():
    rng = np.random.default_rng(21)
    shepperd_rows = 0
    for trial in range(400):
        yaw = float(rng.uniform(-10.0, 10.0))
        count = int(rng.integers(0, 30))  # below and above the eight-row Shepperd switch
        rotation = large_turns(rng, count, yaw)
        compiled = quaternions_about_heading(rotation, yaw)
        twin = _quaternions_about_heading_numpy(rotation, yaw)
        assert compiled.shape == (count, 4)
        np.testing.assert_allclose(compiled, twin, rtol=0.0, atol=1e-12, err_msg=str(trial))
        np.testing.assert_array_equal(compiled, twin, err_msg=str(trial))
        assert np.all(compiled[:, 0] >= 0.0)
        unturned = axis_rotation(2, -yaw) @ rotation
        shepperd_rows += int(np.count_nonzero(1.0 + np.trace(unturned, axis1=1, axis2=2) < 0.36))
    assert shepperd_rows > 1000  # the large turns do go through Shepperd's method


@needs_kernel
def test_compiled_quaternions_about_heading_are_the_rotations():
    rng = np.random.default_rng(22)
    yaw = 2.9
    rotation = large_turns(rng, 200, yaw)
    q = quaternions_about_heading(rotation, yaw)
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-15)
    np.testing.assert_allclose(matrix_from_quaternion(q), rotation, atol=1e-12)
    assert np.all(q[:, 0] >= 0.0)


def test_vectorized_shepperd_gives_the_plain_float_answers():
    # quaternion_from_matrix switches between the two at eight rows; a row's
    # answer must not depend on the rows that come with it
    rotation = large_turns(np.random.default_rng(23), 300, 0.4)
    vectorized = _quaternion_shepperd(rotation)
    one_by_one = np.array([_shepperd_one(row.reshape(-1).tolist()) for row in rotation])
    np.testing.assert_array_equal(vectorized, one_by_one)


def test_quaternions_about_heading_without_the_kernel_use_the_numpy_twin(monkeypatch):
    rotation = large_turns(np.random.default_rng(24), 40, -1.2)
    expected = _quaternions_about_heading_numpy(rotation, -1.2)
    monkeypatch.setattr(rotations_module, "_kernel", None)
    np.testing.assert_array_equal(quaternions_about_heading(rotation, -1.2), expected)


@pytest.mark.parametrize("shape", [(3, 3), (4, 3, 4), (2, 9), (5, 3, 3, 1), (0,)])
def test_quaternions_about_heading_reject_other_shapes(shape):
    with pytest.raises(ValueError) as error:
        quaternions_about_heading(np.zeros(shape), 0.0)
    assert str(error.value) == f"rotation: expected shape (S, 3, 3), got {shape}"


@needs_kernel
@pytest.mark.parametrize(
    "rotation, out, message",
    [
        (np.zeros((2, 3, 3)), np.empty((3, 4)), "out: expected 8 float64 values, got 12"),
        (np.zeros((2, 3, 3)), np.empty((2, 4), dtype=np.float32), "out: expected float64 "
         "values, got format 'f'"),
        (np.zeros((2, 3, 3)), np.empty((4, 2)).T, "out: expected a writable C-contiguous "
         "float64 array, got numpy.ndarray"),
        (np.zeros((2, 3, 3)), bytes(64), "out: expected a writable C-contiguous float64 array, "
         "got bytes"),
        (np.zeros(10), np.empty((1, 4)), "rotation: expected a multiple of 9 float64 values "
         "(S, 3, 3), got 10"),
        (np.zeros((2, 3, 3), dtype=np.int64), np.empty((2, 4)), "rotation: expected float64 "
         "values, got format 'l'"),
        (np.zeros((3, 3, 2))[..., 0], np.empty((3, 4)), "rotation: expected a C-contiguous "
         "float64 array, got numpy.ndarray"),
    ],
)
def test_compiled_quaternions_reject_bad_buffers(rotation, out, message):
    from footfall.client.body import _kinematics

    with pytest.raises(ValueError) as error:
        _kinematics.quaternions_about_heading(rotation, 0.0, out)
    assert str(error.value) == message
