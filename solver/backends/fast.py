"""Backend ``fast``: the compiled active-set SQP, else its numpy twin.

The C extension ``footfall.solver.backends._active_set`` is built by ``pip install -e .``
(setup.py); without it (no compiler) this backend falls back to
``footfall.solver.backends.active_set`` with the same answers, only slower.
"""

from __future__ import annotations

from types import ModuleType

import numpy as np

from footfall.solver.backends import active_set

_kernel: ModuleType | None
try:
    from footfall.solver.backends import _active_set as _kernel
except ImportError:  # pragma: no cover - only without a compiler
    _kernel = None

COMPILED = _kernel is not None
"""True when the C kernel is in use."""


def prepare(n: int) -> int:
    """Nothing to build: returns n."""
    return n


def solve_raw(
    prepared: int, delta: np.ndarray, table: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Solve B problems: ``(phi (B, n+1), iterations (B,), converged (B,))``."""
    if _kernel is None:
        return active_set.solve_raw(prepared, delta, table)
    size, n = delta.shape
    phi = np.empty((size, n + 1))
    iterations = np.empty(size, dtype=np.int64)
    converged = np.empty(size, dtype=np.uint8)
    _kernel.solve(
        size,
        n,
        np.ascontiguousarray(delta, dtype=float),
        np.ascontiguousarray(table, dtype=float),
        phi,
        iterations,
        converged,
    )
    return phi, iterations, converged.astype(bool)


def derive(
    phi: np.ndarray, delta: np.ndarray, table: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None:
    """Compiled ``footfall.solver.capture_problem.derive_numpy``; None without the kernel."""
    if _kernel is None:
        return None
    size, n = delta.shape
    residual = np.empty(size)
    violation = np.empty(size)
    lambda_ = np.empty((size, n))
    cost = np.empty(size)
    omega_i = np.empty(size)
    _kernel.derive(
        size,
        n,
        np.ascontiguousarray(delta, dtype=float),
        np.ascontiguousarray(table, dtype=float),
        np.ascontiguousarray(phi, dtype=float),
        residual,
        violation,
        lambda_,
        cost,
        omega_i,
    )
    return residual, violation, lambda_, cost, omega_i
