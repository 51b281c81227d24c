"""The capture problem of SPEC §2: its description, its solution and its check.

Unknowns φ_1 … φ_n of the time-free parametrization (φ_0 = 0)::

    minimize   Σ_(j=1)^(n−1) (λ_j − λ_(j−1))²,   λ_j = (φ_(j+1) − φ_j) / δ_j
    subject to b(φ) = Σ_j δ_j / (√φ_(j+1) + √φ_j) − (ż_i + √φ_n z̄_i) / g = 0
               ω_i,min² ≤ φ_n ≤ ω_i,max²
               λ_min δ_j ≤ φ_(j+1) − φ_j ≤ λ_max δ_j          (j = 1 … n−1)
               φ_1 = δ_0 g / z̄_f

The boundedness equality ``b = 0`` is enforced exactly (not as a penalty), and
every solution a backend returns is checked here against all constraints
before it is called ``optimal``. Backends live in ``footfall.solver.backends``: ``fast``
(the default, a compiled active-set SQP with a pure numpy twin ``numpy``) and
``casadi`` (IPOPT, the reference).

Units: g in m/s², λ and ω² in 1/s², ω in 1/s, heights in m, ż in m/s, b in s,
φ in 1/s² (φ = (s ω)² with s dimensionless).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from footfall.solver.backends import BACKENDS

__all__ = [
    "BACKENDS",
    "BOUNDEDNESS_TOLERANCE",
    "LINEAR_TOLERANCE",
    "SCALAR_PARAMETERS",
    "STATUSES",
    "BatchSolution",
    "BatchSolver",
    "CaptureProblem",
    "CaptureSolution",
    "accept",
    "boundedness_residual",
    "cost_of",
    "derive_numpy",
    "linear_violation",
    "solve",
    "solve_batch",
    "stiffnesses",
    "validate_delta",
]

STATUSES: tuple[str, ...] = ("optimal", "infeasible")

SCALAR_PARAMETERS: tuple[str, ...] = (
    "g",
    "lambda_min",
    "lambda_max",
    "omega_i_min",
    "omega_i_max",
    "z_bar",
    "zd_bar",
    "z_f",
)

BOUNDEDNESS_TOLERANCE = 1e-9
"""Largest |b(φ)|, in s, of a solution called optimal."""

LINEAR_TOLERANCE = 1e-12
"""Largest violation of a linear constraint, relative to max(1, max φ), of an optimal solution."""


def _finite_scalar(name: str, value: Any) -> float:
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a real number, got {value!r}") from None
    if not math.isfinite(number):
        raise ValueError(f"{name} must be finite, got {number!r}")
    return number


def _check_scalars(values: Mapping[str, float], where: str = "") -> None:
    """Raise ValueError naming the first parameter that breaks its rule."""
    for name in ("g", "z_bar", "z_f"):
        if not values[name] > 0.0:
            raise ValueError(f"{name} must be > 0{where}, got {values[name]!r}")
    for name in ("lambda_min", "omega_i_min"):
        if not values[name] >= 0.0:
            raise ValueError(f"{name} must be >= 0{where}, got {values[name]!r}")
    if values["lambda_min"] > values["lambda_max"]:
        raise ValueError(
            f"lambda_min must be <= lambda_max{where}, got lambda_min={values['lambda_min']!r}"
            f" > lambda_max={values['lambda_max']!r}"
        )
    if values["omega_i_min"] > values["omega_i_max"]:
        raise ValueError(
            f"omega_i_min must be <= omega_i_max{where}, got omega_i_min={values['omega_i_min']!r}"
            f" > omega_i_max={values['omega_i_max']!r}"
        )


def validate_delta(delta: Any, *, batch: bool = False) -> np.ndarray:
    """The partition δ as a float array: (n,) (or (B, n) when ``batch``), n ≥ 2, δ > 0.

    Raises:
        ValueError: naming ``delta`` when it is not numeric, has the wrong shape,
            fewer than 2 intervals, a non-finite or a non-positive entry.
    """
    try:
        array = np.array(delta, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"delta must be an array of real numbers, got {delta!r}") from None
    allowed = (1, 2) if batch else (1,)
    if array.ndim not in allowed:
        shape = "(n,) or (B, n)" if batch else "(n,)"
        raise ValueError(f"delta must have shape {shape}, got shape {array.shape}")
    if array.shape[-1] < 2:
        raise ValueError(f"delta must have n >= 2 entries, got n = {array.shape[-1]}")
    if not np.all(np.isfinite(array)):
        raise ValueError("delta must be finite, got a NaN or infinite entry")
    if not np.all(array > 0.0):
        raise ValueError(f"delta must be > 0 everywhere, got min(delta) = {float(array.min())!r}")
    return array


@dataclass(frozen=True)
class CaptureProblem:
    """One capture problem (SPEC §2), validated on construction.

    Attributes:
        g: Gravity, in m/s², > 0.
        lambda_min: Smallest stiffness λ, in 1/s², >= 0.
        lambda_max: Largest stiffness λ, in 1/s², >= lambda_min.
        omega_i_min: Smallest initial damping ω_i, in 1/s, >= 0.
        omega_i_max: Largest initial damping ω_i, in 1/s, >= omega_i_min.
        z_bar: Initial CoM height above the contact z̄_i, in m, > 0.
        zd_bar: Its rate ż_i, in m/s.
        z_f: Final CoM height z̄_f, in m, > 0 (λ_0 = g / z_f).
        delta: ``(n,)`` partition δ_j = s_(j+1)² − s_j², n >= 2, all > 0.
    """

    g: float
    lambda_min: float
    lambda_max: float
    omega_i_min: float
    omega_i_max: float
    z_bar: float
    zd_bar: float
    z_f: float
    delta: np.ndarray

    def __post_init__(self) -> None:
        values = {name: _finite_scalar(name, getattr(self, name)) for name in SCALAR_PARAMETERS}
        _check_scalars(values)
        for name, value in values.items():
            object.__setattr__(self, name, value)
        delta = validate_delta(self.delta)
        delta.setflags(write=False)
        object.__setattr__(self, "delta", delta)

    @property
    def n(self) -> int:
        """Number of intervals of the partition."""
        return int(self.delta.shape[0])

    @classmethod
    def from_params(cls, params: Mapping[str, Any]) -> CaptureProblem:
        """Build from a ``params`` object of the ``data/cps`` JSON files.

        Extra keys (``s``) are ignored; a missing key raises ValueError naming it.
        """
        if not isinstance(params, Mapping):
            raise ValueError(f"params must be an object, got {type(params).__name__}")
        missing = [name for name in (*SCALAR_PARAMETERS, "delta") if name not in params]
        if missing:
            raise ValueError(f"params is missing {', '.join(missing)}")
        return cls(**{name: params[name] for name in SCALAR_PARAMETERS}, delta=params["delta"])

    def parameters(self) -> dict[str, float]:
        """The scalar parameters as a dict (the keyword arguments of ``solve_batch``)."""
        return {name: float(getattr(self, name)) for name in SCALAR_PARAMETERS}


@dataclass(frozen=True)
class CaptureSolution:
    """The solution of one capture problem.

    Attributes:
        status: ``"optimal"`` (checked against every constraint) or ``"infeasible"``.
        phi: ``(n+1,)`` φ_0 … φ_n in 1/s², φ_0 = 0. For an infeasible problem the
            backend's last iterate (least violation it found), NaN when no point
            satisfies the linear constraints.
        lambda_: ``(n,)`` stiffnesses λ_0 … λ_(n−1), in 1/s².
        omega_i: Initial damping ω_i = √φ_n, in 1/s.
        cost: Σ (λ_j − λ_(j−1))², without the ½, in 1/s⁴.
        boundedness_residual: b(φ), in s.
        iterations: SQP iterations of the backend.
        backend: Name of the backend that solved it.
    """

    status: str
    phi: np.ndarray
    lambda_: np.ndarray
    omega_i: float
    cost: float
    boundedness_residual: float
    iterations: int
    backend: str

    @property
    def optimal(self) -> bool:
        """True when the status is ``"optimal"``."""
        return self.status == "optimal"


@dataclass(frozen=True)
class BatchSolution:
    """Solutions of B capture problems with the same n, as arrays.

    Attributes:
        optimal: ``(B,)`` bool, True where the status is ``"optimal"``.
        phi: ``(B, n+1)`` φ_0 … φ_n per problem (see ``CaptureSolution.phi``).
        lambda_: ``(B, n)`` λ_0 … λ_(n−1).
        omega_i: ``(B,)`` √φ_n.
        cost: ``(B,)`` Σ (λ_j − λ_(j−1))².
        boundedness_residual: ``(B,)`` b(φ), in s.
        iterations: ``(B,)`` int SQP iterations.
        backend: Name of the backend.
    """

    optimal: np.ndarray
    phi: np.ndarray
    lambda_: np.ndarray
    omega_i: np.ndarray
    cost: np.ndarray
    boundedness_residual: np.ndarray
    iterations: np.ndarray
    backend: str = "fast"

    def __len__(self) -> int:
        return int(self.optimal.shape[0])

    def item(self, k: int) -> CaptureSolution:
        """The k-th problem's solution as a ``CaptureSolution``."""
        if not -len(self) <= k < len(self):
            raise IndexError(f"k must be in [-{len(self)}, {len(self)}), got {k}")
        return CaptureSolution(
            status="optimal" if bool(self.optimal[k]) else "infeasible",
            phi=self.phi[k].copy(),
            lambda_=self.lambda_[k].copy(),
            omega_i=float(self.omega_i[k]),
            cost=float(self.cost[k]),
            boundedness_residual=float(self.boundedness_residual[k]),
            iterations=int(self.iterations[k]),
            backend=self.backend,
        )


# ---------------------------------------------------------------------------
# Pure functions of φ (batched: leading axes are problems)


def boundedness_residual(
    phi: np.ndarray, delta: np.ndarray, g: Any, z_bar: Any, zd_bar: Any
) -> np.ndarray:
    """b(φ) = Σ δ_j / (√φ_(j+1) + √φ_j) − (ż_i + √φ_n z̄_i)/g, in s.

    Args:
        phi: ``(..., n+1)`` φ_0 … φ_n, in 1/s² (non-negative).
        delta: ``(..., n)`` partition.
        g: Gravity, in m/s² (scalar or array broadcasting with ``phi[..., 0]``).
        z_bar: CoM height above the contact z̄_i, in m (idem).
        zd_bar: Its rate ż_i, in m/s (idem).
    """
    root = np.sqrt(phi)
    terms = delta / (root[..., 1:] + root[..., :-1])
    return np.sum(terms, axis=-1) - (np.asarray(zd_bar) + root[..., -1] * z_bar) / g


def stiffnesses(phi: np.ndarray, delta: np.ndarray) -> np.ndarray:
    """λ_j = (φ_(j+1) − φ_j) / δ_j, ``(..., n)``, in 1/s²."""
    return np.diff(phi, axis=-1) / delta


def cost_of(phi: np.ndarray, delta: np.ndarray) -> np.ndarray:
    """Σ_(j=1)^(n−1) (λ_j − λ_(j−1))², without the ½, in 1/s⁴."""
    return np.sum(np.diff(stiffnesses(phi, delta), axis=-1) ** 2, axis=-1)


def linear_violation(
    phi: np.ndarray,
    delta: np.ndarray,
    g: Any,
    lambda_min: Any,
    lambda_max: Any,
    omega_i_min: Any,
    omega_i_max: Any,
    z_f: Any,
) -> np.ndarray:
    """Largest violation of the linear constraints, relative to max(1, max φ).

    Covers φ_0 = 0, φ_1 = δ_0 g/z̄_f, the increments λ_min δ_j ≤ φ_(j+1) − φ_j ≤
    λ_max δ_j (j ≥ 1) and ω_min² ≤ φ_n ≤ ω_max². NaN φ gives +inf.
    """
    lambda_min = np.asarray(lambda_min, dtype=float)[..., None]
    lambda_max = np.asarray(lambda_max, dtype=float)[..., None]
    increments = np.diff(phi, axis=-1)[..., 1:]
    rest = delta[..., 1:]
    worst = np.maximum(
        np.max(lambda_min * rest - increments, axis=-1),
        np.max(increments - lambda_max * rest, axis=-1),
    )
    first = np.abs(phi[..., 1] - delta[..., 0] * np.asarray(g) / np.asarray(z_f))
    last = np.maximum(
        np.asarray(omega_i_min) ** 2 - phi[..., -1], phi[..., -1] - np.asarray(omega_i_max) ** 2
    )
    worst = np.maximum(np.maximum(worst, first), np.maximum(last, np.abs(phi[..., 0])))
    scale = np.maximum(1.0, np.max(np.abs(phi), axis=-1))
    relative = np.maximum(worst, 0.0) / scale
    return np.where(np.all(np.isfinite(phi), axis=-1), relative, np.inf)


def accept(
    phi: np.ndarray,
    delta: np.ndarray,
    g: Any,
    lambda_min: Any,
    lambda_max: Any,
    omega_i_min: Any,
    omega_i_max: Any,
    z_bar: Any,
    zd_bar: Any,
    z_f: Any,
) -> tuple[np.ndarray, np.ndarray]:
    """The constraint check every solution passes before it is called optimal.

    Args:
        phi: ``(..., n+1)`` candidate φ_0 … φ_n, in 1/s².
        delta: ``(..., n)`` partition.
        g: Gravity, in m/s².
        lambda_min: Smallest stiffness, in 1/s².
        lambda_max: Largest stiffness, in 1/s².
        omega_i_min: Smallest initial damping, in 1/s.
        omega_i_max: Largest initial damping, in 1/s.
        z_bar: Initial CoM height above the contact, in m.
        zd_bar: Its rate, in m/s.
        z_f: Final CoM height, in m.

    Returns:
        ``(ok, residual)``: ``ok`` is True where φ is finite, satisfies every
        linear constraint within ``LINEAR_TOLERANCE`` (relative) and |b(φ)| ≤
        ``BOUNDEDNESS_TOLERANCE``; ``residual`` is b(φ) in s.
    """
    with np.errstate(invalid="ignore", divide="ignore"):
        residual = boundedness_residual(np.maximum(phi, 0.0), delta, g, z_bar, zd_bar)
        violation = linear_violation(
            phi, delta, g, lambda_min, lambda_max, omega_i_min, omega_i_max, z_f
        )
    return _acceptable(violation, residual), residual


def _acceptable(violation: np.ndarray, residual: np.ndarray) -> np.ndarray:
    return (violation <= LINEAR_TOLERANCE) & (np.abs(residual) <= BOUNDEDNESS_TOLERANCE)


def derive_numpy(
    phi: np.ndarray, delta: np.ndarray, table: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """b(φ), relative linear violation, λ, cost and ω_i of B candidate solutions.

    Args:
        phi: ``(B, n+1)``.
        delta: ``(B, n)``.
        table: ``(B, 8)`` scalars in the order of ``SCALAR_PARAMETERS``.

    Returns:
        ``(residual (B,), violation (B,), lambda_ (B, n), cost (B,), omega_i (B,))``.
        The compiled kernel's ``derive`` computes the same (tests check it).
    """
    values = {key: table[:, index] for index, key in enumerate(SCALAR_PARAMETERS)}
    with np.errstate(invalid="ignore", divide="ignore"):
        residual = boundedness_residual(
            np.maximum(phi, 0.0), delta, values["g"], values["z_bar"], values["zd_bar"]
        )
        violation = linear_violation(
            phi,
            delta,
            values["g"],
            values["lambda_min"],
            values["lambda_max"],
            values["omega_i_min"],
            values["omega_i_max"],
            values["z_f"],
        )
        lambda_ = stiffnesses(phi, delta)
        cost = np.sum(np.diff(lambda_, axis=-1) ** 2, axis=-1)
        omega_i = np.where(np.isfinite(phi[:, -1]), np.sqrt(np.maximum(phi[:, -1], 0.0)), np.nan)
    return residual, violation, lambda_, cost, omega_i


# ---------------------------------------------------------------------------
# Solving


def _backend(name: str) -> Any:
    from footfall.solver.backends import get_backend

    return get_backend(name)


def _broadcast_parameters(
    delta: np.ndarray, parameters: Mapping[str, Any]
) -> tuple[np.ndarray, np.ndarray]:
    """Broadcast and validate the scalars for B problems: (delta unchanged, table (B, 8)).

    B is 1 for scalars with an (n,) delta, the length of the arrays, or the
    first axis of a (B, n) delta.
    """
    values = [parameters[name] for name in SCALAR_PARAMETERS]
    if all(isinstance(value, float | int) for value in values):
        # Common case (one problem, or one set of scalars for a (B, n) delta): checked in Python.
        g, lambda_min, lambda_max, omega_i_min, omega_i_max, z_bar, zd_bar, z_f = values
        table = np.empty((delta.shape[0] if delta.ndim == 2 else 1, len(values)))
        table[:] = values
        if not (
            math.isfinite(lambda_max + omega_i_max + zd_bar)
            and 0.0 < g < math.inf
            and 0.0 < z_bar < math.inf
            and 0.0 < z_f < math.inf
            and 0.0 <= lambda_min <= lambda_max
            and 0.0 <= omega_i_min <= omega_i_max
        ):
            _explain_bad_table(table)
    else:
        table = _parameter_table(delta, values)
        _check_table(table)
    return delta, table


def _check_table(table: np.ndarray) -> None:
    """Raise ValueError (naming the parameter) unless every row is a valid problem."""
    if table.shape[0] == 0:
        return
    low = table.min(axis=0)
    high = table.max(axis=0)
    gaps = (table[:, 2] - table[:, 1]).min(), (table[:, 4] - table[:, 3]).min()
    if not (
        np.isfinite(low).all()
        and np.isfinite(high).all()
        and low[0] > 0.0
        and low[5] > 0.0
        and low[7] > 0.0
        and low[1] >= 0.0
        and low[3] >= 0.0
        and gaps[0] >= 0.0
        and gaps[1] >= 0.0
    ):
        _explain_bad_table(table)


def _parameter_table(delta: np.ndarray, values: list[Any]) -> np.ndarray:
    """(B, 8) table of scalars or (B,) arrays broadcast together (and with a (B, n) delta)."""
    arrays: dict[str, np.ndarray] = {}
    for name, value in zip(SCALAR_PARAMETERS, values, strict=True):
        if isinstance(value, float | int):
            continue
        try:
            column = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(
                f"{name} must be a real number or an array of them, got {value!r}"
            ) from None
        if column.ndim > 1:
            raise ValueError(
                f"{name} must be a scalar or have shape (B,), got shape {column.shape}"
            )
        arrays[name] = column
    shapes = {name: column.shape for name, column in arrays.items()}
    if delta.ndim == 2:
        shapes["delta"] = delta.shape[:1]
    sizes = {shape[0] for shape in shapes.values() if shape} - {1}
    if len(sizes) > 1:
        listing = ", ".join(f"{name} {shape}" for name, shape in shapes.items())
        raise ValueError(f"parameters must broadcast to one batch size B, got {listing}")
    size = sizes.pop() if sizes else 1
    table = np.empty((size, len(SCALAR_PARAMETERS)))
    for index, name in enumerate(SCALAR_PARAMETERS):
        table[:, index] = arrays.get(name, values[index])
    return table


def _explain_bad_table(table: np.ndarray) -> None:
    """Raise the ValueError naming the first parameter of the table that breaks its rule."""
    values = {name: table[:, index] for index, name in enumerate(SCALAR_PARAMETERS)}
    for name, column in values.items():
        bad = np.flatnonzero(~np.isfinite(column))
        if bad.size:
            raise ValueError(
                f"{name} must be finite, got {float(column[bad[0]])!r} at index {bad[0]}"
            )
    for name in ("g", "z_bar", "z_f"):
        bad = np.flatnonzero(~(values[name] > 0.0))
        if bad.size:
            raise ValueError(
                f"{name} must be > 0, got {float(values[name][bad[0]])!r} at index {bad[0]}"
            )
    for name in ("lambda_min", "omega_i_min"):
        bad = np.flatnonzero(~(values[name] >= 0.0))
        if bad.size:
            raise ValueError(
                f"{name} must be >= 0, got {float(values[name][bad[0]])!r} at index {bad[0]}"
            )
    for low, high in (("lambda_min", "lambda_max"), ("omega_i_min", "omega_i_max")):
        bad = np.flatnonzero(values[low] > values[high])
        if bad.size:
            k = bad[0]
            raise ValueError(
                f"{low} must be <= {high}, got {low}={float(values[low][k])!r} > "
                f"{high}={float(values[high][k])!r} at index {k}"
            )


def _finish(
    raw: tuple[np.ndarray, np.ndarray, np.ndarray],
    delta: np.ndarray,
    table: np.ndarray,
    name: str,
) -> BatchSolution:
    """Check every backend answer and derive λ, ω_i, cost, b for all problems.

    ``raw`` is the backend's ``(phi (B, n+1), iterations (B,), converged (B,))``;
    a problem is optimal only where the backend converged AND the constraint
    check passes (``accept``: compiled when the kernel is built, else numpy).
    """
    from footfall.solver.backends import fast

    raw_phi, iterations, converged = raw
    derived = fast.derive(raw_phi, delta, table)
    if derived is None:
        derived = derive_numpy(raw_phi, delta, table)
    residual, violation, lambda_, cost, omega_i = derived
    ok = _acceptable(violation, residual) & np.asarray(converged, dtype=bool)
    return BatchSolution(
        optimal=ok,
        phi=raw_phi,
        lambda_=lambda_,
        omega_i=omega_i,
        cost=cost,
        boundedness_residual=residual,
        iterations=np.asarray(iterations, dtype=np.int64),
        backend=name,
    )


class BatchSolver:
    """Solves batches of capture problems sharing n (and usually δ), built once.

    The planner keeps one per partition and calls ``solve`` every tick with the
    parameters of its candidate problems.

    Args:
        delta: ``(n,)`` partition shared by every problem, or ``(B, n)`` one per problem.
        backend: Backend name (``"fast"``, ``"numpy"``, ``"casadi"``).
    """

    def __init__(self, delta: Any, backend: str = "fast") -> None:
        self.delta = validate_delta(delta, batch=True)
        self.delta.setflags(write=False)
        self.backend_name = backend
        self._backend = _backend(backend)
        self._prepared = self._backend.prepare(self.delta.shape[-1])
        self._tiled: dict[int, np.ndarray] = {}  # (n,) delta repeated for a batch size

    @property
    def n(self) -> int:
        """Number of intervals."""
        return int(self.delta.shape[-1])

    def solve(
        self,
        *,
        g: Any,
        lambda_min: Any,
        lambda_max: Any,
        omega_i_min: Any,
        omega_i_max: Any,
        z_bar: Any,
        zd_bar: Any,
        z_f: Any,
    ) -> BatchSolution:
        """Solve the problems whose scalars (or ``(B,)`` arrays) are given.

        Infeasible problems are reported per problem in ``optimal``; only
        malformed parameters raise ``ValueError``.
        """
        delta, table = _broadcast_parameters(
            self.delta,
            {
                "g": g,
                "lambda_min": lambda_min,
                "lambda_max": lambda_max,
                "omega_i_min": omega_i_min,
                "omega_i_max": omega_i_max,
                "z_bar": z_bar,
                "zd_bar": zd_bar,
                "z_f": z_f,
            },
        )
        if delta.ndim == 1:
            size = table.shape[0]
            tiled = self._tiled.get(size)
            if tiled is None:
                tiled = np.ascontiguousarray(np.broadcast_to(delta, (size, delta.shape[0])))
                tiled.setflags(write=False)
                self._tiled[size] = tiled
            delta = tiled
        raw = self._backend.solve_raw(self._prepared, delta, table)
        return _finish(raw, delta, table, self.backend_name)


def solve_batch(
    delta: Any,
    *,
    g: Any,
    lambda_min: Any,
    lambda_max: Any,
    omega_i_min: Any,
    omega_i_max: Any,
    z_bar: Any,
    zd_bar: Any,
    z_f: Any,
    backend: str = "fast",
) -> BatchSolution:
    """Solve B capture problems of the same n in one call.

    Args:
        delta: ``(n,)`` shared partition or ``(B, n)``.
        g: Gravity, in m/s².
        lambda_min: Smallest stiffness, in 1/s².
        lambda_max: Largest stiffness, in 1/s².
        omega_i_min: Smallest initial damping, in 1/s.
        omega_i_max: Largest initial damping, in 1/s.
        z_bar: Initial CoM height above the contact, in m.
        zd_bar: Its rate, in m/s.
        z_f: Final CoM height, in m.
        backend: Backend name.

    Each of the eight parameters is a scalar or a ``(B,)`` array; they broadcast
    together (and with a ``(B, n)`` delta) to B problems.

    Returns:
        The ``BatchSolution``; infeasibility is reported per problem, never raised.
    """
    return BatchSolver(delta, backend=backend).solve(
        g=g,
        lambda_min=lambda_min,
        lambda_max=lambda_max,
        omega_i_min=omega_i_min,
        omega_i_max=omega_i_max,
        z_bar=z_bar,
        zd_bar=zd_bar,
        z_f=z_f,
    )


def solve(problem: CaptureProblem, backend: str = "fast") -> CaptureSolution:
    """Solve one capture problem; the solution is checked before it is called optimal."""
    if not isinstance(problem, CaptureProblem):
        raise ValueError(f"problem must be a CaptureProblem, got {type(problem).__name__}")
    engine = _backend(backend)
    table = np.array([[getattr(problem, name) for name in SCALAR_PARAMETERS]])
    delta = problem.delta[None, :]
    raw = engine.solve_raw(engine.prepare(problem.n), delta, table)
    return _finish(raw, delta, table, backend).item(0)
