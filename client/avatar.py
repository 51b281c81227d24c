"""One operator's avatar, one tick end to end (SPEC §11).

    TrackingFrame -> CoM estimation -> step planner -> gait -> body IK -> AvatarState

:class:`Avatar` owns one instance of each stage, built once, and runs them
in that order on every tracking frame. It is causal: a tick uses only the
frames seen so far. ``footfall client`` publishes its states, ``footfall
reconstruct`` and ``footfall eval`` run it over recordings.

Frames and units: world frame, SI units, z up; quaternions ``(w, x, y, z)``.
The planner's CoM is the tracked waist (pelvis), as in the paper; the
avatar's upper-body CoM (from its segment masses, one tick old) may in
addition keep a standing avatar from stepping (``AvatarConfig.standing_com``).
"""

from __future__ import annotations

import math
import time
import uuid
from dataclasses import dataclass, field, replace

import numpy as np

from footfall.client.body import Body, BodyConfig, BodyPose, BodyTargets
from footfall.client.estimation import ComEstimator, HeadingConfig, HeadingEstimator
from footfall.client.gait import ComState, Gait, GaitConfig, GaitState, StepPlanner
from footfall.client.options import LANDING_RULES, STANDING_COMS
from footfall.client.profile import BodyProfile, TrackerOffsets, joint_positions
from footfall.client.tracking import HEAD, LEFT_HAND, PELVIS, RIGHT_HAND, TrackingFrame
from footfall.solver.planner import Planner, PlannerConfig
from footfall.solver.procedural import ProceduralConfig, ProceduralPlanner
from footfall.solver.step_plan import PlannerInput, StepPlan
from footfall.solver.zmp import measured_zmp
from footfall.state import FOOT_NAMES, METHODS, AvatarState, Skeleton, StepPlanState

IDENTITY = np.array([1.0, 0.0, 0.0, 0.0])
HEADING_CONFIG = HeadingConfig()
"""The waist heading's filter; the gait takes its time constant off the sway (D29)."""
LATERAL_INNER_M = 0.12
"""Inner lateral edge of the reachable areas for a 1.75 m body, in m (scaled with height).

Wider than the planner's default (0.04 m): the measured ZMP of a walking
pendulum sways about 0.07 m to each side of the CoM path (the CoM sways ~2 cm,
and its lateral acceleration adds the rest, r = c - c̈/λ), and the planner puts
r_f on the inner edge of the smallest area, so soles set 0.04 m apart leave it
outside for most of the single support. 0.12 m between sole centres is a human
step width. The sweep that chose it: docs/experiments.md, ``LATERAL_INNER_M``."""
FORWARD_REACH_RATIO = 1.24
"""Forward (and backward) reach of the largest reachable area, in leg lengths.

The planner's default is one leg length; a fast walker's steps are longer,
and the trailing foot on its ball and the leading one on its heel lengthen
the reach of two straight legs. ``AREA_LEVELS`` keeps the growth per level
(0.055 m for a 1.75 m body) as with 16 levels over one leg, so a step that
fits one leg lands as before. The sweep that chose it: docs/experiments.md,
"areas that reach a fast walker's step"."""
AREA_LEVELS = 20
"""Number of reachable areas with ``FORWARD_REACH_RATIO`` (16 over one leg length)."""
TRANSFER_STEP_ALPHA_MIN = 0.85
"""Smallest α of a step plan while the gait lands on the ZMP's transfer (``PlannerConfig``).

With that landing rule the swing lands as the measured ZMP starts to leave
the support foot, so the plan's t_c no longer times anything, but the SPEC's
α search still picks the α whose t_c is nearest the 0.5 s target: often the
smallest admitted α, whose r_f overshoots the capture point by (1/α - 1)
(CP - r_i). The plan's ZMP then moves to r_f with time constant
τ = (1-α)/(α ω); for it to arrive (3 τ, 95 %) within the gait's double support
T_ds ≈ 0.15 s (``GaitConfig.double_support_fraction`` of a 0.75 s step) at
ω ≈ 3.3 /s, α ≥ 1 / (1 + ω T_ds / 3) ≈ 0.86. With the ``plan`` landing rule
t_c times the step and the full range stays. Measurements: docs/experiments.md,
``PlannerConfig.step_alpha_min``."""
_MIN_TIME_STEP_S = 1e-6

BODY_FIELDS: tuple[str, ...] = (
    "height_m", "mass_kg", "torso_length_m", "arm_length_m", "shoulder_width_m", "offsets",
)
"""The fields ``AvatarConfig`` shares with ``footfall.client.profile.BodyProfile``."""


@dataclass(frozen=True)
class AvatarConfig:
    """Who the avatar is and how it balances.

    Attributes:
        user: User name (unique in a scene).
        method: Balance method, one of ``footfall.state.METHODS``.
        height_m: User height, in m (scales the body, soles and reach).
        mass_kg: User mass, in kg.
        torso_length_m: Measured distance from the waist tracker to the head
            tracker of the upright operator, in m, that the body's trunk and
            neck are fitted to (``footfall.client.calibration.measure_body``); ``None``
            keeps the anthropometric table's proportions for ``height_m``.
        arm_length_m: Measured shoulder to wrist distance of the straight arm, m;
            ``None`` keeps the table's.
        shoulder_width_m: Measured distance between the shoulder joints, m;
            ``None`` keeps the table's.
        offsets: Where the trackers sit on their segments
            (``footfall.client.profile.TrackerOffsets``): every frame's trackers are
            turned into the joints under them before anything else uses them.
        colour: RGB in [0, 1] for the viewer; ``None`` for the body's default.
        rate_hz: Tick rate of the tracking frames, in Hz (the CoM filter's rate).
        ground_z: Height of the flat ground, in m.
        landing_rule: When a walking swing lands (``footfall.client.gait.LANDING_RULES``):
            ``"rhythm"`` at the operator's heel strike read from the waist's
            bob where the ZMP cannot tell, ``"transfer"`` when the measured
            ZMP starts to move to the other foot, ``"plan"`` at the planner's
            t_c (SPEC §5).
        standing_com: What must be capturable over both soles for a standing
            avatar to stay standing (one of ``STANDING_COMS``):
            ``"upper-body"`` either the tracked waist or the CoM of the
            avatar's upper body (pelvis, trunk, head and arms of its pose,
            which follows the head and hand trackers: a bend of the trunk
            moves the pelvis 0.1-0.5 m while the body's CoM stays over the
            feet, and the operator does not step), ``"waist"`` the waist
            alone (the paper). Steps themselves are always planned from the
            waist. The legs are left out because they stand on the avatar's
            own feet: before the first step of a walk they hold the
            whole-body CoM back and delay the step. Only while the body
            folds at the hips (the waist and the upper-body CoM moving
            horizontally in opposite directions: a bend or a scoop sends
            the pelvis back as the trunk goes forward, a walk start or a
            lean moves them together) does the whole-body CoM, legs on the
            avatar's soles, also keep it standing: there neither the waist
            nor the upper body alone stays over the feet (measurements:
            docs/experiments.md, ``AvatarConfig.standing_com``).
    """

    user: str = "operator"
    method: str = "cps"
    height_m: float = 1.75
    mass_kg: float = 70.0
    torso_length_m: float | None = None
    arm_length_m: float | None = None
    shoulder_width_m: float | None = None
    offsets: TrackerOffsets = field(default_factory=TrackerOffsets)
    colour: tuple[float, float, float] | None = None
    rate_hz: float = 100.0
    ground_z: float = 0.0
    landing_rule: str = "rhythm"
    standing_com: str = "upper-body"

    def __post_init__(self) -> None:
        if self.standing_com not in STANDING_COMS:
            raise ValueError(
                f"standing_com: expected one of {', '.join(STANDING_COMS)}, "
                f"got {self.standing_com!r}"
            )
        if self.landing_rule not in LANDING_RULES:
            raise ValueError(
                f"landing_rule: expected one of {', '.join(LANDING_RULES)}, "
                f"got {self.landing_rule!r}"
            )
        if not self.user:
            raise ValueError("user: expected a non-empty name, got ''")
        if self.method not in METHODS:
            raise ValueError(f"method: expected one of {', '.join(METHODS)}, got {self.method!r}")
        for name in ("height_m", "mass_kg", "rate_hz"):
            value = getattr(self, name)
            if not math.isfinite(value) or value <= 0.0:
                raise ValueError(f"{name}: expected a finite value > 0, got {value}")
        if not 0.5 < self.height_m < 2.5:
            raise ValueError(
                f"height_m: expected a human height in (0.5, 2.5) m, got {self.height_m}"
            )
        if self.torso_length_m is not None and not (
            math.isfinite(self.torso_length_m) and self.torso_length_m > 0.0
        ):
            raise ValueError(
                f"torso_length_m: expected a finite length > 0 m or None, got {self.torso_length_m}"
            )
        if self.colour is not None and (
            len(self.colour) != 3 or not all(0.0 <= c <= 1.0 for c in self.colour)
        ):
            raise ValueError(f"colour: expected three values in [0, 1], got {self.colour}")
        if not math.isfinite(self.ground_z):
            raise ValueError(f"ground_z: expected a finite height in m, got {self.ground_z}")
        self.profile  # noqa: B018 - checks the sizes and offsets (raises ValueError)

    @property
    def profile(self) -> BodyProfile:
        """The body this configuration builds (sizes, mass, tracker offsets)."""
        return BodyProfile(**{name: getattr(self, name) for name in BODY_FIELDS})

    def with_profile(self, profile: BodyProfile) -> AvatarConfig:
        """A copy with the body of ``profile`` (sizes, mass, tracker offsets)."""
        return replace(self, **{name: getattr(profile, name) for name in BODY_FIELDS})


@dataclass(frozen=True)
class TickTiming:
    """Wall-clock duration of the stages of the last tick, in s."""

    estimation_s: float = 0.0
    planning_s: float = 0.0
    body_s: float = 0.0
    total_s: float = 0.0


class _TimedPlanner:
    """Wraps the planner to measure the share of the gait's time spent planning."""

    def __init__(self, planner: StepPlanner) -> None:
        self.planner = planner
        self.elapsed_s = 0.0

    def plan(self, planner_input: PlannerInput) -> StepPlan:
        """The wrapped planner's plan, timed."""
        start = time.perf_counter()
        try:
            return self.planner.plan(planner_input)
        finally:
            self.elapsed_s += time.perf_counter() - start


class Avatar:
    """One operator's avatar: feed it tracking frames, get avatar states.

    Args:
        config: The avatar's identity, body and method.

    Attributes:
        session_id: Random id of this avatar's run (hex).
        planner_config: The planner configuration built from ``config``.
        gait_config: The gait configuration built from ``config``.
        last_gait: Gait output of the last tick (``None`` before the first).
        last_pose: Body pose of the last tick (``None`` before the first).
        last_timing: Stage durations of the last tick.
    """

    def __init__(self, config: AvatarConfig | None = None) -> None:
        self.config = config or AvatarConfig()
        self.session_id = uuid.uuid4().hex
        procedural = self.config.method == "procedural"
        # the procedural baseline keeps the soles of the planner's configuration, and its
        # swings land at their planned time: VR toolkits know no weight transfer
        landing_rule = "plan" if procedural else self.config.landing_rule
        self.planner_config = PlannerConfig.for_body(
            self.config.height_m,
            method="capture-point" if procedural else self.config.method,
            lateral_inner_m=LATERAL_INNER_M * self.config.height_m / 1.75,
            levels=AREA_LEVELS,
            forward_reach_ratio=FORWARD_REACH_RATIO,
            # a steady-gait landing keeps the planner's own (the SPEC's) inner edge
            walking_lateral_inner_m=PlannerConfig().lateral_inner_m * self.config.height_m / 1.75,
            **(
                {"step_alpha_min": TRANSFER_STEP_ALPHA_MIN, "alpha_choice": "capture"}
                if landing_rule in ("transfer", "rhythm")  # a gait, not t_c, times the landing
                else {}
            ),
        )
        body_config = BodyConfig(
            height_m=self.config.height_m,
            mass_kg=self.config.mass_kg,
            torso_length_m=self.config.torso_length_m,
            arm_length_m=self.config.arm_length_m,
            shoulder_width_m=self.config.shoulder_width_m,
        )
        if self.config.colour is not None:
            body_config = replace(body_config, colour=self.config.colour)
        self.body = Body(body_config)
        self.gait_config = GaitConfig.for_body(
            self.config.height_m,
            sole_length_m=self.planner_config.sole_length_m,
            sole_width_m=self.planner_config.sole_width_m,
            ground_z=self.config.ground_z,
            landing_rule=landing_rule,
            retime_swing=not procedural,
            heading_lag_s=HEADING_CONFIG.time_constant_s,
        )
        planner: StepPlanner = (
            ProceduralPlanner(
                ProceduralConfig.for_body(
                    self.config.height_m, foot_offset_m=0.5 * self.gait_config.stance_width_m
                )
            )
            if procedural
            else Planner(self.planner_config)
        )
        self._planner = _TimedPlanner(planner)
        self.gait = Gait(self.gait_config, self._planner)
        self.estimator = ComEstimator(rate_hz=self.config.rate_hz)
        self.body_com_estimator = ComEstimator(rate_hz=self.config.rate_hz)
        """Filters the avatar's upper-body CoM like the waist (``standing_com``)."""
        self._body_com: ComState | None = None
        self.whole_body_com_estimator = ComEstimator(rate_hz=self.config.rate_hz)
        """Filters the avatar's whole-body CoM (legs on its soles) for a folding body."""
        self._whole_body_com: ComState | None = None
        self.heading_estimator = HeadingEstimator(HEADING_CONFIG)
        self._offsets = self.config.offsets.any
        self._sequence = 0
        self._last_time_s = -math.inf
        self._last_waist: np.ndarray | None = None
        self._last_heading = 0.0
        self._inside_ticks = 0
        self._fallback_ticks = 0
        self._two_step_ticks = 0
        self.last_gait: GaitState | None = None
        self.last_pose: BodyPose | None = None
        self.last_timing = TickTiming()

    @property
    def skeleton(self) -> Skeleton:
        """The avatar's skeleton (static, sent on join)."""
        return self.body.skeleton

    def step(self, frame: TrackingFrame, sample_time_s: float = 0.0) -> AvatarState:
        """Run one tick on a tracking frame.

        A frame whose waist is not tracked reuses the last tracked waist; a
        timestamp that does not increase is moved just after the previous one
        (sources flag both). Never raises inside a run once a waist was seen.

        Args:
            frame: The tracking sample of this tick.
            sample_time_s: Wall-clock time when it reached the client, in s
                (0: unknown); carried in the state for latency figures.

        Returns:
            The avatar state of this tick (``send_time_s`` = wall clock now).

        Raises:
            ValueError: the very first frames carry no waist position.
        """
        start = time.perf_counter()
        if self._offsets:
            frame = replace(
                frame,
                positions=joint_positions(frame.positions, frame.orientations, self.config.offsets),
            )
        waist = np.asarray(frame.positions[PELVIS], dtype=float)
        if not np.all(np.isfinite(waist)):
            if self._last_waist is None:
                raise ValueError("frame: expected a tracked pelvis (waist) position, got NaN")
            waist = self._last_waist
        self._last_waist = waist
        time_s = max(float(frame.time_s), self._last_time_s + _MIN_TIME_STEP_S)
        self._last_time_s = time_s

        estimate = self.estimator.update(time_s, waist)
        com_position = np.asarray(estimate.position, dtype=float)
        com_velocity = np.asarray(estimate.velocity, dtype=float)
        zmp = measured_zmp(com_position, np.asarray(estimate.acceleration), self.config.ground_z)
        if not np.all(np.isfinite(zmp)):
            zmp = com_position[:2].copy()  # no pushing contact force: static ZMP
        heading = self._heading(frame, time_s, com_velocity)
        estimated = time.perf_counter()

        self._planner.elapsed_s = 0.0
        gait = self.gait.update(
            time_s, com_position, com_velocity, zmp, heading, self._body_com, self._whole_body_com
        )
        planned = time.perf_counter()

        pose = self.body.solve(self._targets(frame, waist, gait))
        solved = time.perf_counter()
        if self.config.standing_com == "upper-body":
            ground_z = self.config.ground_z
            self._body_com = self._filtered_com_state(
                self.body_com_estimator, time_s, pose.com_upper_body, ground_z
            )
            self._whole_body_com = self._filtered_com_state(
                self.whole_body_com_estimator, time_s, pose.com, ground_z
            )

        self.last_gait, self.last_pose = gait, pose
        state = self._state(frame, time_s, waist, zmp, gait, pose, sample_time_s)
        self.last_timing = TickTiming(
            estimation_s=estimated - start,
            planning_s=self._planner.elapsed_s,
            body_s=solved - planned,
            total_s=time.perf_counter() - start,
        )
        return state

    # -- helpers --------------------------------------------------------------

    @staticmethod
    def _filtered_com_state(
        estimator: ComEstimator, time_s: float, position: np.ndarray, ground_z: float
    ) -> ComState | None:
        """A CoM of this tick's pose, filtered like the waist, for the next tick's gait."""
        estimate = estimator.update(time_s, position)
        position, velocity = estimate.position, estimate.velocity
        if not all(map(math.isfinite, (*position.tolist(), *velocity.tolist()))):
            return None
        zmp = measured_zmp(position, estimate.acceleration, ground_z)
        if not all(map(math.isfinite, zmp.tolist())):
            zmp = position[:2].copy()  # no pushing contact force: static ZMP
        return ComState(position, velocity, zmp)

    def _heading(self, frame: TrackingFrame, time_s: float, com_velocity: np.ndarray) -> float:
        heading = float(
            self.heading_estimator.update(
                time_s, frame.positions, frame.orientations, velocity=com_velocity
            )
        )
        if math.isfinite(heading):
            self._last_heading = heading
        return self._last_heading

    def _targets(self, frame: TrackingFrame, waist: np.ndarray, gait: GaitState) -> BodyTargets:
        return BodyTargets(
            waist_position=waist,
            waist_orientation=_quaternion_or_nan(frame.orientations[PELVIS]),
            head_position=_position_or_nan(frame.positions[HEAD]),
            head_orientation=_quaternion_or_nan(frame.orientations[HEAD]),
            left_hand_position=_position_or_nan(frame.positions[LEFT_HAND]),
            left_hand_orientation=_quaternion_or_nan(frame.orientations[LEFT_HAND]),
            right_hand_position=_position_or_nan(frame.positions[RIGHT_HAND]),
            right_hand_orientation=_quaternion_or_nan(frame.orientations[RIGHT_HAND]),
            left_foot=gait.feet[0],
            right_foot=gait.feet[1],
        )

    def _state(
        self,
        frame: TrackingFrame,
        time_s: float,
        waist: np.ndarray,
        zmp: np.ndarray,
        gait: GaitState,
        pose: BodyPose,
        sample_time_s: float,
    ) -> AvatarState:
        plan = gait.plan
        if plan is None:
            plan_state = StepPlanState()
        else:
            swing = gait.swing_foot if gait.swing_foot >= 0 else -1
            if swing < 0 and plan.status != "captured":
                swing = 1 - gait.stance_foot
            plan_state = StepPlanState(
                status=plan.status,
                swing_foot=FOOT_NAMES[swing] if swing >= 0 and plan.status != "captured" else "",
                landing=np.asarray(plan.landing, dtype=float).copy(),
                duration_s=float(plan.duration_s),
                alpha=float(plan.alpha),
                omega_i=float(plan.omega_i),
                region_index=int(plan.region_index),
            )
            if plan.status == "fallback":
                self._fallback_ticks += 1
            elif plan.steps_to_capture > 1:
                self._two_step_ticks += 1
        orientation = np.asarray(frame.orientations[PELVIS], dtype=float)
        if not np.all(np.isfinite(orientation)):
            half = 0.5 * self._last_heading
            orientation = np.array([math.cos(half), 0.0, 0.0, math.sin(half)])
        polygon = gait.support_polygon
        if len(polygon) >= 3 and _inside(polygon, zmp):
            self._inside_ticks += 1
        ticks = self._sequence + 1
        state = AvatarState(
            user=self.config.user,
            session_id=self.session_id,
            sequence=self._sequence,
            tracking_time_s=time_s,
            send_time_s=time.time(),
            sample_time_s=sample_time_s,
            method=self.config.method,
            root_position=waist.copy(),
            root_orientation=orientation,
            joint_angles=np.asarray(pose.joint_angles, dtype=float),
            segment_positions=np.asarray(pose.segment_positions, dtype=float),
            segment_orientations=np.asarray(pose.segment_orientations, dtype=float),
            feet=gait.feet,
            com_tracked=waist.copy(),
            com_body=np.asarray(pose.com, dtype=float),
            zmp=np.array([zmp[0], zmp[1], self.config.ground_z]),
            support_polygon=polygon,
            plan=plan_state,
            metrics={
                "steps": float(gait.steps),
                "contact_stability": self._inside_ticks / ticks,
                "infeasible_fraction": self._fallback_ticks / ticks,
                "two_step_fraction": self._two_step_ticks / ticks,
                "upper_body_error_max_m": float(pose.upper_body_error_max_m),
            },
        )
        self._sequence += 1
        return state


def _inside(polygon: np.ndarray, point: np.ndarray) -> bool:
    """Whether ``point`` (2,) is strictly left of every edge of the CCW ``polygon`` (K, 2).

    Plain floats: one polygon of at most eight vertices per tick, where numpy's
    per-call overhead exceeds the arithmetic.
    """
    x, y = point.tolist()
    vertices = polygon.tolist()
    previous_x, previous_y = vertices[-1]
    for vertex_x, vertex_y in vertices:
        # edge from the previous vertex to this one; the point must be on its left
        cross = (vertex_x - previous_x) * (y - previous_y) - (vertex_y - previous_y) * (
            x - previous_x
        )
        if not cross > 0.0:
            return False
        previous_x, previous_y = vertex_x, vertex_y
    return True


def _position_or_nan(value: np.ndarray) -> np.ndarray:
    array = np.asarray(value, dtype=float)
    return array if math.isfinite(float(array.sum())) else np.full(3, np.nan)


def _quaternion_or_nan(value: np.ndarray) -> np.ndarray:
    array = np.asarray(value, dtype=float)
    norm2 = float(array @ array)
    return array if math.isfinite(norm2) and 0.25 < norm2 < 2.25 else np.full(4, np.nan)
