"""SPEC §7 reference estimator and contact stability (footfall.evaluation.reference)."""

from __future__ import annotations

import numpy as np
import pytest

from footfall.evaluation.reference import (
    contact_stability,
    reference_com_acceleration,
    reference_zmp,
)

SQUARE = np.array([[-0.1, -0.1], [0.1, -0.1], [0.1, 0.1], [-0.1, 0.1]])


@pytest.mark.parametrize("rate", [30.0, 100.0, 120.0])
def test_sinusoid_acceleration_without_phase_lag(rate: float) -> None:
    times = np.arange(int(10 * rate)) / rate
    omega = 2 * np.pi * 1.0
    positions = np.zeros((len(times), 3))
    positions[:, 1] = 0.03 * np.sin(omega * times)
    acceleration = reference_com_acceleration(times, positions)
    expected = -0.03 * omega**2 * np.sin(omega * times)
    interior = (times > 1.0) & (times < 9.0)
    # Butterworth gain at 1 Hz (|H|^2 of a 6 Hz 2nd order: 0.9992) and zero phase.
    np.testing.assert_allclose(acceleration[interior, 1], expected[interior], atol=0.012)
    assert np.abs(acceleration[:, [0, 2]]).max() < 1e-9


def test_high_frequency_noise_is_suppressed() -> None:
    times = np.arange(1000) / 100.0
    positions = np.zeros((1000, 3))
    positions[:, 0] = 0.002 * np.sin(2 * np.pi * 20.0 * times)  # 20 Hz jitter
    acceleration = reference_com_acceleration(times, positions)
    raw_peak = 0.002 * (2 * np.pi * 20.0) ** 2
    assert np.abs(acceleration[100:-100, 0]).max() < 0.02 * raw_peak


def test_nan_rows_are_interpolated_and_other_rates_accepted() -> None:
    times = np.arange(300) / 60.0 + 0.003
    positions = np.stack((0.5 * times**2, np.zeros_like(times), np.ones_like(times)), axis=1)
    positions[100:103] = np.nan
    acceleration = reference_com_acceleration(times, positions)
    assert np.isfinite(acceleration).all()
    gap = times[101]
    interior = (times > 1.0) & (times < 4.0) & (np.abs(times - gap) > 0.3)
    np.testing.assert_allclose(acceleration[interior, 0], 1.0, atol=0.02)


def test_short_input_and_validation() -> None:
    np.testing.assert_array_equal(
        reference_com_acceleration(np.array([0.0, 0.01]), np.zeros((2, 3))), 0.0
    )
    with pytest.raises(ValueError, match=r"waist_positions: expected shape \(3, 3\), got \(3, 2\)"):
        reference_com_acceleration(np.arange(3.0), np.zeros((3, 2)))
    with pytest.raises(ValueError, match="times: expected finite, strictly increasing times"):
        reference_com_acceleration(np.array([0.0, 0.0, 1.0]), np.zeros((3, 3)))


def test_reference_zmp_of_a_still_waist_is_below_it() -> None:
    times = np.arange(200) / 100.0
    positions = np.tile([0.3, -0.2, 0.9], (200, 1))
    zmp = reference_zmp(times, positions, ground_z=0.0)
    np.testing.assert_allclose(zmp, np.tile([0.3, -0.2], (200, 1)), atol=1e-9)


def test_contact_stability_counts_strictly_inside() -> None:
    zmp = np.array([[0.0, 0.0], [0.1, 0.0], [0.5, 0.0], [np.nan, 0.0], [0.0, 0.0], [0.0, 0.0]])
    polygons = [SQUARE, SQUARE, SQUARE, SQUARE, np.empty((0, 2)), SQUARE[:2]]
    # Inside: tick 0 only (tick 1 on the edge is not strictly inside).
    assert contact_stability(zmp, polygons) == pytest.approx(1 / 6)
    valid = np.array([True, True, False, False, False, False])
    assert contact_stability(zmp, polygons, valid) == pytest.approx(0.5)
    assert np.isnan(contact_stability(zmp, polygons, np.zeros(6, dtype=bool)))


def test_contact_stability_validation() -> None:
    with pytest.raises(
        ValueError, match=r"support_polygons: expected 2 polygons \(one per tick\), got 1"
    ):
        contact_stability(np.zeros((2, 2)), [SQUARE])
    with pytest.raises(ValueError, match=r"zmp: expected shape \(T, 2\), got \(2, 3\)"):
        contact_stability(np.zeros((2, 3)), [SQUARE, SQUARE])
    with pytest.raises(
        ValueError, match=r"support_polygons\[0\]: expected shape \(K, 2\), got \(4, 3\)"
    ):
        contact_stability(np.zeros((1, 2)), [np.zeros((4, 3))])
    with pytest.raises(ValueError, match=r"valid: expected shape \(1,\), got \(2,\)"):
        contact_stability(np.zeros((1, 2)), [SQUARE], np.ones(2, dtype=bool))


def test_zero_area_support_is_outside_but_a_clockwise_one_is_an_error() -> None:
    zmp = np.zeros((2, 2))
    flat = np.array([[-1.0, 0.0], [0.0, 0.0], [1.0, 0.0]])  # collinear soles: no area
    assert contact_stability(zmp, [SQUARE, flat]) == 0.5
    with pytest.raises(
        ValueError,
        match=r"^support_polygons\[1\]: vertices: expected counter-clockwise vertices, got "
        r"clockwise order$",
    ):
        contact_stability(zmp, [SQUARE, SQUARE[::-1]])  # silently "outside" before
