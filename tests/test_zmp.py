from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad

from footfall.solver.timing import partition_from_delta, phi_at, uniform_partition
from footfall.solver.zmp import (
    capture_point,
    final_zmp,
    measured_zmp,
    zmp_along_plan,
    zmp_shape,
)

G = 9.81
PROPERTY = settings(max_examples=40, derandomize=True, deadline=None)
small = st.floats(-1.0, 1.0, allow_nan=False)


@PROPERTY
@given(
    st.tuples(small, small, st.floats(0.5, 1.2)),
    st.tuples(small, small),
    st.floats(3.0, 20.0),
    st.floats(-0.3, 0.3),
)
def test_measured_zmp_recovers_the_zmp_of_an_ipm_motion(
    com: tuple[float, float, float],
    zmp: tuple[float, float],
    stiffness: float,
    ground: float,
) -> None:
    position = np.array(com) + np.array([0.0, 0.0, ground])
    contact = np.array([zmp[0], zmp[1], ground])
    acceleration = stiffness * (position - contact) + np.array([0.0, 0.0, -G])
    np.testing.assert_allclose(measured_zmp(position, acceleration, ground), zmp, atol=1e-12)


def test_measured_zmp_of_a_static_com_is_below_it_and_broadcasts() -> None:
    positions = np.array([[0.1, 0.2, 1.0], [0.3, -0.1, 0.9]])
    result = measured_zmp(positions, np.zeros((2, 3)), np.array([0.0, 0.1]))
    np.testing.assert_allclose(result, positions[:, :2])


def test_measured_zmp_is_nan_without_a_pushing_contact() -> None:
    positions = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, -0.1], [0.0, np.nan, 1.0]])
    accelerations = np.array([[1.0, 0.0, -G - 1.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    assert np.all(np.isnan(measured_zmp(positions, accelerations, 0.0)))


def test_measured_zmp_of_one_sample_equals_the_vectorized_path() -> None:
    # the client's per-tick path (plain floats) against the array path, bit for
    # bit, including samples with no physical ZMP
    rng = np.random.default_rng(3)
    positions = rng.uniform(-1.0, 1.5, (400, 3))
    accelerations = rng.normal(0.0, 6.0, (400, 3))
    accelerations[:40, 2] = -G - rng.uniform(0.0, 5.0, 40)  # no pushing force
    positions[40:50, 2] = rng.uniform(-0.5, 0.0, 10)  # CoM below the ground
    positions[50, 0] = np.nan
    accelerations[51, 1] = np.inf
    accelerations[52, 2] = np.inf
    for ground in (0.0, 0.1, 1):
        batched = measured_zmp(positions, accelerations, ground)
        one = np.array([measured_zmp(p, a, ground) for p, a in zip(positions, accelerations,
                                                                    strict=True)])
        assert np.array_equal(one, batched, equal_nan=True)
        assert np.isnan(one).any() and np.isfinite(one).any()


def test_measured_zmp_rejects_bad_shapes_and_gravity() -> None:
    message = r"^com_position: expected shape \(\.\.\., 3\), got \(2,\)$"
    with pytest.raises(ValueError, match=message):
        measured_zmp(np.zeros(2), np.zeros(3), 0.0)
    with pytest.raises(ValueError, match=r"^g: expected a positive gravity in m/s\^2, got 0\.0$"):
        measured_zmp(np.zeros(3), np.zeros(3), 0.0, g=0.0)


@PROPERTY
@given(st.tuples(small, small, st.floats(0.5, 1.2)), st.tuples(small, small, small))
def test_alpha_one_with_the_lipm_omega_is_the_capture_point(
    com: tuple[float, float, float], velocity: tuple[float, float, float]
) -> None:
    omega = math.sqrt(G / com[2])
    rng = np.random.default_rng(0)
    any_zmp = rng.uniform(-1, 1, 2)
    expected = np.array(com[:2]) + np.array(velocity[:2]) / omega
    np.testing.assert_allclose(final_zmp(any_zmp, com, velocity, 1.0, omega), expected)
    np.testing.assert_allclose(capture_point(com, velocity, omega), expected)
    # and the limit α -> 1 tends to it
    near = final_zmp(any_zmp, com, velocity, 1.0 - 1e-9, omega)
    np.testing.assert_allclose(near, expected, atol=1e-7)


@PROPERTY
@given(st.integers(0, 1000), st.floats(0.1, 0.9))
def test_final_zmp_satisfies_the_horizontal_boundedness_integral(seed: int, alpha: float) -> None:
    rng = np.random.default_rng(seed)
    delta = uniform_partition(10)
    grid = partition_from_delta(delta)
    phi = np.concatenate(([0.0], np.cumsum(rng.uniform(6.0, 20.0, 10) * delta)))
    omega_i = math.sqrt(phi[-1])
    initial, com = rng.uniform(-0.5, 0.5, 2), rng.uniform(-0.5, 0.5, 2)
    velocity = rng.normal(0, 1, 2)
    final = final_zmp(initial, com, velocity, alpha, omega_i)
    # ∫_0^1 r(s) d(s ω(s)) = ω_i c_i + ċ_i, by quadrature over s in each segment

    def integrand(s: float, axis: int) -> float:
        value = float(phi_at(s, phi, grid))
        s_omega = math.sqrt(max(value, 0.0))
        derivative = (phi[1:] - phi[:-1]) / delta  # dφ/d(s²) = λ_j
        j = min(max(int(np.searchsorted(grid, s)) - 1, 0), 9)
        d_s_omega = derivative[j] * s / s_omega if s_omega > 0 else math.sqrt(derivative[0])
        return float(zmp_along_plan(s_omega, omega_i, alpha, initial, final)[axis]) * d_s_omega

    for axis in range(2):
        total = sum(
            quad(integrand, grid[j], grid[j + 1], args=(axis,), limit=200, epsabs=1e-12)[0]
            for j in range(10)
        )
        assert total == pytest.approx(omega_i * com[axis] + velocity[axis], abs=1e-7)


def test_zmp_along_plan_runs_from_initial_to_final() -> None:
    initial, final = np.array([0.0, 0.0]), np.array([0.4, 0.1])
    np.testing.assert_allclose(zmp_along_plan(3.0, 3.0, 0.6, initial, final), initial)
    np.testing.assert_allclose(zmp_along_plan(0.0, 3.0, 0.6, initial, final), final)
    weights = zmp_shape(np.linspace(0.0, 3.0, 7), 3.0, 0.6)
    assert np.all(np.diff(weights) > 0.0)
    # α = 1: the ZMP jumps to r_f at once
    assert zmp_shape(np.array([2.999, 3.0]), 3.0, 1.0).tolist() == [0.0, 1.0]


@pytest.mark.parametrize("speed", [0.6, 1.0, 1.5])
@pytest.mark.parametrize("period", [0.45, 0.55, 0.7])
def test_feet_placed_by_the_steady_gait_offset_walk_a_periodic_gait(speed, period):
    """Linear IPM, ZMP on the stance foot for T: each landing keeps ξ - p the same."""
    from footfall.solver.zmp import steady_gait_offset

    omega, width = math.sqrt(9.81 / 0.9), 0.12
    growth = math.exp(omega * period)
    foot = np.array([0.0, -width / 2])  # right foot down at t = 0
    xi = foot + np.array([speed * period / (growth - 1.0), width / (growth + 1.0)])
    feet, offsets = [foot], []
    for step in range(12):
        xi = foot + (xi - foot) * growth  # the DCM diverges from the stance foot over T
        side = 1 if step % 2 == 0 else -1  # left, right, ...
        foot = xi + steady_gait_offset(np.array([speed, 0.0]), omega, period, width, 0.0, side)
        feet.append(foot)
        offsets.append(xi - foot)
    feet_array = np.array(feet)
    assert np.diff(feet_array[:, 0]) == pytest.approx(np.full(12, speed * period))
    assert np.abs(np.diff(feet_array[:, 1])) == pytest.approx(np.full(12, width))
    forward = [offset[0] for offset in offsets]
    assert forward == pytest.approx([speed * period / (growth - 1.0)] * 12)


def test_the_steady_gait_offset_is_behind_and_outward_and_zero_at_rest():
    from footfall.solver.zmp import steady_gait_offset

    offset = steady_gait_offset(np.array([0.0, 1.2]), 3.3, 0.55, 0.12, math.pi / 2, 1)
    assert offset[1] < -0.1  # behind the DCM along +y
    assert offset[0] < 0.0  # heading +y: the left foot lands outward, toward -x
    assert steady_gait_offset(np.zeros(2), 3.3, 0.55, 0.12, 0.0, 1) == pytest.approx([0, 0])


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_pendulum_ahead_integrates_the_linear_pendulum(seed):
    from scipy.integrate import solve_ivp

    from footfall.solver.zmp import pendulum_ahead

    rng = np.random.default_rng(seed)
    com, velocity, zmp = rng.normal(0, 0.1, 2), rng.normal(0, 1.0, 2), rng.normal(0, 0.1, 2)
    omega, dt = 3.3, 0.35

    def dynamics(_, state):
        return np.concatenate([state[2:], omega**2 * (state[:2] - zmp)])

    solution = solve_ivp(dynamics, (0.0, dt), np.concatenate([com, velocity]),
                         rtol=1e-10, atol=1e-12)
    position, speed = pendulum_ahead(com, velocity, zmp, omega, dt)
    assert position == pytest.approx(solution.y[:2, -1], abs=1e-7)
    assert speed == pytest.approx(solution.y[2:, -1], abs=1e-7)
    xi, xi_ahead = com + velocity / omega, position + speed / omega
    assert xi_ahead - zmp == pytest.approx((xi - zmp) * math.exp(omega * dt))
    still = pendulum_ahead(com, velocity, zmp, omega, 0.0)
    assert still[0] == pytest.approx(com) and still[1] == pytest.approx(velocity)
