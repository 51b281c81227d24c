"""Tracking CSV files (SPEC §9, the format of ``../shared/data/mocap/``).

One header row, then one sample per line. Columns, by name (order free,
unknown columns ignored):

* ``t``: time in s, any (even irregular) sample rate;
* ``<part>_x, <part>_y, <part>_z`` in m, world frame, z up, for every part of
  ``TRACKED_PARTS`` (``head``, ``left_hand``, ``right_hand``, ``pelvis``):
  required;
* ``<part>_qw, <part>_qx, <part>_qy, <part>_qz``: optional unit quaternion,
  scalar first, part frame to world;
* ``<part>_x/_y/_z`` for ``TRUTH_PARTS`` (``left_foot``, ``right_foot``,
  ``left_toe``, ``right_toe``): optional ground truth, carried in
  ``TrackingFrame.truth`` and never an input.

An empty cell or ``nan`` means "not tracked in this sample"; the shared
repair rules (``footfall.client.sources.repair``) then hold or extrapolate the part.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from footfall.client.sources.base import RawSamples
from footfall.client.tracking import TRACKED_PARTS, TRUTH_PARTS

AXES = ("x", "y", "z")
QUATERNION_AXES = ("qw", "qx", "qy", "qz")


def _parse_cell(cell: str, path: Path, line_number: int, column: str) -> float:
    text = cell.strip()
    if not text:
        return float("nan")
    try:
        return float(text)
    except ValueError:
        raise ValueError(
            f"{path}: line {line_number}, column {column}: expected a number or an "
            f"empty cell, got {text!r}"
        ) from None


def read_tracking_csv(path: str | Path) -> RawSamples:
    """Read a tracking CSV file into raw samples.

    Args:
        path: The file.

    Returns:
        Raw samples in file order (not repaired, not resampled).

    Raises:
        ValueError: When the file is missing, has no samples, lacks a
            required column, has an incomplete quaternion group or a cell
            that is not a number.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8-sig")  # spreadsheets often start with a BOM
    except FileNotFoundError:
        raise ValueError(f"{path}: no such file") from None
    except (OSError, UnicodeDecodeError) as error:
        raise ValueError(f"{path}: cannot read the file ({error})") from None
    lines = [line for line in text.splitlines() if line.strip()]
    if not lines:
        raise ValueError(f"{path}: expected a header row, got an empty file")
    header = [name.strip() for name in lines[0].split(",")]
    index = {name: k for k, name in enumerate(header)}
    required = ["t"] + [f"{part}_{axis}" for part in TRACKED_PARTS for axis in AXES]
    missing = [name for name in required if name not in index]
    if missing:
        raise ValueError(
            f"{path}: missing column(s) {', '.join(missing)}; expected t and "
            f"<part>_x/_y/_z for {', '.join(TRACKED_PARTS)}"
        )
    for part in TRACKED_PARTS:
        present = [f"{part}_{axis}" in index for axis in QUATERNION_AXES]
        if any(present) and not all(present):
            raise ValueError(
                f"{path}: incomplete quaternion columns for {part}: expected all of "
                f"{', '.join(f'{part}_{a}' for a in QUATERNION_AXES)}"
            )
    rows = lines[1:]
    if not rows:
        raise ValueError(f"{path}: expected at least one sample after the header, got none")
    table = np.full((len(rows), len(header)), np.nan)
    wanted = sorted(
        {
            k
            for name, k in index.items()
            if name == "t"
            or any(name.startswith(f"{part}_") for part in TRACKED_PARTS + TRUTH_PARTS)
        }
    )
    for row_number, line in enumerate(rows):
        cells = line.split(",")
        if len(cells) != len(header):
            raise ValueError(
                f"{path}: line {row_number + 2}: expected {len(header)} cells, got {len(cells)}"
            )
        for k in wanted:
            table[row_number, k] = _parse_cell(cells[k], path, row_number + 2, header[k])

    def block(parts: tuple[str, ...], axes: tuple[str, ...]) -> np.ndarray:
        out = np.full((len(rows), len(parts), len(axes)), np.nan)
        for p, part in enumerate(parts):
            for a, axis in enumerate(axes):
                column = index.get(f"{part}_{axis}")
                if column is not None:
                    out[:, p, a] = table[:, column]
        return out

    has_truth = any(f"{part}_x" in index for part in TRUTH_PARTS)
    return RawSamples(
        times=table[:, index["t"]].copy(),
        positions=block(TRACKED_PARTS, AXES),
        orientations=block(TRACKED_PARTS, QUATERNION_AXES),
        truth=block(TRUTH_PARTS, AXES) if has_truth else None,
    )


def write_tracking_csv(
    path: str | Path,
    times: np.ndarray,
    positions: np.ndarray,
    orientations: np.ndarray | None = None,
    truth: np.ndarray | None = None,
) -> None:
    """Write samples in the tracking CSV format (NaN as empty cells).

    Args:
        path: Output file.
        times: ``(T,)`` in s.
        positions: ``(T, 4, 3)`` of ``TRACKED_PARTS``, in m.
        orientations: ``(T, 4, 4)`` quaternions, or ``None`` to omit them.
        truth: ``(T, 4, 3)`` of ``TRUTH_PARTS``, or ``None`` to omit them.
    """
    times = np.asarray(times, dtype=float)
    columns = [times[:, None]]
    header = ["t"]
    if times.ndim != 1:
        raise ValueError(f"times: expected shape (T,), got {times.shape}")
    groups: list[tuple[str, np.ndarray | None, tuple[str, ...], tuple[str, ...]]] = [
        ("positions", positions, TRACKED_PARTS, AXES),
        ("truth", truth, TRUTH_PARTS, AXES),
        ("orientations", orientations, TRACKED_PARTS, QUATERNION_AXES),
    ]
    for name, array, parts, axes in groups:
        if array is None:
            continue
        data = np.asarray(array, dtype=float)
        if data.shape != (len(times), len(parts), len(axes)):
            raise ValueError(
                f"{name}: expected shape {(len(times), len(parts), len(axes))}, got {data.shape}"
            )
        columns.append(data.reshape(len(times), -1))
        header += [f"{part}_{axis}" for part in parts for axis in axes]
    table = np.concatenate(columns, axis=1)
    lines = [",".join(header)]
    for row in table:
        lines.append(",".join("" if not np.isfinite(v) else f"{v:.6f}" for v in row))
    Path(path).write_text("\n".join(lines) + "\n", encoding="utf-8")
