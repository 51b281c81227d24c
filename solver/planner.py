"""The inverted capture problem (SPEC §4): where and when the swing foot steps.

Each tick the planner takes the tracked CoM state and the current support
(``footfall.solver.step_plan.PlannerInput``) and answers a ``StepPlan``:

0. r_i = the measured ZMP projected into the support polygon shrunk by
   ``support_margin_m``; the ``captured`` test runs steps 1, 2 and the capture
   problem with R = that shrunk support polygon.
1. ``omega_bounds``: ω_i,min(α), ω_i,max(α) from the rows
   (u_k - α v_k) ω_i >= w_k of a region F r <= p, u = F (r_i - c_i),
   v = F r_i - p, w = F ċ_i, plus the two ω rows. SPEC writes those as
   sqrt(λ_min) <= ω_i <= sqrt(λ_max); the planner narrows them to the ω_i for
   which the capture problem's vertical part is solvable at all
   (``VerticalRange``, exact up to its sampling), so "the region admits an
   (α, ω_i)" means the capture problem is feasible and step 3 never settles
   on a region whose solves all fail.
2. ``feasible_alpha_intervals``: the exact α set in (0, 1) where
   ω_i,min(α) <= ω_i,max(α), a union of intervals found between the
   breakpoints α = u_k/v_k. (For a convex region it is one interval: the
   constraints are linear in (α, 1/ω_i).) The candidates are then taken in
   [alpha_min, alpha_max] = [0.5, 0.98] by default.
3. The smallest reachable area R_k (``RegionFamily``, rectangles beside the
   support foot in the waist heading frame) with a non-empty α set.
4. The α search: one batched capture-problem solve (``BatchSolver``, built
   once) for the candidate α of the captured test and of R_k; r_f from
   (FINAL), the exit fraction μ of r_i -> r_f from the support, the switch time
   t_c (``footfall.solver.timing.SwitchTimer``); the α with t_c nearest
   ``target_period_s`` wins.
5. When R_K admits nothing: a ``fallback`` step to the capture point
   projected onto R_K (flagged: not guaranteed balanced).

Target height: z̄_f = the current CoM height above the support contact,
clipped to [h_min, h_max], so the avatar is captured at the height it is
moving at (walking keeps its height, a squat is captured low).

World frame, z up, SI units. For a finite ``PlannerInput`` the planner never
raises: what it cannot plan becomes a ``fallback`` plan. NaN / malformed inputs
and degenerate or non-convex polygons raise ``ValueError`` at the boundary.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from types import ModuleType

import numpy as np

from footfall.solver.baselines import (
    METHODS,
    fixed_alpha_candidate,
    plan_capture_point,
)
from footfall.solver.capture_problem import BatchSolution, BatchSolver
from footfall.solver.polygons import (
    convex_hull,
    exit_fraction_halfplanes,
    halfplanes,
    nearest_in_vertices,
    project_inside_halfplanes,
    shrunk_vertices,
    sole_halfplanes,
)
from footfall.solver.step_plan import PlannerInput, StepPlan
from footfall.solver.timing import SwitchTimer, partition_from_delta, uniform_partition
from footfall.solver.zmp import (
    capture_point,
    final_zmp,
    pendulum_ahead,
    steady_gait_offset,
)

_kernel: ModuleType | None
try:
    from footfall.solver import _alpha_table as _kernel
except ImportError:  # pragma: no cover - only without a compiler
    _kernel = None

ALPHA_TABLE_COMPILED = _kernel is not None
"""True when the planner's feasible-α table runs compiled (``solver/_alpha_table.c``)."""

_vertical_kernel: ModuleType | None
try:
    from footfall.solver import _vertical_range as _vertical_kernel
except ImportError:  # pragma: no cover - only without a compiler
    _vertical_kernel = None

VERTICAL_RANGE_COMPILED = _vertical_kernel is not None
"""True when ``VerticalRange`` runs compiled (``solver/_vertical_range.c``)."""

REFERENCE_HEIGHT_M = 1.75
"""Body height the defaults of ``PlannerConfig`` are given for, in m."""


# ---------------------------------------------------------------------------
# Steps 1 and 2: ω bounds and the exact α set


def region_coefficients(
    normals: np.ndarray,
    offsets: np.ndarray,
    zmp_initial: np.ndarray,
    com_position: np.ndarray,
    com_velocity: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Row coefficients u, v, w of (u_k - α v_k) ω_i >= w_k (SPEC §4 step 1).

    Args:
        normals: ``(..., m, 2)`` outward normals F of the region(s).
        offsets: ``(..., m)`` offsets p, in m.
        zmp_initial: ``(2,)`` r_i, in m.
        com_position: ``(2,)`` or ``(3,)`` c_i, in m (x, y used).
        com_velocity: ``(2,)`` or ``(3,)`` ċ_i, in m/s (x, y used).

    Returns:
        ``(u, v, w)``, each ``(..., m)``: u = F (r_i - c_i) in m,
        v = F r_i - p in m, w = F ċ_i in m/s.
    """
    initial = np.asarray(zmp_initial, dtype=float)
    position = np.asarray(com_position, dtype=float)[:2]
    velocity = np.asarray(com_velocity, dtype=float)[:2]
    u = normals @ (initial - position)
    v = normals @ initial - offsets
    w = normals @ velocity
    return u, v, w


def _with_omega_rows(
    u: np.ndarray, v: np.ndarray, w: np.ndarray, omega_min: float, omega_max: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Append the rows ω_i >= omega_min (1, 0, omega_min) and -ω_i >= -omega_max."""
    shape = u.shape[:-1] + (1,)
    ones, zeros = np.ones(shape), np.zeros(shape)
    return (
        np.concatenate((u, ones, -ones), axis=-1),
        np.concatenate((v, zeros, zeros), axis=-1),
        np.concatenate((w, np.full(shape, omega_min), np.full(shape, -omega_max)), axis=-1),
    )


def omega_bounds(
    u: np.ndarray,
    v: np.ndarray,
    w: np.ndarray,
    alpha: np.ndarray | float,
    omega_min: float,
    omega_max: float,
) -> tuple[np.ndarray, np.ndarray]:
    """ω_i,min(α) and ω_i,max(α) of SPEC §4 step 1.

    A row with u_k - α v_k > 0 bounds ω_i from below by w_k/(u_k - α v_k), one
    with < 0 from above; one with = 0 is feasible iff w_k <= 0 (otherwise the
    lower bound is +inf).

    Args:
        u: ``(..., m)`` row coefficients (see ``region_coefficients``).
        v: ``(..., m)``.
        w: ``(..., m)``.
        alpha: α, broadcasting with ``u[..., 0]``.
        omega_min: sqrt(λ_min), in 1/s.
        omega_max: sqrt(λ_max), in 1/s.

    Returns:
        ``(lower, upper)`` with the shape of ``u[..., 0]`` broadcast with
        ``alpha``, in 1/s; the set is empty where lower > upper.
    """
    shape_alpha = np.asarray(alpha, dtype=float)[..., None]
    factor = u - shape_alpha * v
    positive, negative = factor > 0.0, factor < 0.0
    lower_ratio = np.divide(w, factor, out=np.full(factor.shape, -np.inf), where=positive)
    upper_ratio = np.divide(w, factor, out=np.full(factor.shape, np.inf), where=negative)
    # a row with factor 0 and w > 0 can hold for no ω_i
    lower_ratio[~(positive | negative) & (w > 0.0)] = np.inf
    lower = np.maximum(lower_ratio.max(axis=-1), omega_min)
    upper = np.minimum(upper_ratio.min(axis=-1), omega_max)
    return lower, upper


def alpha_interval_table(
    u: np.ndarray, v: np.ndarray, w: np.ndarray, omega_min: float, omega_max: float
) -> tuple[np.ndarray, np.ndarray]:
    """Feasible α on each elementary interval between breakpoints, batched.

    Between consecutive breakpoints α = u_k/v_k (and 0, 1) the sets of lower
    rows L and upper rows U are fixed, and ω_i,min <= ω_i,max is the system
    u_k w_l - u_l w_k <= α (v_k w_l - v_l w_k) over (k, l) in L x U (SPEC §4
    step 2): linear in α, so its solution on the elementary interval is one
    interval.

    Args:
        u: ``(..., m)`` row coefficients of one region (or a stack of them).
        v: ``(..., m)``.
        w: ``(..., m)``.
        omega_min: sqrt(λ_min), in 1/s.
        omega_max: sqrt(λ_max), in 1/s.

    Returns:
        ``(lower, upper)``, each ``(..., m + 3)``: the feasible sub-interval of
        each elementary interval; empty where lower >= upper.
    """
    full_u, full_v, full_w = _with_omega_rows(u, v, w, omega_min, omega_max)
    return _alpha_table_rows(full_u, full_v, full_w)


_KERNEL_MAX_ROWS = 32
"""Most rows per region the compiled table takes (``MAX_ROWS`` in the C file)."""


def _alpha_table_rows(
    full_u: np.ndarray, full_v: np.ndarray, full_w: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """``alpha_interval_table`` on rows that already hold the ω rows.

    Rows with u = v = 0 and w <= 0 hold for every (α, ω_i): they may pad a
    stack of regions with different edge counts. Runs the compiled twin
    (same operations, same answers to the last bit, an order of magnitude
    faster on the planner's 17 x 8 rows) when it is built, else
    ``_alpha_table_numpy``.
    """
    if _kernel is None or full_u.ndim != 2 or not 1 <= full_u.shape[1] <= _KERNEL_MAX_ROWS:
        return _alpha_table_numpy(full_u, full_v, full_w)
    regions, rows = full_u.shape
    lower = np.empty((regions, rows + 1))
    upper = np.empty((regions, rows + 1))
    _kernel.alpha_table(
        regions, rows,
        np.ascontiguousarray(full_u, dtype=float),
        np.ascontiguousarray(full_v, dtype=float),
        np.ascontiguousarray(full_w, dtype=float),
        lower, upper,
    )
    return lower, upper


def _alpha_table_numpy(
    full_u: np.ndarray, full_v: np.ndarray, full_w: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The numpy twin of the compiled table (any leading shape ``(..., m)``)."""
    breakpoints = np.divide(full_u, full_v, out=np.ones_like(full_u), where=full_v != 0.0)
    breakpoints[(breakpoints <= 0.0) | (breakpoints >= 1.0)] = 1.0
    breakpoints.sort(axis=-1)
    shape = breakpoints.shape[:-1] + (1,)
    starts = np.concatenate((np.zeros(shape), breakpoints), axis=-1)
    ends = np.concatenate((breakpoints, np.ones(shape)), axis=-1)
    middles = 0.5 * (starts + ends)
    # d[..., i, k] = u_k - α_i v_k at the middle α_i of elementary interval i
    factor = full_u[..., None, :] - middles[..., :, None] * full_v[..., None, :]
    lower_rows = factor > 0.0
    upper_rows = factor < 0.0
    # pair terms over (k, l): A = u_k w_l - u_l w_k, C = v_k w_l - v_l w_k; the pair
    # (k lower, l upper) needs A <= α C
    a = full_u[..., :, None] * full_w[..., None, :]
    a -= np.swapaxes(a, -1, -2)
    c = full_v[..., :, None] * full_w[..., None, :]
    c -= np.swapaxes(c, -1, -2)
    limits = np.divide(a, c, out=np.zeros_like(a), where=c != 0.0)
    from_below = np.where(c > 0.0, limits, -np.inf)
    from_above = np.where(c < 0.0, limits, np.inf)
    from_below[(c == 0.0) & (a > 0.0)] = np.inf  # a contradicted pair empties the interval
    pairs = lower_rows[..., :, :, None] & upper_rows[..., :, None, :]
    lower = np.maximum(
        starts, np.where(pairs, from_below[..., None, :, :], -np.inf).max(axis=(-2, -1))
    )
    upper = np.minimum(
        ends, np.where(pairs, from_above[..., None, :, :], np.inf).min(axis=(-2, -1))
    )
    dead = ((full_u == 0.0) & (full_v == 0.0) & (full_w > 0.0)).any(axis=-1)
    upper = np.where(dead[..., None], lower, upper)
    return lower, upper


def feasible_alpha_intervals(
    u: np.ndarray, v: np.ndarray, w: np.ndarray, omega_min: float, omega_max: float
) -> np.ndarray:
    """The exact feasible α set in (0, 1) of one region, as merged intervals.

    Args:
        u: ``(m,)`` row coefficients (``region_coefficients``).
        v: ``(m,)``.
        w: ``(m,)``.
        omega_min: sqrt(λ_min), in 1/s.
        omega_max: sqrt(λ_max), in 1/s.

    Returns:
        ``(M, 2)`` disjoint sorted intervals ``[lower, upper]`` (their closure:
        the end points themselves may be infeasible); M = 0 when empty.
    """
    lower, upper = alpha_interval_table(
        np.asarray(u, dtype=float), np.asarray(v, dtype=float), np.asarray(w, dtype=float),
        omega_min, omega_max,
    )
    keep = upper > lower
    pieces = sorted(zip(lower[keep].tolist(), upper[keep].tolist(), strict=True))
    merged: list[list[float]] = []
    for start, end in pieces:
        if merged and start <= merged[-1][1] + 1e-15:
            merged[-1][1] = max(merged[-1][1], end)
        else:
            merged.append([start, end])
    return np.array(merged, dtype=float).reshape(-1, 2)


CANDIDATE_INSET = 0.005
"""Share of the α set's length kept free at each end by ``spread_candidates``."""

_SHARES: dict[int, np.ndarray] = {}


def _candidate_shares(count: int) -> np.ndarray:
    """Positions of ``count`` candidates as shares of the α set's length (cached)."""
    if count not in _SHARES:
        if count == 1:
            _SHARES[count] = np.array([0.5])
        else:
            _SHARES[count] = np.linspace(CANDIDATE_INSET, 1.0 - CANDIDATE_INSET, count)
    return _SHARES[count]


def spread_candidates(lower: np.ndarray, upper: np.ndarray, count: int) -> np.ndarray:
    """``count`` α values spread evenly over a union of intervals.

    Args:
        lower: ``(I,)`` interval lower ends (empty intervals: lower >= upper).
        upper: ``(I,)`` interval upper ends.
        count: Number of candidates, >= 1.

    Returns:
        ``(count,)`` α evenly spaced along the union's total length L, from
        ``CANDIDATE_INSET`` L after its start to as much before its end (so the
        search reaches close to both ends, where t_c is longest and shortest),
        strictly inside; one candidate sits in the middle; ``(0,)`` when the
        union is empty.
    """
    lengths = np.maximum(upper - lower, 0.0)
    filled = np.flatnonzero(lengths > 0.0)
    if filled.size == 0:
        return np.zeros(0)
    shares = _candidate_shares(count)
    if filled.size == 1:  # the usual case: the α set of a convex region is one interval
        only = int(filled[0])
        return np.asarray(lower[only] + shares * lengths[only])
    cumulative = np.cumsum(lengths)
    total = float(cumulative[-1])
    positions = total * shares
    index = np.minimum(np.searchsorted(cumulative, positions, side="right"), len(lengths) - 1)
    before = cumulative[index] - lengths[index]
    return np.asarray(lower[index] + (positions - before))


_VERTICAL_MAX_COLUMNS = 128
"""Most partition segments minus one the compiled range takes (``MAX_COLUMNS`` in the C file)."""


class VerticalRange:
    """The ω_i for which the capture problem's vertical part can be satisfied.

    At a fixed φ_n = ω_i² the feasible φ form a box-constrained slice (φ_1 =
    δ_0 g/z̄_f, increments in [λ_min δ_j, λ_max δ_j]); the boundedness residual
    b(φ) decreases in every φ_j, so its range over the slice is spanned by the
    two greedy profiles "λ_max first" (every φ_j largest: b smallest) and
    "λ_min first" (b largest). A φ with b = 0 exists iff b_min(ω_i) <= 0 <=
    b_max(ω_i); both decrease in ω_i, so the feasible ω_i form one interval,
    found on ``samples`` points with linear interpolation of the roots. The
    profiles minus φ_1 do not depend on the state: they are built once here.

    Args:
        delta: ``(n,)`` partition.
        g: Gravity, in m/s².
        lambda_min: Smallest stiffness, in 1/s².
        lambda_max: Largest stiffness, in 1/s².
        samples: Number of ω_i samples, >= 2.
    """

    def __init__(
        self, delta: np.ndarray, *, g: float, lambda_min: float, lambda_max: float,
        samples: int = 48,
    ) -> None:
        self.delta = np.asarray(delta, dtype=float)
        self.g = g
        self.samples = samples
        low_steps = lambda_min * self.delta[1:]
        room = (lambda_max - lambda_min) * self.delta[1:]
        extra = np.linspace(0.0, float(np.sum(room)), samples)  # above the lowest φ_n
        before_forward = np.concatenate(([0.0], np.cumsum(room)[:-1]))
        before_backward = np.concatenate((np.cumsum(room[::-1])[:-1][::-1], [0.0]))
        # "λ_max first" fills the early (small s) increments first: every φ_j largest
        early = np.clip(extra[:, None] - before_forward, 0.0, room)
        late = np.clip(extra[:, None] - before_backward, 0.0, room)
        fills = np.concatenate((early, late), axis=0)  # (2S, n-1)
        # φ_2 .. φ_n minus φ_1, for both profiles
        self.rest = np.ascontiguousarray(np.cumsum(low_steps + fills, axis=1))
        self.delta = np.ascontiguousarray(self.delta)
        columns = self.rest.shape[1]
        self._fits_kernel = samples >= 1 and 1 <= columns <= _VERTICAL_MAX_COLUMNS
        self._kernel_args = (samples, columns, self.delta, self.rest, float(g))

    def __call__(self, z_bar: float, zd_bar: float, z_f: float) -> tuple[float, float]:
        """``(low, high)`` in 1/s for one state; low > high when none is feasible.

        Runs the compiled twin (same operations, same answers to the last bit)
        when it is built, else ``_call_numpy``.

        Args:
            z_bar: CoM height above the contact, in m, > 0.
            zd_bar: Its rate, in m/s.
            z_f: Target final height, in m, > 0.
        """
        kernel = _vertical_kernel
        if kernel is None or not self._fits_kernel:
            return self._call_numpy(z_bar, zd_bar, z_f)
        samples, columns, delta, rest, g = self._kernel_args
        return kernel.vertical_range(samples, columns, delta, rest, g, z_bar, zd_bar, z_f)

    def _call_numpy(self, z_bar: float, zd_bar: float, z_f: float) -> tuple[float, float]:
        """The numpy twin of the compiled range (see ``__call__``)."""
        first = self.delta[0] * self.g / z_f
        roots = np.sqrt(self.rest + first)  # (2S, n-1): sqrt φ_2 .. sqrt φ_n
        root_first = math.sqrt(first)
        inner = (self.delta[2:] / (roots[:, 1:] + roots[:, :-1])).sum(axis=1)
        omegas = roots[: self.samples, -1]
        total = inner + self.delta[1] / (roots[:, 0] + root_first) + self.delta[0] / root_first
        residual = total - (zd_bar + roots[:, -1] * z_bar) / self.g
        smallest, largest = residual[: self.samples], residual[self.samples :]
        # both decrease in ω: lower end where b_min first reaches 0, upper where b_max leaves 0
        return (
            self._root(omegas, smallest, lower_end=True),
            self._root(omegas, largest, lower_end=False),
        )

    def _root(self, omegas: np.ndarray, values: np.ndarray, lower_end: bool) -> float:
        index = int(np.searchsorted(-values, 0.0, side="left"))  # first values <= 0
        if index >= self.samples:
            return math.inf if lower_end else float(omegas[-1])
        if index == 0:
            return float(omegas[0]) if lower_end else -math.inf
        left, right = float(values[index - 1]), float(values[index])
        share = left / (left - right) if left != right else 0.0
        return float(omegas[index - 1] + share * (omegas[index] - omegas[index - 1]))


def vertical_omega_range(
    delta: np.ndarray,
    *,
    g: float,
    lambda_min: float,
    lambda_max: float,
    z_bar: float,
    zd_bar: float,
    z_f: float,
    samples: int = 48,
) -> tuple[float, float]:
    """One-off ``VerticalRange`` (see there): ``(low, high)`` feasible ω_i, in 1/s."""
    finder = VerticalRange(delta, g=g, lambda_min=lambda_min, lambda_max=lambda_max,
                           samples=samples)
    return finder(z_bar, zd_bar, z_f)


# ---------------------------------------------------------------------------
# Step 3: the reachable areas


def default_regions(config: PlannerConfig) -> tuple[np.ndarray, ...]:
    """The default R_0 ⊂ ... ⊂ R_K of SPEC §5 for a left swing foot.

    Rectangles in the waist heading frame (x forward, y left) around the
    support foot's centre: x in [-reach_k, reach_k], y in
    [lateral_inner_m, lateral_inner_m + width_k], with reach_k growing linearly
    from ``reach_min_m`` to ``forward_reach_ratio * leg_length_m`` and width_k
    from ``reach_min_m`` to ``lateral_reach_m - lateral_inner_m``.

    Args:
        config: The planner configuration.

    Returns:
        ``levels`` arrays ``(4, 2)`` of counter-clockwise vertices, in m.
    """
    fractions = np.linspace(0.0, 1.0, config.levels)
    reach_far = config.forward_reach_ratio * config.leg_length_m
    width_far = config.lateral_reach_m - config.lateral_inner_m
    regions = []
    for fraction in fractions:
        reach = config.reach_min_m + fraction * (reach_far - config.reach_min_m)
        width = config.reach_min_m + fraction * (width_far - config.reach_min_m)
        inner, outer = config.lateral_inner_m, config.lateral_inner_m + width
        regions.append(
            np.array([[-reach, inner], [reach, inner], [reach, outer], [-reach, outer]])
        )
    return tuple(regions)


def crossover_area(largest: np.ndarray, crossover_m: float) -> np.ndarray:
    """The fallback area: the largest reachable area widened across the support foot.

    The convex hull of ``largest`` and ``largest`` moved toward the stance
    side (-y) until its innermost vertex lies ``crossover_m`` beyond the
    support centre; ``largest`` itself when it already reaches that far.

    Args:
        largest: ``(K, 2)`` counter-clockwise vertices of R_K (left swing,
            heading frame, around the support centre), in m.
        crossover_m: Reach across the support centre, in m, >= 0.

    Returns:
        ``(M, 2)`` counter-clockwise vertices, in m.
    """
    vertices = np.asarray(largest, dtype=float)
    shift = float(vertices[:, 1].min()) + crossover_m
    if shift <= 0.0:
        return vertices
    moved = vertices - np.array([0.0, shift])
    return convex_hull(np.vstack((vertices, moved)))


@dataclass(frozen=True)
class RegionFamily:
    """Nested reachable areas in half-plane form, precomputed in the heading frame.

    Attributes:
        normals_left: ``(R, m, 2)`` outward normals for a left swing foot, in
            the heading frame (x forward, y left); regions with fewer edges are
            padded by repeating their last row.
        offsets_left: ``(R, m)`` offsets, in m, relative to the support centre.
        normals_right: ``(R, m, 2)`` the same mirrored (y -> -y) for a right
            swing foot.
        offsets_right: ``(R, m)``.
    """

    normals_left: np.ndarray
    offsets_left: np.ndarray
    normals_right: np.ndarray
    offsets_right: np.ndarray

    @classmethod
    def from_vertices(cls, regions: tuple[np.ndarray, ...]) -> RegionFamily:
        """Build from counter-clockwise vertex arrays (left swing, heading frame).

        Args:
            regions: R >= 1 convex polygons, each ``(K_k, 2)``, nested
                (R_k inside R_(k+1)).

        Raises:
            ValueError: a region that is not a convex counter-clockwise
                non-degenerate polygon, or regions that are not nested.
        """
        if len(regions) < 1:
            raise ValueError("regions: expected at least one reachable area, got none")
        forms = []
        for index, vertices in enumerate(regions):
            try:
                forms.append(halfplanes(np.asarray(vertices, dtype=float)))
            except ValueError as error:
                raise ValueError(f"regions[{index}]: {error}") from None
        for index in range(len(regions) - 1):
            normals, offsets = forms[index + 1]
            corners = np.asarray(regions[index], dtype=float)
            if np.any(corners @ normals.T > offsets + 1e-9):
                raise ValueError(
                    f"regions[{index}]: expected it inside regions[{index + 1}] (nested family), "
                    "got a vertex outside"
                )
        rows = max(normals.shape[0] for normals, _ in forms)
        normals_left = np.zeros((len(forms), rows, 2))
        offsets_left = np.zeros((len(forms), rows))
        for index, (normals, offsets) in enumerate(forms):
            count = normals.shape[0]
            normals_left[index, :count] = normals
            offsets_left[index, :count] = offsets
            normals_left[index, count:] = normals[-1]
            offsets_left[index, count:] = offsets[-1]
        mirror = np.array([1.0, -1.0])
        return cls(
            normals_left=normals_left,
            offsets_left=offsets_left,
            normals_right=normals_left * mirror,
            offsets_right=offsets_left.copy(),
        )

    @property
    def levels(self) -> int:
        """Number of regions R (indices 0 .. R-1)."""
        return int(self.offsets_left.shape[0])

    def in_world(
        self, centre: np.ndarray, heading: float, swing_side: int
    ) -> tuple[np.ndarray, np.ndarray]:
        """All regions in the world frame, placed at ``centre`` with ``heading``.

        Args:
            centre: ``(2,)`` support foot centre, horizontal, in m.
            heading: Waist heading, in rad.
            swing_side: +1 for a left swing foot, -1 for a right one.

        Returns:
            ``(normals (R, m, 2), offsets (R, m))`` in the world frame.
        """
        normals = self.normals_left if swing_side > 0 else self.normals_right
        offsets = self.offsets_left if swing_side > 0 else self.offsets_right
        cosine, sine = math.cos(heading), math.sin(heading)
        # world normal = rotation @ local normal; rows: n_w = n_l @ rotation^T
        rotation_transposed = np.array([[cosine, sine], [-sine, cosine]])
        world = normals @ rotation_transposed
        return world, offsets + world @ centre


# ---------------------------------------------------------------------------
# Configuration and the planner


@dataclass(frozen=True)
class PlannerConfig:
    """What the planner is built from (defaults for a 1.75 m body).

    Attributes:
        method: ``"cps"`` (α-optimized), ``"cps-fixed"`` or ``"capture-point"``.
        target_period_s: Step period the α search aims its t_c at, in s.
        fixed_alpha: The α of ``cps-fixed``, in (alpha_min, alpha_max).
        n: Number of segments of the uniform s-partition, >= 2.
        g: Gravity, in m/s².
        h_min: Lowest CoM height above the contact, in m (λ_max = g/h_min).
        h_max: Highest CoM height above the contact, in m (λ_min = g/h_max).
        leg_length_m: Leg length (hip to sole), in m.
        sole_length_m: Sole length, in m.
        sole_width_m: Sole width, in m.
        levels: Number K of reachable areas R_0 ... R_(K-1). r_f lands on
            the edge of the smallest area that admits it, so the growth from
            one level to the next is how far a step may overshoot the
            shortest one that captures: 16 levels grow the forward reach by
            0.055 m each (SPEC §5 suggests ~8: 0.117 m). The sweep:
            docs/experiments.md, ``PlannerConfig.levels``.
        reach_min_m: Half-length and width of R_0, in m.
        forward_reach_ratio: Forward/backward reach of the largest area, in leg
            lengths.
        lateral_inner_m: Inner lateral edge of every area, from the support
            centre toward the swing side, in m.
        walking_lateral_inner_m: The inner edge while a step lands where a
            steady gait would (the input carries the operator's step period,
            ``walking_offset_speed_mps``), in m; ``None`` keeps
            ``lateral_inner_m``. A person's feet land 0.06-0.20 m apart, so a
            wide edge set for the pendulum's ZMP sway (the avatar's 0.12 m)
            would clip their steps.
        lateral_reach_m: Outer lateral edge of the largest area, in m.
        support_margin_m: Margin kept from the support polygon's edges, for r_i
            and for r_f in the captured test, in m.
        region_margin_m: Margin kept from a reachable area's edges for r_f, in m.
        crossover_m: How far across the support foot's centre (toward the
            stance side) a fallback step may land, in m: when no area admits
            a plan (SPEC §4 step 3) the step goes toward the capture point
            as far as ``crossover_area`` allows, R_K widened across the
            support foot, since a walker in a tight turn crosses over (the
            capture point, extrapolated along the tangent, then lies beyond
            the stance foot). Only while the CoM itself is across the support
            foot's centre and moves at least ``crossover_speed_mps``: a slow
            walker whose capture point stays near the support foot keeps its
            step width, and a dancer shifting on the spot does not cross.
            ``None`` keeps fallbacks inside R_K. Measurements:
            docs/experiments.md, ``PlannerConfig.crossover_m``.
        crossover_speed_mps: Horizontal CoM speed from which a fallback may
            cross over (``crossover_m``), in m/s: a crossover is a walking
            turn's step.
        walking_offset_speed_mps: Horizontal CoM speed from which a step of
            ``cps`` or ``cps-fixed`` lands where a steady gait would, short of
            the capture landing, when the input carries the operator's step
            period (``PlannerInput.step_period_s``), in m/s.
        alpha_min: Smallest α candidate, in (0, 1). Below 0.5 the ZMP weight
            f = (s ω/ω_i)^(α/(1-α)) decays slower than the pendulum's own
            e^(-ω t), and a plan takes far longer than the 4 s the forward
            simulation test allows to come to rest over r_f.
        step_alpha_min: Smallest α of a step plan (the reachable areas' α
            sets; the captured test keeps ``alpha_min``), in
            [alpha_min, alpha_max); ``cps`` only. With ω about constant the
            plan's ZMP weight falls as e^(-t/τ) with τ = (1-α)/(α ω): the
            SPEC's α search may then pick a slow transfer (α = 0.5: τ ≈ 0.3 s)
            to stretch t_c toward ``target_period_s``. The avatar raises it
            when a gait, not t_c, times the landing (``footfall.client.avatar``).
        alpha_max: Largest α candidate, in (alpha_min, 1).
        alpha_candidates: Candidate α per tick for the step search.
        capture_candidates: Candidate α per tick for the captured test.
        fallback_duration_s: Duration given to a fallback step, in s.
        two_step: Whether a step no area admits is still ``feasible`` when the
            next step's capture problem, from the sole it lands on, has a
            solution (``cps`` only; ``docs/method.md`` §3b, D22). It lands
            where the fallback would (ξ + o projected into R_K), with
            ``steps_to_capture`` 2; the next step's areas keep the SPEC's
            inner edge (``walking_lateral_inner_m``), since it checks
            balance, not where the avatar's feet go.
        alpha_choice: Which optimal α candidate plans the step: ``"period"``
            (SPEC §4: t_c nearest ``target_period_s``) or ``"capture"`` (the
            largest α, whose landing is nearest the capture point: for a
            gait, not t_c, timing the landing).
        backend: Capture-problem backend (``footfall.solver.capture_problem``).
        regions: Optional custom reachable areas (left swing foot, heading
            frame, around the support centre), each a tuple of ``(x, y)``
            counter-clockwise vertices, nested; ``None`` for the SPEC §5
            rectangles built from the fields above.
    """

    method: str = "cps"
    target_period_s: float = 0.5
    fixed_alpha: float = 0.8
    n: int = 10
    g: float = 9.81
    h_min: float = 0.45
    h_max: float = 1.4
    leg_length_m: float = 0.92
    sole_length_m: float = 0.25
    sole_width_m: float = 0.10
    levels: int = 16
    reach_min_m: float = 0.10
    forward_reach_ratio: float = 1.0
    lateral_inner_m: float = 0.04
    lateral_reach_m: float = 0.45
    support_margin_m: float = 0.01
    region_margin_m: float = 0.002
    crossover_m: float | None = 0.15
    crossover_speed_mps: float = 0.6
    walking_offset_speed_mps: float = 0.3
    walking_lateral_inner_m: float | None = None
    alpha_min: float = 0.5
    step_alpha_min: float = 0.5
    alpha_max: float = 0.98
    alpha_candidates: int = 8
    capture_candidates: int = 2
    fallback_duration_s: float = 0.35
    two_step: bool = True
    alpha_choice: str = "period"
    backend: str = "fast"
    regions: tuple[tuple[tuple[float, float], ...], ...] | None = field(default=None)

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise ValueError(f"method: expected one of {', '.join(METHODS)}, got {self.method!r}")
        positive = (
            "target_period_s", "g", "h_min", "h_max", "leg_length_m", "sole_length_m",
            "sole_width_m", "reach_min_m", "forward_reach_ratio", "lateral_reach_m",
            "fallback_duration_s",
        )
        for name in positive:
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
                raise ValueError(f"{name}: expected a positive finite number, got {value!r}")
        crossover = self.crossover_m
        if crossover is not None and (
            not isinstance(crossover, (int, float)) or not math.isfinite(crossover) or crossover < 0
        ):
            raise ValueError(
                f"crossover_m: expected None or a finite number >= 0, got {crossover!r}"
            )
        for name in ("lateral_inner_m", "support_margin_m", "region_margin_m",
                     "crossover_speed_mps"):
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or not math.isfinite(value) or value < 0:
                raise ValueError(f"{name}: expected a finite number >= 0, got {value!r}")
        if self.alpha_choice not in ALPHA_CHOICES:
            raise ValueError(
                f"alpha_choice: expected one of {', '.join(ALPHA_CHOICES)}, "
                f"got {self.alpha_choice!r}"
            )
        if self.h_min >= self.h_max:
            raise ValueError(f"h_min: expected less than h_max={self.h_max}, got {self.h_min}")
        if not 0.0 < self.alpha_min < self.alpha_max < 1.0:
            raise ValueError(
                "alpha_min, alpha_max: expected 0 < alpha_min < alpha_max < 1, got "
                f"{self.alpha_min}, {self.alpha_max}"
            )
        if not self.alpha_min <= self.step_alpha_min < self.alpha_max:
            raise ValueError(
                f"step_alpha_min: expected a value in [alpha_min, alpha_max) = [{self.alpha_min}, "
                f"{self.alpha_max}), got {self.step_alpha_min}"
            )
        if not self.alpha_min < self.fixed_alpha < self.alpha_max:
            raise ValueError(
                f"fixed_alpha: expected a value in (alpha_min, alpha_max) = ({self.alpha_min}, "
                f"{self.alpha_max}), got {self.fixed_alpha}"
            )
        for name, low in (("n", 2), ("levels", 1), ("alpha_candidates", 1),
                          ("capture_candidates", 1)):
            value = getattr(self, name)
            if not isinstance(value, int) or isinstance(value, bool) or value < low:
                raise ValueError(f"{name}: expected an integer >= {low}, got {value!r}")
        walking = self.walking_lateral_inner_m
        if walking is not None and not (math.isfinite(walking) and walking >= 0.0):
            raise ValueError(
                f"walking_lateral_inner_m: expected a finite value >= 0 or None, got {walking}"
            )
        if walking is not None and walking + self.reach_min_m > self.lateral_reach_m:
            raise ValueError(
                "lateral_reach_m: expected at least walking_lateral_inner_m + reach_min_m = "
                f"{walking + self.reach_min_m}, got {self.lateral_reach_m}"
            )
        if self.regions is None and self.lateral_inner_m + self.reach_min_m > self.lateral_reach_m:
            raise ValueError(
                "lateral_reach_m: expected at least lateral_inner_m + reach_min_m = "
                f"{self.lateral_inner_m + self.reach_min_m}, got {self.lateral_reach_m}"
            )
        if self.reach_min_m > self.forward_reach_ratio * self.leg_length_m:
            raise ValueError(
                "reach_min_m: expected at most forward_reach_ratio * leg_length_m = "
                f"{self.forward_reach_ratio * self.leg_length_m}, got {self.reach_min_m}"
            )

    @classmethod
    def for_body(cls, height_m: float, method: str = "cps", **overrides: object) -> PlannerConfig:
        """Defaults scaled linearly with body height (1.75 m is the reference).

        Args:
            height_m: Body height, in m, in (0.5, 2.5).
            method: Planner method name.
            **overrides: Any other field, taken as given.

        Raises:
            ValueError: a height out of range, or an invalid field.
        """
        if not isinstance(height_m, (int, float)) or not 0.5 < height_m < 2.5:
            raise ValueError(f"height_m: expected a body height in (0.5, 2.5) m, got {height_m!r}")
        scale = height_m / REFERENCE_HEIGHT_M
        reference = cls()
        lengths = (
            "h_min", "h_max", "leg_length_m", "sole_length_m", "sole_width_m", "reach_min_m",
            "lateral_inner_m", "lateral_reach_m",
        )
        values: dict[str, object] = {name: getattr(reference, name) * scale for name in lengths}
        crossover = reference.crossover_m
        values["crossover_m"] = None if crossover is None else crossover * scale
        walking = reference.walking_lateral_inner_m
        values["walking_lateral_inner_m"] = None if walking is None else walking * scale
        values["method"] = method
        unknown = sorted(set(overrides) - set(cls.__dataclass_fields__))
        if unknown:
            raise ValueError(f"overrides: expected PlannerConfig fields, got {', '.join(unknown)}")
        values.update(overrides)
        return cls(**values)  # type: ignore[arg-type]

    def region_vertices(self) -> tuple[np.ndarray, ...]:
        """The reachable areas (left swing, heading frame) as vertex arrays."""
        if self.regions is None:
            return default_regions(self)
        return tuple(np.asarray(region, dtype=float) for region in self.regions)


@dataclass(frozen=True)
class PlanDetails:
    """A ``StepPlan`` with what the planner computed on the way (for tests and plots).

    Attributes:
        plan: The step plan.
        phi: ``(n+1,)`` the chosen capture-problem solution φ_0..φ_n (1/s²),
            or ``None`` when none was used (fallback, capture point).
        grid: ``(n+1,)`` the partition s_0..s_n.
        z_f: Target final CoM height above the contact, in m.
        candidate_alpha: ``(B,)`` the step-search α candidates solved.
        candidate_switch_time: ``(B,)`` their t_c (NaN where not optimal), in s.
        region_alpha_intervals: ``(M, 2)`` the exact α set of the chosen region
            (empty for captured / fallback / capture point).
    """

    plan: StepPlan
    phi: np.ndarray | None
    grid: np.ndarray
    z_f: float
    candidate_alpha: np.ndarray
    candidate_switch_time: np.ndarray
    region_alpha_intervals: np.ndarray


def _vector(name: str, value: object, size: int) -> np.ndarray:
    array = np.asarray(value, dtype=float)
    if array.shape != (size,):
        raise ValueError(f"planner_input.{name}: expected shape ({size},), got {array.shape}")
    values = array.tolist()
    if not all(map(math.isfinite, values)):  # plain floats: cheaper than np.isfinite here
        raise ValueError(f"planner_input.{name}: expected finite values, got {values}")
    return array


@dataclass(frozen=True)
class _Tick:
    """The validated input of one tick, in the quantities the pipeline uses."""

    com_position: np.ndarray
    com_velocity: np.ndarray
    zmp_initial: np.ndarray
    ground_z: float
    z_bar: float
    zd_bar: float
    z_f: float
    support_normals: np.ndarray
    support_offsets: np.ndarray
    region_normals: np.ndarray
    region_offsets: np.ndarray
    omega_low: float
    omega_high: float
    support_centre: np.ndarray
    heading: float
    swing_side: int
    landing_offset: np.ndarray
    walking: bool
    at_touchdown: bool = False
    """Whether the CoM state is the one predicted for the swing's touchdown (D19)."""
    swing_time_left_s: float = math.nan
    """Time until the planned step lands (``PlannerInput.swing_time_left_s``), in s."""
    support_yaw: float = math.nan
    """Yaw of the stance foot (``PlannerInput.support_yaw``), in rad."""


@dataclass(frozen=True)
class _Candidates:
    """The α candidates of one tick: ``capture_count`` for the captured test, then the step's."""

    level: int
    capture_count: int
    alphas: np.ndarray
    omega_low: np.ndarray
    omega_high: np.ndarray
    intervals: np.ndarray

    @classmethod
    def none(cls) -> _Candidates:
        empty = np.zeros(0)
        return cls(-1, 0, empty, empty, empty, np.zeros((0, 2)))


ALPHA_CHOICES: tuple[str, ...] = ("period", "capture")
"""``PlannerConfig.alpha_choice`` values."""

def _ahead(
    position: np.ndarray, velocity: np.ndarray, zmp: np.ndarray, omega: float, duration_s: float
) -> tuple[np.ndarray, np.ndarray]:
    """``pendulum_ahead`` on ``(3,)`` CoM states: the height and its rate kept, in m and m/s."""
    position_xy, velocity_xy = pendulum_ahead(position[:2], velocity[:2], zmp, omega, duration_s)
    return (
        np.array([position_xy[0], position_xy[1], position[2]]),
        np.array([velocity_xy[0], velocity_xy[1], velocity[2]]),
    )


OMEGA_RANGE_SHRINK = 1e-4
"""Inward margin on the vertically feasible ω_i range, in 1/s (sampling error)."""


class Planner:
    """The per-tick step planner of SPEC §4 (one per avatar; builds its solver once).

    Args:
        config: The configuration (``PlannerConfig.for_body`` scales it).

    Raises:
        ValueError: an invalid configuration (bad reachable areas included).
    """

    def __init__(self, config: PlannerConfig | None = None) -> None:
        self.config = config if config is not None else PlannerConfig()
        if not isinstance(self.config, PlannerConfig):
            raise ValueError(f"config: expected a PlannerConfig, got {type(config).__name__}")
        vertices = self.config.region_vertices()
        self.regions = RegionFamily.from_vertices(vertices)
        crossover = self.config.crossover_m
        self.fallback_area = RegionFamily.from_vertices(
            (vertices[-1] if crossover is None else crossover_area(vertices[-1], crossover),)
        )
        """Where a fallback step may land while the CoM is across the support foot."""
        self.walking_regions, self.walking_fallback_area = self.regions, self.fallback_area
        """The same for a steady-gait landing (``walking_lateral_inner_m``)."""
        inner = self.config.walking_lateral_inner_m
        walking = vertices
        if inner is not None and self.config.regions is None:
            walking = default_regions(replace(self.config, lateral_inner_m=inner))
            self.walking_regions = RegionFamily.from_vertices(walking)
            self.walking_fallback_area = RegionFamily.from_vertices(
                (walking[-1] if crossover is None else crossover_area(walking[-1], crossover),)
            )
        self.next_step_area = RegionFamily.from_vertices((walking[-1],))
        """The largest area with the SPEC's inner edge: where a next step may land (§3b)."""
        self.delta = uniform_partition(self.config.n)
        self.grid = partition_from_delta(self.delta)
        self.grid.setflags(write=False)  # shared by every PlanDetails
        self.omega_min = math.sqrt(self.config.g / self.config.h_max)
        self.omega_max = math.sqrt(self.config.g / self.config.h_min)
        self.lambda_min = self.config.g / self.config.h_max
        self.lambda_max = self.config.g / self.config.h_min
        self._support_key: tuple[tuple[int, ...], bytes] | None = None
        self._support_value: tuple[np.ndarray, np.ndarray, np.ndarray] = (
            np.zeros((0, 2)), np.zeros(0), np.zeros((0, 2))
        )
        self._switch_time = SwitchTimer(self.grid)
        self._vertical = VerticalRange(
            self.delta, g=self.config.g, lambda_min=self.lambda_min, lambda_max=self.lambda_max
        )
        self._solver: BatchSolver | None = None
        if self.config.method != "capture-point":
            self._solver = BatchSolver(self.delta, backend=self.config.backend)

    # -- public API ---------------------------------------------------------

    def plan(self, planner_input: PlannerInput) -> StepPlan:
        """Plan the next step (SPEC §4) for one tick.

        Args:
            planner_input: The tracked CoM state and the current support.

        Returns:
            The ``StepPlan`` (``captured``, ``feasible`` or ``fallback``).

        Raises:
            ValueError: NaN / malformed input, or a degenerate, clockwise or
                non-convex support polygon.
        """
        return self.plan_details(planner_input).plan

    def capturable(self, planner_input: PlannerInput) -> bool:
        """The ``captured`` test alone: whether the current support can capture the CoM.

        Raises:
            ValueError: as ``plan``.
        """
        tick = self._prepare(planner_input)
        if self.config.method == "capture-point":
            return self._plan_capture_point(tick).status == "captured"
        candidates = self._candidates(tick)
        count = candidates.capture_count
        if count == 0:
            return False
        solution = self._solve(
            tick, candidates.omega_low[:count], candidates.omega_high[:count]
        )
        return solution is not None and bool(solution.optimal.any())

    def plan_details(self, planner_input: PlannerInput) -> PlanDetails:
        """``plan`` with the intermediate results (the chosen φ, the candidates).

        Raises:
            ValueError: as ``plan``.
        """
        tick = self._prepare(planner_input)
        if self.config.method == "capture-point":
            return self._details(self._plan_capture_point(tick), tick)
        return self._plan_cps(tick)

    # -- the pipeline -------------------------------------------------------

    def _prepare(self, planner_input: PlannerInput) -> _Tick:
        if not isinstance(planner_input, PlannerInput):
            raise ValueError(
                f"planner_input: expected a PlannerInput, got {type(planner_input).__name__}"
            )
        position = _vector("com_position", planner_input.com_position, 3)
        velocity = _vector("com_velocity", planner_input.com_velocity, 3)
        zmp = _vector("zmp", planner_input.zmp, 2)
        centre = _vector("support_centre", planner_input.support_centre, 3)
        heading = planner_input.heading
        if not isinstance(heading, (int, float, np.floating)) or not math.isfinite(heading):
            raise ValueError(f"planner_input.heading: expected a finite angle, got {heading!r}")
        side = planner_input.swing_side
        if side not in (1, -1):
            raise ValueError(f"planner_input.swing_side: expected +1 or -1, got {side!r}")
        support_normals, support_offsets, shrunk = self._support(planner_input.support_polygon)
        margin = self.config.support_margin_m
        initial: np.ndarray | None = zmp
        if not (support_normals @ zmp <= support_offsets - margin).all():
            initial = nearest_in_vertices(shrunk, zmp)
        if initial is None:  # support thinner than two margins: its own projection
            initial = project_inside_halfplanes(support_normals, support_offsets, zmp, 0.0)
        if initial is None:  # unreachable for a valid polygon; the centroid is inside
            initial = np.mean(np.asarray(planner_input.support_polygon, dtype=float), axis=0)
        ground_z = float(centre[2])
        z_bar = float(position[2] - ground_z)
        z_f = min(max(z_bar, self.config.h_min), self.config.h_max)
        omega_low, omega_high = math.inf, -math.inf
        if z_bar > 0.0 and self.config.method != "capture-point":
            omega_low, omega_high = self._vertical(z_bar, float(velocity[2]), z_f)
            omega_low = max(omega_low, self.omega_min) + OMEGA_RANGE_SHRINK
            omega_high = min(omega_high, self.omega_max) - OMEGA_RANGE_SHRINK
        ahead = float(planner_input.time_to_contact_s)
        at_touchdown = (
            ahead > 0.0 and math.isfinite(ahead) and self.config.method != "capture-point"
        )
        if at_touchdown:
            # plan the step for the touchdown: the pendulum's state when the foot lands
            position, velocity = _ahead(
                position, velocity, initial, math.sqrt(self.config.g / z_f), ahead
            )
        offset = self._walking_offset(
            velocity, z_f, float(heading), side, float(planner_input.step_period_s)
        )
        walking = bool(offset[0] or offset[1])
        regions = self.walking_regions if walking else self.regions
        region_normals, region_offsets = regions.in_world(centre[:2], float(heading), side)
        if walking:
            # the capture landing r_f may lie ``offset`` beyond an area: F (r_f + o) <= p
            region_offsets = region_offsets - region_normals @ offset
        return _Tick(
            com_position=position,
            com_velocity=velocity,
            zmp_initial=initial,
            ground_z=ground_z,
            z_bar=z_bar,
            zd_bar=float(velocity[2]),
            z_f=z_f,
            support_normals=support_normals,
            support_offsets=support_offsets,
            region_normals=region_normals,
            region_offsets=region_offsets - self.config.region_margin_m,
            omega_low=omega_low,
            omega_high=omega_high,
            support_centre=centre[:2],
            heading=float(heading),
            swing_side=side,
            landing_offset=offset,
            walking=walking,
            at_touchdown=at_touchdown,
            swing_time_left_s=float(planner_input.swing_time_left_s),
            support_yaw=float(planner_input.support_yaw),
        )

    def _walking_offset(
        self, velocity: np.ndarray, z_f: float, heading: float, side: int, period_s: float
    ) -> np.ndarray:
        """``(2,)`` shift from the capture landing to the steady-walking landing, in m.

        A walker in a steady gait does not capture the CoM at each step
        (``footfall.solver.zmp.steady_gait_offset``, with the operator's step
        period from the gait and the areas' inner edge as the step width).
        Zero for the capture-point baseline, without a step period, or for a
        walker slower than ``walking_offset_speed_mps``.
        """
        speed = math.hypot(float(velocity[0]), float(velocity[1]))
        if (
            self.config.method == "capture-point"
            or not math.isfinite(period_s)
            or period_s <= 0.0
            or speed < self.config.walking_offset_speed_mps
        ):
            return np.zeros(2)
        return steady_gait_offset(
            velocity[:2], math.sqrt(self.config.g / z_f), period_s,
            self.config.lateral_inner_m, heading, side,
        )

    def _fallback_halfplanes(
        self, tick: _Tick, margin: float = 0.0
    ) -> tuple[np.ndarray, np.ndarray]:
        """Where a fallback may land, in the world frame, shrunk by ``margin`` (m).

        The crossover area while the CoM itself is across the support foot's
        centre (on the stance side: the walker is turning or crossing over)
        at walking speed (``crossover_speed_mps``), R_K otherwise.

        Returns:
            ``(m, 2)`` outward normals and ``(m,)`` offsets, in m.
        """
        speed = math.hypot(tick.com_velocity[0], tick.com_velocity[1])
        if self.config.crossover_m is not None and speed >= self.config.crossover_speed_mps:
            cosine, sine = math.cos(tick.heading), math.sin(tick.heading)
            across = tick.swing_side * (
                -sine * (tick.com_position[0] - tick.support_centre[0])
                + cosine * (tick.com_position[1] - tick.support_centre[1])
            )
            if across < 0.0:
                area = self.walking_fallback_area if tick.walking else self.fallback_area
                normals, offsets = area.in_world(
                    tick.support_centre, tick.heading, tick.swing_side
                )
                return normals[0], offsets[0] - margin
        last = self.regions.levels - 1
        normals = tick.region_normals[last]
        # unshrunk, and without the steady-gait shift: the fallback lands ξ + o itself in R_K
        offsets = tick.region_offsets[last] + self.config.region_margin_m
        offsets = offsets + normals @ tick.landing_offset
        return normals, offsets - margin

    def _support(self, polygon: object) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Half-planes and margin-shrunk vertices of the support polygon, validated.

        The support stays the same for many ticks (a foot in contact does not
        move): the last polygon's answer is kept and reused while it is equal.
        """
        vertices = np.asarray(polygon, dtype=float)
        key = (vertices.shape, vertices.tobytes())
        if self._support_key is not None and key == self._support_key:
            return self._support_value
        try:
            normals, offsets = halfplanes(vertices)
        except ValueError as error:
            raise ValueError(f"planner_input.support_polygon: {error}") from None
        value = (normals, offsets, shrunk_vertices(normals, offsets, self.config.support_margin_m))
        self._support_key, self._support_value = key, value
        return value

    def _candidates(self, tick: _Tick) -> _Candidates:
        """Steps 1-3 for the support polygon and every region at once, then the α candidates.

        Row 0 of the stacked half-planes is the support polygon shrunk by the
        support margin (the captured test), rows 1.. the reachable areas; both
        are padded to the same number of edges by repeating their last edge.
        """
        if tick.omega_low > tick.omega_high:
            return _Candidates.none()
        # rows (u, v, w) of every region; padding rows (0, 0, -1) always hold
        support_u, support_v, support_w = region_coefficients(
            tick.support_normals, tick.support_offsets - self.config.support_margin_m,
            tick.zmp_initial, tick.com_position, tick.com_velocity,
        )
        region_u, region_v, region_w = region_coefficients(
            tick.region_normals, tick.region_offsets, tick.zmp_initial,
            tick.com_position, tick.com_velocity,
        )
        count, width = support_u.shape[0], region_u.shape[1]
        rows = max(count, width) + 2
        u = np.zeros((1 + self.regions.levels, rows))
        v = np.zeros_like(u)
        w = np.full_like(u, -1.0)
        u[0, :count], v[0, :count], w[0, :count] = support_u, support_v, support_w
        u[1:, :width], v[1:, :width], w[1:, :width] = region_u, region_v, region_w
        u[:, -2], w[:, -2] = 1.0, tick.omega_low  # ω_i >= omega_low
        u[:, -1], w[:, -1] = -1.0, -tick.omega_high  # ω_i <= omega_high
        lower, upper = _alpha_table_rows(u, v, w)
        lower = np.maximum(lower, self.config.alpha_min)
        upper = np.minimum(upper, self.config.alpha_max)
        fixed = self.config.method == "cps-fixed"
        if fixed:  # the baseline: the first region whose α set holds the fixed α
            level = fixed_alpha_candidate(lower[1:], upper[1:], self.config.fixed_alpha)
            captured = fixed_alpha_candidate(lower[:1], upper[:1], self.config.fixed_alpha) == 0
        else:
            # the step search's own floor; the captured test (row 0) keeps alpha_min
            lower[1:] = np.maximum(lower[1:], self.config.step_alpha_min)
            admits = (upper > lower).any(axis=-1)
            hits = np.flatnonzero(admits[1:])
            level = int(hits[0]) if hits.size else -1
            captured = bool(admits[0])

        def spread(row: int, number: int) -> np.ndarray:
            if fixed:
                return np.array([self.config.fixed_alpha])
            return spread_candidates(lower[row], upper[row], number)

        capture_alphas = spread(0, self.config.capture_candidates) if captured else np.zeros(0)
        step_alphas = spread(1 + level, self.config.alpha_candidates) if level >= 0 else np.zeros(0)
        which = np.concatenate(
            (np.zeros(capture_alphas.size, dtype=int), np.full(step_alphas.size, 1 + level))
        )
        alphas = np.concatenate((capture_alphas, step_alphas))
        low, high = omega_bounds(u[which], v[which], w[which], alphas, tick.omega_low,
                                 tick.omega_high)
        intervals = np.zeros((0, 2))
        if level >= 0:
            keep = upper[1 + level] > lower[1 + level]
            intervals = np.column_stack((lower[1 + level][keep], upper[1 + level][keep]))
        return _Candidates(
            level=level, capture_count=capture_alphas.size, alphas=alphas,
            omega_low=low, omega_high=high, intervals=intervals,
        )

    def _solve(
        self, tick: _Tick, lower: np.ndarray, upper: np.ndarray
    ) -> BatchSolution | None:
        """One batched capture-problem solve; ``None`` when it cannot be posed."""
        if self._solver is None or lower.size == 0 or tick.z_bar <= 0.0:
            return None
        low = np.maximum(lower, 0.0)
        high = np.maximum(upper, low)
        try:
            return self._solver.solve(
                g=self.config.g,
                lambda_min=self.lambda_min,
                lambda_max=self.lambda_max,
                omega_i_min=low,
                omega_i_max=high,
                z_bar=tick.z_bar,
                zd_bar=tick.zd_bar,
                z_f=tick.z_f,
            )
        except ValueError:
            return None

    def _plan_cps(self, tick: _Tick) -> PlanDetails:
        candidates = self._candidates(tick)
        count, level, intervals = candidates.capture_count, candidates.level, candidates.intervals
        capture_alphas = candidates.alphas[:count]
        step_alphas = candidates.alphas[count:]
        solution = self._solve(tick, candidates.omega_low, candidates.omega_high)
        if solution is not None and count and np.any(solution.optimal[:count]):
            # captured: the middle optimal candidate
            chosen = np.flatnonzero(solution.optimal[:count])
            k = int(chosen[len(chosen) // 2])
            alpha = float(capture_alphas[k])
            omega_value = float(solution.omega_i[k])
            target = final_zmp(
                tick.zmp_initial, tick.com_position, tick.com_velocity, alpha, omega_value
            )
            plan = self._make_plan("captured", target, math.inf, alpha, omega_value, -1, tick)
            return self._details(plan, tick, solution.phi[k])
        nan = np.full(step_alphas.size, np.nan)
        if solution is None or level < 0 or not np.any(solution.optimal[count:]):
            return self._details(self._fallback(tick), tick, alphas=step_alphas, times=nan)
        optimal = solution.optimal[count:]
        omega_i = solution.omega_i[count:]
        phi = solution.phi[count:]
        targets = final_zmp(
            tick.zmp_initial, tick.com_position, tick.com_velocity, step_alphas,
            np.where(optimal, omega_i, 1.0),
        )
        fractions = exit_fraction_halfplanes(
            tick.support_normals, tick.support_offsets, tick.zmp_initial, targets
        )
        times = np.full(step_alphas.size, np.nan)
        solved = np.flatnonzero(optimal)
        times[solved] = self._switch_time(phi[solved], step_alphas[solved], fractions[solved])
        gap = np.abs(times - self.config.target_period_s)
        gap[np.isnan(gap)] = np.inf
        finite = np.isfinite(gap)
        if not np.any(finite):
            # every solution keeps the ZMP inside the support: no switch needed
            k = int(np.flatnonzero(optimal)[0])
            plan = self._make_plan(
                "captured", targets[k], math.inf, float(step_alphas[k]), float(omega_i[k]), -1,
                tick,
            )
            return self._details(plan, tick, phi[k], step_alphas, times, intervals)
        if self.config.alpha_choice == "capture":  # the largest α: nearest the capture point
            k = int(np.flatnonzero(finite)[np.argmax(step_alphas[finite])])
        else:
            k = int(np.argmin(gap))
        plan = self._make_plan(
            "feasible", targets[k] + tick.landing_offset, float(times[k]),
            float(step_alphas[k]), float(omega_i[k]), level, tick,
        )
        return self._details(plan, tick, phi[k], step_alphas, times, intervals)

    def _plan_capture_point(self, tick: _Tick) -> StepPlan:
        return plan_capture_point(
            com_position=tick.com_position,
            com_velocity=tick.com_velocity,
            zmp_initial=tick.zmp_initial,
            ground_z=tick.ground_z,
            z_f=tick.z_f,
            g=self.config.g,
            period_s=self.config.target_period_s,
            support_normals=tick.support_normals,
            support_offsets=tick.support_offsets - self.config.support_margin_m,
            region_normals=tick.region_normals,
            region_offsets=tick.region_offsets,
            fallback_halfplanes=self._fallback_halfplanes(tick, self.config.region_margin_m),
        )

    def _fallback(self, tick: _Tick) -> StepPlan:
        """Step toward the capture point as far as the fallback area allows.

        With ``two_step`` the step is ``feasible`` (two steps to capture) when
        the next step, from the sole this one lands on, has a capture plan.
        """
        omega = math.sqrt(self.config.g / tick.z_f)
        touchdown = self._touchdown_state(tick)
        left = tick.swing_time_left_s
        # aimed at the capture point when the foot lands, not now (D28): by then the
        # pendulum has carried it on, beside the stance foot, where a walker's foot goes;
        # the capture point of now when the time to the landing is unknown
        known = tick.at_touchdown or (math.isfinite(left) and left >= 0.0)
        aim = touchdown if known else (tick.com_position, tick.com_velocity)
        target = capture_point(*aim, omega) + tick.landing_offset
        normals, offsets = self._fallback_halfplanes(tick)
        projected = project_inside_halfplanes(
            normals, offsets - self.config.region_margin_m, target
        )
        if projected is None:  # margin larger than the area: its unshrunk projection
            projected = project_inside_halfplanes(normals, offsets, target)
        landing = projected if projected is not None else target
        last = self.regions.levels - 1
        status = "fallback"
        if self.config.two_step and self.config.method == "cps" and self._next_step_plans(
            tick, landing, touchdown
        ):
            status = "feasible"
        plan = self._make_plan(
            status, landing, self.config.fallback_duration_s, 1.0, omega, last, tick
        )
        return replace(plan, steps_to_capture=2) if status == "feasible" else plan

    def _touchdown_state(self, tick: _Tick) -> tuple[np.ndarray, np.ndarray]:
        """The CoM state ``(3,)``, ``(3,)`` when the swing lands, in m and m/s.

        The tick's own when it already plans for the touchdown, else the
        pendulum's after the input's ``swing_time_left_s``
        (``fallback_duration_s`` when unknown) with the ZMP held at r_i, moved
        into the stance sole when the support is both soles (the swing's ZMP
        is on its stance foot).
        """
        config = self.config
        position, velocity = tick.com_position, tick.com_velocity
        left = tick.swing_time_left_s
        if tick.at_touchdown or left == 0.0:
            return position, velocity
        if not (math.isfinite(left) and left > 0.0):
            left = config.fallback_duration_s
        yaw = tick.support_yaw if math.isfinite(tick.support_yaw) else tick.heading
        stance_normals, stance_offsets = sole_halfplanes(
            tick.support_centre, yaw, config.sole_length_m, config.sole_width_m
        )
        zmp = tick.zmp_initial
        if not np.all(stance_normals @ zmp <= stance_offsets):
            inside = project_inside_halfplanes(stance_normals, stance_offsets, zmp, 0.0)
            zmp = zmp if inside is None else inside
        return _ahead(position, velocity, zmp, math.sqrt(config.g / tick.z_f), left)

    def _next_step_plans(
        self, tick: _Tick, landing: np.ndarray, touchdown: tuple[np.ndarray, np.ndarray]
    ) -> bool:
        """Whether the step after one landing at ``landing`` (2,) has a capture plan.

        SPEC §4 steps 1-3 (the α table) for the landed sole (the waist
        heading's yaw, its centre as r_i) and the other foot's largest area
        around it, from ``touchdown``, the CoM state when this step lands
        (``_touchdown_state``).
        """
        config = self.config
        if tick.omega_low > tick.omega_high or tick.z_bar <= 0.0 or self._solver is None:
            return False  # vertically uncapturable (or no CoM above the contact)
        position, velocity = touchdown
        # rows of the landed sole (the captured test) and of the next step's largest area
        # (the areas nest: if any admits an α, it does); an admitted α is a solvable
        # capture problem, since the ω rows are the vertically solvable range (D1)
        sole_normals, sole_offsets = sole_halfplanes(
            landing, tick.heading, config.sole_length_m, config.sole_width_m
        )
        area_normals, area_offsets = self.next_step_area.in_world(
            landing, tick.heading, -tick.swing_side
        )
        initial = np.asarray(landing, dtype=float)[:2]
        edges = max(sole_normals.shape[0], area_normals.shape[1])
        u = np.zeros((2, edges + 2))
        v = np.zeros_like(u)
        w = np.full_like(u, -1.0)
        for row, normals, offsets in (
            (0, sole_normals, sole_offsets - config.support_margin_m),
            (1, area_normals[-1], area_offsets[-1] - config.region_margin_m),
        ):
            count = normals.shape[0]
            u[row, :count], v[row, :count], w[row, :count] = region_coefficients(
                normals, offsets, initial, position, velocity
            )
        u[:, -2], w[:, -2] = 1.0, tick.omega_low
        u[:, -1], w[:, -1] = -1.0, -tick.omega_high
        lower, upper = _alpha_table_rows(u, v, w)
        floor = np.array([[config.alpha_min], [config.step_alpha_min]])
        lower = np.maximum(lower, floor)
        upper = np.minimum(upper, config.alpha_max)
        return bool((upper > lower).any())

    def _make_plan(
        self,
        status: str,
        target: np.ndarray,
        duration_s: float,
        alpha: float,
        omega_i: float,
        region_index: int,
        tick: _Tick,
    ) -> StepPlan:
        return StepPlan(
            status=status,
            landing=np.array([target[0], target[1], tick.ground_z]),
            duration_s=duration_s,
            alpha=alpha,
            omega_i=omega_i,
            region_index=region_index,
            zmp_initial=tick.zmp_initial.copy(),
        )

    def _details(
        self,
        plan: StepPlan,
        tick: _Tick,
        phi: np.ndarray | None = None,
        alphas: np.ndarray | None = None,
        times: np.ndarray | None = None,
        intervals: np.ndarray | None = None,
    ) -> PlanDetails:
        return PlanDetails(
            plan=plan,
            phi=None if phi is None else np.array(phi, dtype=float),
            grid=self.grid,
            z_f=tick.z_f,
            candidate_alpha=np.zeros(0) if alphas is None else alphas,
            candidate_switch_time=np.zeros(0) if times is None else times,
            region_alpha_intervals=np.zeros((0, 2)) if intervals is None else intervals,
        )
