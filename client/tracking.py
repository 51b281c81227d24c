"""Tracking samples as plain data: what every frame source yields (SPEC §9).

A source (``footfall.client.sources``) yields ``TrackingFrame`` objects one by one; file
sources can also give the whole ``TrackingRecording`` at once for offline
evaluation. Parts are in fixed order so that arrays, not dicts, travel.

Frames and units: world frame, SI units (m, s), z up. Quaternions are unit,
scalar first ``(w, x, y, z)``, active rotation from the part frame to the
world frame. NaN marks "not tracked in this frame".
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

TRACKED_PARTS: tuple[str, ...] = ("head", "left_hand", "right_hand", "pelvis")
"""Parts that drive the avatar, in array order."""

TRUTH_PARTS: tuple[str, ...] = ("left_foot", "right_foot", "left_toe", "right_toe")
"""Ground-truth parts, for evaluation only and never an input to the avatar."""

PELVIS = TRACKED_PARTS.index("pelvis")
HEAD = TRACKED_PARTS.index("head")
LEFT_HAND = TRACKED_PARTS.index("left_hand")
RIGHT_HAND = TRACKED_PARTS.index("right_hand")


@dataclass(frozen=True)
class TrackingFrame:
    """One tracking sample.

    Attributes:
        time_s: Sample time, in s.
        positions: ``(4, 3)`` positions of ``TRACKED_PARTS``, in m; NaN rows
            where a part is not tracked.
        orientations: ``(4, 4)`` quaternions of ``TRACKED_PARTS``; NaN rows where
            not given.
        truth: ``(4, 3)`` positions of ``TRUTH_PARTS``, in m; NaN where absent.
        flags: Bit set of ``FrameFlag`` values describing repairs made to this
            frame by the source (0 for a clean frame).
    """

    time_s: float
    positions: np.ndarray
    orientations: np.ndarray
    truth: np.ndarray
    flags: int = 0


class FrameFlag:
    """Bits of ``TrackingFrame.flags``: what was wrong and how it was repaired."""

    MISSING = 1
    """A tracked part was not tracked (NaN) and was held or extrapolated."""
    JUMP = 2
    """A part jumped implausibly far and was replaced by the last good pose."""
    TIME = 4
    """The timestamp was repeated or went backwards."""
    STALLED = 8
    """No new sample arrived in time; the last pose is held."""
    LOST = 16
    """Held for longer than the bounded hold time: the pose is stale."""


@dataclass(frozen=True)
class TrackingRecording:
    """A whole recording, for offline reconstruction and evaluation.

    Attributes:
        times: ``(T,)`` sample times, strictly increasing, in s.
        positions: ``(T, 4, 3)`` positions of ``TRACKED_PARTS``, in m.
        orientations: ``(T, 4, 4)`` quaternions of ``TRACKED_PARTS`` (NaN where
            not given).
        truth: ``(T, 4, 3)`` positions of ``TRUTH_PARTS`` (NaN where absent).
        name: Short name of the recording (file stem or synthetic motion).
        flags: ``(T,)`` ``FrameFlag`` bits per sample (what the source
            repaired), or ``None`` for an all-clean recording.
    """

    times: np.ndarray
    positions: np.ndarray
    orientations: np.ndarray
    truth: np.ndarray
    name: str = ""
    flags: np.ndarray | None = None

    @property
    def has_truth(self) -> bool:
        """Whether the recording carries ground-truth feet."""
        return bool(np.isfinite(self.truth[:, :2]).any())

    def frames(self) -> list[TrackingFrame]:
        """The recording as a list of frames, in time order."""
        return [
            TrackingFrame(
                float(self.times[k]),
                self.positions[k],
                self.orientations[k],
                self.truth[k],
                0 if self.flags is None else int(self.flags[k]),
            )
            for k in range(len(self.times))
        ]
