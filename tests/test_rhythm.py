"""The operator's step rhythm read from the waist's bob."""

from __future__ import annotations

import math

import numpy as np
import pytest

from footfall.client.estimation import ComEstimator
from footfall.client.rhythm import SPEED_NOISE_PER_HEIGHT_NOISE, Rhythm, RhythmConfig

RATE = 100.0


def bob(period_s: float, seconds: float, amplitude_m: float = 0.02, noise_m: float = 0.0,
        seed: int = 0, phase_s: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """A walking waist height: lowest at ``phase_s + k * period_s``."""
    times = np.arange(0.0, seconds, 1.0 / RATE)
    heights = 0.9 - amplitude_m * np.cos(2.0 * math.pi * (times - phase_s) / period_s)
    heights += np.random.default_rng(seed).normal(0.0, noise_m, times.shape)
    return times, heights


def fed(times: np.ndarray, heights: np.ndarray, config: RhythmConfig | None = None,
        velocities: np.ndarray | None = None) -> Rhythm:
    rhythm = Rhythm(config)
    for index, (time_s, height) in enumerate(zip(times, heights, strict=True)):
        velocity = None if velocities is None else tuple(velocities[index])
        rhythm.update(float(time_s), float(height), velocity)
    return rhythm


def surging(times: np.ndarray, period_s: float, strike_s: float, heading: float,
            speed_mps: float = 1.0, surge_mps: float = 0.08) -> np.ndarray:
    """``(T, 2)`` waist velocity along ``heading``: fastest at each heel strike, slowest between."""
    forward = speed_mps + surge_mps * np.cos(2.0 * math.pi * (times - strike_s) / period_s)
    return forward[:, None] * np.array([math.cos(heading), math.sin(heading)])


@pytest.mark.parametrize("period", [0.45, 0.55, 0.7])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_period_and_the_heel_strikes_of_a_bobbing_waist(period, seed):
    times, heights = bob(period, 6.0, noise_m=0.001, seed=seed, phase_s=0.13)
    rhythm = fed(times, heights)
    assert rhythm.period_s == pytest.approx(period, abs=0.03)
    # the heel strike is the waist's low point, the filters' lag taken off
    lows = 0.13 + period * np.arange(20)
    assert np.min(np.abs(lows - rhythm.last_contact_s)) < 0.03
    assert rhythm.walking(float(times[-1]))


@pytest.mark.parametrize("heading", [0.0, 2.0])
@pytest.mark.parametrize("late_low_s", [0.0, 0.12])
def test_the_heel_strike_is_the_forward_speed_peak_where_the_waist_low_comes_late(
    heading, late_low_s
):
    """A long double support: the pelvis sinks on after the strike, its speed peaks at it."""
    period, strike = 0.55, 0.13
    times, heights = bob(period, 6.0, phase_s=strike + late_low_s)
    velocities = surging(times, period, strike, heading)
    rhythm = fed(times, heights, velocities=velocities)
    strikes = strike + period * np.arange(20)
    assert rhythm.period_s == pytest.approx(period, abs=0.03)
    assert np.min(np.abs(strikes - rhythm.last_contact_s)) < 0.03
    # the height alone puts the strike at the low
    alone = fed(times, heights)
    assert np.min(np.abs(strikes + late_low_s - alone.last_contact_s)) < 0.03


def tracked(period_s: float, strike_s: float, seconds: float, noise_m: float, seed: int,
            late_low_s: float = 0.12, surge_mps: float = 0.08,
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Times, heights and velocities of a surging, bobbing waist as the client's filter gives them.

    Positions with white tracking noise go through ``ComEstimator`` (100 Hz),
    as in the avatar; the waist is lowest ``late_low_s`` after each strike.
    """
    times = np.arange(0.0, seconds, 1.0 / RATE)
    phase = 2.0 * math.pi * (times - strike_s) / period_s
    forward = 1.0 * times + surge_mps * period_s / (2.0 * math.pi) * np.sin(phase)
    height = 0.9 - 0.02 * np.cos(2.0 * math.pi * (times - strike_s - late_low_s) / period_s)
    positions = np.column_stack([forward, np.zeros_like(times), height])
    positions += np.random.default_rng(seed).normal(0.0, noise_m, positions.shape)
    estimator = ComEstimator()
    estimates = [estimator.update(float(t), p) for t, p in zip(times, positions, strict=True)]
    filtered = np.array([e.position for e in estimates])
    return times, filtered[:, 2], np.array([e.velocity[:2] for e in estimates])


def test_the_speed_noise_gain_is_that_of_the_clients_filters():
    """SPEED_NOISE_PER_HEIGHT_NOISE against ComEstimator and the rhythm's two low-passes.

    A tracker standing still with white noise in every axis: the filtered speed's
    spread per unit of the height's noise, and the rhythm's own reading of it.
    """
    times = np.arange(0.0, 40.0, 1.0 / RATE)
    for noise_m in (0.001, 0.01):
        positions = np.column_stack([times, np.zeros_like(times), np.full_like(times, 0.9)])
        positions += np.random.default_rng(4).normal(0.0, noise_m, positions.shape)
        estimator = ComEstimator()
        estimates = [estimator.update(float(t), p) for t, p in zip(times, positions, strict=True)]
        speed = np.array([e.velocity[0] for e in estimates])
        height = np.array([e.position[2] for e in estimates])
        keep = math.exp(-1.0 / RATE / RhythmConfig().time_constant_s)
        first = second = speed[0]
        filtered = []
        for value in speed:
            first = keep * first + (1.0 - keep) * value
            second = keep * second + (1.0 - keep) * first
            filtered.append(second)
        sigma = np.std(np.diff(height[500:], 2)) / math.sqrt(6.0)
        gain = np.std(filtered[500:]) / sigma
        assert gain == pytest.approx(SPEED_NOISE_PER_HEIGHT_NOISE, rel=0.15)
        rhythm = fed(times, height, velocities=np.column_stack([speed, np.zeros_like(speed)]))
        assert rhythm.speed_noise_mps == pytest.approx(np.std(filtered[500:]), rel=0.25)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_tracking_noise_does_not_make_heel_strikes_of_its_own(seed):
    """3 mm of noise on a waist at a steady speed: the strikes stay the lows (seeds 0-2).

    The speed has no peaks of its own here; without the noise's share of the
    hysteresis (``noise_sigmas=0``) the noise's peaks near each low are taken
    for heel strikes, up to half a period away.
    """
    period, strike = 0.55, 0.13
    times, heights, velocities = tracked(
        period, strike, 12.0, 0.003, seed, late_low_s=0.0, surge_mps=0.0
    )
    strikes = strike + period * np.arange(40)
    misses = {}
    for sigmas in (6.0, 0.0):
        rhythm = Rhythm(RhythmConfig(noise_sigmas=sigmas))
        errors = []
        for t, height, velocity in zip(times, heights, velocities, strict=True):
            before = rhythm.last_contact_s
            rhythm.update(float(t), float(height), tuple(velocity))
            if rhythm.last_contact_s != before and math.isfinite(rhythm.last_contact_s):
                errors.append(np.min(np.abs(strikes - rhythm.last_contact_s)))
        assert len(errors) >= 15
        misses[sigmas] = float(np.percentile(errors, 90))
    assert misses[6.0] < 0.03
    assert misses[0.0] > 0.05


def test_without_speed_peaks_the_heel_strike_is_the_waist_low():
    """A steady speed (no surge: a treadmill, a walk in place) leaves the lows in charge."""
    times, heights = bob(0.5, 5.0, phase_s=0.2)
    velocities = np.tile([0.0, 1.0], (len(times), 1))
    rhythm = fed(times, heights, velocities=velocities)
    lows = 0.2 + 0.5 * np.arange(20)
    assert np.min(np.abs(lows - rhythm.last_contact_s)) < 0.03


def test_next_contact_is_the_first_predicted_strike_after_a_time():
    times, heights = bob(0.5, 4.0)
    rhythm = fed(times, heights)
    last, period = rhythm.last_contact_s, rhythm.period_s
    assert rhythm.next_contact(last - 0.1) == last
    assert rhythm.next_contact(last + 0.01) == pytest.approx(last + period)
    assert rhythm.next_contact(last + period + 0.01) == pytest.approx(last + 2 * period)


def test_standing_sway_shows_no_rhythm():
    times, heights = bob(0.5, 6.0, amplitude_m=0.001, noise_m=0.0005)
    rhythm = fed(times, heights)
    assert math.isnan(rhythm.period_s)
    assert math.isnan(rhythm.next_contact(3.0))
    assert not rhythm.walking(6.0)


def test_a_pause_ends_the_rhythm_and_a_new_walk_starts_it_again():
    walk_times, walk_heights = bob(0.5, 3.0)
    rhythm = fed(walk_times, walk_heights)
    assert rhythm.walking(3.0)
    still = np.arange(3.0, 6.0, 1.0 / RATE)
    for time_s in still:
        rhythm.update(float(time_s), 0.88)
    assert not rhythm.walking(6.0)
    again_times, again_heights = bob(0.6, 3.0, phase_s=0.0)
    for time_s, height in zip(again_times + 6.0, again_heights, strict=True):
        rhythm.update(float(time_s), float(height))
    assert rhythm.period_s == pytest.approx(0.6, abs=0.03)


def test_untracked_heights_are_skipped_and_reset_forgets():
    times, heights = bob(0.5, 4.0)
    heights[::7] = np.nan
    rhythm = fed(times, heights)
    assert rhythm.period_s == pytest.approx(0.5, abs=0.03)
    rhythm.reset()
    assert math.isnan(rhythm.period_s) and math.isnan(rhythm.last_contact_s)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"min_dip_m": 0.0}, "min_dip_m: expected a finite value > 0, got 0.0"),
        ({"max_period_s": 0.2}, "max_period_s: expected > min_period_s (0.3), got 0.2"),
        ({"intervals": 0}, "intervals: expected an integer >= 1, got 0"),
        ({"min_speed_swing_mps": -1.0},
         "min_speed_swing_mps: expected a finite value > 0, got -1.0"),
        ({"direction_time_constant_s": math.inf},
         "direction_time_constant_s: expected a finite value > 0, got inf"),
        ({"noise_sigmas": -1.0}, "noise_sigmas: expected a finite value >= 0, got -1.0"),
    ],
)
def test_config_validation(kwargs, message):
    with pytest.raises(ValueError) as error:
        RhythmConfig(**kwargs)
    assert str(error.value) == message
