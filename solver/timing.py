"""Time along a capture-problem solution: t(s), its inverse, and the switch index s_c.

SPEC §2 and §4 (step 4). The solution is given by the partition
0 = s_0 < s_1 < ... < s_n = 1 and φ_j = φ(s_j) (φ_0 = 0), with λ constant,
λ_j = (φ_(j+1) - φ_j)/δ_j, on (s_j, s_(j+1)]. Then φ(s) = φ_j + λ_j (s² - s_j²)
and s ω(s) = sqrt(φ(s)). Time runs from t(1) = 0 and dt = -ds/(s ω(s)), so
t(0) = +inf. Pure numpy; times in s, ω in 1/s, λ in 1/s².
"""

from __future__ import annotations

import numpy as np


def partition_from_delta(delta: np.ndarray) -> np.ndarray:
    """Grid s_0 = 0 < ... < s_n = 1 from δ_j = s_(j+1)² - s_j².

    Args:
        delta: ``(n,)`` positive increments of s², summing to 1.

    Returns:
        ``(n+1,)`` grid s_j.

    Raises:
        ValueError: ``delta`` not a positive finite ``(n,)`` array summing to 1.
    """
    increments = np.asarray(delta, dtype=float)
    if increments.ndim != 1 or increments.shape[0] < 1:
        raise ValueError(f"delta: expected an (n,) array, got shape {increments.shape}")
    if not np.all(np.isfinite(increments)) or np.any(increments <= 0.0):
        raise ValueError(f"delta: expected positive finite increments, got {increments.tolist()}")
    total = float(np.sum(increments))
    if abs(total - 1.0) > 1e-9:
        raise ValueError(f"delta: expected increments summing to 1, got a sum of {total!r}")
    squares = np.concatenate(([0.0], np.cumsum(increments)))
    squares[-1] = 1.0
    return np.asarray(np.sqrt(squares))


def uniform_partition(n: int) -> np.ndarray:
    """Uniform grid s_j = j/n and its δ_j (CPS's resampling).

    Args:
        n: Number of segments, >= 2.

    Returns:
        ``(n,)`` δ_j = s_(j+1)² - s_j².

    Raises:
        ValueError: ``n`` < 2.
    """
    if int(n) != n or n < 2:
        raise ValueError(f"n: expected an integer >= 2, got {n}")
    grid = np.linspace(0.0, 1.0, int(n) + 1)
    return np.asarray(np.diff(grid**2))


def _segment_time(
    lower: np.ndarray,
    upper: np.ndarray,
    phi_lower: np.ndarray,
    phi_upper: np.ndarray,
    stiffness_j: np.ndarray,
) -> np.ndarray:
    """Time to go from s = upper down to s = lower inside one segment.

    ∫_lower^upper ds/sqrt(φ(s)) with φ(s) = κ + λ s², written with log1p so
    that it stays accurate as λ -> 0 (where it is (upper - lower)/sqrt(κ)).
    """
    root = np.sqrt(np.maximum(stiffness_j, 0.0))
    root_lower = np.sqrt(np.maximum(phi_lower, 0.0))
    root_upper = np.sqrt(np.maximum(phi_upper, 0.0))
    with np.errstate(divide="ignore", invalid="ignore"):
        span = (upper - lower) * (1.0 + root * (upper + lower) / (root_lower + root_upper))
        ratio = span / (root * lower + root_lower)
        scaled = root * ratio
        factor = np.where(scaled > 1e-12, np.log1p(scaled) / np.where(scaled > 0, scaled, 1.0),
                          1.0 - 0.5 * scaled)
        result = np.where(upper > lower, factor * ratio, 0.0)
    return np.asarray(np.where(np.isnan(result), np.inf, result))


def phi_at(s: np.ndarray, phi: np.ndarray, grid: np.ndarray) -> np.ndarray:
    """φ(s) = φ_j + λ_j (s² - s_j²) for s in (s_j, s_(j+1)].

    Args:
        s: ``(...)`` indices in [0, 1].
        phi: ``(n+1,)`` φ_0..φ_n, in 1/s².
        grid: ``(n+1,)`` s_0..s_n.

    Returns:
        ``(...)`` φ(s), in 1/s².
    """
    values = np.asarray(phi, dtype=float)
    points = np.clip(np.asarray(s, dtype=float), 0.0, 1.0)
    lambdas = np.diff(values) / np.diff(grid**2)
    segment = np.clip(np.searchsorted(grid, points, side="left") - 1, 0, len(lambdas) - 1)
    return np.asarray(values[segment] + lambdas[segment] * (points**2 - grid[segment] ** 2))


def node_times(phi: np.ndarray, grid: np.ndarray) -> np.ndarray:
    """Times t(s_j) of the grid nodes, t(s_n) = 0, t(s_0) = +inf.

    Args:
        phi: ``(..., n+1)`` φ_0..φ_n, in 1/s² (batched over leading axes).
        grid: ``(n+1,)`` s_0..s_n.

    Returns:
        ``(..., n+1)`` node times, in s.
    """
    values = np.asarray(phi, dtype=float)
    lambdas = np.diff(values, axis=-1) / np.diff(grid**2)
    durations = _segment_time(grid[:-1], grid[1:], values[..., :-1], values[..., 1:], lambdas)
    # t(s_j) = sum of the durations of segments j..n-1
    tail = np.cumsum(durations[..., ::-1], axis=-1)[..., ::-1]
    zeros = np.zeros(values.shape[:-1] + (1,))
    return np.asarray(np.concatenate((tail, zeros), axis=-1))


def time_at(s: np.ndarray, phi: np.ndarray, grid: np.ndarray) -> np.ndarray:
    """Closed-form t(s) of SPEC §2 for one solution.

    Inside segment j, t(s) = t(s_(j+1)) + ln((√λ_j s_(j+1) + √φ_(j+1)) /
    (√λ_j s + √φ(s))) / √λ_j, and (s_(j+1) - s)/√κ_j when λ_j = 0.

    Args:
        s: ``(...)`` indices in [0, 1].
        phi: ``(n+1,)`` φ_0..φ_n, in 1/s².
        grid: ``(n+1,)`` s_0..s_n.

    Returns:
        ``(...)`` times t(s) >= 0, in s (+inf at s = 0).
    """
    values = np.asarray(phi, dtype=float)
    points = np.clip(np.asarray(s, dtype=float), 0.0, 1.0)
    lambdas = np.diff(values) / np.diff(grid**2)
    nodes = node_times(values, grid)
    segment = np.clip(np.searchsorted(grid, points, side="left") - 1, 0, len(lambdas) - 1)
    phi_s = values[segment] + lambdas[segment] * (points**2 - grid[segment] ** 2)
    inside = _segment_time(
        points, grid[segment + 1], phi_s, values[segment + 1], lambdas[segment]
    )
    return np.asarray(nodes[segment + 1] + inside)


def index_at_time(t: np.ndarray, phi: np.ndarray, grid: np.ndarray) -> np.ndarray:
    """Inverse of ``time_at``: the index s(t) for times t >= 0.

    Inside segment j, with Δ = t - t(s_(j+1)), A = √λ_j s_(j+1) + √φ_(j+1),
    X = A e^(-√λ_j Δ) and κ_j = φ_j - λ_j s_j²: s = (X² - κ_j)/(2 √λ_j X)
    (s = s_(j+1) - √κ_j Δ when λ_j = 0).

    Args:
        t: ``(...)`` times >= 0, in s.
        phi: ``(n+1,)`` φ_0..φ_n, in 1/s².
        grid: ``(n+1,)`` s_0..s_n.

    Returns:
        ``(...)`` indices s(t) in [0, 1].
    """
    values = np.asarray(phi, dtype=float)
    times = np.maximum(np.asarray(t, dtype=float), 0.0)
    lambdas = np.diff(values) / np.diff(grid**2)
    nodes = node_times(values, grid)  # decreasing in j
    # segment j holds t in [t(s_(j+1)), t(s_j))
    segment = np.clip(np.searchsorted(-nodes, -times, side="right") - 1, 0, len(lambdas) - 1)
    lam = lambdas[segment]
    root = np.sqrt(np.maximum(lam, 0.0))
    upper = grid[segment + 1]
    elapsed = times - nodes[segment + 1]
    kappa = values[segment] - lam * grid[segment] ** 2
    anchor = root * upper + np.sqrt(np.maximum(values[segment + 1], 0.0))
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        decayed = anchor * np.exp(-root * elapsed)
        curved = (decayed**2 - kappa) / (2.0 * root * decayed)
        straight = upper - np.sqrt(np.maximum(kappa, 0.0)) * elapsed
        result = np.where(root > 1e-9, curved, straight)
    return np.asarray(np.clip(np.where(np.isfinite(result), result, 0.0), 0.0, 1.0))


class SwitchTimer:
    """``switch_time`` for one partition, with the grid's constants computed once.

    Args:
        grid: ``(n+1,)`` s_0 = 0 < ... < s_n = 1, n >= 2.
    """

    def __init__(self, grid: np.ndarray) -> None:
        self.grid = np.asarray(grid, dtype=float)
        self.squares = self.grid**2
        self.widths = np.diff(self.squares)
        self.n = self.grid.shape[0] - 1

    def __call__(
        self, phi: np.ndarray, alpha: np.ndarray, exit_fraction: np.ndarray
    ) -> np.ndarray:
        """Switch times t_c, in s, of ``(B, n+1)`` solutions with ``(B,)`` α and μ.

        See ``switch_time`` for the definition and the limits. Segment times
        use the logarithm of SPEC §2 directly, which needs λ_j > 0: capture
        problem solutions have λ_j >= λ_min > 0 (j >= 1) and λ_0 = g/z̄_f > 0
        (a λ_j below 1e-12 1/s² is taken as 1e-12).
        """
        count = phi.shape[0]
        n = self.n
        grid, squares = self.grid, self.squares
        remaining = np.clip(1.0 - exit_fraction, 0.0, 1.0)
        smooth = alpha < 1.0
        exponent = np.divide(2.0 * (1.0 - alpha), alpha, out=np.zeros(count), where=smooth)
        weight = np.where(smooth, remaining**exponent, (remaining > 0.0).astype(float))
        final = phi[:, -1]
        target = np.minimum(final * weight, final)
        roots = np.sqrt(phi)
        stiffness = np.maximum(np.diff(phi, axis=1) / self.widths, 1e-12)
        stiffness_root = np.sqrt(stiffness)
        # log-terms of every segment j >= 1: ln(√λ_j s_(j+1) + √φ_(j+1)) - ln(√λ_j s_j + √φ_j)
        upper_terms = stiffness_root[:, 1:] * grid[2:] + roots[:, 2:]
        lower_terms = stiffness_root[:, 1:] * grid[1:-1] + roots[:, 1:-1]
        durations = np.log(upper_terms / lower_terms) / stiffness_root[:, 1:]
        node = np.zeros((count, n + 1))
        node[:, 1:-1] = np.cumsum(durations[:, ::-1], axis=1)[:, ::-1]
        # φ is increasing: the segment j with φ_j <= target <= φ_(j+1)
        segment = np.minimum((phi[:, 1:] < target[:, None]).sum(axis=1), n - 1)
        rows = np.arange(count)
        above = segment + 1
        lam = stiffness[rows, segment]
        root = stiffness_root[rows, segment]
        s_square = squares[segment] + (target - phi[rows, segment]) / lam
        s_c = np.sqrt(np.minimum(np.maximum(s_square, squares[segment]), squares[above]))
        with np.errstate(divide="ignore"):
            inside = np.log(
                (root * grid[above] + roots[rows, above]) / (root * s_c + np.sqrt(target))
            ) / root
        return np.asarray(np.where(target > 0.0, node[rows, above] + inside, np.inf))


def switch_time(
    phi: np.ndarray,
    grid: np.ndarray,
    alpha: np.ndarray | float,
    exit_fraction: np.ndarray | float,
) -> np.ndarray:
    """Contact-switch time t_c of SPEC §4 step 4, batched over solutions.

    The ZMP leaves the current support at the fraction μ of the segment
    r_i -> r_f, where f(s_c) = 1 - μ, i.e.
    φ(s_c) = ω_i² (1 - μ)^(2(1-α)/α); then s_c² = s_j² + (φ(s_c) - φ_j)/λ_j in
    the segment with φ_j <= φ(s_c) <= φ_(j+1), and t_c = t(s_c).

    Args:
        phi: ``(B, n+1)`` or ``(n+1,)`` solutions φ_0..φ_n, in 1/s², increasing
            (λ_j > 0, as the capture problem's solutions are).
        grid: ``(n+1,)`` s_0..s_n.
        alpha: ``(B,)`` or scalar α in (0, 1]; α = 1 gives t_c = 0 for μ < 1.
        exit_fraction: ``(B,)`` or scalar μ in [0, 1]; μ = 1 (the ZMP never
            leaves the support) gives t_c = +inf.

    Returns:
        ``(B,)`` (or scalar-shaped ``()``) switch times t_c, in s.
    """
    values = np.asarray(phi, dtype=float)
    single = values.ndim == 1
    values = np.atleast_2d(values)
    count = values.shape[0]
    shape_alpha = np.broadcast_to(np.asarray(alpha, dtype=float), (count,))
    fraction = np.broadcast_to(np.asarray(exit_fraction, dtype=float), (count,))
    times = SwitchTimer(grid)(values, shape_alpha, fraction)
    return times[0] if single else times
