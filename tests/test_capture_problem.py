import dataclasses
import re

import numpy as np
import pytest
from capture_cases import (
    P01_PARAMS,
    any_problems,
    expected_status,
    feasible_problems,
    kkt_violation,
    load_cps,
)
from hypothesis import HealthCheck, given, settings

import footfall.solver.capture_problem as capture_problem
from footfall.solver.capture_problem import (
    BACKENDS,
    SCALAR_PARAMETERS,
    BatchSolver,
    CaptureProblem,
    accept,
    solve,
    solve_batch,
)

PROPERTY = settings(
    derandomize=True,
    deadline=None,
    max_examples=120,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
)

P01 = P01_PARAMS


def problem_with(**changes):
    return CaptureProblem.from_params({**P01, **changes})


@pytest.fixture(scope="module")
def records(shared_data):
    return load_cps(shared_data)


# ---------------------------------------------------------------------------
# Validation


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"g": float("nan")}, "g must be finite, got nan"),
        ({"z_bar": float("inf")}, "z_bar must be finite, got inf"),
        ({"zd_bar": "fast"}, "zd_bar must be a real number, got 'fast'"),
        ({"g": 0.0}, "g must be > 0, got 0.0"),
        ({"z_bar": -0.1}, "z_bar must be > 0, got -0.1"),
        ({"z_f": 0.0}, "z_f must be > 0, got 0.0"),
        ({"lambda_min": -1.0}, "lambda_min must be >= 0, got -1.0"),
        ({"omega_i_min": -0.5}, "omega_i_min must be >= 0, got -0.5"),
        (
            {"lambda_min": 20.0},
            "lambda_min must be <= lambda_max, got lambda_min=20.0 > lambda_max=19.6133",
        ),
        (
            {"omega_i_min": 4.0},
            "omega_i_min must be <= omega_i_max, got omega_i_min=4.0 > "
            "omega_i_max=3.5004454562949268",
        ),
        ({"delta": [1.0]}, "delta must have n >= 2 entries, got n = 1"),
        ({"delta": [0.5, 0.0, 0.5]}, "delta must be > 0 everywhere, got min(delta) = 0.0"),
        ({"delta": [0.5, -0.5, 1.0]}, "delta must be > 0 everywhere, got min(delta) = -0.5"),
        ({"delta": [0.5, float("nan")]}, "delta must be finite, got a NaN or infinite entry"),
        ({"delta": [[0.5, 0.5]]}, "delta must have shape (n,), got shape (1, 2)"),
        ({"delta": ["a", "b"]}, "delta must be an array of real numbers, got ['a', 'b']"),
    ],
)
def test_bad_problem_raises_naming_the_parameter(changes, message):
    with pytest.raises(ValueError, match=f"^{re.escape(message)}$"):
        problem_with(**changes)


def test_from_params_names_missing_keys():
    params = {key: value for key, value in P01.items() if key not in ("z_f", "delta")}
    with pytest.raises(ValueError, match=r"^params is missing z_f, delta$"):
        CaptureProblem.from_params(params)


def test_problem_is_frozen_and_delta_read_only():
    problem = problem_with()
    assert problem.n == 10
    with pytest.raises(dataclasses.FrozenInstanceError):
        problem.g = 1.0  # type: ignore[misc]
    with pytest.raises(ValueError, match="read-only"):
        problem.delta[0] = 1.0


def test_unknown_backend_is_named():
    with pytest.raises(ValueError, match=r"^backend must be one of fast, numpy, casadi, got 'x'$"):
        solve(problem_with(), backend="x")
    assert set(BACKENDS) == {"fast", "numpy", "casadi"}


def test_batch_rejects_bad_entry_with_its_index():
    delta = np.array(P01["delta"])
    arguments = {name: P01[name] for name in SCALAR_PARAMETERS}
    arguments["z_bar"] = np.array([0.9, 0.9, -1.0])
    with pytest.raises(ValueError, match=r"^z_bar must be > 0, got -1.0 at index 2$"):
        solve_batch(delta, **arguments)
    arguments["z_bar"] = np.array([0.9, np.nan])
    with pytest.raises(ValueError, match=r"^z_bar must be finite, got nan at index 1$"):
        solve_batch(delta, **arguments)


def test_batch_rejects_sizes_that_do_not_broadcast():
    arguments = {name: P01[name] for name in SCALAR_PARAMETERS}
    arguments["g"] = np.full(3, 9.81)
    arguments["z_f"] = np.full(2, 0.8)
    with pytest.raises(ValueError, match=r"^parameters must broadcast to one batch size B, got "):
        solve_batch(np.array(P01["delta"]), **arguments)
    arguments["z_f"] = np.full((3, 1), 0.8)
    with pytest.raises(ValueError, match=r"^z_f must be a scalar or have shape \(B,\), got"):
        solve_batch(np.array(P01["delta"]), **arguments)


# ---------------------------------------------------------------------------
# The constraint check


def test_accept_rejects_each_broken_constraint():
    solution = solve(problem_with())
    assert solution.status == "optimal"
    problem = problem_with()
    values = problem.parameters()
    phi = solution.phi

    def ok(candidate):
        return bool(accept(candidate, problem.delta, **values)[0])

    assert ok(phi)
    broken = phi.copy()
    broken[1] += 1e-6  # φ_1 ≠ δ_0 g / z_f
    assert not ok(broken)
    broken = phi.copy()
    broken[-1] = problem.omega_i_max**2 * 1.01  # ω bound (and b)
    assert not ok(broken)
    broken = phi * (1 + 1e-8)  # b ≠ 0 only slightly, linear constraints still fine
    broken[1] = phi[1]
    assert not ok(broken)
    broken = phi.copy()
    broken[5] = broken[4] + problem.lambda_max * problem.delta[4] * 1.5  # λ_4 above λ_max
    assert not ok(broken)
    broken = phi.copy()
    broken[3] = np.nan
    assert not ok(broken)


def test_a_backend_that_lies_is_not_believed(monkeypatch):
    class Liar:
        @staticmethod
        def prepare(n):
            return n

        @staticmethod
        def solve_raw(prepared, delta, table):
            size, n = delta.shape
            phi = np.tile(np.linspace(0.0, 10.0, n + 1), (size, 1))
            return phi, np.ones(size, dtype=np.int64), np.ones(size, dtype=bool)

    monkeypatch.setattr(capture_problem, "_backend", lambda name: Liar)
    solution = solve(problem_with())
    assert solution.status == "infeasible"
    assert abs(solution.boundedness_residual) > 1e-9


# ---------------------------------------------------------------------------
# The shared reference instances (every one through the fast backend)


def test_every_shared_instance_matches_cps(records):
    problems = [CaptureProblem.from_params(record["params"]) for record in records]
    failures = []
    for record, problem in zip(records, problems, strict=True):
        solution = solve(problem)
        expected = expected_status(record)
        if solution.status != expected:
            failures.append(f"{record['id']}: {solution.status}, expected {expected}")
            continue
        if expected != "optimal":
            continue
        reference = np.array(record["cps"]["phi"])
        error = np.max(np.abs(solution.phi - reference)) / np.max(np.abs(reference))
        if error > 1e-6:
            failures.append(f"{record['id']}: relative |Δφ| {error:.2e}")
        if abs(solution.boundedness_residual) > 1e-9:
            failures.append(f"{record['id']}: b = {solution.boundedness_residual:.2e}")
        assert solution.phi[0] == 0.0
        np.testing.assert_allclose(solution.omega_i, np.sqrt(solution.phi[-1]))
        np.testing.assert_allclose(solution.lambda_, np.diff(solution.phi) / problem.delta)
        np.testing.assert_allclose(
            solution.cost, record["ipopt"]["cps_exact"]["cost"], rtol=1e-5, atol=1e-9
        )
    assert not failures, "\n".join(failures)


def test_batch_of_shared_instances_equals_single_solves(records):
    by_size = {}
    for record in records:
        problem = CaptureProblem.from_params(record["params"])
        by_size.setdefault(problem.n, []).append(problem)
    for problems in by_size.values():
        batch = solve_batch(
            np.array([problem.delta for problem in problems]),
            **{
                name: np.array([getattr(problem, name) for problem in problems])
                for name in SCALAR_PARAMETERS
            },
        )
        assert len(batch) == len(problems)
        for k, problem in enumerate(problems):
            single = solve(problem)
            item = batch.item(k)
            assert item.status == single.status
            np.testing.assert_array_equal(item.phi, single.phi)
            assert item.iterations == single.iterations


# ---------------------------------------------------------------------------
# Edge cases


def test_no_linearly_feasible_point_is_infeasible_with_nan():
    solution = solve(problem_with(omega_i_min=5.0, omega_i_max=5.5))
    assert solution.status == "infeasible"
    assert np.all(np.isnan(solution.phi))


def test_equal_omega_bounds_fix_phi_n():
    reference = solve(problem_with())
    omega = reference.omega_i * 1.001
    solution = solve(problem_with(omega_i_min=omega, omega_i_max=omega))
    assert solution.status == "optimal"
    assert abs(solution.phi[-1] - omega**2) <= 1e-12 * omega**2
    assert abs(solution.boundedness_residual) <= 1e-9


def test_g_over_z_f_outside_the_lambda_range_is_accepted():
    # λ_0 = g / z_f is an equality (as in CPS), not bounded by [λ_min, λ_max].
    solution = solve(problem_with(lambda_max=11.5))
    assert solution.status == "optimal"
    assert solution.lambda_[0] == pytest.approx(P01["g"] / P01["z_f"])
    assert np.all(solution.lambda_[1:] <= 11.5 + 1e-12)
    assert solution.lambda_[1] == pytest.approx(11.5, abs=1e-12)  # the bound is active
    assert solve(problem_with(lambda_max=11.0)).status == "infeasible"  # IPOPT agrees


def test_equal_lambda_bounds_leave_only_the_boundedness_check():
    solution = solve(problem_with(lambda_min=10.0, lambda_max=10.0))
    assert solution.status == "infeasible"
    np.testing.assert_allclose(solution.lambda_[1:], 10.0)


def test_batch_solver_broadcasts_scalars_and_arrays():
    solver = BatchSolver(P01["delta"])
    arguments = {name: P01[name] for name in SCALAR_PARAMETERS}
    arguments["z_bar"] = np.array([0.91, 0.93, 0.95, 2.0])
    batch = solver.solve(**arguments)
    assert len(batch) == 4
    assert batch.phi.shape == (4, 11)
    assert batch.lambda_.shape == (4, 10)
    for k in range(4):
        single = solve(problem_with(z_bar=float(arguments["z_bar"][k])))
        assert batch.item(k).status == single.status
        np.testing.assert_array_equal(batch.item(k).phi, single.phi)
    with pytest.raises(IndexError):
        batch.item(4)


# ---------------------------------------------------------------------------
# Properties on random feasible problems


@PROPERTY
@given(feasible_problems())
def test_optimal_solutions_satisfy_kkt(problem):
    solution = solve(problem)
    if solution.status != "optimal":
        # Local methods may miss a feasible point; the reference must miss it too.
        assert solve(problem, backend="casadi").status != "optimal"
        return
    assert abs(solution.boundedness_residual) <= 1e-9
    assert kkt_violation(problem, solution.phi)["stationarity"] <= 1e-6


@PROPERTY
@given(feasible_problems())
def test_batched_and_single_solves_agree(problem):
    single = solve(problem)
    twin = problem_like(problem, z_bar=problem.z_bar * 1.01)
    batch = solve_batch(
        np.stack([problem.delta, twin.delta]),
        **{
            name: np.array([getattr(problem, name), getattr(twin, name)])
            for name in SCALAR_PARAMETERS
        },
    )
    first = batch.item(0)
    assert first.status == single.status
    np.testing.assert_allclose(first.phi, single.phi, rtol=0, atol=1e-12)
    assert first.cost == pytest.approx(single.cost, rel=1e-12, abs=1e-15)


def problem_like(problem, **changes):
    return CaptureProblem(**{**problem.parameters(), **changes}, delta=problem.delta)


@settings(PROPERTY, max_examples=40)
@given(feasible_problems(n_min=4, n_max=12))
def test_fast_and_reference_backends_agree(problem):
    fast = solve(problem)
    reference = solve(problem, backend="casadi")
    if reference.status == "optimal" and fast.status == "optimal":
        scale = np.max(np.abs(reference.phi))
        assert np.max(np.abs(fast.phi - reference.phi)) <= 1e-6 * scale
        # IPOPT stops at its tolerance; the fast solution is never worse.
        assert fast.cost <= reference.cost * (1 + 1e-6) + 1e-9
    elif fast.status == "optimal":
        # IPOPT missed it: the fast answer must then be a certified KKT point.
        assert kkt_violation(problem, fast.phi)["stationarity"] <= 1e-6
    else:
        assert reference.status != "optimal"


@pytest.mark.parametrize("backend", ["fast", "numpy"])
def test_active_omega_bound_at_an_ill_conditioned_vertex(backend):
    # n = 3: two free stiffnesses, both equalities (b = 0, φ_n = ω_min²) active with
    # nearly parallel normals. Newton only stirred rounding noise around the vertex
    # and φ_n missed ω_min² by 1e-10 (rejected by the check); φ_n is now put
    # exactly on the bound after each step. IPOPT finds the same optimum.
    problem = CaptureProblem(
        g=9.80665,
        lambda_min=0.2263392413949075,
        lambda_max=14.09093721818623,
        omega_i_min=2.392836620086655,
        omega_i_max=3.6158756543144124,
        z_bar=1.28568087176265,
        zd_bar=0.3899056140146846,
        z_f=0.9957514891788346,
        delta=np.array([0.18043328, 0.45534373, 0.364223]),
    )
    solution = solve(problem, backend=backend)
    assert solution.status == "optimal"
    assert solution.omega_i == pytest.approx(problem.omega_i_min, rel=1e-12)
    reference = solve(problem, backend="casadi")
    assert reference.status == "optimal"
    np.testing.assert_allclose(solution.phi, reference.phi, rtol=0, atol=1e-7)


@settings(PROPERTY, max_examples=60)
@given(any_problems())
def test_status_agrees_with_ipopt_on_random_parameters(problem):
    fast = solve(problem)
    reference = solve(problem, backend="casadi")
    if fast.status == "optimal":
        assert kkt_violation(problem, fast.phi)["stationarity"] <= 1e-6
        if reference.status == "optimal":
            assert fast.cost <= reference.cost * (1 + 1e-6) + 1e-9
    else:
        assert reference.status != "optimal"


@pytest.mark.parametrize("backend", ["fast", "numpy", "casadi"])
def test_an_empty_batch_gives_an_empty_solution(backend):
    arguments = {name: P01[name] for name in SCALAR_PARAMETERS}
    arguments["omega_i_min"] = arguments["omega_i_max"] = np.zeros(0)
    batch = BatchSolver(P01["delta"], backend=backend).solve(**arguments)
    assert len(batch) == 0
    assert batch.phi.shape == (0, 11) and batch.lambda_.shape == (0, 10)


def test_n2_with_the_root_of_b_on_a_lambda_bound():
    # b = 0 pins the single free stiffness on lambda_max: a degenerate vertex
    # (no LICQ) where the KKT multipliers are not unique.
    problem = CaptureProblem(
        g=9.80665,
        lambda_min=0.0,
        lambda_max=19.6133,
        omega_i_min=3.237415201592159,
        omega_i_max=6.474830403184318,
        z_bar=1.0,
        zd_bar=-1.91070547295578,
        z_f=0.625,
        delta=np.array([0.25, 0.75]),
    )
    solution = solve(problem)
    assert solution.status == "optimal"
    assert solution.lambda_[1] == pytest.approx(problem.lambda_max, abs=1e-9)
    assert kkt_violation(problem, solution.phi)["stationarity"] <= 1e-6
