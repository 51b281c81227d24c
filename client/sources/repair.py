"""Repairing bad tracking samples and resampling them to the client tick rate.

Every source goes through this module, so a file, a synthetic motion and a
live tracker are conditioned by the same rules (``RepairConfig``):

* **Time** (``FrameFlag.TIME``): a sample whose timestamp is not finite, is
  repeated, or goes backwards is dropped; the flag is carried to the next
  accepted sample.
* **Missing** (``FrameFlag.MISSING``): a part with a NaN position (a body not
  tracked) is extrapolated from its last good position with its last
  velocity for at most ``extrapolate_max_s``, then held. A missing quaternion
  is held. A part never seen yet stays NaN (still flagged).
* **Jump** (``FrameFlag.JUMP``): a part that moved farther from its last good
  position than ``jump_distance_m + max_speed_mps * dt`` is treated like a
  missing one. If the new place persists for longer than ``hold_max_s`` it is
  accepted (the tracker was re-referenced, not glitching).
* **Lost** (``FrameFlag.LOST``): a part held for longer than ``hold_max_s`` is
  still held (the loop needs a pose), but flagged stale.
* **Stalled** (``FrameFlag.STALLED``): on resampling, a tick that falls into a
  gap between samples longer than the stall gap holds the last sample
  (``FrameFlag.LOST`` too once the gap exceeds ``hold_max_s``); a live source
  flags ticks where no datagram came for that long.

``repair_samples`` and ``resample`` are the offline pair (whole arrays);
``SampleRepairer`` is the streaming core both use, one sample at a time.
Positions in m, times in s, quaternions ``(w, x, y, z)``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from footfall.client.sources.rotations import make_continuous, slerp
from footfall.client.tracking import TRACKED_PARTS, FrameFlag

FLAG_NAMES: dict[int, str] = {
    FrameFlag.MISSING: "missing",
    FrameFlag.JUMP: "jump",
    FrameFlag.TIME: "time",
    FrameFlag.STALLED: "stalled",
    FrameFlag.LOST: "lost",
}
"""Counter name of each ``FrameFlag`` bit, as used in a source's ``.stats``."""

N_PARTS = len(TRACKED_PARTS)


@dataclass(frozen=True)
class RepairConfig:
    """Thresholds of the repair rules (see the module docstring).

    Attributes:
        jump_distance_m: Displacement allowed on top of ``max_speed_mps * dt``
            before a part's sample counts as a jump, in m.
        max_speed_mps: Fastest plausible speed of a tracked part, in m/s.
        extrapolate_max_s: Longest time a missing part is extrapolated with
            its last velocity before it is held, in s.
        hold_max_s: Longest time a part is held before it is flagged lost, in s.
        stall_gap_s: Shortest gap between samples that counts as a stall, in
            s; offline, at least 2.5 native sample periods.
    """

    jump_distance_m: float = 0.5
    max_speed_mps: float = 10.0
    extrapolate_max_s: float = 0.1
    hold_max_s: float = 0.5
    stall_gap_s: float = 0.1

    def __post_init__(self) -> None:
        for name in (
            "jump_distance_m",
            "max_speed_mps",
            "extrapolate_max_s",
            "hold_max_s",
            "stall_gap_s",
        ):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0):
                raise ValueError(f"{name}: expected a finite value >= 0, got {value!r}")


@dataclass
class RepairCounters:
    """Samples seen, dropped and repaired by a ``SampleRepairer``."""

    samples: int = 0
    dropped: int = 0
    repaired: dict[str, int] = field(default_factory=lambda: dict.fromkeys(FLAG_NAMES.values(), 0))


class SampleRepairer:
    """Streaming repair of raw tracking samples, one at a time (causal).

    Keeps, per part, the last good position, its time and velocity, and the
    last good quaternion. ``push`` returns the repaired sample or ``None``
    when the sample was dropped for its timestamp.
    """

    def __init__(self, config: RepairConfig | None = None) -> None:
        self.config = config or RepairConfig()
        self.counters = RepairCounters()
        self._last_time = -np.inf
        self._good_position = np.full((N_PARTS, 3), np.nan)
        self._good_time = np.full(N_PARTS, np.nan)
        self._velocity = np.zeros((N_PARTS, 3))
        self._good_orientation = np.full((N_PARTS, 4), np.nan)
        self._orientation_time = np.full(N_PARTS, np.nan)
        self._pending = 0

    @property
    def pending_flags(self) -> int:
        """Flags of dropped samples not yet carried by an accepted sample."""
        return self._pending

    def take_pending_flags(self) -> int:
        """Return the pending flags of dropped samples and clear them."""
        flags, self._pending = self._pending, 0
        return flags

    @property
    def last_time(self) -> float:
        """Time of the last accepted sample, in s (``-inf`` before the first)."""
        return self._last_time

    def push(
        self, time_s: float, positions: np.ndarray, orientations: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, int] | None:
        """Repair one raw sample.

        Args:
            time_s: Sample time, in s.
            positions: ``(4, 3)`` raw positions of ``TRACKED_PARTS``, NaN rows
                where not tracked, in m.
            orientations: ``(4, 4)`` raw quaternions, NaN rows where not given.

        Returns:
            ``(positions, orientations, flags)`` repaired, or ``None`` when the
            sample was dropped (non-finite, repeated or backward timestamp).
        """
        config = self.config
        self.counters.samples += 1
        if not np.isfinite(time_s) or time_s <= self._last_time:
            self._pending |= FrameFlag.TIME
            self.counters.dropped += 1
            self.counters.repaired["time"] += 1
            return None
        positions = np.asarray(positions, dtype=float)
        orientations = np.asarray(orientations, dtype=float)
        flags = self._pending
        self._pending = 0

        seen = np.isfinite(self._good_time)
        elapsed = np.where(seen, time_s - self._good_time, np.inf)
        finite = np.isfinite(positions).all(axis=1)
        displacement = np.linalg.norm(positions - self._good_position, axis=1)
        limit = config.jump_distance_m + config.max_speed_mps * elapsed
        with np.errstate(invalid="ignore"):
            jump = finite & seen & (displacement > limit) & (elapsed <= config.hold_max_s)
        good = finite & ~jump

        out_position = positions.copy()
        if good.any():
            dt_good = elapsed[good]
            short = (dt_good > 0) & (dt_good <= config.stall_gap_s)
            velocity = np.zeros((int(good.sum()), 3))
            velocity[short] = (positions[good][short] - self._good_position[good][short]) / dt_good[
                short, None
            ]
            self._velocity[good] = velocity
            self._good_position[good] = positions[good]
            self._good_time[good] = time_s
        bad = ~good
        if bad.any():
            flags |= FrameFlag.MISSING if (~finite).any() else 0
            flags |= FrameFlag.JUMP if jump.any() else 0
            horizon = np.minimum(elapsed[bad], config.extrapolate_max_s)
            horizon = np.where(np.isfinite(horizon), horizon, 0.0)
            out_position[bad] = self._good_position[bad] + self._velocity[bad] * horizon[:, None]
            if (seen[bad] & (elapsed[bad] > config.hold_max_s)).any():
                flags |= FrameFlag.LOST

        out_orientation = orientations.copy()
        norm = np.linalg.norm(orientations, axis=1)
        with np.errstate(invalid="ignore"):
            q_good = np.isfinite(norm) & (norm > 0.5) & (norm < 2.0) & good
        if q_good.any():
            q = orientations[q_good] / norm[q_good, None]
            previous = self._good_orientation[q_good]
            dots = np.sum(q * previous, axis=1)
            q = np.where((dots < 0)[:, None], -q, q)
            out_orientation[q_good] = q
            self._good_orientation[q_good] = q
            self._orientation_time[q_good] = time_s
        q_held = ~q_good & np.isfinite(self._orientation_time)
        if q_held.any():
            out_orientation[q_held] = self._good_orientation[q_held]
            if (good[q_held]).any():
                flags |= FrameFlag.MISSING
            if (time_s - self._orientation_time[q_held] > config.hold_max_s).any():
                flags |= FrameFlag.LOST
        out_orientation[~q_good & ~q_held] = np.nan

        self._last_time = time_s
        for bit, name in FLAG_NAMES.items():
            if flags & bit and bit != FrameFlag.TIME:
                self.counters.repaired[name] += 1
        return out_position, out_orientation, flags


@dataclass(frozen=True)
class RepairedSamples:
    """Output of ``repair_samples``: the accepted samples, repaired.

    Attributes:
        keep: ``(N,)`` indices of the accepted raw samples, in input order.
        times: ``(N,)`` strictly increasing times, in s.
        positions: ``(N, 4, 3)`` repaired positions, in m.
        orientations: ``(N, 4, 4)`` repaired, sign-continuous quaternions.
        flags: ``(N,)`` ``FrameFlag`` bits per accepted sample.
        dropped: Number of raw samples dropped for their timestamp.
    """

    keep: np.ndarray
    times: np.ndarray
    positions: np.ndarray
    orientations: np.ndarray
    flags: np.ndarray
    dropped: int


def _is_clean(
    times: np.ndarray, positions: np.ndarray, orientations: np.ndarray, config: RepairConfig
) -> bool:
    """Whether ``SampleRepairer`` would pass every sample through unchanged."""
    if len(times) == 0 or not np.isfinite(times).all() or (np.diff(times) <= 0).any():
        return False
    if not np.isfinite(positions).all():
        return False
    q_finite = np.isfinite(orientations).all(axis=2)
    if not (q_finite.all(axis=0) | (~q_finite).all(axis=0)).all():
        return False
    given = q_finite[0]
    if given.any():
        norm = np.linalg.norm(orientations[:, given], axis=2)
        if ((norm <= 0.5) | (norm >= 2.0)).any():
            return False
    steps = np.linalg.norm(np.diff(positions, axis=0), axis=2)
    limit = config.jump_distance_m + config.max_speed_mps * np.diff(times)[:, None]
    return bool((steps <= limit).all())


def repair_samples(
    times: np.ndarray,
    positions: np.ndarray,
    orientations: np.ndarray,
    config: RepairConfig | None = None,
) -> RepairedSamples:
    """Repair a whole raw recording (in file order) with the streaming rules.

    Args:
        times: ``(T,)`` raw sample times, in s, in file order.
        positions: ``(T, 4, 3)`` raw positions, NaN where not tracked, in m.
        orientations: ``(T, 4, 4)`` raw quaternions, NaN where not given.
        config: Repair thresholds.

    Returns:
        The accepted samples. Parts missing at the start of the recording
        take their first good value (flagged ``MISSING``), since offline the
        future is known and a NaN pose helps nobody.

    Raises:
        ValueError: On malformed shapes or when no sample has a finite time.
    """
    config = config or RepairConfig()
    times = np.asarray(times, dtype=float)
    positions = np.asarray(positions, dtype=float)
    orientations = np.asarray(orientations, dtype=float)
    count = len(times)
    if times.ndim != 1 or count == 0:
        raise ValueError(f"times: expected a non-empty (T,) array, got shape {times.shape}")
    if positions.shape != (count, N_PARTS, 3):
        raise ValueError(f"positions: expected shape {(count, N_PARTS, 3)}, got {positions.shape}")
    if orientations.shape != (count, N_PARTS, 4):
        raise ValueError(
            f"orientations: expected shape {(count, N_PARTS, 4)}, got {orientations.shape}"
        )
    if _is_clean(times, positions, orientations, config):
        norm = np.linalg.norm(orientations, axis=2, keepdims=True)
        with np.errstate(invalid="ignore"):
            unit = orientations / norm
        return RepairedSamples(
            keep=np.arange(count),
            times=times.copy(),
            positions=positions.copy(),
            orientations=make_continuous(unit),
            flags=np.zeros(count, dtype=np.int64),
            dropped=0,
        )
    repairer = SampleRepairer(config)
    keep: list[int] = []
    out_positions: list[np.ndarray] = []
    out_orientations: list[np.ndarray] = []
    out_flags: list[int] = []
    for index in range(count):
        result = repairer.push(float(times[index]), positions[index], orientations[index])
        if result is None:
            continue
        keep.append(index)
        out_positions.append(result[0])
        out_orientations.append(result[1])
        out_flags.append(result[2])
    if not keep:
        raise ValueError("times: no sample has a finite timestamp")
    pending = repairer.pending_flags
    flags = np.array(out_flags, dtype=np.int64)
    if pending:
        flags[-1] |= pending
    kept_positions = np.stack(out_positions)
    kept_orientations = np.stack(out_orientations)
    for array in (kept_positions, kept_orientations):
        for part in range(N_PARTS):
            finite = np.isfinite(array[:, part]).all(axis=1)
            if finite.any() and not finite[0]:
                first = int(np.argmax(finite))
                array[:first, part] = array[first, part]
                flags[:first] |= FrameFlag.MISSING
    return RepairedSamples(
        keep=np.array(keep, dtype=np.int64),
        times=times[keep],
        positions=kept_positions,
        orientations=make_continuous(kept_orientations),
        flags=flags,
        dropped=repairer.counters.dropped,
    )


@dataclass(frozen=True)
class Resampled:
    """Output of ``resample``: arrays on the tick grid.

    Attributes:
        times: ``(M,)`` tick times ``t_0 + k / rate_hz``, in s.
        positions: ``(M, 4, 3)`` in m.
        orientations: ``(M, 4, 4)`` unit quaternions (NaN where never given).
        truth: ``(M, 4, 3)`` ground truth, in m (NaN where absent).
        flags: ``(M,)`` ``FrameFlag`` bits per tick.
    """

    times: np.ndarray
    positions: np.ndarray
    orientations: np.ndarray
    truth: np.ndarray
    flags: np.ndarray


MAX_TICKS = 100 * 3600 * 24
"""Largest number of ticks ``resample`` makes (a day at 100 Hz): a guard
against a corrupt timestamp far in the future."""


def resample(
    samples: RepairedSamples,
    truth: np.ndarray,
    rate_hz: float,
    config: RepairConfig | None = None,
) -> Resampled:
    """Resample repaired samples to a uniform tick grid.

    Positions and truth are interpolated linearly, quaternions by slerp. A
    tick inside a gap longer than the stall gap (``config.stall_gap_s`` or
    2.5 median sample periods, whichever is longer) holds the sample before
    the gap and is flagged ``STALLED`` (and ``LOST`` after ``hold_max_s``).
    Each sample's flags go to the first tick at or after it.

    Args:
        samples: Output of ``repair_samples``.
        truth: ``(N, 4, 3)`` ground truth of the accepted samples, in m.
        rate_hz: Tick rate, in Hz.
        config: Repair thresholds (stall gap, hold time).

    Returns:
        The resampled arrays.

    Raises:
        ValueError: On a non-positive rate, mismatched truth or a recording
            that would need more than ``MAX_TICKS`` ticks.
    """
    config = config or RepairConfig()
    if not (np.isfinite(rate_hz) and rate_hz > 0):
        raise ValueError(f"rate_hz: expected a finite value > 0, got {rate_hz!r}")
    times = samples.times
    count = len(times)
    truth = np.asarray(truth, dtype=float)
    if truth.shape != (count, N_PARTS, 3):
        raise ValueError(f"truth: expected shape {(count, N_PARTS, 3)}, got {truth.shape}")
    duration = float(times[-1] - times[0])
    ticks = int(np.floor(duration * rate_hz + 1e-6)) + 1
    if ticks > MAX_TICKS:
        raise ValueError(
            f"times: expected a recording of at most {MAX_TICKS} ticks at {rate_hz} Hz, "
            f"got {duration:.1f} s"
        )
    tau = times[0] + np.arange(ticks) / rate_hz
    if count == 1:
        return Resampled(
            tau,
            samples.positions.copy(),
            samples.orientations.copy(),
            truth.copy(),
            samples.flags.copy(),
        )
    before = np.clip(np.searchsorted(times, tau, side="right") - 1, 0, count - 2)
    after = before + 1
    interval = times[after] - times[before]
    weight = np.clip((tau - times[before]) / interval, 0.0, 1.0)
    median_period = float(np.median(np.diff(times)))
    stall_gap = max(config.stall_gap_s, 2.5 * median_period)
    stalled = (interval > stall_gap) & (weight > 0) & (weight < 1)
    weight = np.where(stalled, 0.0, weight)

    w3 = weight[:, None, None]
    positions = (1 - w3) * samples.positions[before] + w3 * samples.positions[after]
    truth_out = (1 - w3) * truth[before] + w3 * truth[after]
    exact = weight == 0
    truth_out[exact] = truth[before[exact]]
    orientations = slerp(samples.orientations[before], samples.orientations[after], weight[:, None])
    held = np.isnan(orientations).any(axis=2) & np.isfinite(samples.orientations[before]).all(
        axis=2
    )
    held &= exact[:, None]
    orientations[held] = samples.orientations[before][held]

    flags = np.zeros(ticks, dtype=np.int64)
    target = np.clip(np.ceil((times - times[0]) * rate_hz - 1e-6).astype(np.int64), 0, ticks - 1)
    np.bitwise_or.at(flags, target, samples.flags)
    flags[stalled] |= FrameFlag.STALLED
    lost = stalled & (tau - times[before] > config.hold_max_s)
    flags[lost] |= FrameFlag.LOST
    return Resampled(tau, positions, orientations, truth_out, flags)


def flag_counts(flags: np.ndarray) -> dict[str, int]:
    """Counters of a source's ``.stats``: frames, bad frames and one per flag kind."""
    flags = np.asarray(flags, dtype=np.int64)
    stats = {"frames": int(flags.size), "bad_frames": int(np.count_nonzero(flags))}
    for bit, name in FLAG_NAMES.items():
        stats[name] = int(np.count_nonzero(flags & bit))
    return stats
