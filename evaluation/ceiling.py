"""The highest contact stability any foot placement could reach with a given step timing.

Contact stability (SPEC §7) depends on *when* each foot is in contact and on
*where* its sole is. For a fixed contact timeline this module bounds it from
above over every placement: each stance (one foot's maximal run of contact
ticks) may put its rigid sole anywhere, at any yaw, independently of every
other stance, and every double-support tick counts as covered (two soles can
always be spread to span the ZMP; that is what makes the figure an upper
bound rather than an estimate). Only single-support ticks are left to the
one sole in contact, and how many of a stance's single-support ZMP samples
one sole can cover is bounded from above by a search over yaw and a cell
grid whose slack only ever over-counts (``sole_coverage_ceiling``).

So if the ceiling of a run's timeline is below a target, no controller that
steps at those times can meet the target, wherever it puts the feet: what is
missing is timing (more double support), not placement.

Pure numpy; world frame, m, rad; foot index 0 left, 1 right.
"""

from __future__ import annotations

import math

import numpy as np

from footfall.evaluation.reference import valid_mask

YAW_STEP_RAD = math.radians(3.0)
"""Spacing of the sole yaws searched, rad (rectangles repeat every pi)."""
CELL_M = 0.005
"""Side of the grid cells the ZMP samples are counted in, m."""
_DENSE_CELLS = 1 << 20
"""Largest grid counted in one summed-area table (8 MiB)."""


def runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """Maximal runs of True in a boolean array, as ``(start, stop)`` pairs, stop exclusive."""
    values = np.asarray(mask, dtype=bool)
    if values.size == 0:
        return []
    edges = np.diff(np.concatenate(([0], values.astype(np.int8), [0])))
    return list(zip(np.flatnonzero(edges == 1).tolist(), np.flatnonzero(edges == -1).tolist(),
                    strict=True))


def stances(contact: np.ndarray) -> list[tuple[int, int, int]]:
    """Every stance of a contact timeline.

    Args:
        contact: ``(T, 2)`` contact flags per tick, left then right.

    Returns:
        ``(foot, start, stop)`` for each maximal run of contact ticks of one
        foot, ticks ``start`` to ``stop - 1``, by foot then time.
    """
    flags = np.asarray(contact, dtype=bool)
    if flags.ndim != 2 or flags.shape[1] != 2:
        raise ValueError(f"contact: expected shape (T, 2), got {flags.shape}")
    return [(foot, start, stop) for foot in (0, 1) for start, stop in runs(flags[:, foot])]


def sole_coverage_ceiling(
    points: np.ndarray,
    sole_length_m: float,
    sole_width_m: float,
    yaw_step_rad: float = YAW_STEP_RAD,
    cell_m: float = CELL_M,
) -> int:
    """An upper bound on how many of ``points`` one sole can cover at once.

    The sole is a ``sole_length_m`` x ``sole_width_m`` rectangle at any
    position and yaw. For each searched yaw the points are binned in cells of
    ``cell_m`` in the sole's frame and every window of cells that can hold a
    sole, enlarged by the largest corner motion between two searched yaws
    (half diagonal x half the yaw step), is counted with a summed-area table.
    Any sole pose lies inside one such window, so the count never falls
    below the true maximum; it exceeds it by at most the points within about
    ``cell_m`` plus the yaw margin of the sole's edges.

    Args:
        points: ``(n, 2)`` points, m (non-finite rows are never covered).
        sole_length_m: Sole length, m.
        sole_width_m: Sole width, m.
        yaw_step_rad: Spacing of the yaws searched, rad.
        cell_m: Cell side, m.

    Returns:
        The bound, an integer in ``0 .. n``.
    """
    if sole_length_m <= 0.0 or sole_width_m <= 0.0:
        raise ValueError(
            f"sole: expected a positive length and width, got {sole_length_m} x {sole_width_m}"
        )
    if not 0.0 < yaw_step_rad <= math.pi or cell_m <= 0.0:
        raise ValueError(
            f"search: expected 0 < yaw_step_rad <= pi and cell_m > 0, got {yaw_step_rad}, {cell_m}"
        )
    samples = np.asarray(points, dtype=float).reshape(-1, 2)
    samples = samples[np.all(np.isfinite(samples), axis=1)]
    if len(samples) <= 1:
        return len(samples)
    margin = 0.5 * math.hypot(sole_length_m, sole_width_m) * 0.5 * yaw_step_rad
    cells_long = math.ceil((sole_length_m + 2.0 * margin) / cell_m) + 1
    cells_wide = math.ceil((sole_width_m + 2.0 * margin) / cell_m) + 1
    best = 0
    for yaw in np.arange(0.0, math.pi, yaw_step_rad):
        cosine, sine = math.cos(yaw), math.sin(yaw)
        along = samples[:, 0] * cosine + samples[:, 1] * sine
        across = samples[:, 1] * cosine - samples[:, 0] * sine
        rows = np.floor((along - along.min()) / cell_m).astype(np.int64)
        columns = np.floor((across - across.min()) / cell_m).astype(np.int64)
        best = max(best, _most_in_window(rows, columns, cells_long, cells_wide))
        if best == len(samples):
            break
    return best


def _most_in_window(rows: np.ndarray, columns: np.ndarray, long: int, wide: int) -> int:
    """Most points, given by non-negative cell indices, in any ``long`` x ``wide`` window of cells.

    One summed-area table over the points' extent when it is small; otherwise
    (a ZMP far off, where the vertical acceleration nears -g) one per block of
    the window's size that holds a point, over the 3 x 3 blocks around it: a
    window holding a point of a block lies within those, so its count is
    exact there, and the memory stays bounded whatever the spread.
    """
    if (int(rows.max()) + 1 + long) * (int(columns.max()) + 1 + wide) <= _DENSE_CELLS:
        return _dense_most_in_window(rows, columns, long, wide)
    block_rows, block_columns = rows // long, columns // wide
    best = 0
    for block_row, block_column in set(zip(block_rows.tolist(), block_columns.tolist(),
                                           strict=True)):
        near = (np.abs(block_rows - block_row) <= 1) & (np.abs(block_columns - block_column) <= 1)
        best = max(best, _dense_most_in_window(
            rows[near] - (block_row - 1) * long, columns[near] - (block_column - 1) * wide,
            long, wide,
        ))
    return best


def _dense_most_in_window(rows: np.ndarray, columns: np.ndarray, long: int, wide: int) -> int:
    shape = (int(rows.max()) + 1 + long, int(columns.max()) + 1 + wide)
    counts = np.zeros(shape, dtype=np.int64)
    np.add.at(counts, (rows + long, columns + wide), 1)
    table = counts.cumsum(axis=0).cumsum(axis=1)
    windows = (
        table[long:, wide:] - table[:-long, wide:] - table[long:, :-wide] + table[:-long, :-wide]
    )
    return int(windows.max())


def contact_stability_ceiling(
    zmp: np.ndarray,
    contact: np.ndarray,
    sole_length_m: float,
    sole_width_m: float,
    valid: np.ndarray | None = None,
) -> float:
    """Upper bound on the contact stability of any placement with this timeline.

    Args:
        zmp: ``(T, 2)`` ZMP per tick, m (NaN is never covered).
        contact: ``(T, 2)`` contact flags per tick, left then right.
        sole_length_m: Sole length, m.
        sole_width_m: Sole width, m.
        valid: ``(T,)`` which ticks count, as in
            ``footfall.evaluation.reference.contact_stability`` (all when ``None``).

    Returns:
        A fraction in [0, 1] of the valid ticks (NaN when none is valid):
        every double-support tick, plus for each stance the most of its
        single-support ZMP samples one sole could cover
        (``sole_coverage_ceiling``). Ticks with no foot in contact are never
        covered.
    """
    points = np.asarray(zmp, dtype=float)
    flags = np.asarray(contact, dtype=bool)
    count = len(points)
    if points.shape != (count, 2) or flags.shape != (count, 2):
        raise ValueError(
            f"zmp, contact: expected shapes (T, 2) and (T, 2), got {points.shape}, {flags.shape}"
        )
    mask = valid_mask(valid, count)
    total = int(mask.sum())
    if total == 0:
        return math.nan
    in_contact = flags.sum(axis=1)
    covered = int(np.count_nonzero(mask & (in_contact == 2)))
    single = mask & (in_contact == 1)
    for _, start, stop in stances(flags):
        ticks = np.arange(start, stop)[single[start:stop]]
        if len(ticks):
            covered += sole_coverage_ceiling(points[ticks], sole_length_m, sole_width_m)
    return covered / total
