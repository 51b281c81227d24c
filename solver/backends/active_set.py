"""Active-set SQP for the capture problem, pure numpy (backend ``numpy``).

This is the readable twin of the compiled kernel ``solver/backends/_active_set.c``
(backend ``fast``): the same algorithm, decision for decision, with dense numpy
linear algebra where the kernel uses O(n) band solvers. Tests check that both
give the same statuses and φ (to 1e-10 relative).

Variables: the stiffnesses v_j = λ_j, j = 1 … n−1 (λ_0 = g/z̄_f is fixed), so
φ_1 = δ_0 λ_0 and φ_(k+1) = φ_k + δ_k v_k. In these variables the cost is
½‖D v − e‖² (first differences of λ, here with the ½), the increment
constraints are the box λ_min ≤ v_j ≤ λ_max, the ω bounds are one two-sided
row ω_min² − δ_0 λ_0 ≤ aᵀv ≤ ω_max² − δ_0 λ_0 with a_j = δ_j (the "slab"), and
b(v) = 0 is the only nonlinear constraint. b is convex and strictly decreasing
in every v_j.

Phase 1 (finds the active set, decides infeasibility): Gauss-Newton SQP on the
penalty ½‖Dv − e‖² + ½ μ² b² (μ = 1e5, as CPS) under the linear constraints,
each step a least-squares QP solved by a primal active-set method from p = 0,
then an Armijo line search; the penalty term is kept as an extra
(regularized) Schur row, so the μ² never enters a factorization.

Phase 2 (makes it exact): Newton's method on the KKT system of the exact
problem (b = 0 hard, exact Lagrangian Hessian DᵀD + y ∇²b) on the working set
of phase 1, with step truncation at the bounds (blocking bounds join the
working set), release of bounds whose multiplier has the wrong sign, and φ_n
put exactly on an active ω bound after each step. An indefinite Hessian is
handled by the augmented W + ρCCᵀ (same solution on the constraints' null
space).

Schedule: phase 1 first stops early (relative step 1e-4) and phase 2 polishes;
only when that fails does phase 1 go on to full convergence and phase 2 run
again. The KKT system in the kernel: with x = B x̃, B = diag(1/a) L⁻¹, the
Newton matrix becomes pentadiagonal (see ``newton_banded`` in the C file).

Status: ``converged`` only when phase 2 met the KKT conditions; the caller
(``footfall.solver.capture_problem``) still checks the constraints before calling it
optimal.
"""

from __future__ import annotations

import math

import numpy as np

PENALTY = 1e10
"""μ² of phase 1 (μ = 1e5, as CPS)."""

PHASE1_MAX_ITERATIONS = 100
PHASE2_MAX_ITERATIONS = 40
ARMIJO = 0.01
BACKTRACK = 0.5
MIN_STEP = 1e-8
PHASE1_EARLY_TOLERANCE = 1e-4
"""Relative phase-1 step below which phase 2 is tried a first time."""
PHASE1_STEP_TOLERANCE = 1e-9
"""Relative phase-1 step below which phase 1 has converged (second try)."""
STATIONARITY_STOP = 1e-9
"""Phase-2 stop: |∇L| on the free variables relative to 1 + |∇cost|."""
BOUNDEDNESS_STOP = 1e-12
"""Phase-2 stop: |b| in s."""
SLAB_STOP = 1e-13
"""Phase-2 stop: |ω bound gap| on φ_n relative to 1 + ω_max² (tighter than the final check)."""
RELAXED_AFTER = 10
RELAX_FACTOR = 100.0
"""After RELAXED_AFTER phase-2 iterations the stop tolerances grow by RELAX_FACTOR."""
MULTIPLIER_RESET = 1e-6
"""Phase 2 starts from least-squares multipliers, not phase 1's μ²b, when |b| exceeds this (s)."""
DUAL_TOLERANCE = 1e-10
SINGULAR = 1e-13
"""A 2 x 2 Schur complement is singular when |det| <= SINGULAR * (|s00 s11| + |s01 s10|)."""

# Working-set states of a constraint.
FREE, LOWER, UPPER, EQUAL = 0, -1, 1, 2


def prepare(n: int) -> int:
    """Nothing to build for this backend: returns n."""
    return n


def solve_raw(
    prepared: int, delta: np.ndarray, table: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Solve B problems one after the other.

    Args:
        prepared: from ``prepare``.
        delta: ``(B, n)`` partitions.
        table: ``(B, 8)`` g, λ_min, λ_max, ω_min, ω_max, z̄_i, ż_i, z̄_f.

    Returns:
        ``(phi (B, n+1), iterations (B,), converged (B,))``.
    """
    size, n = delta.shape
    phi = np.empty((size, n + 1))
    iterations = np.zeros(size, dtype=np.int64)
    converged = np.zeros(size, dtype=bool)
    for k in range(size):
        phi[k], iterations[k], converged[k] = solve_one(delta[k], *table[k])
    return phi, iterations, converged


class _Problem:
    """The capture problem in the variables v (see the module docstring)."""

    def __init__(
        self,
        delta: np.ndarray,
        g: float,
        lambda_min: float,
        lambda_max: float,
        omega_i_min: float,
        omega_i_max: float,
        z_bar: float,
        zd_bar: float,
        z_f: float,
    ) -> None:
        self.delta = delta
        self.n = n = delta.shape[0]
        self.m = m = n - 1
        self.g, self.z_bar, self.zd_bar = g, z_bar, zd_bar
        self.lambda_0 = g / z_f
        self.base = delta[0] * self.lambda_0
        self.lower, self.upper = lambda_min, lambda_max
        self.a = delta[1:].copy()
        self.slab_lower = omega_i_min * omega_i_min - self.base
        self.slab_upper = omega_i_max * omega_i_max - self.base
        difference = np.eye(m) - np.eye(m, k=-1)
        self.hessian = difference.T @ difference  # DᵀD
        self.transfer = np.zeros((n + 1, m))  # ∂φ/∂v
        for j in range(m):
            self.transfer[j + 2 :, j] = delta[j + 1]

    def phi(self, v: np.ndarray) -> np.ndarray:
        out = np.empty(self.n + 1)
        out[0] = 0.0
        out[1] = self.base
        out[2:] = self.base + np.cumsum(self.a * v)
        return out

    def cost_gradient(self, v: np.ndarray) -> tuple[float, np.ndarray]:
        """½‖Dv − e‖² and its gradient Dᵀ(Dv − e)."""
        r = np.empty(self.m)
        r[0] = v[0] - self.lambda_0
        r[1:] = v[1:] - v[:-1]
        gradient = r.copy()
        gradient[:-1] -= r[1:]
        return 0.5 * float(r @ r), gradient

    def boundedness(self, v: np.ndarray) -> float:
        phi = self.phi(v)
        root = np.sqrt(phi)
        return float(
            np.sum(self.delta / (root[1:] + root[:-1]))
            - (self.zd_bar + root[-1] * self.z_bar) / self.g
        )

    def boundedness_derivatives(
        self, v: np.ndarray, second: bool
    ) -> tuple[float, np.ndarray, np.ndarray | None]:
        """b(v), ∇b (m,) and, when ``second``, ∇²b (m, m)."""
        n, delta = self.n, self.delta
        phi = self.phi(v)
        root = np.sqrt(phi)
        total = root[1:] + root[:-1]
        b = float(np.sum(delta / total) - (self.zd_bar + root[-1] * self.z_bar) / self.g)
        t = delta / (total * total)
        gradient_phi = np.zeros(n + 1)
        gradient_phi[1:] = -t / (2.0 * root[1:])
        gradient_phi[1:n] -= t[1:] / (2.0 * root[1:n])
        gradient_phi[n] -= self.z_bar / (2.0 * self.g * root[n])
        c = self.transfer.T @ gradient_phi
        if not second:
            return b, c, None
        cube = delta / (total * total * total)
        hessian_phi = np.zeros((n + 1, n + 1))
        for j in range(n):
            upper = j + 1
            hessian_phi[upper, upper] += cube[j] / (2.0 * phi[upper]) + t[j] / (
                4.0 * phi[upper] * root[upper]
            )
            if j >= 1:
                hessian_phi[j, j] += cube[j] / (2.0 * phi[j]) + t[j] / (4.0 * phi[j] * root[j])
                cross = cube[j] / (2.0 * root[j] * root[upper])
                hessian_phi[j, upper] += cross
                hessian_phi[upper, j] += cross
        hessian_phi[n, n] += self.z_bar / (4.0 * self.g * phi[n] * root[n])
        return b, c, self.transfer.T @ hessian_phi @ self.transfer


EQP_OK, EQP_NOT_DEFINITE, EQP_SINGULAR = 1, 0, -1
_EMPTY = np.zeros(0)


def _eqp(
    h: np.ndarray, rhs: np.ndarray, columns: np.ndarray, d: np.ndarray, eps: np.ndarray
) -> tuple[int, np.ndarray, np.ndarray]:
    """Solve H x + C y = rhs, Cᵀx − diag(eps) y = d by Cholesky and Schur complement.

    C has r <= 2 columns. Returns ``(status, x, y)``: status ``EQP_OK``,
    ``EQP_NOT_DEFINITE`` (H not positive definite) or ``EQP_SINGULAR`` (the
    Schur complement is singular: an over-determined working set).
    """
    k = h.shape[0]
    r = columns.shape[1]
    if k == 0:
        if r and np.any(eps == 0.0):
            return EQP_SINGULAR, _EMPTY, _EMPTY
        return EQP_OK, np.zeros(0), -d / eps
    try:
        factor = np.linalg.cholesky(h)
    except np.linalg.LinAlgError:
        return EQP_NOT_DEFINITE, _EMPTY, _EMPTY

    def back(b: np.ndarray) -> np.ndarray:
        return np.linalg.solve(factor.T, np.linalg.solve(factor, b))

    x0 = back(rhs)
    if r == 0:
        return EQP_OK, x0, np.zeros(0)
    z = back(columns)
    schur = columns.T @ z + np.diag(eps)
    if r == 1:
        if abs(schur[0, 0]) <= 1e-300:
            return EQP_SINGULAR, _EMPTY, _EMPTY
        y = (columns.T @ x0 - d) / schur[0, 0]
    else:
        determinant = schur[0, 0] * schur[1, 1] - schur[0, 1] * schur[1, 0]
        size = abs(schur[0, 0] * schur[1, 1]) + abs(schur[0, 1] * schur[1, 0])
        if abs(determinant) <= SINGULAR * size or abs(determinant) <= 1e-300:
            return EQP_SINGULAR, _EMPTY, _EMPTY
        e = columns.T @ x0 - d
        y = np.array(
            [
                (e[0] * schur[1, 1] - schur[0, 1] * e[1]) / determinant,
                (schur[0, 0] * e[1] - schur[1, 0] * e[0]) / determinant,
            ]
        )
    return EQP_OK, x0 - z @ y, y


def _blocking(
    problem: _Problem,
    v: np.ndarray,
    free: np.ndarray,
    step: np.ndarray,
    slab_state: int,
) -> tuple[float, int, int]:
    """Largest α ≤ 1 keeping v + α step feasible: (α, index or −1 for the slab or −2, side)."""
    alpha, index, side = 1.0, -2, FREE
    for j in np.flatnonzero(free):
        if step[j] > 0.0 and v[j] + step[j] > problem.upper:
            ratio = (problem.upper - v[j]) / step[j]
            if ratio < alpha:
                alpha, index, side = ratio, int(j), UPPER
        elif step[j] < 0.0 and v[j] + step[j] < problem.lower:
            ratio = (problem.lower - v[j]) / step[j]
            if ratio < alpha:
                alpha, index, side = ratio, int(j), LOWER
    if slab_state == FREE:
        now = float(problem.a @ v)
        rate = float(problem.a @ step)
        if rate > 0.0 and now + rate > problem.slab_upper:
            ratio = (problem.slab_upper - now) / rate
            if ratio < alpha:
                alpha, index, side = ratio, -1, UPPER
        elif rate < 0.0 and now + rate < problem.slab_lower:
            ratio = (problem.slab_lower - now) / rate
            if ratio < alpha:
                alpha, index, side = ratio, -1, LOWER
    return max(alpha, 0.0), index, side


def _bound(problem: _Problem, side: int) -> float:
    return problem.upper if side == UPPER else problem.lower


def _slab_target(problem: _Problem, slab_state: int) -> float:
    return problem.slab_lower if slab_state == LOWER else problem.slab_upper


def _worst_multiplier(
    gradient: np.ndarray, box: np.ndarray, slab_state: int, nu: float, tolerance: float
) -> tuple[int, float]:
    """The working constraint whose multiplier has the wrong sign the most: (index|−1|−2, size)."""
    worst, index = tolerance, -2
    for j in np.flatnonzero((box == LOWER) | (box == UPPER)):
        violation = -gradient[j] if box[j] == LOWER else gradient[j]
        if violation > worst:
            worst, index = violation, int(j)
    if slab_state in (LOWER, UPPER):
        violation = -nu if slab_state == UPPER else nu
        if violation > worst:
            worst, index = violation, -1
    return index, worst


def _qp(
    problem: _Problem,
    v: np.ndarray,
    b: float,
    c: np.ndarray,
    g0: np.ndarray,
    box: np.ndarray,
    slab_state: int,
) -> tuple[np.ndarray, np.ndarray, int, float]:
    """Phase-1 subproblem: min ½pᵀDᵀDp + g0ᵀp + ½μ²(b + cᵀp)² under the shifted constraints.

    Primal active set from p = 0 with the working set (box, slab_state), which
    must hold at v. Returns (p, box, slab_state, w = μ²(b + cᵀp)).
    """
    m = problem.m
    box = box.copy()
    p = np.zeros(m)
    w = PENALTY * b
    scale = 1.0 + float(np.max(np.abs(g0))) + PENALTY * abs(b) * float(np.max(np.abs(c)))
    for _ in range(10 * (m + 1)):
        free = box == FREE
        fixed = ~free
        p_fixed = p * fixed
        columns = [c[free]]
        d = [-b - float(c[fixed] @ p[fixed])]
        eps = [1.0 / PENALTY]
        if slab_state != FREE and np.any(free):
            columns.append(problem.a[free])
            target = _slab_target(problem, slab_state)
            d.append(target - float(problem.a @ v) - float(problem.a[fixed] @ p[fixed]))
            eps.append(0.0)
        h = problem.hessian
        rhs = -(g0[free] + h[np.ix_(free, fixed)] @ p[fixed])
        status, x, y = _eqp(
            h[np.ix_(free, free)], rhs, np.stack(columns, axis=1), np.array(d), np.array(eps)
        )
        if status != EQP_OK:
            break
        w = float(y[0])
        nu = float(y[1]) if len(y) > 1 else 0.0
        candidate = p_fixed.copy()
        candidate[free] = x
        direction = candidate - p
        alpha, index, side = _blocking(problem, v + p, free, direction, slab_state)
        if index != -2:
            p = p + alpha * direction
            if index >= 0:
                box[index] = side
                p[index] = _bound(problem, side) - v[index]
            else:
                slab_state = side
            continue
        p = candidate
        gradient = h @ p + g0 + w * c + (nu * problem.a if slab_state != FREE else 0.0)
        release, _ = _worst_multiplier(gradient, box, slab_state, nu, DUAL_TOLERANCE * scale)
        if release == -2:
            break
        if release >= 0:
            box[release] = FREE
        else:
            slab_state = FREE
    return p, box, slab_state, w


def _initial_point(problem: _Problem) -> np.ndarray | None:
    """CPS's start: every v_j at the same fraction of [λ_min, λ_max], mid of the ω range."""
    total = float(np.sum(problem.a))
    width = problem.upper - problem.lower
    reach_low = problem.lower * total
    reach_high = problem.upper * total
    if reach_high < problem.slab_lower or reach_low > problem.slab_upper:
        return None
    if width <= 0.0:
        return np.full(problem.m, problem.lower)
    low = max(0.0, (problem.slab_lower - reach_low) / (width * total))
    high = min(1.0, (problem.slab_upper - reach_low) / (width * total))
    fraction = 0.5 * (low + high)
    return np.full(problem.m, problem.lower + fraction * width)


def _merit(problem: _Problem, v: np.ndarray) -> float:
    cost, _ = problem.cost_gradient(v)
    b = problem.boundedness(v)
    return cost + 0.5 * PENALTY * b * b


def _phase1(
    problem: _Problem,
    v: np.ndarray,
    box: np.ndarray,
    slab_state: int,
    tolerance: float,
) -> tuple[np.ndarray, np.ndarray, int, float, int]:
    """Penalized Gauss-Newton SQP until the relative step is below ``tolerance``.

    Returns (v, box, slab_state, w = μ²(b + cᵀp) of the last QP, iterations).
    """
    w = PENALTY * problem.boundedness(v)
    iterations = 0
    for _ in range(PHASE1_MAX_ITERATIONS):
        iterations += 1
        cost, g0 = problem.cost_gradient(v)
        b, c, _ = problem.boundedness_derivatives(v, second=False)
        p, new_box, new_slab, w = _qp(problem, v, b, c, g0, box, slab_state)
        slope = float((g0 + PENALTY * b * c) @ p)
        if not slope < 0.0:
            break
        merit = cost + 0.5 * PENALTY * b * b
        alpha = 1.0
        while alpha >= MIN_STEP:
            trial = np.clip(v + alpha * p, problem.lower, problem.upper)
            if _merit(problem, trial) <= merit + ARMIJO * alpha * slope:
                break
            alpha *= BACKTRACK
        if alpha < MIN_STEP:
            break
        if alpha == 1.0:
            v = v + p
            box, slab_state = new_box, new_slab
            v[box == LOWER] = problem.lower
            v[box == UPPER] = problem.upper
        else:
            v = np.clip(v + alpha * p, problem.lower, problem.upper)
        if float(np.max(np.abs(alpha * p))) <= tolerance * (1.0 + float(np.max(np.abs(v)))):
            break
    return v, box, slab_state, w, iterations


def _least_squares_multipliers(
    g0: np.ndarray, c: np.ndarray, a: np.ndarray | None
) -> tuple[float, float]:
    """(y, ν) minimizing ‖g0 + y c + ν a‖ (ν = 0 without a, or when [c a] is rank-deficient)."""
    cc = float(c @ c)
    if a is not None:
        ca = float(c @ a)
        aa = float(a @ a)
        determinant = cc * aa - ca * ca
        if abs(determinant) > SINGULAR * (abs(cc * aa) + ca * ca) and abs(determinant) > 1e-300:
            eg = -float(c @ g0)
            ea = -float(a @ g0)
            return (eg * aa - ca * ea) / determinant, (cc * ea - ca * eg) / determinant
    if cc <= 1e-300:
        return 0.0, 0.0
    return -float(c @ g0) / cc, 0.0


def _phase2(
    problem: _Problem, v: np.ndarray, box: np.ndarray, slab_state: int, y: float
) -> tuple[np.ndarray, bool, int]:
    """Newton on the exact KKT system from v with the working set (box, slab_state).

    Returns (v, converged, iterations); converged means b = 0, stationarity and
    multiplier signs hold within the stop tolerances, with every bound respected.
    """
    m = problem.m
    v = v.copy()
    box = box.copy()
    nu = 0.0
    for iteration in range(1, PHASE2_MAX_ITERATIONS + 1):
        free = box == FREE
        _, g0 = problem.cost_gradient(v)
        b, c, _ = problem.boundedness_derivatives(v, second=False)
        if iteration == 1 and abs(b) > MULTIPLIER_RESET:
            y, nu = _least_squares_multipliers(
                g0[free], c[free], problem.a[free] if slab_state != FREE else None
            )
        if not np.any(free):
            return v, abs(b) <= BOUNDEDNESS_STOP, iteration
        active_slab = slab_state != FREE
        slab_gap = _slab_target(problem, slab_state) - float(problem.a @ v) if active_slab else 0.0
        gradient = g0 + y * c + (nu * problem.a if active_slab else 0.0)
        scale = 1.0 + float(np.max(np.abs(g0)))
        # Strict stop; after RELAXED_AFTER iterations (an ill-conditioned working set whose
        # Newton steps only stir rounding noise) a looser one, still inside the final check.
        relax = RELAX_FACTOR if iteration > RELAXED_AFTER else 1.0
        if (
            float(np.max(np.abs(gradient[free]))) <= STATIONARITY_STOP * relax * scale
            and abs(b) <= BOUNDEDNESS_STOP * relax
            and abs(slab_gap) <= SLAB_STOP * (1.0 + abs(problem.base) + abs(problem.slab_upper))
        ):
            release, _ = _worst_multiplier(gradient, box, slab_state, nu, DUAL_TOLERANCE * scale)
            if release == -2:
                return v, True, iteration
            if release >= 0:
                box[release] = FREE
            else:
                slab_state = FREE
            continue
        _, _, curvature = problem.boundedness_derivatives(v, second=True)
        assert curvature is not None
        columns = [c[free]]
        d = [-b]
        if active_slab:
            columns.append(problem.a[free])
            d.append(slab_gap)
        stacked = np.stack(columns, axis=1)
        rhs = -g0[free]
        d_array = np.array(d)
        eps = np.zeros(len(d))
        h = (problem.hessian + y * curvature)[np.ix_(free, free)]
        status, step_free, multipliers = _eqp(h, rhs, stacked, d_array, eps)
        rho = 1.0
        while status == EQP_NOT_DEFINITE and rho <= 1e12:
            # W + ρCCᵀ is positive definite for ρ large when W is on the null space of Cᵀ.
            status, step_free, multipliers = _eqp(
                h + rho * stacked @ stacked.T, rhs + rho * stacked @ d_array, stacked, d_array, eps
            )
            rho *= 100.0
        if status != EQP_OK:
            return v, False, iteration
        step = np.zeros(m)
        step[free] = step_free
        y = float(multipliers[0])
        nu = float(multipliers[1]) if active_slab else 0.0
        alpha, index, side = _blocking(problem, v, free, step, slab_state)
        v = v + alpha * step
        if index >= 0:
            box[index] = side
            v[index] = _bound(problem, side)
        elif index == -1:
            slab_state = side
        if slab_state != FREE:
            # The ω bound is linear: put φ_n exactly on it (a rounding-level move).
            free = box == FREE
            a_free = problem.a[free]
            gap = _slab_target(problem, slab_state) - float(problem.a @ v)
            v[free] += gap * a_free / float(a_free @ a_free)
        if not math.isfinite(float(np.sum(v))):
            return v, False, iteration
    return v, False, PHASE2_MAX_ITERATIONS


def solve_one(
    delta: np.ndarray,
    g: float,
    lambda_min: float,
    lambda_max: float,
    omega_i_min: float,
    omega_i_max: float,
    z_bar: float,
    zd_bar: float,
    z_f: float,
) -> tuple[np.ndarray, int, bool]:
    """Solve one capture problem: (φ (n+1,), iterations, converged).

    Phase 1 first stops early (``PHASE1_EARLY_TOLERANCE``) and phase 2 polishes;
    only if that fails does phase 1 resume to full convergence and phase 2 run
    again. When both fail, φ is phase 1's point (least penalized violation).
    """
    problem = _Problem(
        np.asarray(delta, dtype=float),
        g,
        lambda_min,
        lambda_max,
        omega_i_min,
        omega_i_max,
        z_bar,
        zd_bar,
        z_f,
    )
    v = _initial_point(problem)
    if v is None:
        return np.full(problem.n + 1, np.nan), 0, False
    box = np.full(problem.m, EQUAL if problem.upper == problem.lower else FREE, dtype=np.int64)
    slab_state = EQUAL if problem.slab_upper == problem.slab_lower else FREE
    iterations = 0
    for tolerance in (PHASE1_EARLY_TOLERANCE, PHASE1_STEP_TOLERANCE):
        v, box, slab_state, w, count = _phase1(problem, v, box, slab_state, tolerance)
        iterations += count
        exact, converged, count = _phase2(problem, v, box, slab_state, w)
        iterations += count
        if converged:
            return problem.phi(exact), iterations, True
    return problem.phi(v), iterations, False
