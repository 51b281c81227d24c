"""The gait state machine of SPEC §5: which foot supports, which swings, and where it goes.

Pure numerics and state, no I/O. Every tick :meth:`Gait.update` takes the
tracked CoM state, the measured ZMP and the waist heading, asks a planner
(anything with ``plan(PlannerInput) -> StepPlan``, normally
``footfall.solver.planner.Planner``) where and when to step, and moves the feet:

* **standing** — both soles in contact, the CoM capturable inside their hull:
  nothing moves (no stepping in place). A second CoM estimate may be given
  (``ComState``; the avatar passes the CoM of its upper body, from the
  segment masses of the pose that follows the head and hand trackers); a
  step then starts from standing only when neither CoM is capturable, so an
  operator who bends the trunk or shifts the pelvis over planted feet (the
  pelvis moves 0.1–0.5 m while the body's CoM stays over the soles) does not
  make the avatar step. A third, the whole body's CoM (legs standing on the
  avatar's soles), counts while the body folds at the hips: the waist and
  the upper body moving apart, their horizontal velocities opposed, as in
  a bend or a scoop, where the pelvis goes back as the trunk goes forward
  and neither alone stays over the feet. A walk start or a lean moves them
  together, and there the legs, still on the old soles, would hold the
  whole-body CoM back and delay the first step;
* **swing** — one foot in the air, moved by cubic Hermite interpolation from
  its lift-off state through a mid-swing waypoint (``swing_height_m`` above
  the ground, at least ``swing_lateral_m`` sideways away from the support
  foot so that legs never cross) to the planned landing point with zero final
  velocity. The plan is recomputed every tick and the swing re-interpolated
  from the foot's current state to the new landing point over the new
  remaining time; the landing time may move only inside
  ``[lift-off + step_min_s, lift-off + step_max_s]``, fixed at lift-off, so
  that a foot always lands. It lands exactly on the latest planned point.
  *When* it lands follows ``landing_rule``: ``"plan"`` lands at the plan's
  t_c (SPEC §5); ``"transfer"`` (this class's default) lands when the
  measured ZMP starts its transfer off the support foot (its speed exceeds
  ``transfer_speed_mps``: a pendulum's ZMP rolls at ~0.15 m/s over a stance
  sole and crosses to the next foot at several m/s). A sole that reaches its
  landing point before that waits ``hover_height_m`` above it. ``"rhythm"``
  (the avatar's default) lands at the operator's heel strike read from the
  waist's bob (``footfall.client.rhythm``) wherever the ZMP is already
  crossing feet when the swing may first land (a trunk's ZMP, never quiet),
  and lets the trunk's sway pick the next foot; elsewhere it is
  ``"transfer"``. These rules apply while the CoM moves at
  ``walking_speed_mps`` or faster; slower (standing, shifting weight) the
  plan's t_c holds;
* **double support** — after each landing both soles bear weight while the
  ZMP travels from the old stance foot to the new one (the hull of both soles
  covers it). The next step lifts the other foot (alternation) once the
  weight has moved onto the new stance foot (the ZMP inside its sole, or,
  with the ``"transfer"`` rule, the ZMP settled nearer to it than to the
  other foot), or at the latest after ``double_support_max_s``; when the CoM
  is captured the avatar stands. A walk that stops this way first closes
  its stance (``closing_stagger_m``): a rear foot left behind steps beside
  the front one, as a walker's last step does.

The first step from standing lifts the foot farthest from the ZMP advanced by
ċ/ω (where the weight is headed). Feet yaw follows the waist heading: a
swinging foot turns to the heading it lands with; a foot in contact never
moves or turns (no skating).

Frames and units: world frame, SI units (m, s, rad), z up. Foot positions are
the centres of the soles on the ground; foot index 0 is the left foot and 1
the right one (``footfall.state.FOOT_NAMES``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from footfall.client.options import LANDING_RULES
from footfall.client.rhythm import Rhythm, RhythmConfig
from footfall.solver.polygons import (
    contains_halfplanes,
    convex_hull,
    halfplanes,
    polygons_overlap,
    sole_polygon,
)
from footfall.solver.step_plan import PlannerInput, StepPlan
from footfall.solver.zmp import STANDARD_GRAVITY
from footfall.state import FootState

LEFT, RIGHT = 0, 1
PHASES: tuple[str, ...] = ("standing", "swing", "double_support")
_TIME_TOLERANCE_S = 1e-9
BALL_AHEAD_SHARE = 0.22
"""Where a sole rolled onto its ball supports: from this far ahead of its centre to its toe,
in sole lengths (the metatarsal heads at 72 % of the foot from the heel, as the body's
skeleton has them)."""
_TRANSFER_LINE_MIN_SPEED_MPS = 0.3
"""Low-passed ZMP velocity below which its direction is not trusted, in m/s."""
_LOWEST_PENDULUM_M = 0.1
"""Smallest CoM height above the ground a capture point is taken at, in m."""
REFERENCE_HEIGHT_M = 1.75
"""Body height the default lengths of ``GaitConfig`` are given for, in m."""


class StepPlanner(Protocol):
    """What the gait needs from a planner (``footfall.solver.planner.Planner`` has it)."""

    def plan(self, planner_input: PlannerInput) -> StepPlan:
        """Plan the next step from one tick's state."""
        ...


@dataclass(frozen=True)
class GaitConfig:
    """Feet, swing and phase timing of the gait.

    Attributes:
        sole_length_m: Sole length along the foot's heading, in m.
        sole_width_m: Sole width across the foot's heading, in m.
        stance_width_m: Lateral distance between the two sole centres when the
            avatar first stands, in m.
        swing_height_m: Height of the mid-swing waypoint above the ground, in m.
        swing_lateral_m: Smallest lateral distance of the mid-swing waypoint
            from the support foot's centre, on the swing foot's side, in m.
        step_min_s: Shortest total swing (lift-off to landing), in s.
        step_max_s: Longest total swing, in s.
        double_support_fraction: Share of one step (swing plus double support)
            spent in double support after a landing; 0.2 gives the human
            ~20 % of a gait cycle.
        double_support_min_s: Shortest double support before the next lift-off,
            in s (when the weight is already on the new stance foot).
        double_support_max_s: Longest double support before the next lift-off
            when the CoM is still not captured, in s.
        weight_margin_m: The weight counts as transferred when the ZMP is inside
            the new stance sole by this margin, in m.
        step_delay_s: How long the CoM must stay uncapturable over both soles
            before a step starts from standing, in s (a standing human rides
            out brief excursions of the ZMP with the ankles and hips).
        ground_z: Height of the (flat) ground, in m.
        landing_rule: When a swing lands: ``"transfer"`` when the measured ZMP
            starts moving off the support foot faster than
            ``transfer_speed_mps`` (at least ``step_min_s`` after lift-off, at
            most ``step_max_s``), ``"plan"`` at the planner's t_c,
            ``"rhythm"`` at the operator's next heel strike predicted from the
            waist's bob (``footfall.client.rhythm``; the next lift-off then
            follows a double support of ``double_support_fraction`` of the
            step without waiting for the ZMP), as ``"transfer"`` until a
            walking rhythm shows.
        transfer_speed_mps: ZMP speed above which the weight is moving from
            one foot to the other, in m/s. The landing also reads the
            transfer's direction then (``transfer_line_reach_m``), so the
            threshold sits well above the stance roll, which still bends the
            ZMP's velocity away from the walker's new foot; much higher and
            the landing comes late. The threshold that ends a double support
            (the ZMP settled) is the same. Sweep: docs/experiments.md.
        zmp_speed_time_constant_s: Time constant of the low-pass on the ZMP
            speed, in s.
        hover_height_m: With the ``"transfer"`` rule, height above the ground
            at which a swing sole that reached its landing point before the
            transfer waits, in m.
        walking_speed_mps: Horizontal CoM speed from which the ``"transfer"``
            rule applies, in m/s; below it (standing, shifting weight) there
            is no walking rhythm to lock to and the plan's t_c holds.
        transfer_line_reach_m: With the ``"transfer"`` rule, a landing moves
            sideways onto the line the measured ZMP is travelling along (its
            low-passed velocity through its current point: the weight is
            heading for the operator's new foot) when that line passes
            within this distance of the planned point, in m; 0 turns it off.
            The default is half a sole length: farther, the causal ZMP's
            direction is taken for noise and the plan stands
            (docs/experiments.md).
        sole_clearance_m: Least gap kept between a landing sole and the
            stance sole, in m: a landing point (planned, or moved onto the
            ZMP's line) whose sole would overlap the stance sole moves
            sideways until it clears it: a plan may otherwise set one sole
            on the other.
        closing_stagger_m: A walk that stops closes its stance: when a double
            support ends with the CoM captured over the new stance sole and
            the other foot at least this far behind it (or ahead, walking
            backwards; along the stance foot's heading), that foot steps
            beside the stance foot (``stance_width_m`` apart) over
            ``step_min_s`` instead of the avatar standing in its last
            stride, in m; 0 turns it off. A walker settles with its feet
            side by side and its CoM between them, outside a staggered
            stance.
        rhythm: How the ``"rhythm"`` landing rule reads the operator's heel
            strikes from the waist height (``footfall.client.rhythm``).
        sway_speed_mps: With the ``"rhythm"`` rule, the sideways CoM speed (waist
            heading frame, at the heel strike) above which the sway picks the foot to lift,
            against the alternation when they disagree, in m/s.
        heading_lag_s: How far the ``heading`` passed in lags the operator's
            (the time constant of its low-pass, ``HeadingConfig.time_constant_s``),
            in s: the sway is read in the heading advanced by its rate times this
            lag, so that a turn's lagging heading does not read the walking speed
            as sway (D29); 0 reads it as passed in.
        retime_swing: Whether each tick's plan may move a swing's landing time
            (inside the bounds fixed at lift-off); ``False`` keeps the time
            planned at lift-off and only moves the landing point, as VR
            toolkits' fixed-duration steps do (the ``procedural`` baseline).
        closing_walk_steps: Transfer-timed landings in a row (a walk) before
            a stance is closed, so that a spurious step or two while
            standing closes nothing (and does not chain into more).
        push_off_rad: Heel rise of the trailing sole at the end of a walking
            double support, in rad; 0 keeps soles flat. A walker's trailing
            foot is in pre-swing from the other foot's heel strike to its
            own toe-off: on its ball, heel up, bearing weight but not flat.
            The rise grows linearly over the double support's planned
            length (``FootState.roll_rad``; the body turns the sole about
            its ball).
        push_off_release_s: Time a raised heel takes to come back flat once
            the push-off ends (after the toe-off, in the swing, or when the
            avatar stands instead), in s.
    """

    sole_length_m: float = 0.25
    sole_width_m: float = 0.10
    stance_width_m: float = 0.16
    swing_height_m: float = 0.25
    swing_lateral_m: float = 0.15
    step_min_s: float = 0.3
    step_max_s: float = 0.8
    double_support_fraction: float = 0.2
    double_support_min_s: float = 0.05
    double_support_max_s: float = 0.40
    weight_margin_m: float = 0.0
    step_delay_s: float = 0.0
    ground_z: float = 0.0
    landing_rule: str = "transfer"
    transfer_speed_mps: float = 0.75
    zmp_speed_time_constant_s: float = 0.015
    hover_height_m: float = 0.02
    walking_speed_mps: float = 0.3
    transfer_line_reach_m: float = 0.125
    sole_clearance_m: float = 0.01
    closing_stagger_m: float = 0.10
    closing_walk_steps: int = 3
    retime_swing: bool = True
    rhythm: RhythmConfig = field(default_factory=RhythmConfig)
    sway_speed_mps: float = 0.05
    heading_lag_s: float = 0.2
    push_off_rad: float = math.radians(30.0)
    push_off_release_s: float = 0.1

    def __post_init__(self) -> None:
        positive = (
            "sole_length_m",
            "sole_width_m",
            "stance_width_m",
            "swing_height_m",
            "swing_lateral_m",
            "step_min_s",
            "step_max_s",
            "transfer_speed_mps",
            "zmp_speed_time_constant_s",
        )
        if self.landing_rule not in LANDING_RULES:
            raise ValueError(
                f"landing_rule: expected one of {', '.join(LANDING_RULES)}, "
                f"got {self.landing_rule!r}"
            )
        for name in positive:
            value = getattr(self, name)
            if not math.isfinite(value) or value <= 0.0:
                raise ValueError(f"{name}: expected a finite value > 0, got {value}")
        for name in (
            "double_support_min_s", "double_support_max_s", "weight_margin_m", "step_delay_s",
            "push_off_rad", "push_off_release_s", "hover_height_m", "walking_speed_mps",
            "transfer_line_reach_m", "sole_clearance_m", "closing_stagger_m", "heading_lag_s",
        ):
            value = getattr(self, name)
            if not math.isfinite(value) or value < 0.0:
                raise ValueError(f"{name}: expected a finite value >= 0, got {value}")
        if isinstance(self.closing_walk_steps, bool) or not isinstance(
            self.closing_walk_steps, int
        ) or self.closing_walk_steps < 1:
            raise ValueError(
                f"closing_walk_steps: expected an integer >= 1, got {self.closing_walk_steps!r}"
            )
        if self.step_max_s < self.step_min_s:
            raise ValueError(
                f"step_max_s: expected >= step_min_s ({self.step_min_s}), got {self.step_max_s}"
            )
        if self.double_support_max_s < self.double_support_min_s:
            raise ValueError(
                "double_support_max_s: expected >= double_support_min_s "
                f"({self.double_support_min_s}), got {self.double_support_max_s}"
            )
        if not 0.0 <= self.double_support_fraction < 1.0:
            raise ValueError(
                "double_support_fraction: expected a value in [0, 1), "
                f"got {self.double_support_fraction}"
            )
        if not math.isfinite(self.ground_z):
            raise ValueError(f"ground_z: expected a finite height in m, got {self.ground_z}")

    @classmethod
    def for_body(cls, height_m: float, **overrides: float | str) -> GaitConfig:
        """Default lengths scaled with the body height (times are not scaled).

        Args:
            height_m: User height, in m, > 0.
            **overrides: Any field, replacing the scaled default.

        Raises:
            ValueError: non-positive height or an invalid field.
        """
        if not math.isfinite(height_m) or height_m <= 0.0:
            raise ValueError(f"height_m: expected a finite height > 0 in m, got {height_m}")
        scale = height_m / REFERENCE_HEIGHT_M
        base = cls()
        values: dict[str, float | str] = {
            name: getattr(base, name) * scale
            for name in (
                "sole_length_m",
                "sole_width_m",
                "stance_width_m",
                "swing_height_m",
                "swing_lateral_m",
                "hover_height_m",
                "transfer_line_reach_m",
                "sole_clearance_m",
                "closing_stagger_m",
            )
        }
        rhythm = base.rhythm
        values["rhythm"] = RhythmConfig(  # type: ignore[assignment]
            time_constant_s=rhythm.time_constant_s,
            min_dip_m=rhythm.min_dip_m * scale,
            min_period_s=rhythm.min_period_s,
            max_period_s=rhythm.max_period_s,
            intervals=rhythm.intervals,
        )
        values.update(overrides)
        return cls(**values)  # type: ignore[arg-type]


@dataclass(frozen=True)
class GaitState:
    """The gait's output at one tick.

    Attributes:
        time_s: Tick time, in s.
        phase: One of ``PHASES``.
        feet: Left and right foot (sole centre, yaw, contact).
        foot_velocities: ``(2, 3)`` velocity of each sole centre, in m/s.
        support_polygon: ``(K, 2)`` counter-clockwise hull of the soles in
            contact, horizontal world coordinates, in m.
        plan: The planner's answer this tick (``None`` on the very first tick).
        swing_foot: Index of the swinging foot, ``-1`` when both are in contact.
        stance_foot: Index of the support foot during a swing, or of the foot
            that stays for the next step in double support / standing.
        landing_time_s: Planned landing time of the swing, NaN when none.
        steps: Steps landed so far.
        landed: Whether a step landed at this tick.
    """

    time_s: float
    phase: str
    feet: tuple[FootState, FootState]
    foot_velocities: np.ndarray
    support_polygon: np.ndarray
    plan: StepPlan | None
    swing_foot: int = -1
    stance_foot: int = LEFT
    landing_time_s: float = math.nan
    steps: int = 0
    landed: bool = False


@dataclass(frozen=True)
class ComState:
    """A CoM state besides the tracked waist's, for the standing test.

    Attributes:
        position: ``(3,)`` CoM position, world frame, in m.
        velocity: ``(3,)`` CoM velocity, in m/s.
        zmp: ``(2,)`` ZMP of that CoM (SPEC §1), horizontal world frame, in m.
    """

    position: np.ndarray
    velocity: np.ndarray
    zmp: np.ndarray


def hermite(
    t0: float,
    p0: np.ndarray,
    v0: np.ndarray,
    t1: float,
    p1: np.ndarray,
    v1: np.ndarray,
    t: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Cubic Hermite segment from ``(p0, v0)`` at ``t0`` to ``(p1, v1)`` at ``t1``.

    Args:
        t0: Start time, in s.
        p0: ``(3,)`` start position, in m.
        v0: ``(3,)`` start velocity, in m/s.
        t1: End time, in s, > t0.
        p1: ``(3,)`` end position, in m.
        v1: ``(3,)`` end velocity, in m/s.
        t: Evaluation time, in s (clamped to ``[t0, t1]``).

    Returns:
        ``(position, velocity)`` at ``t``, in m and m/s.
    """
    duration = t1 - t0
    tau = min(max((t - t0) / duration, 0.0), 1.0)
    tau2, tau3 = tau * tau, tau * tau * tau
    h00 = 2.0 * tau3 - 3.0 * tau2 + 1.0
    h10 = tau3 - 2.0 * tau2 + tau
    h01 = -2.0 * tau3 + 3.0 * tau2
    h11 = tau3 - tau2
    d00 = 6.0 * tau2 - 6.0 * tau
    d10 = 3.0 * tau2 - 4.0 * tau + 1.0
    d01 = -6.0 * tau2 + 6.0 * tau
    d11 = 3.0 * tau2 - 2.0 * tau
    position = h00 * p0 + h10 * duration * v0 + h01 * p1 + h11 * duration * v1
    velocity = (d00 * p0 + d10 * duration * v0 + d01 * p1 + d11 * duration * v1) / duration
    return position, velocity


def wrap_angle(angle: float) -> float:
    """Angle wrapped to ``[-pi, pi)``, in rad."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


@dataclass
class _Foot:
    position: np.ndarray
    yaw: float
    in_contact: bool = True
    velocity: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def state(self, roll_rad: float = 0.0) -> FootState:
        return FootState(
            self.position.copy(), float(self.yaw), bool(self.in_contact), float(roll_rad)
        )


class Gait:
    """The SPEC §5 state machine, one instance per avatar.

    Args:
        config: Feet, swing and timing.
        planner: Answers ``plan(PlannerInput) -> StepPlan`` every tick.
    """

    def __init__(self, config: GaitConfig, planner: StepPlanner) -> None:
        self.config = config
        self.planner = planner
        self.rhythm = Rhythm(config.rhythm)
        """The operator's step period and heel strikes, read from the waist height."""
        self.reset()

    def reset(self) -> None:
        """Forget the feet: the next update places them under the CoM again."""
        self._feet: list[_Foot] | None = None
        self.rhythm.reset()
        self._rhythm_active = False
        self._now_s = math.nan
        self._zmp_quiet: bool | None = None
        """Whether the last swing's ZMP was quiet when it might first land (None: no swing yet)."""
        self._zmp_checked = False
        self._repeated_foot = False
        """Whether the last lift-off was the foot that had just landed (a re-sync)."""
        self._landed_foot = -1
        self._landing_sway_mps = 0.0
        """Sideways CoM speed (waist heading frame) at the last heel strike, in m/s."""
        self._heading_previous = math.nan
        self._heading_rate = 0.0
        """Low-passed rate of the waist heading, in rad/s."""
        self._phase = "standing"
        self._time_s = math.nan
        self._stance = LEFT
        self._swing = -1
        self._lift_time_s = math.nan
        self._landing_time_s = math.nan
        self._landing = np.zeros(3)
        self._lift_position = np.zeros(3)
        self._lift_yaw = 0.0
        self._double_support_start_s = math.nan
        self._double_support_s = 0.0
        self._unbalanced_since_s = math.nan
        self._zmp_previous: np.ndarray | None = None
        self._zmp_speed = 0.0
        self._zmp_velocity = (0.0, 0.0)
        self._steps = 0
        self._walking_landings = 0
        self._closing = False
        self._standing_since_s = -math.inf
        self._rolls = [0.0, 0.0]
        """Each sole's heel rise (``GaitConfig.push_off_rad``) at the last tick, in rad."""
        self._roll_time_s = math.nan
        self._last_plan: StepPlan | None = None
        self._sole_cache: dict[
            int, tuple[tuple[float, float, float, float], tuple[np.ndarray, np.ndarray, np.ndarray]]
        ] = {}
        self._hull_cache: tuple[tuple[tuple[float, ...], ...], np.ndarray] | None = None

    @property
    def phase(self) -> str:
        """The current phase, one of ``PHASES``."""
        return self._phase

    @property
    def steps(self) -> int:
        """Steps landed since the last reset."""
        return self._steps

    def update(
        self,
        time_s: float,
        com_position: np.ndarray,
        com_velocity: np.ndarray,
        zmp: np.ndarray,
        heading: float,
        body_com: ComState | None = None,
        whole_body_com: ComState | None = None,
    ) -> GaitState:
        """Advance the gait to ``time_s``.

        Args:
            time_s: Tick time, in s, strictly increasing from call to call.
            com_position: ``(3,)`` CoM c_i (the tracked waist), world frame, in m.
            com_velocity: ``(3,)`` CoM velocity, in m/s.
            zmp: ``(2,)`` measured ZMP (SPEC §1), horizontal world frame, in m.
            heading: Waist heading (yaw about world z), in rad.
            body_com: A second CoM state of the body (the avatar passes its
                upper body's), or ``None``: while standing, a step starts
                only when neither this CoM nor the waist's is capturable
                over both soles. It never moves a planned step (the planner
                always plans from the waist).
            whole_body_com: The CoM state of the whole body, legs included
                (the avatar's pose on its own soles), or ``None``: while
                standing and folding (``body_com`` moving horizontally against
                the waist), a step also waits while this CoM is capturable
                over both soles.

        Returns:
            The feet, contacts, support polygon and plan of this tick.

        Raises:
            ValueError: non-finite or misshaped input, or a time that does not
                increase.
        """
        com_position = _vector("com_position", com_position, 3)
        com_velocity = _vector("com_velocity", com_velocity, 3)
        zmp = _vector("zmp", zmp, 2)
        if not math.isfinite(time_s):
            raise ValueError(f"time_s: expected a finite time in s, got {time_s}")
        if not math.isfinite(heading):
            raise ValueError(f"heading: expected a finite angle in rad, got {heading}")
        body_com = _com_state("body_com", body_com)
        whole_body_com = _com_state("whole_body_com", whole_body_com)
        if self._feet is not None and not time_s > self._time_s:
            raise ValueError(
                f"time_s: expected a time after the previous tick ({self._time_s} s), got {time_s}"
            )
        self._measure_zmp_speed(time_s, zmp)
        self._measure_heading_rate(time_s, heading)
        if self.config.landing_rule == "rhythm":
            self.rhythm.update(
                time_s, float(com_position[2]), (float(com_velocity[0]), float(com_velocity[1]))
            )
        self._rhythm_active = self._rhythm_rule(time_s, com_velocity)
        self._now_s = time_s
        landed = False
        if self._feet is None:
            self._feet = self._initial_feet(com_position, heading)
            self._phase = "standing"
        elif self._phase == "swing":
            landed = self._advance_swing(time_s, com_position, com_velocity, zmp, heading)
        self._time_s = time_s
        if self._phase != "swing" and not landed:
            self._advance_double_support(
                time_s, com_position, com_velocity, zmp, heading, body_com, whole_body_com
            )
        return self._state(time_s, landed)

    def _measure_heading_rate(self, time_s: float, heading: float) -> None:
        """Low-pass the heading's rate (time constant ``heading_lag_s``), in rad/s."""
        previous, self._heading_previous = self._heading_previous, heading
        dt = time_s - self._time_s
        if not (math.isfinite(previous) and math.isfinite(dt) and dt > 0.0):
            return
        rate = wrap_angle(heading - previous) / dt
        keep = math.exp(-dt / self.config.heading_lag_s) if self.config.heading_lag_s > 0 else 0.0
        self._heading_rate = keep * self._heading_rate + (1.0 - keep) * rate

    def _sway(self, com_velocity: np.ndarray, heading: float) -> float:
        """Sideways CoM speed in the heading advanced by its lag (D29), in m/s (+ left)."""
        return _lateral(com_velocity, heading + self._heading_rate * self.config.heading_lag_s)

    @property
    def zmp_speed(self) -> float:
        """Low-passed speed of the measured ZMP, in m/s."""
        return self._zmp_speed

    def _measure_zmp_speed(self, time_s: float, zmp: np.ndarray) -> None:
        previous = self._zmp_previous
        if previous is not None and time_s > self._time_s:
            dt = time_s - self._time_s
            vx, vy = (zmp[0] - previous[0]) / dt, (zmp[1] - previous[1]) / dt
            speed = math.hypot(zmp[0] - previous[0], zmp[1] - previous[1]) / dt
            keep = math.exp(-dt / self.config.zmp_speed_time_constant_s)
            self._zmp_speed = keep * self._zmp_speed + (1.0 - keep) * speed
            x, y = self._zmp_velocity
            self._zmp_velocity = (keep * x + (1.0 - keep) * vx, keep * y + (1.0 - keep) * vy)
        self._zmp_previous = zmp.copy()

    def _transfer_rule(self, com_velocity: np.ndarray) -> bool:
        """Whether the ``"transfer"`` rule times this tick: configured, and walking.

        Under ``"rhythm"`` it times the ticks without a walking rhythm.
        """
        return (
            self.config.landing_rule in ("transfer", "rhythm")
            and math.hypot(com_velocity[0], com_velocity[1]) >= self.config.walking_speed_mps
        )

    def _rhythm_rule(self, time_s: float, com_velocity: np.ndarray) -> bool:
        """Whether the ``"rhythm"`` rule times this tick: configured, walking, a rhythm shows."""
        return (
            self.config.landing_rule == "rhythm"
            and math.hypot(com_velocity[0], com_velocity[1]) >= self.config.walking_speed_mps
            and self.rhythm.walking(time_s)
        )

    def _onto_transfer_line(self, landing: np.ndarray, zmp: np.ndarray) -> np.ndarray:
        """``landing`` moved onto the measured ZMP's line of travel, when that line is near.

        The point of the line through ``zmp`` along the ZMP's low-passed
        velocity that is nearest ``landing`` (ahead of ``zmp`` only), if it
        lies within ``transfer_line_reach_m``; otherwise ``landing`` itself.
        """
        reach = self.config.transfer_line_reach_m
        vx, vy = self._zmp_velocity
        speed = math.hypot(vx, vy)
        if reach <= 0.0 or speed < _TRANSFER_LINE_MIN_SPEED_MPS:
            return landing
        dx, dy = vx / speed, vy / speed
        ahead = (landing[0] - zmp[0]) * dx + (landing[1] - zmp[1]) * dy
        if ahead <= 0.0:
            return landing
        x, y = zmp[0] + ahead * dx, zmp[1] + ahead * dy
        if math.hypot(x - landing[0], y - landing[1]) > reach:
            return landing
        return np.array([x, y, landing[2]])

    def _swing_by_sway(self, swing: int) -> int:
        """The foot to lift next by the trunk's sway, ``swing`` when the sway is unclear.

        After a heel strike the CoM sways toward the new stance foot (sideways
        in the waist heading frame), so the foot on the other side lifts. Where
        the alternation disagrees, the avatar's stance was the wrong foot:
        following the sway puts its feet back in step with the operator's.
        The sway is read at the heel strike itself: by the lift-off of a fast
        or turning walk the sideways velocity may already have reversed.
        """
        lateral = self._landing_sway_mps
        if abs(lateral) < self.config.sway_speed_mps:
            return swing
        return RIGHT if lateral > 0.0 else LEFT

    def _transferring(self) -> bool:
        """Whether the measured ZMP is crossing from one foot to the other."""
        return self._zmp_speed > self.config.transfer_speed_mps

    # -- phases ---------------------------------------------------------------

    def _initial_feet(self, com_position: np.ndarray, heading: float) -> list[_Foot]:
        left_axis = np.array([-math.sin(heading), math.cos(heading), 0.0])
        centre = np.array([com_position[0], com_position[1], self.config.ground_z])
        half = 0.5 * self.config.stance_width_m
        return [
            _Foot(centre + half * left_axis, heading),
            _Foot(centre - half * left_axis, heading),
        ]

    def _advance_double_support(
        self,
        time_s: float,
        com_position: np.ndarray,
        com_velocity: np.ndarray,
        zmp: np.ndarray,
        heading: float,
        body_com: ComState | None,
        whole_body_com: ComState | None,
    ) -> None:
        feet = self._require_feet()
        if self._phase == "standing":
            # the foot farthest from where the weight is headed lifts: the ZMP advanced by
            # the capture point's velocity term. Before a first step the CoM moves onto the
            # stance foot while the ZMP pushes off the other one (D24)
            height = max(float(com_position[2]) - self.config.ground_z, _LOWEST_PENDULUM_M)
            omega = math.sqrt(STANDARD_GRAVITY / height)
            headed = zmp + com_velocity[:2] / omega
            distances = [float(np.hypot(*(foot.position[:2] - headed))) for foot in feet]
            swing = int(np.argmax(distances))
            if self.config.landing_rule == "rhythm":
                # with the trunk's sway read (D17): the CoM moves onto the stance foot,
                # in a gait's initiation as after each heel strike (D30)
                sway = self._sway(com_velocity, heading)
                if abs(sway) >= self.config.sway_speed_mps:
                    swing = RIGHT if sway > 0.0 else LEFT
        else:
            swing = 1 - self._stance
            # the trunk times the steps; one re-sync at a time: a second same-foot
            # step in a row is no phase error but a sway biased by a turn
            if self._rhythm_active and self._zmp_quiet is False and not self._repeated_foot:
                swing = self._swing_by_sway(swing)
        stance = 1 - swing
        self._stance = stance
        state = (com_position, com_velocity, zmp, heading)
        _, normals, offsets = self._sole_halfplanes(stance)
        weight_moved = bool(
            contains_halfplanes(normals, offsets, zmp, margin=self.config.weight_margin_m)
        )
        if self._phase == "double_support" and self._rhythm_active and self._zmp_quiet is False:
            weight_moved = True  # the operator's rhythm, not the ZMP, times the lift-off
        if (
            self._phase == "double_support"
            and not weight_moved
            and self._transfer_rule(com_velocity)
            and not self._transferring()
        ):
            # the ZMP stopped nearer the new stance foot: the weight is on it
            # even when the sole does not quite cover it
            near = feet[stance].position[:2] - zmp
            far = feet[swing].position[:2] - zmp
            weight_moved = float(near @ near) < float(far @ far)
        if self._phase == "double_support":
            # walking: the back foot lifts once the weight is on the front foot,
            # unless the CoM can be captured over the front foot alone
            elapsed = time_s - self._double_support_start_s + _TIME_TOLERANCE_S
            if weight_moved and elapsed >= self._double_support_s:
                single = self._plan(*state, stance, both=False)
                if single.status == "captured":
                    if not self._close_stance(time_s, swing, stance, heading):
                        self._stand(time_s)
                else:
                    self._lift_off(time_s, swing, single, stance, heading)
                return
            both = self._plan(*state, stance, both=True)
            if elapsed >= self.config.double_support_max_s:
                if both.status == "captured":
                    self._stand(time_s)
                else:
                    self._lift_off(
                        time_s, swing, self._plan(*state, stance, both=False), stance, heading
                    )
            return
        # standing: step only when the hull of both soles cannot capture the CoM
        both = self._plan(*state, stance, both=True)
        if both.status != "captured" and body_com is not None:
            body = self._plan(
                body_com.position, body_com.velocity, body_com.zmp, heading, stance, both=True
            )
            if body.status == "captured":
                both = body
            elif whole_body_com is not None and (
                _folding(com_velocity, body_com.velocity)
                or _folded(com_position, body_com.position, whole_body_com.position)
            ):
                whole = self._plan(
                    whole_body_com.position, whole_body_com.velocity, whole_body_com.zmp,
                    heading, stance, both=True,
                )
                if whole.status == "captured":
                    both = whole
        if both.status == "captured":
            self._unbalanced_since_s = math.nan
            return
        if not math.isfinite(self._unbalanced_since_s):
            self._unbalanced_since_s = time_s
        waited = time_s - self._unbalanced_since_s + _TIME_TOLERANCE_S
        if waited < self.config.step_delay_s:
            return
        if weight_moved or waited >= self.config.step_delay_s + self.config.double_support_max_s:
            self._unbalanced_since_s = math.nan
            if time_s - self._standing_since_s > self.config.double_support_max_s:
                self._walking_landings = 0  # a new walk, not a walk's brief pause
            self._lift_off(time_s, swing, self._plan(*state, stance, both=False), stance, heading)

    def _stand(self, time_s: float) -> None:
        """Both feet stay down from ``time_s`` until the CoM needs a step."""
        self._phase = "standing"
        self._standing_since_s = time_s

    def _plan(
        self,
        com_position: np.ndarray,
        com_velocity: np.ndarray,
        zmp: np.ndarray,
        heading: float,
        stance: int,
        both: bool,
    ) -> StepPlan:
        plan = self.planner.plan(
            self._planner_input(com_position, com_velocity, zmp, heading, stance, both=both)
        )
        self._last_plan = plan
        return plan

    def _lift_off(
        self, time_s: float, swing: int, plan: StepPlan, stance: int, heading: float
    ) -> None:
        self._lift(time_s, swing, stance)
        self._landing = self._landing_point(plan, self._require_feet()[stance], swing, heading)
        self._landing_time_s = self._bounded_landing_time(time_s, plan)

    def _lift(self, time_s: float, swing: int, stance: int) -> None:
        """The foot ``swing`` leaves the ground: the swing phase starts at ``time_s``."""
        foot = self._require_feet()[swing]
        foot.in_contact = False
        foot.velocity = np.zeros(3)
        self._repeated_foot = self._phase == "double_support" and swing == self._landed_foot
        self._phase = "swing"
        self._swing = swing
        self._stance = stance
        self._lift_time_s = time_s
        self._zmp_checked = False
        self._lift_position = foot.position.copy()
        self._lift_yaw = foot.yaw

    def _close_stance(self, time_s: float, swing: int, stance: int, heading: float) -> bool:
        """Start the closing step of a walk that stops; whether it did.

        After ``closing_walk_steps`` walking landings in a row, the other
        foot, at least ``closing_stagger_m`` behind the stance foot (or ahead
        of it, after a walk backwards; along the stance foot's heading),
        lifts and is sent beside it (``stance_width_m`` to its side, across
        the waist heading), landing ``step_min_s`` later without waiting for
        a weight transfer (there is none). The plan said the CoM is captured
        over the stance sole, so the step only adds support; should the CoM
        move on, the next tick's plan retargets the swing like any other.
        """
        config = self.config
        if config.closing_stagger_m <= 0.0 or self._walking_landings < config.closing_walk_steps:
            return False
        feet = self._require_feet()
        planted, other = feet[stance], feet[swing]
        stagger = math.cos(planted.yaw) * (planted.position[0] - other.position[0]) + math.sin(
            planted.yaw
        ) * (planted.position[1] - other.position[1])
        if abs(stagger) < config.closing_stagger_m:
            return False
        side = 1.0 if swing == LEFT else -1.0
        left = np.array([-math.sin(heading), math.cos(heading), 0.0])
        landing = planted.position + side * config.stance_width_m * left
        landing[2] = config.ground_z
        self._lift(time_s, swing, stance)
        self._landing = self._clear_of_stance(landing, heading, planted, swing)
        self._landing_time_s = time_s + config.step_min_s
        self._closing = True
        return True

    def _advance_swing(
        self,
        time_s: float,
        com_position: np.ndarray,
        com_velocity: np.ndarray,
        zmp: np.ndarray,
        heading: float,
    ) -> bool:
        feet = self._require_feet()
        swing, stance = self._swing, self._stance
        half_tick = 0.5 * (time_s - self._time_s)
        rhythm_rule = self._rhythm_active and not self._closing
        transfer_rule = (
            not rhythm_rule and self._transfer_rule(com_velocity) and not self._closing
        )
        earliest = self._lift_time_s + self.config.step_min_s
        if rhythm_rule and not self._zmp_checked and time_s >= earliest - _TIME_TOLERANCE_S:
            # a ZMP already crossing feet when the swing may first land carries no event
            self._zmp_quiet, self._zmp_checked = not self._transferring(), True
        if rhythm_rule and self._zmp_quiet:
            # the ZMP rolled quietly over the stance sole: its transfer is the contact switch
            rhythm_rule, transfer_rule = False, True
        if rhythm_rule:
            # land at the operator's next heel strike, inside the bounds fixed at lift-off
            contact = self.rhythm.next_contact(earliest)
            self._landing_time_s = min(contact, self._lift_time_s + self.config.step_max_s)
            due = time_s >= self._landing_time_s - half_tick
        elif transfer_rule:
            # land as the weight starts to leave the support foot, or at the latest bound
            elapsed = time_s - self._lift_time_s + _TIME_TOLERANCE_S
            latest = self._lift_time_s + self.config.step_max_s
            due = (elapsed >= self.config.step_min_s and self._transferring()) or (
                time_s >= latest - half_tick
            )
        else:
            # a landing due before the next tick is not postponed by this tick's plan
            due = time_s >= self._landing_time_s - half_tick
        plan = self._plan(com_position, com_velocity, zmp, heading, stance, both=False)
        if plan.status != "captured":
            self._closing = False  # the CoM moves on: a step like any other
            self._landing = self._landing_point(plan, feet[stance], swing, heading)
            if not due and self.config.retime_swing and not rhythm_rule:
                landing_time = self._bounded_landing_time(time_s, plan)
                if plan.status == "fallback" or plan.steps_to_capture > 1:
                    # a fallback's duration is a guess, not a timing: it only hastens
                    landing_time = min(landing_time, self._landing_time_s)
                self._landing_time_s = landing_time
        foot = feet[swing]
        total = self._landing_time_s - self._lift_time_s
        progress = min(max((time_s - self._lift_time_s) / total, 0.0), 1.0)
        blend = progress * progress * (3.0 - 2.0 * progress)
        foot.yaw = wrap_angle(self._lift_yaw + wrap_angle(heading - self._lift_yaw) * blend)
        arrived = time_s >= self._landing_time_s - _TIME_TOLERANCE_S
        if due or (arrived and not transfer_rule):
            swing_s = max(time_s - self._lift_time_s, total)
            if transfer_rule:
                moved = self._onto_transfer_line(self._landing, zmp)
                self._landing = self._clear_of_stance(moved, heading, feet[stance], swing)
            foot.position = self._landing.copy()
            foot.velocity = np.zeros(3)
            foot.yaw = wrap_angle(heading)
            foot.in_contact = True
            self._steps += 1
            walking = transfer_rule or rhythm_rule
            self._walking_landings = self._walking_landings + 1 if walking else 0
            self._closing = False
            self._phase = "double_support"
            self._stance = swing
            self._landed_foot = swing
            self._landing_sway_mps = self._sway(com_velocity, heading)
            self._swing = -1
            self._double_support_start_s = time_s
            fraction = self.config.double_support_fraction
            self._double_support_s = min(
                max(swing_s * fraction / (1.0 - fraction), self.config.double_support_min_s),
                self.config.double_support_max_s,
            )
            self._landing_time_s = math.nan
            return True
        target = self._landing.copy()
        if transfer_rule:
            # the sole waits just above its landing point for the weight to move
            target[2] += self.config.hover_height_m
        if arrived:
            foot.position, foot.velocity = target, np.zeros(3)
            return False
        middle_time = self._lift_time_s + 0.5 * total
        if time_s <= middle_time + _TIME_TOLERANCE_S:
            waypoint, waypoint_velocity = self._waypoint(feet[stance], swing, total)
            foot.position, foot.velocity = hermite(
                self._time_s, foot.position, foot.velocity,
                middle_time, waypoint, waypoint_velocity, time_s,
            )
        else:
            foot.position, foot.velocity = hermite(
                self._time_s, foot.position, foot.velocity,
                self._landing_time_s, target, np.zeros(3), time_s,
            )
        if foot.position[2] < self.config.ground_z:
            # a landing moved in flight can bend the re-interpolated cubic below
            # the ground: the sole skims the ground instead of entering it
            foot.position[2] = self.config.ground_z
            foot.velocity[2] = max(float(foot.velocity[2]), 0.0)
        return False

    # -- helpers --------------------------------------------------------------

    def _waypoint(self, stance: _Foot, swing: int, total: float) -> tuple[np.ndarray, np.ndarray]:
        side = 1.0 if swing == LEFT else -1.0
        forward = np.array([math.cos(stance.yaw), math.sin(stance.yaw), 0.0])
        left = np.array([-forward[1], forward[0], 0.0])
        middle = 0.5 * (self._lift_position + self._landing) - stance.position
        along = float(middle @ forward)
        lateral = side * max(side * float(middle @ left), self.config.swing_lateral_m)
        point = stance.position + along * forward + lateral * left
        point[2] = self.config.ground_z + self.config.swing_height_m
        velocity = (self._landing - self._lift_position) / total
        velocity[2] = 0.0
        return point, velocity

    def _landing_point(
        self, plan: StepPlan, stance: _Foot, swing: int, heading: float
    ) -> np.ndarray:
        landing = np.asarray(plan.landing, dtype=float)
        if landing.shape != (3,) or not np.all(np.isfinite(landing[:2])):
            return self._landing.copy()
        point = np.array([landing[0], landing[1], self.config.ground_z])
        return self._clear_of_stance(point, heading, stance, swing)

    def _clear_of_stance(
        self, landing: np.ndarray, yaw: float, stance: _Foot, swing: int
    ) -> np.ndarray:
        """``landing`` moved sideways until a sole there (turned to ``yaw``) clears the stance sole.

        A sole that would overlap the stance sole moves along the stance
        foot's lateral axis, away from it (toward the side it already lies
        on; the swing side when centred), by the least distance (to 1 mm,
        by bisection) that leaves ``sole_clearance_m`` between them.
        """
        length, width = self.config.sole_length_m, self.config.sole_width_m
        gap = self.config.sole_clearance_m
        apart = math.hypot(landing[0] - stance.position[0], landing[1] - stance.position[1])
        if apart > math.hypot(length, width) + gap:  # beyond both soles' circumcircles
            return landing
        if separated_on_stance_axes(landing, yaw, stance.position, stance.yaw, length, width, gap):
            return landing  # the usual landing beside the stance foot, without the arrays
        stance_sole = sole_polygon(stance.position[:2], stance.yaw, length, width)

        def overlaps(point: np.ndarray) -> bool:
            return polygons_overlap(sole_polygon(point[:2], yaw, length, width), stance_sole, gap)

        if not overlaps(landing):
            return landing
        left = np.array([-math.sin(stance.yaw), math.cos(stance.yaw), 0.0])
        lateral = float((landing - stance.position) @ left)
        side = math.copysign(1.0, lateral) if lateral != 0.0 else (1.0 if swing == LEFT else -1.0)
        low, high = 0.0, length + width + gap
        while high - low > 1e-3:
            middle = 0.5 * (low + high)
            if overlaps(landing + side * middle * left):
                low = middle
            else:
                high = middle
        return landing + side * high * left

    def _bounded_landing_time(self, time_s: float, plan: StepPlan) -> float:
        duration = plan.duration_s
        if not math.isfinite(duration):
            return float(self._landing_time_s) if math.isfinite(self._landing_time_s) else (
                self._lift_time_s + self.config.step_max_s
            )
        earliest = self._lift_time_s + self.config.step_min_s
        latest = self._lift_time_s + self.config.step_max_s
        return min(max(time_s + duration, earliest), latest)

    def _planner_input(
        self,
        com_position: np.ndarray,
        com_velocity: np.ndarray,
        zmp: np.ndarray,
        heading: float,
        stance: int,
        both: bool,
    ) -> PlannerInput:
        feet = self._require_feet()
        polygon = self._hull((0, 1)) if both else self._sole(stance)
        trunk_timed = self._rhythm_active and self._zmp_quiet is False
        ahead = math.nan
        # a swing lands by its bounded landing time; a step not lifted yet takes the shortest swing
        left = self.config.step_min_s
        if self._phase == "swing" and math.isfinite(self._landing_time_s):
            left = max(self._landing_time_s - self._now_s, 0.0)
            if trunk_timed:
                ahead = left
        return PlannerInput(
            com_position=com_position,
            com_velocity=com_velocity,
            zmp=zmp,
            support_polygon=polygon,
            support_centre=feet[stance].position.copy(),
            heading=float(heading),
            swing_side=1 if stance == RIGHT else -1,
            support_yaw=float(feet[stance].yaw),
            # a steady gait's landing, planned for its touchdown, only where the trunk
            # (not the ZMP) times the steps
            step_period_s=self.rhythm.period_s if trunk_timed else math.nan,
            time_to_contact_s=ahead,
            swing_time_left_s=left,
        )

    def _sole(self, index: int) -> np.ndarray:
        return self._sole_halfplanes(index)[0]

    def _sole_halfplanes(self, index: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The sole of a foot and its half-planes, rebuilt only when the foot moved.

        A sole pushing off (heel up, ``GaitConfig.push_off_rad``) bears weight
        on its ball only: its front, from ``BALL_AHEAD_SHARE`` of its length
        ahead of the centre to the toe.
        """
        foot = self._require_feet()[index]
        on_ball = self._rolls[index] > 0.0
        key = (float(foot.position[0]), float(foot.position[1]), float(foot.yaw), float(on_ball))
        cached = self._sole_cache.get(index)
        if cached is not None and cached[0] == key:
            return cached[1]
        length, centre = self.config.sole_length_m, foot.position[:2]
        if on_ball:
            share = 0.5 - BALL_AHEAD_SHARE
            ahead = (BALL_AHEAD_SHARE + 0.5 * share) * length
            centre = centre + ahead * np.array([math.cos(foot.yaw), math.sin(foot.yaw)])
            length = share * length
        polygon = sole_polygon(centre, foot.yaw, length, self.config.sole_width_m)
        normals, offsets = halfplanes(polygon)
        for array in (polygon, normals, offsets):
            array.setflags(write=False)  # shared by the states of every tick it lasts
        self._sole_cache[index] = (key, (polygon, normals, offsets))
        return polygon, normals, offsets

    def _hull(self, indices: tuple[int, ...]) -> np.ndarray:
        if not indices:
            return np.zeros((0, 2))
        if len(indices) == 1:
            return self._sole(indices[0])
        feet = self._require_feet()
        key = tuple(
            (
                float(feet[i].position[0]), float(feet[i].position[1]), float(feet[i].yaw),
                float(self._rolls[i] > 0.0),
            )
            for i in indices
        )
        if self._hull_cache is not None and self._hull_cache[0] == key:
            return self._hull_cache[1]
        hull = convex_hull(np.vstack([self._sole(index) for index in indices]))
        hull.setflags(write=False)
        self._hull_cache = (key, hull)
        return hull

    def _require_feet(self) -> list[_Foot]:
        if self._feet is None:
            raise RuntimeError("the gait has no feet before its first update")
        return self._feet

    def _push_off(self, time_s: float) -> tuple[float, float]:
        """Each sole's heel rise at ``time_s``, in rad (``GaitConfig.push_off_rad``).

        The trailing foot of a walking double support (the one that did not
        just land) rises linearly over the double support's planned length;
        a heel no longer pushing off comes down at ``push_off_rad`` per
        ``push_off_release_s``.
        """
        config = self.config
        commands = [0.0, 0.0]
        if (
            config.push_off_rad > 0.0
            and self._phase == "double_support"
            and self._walking_landings > 0
            and self._landed_foot in (LEFT, RIGHT)
        ):
            elapsed = time_s - self._double_support_start_s
            share = min(max(elapsed / max(self._double_support_s, _TIME_TOLERANCE_S), 0.0), 1.0)
            commands[1 - self._landed_foot] = config.push_off_rad * share
        step = math.inf
        if math.isfinite(self._roll_time_s) and config.push_off_release_s > 0.0:
            step = config.push_off_rad * (time_s - self._roll_time_s) / config.push_off_release_s
        self._roll_time_s = time_s
        for index in (0, 1):
            previous = self._rolls[index]
            command = commands[index]
            self._rolls[index] = command if command >= previous else max(command, previous - step)
        return self._rolls[0], self._rolls[1]

    def _state(self, time_s: float, landed: bool) -> GaitState:
        feet = self._require_feet()
        in_contact = tuple(index for index in (0, 1) if feet[index].in_contact)
        rolls = self._push_off(time_s)
        return GaitState(
            time_s=time_s,
            phase=self._phase,
            feet=(feet[0].state(rolls[0]), feet[1].state(rolls[1])),
            foot_velocities=np.vstack([feet[0].velocity, feet[1].velocity]),
            support_polygon=self._hull(in_contact),
            plan=self._last_plan,
            swing_foot=self._swing if self._phase == "swing" else -1,
            stance_foot=self._stance,
            landing_time_s=self._landing_time_s if self._phase == "swing" else math.nan,
            steps=self._steps,
            landed=landed,
        )


def separated_on_stance_axes(
    point: np.ndarray,
    yaw: float,
    stance_position: np.ndarray,
    stance_yaw: float,
    length: float,
    width: float,
    gap: float,
) -> bool:
    """Whether a sole at ``point`` (turned to ``yaw``) clears the stance sole by more than ``gap``.

    The separating-axis test of ``footfall.solver.polygons.polygons_overlap``
    restricted to the stance sole's own two axes, in plain floats: along an
    axis at an angle δ to its own, a sole of ``length`` x ``width`` reaches
    L/2 |cos δ| + W/2 |sin δ| from its centre. ``True`` means the soles are
    apart (the full test would say so too); ``False`` leaves the answer to it
    (the other sole's axes may still separate them). Every swing tick asks
    this of its landing point, where the polygon test costs far more.

    Args:
        point: ``(>=2,)`` centre of the landing sole, horizontal world frame, in m.
        yaw: Heading of the landing sole, in rad.
        stance_position: ``(>=2,)`` centre of the stance sole, in m.
        stance_yaw: Heading of the stance sole, in rad.
        length: Sole length, in m.
        width: Sole width, in m.
        gap: Clearance required between them, in m.
    """
    cos_yaw, sin_yaw = math.cos(stance_yaw), math.sin(stance_yaw)
    dx = float(point[0]) - float(stance_position[0])
    dy = float(point[1]) - float(stance_position[1])
    along = cos_yaw * dx + sin_yaw * dy
    lateral = cos_yaw * dy - sin_yaw * dx
    turn = yaw - stance_yaw
    cos_turn, sin_turn = abs(math.cos(turn)), abs(math.sin(turn))
    half_length, half_width = 0.5 * length, 0.5 * width
    along_reach = half_length + half_length * cos_turn + half_width * sin_turn
    lateral_reach = half_width + half_length * sin_turn + half_width * cos_turn
    return abs(along) > along_reach + gap or abs(lateral) > lateral_reach + gap


def _folded(waist: np.ndarray, body: np.ndarray, whole_body: np.ndarray) -> bool:
    """Whether the body is folded at the hips: waist and upper body on opposite sides.

    Horizontally, the waist and the upper body's CoM lie on opposite sides of
    the whole body's CoM (the pelvis back, the trunk forward, as in a deep bend
    or a scoop held still); a lean or a walk start has them on the same side.
    """
    return float(
        (waist[0] - whole_body[0]) * (body[0] - whole_body[0])
        + (waist[1] - whole_body[1]) * (body[1] - whole_body[1])
    ) < 0.0


def _lateral(velocity: np.ndarray, heading: float) -> float:
    """The leftward component of a horizontal ``velocity`` in the ``heading`` frame, in m/s."""
    return -math.sin(heading) * float(velocity[0]) + math.cos(heading) * float(velocity[1])


def _folding(waist_velocity: np.ndarray, body_velocity: np.ndarray) -> bool:
    """Whether the waist and the upper body move apart: horizontal velocities opposed."""
    return float(waist_velocity[0] * body_velocity[0] + waist_velocity[1] * body_velocity[1]) < 0.0


def _com_state(name: str, state: ComState | None) -> ComState | None:
    """``state`` with its arrays checked (shapes, finite values), or ``None``."""
    if state is None:
        return None
    return ComState(
        _vector(f"{name}.position", state.position, 3),
        _vector(f"{name}.velocity", state.velocity, 3),
        _vector(f"{name}.zmp", state.zmp, 2),
    )


def _vector(name: str, value: np.ndarray, size: int) -> np.ndarray:
    array = np.asarray(value, dtype=float)
    if array.shape != (size,):
        raise ValueError(f"{name}: expected shape ({size},), got {array.shape}")
    values = array.tolist()
    if not all(map(math.isfinite, values)):  # plain floats: cheaper than np.isfinite here
        raise ValueError(f"{name}: expected finite values, got {values}")
    return array
