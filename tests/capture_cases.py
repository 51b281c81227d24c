"""Shared helpers of the capture-problem tests: reference data, strategies, KKT check."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
from hypothesis import assume
from hypothesis import strategies as st
from scipy.optimize import lsq_linear

from footfall.solver.capture_problem import CaptureProblem, boundedness_residual

CPS_FILES = ("original.json", "resampled.json", "random_feasible_sample.json")

P01_PARAMS: dict[str, Any] = {
    "g": 9.80665,
    "lambda_min": 0.980665,
    "lambda_max": 19.6133,
    "omega_i_min": 2.7492602295351802,
    "omega_i_max": 3.5004454562949268,
    "z_bar": 0.9130777447173796,
    "zd_bar": -0.17413705390465162,
    "z_f": 0.8,
    "delta": [0.01, 0.03, 0.05, 0.07, 0.09, 0.11, 0.13, 0.15, 0.17, 0.19],
}
"""CPS's Problem01 (its test data), n = 10."""


def load_cps(shared_data: Path) -> list[dict[str, Any]]:
    """Every instance record of the shared ``data/cps`` files."""
    records: list[dict[str, Any]] = []
    for name in CPS_FILES:
        records.extend(json.loads((shared_data / "cps" / name).read_text())["instances"])
    return records


def expected_status(record: dict[str, Any]) -> str:
    """The status the issue asks for, from CPS's and IPOPT's verdicts."""
    cps = record["cps"]["status"]
    ipopt = record["ipopt"]["cps_exact"]["return_status"]
    if cps == "Converge":
        return "optimal"
    if cps in ("NumericallyEquivalentIterates", "LineSearchFailed"):
        return "optimal" if ipopt == "Solve_Succeeded" else "infeasible"
    return "infeasible"


@st.composite
def feasible_problems(draw: st.DrawFn, n_min: int = 3, n_max: int = 25) -> CaptureProblem:
    """A capture problem with a feasible witness (not the optimum), varied n, grid and bounds.

    A random λ walk inside [λ_min, λ_max] from g/z̄_f gives the witness φ; ż_i
    makes b(φ) = 0 and the ω interval contains √φ_n (sometimes tightly, so
    the ω bound and the λ bounds get active at the optimum).
    """
    g = 9.80665
    n = draw(st.integers(n_min, n_max))
    uniform = draw(st.booleans())
    if uniform:
        s = np.linspace(0.0, 1.0, n + 1)
    else:
        steps = np.array(draw(st.lists(st.floats(0.2, 1.0), min_size=n, max_size=n)))
        s = np.concatenate([[0.0], np.cumsum(steps) / np.sum(steps)])
    delta = np.diff(s * s)
    assume(np.all(delta > 1e-6))
    z_f = draw(st.floats(0.6, 1.2))
    z_bar = draw(st.floats(0.6, 1.2))
    lambda_min = draw(st.floats(0.0, 0.5)) * g
    lambda_max = draw(st.floats(1.7, 3.0)) * g
    lambda_ = np.empty(n)
    lambda_[0] = g / z_f
    slope = 0.0
    kicks = draw(st.lists(st.floats(-1.0, 1.0), min_size=n, max_size=n))
    for j in range(1, n):
        slope += kicks[j]
        lambda_[j] = np.clip(lambda_[j - 1] + slope * 8.0 / n, lambda_min, lambda_max)
    phi = np.concatenate([[0.0], np.cumsum(lambda_ * delta)])
    root = np.sqrt(phi)
    zd_bar = g * float(np.sum(delta / (root[1:] + root[:-1]))) - root[-1] * z_bar
    assume(abs(zd_bar) < 2.0)
    omega = float(root[-1])
    return CaptureProblem(
        g=g,
        lambda_min=lambda_min,
        lambda_max=lambda_max,
        omega_i_min=omega * draw(st.floats(0.6, 0.999)),
        omega_i_max=omega * draw(st.floats(1.001, 1.5)),
        z_bar=z_bar,
        zd_bar=zd_bar,
        z_f=z_f,
        delta=delta,
    )


@st.composite
def any_problems(draw: st.DrawFn) -> CaptureProblem:
    """A valid capture problem with random parameters: often infeasible, sometimes not."""
    g = 9.80665
    n = draw(st.sampled_from([2, 3, 5, 10, 20]))
    s = np.linspace(0.0, 1.0, n + 1)
    z_f = draw(st.floats(0.5, 1.3))
    omega_i_min = draw(st.floats(0.5, 4.5))
    return CaptureProblem(
        g=g,
        lambda_min=draw(st.floats(0.0, 0.5)) * g,
        lambda_max=draw(st.floats(0.8, 3.0)) * g,
        omega_i_min=omega_i_min,
        omega_i_max=omega_i_min + draw(st.sampled_from([0.0, 0.3, 1.0, 2.0])),
        z_bar=draw(st.floats(0.5, 1.3)),
        zd_bar=draw(st.floats(-1.5, 1.5)),
        z_f=z_f,
        delta=np.diff(s * s),
    )


def kkt_violation(problem: CaptureProblem, phi: np.ndarray) -> dict[str, float]:
    """First-order optimality of φ, computed independently of the solver.

    Variables v = λ_1 … λ_(n−1). ∇b comes from central differences of the
    public ``boundedness_residual``. The multipliers (y for b = 0, free sign;
    ν for an active ω bound, signed unless ω_min = ω_max; κ_j >= 0 for the
    active λ bounds, entering with the sign of their side) are fitted by a
    bounded least-squares problem, so degenerate points (a bound and b = 0
    pinning the same variable) are judged fairly.

    Returns:
        ``stationarity``: the smallest |∇cost + y∇b + ν a ± Σ κ_j e_j|∞ over
        multipliers of the right signs, relative to 1 + |∇cost|∞.
    """
    delta = problem.delta
    n = problem.n
    lambda_ = np.diff(phi) / delta
    v = lambda_[1:]
    lambda_0 = problem.g / problem.z_f
    tolerance = 1e-9 * max(1.0, problem.lambda_max)
    at_lower = np.abs(v - problem.lambda_min) <= tolerance
    at_upper = np.abs(v - problem.lambda_max) <= tolerance
    differences = np.diff(np.concatenate([[lambda_0], v]))
    gradient_cost = 2.0 * differences
    gradient_cost[:-1] -= 2.0 * differences[1:]

    def b_of(values: np.ndarray) -> float:
        lambda_values = np.concatenate([[lambda_0], values])
        phi_values = np.concatenate([[0.0], np.cumsum(lambda_values * delta)])
        return float(
            boundedness_residual(phi_values, delta, problem.g, problem.z_bar, problem.zd_bar)
        )

    c = np.empty(n - 1)
    for j in range(n - 1):
        step = 1e-6 * max(1.0, abs(v[j]))
        up, down = v.copy(), v.copy()
        up[j] += step
        down[j] -= step
        c[j] = (b_of(up) - b_of(down)) / (2.0 * step)
    a = delta[1:]
    phi_n = phi[-1]
    slab_tolerance = 1e-9 * max(1.0, phi_n)
    slab_lower = abs(phi_n - problem.omega_i_min**2) <= slab_tolerance
    slab_upper = abs(phi_n - problem.omega_i_max**2) <= slab_tolerance
    columns = [c]
    lower_bounds = [-np.inf]
    upper_bounds = [np.inf]
    if slab_lower or slab_upper:
        # ∇cost + ν a: ν >= 0 pushes φ_n down (upper bound active), ν <= 0 up.
        columns.append(a)
        lower_bounds.append(-np.inf if slab_lower else 0.0)
        upper_bounds.append(np.inf if slab_upper else 0.0)
    for j in np.flatnonzero(at_lower | at_upper):
        unit = np.zeros(n - 1)
        unit[j] = -1.0 if at_lower[j] else 1.0  # κ_j >= 0 holds v_j on its bound
        columns.append(unit)
        lower_bounds.append(0.0)
        upper_bounds.append(np.inf)
    matrix = np.stack(columns, axis=1)
    fit = lsq_linear(matrix, -gradient_cost, bounds=(lower_bounds, upper_bounds), tol=1e-14)
    residual = gradient_cost + matrix @ fit.x
    scale = 1.0 + float(np.max(np.abs(gradient_cost)))
    return {"stationarity": float(np.max(np.abs(residual))) / scale}
