"""Metrics of a reconstructed run (SPEC §7): balance, steps, feet, and truth comparison.

Pure numpy on a :class:`Trace` (the per-tick arrays of one run). Contact
stability uses the fixed reference estimator of ``footfall.evaluation.reference`` (the
yardstick shared by every method), never the controller's own filter.

Frames and units: world frame, SI units (m, s), z up. Foot index 0 is the left
foot and 1 the right one; truth feet follow ``footfall.client.tracking.TRUTH_PARTS``
(left ankle, right ankle, left toe, right toe).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from footfall.client.body.skeleton import SEGMENT_INDEX
from footfall.client.tracking import FrameFlag, TrackingFrame
from footfall.evaluation.ceiling import contact_stability_ceiling, runs
from footfall.evaluation.likeness import (
    WALKING_GAP_S,
    cadence,
    foot_position_error,
    phase_agreement,
    touchdown_errors,
    whole_body_balance,
)
from footfall.evaluation.reference import contact_stability, reference_zmp
from footfall.solver.polygons import contains_halfplanes, halfplanes
from footfall.state import AvatarState

STANDING_SPEED_M_S = 0.15
"""Waist speed below which an operator without recorded feet counts as standing, m/s."""
STANDING_WINDOW_S = 0.5
"""Half-width of the window the operator must stay still in to count as standing, in s."""
STANDING_SECONDS = 17.0
"""Length of the paper's standing experiment: spurious steps are reported per 17 s."""
STEP_MATCH_WINDOW_S = 0.4
"""Largest landing-time difference for an avatar step to match a truth step, in s (SPEC §7)."""
ANKLE_SEGMENTS: tuple[int, int] = (SEGMENT_INDEX["left_foot"], SEGMENT_INDEX["right_foot"])
"""Segments whose origins are the avatar's ankles (the foot segments start at the ankle)."""
MIN_STANDING_S = 3.0
"""Least standing time for a spurious-step rate to be reported, in s (else NaN)."""


@dataclass(frozen=True)
class Trace:
    """Per-tick arrays of one run, what every metric is computed from.

    Attributes:
        times: ``(T,)`` tick times, in s, increasing.
        waist_positions: ``(T, 3)`` tracked waist (the CoM the planner uses), in m.
        feet_positions: ``(T, 2, 3)`` sole centres, left then right, in m.
        feet_yaw: ``(T, 2)`` foot yaw, in rad.
        feet_contact: ``(T, 2)`` contact flags.
        support_polygons: One ``(K, 2)`` polygon per tick (hull of the soles in
            contact; an empty array when none).
        plan_statuses: ``(T,)`` plan status per tick (``footfall.state.PLAN_STATUSES``).
        flags: ``(T,)`` ``FrameFlag`` bits of the tracking frame of each tick.
        truth: ``(T, 4, 3)`` truth feet (``TRUTH_PARTS``), NaN where absent.
        tick_s: ``(T,)`` measured duration of each tick, in s (NaN if unmeasured).
        upper_body_errors: ``(T,)`` largest upper-body target error of the body
            IK per tick, in m (NaN where there is no body).
        ground_z: Height of the ground, in m.
        body_com_positions: ``(T, 3)`` whole-body CoM from the segment masses
            (``AvatarState.com_body``), world frame, in m; ``None`` when unknown.
        sole_length_m: Length of the avatar's soles, in m.
        sole_width_m: Width of the avatar's soles, in m.
        ankle_positions: ``(T, 2, 3)`` the avatar's ankle joints (origins of
            its foot segments), left then right, world frame, in m; ``None``
            when the run has no body.
        feet_roll: ``(T, 2)`` each sole's pitch off the flat as the gait gives
            it (``FootState.roll_rad``: the pre-swing push-off), in rad;
            ``None``: flat whenever down.
    """

    times: np.ndarray
    waist_positions: np.ndarray
    feet_positions: np.ndarray
    feet_yaw: np.ndarray
    feet_contact: np.ndarray
    support_polygons: tuple[np.ndarray, ...]
    plan_statuses: np.ndarray
    flags: np.ndarray
    truth: np.ndarray
    tick_s: np.ndarray
    upper_body_errors: np.ndarray
    ground_z: float = 0.0
    body_com_positions: np.ndarray | None = None
    sole_length_m: float = 0.25
    sole_width_m: float = 0.10
    ankle_positions: np.ndarray | None = None
    feet_roll: np.ndarray | None = None

    def __post_init__(self) -> None:
        count = len(self.times)
        if count < 1:
            raise ValueError("times: expected at least one tick, got 0")
        if not (self.sole_length_m > 0.0 and self.sole_width_m > 0.0):
            raise ValueError(
                f"sole: expected a positive length and width, got "
                f"{self.sole_length_m} x {self.sole_width_m}"
            )
        shapes = {
            "waist_positions": (count, 3),
            "feet_positions": (count, 2, 3),
            "feet_yaw": (count, 2),
            "feet_contact": (count, 2),
            "plan_statuses": (count,),
            "flags": (count,),
            "truth": (count, 4, 3),
            "tick_s": (count,),
            "upper_body_errors": (count,),
        }
        for name, shape in shapes.items():
            got = np.shape(getattr(self, name))
            if got != shape:
                raise ValueError(f"{name}: expected shape {shape}, got {got}")
        if self.body_com_positions is not None and np.shape(self.body_com_positions) != (
            count,
            3,
        ):
            raise ValueError(
                f"body_com_positions: expected shape {(count, 3)}, "
                f"got {np.shape(self.body_com_positions)}"
            )
        if self.ankle_positions is not None and np.shape(self.ankle_positions) != (count, 2, 3):
            raise ValueError(
                f"ankle_positions: expected shape {(count, 2, 3)}, "
                f"got {np.shape(self.ankle_positions)}"
            )
        if len(self.support_polygons) != count:
            raise ValueError(
                f"support_polygons: expected {count} polygons, got {len(self.support_polygons)}"
            )
        if self.feet_roll is not None and np.shape(self.feet_roll) != (count, 2):
            raise ValueError(
                f"feet_roll: expected shape {(count, 2)}, got {np.shape(self.feet_roll)}"
            )

    @property
    def feet_flat(self) -> np.ndarray:
        """``(T, 2)`` whether each sole is flat on the ground: down and not rolled."""
        if self.feet_roll is None:
            return np.asarray(self.feet_contact, dtype=bool)
        return np.asarray(self.feet_contact, dtype=bool) & (np.asarray(self.feet_roll) == 0.0)

    @property
    def has_truth(self) -> bool:
        """Whether the run's input carried recorded feet."""
        return bool(np.isfinite(self.truth[:, :2]).any())

    @classmethod
    def from_run(
        cls,
        states: Sequence[AvatarState],
        frames: Sequence[TrackingFrame],
        tick_s: Sequence[float] | np.ndarray | None = None,
        upper_body_errors: Sequence[float] | np.ndarray | None = None,
        ground_z: float = 0.0,
        sole_length_m: float = 0.25,
        sole_width_m: float = 0.10,
    ) -> Trace:
        """Collect the arrays of a run from its avatar states and tracking frames.

        Args:
            states: One avatar state per tick.
            frames: The tracking frame of each tick (same length).
            tick_s: Measured tick durations, in s.
            upper_body_errors: Largest upper-body error per tick, in m.
            ground_z: Ground height, in m.
            sole_length_m: Length of the avatar's soles, in m.
            sole_width_m: Width of the avatar's soles, in m.

        Raises:
            ValueError: empty or mismatched sequences.
        """
        if len(states) != len(frames):
            raise ValueError(
                f"frames: expected one frame per state ({len(states)}), got {len(frames)}"
            )
        count = len(states)
        nan = np.full(count, np.nan)
        ankles = None
        if count and all(len(state.segment_positions) > ANKLE_SEGMENTS[1] for state in states):
            ankles = np.array(
                [np.asarray(state.segment_positions)[list(ANKLE_SEGMENTS)] for state in states],
                dtype=float,
            )
        return cls(
            times=np.array([state.tracking_time_s for state in states], dtype=float),
            waist_positions=np.array([state.com_tracked for state in states], dtype=float)
            if count
            else np.zeros((0, 3)),
            feet_positions=np.array(
                [[foot.position for foot in state.feet] for state in states], dtype=float
            ).reshape(count, 2, 3),
            feet_yaw=np.array(
                [[foot.yaw for foot in state.feet] for state in states], dtype=float
            ).reshape(count, 2),
            feet_contact=np.array(
                [[foot.in_contact for foot in state.feet] for state in states], dtype=bool
            ).reshape(count, 2),
            feet_roll=np.array(
                [[foot.roll_rad for foot in state.feet] for state in states], dtype=float
            ).reshape(count, 2),
            support_polygons=tuple(np.asarray(state.support_polygon) for state in states),
            plan_statuses=np.array([state.plan.status for state in states], dtype=object),
            flags=np.array([frame.flags for frame in frames], dtype=np.int64),
            truth=np.array([frame.truth for frame in frames], dtype=float).reshape(count, 4, 3),
            tick_s=nan.copy() if tick_s is None else np.asarray(tick_s, dtype=float),
            upper_body_errors=nan.copy()
            if upper_body_errors is None
            else np.asarray(upper_body_errors, dtype=float),
            ground_z=ground_z,
            body_com_positions=np.array([state.com_body for state in states], dtype=float)
            if count
            else None,
            sole_length_m=sole_length_m,
            sole_width_m=sole_width_m,
            ankle_positions=ankles,
        )


@dataclass(frozen=True)
class StepEvent:
    """One avatar step: a foot's lift-off and the landing that follows.

    Attributes:
        foot: 0 left, 1 right.
        lift_time_s: Lift-off time, in s.
        land_time_s: Landing time, in s.
        lift_position: ``(3,)`` sole centre at lift-off, in m.
        land_position: ``(3,)`` sole centre at landing, in m.
        stance_position: ``(3,)`` the other sole's centre at landing, in m.
    """

    foot: int
    lift_time_s: float
    land_time_s: float
    lift_position: np.ndarray
    land_position: np.ndarray
    stance_position: np.ndarray

    @property
    def length_m(self) -> float:
        """Step length: horizontal distance from the other sole to the landing, in m."""
        return float(np.hypot(*(self.land_position[:2] - self.stance_position[:2])))

    @property
    def travel_m(self) -> float:
        """Horizontal distance the foot travelled, lift-off to landing, in m."""
        return float(np.hypot(*(self.land_position[:2] - self.lift_position[:2])))


@dataclass(frozen=True)
class TruthStep:
    """One recorded footstep (a foot-flat interval after a move of >= 0.10 m).

    Attributes:
        foot: 0 left, 1 right.
        start_time_s: First time of the foot-flat interval, in s.
        end_time_s: Last time of the foot-flat interval, in s.
        position: ``(2,)`` mean horizontal foot position (ankle and toe), in m.
        lift_time_s: Last time of the same foot's previous foot-flat interval
            (the foot leaves it for this step), in s; NaN when unknown.
    """

    foot: int
    start_time_s: float
    end_time_s: float
    position: np.ndarray
    lift_time_s: float = math.nan


def zmp_inside(zmp: np.ndarray, support_polygons: Sequence[np.ndarray]) -> np.ndarray:
    """Per tick, whether the ZMP lies strictly inside the support polygon.

    Args:
        zmp: ``(T, 2)`` ZMP, in m.
        support_polygons: One ``(K, 2)`` polygon per tick (empty: no contact).

    Returns:
        ``(T,)`` booleans (False without contact or without a finite ZMP).
    """
    inside = np.zeros(len(support_polygons), dtype=bool)
    for index, polygon in enumerate(support_polygons):
        if len(polygon) >= 3 and np.all(np.isfinite(zmp[index])):
            normals, offsets = halfplanes(polygon)
            inside[index] = bool(contains_halfplanes(normals, offsets, zmp[index]))
    return inside


def step_events(trace: Trace) -> list[StepEvent]:
    """The avatar's steps: every landing with the lift-off before it, in landing order."""
    events: list[StepEvent] = []
    for foot in (0, 1):
        contact = trace.feet_contact[:, foot]
        for start, stop in runs(~contact):
            if start == 0 or stop >= len(contact):
                continue  # in the air at the start or at the end: no complete step
            events.append(
                StepEvent(
                    foot=foot,
                    lift_time_s=float(trace.times[start - 1]),
                    land_time_s=float(trace.times[stop]),
                    lift_position=trace.feet_positions[start - 1, foot].copy(),
                    land_position=trace.feet_positions[stop, foot].copy(),
                    stance_position=trace.feet_positions[stop, 1 - foot].copy(),
                )
            )
    return sorted(events, key=lambda event: event.land_time_s)


def foot_skating(trace: Trace) -> float:
    """Mean horizontal slide of a foot per stance (contact interval), in m."""
    slides: list[float] = []
    for foot in (0, 1):
        for start, stop in runs(trace.feet_contact[:, foot]):
            path = trace.feet_positions[start:stop, foot, :2]
            slides.append(float(np.sum(np.linalg.norm(np.diff(path, axis=0), axis=1))))
    return float(np.mean(slides)) if slides else 0.0


def foot_penetration(trace: Trace) -> float:
    """Deepest sole centre below the ground over the run, in m (0 when never below)."""
    depth = trace.ground_z - trace.feet_positions[:, :, 2]
    return float(max(np.max(depth), 0.0))


def _box_smooth(values: np.ndarray, width: int) -> np.ndarray:
    if width <= 1:
        return values.copy()
    kernel = np.ones(width) / width
    pad = width // 2
    padded = np.pad(values, ((pad, width - 1 - pad), (0, 0)), mode="edge")
    return np.stack(
        [np.convolve(padded[:, k], kernel, mode="valid") for k in range(values.shape[1])], axis=1
    )


def _close_gaps(mask: np.ndarray, rate_hz: float, gap_s: float) -> np.ndarray:
    closed = mask.copy()
    for start, stop in runs(~mask):
        if start > 0 and stop < len(mask) and (stop - start) / rate_hz < gap_s:
            closed[start:stop] = True
    return closed


def truth_footsteps(times: np.ndarray, truth: np.ndarray) -> list[TruthStep]:
    """Footsteps of the recorded feet, by the method of the mocap README.

    Per foot: ankle and toe box-smoothed over 50 ms; a sample is foot-flat when
    the smaller of the two 3-D speeds is below 0.25 m/s and the larger below
    0.5 m/s; gaps under 60 ms are closed and intervals under 80 ms dropped. A
    footstep is a foot-flat interval whose mean horizontal foot position (mean
    of ankle and toe) is at least 0.10 m from the same foot's previous
    foot-flat position (first placements and in-place shifts do not count).

    Args:
        times: ``(T,)`` sample times, in s.
        truth: ``(T, 4, 3)`` left ankle, right ankle, left toe, right toe, in m.

    Returns:
        Footsteps of both feet, in time order (empty without truth).
    """
    steps: list[TruthStep] = []
    if len(times) < 3:
        return steps
    rate = (len(times) - 1) / float(times[-1] - times[0])
    width = max(1, int(round(0.05 * rate)))
    for foot in (0, 1):
        ankle, toe = truth[:, foot], truth[:, foot + 2]
        if not np.isfinite(ankle).all():
            continue
        points = [ankle, toe] if np.isfinite(toe).all() else [ankle]
        speeds = np.stack(
            [
                np.linalg.norm(np.gradient(_box_smooth(point, width), times, axis=0), axis=1)
                for point in points
            ]
        )
        flat = (speeds.min(axis=0) < 0.25) & (speeds.max(axis=0) < 0.5)
        flat = _close_gaps(flat, rate, 0.06)
        previous: np.ndarray | None = None
        previous_end_s = math.nan
        horizontal = np.mean([point[:, :2] for point in points], axis=0)
        for start, stop in runs(flat):
            if (stop - start) / rate < 0.08:
                continue
            position = horizontal[start:stop].mean(axis=0)
            if previous is not None and np.hypot(*(position - previous)) >= 0.10:
                steps.append(
                    TruthStep(
                        foot, float(times[start]), float(times[stop - 1]), position,
                        previous_end_s,
                    )
                )
            previous = position
            previous_end_s = float(times[stop - 1])
    return sorted(steps, key=lambda step: step.start_time_s)


def standing_mask(trace: Trace, truth_steps: Sequence[TruthStep] | None = None) -> np.ndarray:
    """Per tick, whether the operator stands (makes no step) around that tick.

    With recorded feet: no truth footstep's swing (from the foot's previous
    foot-flat to the new one, and at least the second before the new one)
    within ``STANDING_WINDOW_S``. Without: the
    reference-filtered waist moves slower than ``STANDING_SPEED_M_S`` for the
    whole window.

    Returns:
        ``(T,)`` booleans.
    """
    times = trace.times
    standing = np.ones(len(times), dtype=bool)
    if trace.has_truth:
        steps = truth_footsteps(times, trace.truth) if truth_steps is None else truth_steps
        for step in steps:
            # the swing ends at the start of the foot-flat and begins when the foot left
            # its previous one; at least the second before counts (the foot-flat test
            # may end a stance late or split one), longer where the foot stayed up longer
            # (a dancer's circling foot, a hop): the operator stood on one foot, not still
            lift = step.lift_time_s if math.isfinite(step.lift_time_s) else math.inf
            begin = min(lift, step.start_time_s - 1.0) - STANDING_WINDOW_S
            end = step.start_time_s + STANDING_WINDOW_S
            standing[(times >= begin) & (times <= end)] = False
        return standing
    if len(times) < 3:
        return standing
    speed = np.linalg.norm(np.gradient(trace.waist_positions[:, :2], times, axis=0), axis=1)
    moving = speed >= STANDING_SPEED_M_S
    for index in np.flatnonzero(moving):
        standing[(times >= times[index] - STANDING_WINDOW_S)
                 & (times <= times[index] + STANDING_WINDOW_S)] = False
    return standing


def match_steps(
    events: Sequence[StepEvent], truth_steps: Sequence[TruthStep]
) -> list[tuple[StepEvent, TruthStep]]:
    """Pair avatar and truth steps of the same foot landing within ``STEP_MATCH_WINDOW_S``.

    Greedy by time difference, each step used at most once.
    """
    candidates: list[tuple[float, int, int]] = []
    for event_index, event in enumerate(events):
        for truth_index, step in enumerate(truth_steps):
            gap = abs(event.land_time_s - step.start_time_s)
            if event.foot == step.foot and gap <= STEP_MATCH_WINDOW_S:
                candidates.append((gap, event_index, truth_index))
    used_events: set[int] = set()
    used_truth: set[int] = set()
    pairs: list[tuple[StepEvent, TruthStep]] = []
    for _, event_index, truth_index in sorted(candidates):
        if event_index in used_events or truth_index in used_truth:
            continue
        used_events.add(event_index)
        used_truth.add(truth_index)
        pairs.append((events[event_index], truth_steps[truth_index]))
    return pairs


def _finite_mean(values: Sequence[float]) -> float:
    return float(np.mean(values)) if len(values) else math.nan


def compute_metrics(trace: Trace) -> dict[str, float]:
    """Every figure of SPEC §7 for one run.

    Returns:
        A flat dict (JSON-ready; NaN where a figure does not apply) with
        ``frames``, ``duration_s``, ``contact_stability``,
        ``contact_stability_ceiling`` (the most any placement of the soles could
        reach with this run's step timing, ``footfall.evaluation.ceiling``), ``steps``,
        ``step_period_mean_s``, ``step_duration_mean_s``, ``step_length_mean_m``,
        ``standing_s``, ``spurious_steps``, ``spurious_steps_per_17s``,
        ``infeasible_fraction``, ``foot_skating_m``, ``foot_penetration_m``,
        ``bad_frames``, ``tick_ms_median``, ``tick_ms_p99``,
        ``upper_body_error_max_m``, ``upper_body_error_median_m``,
        ``upper_body_error_p95_m``, ``whole_body_balance`` (the ZMP of the
        avatar's whole-body CoM inside its own support,
        ``footfall.evaluation.likeness``); and with recorded feet
        ``truth_steps``, ``step_count_ratio``, ``matched_steps``,
        ``matched_fraction`` (share of recorded steps matched),
        ``landing_error_mean_m``, ``timing_error_mean_s``,
        ``timing_error_signed_mean_s`` (positive: the avatar lands late),
        ``phase_agreement``, ``cadence_ratio`` (avatar over recorded steps per
        second while walking), ``foot_position_error_mean_m`` (avatar ankle to
        recorded ankle, when the run has a body), ``truth_contact_stability``
        and ``truth_contact_stability_ceiling`` (the same ceiling for the
        recorded feet's timing, with the 0.25 x 0.10 m soles of
        ``truth_contact_stability``).
    """
    times = trace.times
    zmp = reference_zmp(times, trace.waist_positions, trace.ground_z)
    valid = (trace.flags & FrameFlag.LOST) == 0
    stability = contact_stability(zmp, list(trace.support_polygons), valid)
    events = step_events(trace)
    landings = np.array([event.land_time_s for event in events])
    gaps = np.diff(landings)
    walking_gaps = gaps[gaps <= WALKING_GAP_S]
    duration = float(times[-1] - times[0]) if len(times) > 1 else 0.0
    dt = float(np.median(np.diff(times))) if len(times) > 1 else 0.0
    truth_steps = truth_footsteps(times, trace.truth) if trace.has_truth else []
    standing = standing_mask(trace, truth_steps)
    standing_s = float(np.count_nonzero(standing)) * dt
    spurious = 0
    if len(landings):
        indices = np.clip(np.searchsorted(times, landings), 0, len(times) - 1)
        spurious = int(np.count_nonzero(standing[indices]))
    tick_ms = trace.tick_s[np.isfinite(trace.tick_s)] * 1e3
    body_errors = trace.upper_body_errors[np.isfinite(trace.upper_body_errors)]
    metrics: dict[str, float] = {
        "frames": float(len(times)),
        "duration_s": duration,
        "contact_stability": float(stability),
        "contact_stability_ceiling": contact_stability_ceiling(
            zmp, trace.feet_contact, trace.sole_length_m, trace.sole_width_m, valid
        ),
        "steps": float(len(events)),
        "step_period_mean_s": _finite_mean(walking_gaps.tolist()),
        "step_duration_mean_s": _finite_mean([e.land_time_s - e.lift_time_s for e in events]),
        "step_length_mean_m": _finite_mean([event.length_m for event in events]),
        "standing_s": standing_s,
        "spurious_steps": float(spurious),
        "spurious_steps_per_17s": spurious * STANDING_SECONDS / standing_s
        if standing_s >= MIN_STANDING_S
        else math.nan,
        "infeasible_fraction": float(np.mean(trace.plan_statuses == "fallback")),
        "foot_skating_m": foot_skating(trace),
        "foot_penetration_m": foot_penetration(trace),
        "bad_frames": float(np.count_nonzero(trace.flags)),
        "tick_ms_median": float(np.median(tick_ms)) if tick_ms.size else math.nan,
        "tick_ms_p99": float(np.percentile(tick_ms, 99)) if tick_ms.size else math.nan,
        "upper_body_error_max_m": float(np.max(body_errors)) if body_errors.size else math.nan,
        "upper_body_error_median_m": float(np.median(body_errors))
        if body_errors.size
        else math.nan,
        "upper_body_error_p95_m": float(np.percentile(body_errors, 95))
        if body_errors.size
        else math.nan,
        "whole_body_balance": whole_body_balance(
            times, trace.body_com_positions, trace.support_polygons, trace.ground_z
        )
        if trace.body_com_positions is not None
        else math.nan,
    }
    metrics.update(body_com_offsets(trace))
    if trace.has_truth:
        flats = truth_foot_flat(trace)
        pairs = match_steps(events, truth_steps)
        timing_abs, timing_signed = touchdown_errors(
            [event.land_time_s for event, _ in pairs], [step.start_time_s for _, step in pairs]
        )
        both_recorded = bool(np.isfinite(trace.truth[:, :2]).all())
        truth_cadence = cadence([step.start_time_s for step in truth_steps])
        metrics.update(
            {
                "truth_steps": float(len(truth_steps)),
                "step_count_ratio": len(events) / len(truth_steps) if truth_steps else math.nan,
                "matched_steps": float(len(pairs)),
                "landing_error_mean_m": _finite_mean(
                    [float(np.hypot(*(e.land_position[:2] - t.position))) for e, t in pairs]
                ),
                "timing_error_mean_s": timing_abs,
                "timing_error_signed_mean_s": timing_signed,
                "matched_fraction": len(pairs) / len(truth_steps) if truth_steps else math.nan,
                "phase_agreement": phase_agreement(trace.feet_flat, flats)
                if both_recorded
                else math.nan,
                "cadence_ratio": cadence(landings.tolist()) / truth_cadence
                if math.isfinite(truth_cadence)
                else math.nan,
                "foot_position_error_mean_m": foot_position_error(
                    trace.ankle_positions, trace.truth[:, :2]
                )
                if trace.ankle_positions is not None
                else math.nan,
                "truth_contact_stability": truth_contact_stability(trace, zmp, flats=flats),
                "truth_contact_stability_ceiling": contact_stability_ceiling(
                    zmp, flats, 0.25, 0.10, valid
                ),
            }
        )
    return metrics


def body_com_offsets(trace: Trace) -> dict[str, float]:
    """How far the whole-body CoM is from the tracked waist the planner uses.

    SPEC §6 reports the avatar's own CoM (from the segment masses) beside the
    tracked-waist CoM that drives the planner (as in the paper). Ticks where
    either is not finite are left out.

    Returns:
        ``com_body_vertical_mean_m`` (mean of body CoM z minus waist z, in m)
        and ``com_body_horizontal_rms_m`` (RMS horizontal distance, in m);
        an empty dict when the run has no body CoM.
    """
    if trace.body_com_positions is None:
        return {}
    offsets = trace.body_com_positions - trace.waist_positions
    offsets = offsets[np.isfinite(offsets).all(axis=1)]
    if not len(offsets):
        return {}
    return {
        "com_body_vertical_mean_m": float(np.mean(offsets[:, 2])),
        "com_body_horizontal_rms_m": float(np.sqrt(np.mean(np.sum(offsets[:, :2] ** 2, axis=1)))),
    }


def truth_foot_flat(trace: Trace) -> np.ndarray:
    """Per tick, which recorded feet are flat on the ground (in contact).

    A recorded foot is flat while its ankle and toe markers (or its ankle
    alone) move slowly: the slower under 0.25 m/s and the faster under
    0.5 m/s, after a 50 ms box smoothing, with gaps under 60 ms closed.

    Returns:
        ``(T, 2)`` booleans, left then right (all False for a foot not recorded).
    """
    times, truth = trace.times, trace.truth
    rate = (len(times) - 1) / float(times[-1] - times[0]) if len(times) > 1 else 1.0
    width = max(1, int(round(0.05 * rate)))
    flats = []
    for foot in (0, 1):
        ankle, toe = truth[:, foot], truth[:, foot + 2]
        if not np.isfinite(ankle).all() or len(times) < 3:
            flats.append(np.zeros(len(times), dtype=bool))
            continue
        points = [ankle, toe] if np.isfinite(toe).all() else [ankle]
        speeds = np.stack(
            [np.linalg.norm(np.gradient(_box_smooth(p, width), times, axis=0), axis=1)
             for p in points]
        )
        flat = (speeds.min(axis=0) < 0.25) & (speeds.max(axis=0) < 0.5)
        flats.append(_close_gaps(flat, rate, 0.06))
    return np.stack(flats, axis=1)


def truth_contact_stability(
    trace: Trace,
    zmp: np.ndarray,
    sole_length_m: float = 0.25,
    sole_width_m: float = 0.10,
    flats: np.ndarray | None = None,
) -> float:
    """Contact stability of the recorded human's own feet under the same yardstick.

    A recorded foot is in contact while foot-flat (``truth_foot_flat``); its
    sole is the ankle-to-toe segment widened to ``sole_width_m`` (or a
    ``sole_length_m`` square around the ankle without a toe marker).

    Args:
        trace: The run, with recorded feet.
        zmp: ``(T, 2)`` ZMP of the fixed reference estimator, in m.
        sole_length_m: Sole length where a toe marker is missing, in m.
        sole_width_m: Sole width, in m.
        flats: ``truth_foot_flat(trace)`` when the caller already has it.

    Returns:
        Fraction of ticks with the ZMP strictly inside the hull of the
        recorded soles in contact.
    """
    from footfall.solver.polygons import convex_hull

    times, truth = trace.times, trace.truth
    if flats is None:
        flats = truth_foot_flat(trace)
    polygons: list[np.ndarray] = []
    for index in range(len(times)):
        corners = []
        for foot in (0, 1):
            if not flats[index, foot]:
                continue
            ankle, toe = truth[index, foot, :2], truth[index, foot + 2, :2]
            if not np.all(np.isfinite(toe)) or np.hypot(*(toe - ankle)) < 1e-3:
                toe = ankle + np.array([sole_length_m, 0.0])
            axis = (toe - ankle) / np.hypot(*(toe - ankle))
            side = 0.5 * sole_width_m * np.array([-axis[1], axis[0]])
            corners += [ankle + side, ankle - side, toe + side, toe - side]
        polygons.append(convex_hull(np.array(corners)) if corners else np.zeros((0, 2)))
    return float(contact_stability(zmp, polygons, None))


def stability_series(trace: Trace) -> tuple[np.ndarray, np.ndarray]:
    """Reference ZMP ``(T, 2)`` and per-tick inside flags ``(T,)`` of a run."""
    zmp = reference_zmp(trace.times, trace.waist_positions, trace.ground_z)
    return zmp, zmp_inside(zmp, trace.support_polygons)
