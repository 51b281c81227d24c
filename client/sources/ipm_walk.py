"""Dynamically consistent synthetic walking: footsteps, ZMP reference and IPM CoM (pure numpy).

The walk of an ideal inverted pendulum (SPEC §1) along a planar path:

1. **Footstep plan.** Footprints alternate left/right, ``lateral_m`` beside
   the path (left foot on the path's left normal; in curves all of them
   moved outward by the pendulum's lean ``v² κ / λ``), spaced
   ``speed / cadence`` along it at one step per ``1 / cadence`` seconds,
   with a standing start
   (both feet beside the path origin, CoM at rest between them) and a
   standing end (the last step closes the feet side by side). Step lengths
   ramp up over the first two steps (0.4, 0.75 of the steady length) and
   down over the last two.
2. **ZMP reference** ``r(t)`` (piecewise linear): during single support it
   rolls heel to toe along the stance footprint, from ``roll_m`` behind its
   centre to ``roll_m`` ahead; during double support (``double_support``
   of each step period, i.e. 2 x that fraction of a gait cycle) it moves
   linearly to the next footprint, as SPEC §5 says humans do. Before the
   first lift-off it moves from between the feet to the first stance foot
   (weight shift, ``transfer_s``); after the last landing back to between
   the feet. Each of these two transfers carries an anticipatory
   adjustment, a ``sin²`` bump of solved amplitude per axis, chosen so that
   the CoM is exactly at rest over the midpoint of the feet before the start
   and after the end (with the defaults it takes the ZMP about 9 cm toward
   the swing foot first, as in human gait initiation, and stays inside the
   hull of both soles).
3. **CoM.** With the vertical profile ``z(t)`` given (the caller's), the
   horizontal IPM ``c̈_xy = λ(t) (c_xy − r_xy)``, ``λ = (g + z̈)/(z − ground)``
   is solved as a boundary-value problem over the whole motion, discretized
   with central differences on the sample grid (or an integer refinement
   of it up to at least ``MIN_SOLVE_RATE_HZ``): one tridiagonal,
   diagonally dominant system (``scipy.linalg.solve_banded``) for both axes
   at once. So the SPEC §1 measured ZMP of the samples (3-point second
   differences) reproduces ``r(t)`` (exactly at the solve rate).

Frames and units: world frame, z up, ground at z = 0, SI units (m, s, rad).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import solve_banded

GRAVITY = 9.81
"""Gravity, in m/s² (SPEC conventions)."""
MIN_SOLVE_RATE_HZ = 100.0
"""Least rate of the grid the IPM is solved on, in Hz (samples are a subset of it)."""
RAMP = (0.4, 0.75)
"""Step-length fractions of the first (and, reversed, the last) steps of a walk."""


@dataclass(frozen=True)
class GaitParameters:
    """Footstep plan parameters (see the module docstring).

    Attributes:
        speed_mps: Steady walking speed along the path, in m/s.
        cadence_steps_per_s: Steps per second.
        lateral_m: Offset of each footprint centre from the path, in m.
        double_support: Fraction of a step period spent in double support.
        roll_m: Heel-to-toe ZMP travel, half-length, in m (0: fixed at the centre).
        stand_s: Standing time before the start (and at least after the end), in s.
        transfer_s: Weight shift before the first lift-off and after the
            last landing, in s.
        first_side: Side of the first stance foot, +1 left, -1 right.
    """

    speed_mps: float
    cadence_steps_per_s: float
    lateral_m: float
    double_support: float = 0.2
    roll_m: float = 0.02
    stand_s: float = 1.0
    transfer_s: float = 0.6
    first_side: int = 1


@dataclass(frozen=True)
class FootstepPlan:
    """Footprints and their timing.

    Footprint ``j`` is ``footprints[j] = (x, y, yaw)`` at path arc length
    ``arc[j]``, on side ``sides[j]`` (+1 left, -1 right). Footprints 0 and 1
    are the initial feet (1 is the first stance foot). Step ``k = 1 … N``
    moves the foot of footprint ``k − 1`` to footprint ``k + 1`` during
    ``[lift_times[k−1], land_times[k−1]]``, the single support on footprint
    ``k``; the double support after it moves the ZMP to footprint ``k + 1``.

    Attributes:
        footprints: ``(N + 2, 3)`` centre x, y in m and yaw in rad.
        arc: ``(N + 2,)`` arc length of each footprint along the path, in m.
        sides: ``(N + 2,)`` +1 left, -1 right.
        lift_times: ``(N,)`` lift-off times, in s.
        land_times: ``(N,)`` landing times, in s.
        start_s: End of the initial standing (the weight shift starts), in s.
        end_s: End of the final weight shift (standing from then on), in s.
        period_s: Step period, in s.
    """

    footprints: np.ndarray
    arc: np.ndarray
    sides: np.ndarray
    lift_times: np.ndarray
    land_times: np.ndarray
    start_s: float
    end_s: float
    period_s: float

    @property
    def steps(self) -> int:
        """Number of steps ``N``."""
        return len(self.lift_times)


class Path:
    """An arc-length parametrized closed planar path, sampled densely.

    Args:
        arc: ``(S,)`` increasing arc length from 0, in m.
        points: ``(S, 2)`` points, in m (the last closes the lap).
    """

    def __init__(self, arc: np.ndarray, points: np.ndarray) -> None:
        self.arc = arc
        self.points = points
        self.lap = float(arc[-1])
        tangent = np.stack((np.gradient(points[:, 0], arc), np.gradient(points[:, 1], arc)), axis=1)
        self.yaw = np.unwrap(np.arctan2(tangent[:, 1], tangent[:, 0]))
        self.curvature = np.gradient(self.yaw, arc)

    def point(self, s: np.ndarray) -> np.ndarray:
        """Points ``(..., 2)`` at arc lengths ``s`` (wrapping laps), in m."""
        along = np.mod(s, self.lap)
        return np.stack(
            (
                np.interp(along, self.arc, self.points[:, 0]),
                np.interp(along, self.arc, self.points[:, 1]),
            ),
            axis=-1,
        )

    def curvature_at(self, s: np.ndarray) -> np.ndarray:
        """Signed curvature (positive turning left) at arc lengths ``s``, in 1/m."""
        return np.interp(np.mod(s, self.lap), self.arc, self.curvature)

    def heading(self, s: np.ndarray) -> np.ndarray:
        """Tangent yaw at arc lengths ``s``, in rad (continuous over laps)."""
        s = np.asarray(s, dtype=float)
        laps = np.floor(s / self.lap)
        turn = self.yaw[-1] - self.yaw[0]
        return np.interp(s - laps * self.lap, self.arc, self.yaw) + laps * turn


def plan_footsteps(
    path: Path, duration_s: float, gait: GaitParameters, com_height_m: float
) -> FootstepPlan:
    """Footstep plan of a walk of ``duration_s`` along ``path`` (as many steps as fit).

    In curves the footprints' centre line is moved outward by the ZMP offset
    a pendulum of height ``com_height_m`` needs for the centripetal
    acceleration, ``v² κ / λ`` (``λ = g / com_height_m``, ``v`` the local
    step speed, ``κ`` the path curvature), so that the CoM (not the feet)
    follows the path at the requested speed, leaning into the turn.

    Raises:
        ValueError: On a cadence or double-support fraction out of range.
    """
    if not (0.2 <= gait.cadence_steps_per_s <= 5.0):
        raise ValueError(
            f"cadence: expected a number in [0.2, 5.0] steps/s, got {gait.cadence_steps_per_s!r}"
        )
    if not (0.05 <= gait.double_support <= 0.5):
        raise ValueError(
            f"double_support: expected a fraction in [0.05, 0.5], got {gait.double_support!r}"
        )
    period = 1.0 / gait.cadence_steps_per_s
    single = (1.0 - gait.double_support) * period
    available = duration_s - 2.0 * gait.stand_s - 2.0 * gait.transfer_s
    count = int(np.floor(available / period + 1e-9)) if gait.speed_mps > 0 else 0
    if count < 2:
        count = 0
    length = gait.speed_mps * period
    k = np.arange(1, count + 1)
    ramp = np.ones(count)
    for index, fraction in enumerate(RAMP):
        ramp = np.minimum(ramp, np.where(k == index + 1, fraction, 1.0))
        ramp = np.minimum(ramp, np.where(k == count - 1 - index, fraction, 1.0))
    increments = length * ramp
    if count:
        increments[-1] = 0.0  # the last step closes the feet side by side
    arc = np.concatenate(([0.0, 0.0], np.cumsum(increments)))
    sides = np.where(np.arange(count + 2) % 2 == 1, gait.first_side, -gait.first_side)
    centre = path.point(arc)
    yaw = path.heading(arc)
    normal = np.stack((-np.sin(yaw), np.cos(yaw)), axis=1)
    local_speed = np.concatenate(([0.0, 0.0], increments / period))
    local_speed[2:-1] = 0.5 * (local_speed[2:-1] + local_speed[3:])
    lean = local_speed**2 * path.curvature_at(arc) * com_height_m / GRAVITY
    offset = sides * gait.lateral_m - lean
    footprints = np.column_stack((centre + offset[:, None] * normal, yaw))
    start = gait.stand_s
    lift = start + gait.transfer_s + period * (k - 1)
    land = lift + single
    end = (float(land[-1]) if count else start) + gait.transfer_s
    return FootstepPlan(
        footprints=footprints,
        arc=arc,
        sides=sides.astype(np.int64),
        lift_times=lift.astype(float),
        land_times=land.astype(float),
        start_s=start,
        end_s=end,
        period_s=period,
    )


def _bump(times: np.ndarray, start: float, length: float) -> np.ndarray:
    """``sin²`` bump over ``[start, start + length]``, 0 elsewhere."""
    u = np.clip((times - start) / length, 0.0, 1.0)
    return np.sin(np.pi * u) ** 2


def zmp_knots(plan: FootstepPlan, roll_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Knots of the piecewise-linear ZMP reference (without the anticipatory bumps).

    Returns:
        Knot times ``(M,)`` in s and points ``(M, 2)`` in m (constant before
        the first and after the last knot).
    """
    fp = plan.footprints
    forward = np.stack((np.cos(fp[:, 2]), np.sin(fp[:, 2])), axis=1)
    heel = fp[:, :2] - roll_m * forward
    toe = fp[:, :2] + roll_m * forward
    start_mid = 0.5 * (fp[0, :2] + fp[1, :2])
    times = [plan.start_s]
    points = [start_mid]
    for index in range(plan.steps):
        stance = index + 1
        times += [plan.lift_times[index], plan.land_times[index]]
        points += [heel[stance], toe[stance]]
    times.append(plan.end_s)
    points.append(0.5 * (fp[-1, :2] + fp[-2, :2]))
    return np.asarray(times, dtype=float), np.asarray(points, dtype=float)


def lambda_profile(z: np.ndarray, dt: float, ground_z: float = 0.0) -> np.ndarray:
    """``λ = (g + z̈) / (z − ground)`` per sample, z̈ by 3-point differences (ends: neighbours').

    Raises:
        ValueError: When the CoM is not above the ground or λ is not positive.
    """
    height = z - ground_z
    if not (height > 0).all():
        raise ValueError(f"z: expected the CoM above the ground, got min {height.min()!r} m")
    acceleration = np.zeros_like(z)
    if len(z) >= 3:
        acceleration[1:-1] = (z[2:] - 2.0 * z[1:-1] + z[:-2]) / dt**2
        acceleration[0], acceleration[-1] = acceleration[1], acceleration[-2]
    lam = (GRAVITY + acceleration) / height
    if not (lam > 0).all():
        raise ValueError(f"z: expected vertical acceleration above -g, got λ min {lam.min()!r}")
    return lam


def solve_ipm(lam: np.ndarray, zmp: np.ndarray, dt: float) -> np.ndarray:
    """CoM ``(K, D)`` of ``c̈ = λ (c − r)`` with ``c = r`` at both ends (central differences).

    Args:
        lam: ``(K,)`` λ per grid sample, in 1/s², positive.
        zmp: ``(K, D)`` ZMP reference (any number of columns), in m.
        dt: Grid step, in s.

    Returns:
        ``(K, D)`` CoM positions, in m.
    """
    count = len(lam)
    if count < 3:
        return zmp.copy()
    bands = np.zeros((3, count))
    bands[0, 2:] = 1.0
    bands[1, :] = -(2.0 + dt**2 * lam)
    bands[2, :-2] = 1.0
    bands[1, 0] = bands[1, -1] = 1.0
    rhs = -(dt**2) * lam[:, None] * zmp
    rhs[0], rhs[-1] = zmp[0], zmp[-1]
    return solve_banded((1, 1), bands, rhs)


@dataclass(frozen=True)
class IpmWalk:
    """A solved walk on the solve grid (see ``ipm_walk``).

    Attributes:
        times: ``(K,)`` grid times, in s.
        com: ``(K, 2)`` horizontal CoM, in m.
        zmp: ``(K, 2)`` ZMP reference including the anticipatory bumps, in m.
        progress: ``(K,)`` arc length of the CoM's progress along the path, in m.
        lam: ``(K,)`` λ, in 1/s².
        plan: The footstep plan.
    """

    times: np.ndarray
    com: np.ndarray
    zmp: np.ndarray
    progress: np.ndarray
    lam: np.ndarray
    plan: FootstepPlan


def ipm_walk(
    times: np.ndarray, z: np.ndarray, plan: FootstepPlan, roll_m: float, transfer_s: float
) -> IpmWalk:
    """Solve the horizontal CoM of ``plan`` for the vertical profile ``z``.

    Args:
        times: ``(K,)`` uniform grid from 0, in s.
        z: ``(K,)`` CoM height above the ground on that grid, in m.
        plan: Footstep plan.
        roll_m: Heel-to-toe ZMP half-travel, in m.
        transfer_s: Length of the start and end weight shifts, in s.

    Returns:
        The walk; the CoM is at rest over the midpoint of the feet until
        ``plan.start_s`` and from ``plan.end_s`` on (to solver precision).
    """
    dt = float(times[1] - times[0]) if len(times) > 1 else 1.0
    lam = lambda_profile(z, dt)
    knot_times, knot_points = zmp_knots(plan, roll_m)
    base = np.stack([np.interp(times, knot_times, knot_points[:, axis]) for axis in (0, 1)], axis=1)
    knot_arc = np.concatenate(
        ([0.0], np.repeat(plan.arc[1:-1], 2)[: len(knot_times) - 2], [plan.arc[-1]])
    )
    progress_zmp = np.interp(times, knot_times, knot_arc)
    if plan.steps == 0:
        return IpmWalk(times, base, base, progress_zmp, lam, plan)
    bump_start = _bump(times, plan.start_s, transfer_s)
    bump_end = _bump(times, plan.end_s - transfer_s, transfer_s)
    columns = np.column_stack((base, progress_zmp, bump_start, bump_end))
    solved = solve_ipm(lam, columns, dt)
    # Amplitudes (per axis) of the two bumps making the CoM still at the start and end.
    rest = [int(np.searchsorted(times, plan.start_s)), int(np.searchsorted(times, plan.end_s))]
    rest = [min(index, len(times) - 1) for index in rest]
    response = solved[rest][:, 3:5]
    com = solved[:, :2].copy()
    zmp = base.copy()
    for axis in (0, 1):
        error = base[rest, axis] - solved[rest, axis]
        amplitude = np.linalg.solve(response, error)
        com[:, axis] += solved[:, 3:5] @ amplitude
        zmp[:, axis] += columns[:, 3:5] @ amplitude
    return IpmWalk(times, com, zmp, solved[:, 2], lam, plan)


def truth_feet(
    times: np.ndarray, plan: FootstepPlan, scale: float, lift_m: float = 0.10
) -> np.ndarray:
    """Ankle and toe points of both feet ``(T, 4, 3)`` (``TRUTH_PARTS`` order).

    In stance the foot lies flat on its footprint: ankle ``0.055 scale`` m
    behind the centre at ``0.07 scale`` m height, toe (metatarsal heads)
    ``0.055 scale`` m ahead at ``0.02 scale`` m (so their mean is the
    footprint centre, as the mocap README's footstep rule uses). In swing the
    whole foot moves with a minimum-jerk profile from footprint to footprint
    (yaw interpolated) and rises by ``lift_m scale · sin²(π u)``.
    """
    out = np.empty((len(times), 4, 3))
    fp = plan.footprints
    for column, side in ((0, 1), (1, -1)):
        own = np.flatnonzero(plan.sides == side)
        prints = fp[own]
        # Swings of this foot: the steps whose landing footprint is on this side.
        steps = own[own >= 2] - 2  # footprint j is landed by step j - 1 (index j - 2)
        lift, land = plan.lift_times[steps], plan.land_times[steps]
        done = np.searchsorted(land, times, side="right")
        current = prints[done]
        nxt = prints[np.minimum(done + 1, len(prints) - 1)]
        u = np.zeros(len(times))
        swinging = done < len(steps)
        index = np.minimum(done, max(len(steps) - 1, 0))
        if len(steps):
            u = np.where(
                swinging, np.clip((times - lift[index]) / (land[index] - lift[index]), 0, 1), 0.0
            )
        blend = u**3 * (10.0 - 15.0 * u + 6.0 * u**2)
        centre = current[:, :2] + blend[:, None] * (nxt[:, :2] - current[:, :2])
        turn = np.angle(np.exp(1j * (nxt[:, 2] - current[:, 2])))
        yaw = current[:, 2] + blend * turn
        rise = lift_m * scale * np.sin(np.pi * u) ** 2
        forward = np.stack((np.cos(yaw), np.sin(yaw)), axis=1)
        out[:, column, :2] = centre - 0.055 * scale * forward
        out[:, column, 2] = 0.07 * scale + rise
        out[:, column + 2, :2] = centre + 0.055 * scale * forward
        out[:, column + 2, 2] = 0.02 * scale + rise
    return out
