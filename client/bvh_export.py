"""Export a run of avatar poses as a BVH motion file (Biovision Hierarchy).

One hierarchy: the segments of the ``Skeleton`` as joints (the root joint is
the pelvis), each leaf segment closed by an ``End Site`` at its distal end.
Declared conventions of the written file:

* unit: centimetres by default (``unit="m"`` writes metres);
* axes: Y up, the avatar's rest facing +Z, its left +X
  (``(x, y, z)_bvh = (y, z, x)_world``: a proper rotation of the Z-up world);
* channels: the root ``Xposition Yposition Zposition Zrotation Xrotation
  Yrotation``, every other joint ``Zrotation Xrotation Yrotation``, Euler angles
  in degrees, applied in the listed order to the joint's local frame
  (``R_local = Rz Rx Ry``);
* rest pose: all rotations zero is the skeleton's T-pose, so a joint's
  ``OFFSET`` is its position in the parent's frame;
* ``Frame Time``: the run's tick period.

Joint offsets are taken from the poses themselves (the child origin in the
parent frame, constant in a rigid tree), so any pose source with segment
positions and orientations works: ``footfall.client.body.BodyPose``,
``footfall.state.AvatarState``, or arrays.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from footfall.client.body.rotations import euler_from_matrix, matrix_from_quaternion
from footfall.state import Skeleton

UNITS: dict[str, float] = {"cm": 100.0, "m": 1.0}
"""Declared length units and their scale from metres."""

WORLD_TO_BVH = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])
"""``v_bvh = WORLD_TO_BVH @ v_world``: Z-up world (x forward) to Y-up BVH (z forward)."""

ROOT_CHANNELS = ("Xposition", "Yposition", "Zposition", "Zrotation", "Xrotation", "Yrotation")
JOINT_CHANNELS = ("Zrotation", "Xrotation", "Yrotation")
_EULER_AXES = (2, 0, 1)  # Z, X, Y


def _pose_arrays(
    poses: Sequence[Any] | tuple[np.ndarray, np.ndarray], n_segments: int
) -> tuple[np.ndarray, np.ndarray]:
    """``(T, S, 3)`` positions and ``(T, S, 3, 3)`` rotations from poses or arrays."""
    if isinstance(poses, tuple) and len(poses) == 2 and isinstance(poses[0], np.ndarray):
        positions = np.asarray(poses[0], dtype=float)
        quaternions = np.asarray(poses[1], dtype=float)
    else:
        items: list[Any] = list(poses)
        if len(items) == 0:
            raise ValueError("poses: expected at least one pose, got none")
        try:
            positions = np.stack([np.asarray(p.segment_positions, dtype=float) for p in items])
            quaternions = np.stack([np.asarray(p.segment_orientations, dtype=float) for p in items])
        except AttributeError as error:
            raise ValueError(
                "poses: expected objects with segment_positions and segment_orientations "
                f"(BodyPose, AvatarState) or a (positions, orientations) tuple: {error}"
            ) from None
    if positions.ndim != 3 or positions.shape[1:] != (n_segments, 3):
        raise ValueError(
            f"poses: expected segment positions of shape (T, {n_segments}, 3), "
            f"got {positions.shape}"
        )
    if quaternions.shape != (*positions.shape[:2], 4):
        raise ValueError(
            f"poses: expected segment orientations of shape {(*positions.shape[:2], 4)}, "
            f"got {quaternions.shape}"
        )
    if len(positions) == 0:
        raise ValueError("poses: expected at least one pose, got none")
    if not (np.isfinite(positions).all() and np.isfinite(quaternions).all()):
        raise ValueError("poses: expected finite segment positions and orientations")
    return positions, matrix_from_quaternion(quaternions)


def bvh_channels(
    skeleton: Skeleton, positions: np.ndarray, rotations: np.ndarray, unit: str = "cm"
) -> tuple[np.ndarray, np.ndarray]:
    """Joint offsets and motion channels of a run, in the declared BVH conventions.

    Args:
        skeleton: The avatar's skeleton (parents must precede children).
        positions: ``(T, S, 3)`` world segment origins, m.
        rotations: ``(T, S, 3, 3)`` world segment rotations.
        unit: ``"cm"`` or ``"m"``.

    Returns:
        ``(offsets (S, 3), motion (T, 3 + 3 S))``: offsets in the unit and BVH
        axes; per frame the root position then each joint's Z, X, Y Euler angles
        in degrees, joints in skeleton order.
    """
    if unit not in UNITS:
        raise ValueError(f"unit: expected one of {tuple(UNITS)}, got {unit!r}")
    scale = UNITS[unit]
    parents = np.asarray(skeleton.parents)
    n = len(parents)
    to_bvh = WORLD_TO_BVH
    offsets = np.zeros((n, 3))
    local = np.empty_like(rotations)
    for k in range(n):
        parent = parents[k]
        if parent < 0:
            local[:, k] = to_bvh @ rotations[:, k] @ to_bvh.T
            continue
        parent_rotation = rotations[:, parent]
        relative = np.einsum("tji,tj->ti", parent_rotation, positions[:, k] - positions[:, parent])
        offsets[k] = to_bvh @ np.median(relative, axis=0) * scale
        local[:, k] = to_bvh @ (np.swapaxes(parent_rotation, 1, 2) @ rotations[:, k]) @ to_bvh.T
    angles = np.degrees(euler_from_matrix(local, _EULER_AXES))  # (T, S, 3) as Z, X, Y
    root = int(np.flatnonzero(parents < 0)[0])
    root_position = (positions[:, root] @ to_bvh.T) * scale
    motion = np.concatenate([root_position, angles.reshape(len(positions), -1)], axis=1)
    return offsets, motion


def write_bvh(
    path: str | Path,
    skeleton: Skeleton,
    poses: Sequence[Any] | tuple[np.ndarray, np.ndarray],
    frame_time_s: float,
    unit: str = "cm",
) -> Path:
    """Write a run as one BVH file.

    Args:
        path: Output file.
        skeleton: The avatar's skeleton.
        poses: One pose per frame with ``segment_positions`` ``(S, 3)`` and
            ``segment_orientations`` ``(S, 4)`` (``BodyPose``, ``AvatarState``), or
            a tuple of arrays ``(positions (T, S, 3), orientations (T, S, 4))``.
        frame_time_s: Time between frames, s (written as ``Frame Time``).
        unit: Declared length unit, ``"cm"`` (default) or ``"m"``.

    Returns:
        The path written.

    Raises:
        ValueError: On an empty run, mismatched shapes, non-finite values or a bad
            frame time or unit.
    """
    if not np.isfinite(frame_time_s) or frame_time_s <= 0.0:
        raise ValueError(f"frame_time_s: expected a finite time > 0 s, got {frame_time_s!r}")
    n = len(skeleton.segment_names)
    positions, rotations = _pose_arrays(poses, n)
    offsets, motion = bvh_channels(skeleton, positions, rotations, unit)
    parents = list(skeleton.parents)
    children: dict[int, list[int]] = {k: [] for k in range(n)}
    for k, parent in enumerate(parents):
        if parent >= 0:
            children[parent].append(k)
    scale = UNITS[unit]
    lines = ["HIERARCHY"]

    def joint(k: int, depth: int) -> None:
        pad = "  " * depth
        keyword = "ROOT" if parents[k] < 0 else "JOINT"
        lines.append(f"{pad}{keyword} {skeleton.segment_names[k]}")
        lines.append(f"{pad}{{")
        x, y, z = offsets[k]
        lines.append(f"{pad}  OFFSET {x:.6f} {y:.6f} {z:.6f}")
        channels = ROOT_CHANNELS if parents[k] < 0 else JOINT_CHANNELS
        lines.append(f"{pad}  CHANNELS {len(channels)} {' '.join(channels)}")
        for child in children[k]:
            joint(child, depth + 1)
        if not children[k]:
            end = WORLD_TO_BVH @ np.asarray(skeleton.distal_offsets[k], dtype=float) * scale
            lines.append(f"{pad}  End Site")
            lines.append(f"{pad}  {{")
            lines.append(f"{pad}    OFFSET {end[0]:.6f} {end[1]:.6f} {end[2]:.6f}")
            lines.append(f"{pad}  }}")
        lines.append(f"{pad}}}")

    roots = [k for k, parent in enumerate(parents) if parent < 0]
    if len(roots) != 1:
        raise ValueError(f"skeleton: expected exactly one root segment, got {len(roots)}")
    joint(roots[0], 0)
    # Channel order in MOTION follows the depth-first order of the hierarchy.
    order: list[int] = []

    def visit(k: int) -> None:
        order.append(k)
        for child in children[k]:
            visit(child)

    visit(roots[0])
    columns = [0, 1, 2]
    for k in order:
        columns.extend(3 + 3 * k + np.arange(3))
    frames = motion[:, columns]
    lines.append("MOTION")
    lines.append(f"Frames: {len(frames)}")
    lines.append(f"Frame Time: {frame_time_s:.8f}")
    lines.extend(" ".join(f"{value:.6f}" for value in row) for row in frames)
    out = Path(path)
    out.write_text("\n".join(lines) + "\n")
    return out
