"""Tracking CSV files (footfall.client.sources.csv) and their loading through open_source."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from footfall.client.sources import load_recording, open_source
from footfall.client.sources.csv import read_tracking_csv, write_tracking_csv
from footfall.client.tracking import PELVIS, TRACKED_PARTS, FrameFlag


def _samples(count: int, rate: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    times = np.arange(count) / rate
    positions = np.zeros((count, 4, 3))
    positions[:, :, 0] = 0.5 * times[:, None]
    positions[:, :, 2] = [1.6, 1.0, 1.0, 0.9]
    orientations = np.zeros((count, 4, 4))
    orientations[..., 0] = 1.0
    truth = np.zeros((count, 4, 3))
    truth[:, :, 1] = [0.1, -0.1, 0.1, -0.1]
    return times, positions, orientations, truth


def test_round_trip_with_quaternions_and_truth(tmp_path: Path) -> None:
    times, positions, orientations, truth = _samples(12, 30.0)
    path = tmp_path / "walk.csv"
    write_tracking_csv(path, times, positions, orientations, truth)
    raw = read_tracking_csv(path)
    np.testing.assert_allclose(raw.times, times, atol=1e-6)
    np.testing.assert_allclose(raw.positions, positions, atol=1e-6)
    np.testing.assert_allclose(raw.orientations, orientations, atol=1e-6)
    assert raw.truth is not None
    np.testing.assert_allclose(raw.truth, truth, atol=1e-6)


def test_positions_only_file_has_nan_orientations_and_no_truth(tmp_path: Path) -> None:
    times, positions, _, _ = _samples(5, 100.0)
    path = tmp_path / "plain.csv"
    write_tracking_csv(path, times, positions)
    raw = read_tracking_csv(path)
    assert np.isnan(raw.orientations).all()
    assert raw.truth is None
    recording = load_recording(str(path))
    assert not recording.has_truth
    assert recording.flags is not None and not recording.flags.any()


def test_columns_in_any_order_and_unknown_columns_ignored(tmp_path: Path) -> None:
    header = ["extra"] + [f"{p}_{a}" for p in reversed(TRACKED_PARTS) for a in "zyx"] + ["t"]
    rows = []
    for k in range(3):
        values = {f"{p}_{a}": 0.0 for p in TRACKED_PARTS for a in "xyz"}
        values["pelvis_x"] = float(k)
        rows.append(["7"] + [str(values[name]) for name in header[1:-1]] + [str(k / 10)])
    path = tmp_path / "order.csv"
    path.write_text("\n".join([",".join(header)] + [",".join(r) for r in rows]) + "\n")
    raw = read_tracking_csv(path)
    np.testing.assert_array_equal(raw.positions[:, PELVIS, 0], [0.0, 1.0, 2.0])
    np.testing.assert_array_equal(raw.times, [0.0, 0.1, 0.2])


def test_empty_cells_and_nan_are_not_tracked_and_repaired(tmp_path: Path) -> None:
    times, positions, orientations, _ = _samples(30, 100.0)
    path = tmp_path / "gaps.csv"
    write_tracking_csv(path, times, positions, orientations)
    lines = path.read_text().splitlines()
    cells = lines[11].split(",")
    cells[10:13] = ["", "", ""]  # pelvis of sample 10 empty
    lines[11] = ",".join(cells)
    cells = lines[12].split(",")
    cells[1] = "NaN"  # head_x of sample 11
    lines[12] = ",".join(cells)
    path.write_text("\n".join(lines) + "\n")
    raw = read_tracking_csv(path)
    assert np.isnan(raw.positions[10, PELVIS]).all() and np.isnan(raw.positions[11, 0, 0])
    source = open_source(str(path))
    frames = list(source.frames())
    assert frames[10].flags & FrameFlag.MISSING and frames[11].flags & FrameFlag.MISSING
    assert np.isfinite(frames[10].positions).all()
    assert source.stats["missing"] == 2 and source.stats["bad_frames"] == 2


def test_any_rate_is_resampled_to_the_tick(tmp_path: Path) -> None:
    times, positions, _, truth = _samples(31, 30.0)
    path = tmp_path / "slow.csv"
    write_tracking_csv(path, times, positions, truth=truth)
    recording = load_recording(str(path), rate_hz=100.0)
    assert len(recording.times) == 101
    np.testing.assert_allclose(recording.positions[:, PELVIS, 0], 0.5 * recording.times, atol=1e-5)
    np.testing.assert_allclose(recording.truth[:, 0, 1], 0.1, atol=1e-6)
    assert recording.has_truth


@pytest.mark.parametrize(
    ("content", "message"),
    [
        ("", "expected a header row, got an empty file"),
        ("t,head_x\n0,1\n", "missing column(s) head_y, head_z, left_hand_x"),
        (
            "t," + ",".join(f"{p}_{a}" for p in TRACKED_PARTS for a in "xyz") + ",head_qw\n",
            "incomplete quaternion columns for head",
        ),
        (
            "t," + ",".join(f"{p}_{a}" for p in TRACKED_PARTS for a in "xyz") + "\n",
            "expected at least one sample after the header, got none",
        ),
        (
            "t," + ",".join(f"{p}_{a}" for p in TRACKED_PARTS for a in "xyz") + "\n0,1\n",
            "line 2: expected 13 cells, got 2",
        ),
        (
            "t,"
            + ",".join(f"{p}_{a}" for p in TRACKED_PARTS for a in "xyz")
            + "\n"
            + "0,"
            + ",".join(["1"] * 11)
            + ",abc\n",
            "line 2, column pelvis_z: expected a number or an empty cell, got 'abc'",
        ),
    ],
)
def test_malformed_files_have_clear_messages(tmp_path: Path, content: str, message: str) -> None:
    path = tmp_path / "bad.csv"
    path.write_text(content)
    with pytest.raises(ValueError) as error:
        read_tracking_csv(path)
    assert str(error.value).startswith(f"{path}: ")
    assert message in str(error.value)


def test_a_header_with_a_byte_order_mark_is_read(tmp_path: Path) -> None:
    times, positions, _, _ = _samples(3, 100.0)
    plain = tmp_path / "plain.csv"
    write_tracking_csv(plain, times, positions)
    marked = tmp_path / "marked.csv"
    marked.write_bytes(b"\xef\xbb\xbf" + plain.read_bytes())  # as spreadsheets save UTF-8
    np.testing.assert_array_equal(read_tracking_csv(marked).positions, positions)


def test_writing_names_the_array_of_the_wrong_shape(tmp_path: Path) -> None:
    times, positions, orientations, _ = _samples(3, 100.0)
    path = tmp_path / "out.csv"
    with pytest.raises(ValueError, match=r"^positions: expected shape \(3, 4, 3\), got \(3, 4\)$"):
        write_tracking_csv(path, times, positions[:, :, 0])
    with pytest.raises(
        ValueError, match=r"^orientations: expected shape \(3, 4, 4\), got \(3, 4, 3\)$"
    ):
        write_tracking_csv(path, times, positions, positions)
    with pytest.raises(ValueError, match=r"^times: expected shape \(T,\), got \(3, 1\)$"):
        write_tracking_csv(path, times[:, None], positions)


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="no such file"):
        read_tracking_csv(tmp_path / "absent.csv")


def test_every_shared_clip_loads(shared_data: Path) -> None:
    clips = sorted((shared_data / "mocap").glob("*.csv"))
    assert clips, "no clip in the shared mocap folder"
    for clip in clips:
        source = open_source(str(clip))
        recording = source.recording()
        assert recording.name == clip.stem
        assert np.isfinite(recording.positions).all(), clip.name
        assert (np.diff(recording.times) > 0).all()
        np.testing.assert_allclose(np.diff(recording.times), 0.01, atol=1e-9)
        assert recording.has_truth
        finite_q = np.isfinite(recording.orientations).all(axis=2)
        norms = np.linalg.norm(recording.orientations[finite_q], axis=1)
        np.testing.assert_allclose(norms, 1.0, atol=1e-5)
        assert source.stats["jump"] == 0 and source.stats["time"] == 0, clip.name
        assert source.stats["frames"] == len(recording.times)


def test_bad_rows_end_to_end_never_break_the_stream(tmp_path: Path) -> None:
    times, positions, orientations, _ = _samples(200, 100.0)
    positions[50, 1, 2] += 6.0  # left hand 6 m up for one sample
    times = times.copy()
    times[80] = times[79]  # repeated timestamp
    times[81] = times[60]  # out of order
    keep = np.r_[0:120, 170:200]  # 0.5 s stall
    path = tmp_path / "dirty.csv"
    write_tracking_csv(path, times[keep], positions[keep], orientations[keep])
    source = open_source(str(path))
    frames = list(source.frames())
    assert all(np.isfinite(frame.positions).all() for frame in frames)
    assert all(b.time_s > a.time_s for a, b in zip(frames, frames[1:], strict=False))
    assert frames[50].flags & FrameFlag.JUMP and frames[50].positions[1, 2] < 1.1
    stats = source.stats
    assert stats["jump"] == 1 and stats["time"] >= 1 and stats["dropped_samples"] == 2
    assert stats["stalled"] == 50 and stats["lost"] == 0
