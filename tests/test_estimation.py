"""Causal CoM and heading estimation (footfall.client.estimation): lag, accuracy, robustness."""

from __future__ import annotations

import numpy as np
import pytest

from footfall.client.estimation import ComEstimator, HeadingEstimator, heading_from_quaternion
from footfall.client.sources.rotations import (
    quaternion_from_axis_angle,
    quaternion_multiply,
    yaw_quaternion,
)
from footfall.client.sources.synthetic import SyntheticOptions, generate

RATE = 100.0


def _run(estimator: ComEstimator, times: np.ndarray, positions: np.ndarray) -> np.ndarray:
    out = np.empty((len(times), 3, 3))
    for k, (t, p) in enumerate(zip(times, positions, strict=True)):
        estimate = estimator.update(float(t), p)
        out[k] = estimate.position, estimate.velocity, estimate.acceleration
    return out


def _measured_lag(signal: np.ndarray, reference: np.ndarray, times: np.ndarray, f: float) -> float:
    """Delay of ``signal`` behind ``reference`` (both sinusoids of frequency f), in s."""
    basis = np.stack((np.sin(2 * np.pi * f * times), np.cos(2 * np.pi * f * times)), axis=1)
    (a, b), *_ = np.linalg.lstsq(basis, signal, rcond=None)
    (c, d), *_ = np.linalg.lstsq(basis, reference, rcond=None)
    phase = np.angle(complex(c, d) / complex(a, b))
    return float(phase / (2 * np.pi * f))


@pytest.mark.parametrize("frequency", [1.0, 2.0])
def test_lag_measured_on_a_sinusoid_matches_the_stated_lag(frequency: float) -> None:
    estimator = ComEstimator(rate_hz=RATE)
    times = np.arange(1000) / RATE
    omega = 2 * np.pi * frequency
    amplitude = 0.02
    positions = np.zeros((len(times), 3))
    positions[:, 0] = amplitude * np.sin(omega * times)
    states = _run(estimator, times, positions)[500:]
    t = times[500:]
    velocity_lag = _measured_lag(
        states[:, 1, 0], amplitude * omega * np.cos(omega * t), t, frequency
    )
    acceleration_lag = _measured_lag(
        states[:, 2, 0], -amplitude * omega**2 * np.sin(omega * t), t, frequency
    )
    stated = estimator.lag_s(frequency)
    assert abs(velocity_lag - stated[1]) < 5e-4
    assert abs(acceleration_lag - stated[2]) < 5e-4
    # The docstring's figures: velocity 2 ms (1 Hz) / 6 ms (2 Hz), acceleration 49 ms.
    assert velocity_lag == pytest.approx({1.0: 0.0016, 2.0: 0.0059}[frequency], abs=5e-4)
    assert acceleration_lag == pytest.approx(0.049, abs=2e-3)


def test_constant_acceleration_is_followed_without_error() -> None:
    times = np.arange(300) / RATE
    positions = np.stack((0.5 * 2.0 * times**2, 1.5 * times, np.full_like(times, 0.9)), axis=1)
    states = _run(ComEstimator(), times, positions)
    np.testing.assert_allclose(states[-1, 2], [2.0, 0.0, 0.0], atol=1e-3)
    np.testing.assert_allclose(states[-1, 1], [2.0 * times[-1], 1.5, 0.0], atol=1e-3)
    np.testing.assert_allclose(states[-1, 0], positions[-1], atol=1e-4)


def test_noise_on_acceleration_is_bounded() -> None:
    rng = np.random.default_rng(0)
    times = np.arange(2000) / RATE
    positions = rng.normal(0.0, 0.001, (len(times), 3))
    states = _run(ComEstimator(measurement_noise_m=0.001), times, positions)[300:]
    assert np.std(states[:, 2]) < 0.7
    assert np.std(states[:, 1]) < 0.05


def test_bad_samples_never_raise() -> None:
    estimator = ComEstimator()
    first = estimator.update(0.0, np.array([0.0, 0.0, 1.0]))
    repeated = estimator.update(0.0, np.array([5.0, 0.0, 1.0]))
    np.testing.assert_array_equal(first.position, repeated.position)
    estimator.update(0.01, np.array([0.01, 0.0, 1.0]))
    missing = estimator.update(0.02, np.array([np.nan, 0.0, 1.0]))
    assert np.isfinite(missing.position).all() and missing.time_s == 0.02
    assert estimator.update(np.nan, np.zeros(3)).time_s == 0.02
    with pytest.raises(ValueError, match=r"waist_position: expected shape \(3,\), got \(2,\)"):
        estimator.update(0.03, np.zeros(2))
    with pytest.raises(ValueError, match="rate_hz: expected a finite value > 0, got 0"):
        ComEstimator(rate_hz=0)


def test_reset_starts_from_rest() -> None:
    estimator = ComEstimator()
    for k in range(10):
        estimator.update(k / RATE, np.array([k * 0.01, 0.0, 0.0]))
    estimator.reset()
    estimate = estimator.update(1.0, np.array([3.0, 0.0, 0.0]))
    np.testing.assert_array_equal(estimate.velocity, 0.0)
    np.testing.assert_array_equal(estimate.position, [3.0, 0.0, 0.0])


@pytest.mark.parametrize("yaw", [0.0, 0.7, -2.5, 3.0])
def test_heading_from_quaternion_yaw_and_pitched_forward(yaw: float) -> None:
    assert heading_from_quaternion(yaw_quaternion(yaw)) == pytest.approx(yaw, abs=1e-12)
    bent = quaternion_multiply(
        yaw_quaternion(yaw), quaternion_from_axis_angle(np.array([0.0, 1.0, 0.0]), np.radians(85))
    )
    assert heading_from_quaternion(bent) == pytest.approx(yaw, abs=1e-9)


def test_heading_from_quaternion_bad_input() -> None:
    assert np.isnan(heading_from_quaternion(np.full(4, np.nan)))
    with pytest.raises(ValueError, match=r"q: expected shape \(4,\), got \(3,\)"):
        heading_from_quaternion(np.zeros(3))


def _heading_errors(recording, use_orientations: bool) -> np.ndarray:  # type: ignore[no-untyped-def]
    estimator = HeadingEstimator()
    truth = HeadingEstimator()
    errors = []
    for frame in recording.frames():
        orientations = frame.orientations if use_orientations else None
        heading = estimator.update(frame.time_s, frame.positions, orientations)
        reference = truth.update(frame.time_s, frame.positions, frame.orientations)
        errors.append(np.angle(np.exp(1j * (heading - reference))))
    return np.degrees(np.abs(np.array(errors)))


def test_heading_estimator_names_the_malformed_input() -> None:
    estimator = HeadingEstimator()
    positions = np.zeros((4, 3))
    with pytest.raises(ValueError, match=r"^orientations: expected shape \(4, 4\), got \(4, 3\)$"):
        estimator.update(0.0, positions, np.zeros((4, 3)))
    with pytest.raises(ValueError, match=r"^velocity: expected shape \(3,\), got \(2,\)$"):
        estimator.update(0.0, positions, velocity=np.zeros(2))
    with pytest.raises(
        ValueError, match="^initial_heading: expected a finite angle in rad, got nan$"
    ):
        HeadingEstimator(initial_heading=float("nan"))


def test_heading_from_positions_follows_the_figure8() -> None:
    # The closed-form walk: its pelvis heading is the path tangent. (The default
    # inverted-pendulum walk sways the CoM sideways each step, and the travel
    # direction with it: median 6.3 deg, p95 17 deg from positions alone.)
    recording = generate("figure8", SyntheticOptions(duration_s=20.0, model="kinematic"))
    errors = _heading_errors(recording, use_orientations=False)
    assert np.median(errors) < 6.0 and np.percentile(errors, 95) < 15.0


def test_heading_standing_at_a_bench_rotated() -> None:
    recording = generate("standing", SyntheticOptions(duration_s=5.0))
    angle = np.radians(90.0)
    rotation = np.array(
        [[np.cos(angle), -np.sin(angle), 0], [np.sin(angle), np.cos(angle), 0], [0, 0, 1]]
    )
    estimator = HeadingEstimator()
    for t, positions in zip(recording.times, recording.positions @ rotation.T, strict=True):
        heading = estimator.update(float(t), positions)
    assert np.degrees(heading) == pytest.approx(90.0, abs=10.0)


def test_heading_walking_backwards_keeps_facing_forward() -> None:
    estimator = HeadingEstimator(initial_heading=0.0)
    for k in range(300):
        t = k / RATE
        pelvis = np.array([-1.0 * t, 0.0, 0.9])
        positions = np.stack(
            (pelvis + [0.05, 0, 0.75], pelvis + [0, 0.25, 0], pelvis + [0, -0.25, 0], pelvis)
        )
        heading = estimator.update(t, positions)
    assert abs(heading) < np.radians(5.0)


@pytest.mark.parametrize(
    ("jerk_density", "lag_s", "noise"),
    [(10.0, 0.060, 0.33), (30.0, 0.049, 0.53), (100.0, 0.039, 0.87), (300.0, 0.032, 1.36)],
)
def test_documented_lag_noise_trade_off(jerk_density: float, lag_s: float, noise: float) -> None:
    estimator = ComEstimator(jerk_density=jerk_density)
    for frequency in (1.0, 2.0):
        assert estimator.lag_s(frequency)[2] == pytest.approx(lag_s, abs=0.002)
    rng = np.random.default_rng(0)
    times = np.arange(3000) / RATE
    states = _run(estimator, times, rng.normal(0.0, 0.001, (len(times), 3)))[500:]
    assert np.std(states[:, 2]) == pytest.approx(noise, rel=0.1)
