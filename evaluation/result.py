"""Reconstruction results on disk: one ``.npz`` per run (skeleton, every tick, metrics).

``footfall reconstruct`` writes it, ``footfall viewer`` and ``footfall eval``
read it back. The file holds plain arrays only (no pickles): per-tick fields
of ``footfall.state.AvatarState`` stacked over time, the ``Skeleton`` fields,
and the metrics as a JSON string. Support polygons, which vary in vertex
count, are padded with NaN to the largest count and stored with their counts.

Frames and units as in ``footfall.state``: world frame, SI units, z up,
quaternions ``(w, x, y, z)``.
"""

from __future__ import annotations

import json
import math
import zipfile
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from footfall.state import AvatarState, FootState, SceneState, Skeleton, StepPlanState

FORMAT_VERSION = 1


@dataclass(frozen=True)
class ReconstructionResult:
    """A run read back from disk.

    Attributes:
        skeleton: The avatar's skeleton.
        states: One avatar state per tick, in order.
        metrics: The run's metrics (``footfall.evaluation.metrics.compute_metrics``), may be empty.
    """

    skeleton: Skeleton
    states: list[AvatarState]
    metrics: dict[str, float] = field(default_factory=dict)


def _stack(values: list[np.ndarray], shape: tuple[int, ...]) -> np.ndarray:
    if not values:
        return np.zeros((0, *shape))
    return np.asarray(np.stack([np.asarray(value, dtype=float) for value in values]), dtype=float)


def save_result(
    path: str | Path,
    skeleton: Skeleton,
    states: Sequence[AvatarState],
    metrics: dict[str, float] | None = None,
) -> Path:
    """Write a run to ``path`` (``.npz``, compressed).

    Args:
        path: Output file; ``.npz`` is appended by numpy when missing, so give it.
        skeleton: The avatar's skeleton.
        states: One avatar state per tick (at least one).
        metrics: Figures to store beside the states (JSON-serializable floats).

    Returns:
        The path written.

    Raises:
        ValueError: no states, or states whose array shapes differ.
    """
    if len(states) == 0:
        raise ValueError("states: expected at least one avatar state, got none")
    target = Path(path)
    segments = len(skeleton.segment_names)
    joints = len(skeleton.joint_names)
    polygon_counts = np.array([len(state.support_polygon) for state in states], dtype=np.int64)
    width = int(polygon_counts.max()) if len(polygon_counts) else 0
    polygons = np.full((len(states), width, 2), np.nan)
    for index, state in enumerate(states):
        polygons[index, : polygon_counts[index]] = state.support_polygon
    metric_keys = sorted({key for state in states for key in state.metrics})
    try:
        arrays: dict[str, np.ndarray] = {
            "format_version": np.array(FORMAT_VERSION),
            "skeleton_segment_names": np.array(skeleton.segment_names, dtype=str),
            "skeleton_parents": np.array(skeleton.parents, dtype=np.int64),
            "skeleton_distal_offsets": np.asarray(skeleton.distal_offsets, float).reshape(
                segments, 3
            ),
            "skeleton_radii": np.asarray(skeleton.radii, dtype=float).reshape(segments),
            "skeleton_lengths": np.asarray(skeleton.lengths, dtype=float).reshape(segments),
            "skeleton_masses": np.asarray(skeleton.masses, dtype=float).reshape(segments),
            "skeleton_joint_names": np.array(skeleton.joint_names, dtype=str),
            "skeleton_height_m": np.array(skeleton.height_m),
            "skeleton_mass_kg": np.array(skeleton.mass_kg),
            "skeleton_colour": np.array(skeleton.colour, dtype=float),
            "user": np.array([state.user for state in states], dtype=str),
            "session_id": np.array([state.session_id for state in states], dtype=str),
            "method": np.array([state.method for state in states], dtype=str),
            "sequence": np.array([state.sequence for state in states], dtype=np.int64),
            "tracking_time_s": np.array([state.tracking_time_s for state in states]),
            "send_time_s": np.array([state.send_time_s for state in states]),
            "root_position": _stack([s.root_position for s in states], (3,)),
            "root_orientation": _stack([s.root_orientation for s in states], (4,)),
            "joint_angles": _stack([s.joint_angles for s in states], (joints,)).reshape(
                len(states), joints
            ),
            "segment_positions": _stack([s.segment_positions for s in states], (segments, 3))
            .reshape(len(states), segments, 3),
            "segment_orientations": _stack(
                [s.segment_orientations for s in states], (segments, 4)
            ).reshape(len(states), segments, 4),
            "feet_position": _stack(
                [np.stack([f.position for f in s.feet]) for s in states], (2, 3)
            ),
            "feet_yaw": np.array([[f.yaw for f in s.feet] for s in states], dtype=float),
            "feet_contact": np.array([[f.in_contact for f in s.feet] for s in states], bool),
            "feet_roll_rad": np.array([[f.roll_rad for f in s.feet] for s in states], float),
            "com_tracked": _stack([s.com_tracked for s in states], (3,)),
            "com_body": _stack([s.com_body for s in states], (3,)),
            "zmp": _stack([s.zmp for s in states], (3,)),
            "support_polygons": polygons,
            "support_polygon_counts": polygon_counts,
            "plan_status": np.array([s.plan.status for s in states], dtype=str),
            "plan_swing_foot": np.array([s.plan.swing_foot for s in states], dtype=str),
            "plan_landing": _stack([s.plan.landing for s in states], (3,)),
            "plan_duration_s": np.array([s.plan.duration_s for s in states], dtype=float),
            "plan_alpha": np.array([s.plan.alpha for s in states], dtype=float),
            "plan_omega_i": np.array([s.plan.omega_i for s in states], dtype=float),
            "plan_region_index": np.array([s.plan.region_index for s in states], np.int64),
            "live_metric_names": np.array(metric_keys, dtype=str),
            "live_metrics": np.array(
                [[s.metrics.get(key, math.nan) for key in metric_keys] for s in states],
                dtype=float,
            ).reshape(len(states), len(metric_keys)),
            "metrics_json": np.array(json.dumps(metrics or {}, allow_nan=True)),
        }
    except ValueError as error:
        raise ValueError(
            f"states: expected the same array shapes at every tick ({error})"
        ) from error
    target.parent.mkdir(parents=True, exist_ok=True)
    with target.open("wb") as handle:
        np.savez_compressed(handle, **arrays)  # type: ignore[arg-type]
    return target


def _text(array: np.ndarray) -> tuple[str, ...]:
    return tuple(str(value) for value in array.tolist())


def load_result(path: str | Path) -> ReconstructionResult:
    """Read a run written by :func:`save_result`.

    Raises:
        ValueError: the file is missing, not an ``.npz``, or not a Footfall result
            (the message names the file and what is wrong).
    """
    source = Path(path)
    if not source.is_file():
        raise ValueError(f"result: no such file {source}")
    if not zipfile.is_zipfile(source):
        raise ValueError(f"result: {source} is not a readable .npz file (not a zip archive)")
    try:
        with np.load(source, allow_pickle=False) as data:
            if "format_version" not in data.files or "feet_position" not in data.files:
                raise ValueError(f"result: {source} is not a Footfall reconstruction result")
            arrays = {name: data[name] for name in data.files}
    except (zipfile.BadZipFile, OSError, EOFError) as error:
        raise ValueError(f"result: {source} is not a readable .npz file ({error})") from error
    version = int(arrays["format_version"])
    if version != FORMAT_VERSION:
        raise ValueError(f"result: {source} has format {version}, expected {FORMAT_VERSION}")
    skeleton = Skeleton(
        segment_names=_text(arrays["skeleton_segment_names"]),
        parents=tuple(int(value) for value in arrays["skeleton_parents"]),
        distal_offsets=arrays["skeleton_distal_offsets"],
        radii=arrays["skeleton_radii"],
        lengths=arrays["skeleton_lengths"],
        masses=arrays["skeleton_masses"],
        joint_names=_text(arrays["skeleton_joint_names"]),
        height_m=float(arrays["skeleton_height_m"]),
        mass_kg=float(arrays["skeleton_mass_kg"]),
        colour=tuple(float(value) for value in arrays["skeleton_colour"]),  # type: ignore[arg-type]
    )
    names = _text(arrays["live_metric_names"])
    states: list[AvatarState] = []
    for index in range(len(arrays["sequence"])):
        count = int(arrays["support_polygon_counts"][index])
        feet = tuple(
            FootState(
                arrays["feet_position"][index, foot].copy(),
                float(arrays["feet_yaw"][index, foot]),
                bool(arrays["feet_contact"][index, foot]),
            )
            for foot in (0, 1)
        )
        states.append(
            AvatarState(
                user=str(arrays["user"][index]),
                session_id=str(arrays["session_id"][index]),
                sequence=int(arrays["sequence"][index]),
                tracking_time_s=float(arrays["tracking_time_s"][index]),
                send_time_s=float(arrays["send_time_s"][index]),
                method=str(arrays["method"][index]),
                root_position=arrays["root_position"][index].copy(),
                root_orientation=arrays["root_orientation"][index].copy(),
                joint_angles=arrays["joint_angles"][index].copy(),
                segment_positions=arrays["segment_positions"][index].copy(),
                segment_orientations=arrays["segment_orientations"][index].copy(),
                feet=(feet[0], feet[1]),
                com_tracked=arrays["com_tracked"][index].copy(),
                com_body=arrays["com_body"][index].copy(),
                zmp=arrays["zmp"][index].copy(),
                support_polygon=arrays["support_polygons"][index, :count].copy(),
                plan=StepPlanState(
                    status=str(arrays["plan_status"][index]),
                    swing_foot=str(arrays["plan_swing_foot"][index]),
                    landing=arrays["plan_landing"][index].copy(),
                    duration_s=float(arrays["plan_duration_s"][index]),
                    alpha=float(arrays["plan_alpha"][index]),
                    omega_i=float(arrays["plan_omega_i"][index]),
                    region_index=int(arrays["plan_region_index"][index]),
                ),
                metrics={
                    name: float(arrays["live_metrics"][index, k]) for k, name in enumerate(names)
                },
            )
        )
    metrics = json.loads(str(arrays["metrics_json"]))
    return ReconstructionResult(skeleton=skeleton, states=states, metrics=metrics)


def result_scenes(path: str | Path) -> Iterator[SceneState]:
    """The run as a sequence of scenes with one avatar each (for the viewer).

    Each scene's ``server_time_s`` is the tick's ``send_time_s`` and its
    ``sequence`` the tick index.

    Raises:
        ValueError: as :func:`load_result`.
    """
    result = load_result(path)
    for index, state in enumerate(result.states):
        yield SceneState(
            server_time_s=state.send_time_s,
            sequence=index,
            avatars={state.user: state},
            skeletons={state.user: result.skeleton},
        )
