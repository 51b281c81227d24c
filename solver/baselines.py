"""The two comparison methods of SPEC §4, run through the planner's pipeline.

- ``capture-point``: the classical capture point of the linear inverted
  pendulum, α = 1, ω = sqrt(g/z̄_f), r_f = c + ċ/ω, stepped with a fixed period.
- ``cps-fixed``: the capture problem with one constant α (no timing search);
  the planner (``footfall.solver.planner``) runs the same R search and solve as for
  ``cps`` with the single candidate that ``fixed_alpha_candidate`` returns.

Pure numpy on half-plane forms (see ``footfall.solver.polygons``); world frame, m, s.
"""

from __future__ import annotations

import math

import numpy as np

from footfall.solver.polygons import contains_halfplanes, project_inside_halfplanes
from footfall.solver.step_plan import StepPlan
from footfall.solver.zmp import capture_point

METHODS: tuple[str, ...] = ("cps", "cps-fixed", "capture-point")
"""Method names the planner accepts: α-optimized CPS and the two baselines."""


def smallest_region_containing(
    region_normals: np.ndarray, region_offsets: np.ndarray, point: np.ndarray
) -> int:
    """Index of the first (smallest) region that contains ``point``.

    Args:
        region_normals: ``(R, m, 2)`` outward normals of the nested regions.
        region_offsets: ``(R, m)`` offsets, in m (already shrunk by any margin).
        point: ``(2,)`` point, in m.

    Returns:
        k in [0, R), or -1 when no region contains the point.
    """
    inside = np.all(region_normals @ point <= region_offsets, axis=-1)
    hits = np.flatnonzero(inside)
    return int(hits[0]) if hits.size else -1


def fixed_alpha_candidate(
    interval_lower: np.ndarray, interval_upper: np.ndarray, alpha: float
) -> int:
    """First region whose feasible α set contains the fixed ``alpha``.

    Args:
        interval_lower: ``(R, I)`` lower ends of each region's feasible α
            intervals (empty intervals have lower >= upper).
        interval_upper: ``(R, I)`` upper ends.
        alpha: The fixed α in (0, 1).

    Returns:
        Region index k, or -1 when no region admits ``alpha``.
    """
    inside = np.any((interval_lower < alpha) & (alpha < interval_upper), axis=-1)
    hits = np.flatnonzero(inside)
    return int(hits[0]) if hits.size else -1


def plan_capture_point(
    *,
    com_position: np.ndarray,
    com_velocity: np.ndarray,
    zmp_initial: np.ndarray,
    ground_z: float,
    z_f: float,
    g: float,
    period_s: float,
    support_normals: np.ndarray,
    support_offsets: np.ndarray,
    region_normals: np.ndarray,
    region_offsets: np.ndarray,
    fallback_halfplanes: tuple[np.ndarray, np.ndarray] | None = None,
) -> StepPlan:
    """The classical capture-point step (α = 1, ω = sqrt(g/z̄_f), fixed period).

    ``captured`` when the capture point is inside the (shrunk) support polygon;
    ``feasible`` with the smallest region that contains it; otherwise
    ``fallback`` with the capture point projected onto the fallback area
    (the largest region when none is given).

    Args:
        com_position: ``(3,)`` CoM, world frame, in m.
        com_velocity: ``(3,)`` CoM velocity, in m/s.
        zmp_initial: ``(2,)`` r_i inside the support, in m.
        ground_z: Contact height, in m.
        z_f: Final CoM height above the contact, in m, > 0.
        g: Gravity, in m/s².
        period_s: The fixed step period, in s.
        support_normals: ``(K, 2)`` support polygon normals.
        support_offsets: ``(K,)`` support offsets, shrunk by the margin, in m.
        region_normals: ``(R, m, 2)`` reachable-area normals, world frame.
        region_offsets: ``(R, m)`` reachable-area offsets, shrunk by the margin.
        fallback_halfplanes: ``((m, 2) normals, (m,) offsets)`` of the
            fallback area in the world frame, shrunk by the margin
            (``footfall.solver.planner`` passes its ``crossover_area``), or ``None``.

    Returns:
        The ``StepPlan``.
    """
    omega = math.sqrt(g / z_f)
    target = capture_point(com_position, com_velocity, omega)
    if bool(contains_halfplanes(support_normals, support_offsets, target)):
        return StepPlan(
            status="captured",
            landing=np.array([target[0], target[1], ground_z]),
            duration_s=math.inf,
            alpha=1.0,
            omega_i=omega,
            region_index=-1,
            zmp_initial=np.array(zmp_initial, dtype=float),
        )
    level = smallest_region_containing(region_normals, region_offsets, target)
    status = "feasible"
    if level < 0:
        status = "fallback"
        level = region_normals.shape[0] - 1
        normals, offsets = region_normals[level], region_offsets[level]
        if fallback_halfplanes is not None:
            normals, offsets = fallback_halfplanes
        projected = project_inside_halfplanes(normals, offsets, target)
        target = projected if projected is not None else target
    return StepPlan(
        status=status,
        landing=np.array([target[0], target[1], ground_z]),
        duration_s=float(period_s),
        alpha=1.0,
        omega_i=omega,
        region_index=level,
        zmp_initial=np.array(zmp_initial, dtype=float),
    )
