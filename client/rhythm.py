"""The operator's stepping rhythm, read causally from the tracked waist.

Walking bobs the trunk once per step (Zijlstra & Hof 2003): in the inverted
pendulum model the CoM vaults over each stance leg, highest at mid-stance and
lowest where the weight passes from one leg to the other. The lowest point of
each bob marks one step, and the intervals between them are the operator's
step period T.

The heel strike itself is read from the trunk's forward speed: the pendulum
is slowest over the stance foot and fastest at the foot switch, where the new
foot, landing in front, starts to brake it (the forward acceleration's zero
crossing from positive to negative, Zijlstra & Hof's heel-strike marker).
Where the double support is long, the pelvis keeps sinking after the heel
strike and its low comes late, the speed's peak does not (docs/method.md §4,
D27). Each step's heel strike
is the speed peak nearest its height low (the low itself without one).
Both signals are low-passed twice (first order, time constant τ) before the
extrema are sought; that delays the walking band by 2τ, which is taken off.

Tracking noise makes speed peaks of its own: a peak must also rise and fall
by ``noise_sigmas`` standard deviations of the filtered speed's noise (where
the walk's surge is smaller, the lows time the steps again), read
from the height's second differences (white noise of σ gives them an RMS
of √6 σ; the walk's own motion adds well under a millimetre at 100 Hz).

``Rhythm.update`` takes one waist height (and horizontal velocity) per tick
and keeps the latest heel strike and the step period (median of the last
intervals); ``next_contact`` predicts the first heel strike after a given
time. Pure numerics, no I/O.

Frames and units: world z up, SI units (m, s).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

SPEED_NOISE_PER_HEIGHT_NOISE = 23.4
"""Standard deviation of the filtered forward speed per unit of the (filtered) height's noise
σ = RMS(Δ²h) / √6, in 1/s, for the client's waist filter
(``footfall.client.estimation.ComEstimator`` at 100 Hz) and two 30 ms low-passes:
the same white noise in every axis (measured in tests/test_rhythm.py)."""


@dataclass(frozen=True)
class RhythmConfig:
    """How the rhythm is read from the waist height.

    Attributes:
        time_constant_s: Time constant of each of the two first-order low-passes
            on the height (noise and marker jitter out, the ~2 Hz bob in), in s.
        min_dip_m: Least drop and rise of the filtered height around a low
            point for it to count as a step (a quarter of the inverted
            pendulum's bob l - sqrt(l² - (L/2)²) ≈ L²/(8 l) for a 0.3 m step of
            a 0.9 m leg), in m.
        min_period_s: Shortest step period accepted, in s.
        max_period_s: Longest step period accepted (slower is no walking rhythm), in s.
        intervals: How many of the last step intervals the period is the median of.
        min_speed_swing_mps: Least fall and rise of the filtered forward speed
            around a peak for it to count as a heel strike, in m/s: above the
            filtered noise of a motion-capture waist, below a slow walker's
            surge (docs/experiments.md).
        direction_time_constant_s: Time constant of the low-pass on the
            horizontal velocity that gives the direction of travel (forward,
            also for a sideways walk), in s: about half a stride, so that a
            step's sway does not turn it.
        noise_sigmas: A speed peak must also rise and fall by this many
            standard deviations of the speed's noise; 0 leaves
            ``min_speed_swing_mps`` alone. The filtered noise alone swings
            by nearly six of them within seconds (docs/experiments.md).
        noise_time_constant_s: Time constant of the running mean of the
            height's squared second differences, in s.
    """

    time_constant_s: float = 0.03
    min_dip_m: float = 0.003
    min_period_s: float = 0.3
    max_period_s: float = 1.2
    intervals: int = 4
    min_speed_swing_mps: float = 0.02
    direction_time_constant_s: float = 0.5
    noise_sigmas: float = 6.0
    noise_time_constant_s: float = 2.0

    def __post_init__(self) -> None:
        for name in (
            "time_constant_s", "min_dip_m", "min_period_s", "max_period_s",
            "min_speed_swing_mps", "direction_time_constant_s", "noise_time_constant_s",
        ):
            value = getattr(self, name)
            if not math.isfinite(value) or value <= 0.0:
                raise ValueError(f"{name}: expected a finite value > 0, got {value}")
        if not (math.isfinite(self.noise_sigmas) and self.noise_sigmas >= 0.0):
            raise ValueError(f"noise_sigmas: expected a finite value >= 0, got {self.noise_sigmas}")
        if self.max_period_s <= self.min_period_s:
            raise ValueError(
                f"max_period_s: expected > min_period_s ({self.min_period_s}), "
                f"got {self.max_period_s}"
            )
        if isinstance(self.intervals, bool) or not isinstance(self.intervals, int) or (
            self.intervals < 1
        ):
            raise ValueError(f"intervals: expected an integer >= 1, got {self.intervals!r}")


class Rhythm:
    """Causal step-period and heel-strike estimate from the waist height.

    Args:
        config: Filter and acceptance settings.
    """

    def __init__(self, config: RhythmConfig | None = None) -> None:
        self.config = config if config is not None else RhythmConfig()
        self.reset()

    def reset(self) -> None:
        """Forget every step seen."""
        self._time_s = math.nan
        self._first = math.nan
        self._second = math.nan
        self._height = _Extrema(self.config.min_dip_m)  # the lows: highs of -height
        self._lows: deque[float] = deque(maxlen=self.config.intervals + 1)
        self._last_low_s = math.nan
        self._last_contact_s = math.nan
        self._period_s = math.nan
        self._direction = (0.0, 0.0)
        self._speed = _Extrema(self.config.min_speed_swing_mps)
        self._speed_first = self._speed_second = math.nan
        self._peaks: deque[float] = deque(maxlen=8)
        self._heights = (math.nan, math.nan)  # the last two heights taken, latest first
        self._second_difference_m2 = math.nan  # running mean of (Δ²h)², m²

    @property
    def period_s(self) -> float:
        """The operator's step period, in s (NaN until two steps were seen)."""
        return self._period_s

    def _median_interval(self) -> float:
        """Median of the intervals between the kept lows, in s (NaN with fewer than two)."""
        lows = list(self._lows)
        intervals = sorted(b - a for a, b in zip(lows, lows[1:], strict=False))
        if not intervals:
            return math.nan
        middle = len(intervals) // 2
        if len(intervals) % 2:
            return intervals[middle]
        return 0.5 * (intervals[middle - 1] + intervals[middle])

    @property
    def last_contact_s(self) -> float:
        """Time of the latest heel strike, in s (NaN before a period is known)."""
        if not math.isfinite(self._last_contact_s) or not math.isfinite(self.period_s):
            return math.nan
        return self._last_contact_s - 2.0 * self.config.time_constant_s  # the filters' lag

    def walking(self, time_s: float) -> bool:
        """Whether a rhythm holds at ``time_s``: a period, and a step within 1.5 periods."""
        period = self.period_s
        return math.isfinite(period) and time_s - self._last_low_s <= 1.5 * period

    def next_contact(self, after_s: float) -> float:
        """The first predicted heel strike at or after ``after_s``, in s (NaN without rhythm)."""
        period, last = self.period_s, self.last_contact_s
        if not (math.isfinite(period) and math.isfinite(last)):
            return math.nan
        if after_s <= last:
            return last
        return last + period * math.ceil((after_s - last) / period - 1e-9)

    def update(
        self, time_s: float, height_m: float, velocity: tuple[float, float] | None = None
    ) -> None:
        """Take the waist of one tick (times strictly increasing; NaN heights skipped).

        Args:
            time_s: Tick time, in s.
            height_m: Waist height, in m.
            velocity: Horizontal waist velocity (x, y), world frame, in m/s, or
                ``None``: the heel strikes are then the height's lows.

        The twice low-passed height alternates between seeking a high and
        seeking a low, with ``min_dip_m`` of hysteresis: a low counts once the
        height has risen that much above it, after having fallen that much to
        it. The forward speed's peaks are sought the same way.
        """
        if not math.isfinite(height_m) or not math.isfinite(time_s):
            return
        if not math.isfinite(self._time_s):
            self._time_s, self._first, self._second = time_s, height_m, height_m
            self._height.seek_low(-height_m)  # a high first: the walk's first low after it
            return
        dt = time_s - self._time_s
        if dt <= 0.0:
            return
        keep = math.exp(-dt / self.config.time_constant_s)
        self._first = keep * self._first + (1.0 - keep) * height_m
        self._second = keep * self._second + (1.0 - keep) * self._first
        self._time_s = time_s
        self._measure_noise(dt, height_m)
        if velocity is not None:
            self._update_speed(time_s, dt, keep, velocity)
        low = self._height.high(time_s, -self._second)
        if math.isfinite(low):
            self._accept_low(low)

    def _accept_low(self, low: float) -> None:
        """Record the low point at ``low`` (s) as a contact switch, if the period is plausible."""
        if math.isfinite(self._last_low_s):
            interval = low - self._last_low_s
            if interval > self.config.max_period_s:
                self._lows.clear()  # a pause: the rhythm starts again
            elif interval < self.config.min_period_s:
                return  # a wobble within one step
        self._lows.append(low)
        self._last_low_s = low
        self._period_s = self._median_interval()  # read every tick, changed once a step
        self._last_contact_s = self._nearest_peak(low)

    def _nearest_peak(self, low_s: float) -> float:
        """The forward speed's peak nearest the low at ``low_s`` (within half a period), else it."""
        period = self._period_s
        reach = 0.5 * (period if math.isfinite(period) else self.config.min_period_s)
        near = [peak for peak in self._peaks if abs(peak - low_s) <= reach]
        return min(near, key=lambda peak: abs(peak - low_s)) if near else low_s

    @property
    def speed_noise_mps(self) -> float:
        """The filtered forward speed's noise read from the height, in m/s (NaN before)."""
        return SPEED_NOISE_PER_HEIGHT_NOISE * math.sqrt(self._second_difference_m2 / 6.0)

    def _measure_noise(self, dt: float, height_m: float) -> None:
        """Fold one height into the noise estimate and the speed peaks' hysteresis."""
        last, before = self._heights
        self._heights = (height_m, last)
        if not (math.isfinite(last) and math.isfinite(before)):
            return
        second = height_m - 2.0 * last + before
        if math.isfinite(self._second_difference_m2):
            keep = math.exp(-dt / self.config.noise_time_constant_s)
            self._second_difference_m2 = keep * self._second_difference_m2 + (1.0 - keep) * (
                second * second
            )
        else:
            self._second_difference_m2 = second * second
        self._speed.hysteresis = max(
            self.config.min_speed_swing_mps, self.config.noise_sigmas * self.speed_noise_mps
        )

    def _update_speed(
        self, time_s: float, dt: float, keep: float, velocity: tuple[float, float]
    ) -> None:
        """Low-pass the speed along the direction of travel and record its peaks."""
        vx, vy = float(velocity[0]), float(velocity[1])
        if not (math.isfinite(vx) and math.isfinite(vy)):
            return
        turn = math.exp(-dt / self.config.direction_time_constant_s)
        dx = turn * self._direction[0] + (1.0 - turn) * vx
        dy = turn * self._direction[1] + (1.0 - turn) * vy
        self._direction = (dx, dy)
        norm = math.hypot(dx, dy)
        forward = (vx * dx + vy * dy) / norm if norm > 1e-9 else 0.0
        if not math.isfinite(self._speed_first):
            self._speed_first = self._speed_second = forward
        self._speed_first = keep * self._speed_first + (1.0 - keep) * forward
        self._speed_second = keep * self._speed_second + (1.0 - keep) * self._speed_first
        peak = self._speed.high(time_s, self._speed_second)
        if math.isfinite(peak):
            self._peaks.append(peak)


class _Extrema:
    """Highs of a signal, with hysteresis: a high counts once the signal fell that much.

    It alternates between seeking a high and seeking a low: a low ends once the
    signal has risen ``hysteresis`` above it, a high once it has fallen that much.
    """

    def __init__(self, hysteresis: float) -> None:
        self.hysteresis = hysteresis
        self._rising = True
        self._best = -math.inf
        self._best_time_s = math.nan
        self._low = math.inf

    def seek_low(self, value: float) -> None:
        """Start by seeking a low from ``value`` (the first high comes after it)."""
        self._rising, self._low = False, value

    def high(self, time_s: float, value: float) -> float:
        """Take one sample; the time of a high just confirmed, else NaN."""
        if self._rising:
            if value > self._best:
                self._best, self._best_time_s = value, time_s
            elif value <= self._best - self.hysteresis:
                self._rising, self._low = False, value
                return self._best_time_s
        else:
            if value < self._low:
                self._low = value
            elif value >= self._low + self.hysteresis:
                self._rising, self._best, self._best_time_s = True, value, time_s
        return math.nan
