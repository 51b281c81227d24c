"""C3D marker input (footfall.client.sources.c3d), on files the test writes with ezc3d."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from footfall.client.sources import load_recording, open_source
from footfall.client.sources.c3d import read_c3d_markers, read_c3d_tracking, write_c3d_markers
from footfall.client.sources.rotations import yaw_from_quaternion
from footfall.client.tracking import HEAD, LEFT_HAND, PELVIS, RIGHT_HAND, FrameFlag

# Plug-in Gait markers: body-frame offsets (x forward, y left, z up) from a segment origin, in m.
PELVIS_MARKERS = {
    "LASI": (0.10, 0.12, 0.0),
    "RASI": (0.10, -0.12, 0.0),
    "LPSI": (-0.08, 0.05, 0.0),
    "RPSI": (-0.08, -0.05, 0.0),
}
HEAD_MARKERS = {
    "LFHD": (0.08, 0.07, 0.0),
    "RFHD": (0.08, -0.07, 0.0),
    "LBHD": (-0.08, 0.07, 0.0),
    "RBHD": (-0.08, -0.07, 0.0),
}


def _markers(count: int, rate: float) -> tuple[list[str], np.ndarray, np.ndarray, np.ndarray]:
    """Labels, (F, M, 3) points in mm, pelvis centre (F, 3) in m and yaw (F,)."""
    times = np.arange(count) / rate
    yaw = 0.5 * times
    centre = np.stack((np.cos(times), np.sin(times), np.full_like(times, 1.0)), axis=1)
    c, s = np.cos(yaw), np.sin(yaw)

    def place(origin: np.ndarray, offset: tuple[float, float, float]) -> np.ndarray:
        x, y, z = offset
        return origin + np.stack((c * x - s * y, s * x + c * y, np.full_like(c, z)), axis=1)

    labels: list[str] = []
    columns: list[np.ndarray] = []
    head = centre + [0.0, 0.0, 0.7]
    for name, offset in PELVIS_MARKERS.items():
        labels.append(name)
        columns.append(place(centre, offset))
    for name, offset in HEAD_MARKERS.items():
        labels.append(name)
        columns.append(place(head, offset))
    for name, offset in {
        "LWRA": (0.0, 0.25, -0.1),
        "LWRB": (0.0, 0.21, -0.1),
        "RWRA": (0.0, -0.25, -0.1),
        "RWRB": (0.0, -0.21, -0.1),
        "LANK": (0.0, 0.1, -0.92),
        "RANK": (0.0, -0.1, -0.92),
        "LTOE": (0.15, 0.1, -0.98),
        "RTOE": (0.15, -0.1, -0.98),
        "C7": (-0.05, 0.0, 0.5),
    }.items():
        labels.append(name)
        columns.append(place(centre, offset))
    labels = [f"Anna:{label}" for label in labels]
    points = 1000.0 * np.stack(columns, axis=1)
    return labels, points, centre, yaw


def test_write_read_round_trip(tmp_path: Path) -> None:
    labels, points, _, _ = _markers(10, 100.0)
    path = tmp_path / "trial.c3d"
    write_c3d_markers(path, labels, points, 100.0)
    read_labels, read_points, rate, units = read_c3d_markers(path)
    assert read_labels == labels and rate == 100.0 and units == "mm"
    np.testing.assert_allclose(read_points, points, atol=1e-3)


def test_parts_are_marker_centroids_and_frames(tmp_path: Path) -> None:
    labels, points, centre, yaw = _markers(120, 120.0)
    path = tmp_path / "trial.c3d"
    write_c3d_markers(path, labels, points, 120.0)
    raw = read_c3d_tracking(path)
    expected_pelvis = np.mean(points[:, :4], axis=1) / 1000.0
    np.testing.assert_allclose(raw.positions[:, PELVIS], expected_pelvis, atol=1e-6)
    np.testing.assert_allclose(raw.positions[:, HEAD, 2], centre[:, 2] + 0.7, atol=1e-6)
    np.testing.assert_allclose(
        raw.positions[:, LEFT_HAND], np.mean(points[:, 8:10], axis=1) / 1000.0, atol=1e-6
    )
    np.testing.assert_allclose(yaw_from_quaternion(raw.orientations[:, PELVIS]), yaw, atol=1e-5)
    np.testing.assert_allclose(yaw_from_quaternion(raw.orientations[:, HEAD]), yaw, atol=1e-5)
    assert np.isnan(raw.orientations[:, RIGHT_HAND]).all()
    assert raw.truth is not None
    np.testing.assert_allclose(raw.truth[:, 0, 2], 0.08, atol=1e-6)  # left ankle, kept height
    floored = read_c3d_tracking(path, options={"floor": "feet"})
    assert floored.truth is not None
    np.testing.assert_allclose(np.nanmin(floored.truth[..., 2]), 0.0, atol=1e-9)


def test_untracked_marker_is_repaired_through_open_source(tmp_path: Path) -> None:
    labels, points, _, _ = _markers(60, 60.0)
    points[20:23, 0] = np.nan  # LASI lost for 3 frames
    path = tmp_path / "gap.c3d"
    write_c3d_markers(path, labels, points, 60.0)
    source = open_source(str(path), rate_hz=100.0)
    recording = source.recording()
    assert np.isfinite(recording.positions).all()
    assert source.stats["missing"] >= 3
    assert recording.flags is not None and (recording.flags & FrameFlag.MISSING).any()
    assert source.name == "gap"


def test_body_map_units_and_axes(tmp_path: Path) -> None:
    labels, points, _, _ = _markers(5, 50.0)
    path = tmp_path / "trial.c3d"
    write_c3d_markers(path, labels, points / 1000.0, 50.0, units="m")
    raw = read_c3d_tracking(path, body_map={"head": "C7"})
    np.testing.assert_allclose(raw.positions[:, HEAD], points[:, labels.index("Anna:C7")] / 1000.0)
    y_up = read_c3d_tracking(path, options={"up": "y"})
    z_up = read_c3d_tracking(path)
    np.testing.assert_allclose(y_up.positions[..., 2], z_up.positions[..., 1], atol=1e-9)
    recording = load_recording(f"{path}?scale=1", rate_hz=50.0)
    np.testing.assert_allclose(recording.positions[:, PELVIS], z_up.positions[:, PELVIS], atol=1e-9)


def test_errors(tmp_path: Path) -> None:
    labels, points, _, _ = _markers(5, 50.0)
    path = tmp_path / "few.c3d"
    write_c3d_markers(path, labels[:4], points[:, :4], 50.0)
    with pytest.raises(ValueError, match="no markers for head, left_hand, right_hand"):
        read_c3d_tracking(path)
    with pytest.raises(ValueError, match="C3D option: expected one of scale, up, floor, got 'x'"):
        read_c3d_tracking(path, options={"x": "1"})
    with pytest.raises(ValueError, match="no such file"):
        read_c3d_tracking(tmp_path / "absent.c3d")
    broken = tmp_path / "broken.c3d"
    broken.write_bytes(b"not a c3d file at all" * 10)
    with pytest.raises(ValueError, match="cannot read the C3D file"):
        read_c3d_tracking(broken)
