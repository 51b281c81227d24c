"""Zero-moment point of the inverted pendulum: measured, final and along the plan.

SPEC §1 and §3. Pure numpy, vectorized over leading axes. World frame, SI
units, z up; ZMPs are horizontal ``(x, y)`` points on the contact, in m.
"""

from __future__ import annotations

import math

import numpy as np

STANDARD_GRAVITY = 9.81


def _vectors(name: str, value: np.ndarray, size: int) -> np.ndarray:
    array = np.asarray(value, dtype=float)
    if array.ndim < 1 or array.shape[-1] != size:
        raise ValueError(f"{name}: expected shape (..., {size}), got {array.shape}")
    return array


def measured_zmp(
    com_position: np.ndarray,
    com_acceleration: np.ndarray,
    ground_z: float | np.ndarray,
    g: float = STANDARD_GRAVITY,
) -> np.ndarray:
    """ZMP of a CoM motion under the inverted pendulum model (SPEC §1).

    With z̄ = c_z - ground_z, the stiffness is λ = (g + c̈_z) / z̄ and the ZMP
    r^xy = c^xy - c̈^xy / λ.

    Args:
        com_position: ``(..., 3)`` CoM position c, world frame, in m.
        com_acceleration: ``(..., 3)`` CoM acceleration c̈, in m/s².
        ground_z: Height of the contact plane, in m; a scalar or an array
            broadcasting with ``com_position[..., 0]``.
        g: Gravity, in m/s², > 0.

    Returns:
        ``(..., 2)`` ZMP, horizontal world coordinates, in m. Samples with no
        physical ZMP (non-finite input, CoM at or below the ground, or
        λ <= 0, i.e. no pushing contact force) are NaN: a metric counts them
        as frames without a valid ZMP.

    Raises:
        ValueError: a trailing axis other than 3, shapes that do not
            broadcast, or a non-positive / non-finite ``g``.
    """
    position = _vectors("com_position", com_position, 3)
    acceleration = _vectors("com_acceleration", com_acceleration, 3)
    if not np.isfinite(g) or g <= 0.0:
        raise ValueError(f"g: expected a positive gravity in m/s^2, got {g}")
    if position.shape == (3,) and acceleration.shape == (3,) and isinstance(ground_z, float | int):
        return _measured_zmp_one(position, acceleration, float(ground_z), float(g))
    try:
        shape = np.broadcast_shapes(position.shape, acceleration.shape)
        height = position[..., 2] - np.asarray(ground_z, dtype=float)
        np.broadcast_shapes(height.shape, shape[:-1])
    except ValueError as error:
        raise ValueError(
            f"com_position, com_acceleration, ground_z: expected broadcastable shapes, got "
            f"{position.shape}, {acceleration.shape}, {np.shape(ground_z)}"
        ) from error
    with np.errstate(divide="ignore", invalid="ignore"):
        stiffness = (g + acceleration[..., 2]) / height
        valid = (height > 0.0) & (stiffness > 0.0) & np.isfinite(stiffness)
        zmp = position[..., :2] - acceleration[..., :2] / stiffness[..., None]
        valid &= np.all(np.isfinite(zmp), axis=-1)
    return np.where(valid[..., None], zmp, np.nan)


def _measured_zmp_one(
    position: np.ndarray, acceleration: np.ndarray, ground_z: float, g: float
) -> np.ndarray:
    """``measured_zmp`` of one sample in plain floats (the client's every tick).

    The same operations in the same order as the vectorized path, so the same
    IEEE results (a test holds them equal), without numpy's per-call overhead.
    """
    x, y, z = position.tolist()
    acceleration_x, acceleration_y, acceleration_z = acceleration.tolist()
    height = z - ground_z
    if not height > 0.0:
        return np.array([math.nan, math.nan])
    stiffness = (g + acceleration_z) / height
    if not (stiffness > 0.0 and math.isfinite(stiffness)):
        return np.array([math.nan, math.nan])
    zmp_x = x - acceleration_x / stiffness
    zmp_y = y - acceleration_y / stiffness
    if not (math.isfinite(zmp_x) and math.isfinite(zmp_y)):
        return np.array([math.nan, math.nan])
    return np.array([zmp_x, zmp_y])


def final_zmp(
    zmp_initial: np.ndarray,
    com_position: np.ndarray,
    com_velocity: np.ndarray,
    alpha: float | np.ndarray,
    omega_i: float | np.ndarray,
) -> np.ndarray:
    """Final ZMP r_f from horizontal boundedness, equation (FINAL) of SPEC §3.

    r_f = r_i (1 - 1/α) + c_i/α + ċ_i/(α ω_i). For α = 1 and
    ω_i = sqrt(g/z̄) this is the capture point c + ċ/ω.

    Args:
        zmp_initial: ``(..., 2)`` initial ZMP r_i, in m.
        com_position: ``(..., 2)`` or ``(..., 3)`` CoM c_i, in m (x, y used).
        com_velocity: ``(..., 2)`` or ``(..., 3)`` CoM velocity ċ_i, in m/s.
        alpha: ZMP shape parameter α in (0, 1], scalar or ``(...)``.
        omega_i: Current ω_i, in 1/s, > 0, scalar or ``(...)``.

    Returns:
        ``(..., 2)`` final ZMP r_f, in m, broadcast over all inputs.
    """
    initial = _vectors("zmp_initial", zmp_initial, 2)
    position = np.asarray(com_position, dtype=float)[..., :2]
    velocity = np.asarray(com_velocity, dtype=float)[..., :2]
    shape_alpha = np.asarray(alpha, dtype=float)[..., None]
    damping = np.asarray(omega_i, dtype=float)[..., None]
    return np.asarray(
        initial * (1.0 - 1.0 / shape_alpha)
        + position / shape_alpha
        + velocity / (shape_alpha * damping)
    )


def capture_point(
    com_position: np.ndarray, com_velocity: np.ndarray, omega: float | np.ndarray
) -> np.ndarray:
    """Instantaneous capture point c + ċ/ω of the linear inverted pendulum.

    Args:
        com_position: ``(..., 2)`` or ``(..., 3)`` CoM, in m (x, y used).
        com_velocity: ``(..., 2)`` or ``(..., 3)`` CoM velocity, in m/s.
        omega: Natural frequency sqrt(g/z̄), in 1/s, > 0.

    Returns:
        ``(..., 2)`` capture point, in m.
    """
    position = np.asarray(com_position, dtype=float)[..., :2]
    velocity = np.asarray(com_velocity, dtype=float)[..., :2]
    return np.asarray(position + velocity / np.asarray(omega, dtype=float)[..., None])


def zmp_shape(s_omega: np.ndarray, omega_i: float, alpha: float) -> np.ndarray:
    """Interpolation weight f = (s ω(s) / ω_i)^(α/(1-α)) of SPEC §3.

    Args:
        s_omega: ``(...)`` values of s ω(s) = sqrt(φ(s)), in 1/s, in [0, ω_i].
        omega_i: ω_i = sqrt(φ_n), in 1/s, > 0.
        alpha: α in (0, 1]. For α = 1 the ZMP jumps to r_f at once: f is 1
            at s ω = ω_i and 0 below.

    Returns:
        ``(...)`` weights in [0, 1], 1 now (s = 1) and 0 at s = 0.
    """
    ratio = np.clip(np.asarray(s_omega, dtype=float) / omega_i, 0.0, 1.0)
    if alpha >= 1.0:
        return np.where(ratio >= 1.0, 1.0, 0.0)
    return np.asarray(ratio ** (alpha / (1.0 - alpha)))


def zmp_along_plan(
    s_omega: np.ndarray,
    omega_i: float,
    alpha: float,
    zmp_initial: np.ndarray,
    zmp_final: np.ndarray,
) -> np.ndarray:
    """Planned ZMP r(s) = r_f + (r_i - r_f) f(s ω(s)) of SPEC §3.

    Args:
        s_omega: ``(...)`` values of s ω(s) = sqrt(φ(s)), in 1/s.
        omega_i: ω_i, in 1/s, > 0.
        alpha: α in (0, 1].
        zmp_initial: ``(2,)`` r_i, in m.
        zmp_final: ``(2,)`` r_f, in m.

    Returns:
        ``(..., 2)`` ZMP along the plan, in m.
    """
    weight = zmp_shape(s_omega, omega_i, alpha)[..., None]
    final = np.asarray(zmp_final, dtype=float)
    return np.asarray(final + (np.asarray(zmp_initial, dtype=float) - final) * weight)


def steady_gait_offset(
    velocity_xy: np.ndarray,
    omega: float,
    period_s: float,
    step_width_m: float,
    heading: float,
    swing_side: int,
) -> np.ndarray:
    """Where a steady walker's foot lands relative to the DCM at touchdown, ``(2,)`` in m.

    Linear IPM with the ZMP on the stance foot for a whole step period T and
    the DCM ξ = c + ċ/ω: over a step ξ - p grows by e = exp(ω T). A periodic
    gait of step length L = |v| T and alternating step width w keeps
    ξ - p = L/(e - 1) forward and w/(e + 1) toward the next foot at every
    touchdown, so the landing foot sits L/(e - 1) behind ξ along the walk and
    w/(e + 1) outward of it (docs/method.md derives it). Capturing (landing
    on ξ) is the limit of a walker about to stop.

    Args:
        velocity_xy: ``(2,)`` horizontal CoM velocity, in m/s (its direction is the walk's).
        omega: ω = sqrt(g / z̄), in 1/s, > 0.
        period_s: Step period T, in s, > 0.
        step_width_m: Lateral distance between the feet w, in m.
        heading: Waist heading (yaw), in rad: the lateral axis is its left.
        swing_side: ``+1`` when the landing foot is the left one, ``-1`` the right one.

    Returns:
        The landing's offset from ξ; zeros when the walker does not move.
    """
    speed = math.hypot(float(velocity_xy[0]), float(velocity_xy[1]))
    if speed == 0.0:
        return np.zeros(2)
    growth = math.exp(omega * period_s)
    forward = np.array([velocity_xy[0], velocity_xy[1]], dtype=float) / speed
    left = np.array([-math.sin(heading), math.cos(heading)])
    offset: np.ndarray = (
        -speed * period_s / (growth - 1.0) * forward
        + swing_side * step_width_m / (growth + 1.0) * left
    )
    return offset


def pendulum_ahead(
    com_xy: np.ndarray, velocity_xy: np.ndarray, zmp_xy: np.ndarray, omega: float, dt: float
) -> tuple[np.ndarray, np.ndarray]:
    """Horizontal CoM state ``dt`` ahead on the linear IPM with the ZMP held at ``zmp_xy``.

    c̈ = ω² (c − r): c(dt) − r = (c − r) cosh(ω dt) + ċ/ω sinh(ω dt) and
    ċ(dt) = (c − r) ω sinh(ω dt) + ċ cosh(ω dt). The DCM ξ = c + ċ/ω then
    moves as r + (ξ − r) exp(ω dt).

    Args:
        com_xy: ``(2,)`` CoM, in m.
        velocity_xy: ``(2,)`` CoM velocity, in m/s.
        zmp_xy: ``(2,)`` the ZMP held over ``dt``, in m.
        omega: ω = sqrt(g / z̄), in 1/s.
        dt: Time ahead, in s (>= 0).

    Returns:
        ``(position, velocity)``, ``(2,)`` each, in m and m/s.
    """
    relative = np.asarray(com_xy, dtype=float) - zmp_xy
    velocity = np.asarray(velocity_xy, dtype=float)
    cosh, sinh = math.cosh(omega * dt), math.sinh(omega * dt)
    position = zmp_xy + relative * cosh + velocity * (sinh / omega)
    return position, relative * (omega * sinh) + velocity * cosh

