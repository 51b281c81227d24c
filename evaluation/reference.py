"""SPEC §7's fixed reference yardstick: reference c̈, reference ZMP, contact stability.

So that every method and every version is measured the same way, the
reported contact stability does not use the controller's own (causal)
filter but this fixed, offline estimator of the CoM acceleration:

1. the tracked waist is resampled to ``REFERENCE_RATE_HZ`` (100 Hz) by linear
   interpolation (NaN samples are interpolated over);
2. low-passed by a zero-phase 2nd-order Butterworth at ``CUTOFF_HZ`` (6 Hz,
   the usual cut-off for gait kinematics; ``scipy.signal.butter`` +
   ``filtfilt``, odd padding);
3. differentiated twice by central differences,
   ``c̈_k = (c_k+1 - 2 c_k + c_k-1) / dt²`` (the end samples copy their
   neighbours);
4. interpolated back to the input times.

The ZMP then follows from SPEC §1 (``footfall.solver.zmp.measured_zmp``), and the
contact stability is the fraction of ticks whose ZMP is strictly inside the
support polygon of the feet in contact (``footfall.solver.polygons.contains``).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import scipy.signal

from footfall.solver.polygons import GEOMETRY_TOLERANCE, contains
from footfall.solver.zmp import measured_zmp

REFERENCE_RATE_HZ = 100.0
"""Rate the waist is resampled to before filtering, in Hz."""
CUTOFF_HZ = 6.0
"""Cut-off of the zero-phase Butterworth low-pass, in Hz."""
ORDER = 2
"""Order of the Butterworth low-pass (applied forwards and backwards)."""

_BUTTER_BA = scipy.signal.butter(ORDER, CUTOFF_HZ, btype="low", fs=REFERENCE_RATE_HZ, output="ba")


def _validate(times: np.ndarray, waist_positions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    times = np.asarray(times, dtype=float)
    positions = np.asarray(waist_positions, dtype=float)
    if times.ndim != 1 or len(times) < 1:
        raise ValueError(f"times: expected a non-empty (T,) array, got shape {times.shape}")
    if positions.shape != (len(times), 3):
        raise ValueError(
            f"waist_positions: expected shape ({len(times)}, 3), got {positions.shape}"
        )
    if not np.isfinite(times).all() or (np.diff(times) <= 0).any():
        raise ValueError("times: expected finite, strictly increasing times")
    return times, positions


def reference_com_acceleration(times: np.ndarray, waist_positions: np.ndarray) -> np.ndarray:
    """Reference CoM acceleration of a tracked waist (see the module docstring).

    Args:
        times: ``(T,)`` strictly increasing sample times, in s (any rate).
        waist_positions: ``(T, 3)`` tracked waist, world frame, in m; NaN
            rows are interpolated over.

    Returns:
        ``(T, 3)`` c̈ at ``times``, in m/s² (zeros for fewer than 3 samples
        on the 100 Hz grid; NaN if no waist sample is finite).

    Raises:
        ValueError: On mismatched shapes or times that are not strictly increasing.
    """
    times, positions = _validate(times, waist_positions)
    finite = np.isfinite(positions).all(axis=1)
    if not finite.any():
        return np.full_like(positions, np.nan)
    count = int(np.floor((times[-1] - times[0]) * REFERENCE_RATE_HZ + 1e-6)) + 1
    if count < 3:
        return np.zeros_like(positions)
    grid = times[0] + np.arange(count) / REFERENCE_RATE_HZ
    resampled = np.stack(
        [np.interp(grid, times[finite], positions[finite, axis]) for axis in range(3)], axis=1
    )
    b, a = _BUTTER_BA
    padlen = min(3 * max(len(a), len(b)), count - 1)
    filtered = scipy.signal.filtfilt(b, a, resampled, axis=0, padlen=padlen)
    dt = 1.0 / REFERENCE_RATE_HZ
    acceleration = np.empty_like(filtered)
    acceleration[1:-1] = (filtered[2:] - 2.0 * filtered[1:-1] + filtered[:-2]) / (dt * dt)
    acceleration[0] = acceleration[1]
    acceleration[-1] = acceleration[-2]
    return np.stack([np.interp(times, grid, acceleration[:, axis]) for axis in range(3)], axis=1)


def reference_zmp(
    times: np.ndarray, waist_positions: np.ndarray, ground_z: float | np.ndarray, g: float = 9.81
) -> np.ndarray:
    """Measured ZMP (SPEC §1) of the waist with the reference c̈.

    Args:
        times: ``(T,)`` sample times, in s.
        waist_positions: ``(T, 3)`` tracked waist, in m.
        ground_z: Contact plane height, in m (scalar or ``(T,)``).
        g: Gravity, in m/s².

    Returns:
        ``(T, 2)`` ZMP, in m (NaN where there is no physical ZMP).
    """
    acceleration = reference_com_acceleration(times, waist_positions)
    return measured_zmp(np.asarray(waist_positions, dtype=float), acceleration, ground_z, g)


def contact_stability(
    zmp: np.ndarray,
    support_polygons: Sequence[np.ndarray],
    valid: np.ndarray | None = None,
) -> float:
    """Fraction of ticks whose ZMP lies strictly inside the support polygon.

    Args:
        zmp: ``(T, 2)`` ZMP per tick, in m (NaN counts as outside).
        support_polygons: ``T`` arrays ``(K, 2)``, the convex
            counter-clockwise support polygon of the feet in contact at each
            tick, in m; an empty array (or fewer than 3 vertices, or zero
            area) is no contact area, so outside.
        valid: ``(T,)`` which ticks count (e.g. not flagged bad), all when
            ``None``.

    Returns:
        The fraction in [0, 1] over the valid ticks; NaN when none is valid.

    Raises:
        ValueError: On mismatched lengths or shapes, or a polygon with area
            that is clockwise, not convex or not finite (it used to count as
            "outside" silently).
    """
    points = np.asarray(zmp, dtype=float)
    if points.ndim != 2 or points.shape[1] != 2:
        raise ValueError(f"zmp: expected shape (T, 2), got {points.shape}")
    count = len(points)
    if len(support_polygons) != count:
        raise ValueError(
            f"support_polygons: expected {count} polygons (one per tick), got "
            f"{len(support_polygons)}"
        )
    mask = valid_mask(valid, count)
    total = int(mask.sum())
    if total == 0:
        return float("nan")
    inside = 0
    for index in np.flatnonzero(mask).tolist():
        polygon = np.asarray(support_polygons[index], dtype=np.float64)
        if polygon.size == 0:
            continue
        if polygon.ndim != 2 or polygon.shape[1] != 2:
            raise ValueError(
                f"support_polygons[{index}]: expected shape (K, 2), got {polygon.shape}"
            )
        if len(polygon) < 3 or _degenerate(polygon):
            continue
        try:
            inside += bool(contains(polygon, points[index]))
        except ValueError as error:  # clockwise, not convex, not finite: a caller's bug
            raise ValueError(f"support_polygons[{index}]: {error}") from None
    return inside / total


def valid_mask(valid: np.ndarray | None, count: int) -> np.ndarray:
    """The ``(count,)`` mask of ticks that count: all when ``valid`` is None.

    Raises:
        ValueError: ``valid`` of another shape.
    """
    mask = np.ones(count, dtype=bool) if valid is None else np.asarray(valid, dtype=bool)
    if mask.shape != (count,):
        raise ValueError(f"valid: expected shape ({count},), got {mask.shape}")
    return mask


def _degenerate(polygon: np.ndarray) -> bool:
    """Whether a ``(K, 2)`` polygon has no area (collinear or coincident soles)."""
    following = np.roll(polygon, -1, axis=0)
    area = 0.5 * float((polygon[:, 0] * following[:, 1] - following[:, 0] * polygon[:, 1]).sum())
    with np.errstate(invalid="ignore"):
        scale = float(np.ptp(polygon, axis=0).max())
    return bool(abs(area) <= GEOMETRY_TOLERANCE * scale * scale)
