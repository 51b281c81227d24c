"""The frame-source interface and the source that replays a whole recording.

A ``FrameSource`` yields ``TrackingFrame`` objects at the client tick rate,
already repaired (``footfall.client.sources.repair``). File and synthetic sources hold
the whole resampled recording (``RecordingSource``); the live DTrack source
(``footfall.client.sources.dtrack``) reads a socket. Both count what they repaired in
``.stats`` (``frames``, ``bad_frames`` and one counter per ``FrameFlag``
kind: ``missing``, ``jump``, ``time``, ``stalled``, ``lost``; file sources
also ``dropped_samples``).
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from footfall.client.sources.repair import (
    N_PARTS,
    RepairConfig,
    flag_counts,
    repair_samples,
    resample,
)
from footfall.client.tracking import PELVIS, TRUTH_PARTS, TrackingFrame, TrackingRecording


@dataclass(frozen=True)
class RawSamples:
    """Raw samples read from a file, before repair and resampling.

    Attributes:
        times: ``(T,)`` in s, file order.
        positions: ``(T, 4, 3)`` of ``TRACKED_PARTS``, in m (NaN where not tracked).
        orientations: ``(T, 4, 4)`` quaternions (NaN where not given).
        truth: ``(T, 4, 3)`` of ``TRUTH_PARTS``, in m, or ``None`` when absent.
    """

    times: np.ndarray
    positions: np.ndarray
    orientations: np.ndarray
    truth: np.ndarray | None


@runtime_checkable
class FrameSource(Protocol):
    """What every tracking source offers (contract D)."""

    @property
    def name(self) -> str:
        """Short name (file stem, motion name or ``dtrack://HOST:PORT``)."""
        ...

    @property
    def rate_hz(self) -> float:
        """Tick rate of the frames, in Hz."""
        ...

    @property
    def stats(self) -> dict[str, int]:
        """Counters of frames and of repairs by ``FrameFlag`` kind."""
        ...

    def frames(self) -> Iterator[TrackingFrame]:
        """The frames at ``rate_hz``, repaired and flagged."""
        ...

    def recording(self) -> TrackingRecording | None:
        """The whole recording (file and synthetic sources) or ``None`` (live)."""
        ...

    def close(self) -> None:
        """Release sockets and files; idempotent."""
        ...


def build_recording(
    name: str,
    times: np.ndarray,
    positions: np.ndarray,
    orientations: np.ndarray,
    truth: np.ndarray | None,
    rate_hz: float,
    config: RepairConfig | None = None,
) -> tuple[TrackingRecording, dict[str, int]]:
    """Repair raw samples and resample them to ``rate_hz``.

    Args:
        name: Name of the recording.
        times: ``(T,)`` raw times in file order, in s.
        positions: ``(T, 4, 3)`` raw positions of ``TRACKED_PARTS``, in m.
        orientations: ``(T, 4, 4)`` raw quaternions (NaN where not given).
        truth: ``(T, 4, 3)`` ground truth of ``TRUTH_PARTS`` or ``None``.
        rate_hz: Tick rate, in Hz.
        config: Repair thresholds.

    Returns:
        The resampled recording (with ``flags``) and its counters.

    Raises:
        ValueError: When the pelvis is never tracked, or as ``repair_samples``.
    """
    config = config or RepairConfig()
    if not np.isfinite(np.asarray(positions, dtype=float)[:, PELVIS]).all(axis=1).any():
        raise ValueError(f"{name}: the pelvis (waist) is never tracked; it drives the CoM")
    samples = repair_samples(times, positions, orientations, config)
    if truth is None:
        truth_kept = np.full((len(samples.times), len(TRUTH_PARTS), 3), np.nan)
    else:
        truth_kept = np.asarray(truth, dtype=float)[samples.keep]
    out = resample(samples, truth_kept, rate_hz, config)
    recording = TrackingRecording(
        times=out.times,
        positions=out.positions,
        orientations=out.orientations,
        truth=out.truth,
        name=name,
        flags=out.flags,
    )
    stats = flag_counts(out.flags)
    stats["dropped_samples"] = samples.dropped
    return recording, stats


class RecordingSource:
    """A ``FrameSource`` over a resampled recording (files, synthetic motions).

    Args:
        recording: The resampled recording.
        rate_hz: Its tick rate, in Hz.
        stats: Its repair counters (see ``build_recording``).
        realtime: Pace ``frames()`` to the wall clock (sleep until each
            frame's time since the first frame has elapsed).
    """

    def __init__(
        self,
        recording: TrackingRecording,
        rate_hz: float,
        stats: dict[str, int] | None = None,
        realtime: bool = False,
    ) -> None:
        if recording.positions.shape[1:] != (N_PARTS, 3):
            raise ValueError(
                f"recording.positions: expected shape (T, {N_PARTS}, 3), "
                f"got {recording.positions.shape}"
            )
        self._recording = recording
        self._rate_hz = float(rate_hz)
        self._stats = (
            dict(stats)
            if stats is not None
            else flag_counts(np.zeros(len(recording.times), dtype=np.int64))
        )
        self._realtime = realtime
        self._closed = False

    @property
    def name(self) -> str:
        """The recording's name."""
        return self._recording.name

    @property
    def rate_hz(self) -> float:
        """Tick rate, in Hz."""
        return self._rate_hz

    @property
    def stats(self) -> dict[str, int]:
        """Counters of the whole recording (computed when it was loaded)."""
        return dict(self._stats)

    def recording(self) -> TrackingRecording:
        """The whole resampled recording."""
        return self._recording

    def frames(self) -> Iterator[TrackingFrame]:
        """The recording's frames, paced to the wall clock when ``realtime``."""
        recording = self._recording
        flags = recording.flags
        start_wall = time.monotonic()
        start_time = float(recording.times[0]) if len(recording.times) else 0.0
        for index in range(len(recording.times)):
            if self._closed:
                return
            time_s = float(recording.times[index])
            if self._realtime:
                delay = start_wall + (time_s - start_time) - time.monotonic()
                if delay > 0:
                    time.sleep(delay)
            yield TrackingFrame(
                time_s,
                recording.positions[index],
                recording.orientations[index],
                recording.truth[index],
                0 if flags is None else int(flags[index]),
            )

    def close(self) -> None:
        """Stop a running ``frames()`` iteration at its next frame."""
        self._closed = True
