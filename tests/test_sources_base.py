"""RecordingSource and build_recording (footfall.client.sources.base)."""

from __future__ import annotations

import numpy as np
import pytest

from footfall.client.sources.base import RecordingSource, build_recording
from footfall.client.tracking import FrameFlag, TrackingRecording


def _raw(count: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    times = np.arange(count) / 50.0
    positions = np.zeros((count, 4, 3))
    positions[:, :, 0] = times[:, None]
    q = np.zeros((count, 4, 4))
    q[..., 0] = 1.0
    return times, positions, q


def test_build_recording_resamples_and_counts() -> None:
    times, positions, q = _raw(51)
    positions[10, 0] = np.nan
    recording, stats = build_recording("r", times, positions, q, None, 100.0)
    assert len(recording.times) == 101
    assert recording.flags is not None
    assert stats == {
        "frames": 101,
        "bad_frames": 1,
        "missing": 1,
        "jump": 0,
        "time": 0,
        "stalled": 0,
        "lost": 0,
        "dropped_samples": 0,
    }
    assert recording.flags[20] == FrameFlag.MISSING
    assert np.isnan(recording.truth).all()


def test_frames_carry_flags_and_realtime_gives_the_same_frames() -> None:
    times, positions, q = _raw(6)
    positions[2, 1] = np.nan
    recording, stats = build_recording("r", times, positions, q, None, 100.0)
    fast = list(RecordingSource(recording, 100.0, stats).frames())
    paced = list(RecordingSource(recording, 100.0, stats, realtime=True).frames())
    assert [f.time_s for f in fast] == [f.time_s for f in paced]
    assert [f.flags for f in fast] == list(recording.flags)
    assert fast[4].flags & FrameFlag.MISSING


def test_close_stops_iteration() -> None:
    times, positions, q = _raw(20)
    recording, stats = build_recording("r", times, positions, q, None, 100.0)
    source = RecordingSource(recording, 100.0, stats)
    iterator = source.frames()
    next(iterator)
    source.close()
    assert list(iterator) == []


def test_shape_is_validated() -> None:
    bad = TrackingRecording(
        np.zeros(2), np.zeros((2, 3, 3)), np.zeros((2, 3, 4)), np.zeros((2, 4, 3))
    )
    with pytest.raises(
        ValueError, match=r"recording.positions: expected shape \(T, 4, 3\), got \(2, 3, 3\)"
    ):
        RecordingSource(bad, 100.0)


def test_a_recording_without_waist_is_refused() -> None:
    times, positions, q = _raw(5)
    positions[:, 3] = np.nan
    with pytest.raises(ValueError, match=r"r: the pelvis \(waist\) is never tracked"):
        build_recording("r", times, positions, q, None, 100.0)
