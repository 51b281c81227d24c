"""Repair rules and resampling shared by every source (footfall.client.sources.repair)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from footfall.client.sources.repair import (
    RepairConfig,
    SampleRepairer,
    flag_counts,
    repair_samples,
    resample,
)
from footfall.client.tracking import PELVIS, FrameFlag

RATE = 100.0


def _walk(count: int, rate: float = RATE) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    times = np.arange(count) / rate
    positions = np.zeros((count, 4, 3))
    positions[:, :, 0] = 1.0 * times[:, None]
    positions[:, :, 2] = np.array([1.6, 1.0, 1.0, 0.9])
    q = np.zeros((count, 4, 4))
    q[..., 0] = 1.0
    return times, positions, q


def test_clean_input_passes_unchanged() -> None:
    times, positions, q = _walk(50)
    samples = repair_samples(times, positions, q)
    assert samples.dropped == 0
    assert not samples.flags.any()
    np.testing.assert_array_equal(samples.positions, positions)


def test_nan_part_is_extrapolated_then_held_and_flagged() -> None:
    times, positions, q = _walk(100)
    positions[40:60, PELVIS] = np.nan  # 0.2 s not tracked
    samples = repair_samples(times, positions, q, RepairConfig(extrapolate_max_s=0.1))
    assert (samples.flags[40:60] & FrameFlag.MISSING).all()
    assert not (samples.flags[:40] | samples.flags[60:]).any()
    # Extrapolated at 1 m/s for 0.1 s from the last good sample at t = 0.39 s, then held.
    np.testing.assert_allclose(samples.positions[45, PELVIS, 0], 0.39 + 0.06, atol=1e-9)
    np.testing.assert_allclose(samples.positions[55, PELVIS, 0], 0.39 + 0.1, atol=1e-9)
    np.testing.assert_array_equal(samples.positions[60, PELVIS], positions[60, PELVIS])
    assert np.isfinite(samples.positions).all()


def test_body_never_tracked_at_start_takes_first_good_value() -> None:
    times, positions, q = _walk(30)
    positions[:10, 1] = np.nan
    samples = repair_samples(times, positions, q)
    np.testing.assert_array_equal(samples.positions[:10, 1], np.repeat(positions[10:11, 1], 10, 0))
    assert (samples.flags[:10] & FrameFlag.MISSING).all()


def test_jump_of_several_metres_is_replaced_by_last_good_pose() -> None:
    times, positions, q = _walk(100)
    positions[50, 2, 1] += 4.0  # right hand jumps 4 m for one sample
    samples = repair_samples(times, positions, q)
    assert samples.flags[50] & FrameFlag.JUMP
    assert not (samples.flags[51:] & FrameFlag.JUMP).any()
    assert abs(samples.positions[50, 2, 1]) < 1e-9
    np.testing.assert_allclose(samples.positions[50, 2, 0], 0.50, atol=0.011)


def test_persistent_jump_is_accepted_after_hold_time() -> None:
    times, positions, q = _walk(200)
    positions[50:, PELVIS, 1] += 3.0  # the tracker was re-referenced
    config = RepairConfig(hold_max_s=0.5)
    samples = repair_samples(times, positions, q, config)
    jumped = np.flatnonzero(samples.flags & FrameFlag.JUMP)
    # Rejected until 3 m is within reach at max_speed (0.25 s) and never past hold_max_s.
    assert jumped[0] == 50 and jumped[-1] == 74
    np.testing.assert_array_equal(samples.positions[75:, PELVIS], positions[75:, PELVIS])
    held = repair_samples(times, positions, q, RepairConfig(hold_max_s=0.1, max_speed_mps=1.0))
    jumped = np.flatnonzero(held.flags & FrameFlag.JUMP)
    assert jumped[0] == 50 and jumped[-1] == 59


@pytest.mark.parametrize("kind", ["repeated", "backwards", "nan"])
def test_bad_timestamps_are_dropped_and_flagged(kind: str) -> None:
    times, positions, q = _walk(20)
    times = times.copy()
    times[10] = {"repeated": times[9], "backwards": times[5], "nan": np.nan}[kind]
    samples = repair_samples(times, positions, q)
    assert samples.dropped == 1
    assert 10 not in samples.keep
    assert samples.flags[list(samples.keep).index(11)] & FrameFlag.TIME
    assert (np.diff(samples.times) > 0).all()


def test_missing_quaternion_is_held() -> None:
    times, positions, q = _walk(20)
    q[5:8, 1] = np.nan
    samples = repair_samples(times, positions, q)
    np.testing.assert_array_equal(samples.orientations[5:8, 1], np.tile([1.0, 0, 0, 0], (3, 1)))
    assert (samples.flags[5:8] & FrameFlag.MISSING).all()


def test_quaternion_signs_are_made_continuous() -> None:
    times, positions, q = _walk(10)
    q[::2] *= -1
    samples = repair_samples(times, positions, q)
    dots = np.sum(samples.orientations[1:] * samples.orientations[:-1], axis=-1)
    assert (dots > 0).all()


def test_streaming_lost_after_hold_time() -> None:
    repairer = SampleRepairer(RepairConfig(hold_max_s=0.2))
    good = np.ones((4, 3))
    q = np.tile([1.0, 0, 0, 0], (4, 1))
    repairer.push(0.0, good, q)
    flags = []
    for k in range(1, 40):
        missing = good.copy()
        missing[0] = np.nan
        result = repairer.push(k * 0.01, missing, q)
        assert result is not None
        flags.append(result[2])
    assert all(f & FrameFlag.MISSING for f in flags)
    assert not flags[18] & FrameFlag.LOST and flags[20] & FrameFlag.LOST
    assert repairer.counters.repaired["missing"] == 39


def test_resample_30_to_100_hz_interpolates() -> None:
    times, positions, q = _walk(31, rate=30.0)
    samples = repair_samples(times, positions, q)
    out = resample(samples, np.full((31, 4, 3), np.nan), RATE)
    assert len(out.times) == 101
    np.testing.assert_allclose(np.diff(out.times), 0.01)
    np.testing.assert_allclose(out.positions[:, PELVIS, 0], out.times, atol=1e-12)
    assert not out.flags.any()


def test_resample_stall_gap_holds_and_flags() -> None:
    times, positions, q = _walk(200)
    keep = np.r_[0:50, 150:200]  # 1 s without samples
    samples = repair_samples(times[keep], positions[keep], q[keep])
    out = resample(samples, np.full((100, 4, 3), np.nan), RATE, RepairConfig(hold_max_s=0.5))
    stalled = np.flatnonzero(out.flags & FrameFlag.STALLED)
    np.testing.assert_array_equal(stalled, np.arange(50, 150))
    lost = np.flatnonzero(out.flags & FrameFlag.LOST)
    assert lost[0] == 100
    np.testing.assert_allclose(out.positions[100, PELVIS], positions[49, PELVIS])
    stats = flag_counts(out.flags)
    assert stats["stalled"] == 100 and stats["frames"] == 200


def test_resample_rejects_absurd_duration() -> None:
    samples = repair_samples(np.array([0.0, 1e9]), np.zeros((2, 4, 3)), np.zeros((2, 4, 4)))
    with pytest.raises(ValueError, match="expected a recording of at most"):
        resample(samples, np.zeros((2, 4, 3)), RATE)


def test_config_is_validated() -> None:
    with pytest.raises(ValueError, match=r"hold_max_s: expected a finite value >= 0, got -1"):
        RepairConfig(hold_max_s=-1)


@settings(max_examples=40, derandomize=True, deadline=None)
@given(
    st.lists(
        st.tuples(
            st.floats(-1.0, 3.0),
            st.sampled_from([0.0, np.nan, 5.0]),
            st.booleans(),
        ),
        min_size=1,
        max_size=40,
    )
)
def test_any_garbage_gives_finite_increasing_output(rows: list[tuple[float, float, bool]]) -> None:
    times = np.array([r[0] for r in rows])
    positions = np.zeros((len(rows), 4, 3))
    positions[:, 0, 0] = [r[1] for r in rows]
    positions[0, 0, 0] = 0.0
    q = np.zeros((len(rows), 4, 4))
    q[:, :, 0] = [[1.0 if r[2] else np.nan] for r in rows]
    samples = repair_samples(times, positions, q)
    assert (np.diff(samples.times) > 0).all()
    assert np.isfinite(samples.positions[:, 0]).all()
    out = resample(samples, np.zeros((len(samples.times), 4, 3)), RATE)
    assert np.isfinite(out.positions[:, 0]).all()
