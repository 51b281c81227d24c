"""What the step planner takes and returns each tick (SPEC §4), as plain data.

The planner (``footfall.solver.planner``) turns a ``PlannerInput`` into a ``StepPlan``;
the gait (``footfall.client.gait``) builds the input from the tracked CoM and the feet,
and moves the swing foot to the plan's landing point. Both sides depend on
this module only, so either can be tested with the other replaced.

Frames and units: world frame, SI units, z up. Horizontal quantities are the
world x and y components.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

STEP_STATUSES: tuple[str, ...] = ("feasible", "fallback", "captured")


@dataclass(frozen=True)
class PlannerInput:
    """The state the planner plans from, at one tick.

    Attributes:
        com_position: ``(3,)`` CoM c_i (the tracked waist), world frame, in m.
        com_velocity: ``(3,)`` CoM velocity ċ_i, in m/s.
        zmp: ``(2,)`` measured ZMP (SPEC §1), horizontal world coordinates, in m.
            The planner projects it into the support polygon (shrunk by its
            margin) when it lies outside, to get a feasible start r_i.
        support_polygon: ``(K, 2)`` counter-clockwise vertices of the convex hull
            of the soles in contact, horizontal world coordinates, in m.
        support_centre: ``(3,)`` centre of the stance foot's sole, world frame, in
            m; its z is the ground height under the contact.
        heading: Waist heading (yaw about world z), in rad. The reachable areas
            R_k are defined in this heading frame around ``support_centre``.
        swing_side: ``+1`` when the swing foot is the left one (it steps to the
            left of the stance foot), ``-1`` when it is the right one.
        support_yaw: Yaw of the stance foot about world z, in rad; NaN when
            not known (the capture problem does not use it; the ``procedural``
            baseline steps when the heading turns away from it).
        step_period_s: The operator's step period read from the trunk, in s;
            NaN when no walking rhythm shows (the planner then captures).
        time_to_contact_s: Time from now to the swing's landing when the
            operator's rhythm fixes it, in s; NaN otherwise. ``cps`` then plans
            from the state the pendulum reaches by then (the ZMP held at r_i).
        swing_time_left_s: The gait's estimate of the time until the step being
            planned lands, in s (the swing's bounded landing time, or the
            shortest swing before a lift-off); NaN when unknown. A step planned
            as the first of two to capture (``PlannerConfig.two_step``) checks
            the next one from the pendulum's state by then.
    """

    com_position: np.ndarray
    com_velocity: np.ndarray
    zmp: np.ndarray
    support_polygon: np.ndarray
    support_centre: np.ndarray
    heading: float
    swing_side: int
    support_yaw: float = math.nan
    step_period_s: float = math.nan
    time_to_contact_s: float = math.nan
    swing_time_left_s: float = math.nan


@dataclass(frozen=True)
class StepPlan:
    """The planner's answer for one tick.

    Attributes:
        status: ``"captured"`` when the CoM can be captured inside the current
            support polygon (no step needed), ``"feasible"`` when a step into a
            reachable area R_k keeps the pendulum capturable (in this step,
            or in the next one: ``steps_to_capture``), ``"fallback"`` when
            no area admits a solution and the landing point is the
            unconstrained final ZMP clipped to R_K (not guaranteed balanced).
        landing: ``(3,)`` landing point of the swing sole centre (the final
            ZMP r_f on the ground), world frame, in m. For ``captured``, r_f
            inside the current support.
        duration_s: Time from now to the contact switch t_c, in s.
        alpha: ZMP trajectory shape parameter α in (0, 1].
        omega_i: Current ω_i, in 1/s.
        region_index: Index k of the reachable area R_k used; ``-1`` for the
            current support polygon (``captured``).
        zmp_initial: ``(2,)`` start ZMP r_i after projection into the support.
        steps_to_capture: 1 when this step's capture problem is solved (SPEC
            §4), 2 for a ``feasible`` step after which the next step's capture
            problem is (its duration is then the fallback's, not a t_c).
    """

    status: str
    landing: np.ndarray
    duration_s: float
    alpha: float
    omega_i: float
    region_index: int
    zmp_initial: np.ndarray
    steps_to_capture: int = 1
