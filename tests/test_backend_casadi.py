import numpy as np
from capture_cases import P01_PARAMS, expected_status, load_cps

from footfall.solver.backends import casadi_ipopt
from footfall.solver.capture_problem import CaptureProblem, solve


def test_ipopt_reference_matches_cps_on_a_subset(shared_data):
    # A subset to stay in the test budget: every original, the resampled ones up
    # to n = 20 and the first ten random feasible instances.
    records = load_cps(shared_data)
    chosen = [
        record
        for record in records
        if record["group"] == "original"
        or (record["group"] == "resampled" and record["n"] <= 20)
        or record["id"] in {f"random_feasible_{k:03d}" for k in range(10)}
    ]
    assert len(chosen) >= 20
    for record in chosen:
        solution = solve(CaptureProblem.from_params(record["params"]), backend="casadi")
        assert solution.status == expected_status(record), record["id"]
        assert solution.backend == "casadi"
        if solution.status == "optimal":
            reference = np.array(record["cps"]["phi"])
            scale = np.max(np.abs(reference))
            assert np.max(np.abs(solution.phi - reference)) <= 1e-6 * scale, record["id"]
            assert abs(solution.boundedness_residual) <= 1e-9


def test_one_nlp_per_n_is_built_once():
    assert casadi_ipopt.prepare(6) is casadi_ipopt.prepare(6)
    assert casadi_ipopt.prepare(6) is not casadi_ipopt.prepare(7)


def test_degenerate_problems_need_no_ipopt_call(capfd):
    fixed = CaptureProblem.from_params({**P01_PARAMS, "lambda_min": 10.0, "lambda_max": 10.0})
    solution = solve(fixed, backend="casadi")
    assert solution.status == "infeasible" and solution.iterations == 0
    np.testing.assert_allclose(solution.lambda_[1:], 10.0)
    assert "overconstrained" not in capfd.readouterr().err
    unreachable = CaptureProblem.from_params({**P01_PARAMS, "omega_i_min": 5.0, "omega_i_max": 6.0})
    assert np.all(np.isnan(solve(unreachable, backend="casadi").phi))
