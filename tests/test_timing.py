from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad

from footfall.solver.timing import (
    index_at_time,
    node_times,
    partition_from_delta,
    phi_at,
    switch_time,
    time_at,
    uniform_partition,
)

PROPERTY = settings(max_examples=40, derandomize=True, deadline=None)


def random_solution(seed: int, n: int = 10) -> tuple[np.ndarray, np.ndarray]:
    """A φ with λ_j in [3, 25] on a random (non-uniform) partition."""
    rng = np.random.default_rng(seed)
    delta = rng.uniform(0.2, 1.0, n)
    delta /= delta.sum()
    grid = partition_from_delta(delta)
    phi = np.concatenate(([0.0], np.cumsum(rng.uniform(3.0, 25.0, n) * delta)))
    return phi, grid


def integrated_time(s: float, phi: np.ndarray, grid: np.ndarray) -> float:
    """t(s) = ∫_s^1 ds' / (s' ω(s')) = ∫_s^1 ds' / sqrt(φ(s')), by quadrature.

    Integrated in u = -ln s' (ds' = -s' du), where the integrand s'/sqrt(φ(s'))
    stays bounded even as s -> 0 (φ ~ λ_0 s² there).
    """
    breaks = [-math.log(value) for value in grid[::-1] if s < value < 1.0]
    edges = [0.0, *breaks, -math.log(s)]

    def integrand(u: float) -> float:
        point = math.exp(-u)
        return point / math.sqrt(float(phi_at(point, phi, grid)))

    return sum(
        quad(integrand, a, b, epsabs=1e-13, epsrel=1e-12)[0]
        for a, b in zip(edges[:-1], edges[1:], strict=True)
    )


def test_uniform_partition_and_its_grid() -> None:
    delta = uniform_partition(4)
    np.testing.assert_allclose(delta, [1 / 16, 3 / 16, 5 / 16, 7 / 16])
    np.testing.assert_allclose(partition_from_delta(delta), [0, 0.25, 0.5, 0.75, 1.0])


def test_partition_rejects_bad_delta() -> None:
    with pytest.raises(ValueError, match=r"^delta: expected increments summing to 1, got a sum"):
        partition_from_delta(np.array([0.2, 0.2]))
    with pytest.raises(ValueError, match=r"^delta: expected positive finite increments, got"):
        partition_from_delta(np.array([1.2, -0.2]))
    with pytest.raises(ValueError, match=r"^n: expected an integer >= 2, got 1$"):
        uniform_partition(1)


@PROPERTY
@given(st.integers(0, 10_000), st.floats(0.005, 0.999))
def test_closed_form_time_agrees_with_numerical_integration(seed: int, s: float) -> None:
    phi, grid = random_solution(seed)
    assert float(time_at(s, phi, grid)) == pytest.approx(integrated_time(s, phi, grid), rel=1e-9)


@PROPERTY
@given(st.integers(0, 10_000), st.floats(0.001, 1.0))
def test_index_at_time_inverts_time_at(seed: int, s: float) -> None:
    phi, grid = random_solution(seed)
    t = time_at(s, phi, grid)
    assert float(index_at_time(t, phi, grid)) == pytest.approx(s, rel=1e-9, abs=1e-12)


def test_node_times_batch_and_limits() -> None:
    first, grid = random_solution(1)
    second, _ = random_solution(2)
    second = np.concatenate(([0.0], np.cumsum(np.diff(second)[::-1])))  # any other φ
    batch = node_times(np.stack((first, second)), grid)
    np.testing.assert_allclose(batch[0], node_times(first, grid))
    assert batch[0, -1] == 0.0 and math.isinf(batch[0, 0])
    assert np.all(np.diff(batch[0, 1:]) < 0.0)
    assert math.isinf(float(time_at(0.0, first, grid)))


def test_constant_omega_segment_uses_the_linear_limit() -> None:
    # λ_1 = 0 on the top segment: s ω(s) constant, t = (1 - s)/sqrt(φ)
    grid = np.array([0.0, 0.5, 1.0])
    phi = np.array([0.0, 10.0 * 0.25, 10.0 * 0.25])
    assert float(time_at(0.75, phi, grid)) == pytest.approx(0.25 / math.sqrt(2.5), rel=1e-12)
    assert float(index_at_time(0.25 / math.sqrt(2.5), phi, grid)) == pytest.approx(0.75)


@PROPERTY
@given(st.integers(0, 10_000), st.floats(0.05, 0.95), st.floats(0.01, 0.99))
def test_switch_time_is_where_the_zmp_weight_reaches_one_minus_mu(
    seed: int, alpha: float, fraction: float
) -> None:
    phi, grid = random_solution(seed)
    t_c = float(switch_time(phi, grid, alpha, fraction))
    s_c = float(index_at_time(t_c, phi, grid))
    weight = (math.sqrt(float(phi_at(s_c, phi, grid))) / math.sqrt(phi[-1])) ** (
        alpha / (1 - alpha)
    )
    assert weight == pytest.approx(1.0 - fraction, rel=1e-8, abs=1e-12)
    assert t_c == pytest.approx(integrated_time(s_c, phi, grid), rel=1e-8)


def test_switch_time_limits_and_batch() -> None:
    phi, grid = random_solution(3)
    assert float(switch_time(phi, grid, 1.0, 0.3)) == 0.0  # α = 1: the ZMP jumps at once
    assert math.isinf(float(switch_time(phi, grid, 0.5, 1.0)))  # never leaves the support
    batch = switch_time(np.stack((phi, phi)), grid, np.array([0.3, 0.7]), np.array([0.5, 0.5]))
    assert batch[0] == pytest.approx(float(switch_time(phi, grid, 0.3, 0.5)))
    assert batch[1] == pytest.approx(float(switch_time(phi, grid, 0.7, 0.5)))
    assert batch[0] > batch[1]  # a smaller α keeps the ZMP back longer
