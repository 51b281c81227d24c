"""Backend ``casadi``: the exact capture problem solved by IPOPT through CasADi.

The reference the fast backend is checked against. Unknowns φ_1 … φ_n (as in
CPS); the boundedness b(φ) = 0 is a hard constraint; every parameter, δ
included, is an NLP parameter, so one ``nlpsol`` per n is built once and
reused. Slow (≈ 1 ms per solve at n = 10): use it to cross-check, not per tick.
"""

from __future__ import annotations

import functools
from typing import Any

import numpy as np

from footfall.solver.backends.active_set import _initial_point, _Problem

IPOPT_OPTIONS: dict[str, Any] = {
    "ipopt.print_level": 0,
    "ipopt.sb": "yes",
    "print_time": False,
    "ipopt.tol": 1e-10,
    "ipopt.constr_viol_tol": 1e-11,
    "ipopt.max_iter": 500,
    "ipopt.mu_strategy": "adaptive",
    "ipopt.bound_relax_factor": 0.0,
}


@functools.cache
def prepare(n: int) -> Any:
    """Build (once per n) the CasADi ``nlpsol`` of the capture problem with n intervals."""
    import casadi

    x = casadi.SX.sym("phi", n)  # φ_1 … φ_n
    parameters = casadi.SX.sym("p", 3 + n)  # g, z̄_i, ż_i, δ_0 … δ_(n−1)
    g, z_bar, zd_bar = parameters[0], parameters[1], parameters[2]
    delta = parameters[3:]
    phi = casadi.vertcat(0, x)
    lambda_ = casadi.vertcat(*[(phi[j + 1] - phi[j]) / delta[j] for j in range(n)])
    cost = casadi.sumsqr(lambda_[1:] - lambda_[:-1])
    root = casadi.sqrt(phi)
    boundedness = (
        casadi.sum1(casadi.vertcat(*[delta[j] / (root[j + 1] + root[j]) for j in range(n)]))
        - (zd_bar + root[n] * z_bar) / g
    )
    constraints = casadi.vertcat(*[phi[j + 1] - phi[j] for j in range(1, n)], phi[n], boundedness)
    return casadi.nlpsol(
        f"capture_{n}",
        "ipopt",
        {"x": x, "p": parameters, "f": cost, "g": constraints},
        IPOPT_OPTIONS,
    )


def _solve_one(solver: Any, delta: np.ndarray, row: np.ndarray) -> tuple[np.ndarray, int, bool]:
    g, lambda_min, lambda_max, omega_i_min, omega_i_max, z_bar, zd_bar, z_f = (
        float(value) for value in row
    )
    n = delta.shape[0]
    phi_1 = delta[0] * g / z_f
    problem = _Problem(
        delta, g, lambda_min, lambda_max, omega_i_min, omega_i_max, z_bar, zd_bar, z_f
    )
    start = _initial_point(problem)
    if start is None:  # no point satisfies the linear constraints
        return np.full(n + 1, np.nan), 0, False
    if lambda_min == lambda_max:
        # No degree of freedom: φ is fixed by the linear equalities (IPOPT would only
        # complain that the NLP is over-constrained); the check decides on b = 0.
        return problem.phi(start), 0, True
    x0 = problem.phi(start)[1:]
    lower_x = np.full(n, phi_1)
    upper_x = np.full(n, np.inf)
    upper_x[0] = phi_1
    lower_g = np.concatenate([lambda_min * delta[1:], [omega_i_min**2, 0.0]])
    upper_g = np.concatenate([lambda_max * delta[1:], [omega_i_max**2, 0.0]])
    result = solver(
        x0=x0,
        p=np.concatenate([[g, z_bar, zd_bar], delta]),
        lbx=lower_x,
        ubx=upper_x,
        lbg=lower_g,
        ubg=upper_g,
    )
    stats = solver.stats()
    phi = np.concatenate([[0.0], np.asarray(result["x"]).ravel()])
    phi[1] = phi_1
    converged = stats.get("return_status") == "Solve_Succeeded"
    return phi, int(stats.get("iter_count", 0)), bool(converged)


def solve_raw(
    prepared: Any, delta: np.ndarray, table: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Solve B problems one by one with IPOPT: ``(phi, iterations, converged)``."""
    size, n = delta.shape
    phi = np.empty((size, n + 1))
    iterations = np.zeros(size, dtype=np.int64)
    converged = np.zeros(size, dtype=bool)
    for k in range(size):
        phi[k], iterations[k], converged[k] = _solve_one(prepared, delta[k], table[k])
    return phi, iterations, converged
