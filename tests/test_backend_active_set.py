import numpy as np
import pytest
from capture_cases import feasible_problems, load_cps
from hypothesis import HealthCheck, given, settings

from footfall.solver.backends import active_set, fast
from footfall.solver.capture_problem import SCALAR_PARAMETERS, CaptureProblem, derive_numpy, solve


def table_of(problem):
    return np.array([[getattr(problem, name) for name in SCALAR_PARAMETERS]])


def test_numpy_twin_and_compiled_kernel_agree_on_shared_instances(shared_data):
    for record in load_cps(shared_data):
        problem = CaptureProblem.from_params(record["params"])
        compiled = solve(problem, backend="fast")
        twin = solve(problem, backend="numpy")
        assert compiled.status == twin.status, record["id"]
        if np.all(np.isnan(twin.phi)):
            assert np.all(np.isnan(compiled.phi)), record["id"]
            continue
        scale = np.max(np.abs(twin.phi))
        assert np.max(np.abs(compiled.phi - twin.phi)) <= 1e-10 * scale, record["id"]


@settings(
    derandomize=True,
    deadline=None,
    max_examples=40,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
)
@given(feasible_problems())
def test_numpy_twin_and_compiled_kernel_agree_on_random_problems(problem):
    compiled = solve(problem, backend="fast")
    twin = solve(problem, backend="numpy")
    assert compiled.status == twin.status
    assert np.max(np.abs(compiled.phi - twin.phi)) <= 1e-10 * np.max(np.abs(twin.phi))


def test_compiled_check_equals_numpy_check():
    rng = np.random.default_rng(7)
    size, n = 12, 9
    delta = rng.uniform(0.05, 0.2, (size, n))
    table = np.column_stack(
        [
            np.full(size, 9.81),
            rng.uniform(0.0, 2.0, size),
            rng.uniform(15.0, 20.0, size),
            rng.uniform(1.0, 2.0, size),
            rng.uniform(3.0, 4.0, size),
            rng.uniform(0.7, 1.1, size),
            rng.uniform(-0.5, 0.5, size),
            rng.uniform(0.7, 1.1, size),
        ]
    )
    phi = np.concatenate(
        [np.zeros((size, 1)), np.cumsum(delta * rng.uniform(0.0, 25.0, (size, n)), axis=1)],
        axis=1,
    )
    phi[3, 4] = np.nan
    phi[5, 2] = -1.0
    compiled = fast.derive(phi, delta, table)
    assert compiled is not None
    for got, expected in zip(compiled, derive_numpy(phi, delta, table), strict=True):
        np.testing.assert_allclose(got, expected, rtol=1e-13, atol=1e-15, equal_nan=True)


def test_boundedness_derivatives_match_finite_differences():
    rng = np.random.default_rng(3)
    n = 7
    delta = np.diff(np.linspace(0.0, 1.0, n + 1) ** 2)
    problem = active_set._Problem(delta, 9.81, 1.0, 20.0, 2.0, 4.0, 0.9, -0.1, 0.8)
    v = rng.uniform(5.0, 15.0, n - 1)
    b, c, hessian = problem.boundedness_derivatives(v, second=True)
    assert b == pytest.approx(problem.boundedness(v), abs=1e-15)
    step = 1e-5
    for j in range(n - 1):
        up, down = v.copy(), v.copy()
        up[j] += step
        down[j] -= step
        numeric = (problem.boundedness(up) - problem.boundedness(down)) / (2 * step)
        assert c[j] == pytest.approx(numeric, rel=1e-6, abs=1e-12)
        _, c_up, _ = problem.boundedness_derivatives(up, second=False)
        _, c_down, _ = problem.boundedness_derivatives(down, second=False)
        np.testing.assert_allclose(
            hessian[:, j], (c_up - c_down) / (2 * step), rtol=1e-5, atol=1e-10
        )
    cost, gradient = problem.cost_gradient(v)
    for j in range(n - 1):
        up, down = v.copy(), v.copy()
        up[j] += step
        down[j] -= step
        numeric = (problem.cost_gradient(up)[0] - problem.cost_gradient(down)[0]) / (2 * step)
        assert gradient[j] == pytest.approx(numeric, rel=1e-7, abs=1e-9)


def test_eqp_solves_the_kkt_system():
    rng = np.random.default_rng(11)
    k = 6
    root = rng.normal(size=(k, k))
    h = root @ root.T + k * np.eye(k)
    columns = rng.normal(size=(k, 2))
    rhs = rng.normal(size=k)
    d = rng.normal(size=2)
    eps = np.array([1e-3, 0.0])
    status, x, y = active_set._eqp(h, rhs, columns, d, eps)
    assert status == active_set.EQP_OK
    matrix = np.block([[h, columns], [columns.T, -np.diag(eps)]])
    np.testing.assert_allclose(
        np.concatenate([x, y]), np.linalg.solve(matrix, np.concatenate([rhs, d]))
    )
    assert active_set._eqp(-h, rhs, columns, d, eps)[0] == active_set.EQP_NOT_DEFINITE
    twice = np.column_stack([columns[:, 0], 2 * columns[:, 0]])
    assert active_set._eqp(h, rhs, twice, d, np.zeros(2))[0] == active_set.EQP_SINGULAR


def test_kernel_rejects_mis_sized_buffers():
    from footfall.solver.backends import _active_set

    delta = np.full((2, 3), 1.0 / 3.0)
    table = np.zeros((2, 8))
    with pytest.raises(ValueError, match="^phi must have 64 bytes, got 48$"):
        _active_set.solve(
            2, 3, delta, table, np.empty((2, 3)), np.empty(2, np.int64), np.empty(2, np.uint8)
        )
