"""Rotation helpers for the body: elementary rotations, quaternions, Euler angles.

Numpy, vectorized over leading dimensions; ``quaternions_about_heading`` (once
a tick for every segment) runs the compiled twin in ``client/body/_kinematics.c``
when it is built (``footfall.client.body.kinematics.KINEMATICS_COMPILED`` tells), else
``_quaternions_about_heading_numpy``, with the same answers to the last bit.
Conventions as in ``footfall.state``: rotation matrices are active (segment
frame to world frame, columns are the segment axes in the world), quaternions
are unit, scalar first ``(w, x, y, z)``, Hamilton convention. Axes are
numbered ``0 = x, 1 = y, 2 = z``.
"""

from __future__ import annotations

import math
from types import ModuleType

import numpy as np

_kernel: ModuleType | None
try:
    from footfall.client.body import _kinematics as _kernel
except ImportError:  # pragma: no cover - only without a compiler
    _kernel = None

_NEXT = (1, 2, 0)


def elementary_rotations(axes: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """Rotation matrices about coordinate axes.

    Args:
        axes: ``(...)`` integer axis index of each rotation (0 = x, 1 = y, 2 = z).
        angles: ``(...)`` rotation angles, in rad (right-hand rule).

    Returns:
        ``(..., 3, 3)`` rotation matrices.
    """
    axes = np.asarray(axes)
    angles = np.asarray(angles, dtype=float)
    shape = np.broadcast_shapes(axes.shape, angles.shape)
    flat_axes = np.broadcast_to(axes, shape).reshape(-1)
    flat_angles = np.broadcast_to(angles, shape).reshape(-1)
    cosine = np.cos(flat_angles)
    sine = np.sin(flat_angles)
    i = flat_axes
    j = (flat_axes + 1) % 3
    k = (flat_axes + 2) % 3
    rows = np.arange(flat_axes.size)
    out = np.zeros((flat_axes.size, 9))
    out[rows, 4 * i] = 1.0
    out[rows, 4 * j] = cosine
    out[rows, 4 * k] = cosine
    out[rows, 3 * j + k] = -sine
    out[rows, 3 * k + j] = sine
    out = out.reshape(*shape, 3, 3)
    return out


def axis_rotation(axis: int, angle: float) -> np.ndarray:
    """One ``(3, 3)`` rotation about coordinate axis ``axis`` by ``angle`` rad."""
    return elementary_rotations(np.array(axis), np.array(angle))


def quaternion_from_matrix(rotation: np.ndarray) -> np.ndarray:
    """Unit quaternions ``(..., 4)`` (w, x, y, z), w >= 0, of rotation matrices ``(..., 3, 3)``.

    From the trace where w is large (turns up to ~145 degrees, the usual case),
    by Shepperd's method (largest component first) elsewhere.
    """
    r = np.asarray(rotation, dtype=float)
    w = 0.5 * np.sqrt(np.maximum(0.0, 1.0 + r[..., 0, 0] + r[..., 1, 1] + r[..., 2, 2]))
    quarter = 0.25 / np.maximum(w, 1e-300)
    out = np.stack(
        [
            w,
            (r[..., 2, 1] - r[..., 1, 2]) * quarter,
            (r[..., 0, 2] - r[..., 2, 0]) * quarter,
            (r[..., 1, 0] - r[..., 0, 1]) * quarter,
        ],
        axis=-1,
    )
    small = w < 0.3
    if np.any(small):
        rows = r[small]
        if len(rows) <= 8:
            # A few rows: plain floats cost less than the vectorized method's calls
            # (the same operations: the same answers).
            out[small] = [_shepperd_one(row.reshape(-1).tolist()) for row in rows]
        else:
            out[small] = _quaternion_shepperd(rows)
    return out / np.linalg.norm(out, axis=-1, keepdims=True)


def _shepperd_one(m: list[float]) -> tuple[float, float, float, float]:
    """Quaternion (w >= 0) of one row-major rotation matrix by Shepperd's method."""
    m00, m01, m02, m10, m11, m12, m20, m21, m22 = m
    trace = m00 + m11 + m22
    if trace >= m00 and trace >= m11 and trace >= m22:
        s = 2.0 * math.sqrt(max(1.0 + trace, 1e-300))
        q = (0.25 * s, (m21 - m12) / s, (m02 - m20) / s, (m10 - m01) / s)
    elif m00 >= m11 and m00 >= m22:
        s = 2.0 * math.sqrt(max(1.0 + m00 - m11 - m22, 1e-300))
        q = ((m21 - m12) / s, 0.25 * s, (m01 + m10) / s, (m02 + m20) / s)
    elif m11 >= m22:
        s = 2.0 * math.sqrt(max(1.0 - m00 + m11 - m22, 1e-300))
        q = ((m02 - m20) / s, (m01 + m10) / s, 0.25 * s, (m12 + m21) / s)
    else:
        s = 2.0 * math.sqrt(max(1.0 - m00 - m11 + m22, 1e-300))
        q = ((m10 - m01) / s, (m02 + m20) / s, (m12 + m21) / s, 0.25 * s)
    return q if q[0] >= 0.0 else (-q[0], -q[1], -q[2], -q[3])


def _quaternion_shepperd(r: np.ndarray) -> np.ndarray:
    """Quaternions ``(N, 4)`` of ``(N, 3, 3)`` matrices by Shepperd's method (any angle).

    ``_shepperd_one`` row by row, vectorized: the same branches and operations,
    so a row's quaternion does not depend on how many rows come with it (the
    sign of a half turn's w ~ 0 included).
    """
    m00, m01, m02 = r[..., 0, 0], r[..., 0, 1], r[..., 0, 2]
    m10, m11, m12 = r[..., 1, 0], r[..., 1, 1], r[..., 1, 2]
    m20, m21, m22 = r[..., 2, 0], r[..., 2, 1], r[..., 2, 2]
    trace = m00 + m11 + m22
    radicands = np.stack(
        [1.0 + trace, 1.0 + m00 - m11 - m22, 1.0 - m00 + m11 - m22, 1.0 - m00 - m11 + m22],
        axis=-1,
    )
    best = np.select(
        [(trace >= m00) & (trace >= m11) & (trace >= m22), (m00 >= m11) & (m00 >= m22), m11 >= m22],
        [0, 1, 2],
        3,
    )
    chosen = np.take_along_axis(radicands, best[..., None], -1)[..., 0]
    s = 2.0 * np.sqrt(np.maximum(chosen, 1e-300))
    quarter = 0.25 * s
    a = (m21 - m12) / s
    b = (m02 - m20) / s
    c = (m10 - m01) / s
    d = (m01 + m10) / s
    e = (m02 + m20) / s
    f = (m12 + m21) / s
    q = np.empty((*r.shape[:-2], 4))
    q[..., 0] = np.choose(best, [quarter, a, b, c])
    q[..., 1] = np.choose(best, [a, quarter, d, e])
    q[..., 2] = np.choose(best, [b, d, quarter, f])
    q[..., 3] = np.choose(best, [c, e, f, quarter])
    q *= np.where(q[..., :1] >= 0.0, 1.0, -1.0)
    return q


def matrix_from_quaternion(quaternion: np.ndarray) -> np.ndarray:
    """Rotation matrices ``(..., 3, 3)`` of quaternions ``(..., 4)`` (normalized first)."""
    q = np.asarray(quaternion, dtype=float)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    out = np.empty((*q.shape[:-1], 3, 3))
    out[..., 0, 0] = 1 - 2 * (y * y + z * z)
    out[..., 0, 1] = 2 * (x * y - w * z)
    out[..., 0, 2] = 2 * (x * z + w * y)
    out[..., 1, 0] = 2 * (x * y + w * z)
    out[..., 1, 1] = 1 - 2 * (x * x + z * z)
    out[..., 1, 2] = 2 * (y * z - w * x)
    out[..., 2, 0] = 2 * (x * z - w * y)
    out[..., 2, 1] = 2 * (y * z + w * x)
    out[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return out


def rotation_vector(rotation: np.ndarray) -> np.ndarray:
    """Axis times angle ``(..., 3)`` (angle in [0, pi]) of rotation matrices ``(..., 3, 3)``."""
    q = quaternion_from_matrix(rotation)
    vector = q[..., 1:]
    sine = np.linalg.norm(vector, axis=-1)
    angle = 2.0 * np.arctan2(sine, q[..., 0])
    scale = np.where(sine > 1e-12, angle / np.maximum(sine, 1e-300), 2.0)
    return vector * scale[..., None]


def rotation_angle(rotation: np.ndarray) -> np.ndarray:
    """Angle in [0, pi] of rotation matrices ``(..., 3, 3)``, in rad."""
    trace = np.trace(rotation, axis1=-2, axis2=-1)
    return np.arccos(np.clip(0.5 * (trace - 1.0), -1.0, 1.0))


def euler_from_matrix(rotation: np.ndarray, axes: tuple[int, int, int]) -> np.ndarray:
    """Tait-Bryan angles of ``R = R_a(t0) R_b(t1) R_c(t2)`` for distinct axes ``(a, b, c)``.

    Intrinsic sequence: first about ``a``, then about the rotated ``b``, then the
    twice rotated ``c``. The middle angle is in [-pi/2, pi/2].

    Args:
        rotation: ``(..., 3, 3)`` rotation matrices.
        axes: Three distinct axis indices.

    Returns:
        ``(..., 3)`` angles, in rad.
    """
    a, b, c = axes
    if len({a, b, c}) != 3:
        raise ValueError(f"axes: expected three distinct axes, got {axes}")
    parity = 1.0 if _NEXT[a] == b else -1.0
    r = np.asarray(rotation, dtype=float)
    middle = np.arcsin(np.clip(parity * r[..., a, c], -1.0, 1.0))
    first = np.arctan2(-parity * r[..., b, c], r[..., c, c])
    last = np.arctan2(-parity * r[..., a, b], r[..., a, a])
    return np.stack([first, middle, last], axis=-1)


def two_axis_from_matrix(rotation: np.ndarray, axes: tuple[int, int]) -> np.ndarray:
    """Angles of the best ``R ≈ R_a(t0) R_b(t1)`` for two distinct axes ``(a, b)``.

    Exact when ``R`` has that form. Otherwise ``t0`` aligns the image of axis
    ``b`` (which ``R_b`` leaves fixed) as well as a rotation about ``a`` can, and
    ``t1`` is the rotation about ``b`` that remains.

    Args:
        rotation: ``(..., 3, 3)`` rotation matrices.
        axes: Two distinct axis indices.

    Returns:
        ``(..., 2)`` angles, in rad.
    """
    a, b = axes
    if a == b:
        raise ValueError(f"axes: expected two distinct axes, got {axes}")
    c = 3 - a - b
    parity = 1.0 if _NEXT[a] == b else -1.0
    r = np.asarray(rotation, dtype=float)
    # R_a(t0) e_b = cos t0 e_b + parity * sin t0 e_c
    first = np.arctan2(parity * r[..., c, b], r[..., b, b])
    remaining = np.swapaxes(elementary_rotations(np.array(a), first), -1, -2) @ r
    # rotation about b: R_b(t1) e_c = cos t1 e_c + parity' sin t1 e_a with (b, c, a) cyclic iff
    # parity > 0.
    second = np.arctan2(parity * remaining[..., a, c], remaining[..., c, c])
    return np.stack([first, second], axis=-1)


def yaw_of(rotation: np.ndarray) -> np.ndarray:
    """Heading about world z of the x axis of rotation matrices ``(..., 3, 3)``, in rad."""
    return np.arctan2(rotation[..., 1, 0], rotation[..., 0, 0])


def rotation_between(start: np.ndarray, end: np.ndarray) -> np.ndarray:
    """Smallest rotation ``(..., 3, 3)`` taking unit vector ``start`` to unit vector ``end``."""
    start = np.asarray(start, dtype=float)
    end = np.asarray(end, dtype=float)
    axis = np.cross(start, end)
    cosine = np.sum(start * end, axis=-1)
    sine = np.linalg.norm(axis, axis=-1)
    # Rodrigues with K = [axis]x / sine: R = I + [v]x + [v]x^2 / (1 + cosine).
    k = np.zeros((*axis.shape[:-1], 3, 3))
    k[..., 0, 1] = -axis[..., 2]
    k[..., 0, 2] = axis[..., 1]
    k[..., 1, 0] = axis[..., 2]
    k[..., 1, 2] = -axis[..., 0]
    k[..., 2, 0] = -axis[..., 1]
    k[..., 2, 1] = axis[..., 0]
    eye = np.broadcast_to(np.eye(3), k.shape)
    safe = np.maximum(1.0 + cosine, 1e-12)[..., None, None]
    out = eye + k + (k @ k) / safe
    # Opposite vectors: half turn about any axis perpendicular to start.
    opposite = (cosine < -1.0 + 1e-9) & (sine < 1e-6)
    if np.any(opposite):
        helper = np.where(
            np.abs(start[..., :1]) < 0.9, np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0])
        )
        perpendicular = np.cross(start, helper)
        perpendicular /= np.linalg.norm(perpendicular, axis=-1, keepdims=True)
        half_turn = 2.0 * perpendicular[..., :, None] * perpendicular[..., None, :] - eye
        out = np.where(opposite[..., None, None], half_turn, out)
    return out


def quaternions_about_heading(rotation: np.ndarray, yaw: float) -> np.ndarray:
    """Quaternions ``(S, 4)`` of rotations ``(S, 3, 3)`` that mostly share a heading ``yaw``.

    The same as ``quaternion_from_matrix``, computed as ``q_z(yaw) * q(R_z(-yaw) R)``:
    relative to the heading the rotations of a body are small, where the trace
    formula is exact and cheap (a body facing backward does not send every
    segment through Shepperd's method). Result with w >= 0. Compiled when
    ``footfall.client.body.kinematics.KINEMATICS_COMPILED``.

    Args:
        rotation: ``(S, 3, 3)`` segment-to-world rotation matrices.
        yaw: Heading about world z, in rad.

    Raises:
        ValueError: If ``rotation`` does not have shape ``(S, 3, 3)``.
    """
    rotation = np.asarray(rotation, dtype=float)
    if rotation.ndim != 3 or rotation.shape[1:] != (3, 3):
        raise ValueError(f"rotation: expected shape (S, 3, 3), got {rotation.shape}")
    if _kernel is None:
        return _quaternions_about_heading_numpy(rotation, yaw)
    out = np.empty((rotation.shape[0], 4))
    _kernel.quaternions_about_heading(np.ascontiguousarray(rotation), float(yaw), out)
    return out


def _quaternions_about_heading_numpy(rotation: np.ndarray, yaw: float) -> np.ndarray:
    """The numpy twin of the compiled ``quaternions_about_heading`` (checked ``(S, 3, 3)``)."""
    cosine, sine = math.cos(yaw), math.sin(yaw)
    # R_z(-yaw) R row by row (elementwise: numpy's matmul would round differently
    # from the compiled twin, and a half turn's w ~ 0 could change sign).
    unturned = np.empty_like(rotation)
    unturned[:, 0] = cosine * rotation[:, 0] + sine * rotation[:, 1]
    unturned[:, 1] = -sine * rotation[:, 0] + cosine * rotation[:, 1]
    unturned[:, 2] = rotation[:, 2]
    relative = quaternion_from_matrix(unturned)
    half_cos, half_sin = math.cos(0.5 * yaw), math.sin(0.5 * yaw)
    w, x, y, z = relative[:, 0], relative[:, 1], relative[:, 2], relative[:, 3]
    out = np.stack(
        [
            half_cos * w - half_sin * z,
            half_cos * x - half_sin * y,
            half_cos * y + half_sin * x,
            half_cos * z + half_sin * w,
        ],
        axis=-1,
    )
    out *= np.where(out[:, :1] < 0.0, -1.0, 1.0)
    return out
