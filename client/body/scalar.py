"""Small 3-D rotation and vector algebra on plain Python floats.

For the closed-form IK of one limb at a time, where a numpy call on a
3-vector costs more than the arithmetic it does, these work on tuples:
vectors are ``(x, y, z)``, matrices are 9-tuples in row-major order
``(m00, m01, m02, m10, ..., m22)``. Same conventions as
``footfall.client.body.rotations`` (active rotations, axes 0 = x, 1 = y, 2 = z).
"""

from __future__ import annotations

import math

Vector = tuple[float, float, float]
Matrix = tuple[float, float, float, float, float, float, float, float, float]

IDENTITY: Matrix = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)


def add(a: Vector, b: Vector) -> Vector:
    """Sum a + b."""
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


def sub(a: Vector, b: Vector) -> Vector:
    """Difference a - b."""
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def scale(a: Vector, s: float) -> Vector:
    """Product s a."""
    return (a[0] * s, a[1] * s, a[2] * s)


def dot(a: Vector, b: Vector) -> float:
    """Dot product a . b."""
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def cross(a: Vector, b: Vector) -> Vector:
    """Cross product a x b."""
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def norm(a: Vector) -> float:
    """Length |a|."""
    return math.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])


def unit(a: Vector, fallback: Vector = (0.0, 0.0, 1.0)) -> Vector:
    """Unit vector a / |a|, or ``fallback`` for a (near) zero vector."""
    length = norm(a)
    if length < 1e-12:
        return fallback
    return (a[0] / length, a[1] / length, a[2] / length)


def apply(m: Matrix, v: Vector) -> Vector:
    """Product m v."""
    return (
        m[0] * v[0] + m[1] * v[1] + m[2] * v[2],
        m[3] * v[0] + m[4] * v[1] + m[5] * v[2],
        m[6] * v[0] + m[7] * v[1] + m[8] * v[2],
    )


def apply_transpose(m: Matrix, v: Vector) -> Vector:
    """Product m^T v."""
    return (
        m[0] * v[0] + m[3] * v[1] + m[6] * v[2],
        m[1] * v[0] + m[4] * v[1] + m[7] * v[2],
        m[2] * v[0] + m[5] * v[1] + m[8] * v[2],
    )


def matmul(a: Matrix, b: Matrix) -> Matrix:
    """Product a b."""
    return (
        a[0] * b[0] + a[1] * b[3] + a[2] * b[6],
        a[0] * b[1] + a[1] * b[4] + a[2] * b[7],
        a[0] * b[2] + a[1] * b[5] + a[2] * b[8],
        a[3] * b[0] + a[4] * b[3] + a[5] * b[6],
        a[3] * b[1] + a[4] * b[4] + a[5] * b[7],
        a[3] * b[2] + a[4] * b[5] + a[5] * b[8],
        a[6] * b[0] + a[7] * b[3] + a[8] * b[6],
        a[6] * b[1] + a[7] * b[4] + a[8] * b[7],
        a[6] * b[2] + a[7] * b[5] + a[8] * b[8],
    )


def transpose_matmul(a: Matrix, b: Matrix) -> Matrix:
    """Product a^T b."""
    return (
        a[0] * b[0] + a[3] * b[3] + a[6] * b[6],
        a[0] * b[1] + a[3] * b[4] + a[6] * b[7],
        a[0] * b[2] + a[3] * b[5] + a[6] * b[8],
        a[1] * b[0] + a[4] * b[3] + a[7] * b[6],
        a[1] * b[1] + a[4] * b[4] + a[7] * b[7],
        a[1] * b[2] + a[4] * b[5] + a[7] * b[8],
        a[2] * b[0] + a[5] * b[3] + a[8] * b[6],
        a[2] * b[1] + a[5] * b[4] + a[8] * b[7],
        a[2] * b[2] + a[5] * b[5] + a[8] * b[8],
    )


def transpose(m: Matrix) -> Matrix:
    """Transpose m^T."""
    return (m[0], m[3], m[6], m[1], m[4], m[7], m[2], m[5], m[8])


def from_columns(x: Vector, y: Vector, z: Vector) -> Matrix:
    """The matrix whose columns are x, y, z."""
    return (x[0], y[0], z[0], x[1], y[1], z[1], x[2], y[2], z[2])


def column(m: Matrix, index: int) -> Vector:
    """Column ``index`` of m."""
    return (m[index], m[3 + index], m[6 + index])


def axis_rotation(axis: int, angle: float) -> Matrix:
    """Rotation about coordinate axis ``axis`` by ``angle`` rad."""
    c = math.cos(angle)
    s = math.sin(angle)
    if axis == 0:
        return (1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c)
    if axis == 1:
        return (c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c)
    return (c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)


def joint_rotation(axes: tuple[int, ...], signs: tuple[float, ...], angles: list[float]) -> Matrix:
    """Product ``R_a1(s1 q1) R_a2(s2 q2) ...`` of a joint's elementary rotations."""
    out: Matrix | None = None
    for axis, sign, angle in zip(axes, signs, angles, strict=True):
        if angle == 0.0:
            continue  # identity factor (many joints leave some axes at zero)
        factor = axis_rotation(axis, sign * angle)
        out = factor if out is None else matmul(out, factor)
    return IDENTITY if out is None else out


_NEXT = (1, 2, 0)


def euler(m: Matrix, axes: tuple[int, int, int]) -> tuple[float, float, float]:
    """Tait-Bryan angles of ``m = R_a(t0) R_b(t1) R_c(t2)``, middle angle in [-pi/2, pi/2]."""
    a, b, c = axes
    parity = 1.0 if _NEXT[a] == b else -1.0
    middle = math.asin(max(-1.0, min(1.0, parity * m[3 * a + c])))
    first = math.atan2(-parity * m[3 * b + c], m[3 * c + c])
    last = math.atan2(-parity * m[3 * a + b], m[3 * a + a])
    return first, middle, last


def joint_angles(
    m: Matrix, axes: tuple[int, int, int], signs: tuple[float, float, float]
) -> list[float]:
    """Angles ``q`` of a three-axis joint with ``joint_rotation(axes, signs, q) = m``."""
    first, middle, last = euler(m, axes)
    return [first / signs[0], middle / signs[1], last / signs[2]]


def joint_angles_within(
    m: Matrix,
    axes: tuple[int, int, int],
    signs: tuple[float, float, float],
    lower: list[float],
    upper: list[float],
    previous: list[float] | None = None,
) -> list[float]:
    """Like ``joint_angles``, choosing the Tait-Bryan solution that best fits the limits.

    Every rotation has two: ``(t0, t1, t2)`` with the middle angle in
    [-pi/2, pi/2] and ``(t0 + pi, pi - t1, t2 + pi)``; each angle is also taken
    modulo 2 pi nearest the middle of its range. The one needing the least
    clipping wins, so, e.g., a shoulder can flex past 90 degrees across the
    chest; on a tie the one nearest ``previous`` (last tick's angles), else the
    first, so the angles do not jump between the two.
    """
    first, middle, last = euler(m, axes)
    candidates = (
        (first, middle, last),
        (first + math.pi, math.pi - middle, last + math.pi),
    )
    best: list[float] = []
    best_violation = math.inf
    for candidate in candidates:
        angles = []
        violation = 0.0
        for k in range(3):
            value = candidate[k] * signs[k]  # signs are +-1: dividing = multiplying
            centre = 0.5 * (lower[k] + upper[k])
            value = centre + math.remainder(value - centre, 2.0 * math.pi)
            violation += max(0.0, lower[k] - value, value - upper[k])
            angles.append(value)
        if violation < best_violation - 1e-9:
            best, best_violation = angles, violation
        elif previous is not None and violation <= best_violation + 1e-9:
            if _distance(angles, previous) < _distance(best, previous):
                best, best_violation = angles, min(violation, best_violation)
    return best


def _distance(a: list[float], b: list[float]) -> float:
    total = 0.0  # added left to right, like the compiled twin (sum compensates from 3.12)
    for x, y in zip(a, b, strict=True):
        total += abs(math.remainder(x - y, 2.0 * math.pi))
    return total


def clip(value: float, lower: float, upper: float) -> float:
    """The value clipped to [lower, upper]."""
    return lower if value < lower else upper if value > upper else value


def rotation_between(start: Vector, end: Vector) -> Matrix:
    """Smallest rotation taking unit vector ``start`` to unit vector ``end``."""
    v = cross(start, end)
    c = dot(start, end)
    if c < -1.0 + 1e-9:
        helper = (1.0, 0.0, 0.0) if abs(start[0]) < 0.9 else (0.0, 1.0, 0.0)
        p = unit(cross(start, helper))
        return (
            2 * p[0] * p[0] - 1, 2 * p[0] * p[1], 2 * p[0] * p[2],
            2 * p[1] * p[0], 2 * p[1] * p[1] - 1, 2 * p[1] * p[2],
            2 * p[2] * p[0], 2 * p[2] * p[1], 2 * p[2] * p[2] - 1,
        )  # fmt: skip
    k = 1.0 / (1.0 + c)
    x, y, z = v
    return (
        c + k * x * x, k * x * y - z, k * x * z + y,
        k * y * x + z, c + k * y * y, k * y * z - x,
        k * z * x - y, k * z * y + x, c + k * z * z,
    )  # fmt: skip


def axis_angle_rotation(axis: Vector, angle: float) -> Matrix:
    """Rotation about unit ``axis`` by ``angle`` rad (Rodrigues)."""
    x, y, z = axis
    c = math.cos(angle)
    s = math.sin(angle)
    t = 1.0 - c
    return (
        t * x * x + c, t * x * y - s * z, t * x * z + s * y,
        t * x * y + s * z, t * y * y + c, t * y * z - s * x,
        t * x * z - s * y, t * y * z + s * x, t * z * z + c,
    )  # fmt: skip


def mirror_vector(v: Vector) -> Vector:
    """M v with M = diag(1, -1, 1) (reflection across the sagittal plane)."""
    return (v[0], -v[1], v[2])


def mirror_matrix(m: Matrix) -> Matrix:
    """M m M with M = diag(1, -1, 1)."""
    return (m[0], -m[1], m[2], -m[3], m[4], -m[5], m[6], -m[7], m[8])


def from_quaternion(w: float, x: float, y: float, z: float) -> Matrix:
    """Rotation of a quaternion (normalized first)."""
    n = math.sqrt(w * w + x * x + y * y + z * z)
    w, x, y, z = w / n, x / n, y / n, z / n
    return (
        1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
        2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
        2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y),
    )  # fmt: skip


def segment_distance(p1: Vector, q1: Vector, p2: Vector, q2: Vector) -> float:
    """Shortest distance between segments p1-q1 and p2-q2 (closest points, clamped)."""
    d1 = sub(q1, p1)
    d2 = sub(q2, p2)
    r = sub(p1, p2)
    a = dot(d1, d1)
    e = dot(d2, d2)
    f = dot(d2, r)
    if a < 1e-18 and e < 1e-18:
        return norm(r)
    if a < 1e-18:
        s, t = 0.0, clip(f / e, 0.0, 1.0)
    else:
        c = dot(d1, r)
        if e < 1e-18:
            s, t = clip(-c / a, 0.0, 1.0), 0.0
        else:
            b = dot(d1, d2)
            denominator = a * e - b * b
            s = clip((b * f - c * e) / denominator, 0.0, 1.0) if denominator > 1e-18 else 0.0
            t = (b * s + f) / e
            if t < 0.0:
                s, t = clip(-c / a, 0.0, 1.0), 0.0
            elif t > 1.0:
                s, t = clip((b - c) / a, 0.0, 1.0), 1.0
    closest_1 = add(p1, scale(d1, s))
    closest_2 = add(p2, scale(d2, t))
    return norm(sub(closest_1, closest_2))
