"""Unit-quaternion helpers shared by the sources (pure numpy, vectorized).

Quaternions are scalar first ``(w, x, y, z)``, Hamilton convention, active
rotation from a part frame to the world frame (``footfall.client.tracking``). Every
function broadcasts over leading axes.
"""

from __future__ import annotations

import numpy as np


def quaternion_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product ``a ⊗ b`` of ``(..., 4)`` quaternions."""
    aw, ax, ay, az = np.moveaxis(np.asarray(a, dtype=float), -1, 0)
    bw, bx, by, bz = np.moveaxis(np.asarray(b, dtype=float), -1, 0)
    return np.stack(
        (
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ),
        axis=-1,
    )


def quaternion_from_axis_angle(axis: np.ndarray, angle_rad: np.ndarray | float) -> np.ndarray:
    """Quaternion ``(..., 4)`` of a rotation by ``angle_rad`` about unit ``axis`` ``(3,)``."""
    half = 0.5 * np.asarray(angle_rad, dtype=float)
    unit = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    return np.concatenate((np.cos(half)[..., None], np.sin(half)[..., None] * unit), axis=-1)


def yaw_quaternion(yaw_rad: np.ndarray | float) -> np.ndarray:
    """Quaternion ``(..., 4)`` of a rotation by ``yaw_rad`` about world z."""
    return quaternion_from_axis_angle(np.array([0.0, 0.0, 1.0]), yaw_rad)


def matrix_from_quaternion(q: np.ndarray) -> np.ndarray:
    """Rotation matrices ``(..., 3, 3)`` of unit quaternions ``(..., 4)``."""
    w, x, y, z = np.moveaxis(np.asarray(q, dtype=float), -1, 0)
    return np.stack(
        (
            np.stack((1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)), -1),
            np.stack((2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)), -1),
            np.stack((2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)), -1),
        ),
        axis=-2,
    )


def quaternion_from_matrix(matrix: np.ndarray) -> np.ndarray:
    """Unit quaternions ``(..., 4)`` (``w >= 0``) of rotation matrices ``(..., 3, 3)``.

    Shepperd's method: the largest of the four squared components is taken
    from the trace or a diagonal element, so the result is accurate for every
    rotation.
    """
    m = np.asarray(matrix, dtype=float)
    m00, m11, m22 = m[..., 0, 0], m[..., 1, 1], m[..., 2, 2]
    candidates = np.stack(
        (1 + m00 + m11 + m22, 1 + m00 - m11 - m22, 1 - m00 + m11 - m22, 1 - m00 - m11 + m22),
        axis=-1,
    )
    best = np.argmax(candidates, axis=-1)
    root = np.sqrt(np.maximum(np.take_along_axis(candidates, best[..., None], -1)[..., 0], 1e-300))
    s = 0.5 / root
    d21, d02, d10 = (
        m[..., 2, 1] - m[..., 1, 2],
        m[..., 0, 2] - m[..., 2, 0],
        m[..., 1, 0] - m[..., 0, 1],
    )
    s21, s02, s10 = (
        m[..., 2, 1] + m[..., 1, 2],
        m[..., 0, 2] + m[..., 2, 0],
        m[..., 1, 0] + m[..., 0, 1],
    )
    half = 0.5 * root
    q = np.select(
        [best[..., None] == k for k in range(4)],
        [
            np.stack((half, d21 * s, d02 * s, d10 * s), -1),
            np.stack((d21 * s, half, s10 * s, s02 * s), -1),
            np.stack((d02 * s, s10 * s, half, s21 * s), -1),
            np.stack((d10 * s, s02 * s, s21 * s, half), -1),
        ],
    )
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    return np.where(q[..., :1] < 0, -q, q)


def make_continuous(q: np.ndarray) -> np.ndarray:
    """Flip signs along axis 0 so that consecutive quaternions have ``q_t · q_t-1 >= 0``.

    Rows with NaN are skipped (the next finite row is aligned with the last
    finite one). Shape ``(T, ..., 4)``.
    """
    out = np.array(q, dtype=float, copy=True)
    if len(out) < 2:
        return out
    finite = np.isfinite(out).all(axis=-1)
    if finite.all():
        dots = np.sum(out[1:] * out[:-1], axis=-1)
        signs = np.cumprod(np.where(dots < 0, -1.0, 1.0), axis=0)
        out[1:] *= signs[..., None]
        return out
    flat = out.reshape(len(out), -1, 4)
    flat_finite = finite.reshape(len(out), -1)
    for column in range(flat.shape[1]):
        previous = None
        for row in np.flatnonzero(flat_finite[:, column]):
            if previous is not None and float(flat[row, column] @ previous) < 0:
                flat[row, column] *= -1
            previous = flat[row, column]
    return flat.reshape(out.shape)


def slerp(q0: np.ndarray, q1: np.ndarray, weight: np.ndarray | float) -> np.ndarray:
    """Spherical linear interpolation between unit quaternions ``(..., 4)``.

    Args:
        q0: Start quaternions.
        q1: End quaternions (the shorter arc is taken).
        weight: Interpolation weight in [0, 1], broadcast against ``q0[..., 0]``.

    Returns:
        Unit quaternions ``(..., 4)``; NaN where either end is NaN.
    """
    q0 = np.asarray(q0, dtype=float)
    q1 = np.asarray(q1, dtype=float)
    w = np.asarray(weight, dtype=float)[..., None]
    dot = np.sum(q0 * q1, axis=-1, keepdims=True)
    q1 = np.where(dot < 0, -q1, q1)
    dot = np.abs(dot)
    with np.errstate(invalid="ignore", divide="ignore"):
        theta = np.arccos(np.clip(dot, -1.0, 1.0))
        sin_theta = np.sin(theta)
        small = sin_theta < 1e-6
        a = np.where(small, 1.0 - w, np.sin((1.0 - w) * theta) / np.where(small, 1.0, sin_theta))
        b = np.where(small, w, np.sin(w * theta) / np.where(small, 1.0, sin_theta))
        out = a * q0 + b * q1
        return out / np.linalg.norm(out, axis=-1, keepdims=True)


def yaw_from_quaternion(q: np.ndarray) -> np.ndarray:
    """Heading (rad, about world z) of the part's x axis for quaternions ``(..., 4)``.

    ``atan2(2(xy + wz), 1 - 2(y² + z²))``: the yaw of the rotated x axis
    projected on the ground. NaN where the quaternion is NaN.
    """
    w, x, y, z = np.moveaxis(np.asarray(q, dtype=float), -1, 0)
    return np.arctan2(2.0 * (x * y + w * z), 1.0 - 2.0 * (y * y + z * z))
