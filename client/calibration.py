"""The operator's body, measured from the trackers the avatar already has.

A VR session sizes the avatar to its operator before it starts; this does it
from the tracked waist, head and hands, over a few seconds of ordinary upright
motion or a calibration pose (arms down or a T-pose, ``CALIBRATION_POSES``).
Only *upright* samples count (the head above the waist, the trunk within
``UPRIGHT_LEAN_RAD`` of vertical: a bow, a squat or a reach to the floor does
not). What is measured, in this order (the method is derived in
docs/method.md, "Calibration"):

* the **head tracker offset**, by a pivot fit: the head joint is the point of
  the head tracker's frame that stays still in the waist tracker's frame while
  the head turns on the neck. It needs the head to turn (in a "look around" or
  in normal use); where the head turned too little about some axis
  (``PIVOT_MIN_SPREAD_RAD``) or the fit leaves the point moving
  (``PIVOT_MAX_RESIDUAL_M``), the given offset is kept;
* the **waist height** above the ground, the ``UPRIGHT_PERCENTILE``-th
  percentile of the upright samples (a walk lowers the pelvis a few
  centimetres twice a step): the body model's height is the one whose standing
  waist is there, ``height_m = waist_height_m / standing_waist_fraction()``;
* the **torso length**, waist joint to head joint, the same percentile;
* the **arm length and shoulder width**, from the wrists around the shoulders
  the trunk carries: every sample of a hand whose orientation is given puts the
  elbow one forearm before the wrist along the hand's distal axis, so a bent
  elbow still measures the whole arm (``measure_arms``).

Frames and units: world frame, z up, metres. The trackers are turned into
joints with ``footfall.client.profile.joint_positions`` and the offsets given
(the waist and hand offsets are not observable from these trackers alone:
they are taken as given).

Pure numpy in, dataclasses out: no I/O.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from functools import cache

import numpy as np

from footfall.client.options import CALIBRATION_POSES
from footfall.client.profile import BodyProfile, TrackerOffsets, joint_positions
from footfall.client.sources.rotations import matrix_from_quaternion, yaw_from_quaternion
from footfall.client.tracking import HEAD, LEFT_HAND, PELVIS, RIGHT_HAND, TrackingFrame

UPRIGHT_LEAN_RAD = math.radians(20.0)
"""Largest lean of the waist-to-head line from vertical for a sample to count as upright."""
UPRIGHT_PERCENTILE = 95.0
"""Percentile of the upright samples' waist heights and torso lengths that is measured."""
MIN_UPRIGHT_SAMPLES = 30
"""Fewest upright samples a measurement needs (0.3 s at 100 Hz)."""
MIN_ARM_SAMPLES = 30
"""Fewest hand samples (both hands together) an arm measurement needs."""
ARM_FIT_MAX_RESIDUAL_M = 0.03
"""Largest RMS residual of the elbow fit for its arm length to count, m (else straight arms)."""
REACH_PERCENTILE = 99.0
"""Percentile of the shoulder-to-wrist distances that an arm must reach at least."""
PIVOT_MIN_SPREAD_RAD = math.radians(8.0)
"""Least RMS turn of the head in the waist frame, about every axis, for a pivot fit."""
PIVOT_MAX_RESIDUAL_M = 0.012
"""Largest RMS motion of the fitted head joint in the waist frame for the fit to count, m."""
TPOSE_HAND_DROP_M = 0.15
"""Largest height of a T-pose's wrists below or above the shoulders, m."""
TPOSE_MIN_SPAN_PER_HEIGHT = 0.75
"""Least wrist-to-wrist distance of a T-pose, as a fraction of the height (about 0.82 H)."""

@dataclass(frozen=True)
class BodyMeasurement:
    """The operator's size as measured from the trackers.

    Attributes:
        height_m: Standing height of the body model with this waist height, m.
        torso_length_m: Waist-to-head tracker distance the trunk is fitted to, m
            (after clamping to the model's range).
        waist_height_m: Measured standing waist height above the ground, m.
        measured_torso_length_m: Measured waist-to-head distance before clamping, m.
        upright_samples: Number of samples the measurement used.
        samples: Number of samples given (finite or not).
    """

    height_m: float
    torso_length_m: float
    waist_height_m: float
    measured_torso_length_m: float
    upright_samples: int
    samples: int

    @property
    def torso_clamped(self) -> bool:
        """Whether the measured torso length lay outside what the body model accepts."""
        return not math.isclose(self.torso_length_m, self.measured_torso_length_m, abs_tol=1e-9)

    def describe(self) -> str:
        """One line for a log or a terminal."""
        clamped = (
            f" (measured {self.measured_torso_length_m:.3f} m, outside the body's range)"
            if self.torso_clamped
            else ""
        )
        return (
            f"height {self.height_m:.3f} m (waist {self.waist_height_m:.3f} m above the ground), "
            f"torso {self.torso_length_m:.3f} m{clamped}, "
            f"from {self.upright_samples} upright of {self.samples} samples"
        )


@cache
def standing_waist_fraction() -> float:
    """Height of the body model's standing waist (mid-hip joint centre) over its height."""
    from footfall.client.body.skeleton import build_model

    height_m = 1.75
    return float(build_model(height_m).rest_pose()[2]) / height_m


def upright_mask(waist: np.ndarray, head: np.ndarray) -> np.ndarray:
    """Per sample, whether both trackers are finite and the trunk is upright.

    Args:
        waist: ``(T, 3)`` waist tracker positions, m (NaN rows where untracked).
        head: ``(T, 3)`` head tracker positions, m.

    Returns:
        ``(T,)`` booleans.
    """
    offset = head - waist
    finite = np.isfinite(offset).all(axis=1)
    vertical = np.where(finite, offset[:, 2], -1.0)
    horizontal = np.hypot(offset[:, 0], offset[:, 1])
    with np.errstate(invalid="ignore"):
        return finite & (vertical > 0.0) & (horizontal <= math.tan(UPRIGHT_LEAN_RAD) * vertical)


def measure_body(
    waist: np.ndarray, head: np.ndarray, ground_z: float = 0.0
) -> BodyMeasurement:
    """Height and torso length of the operator from tracked waist and head positions.

    Args:
        waist: ``(T, 3)`` waist tracker positions, world frame, m (NaN rows where
            untracked; a few seconds of ordinary standing or walking suffice).
        head: ``(T, 3)`` head tracker positions, m, same samples.
        ground_z: Height of the ground, m.

    Returns:
        The measurement.

    Raises:
        ValueError: mismatched or malformed arrays, fewer than
            ``MIN_UPRIGHT_SAMPLES`` upright samples, or a height outside the
            human range (0.5, 2.5) m.
    """
    waist = np.asarray(waist, dtype=float)
    head = np.asarray(head, dtype=float)
    if waist.ndim != 2 or waist.shape[1] != 3 or head.shape != waist.shape:
        raise ValueError(
            f"waist, head: expected two (T, 3) arrays, got {waist.shape} and {head.shape}"
        )
    if not math.isfinite(ground_z):
        raise ValueError(f"ground_z: expected a finite height in m, got {ground_z}")
    upright = upright_mask(waist, head)
    count = int(np.count_nonzero(upright))
    if count < MIN_UPRIGHT_SAMPLES:
        raise ValueError(
            f"body size: {count} upright samples with both waist and head tracked, "
            f"expected at least {MIN_UPRIGHT_SAMPLES} (stand up straight for a moment, "
            "or give the height)"
        )
    waist_height = float(np.percentile(waist[upright, 2] - ground_z, UPRIGHT_PERCENTILE))
    height = waist_height / standing_waist_fraction()
    if not 0.5 < height < 2.5:
        raise ValueError(
            f"body size: a waist {waist_height:.3f} m above the ground gives a height of "
            f"{height:.3f} m, outside (0.5, 2.5) m (is ground_z right?)"
        )
    distances = np.linalg.norm(head[upright] - waist[upright], axis=1)
    measured_torso = float(np.percentile(distances, UPRIGHT_PERCENTILE))
    from footfall.client.body.skeleton import torso_length_range

    shortest, longest = torso_length_range(height)
    # clamped a hair inside the range, so that rounding cannot fail build_model's check
    torso = min(max(measured_torso, shortest * (1 + 1e-9)), longest * (1 - 1e-9))
    return BodyMeasurement(
        height_m=height,
        torso_length_m=torso,
        waist_height_m=waist_height,
        measured_torso_length_m=measured_torso,
        upright_samples=count,
        samples=len(waist),
    )

@cache
def trunk_fractions(height_m: float, torso_length_m: float) -> tuple[float, float]:
    """``(shoulder level, forearm / upper arm)`` of the body model.

    The shoulder level is the height of the shoulder joint centres above the
    mid-hip joint centre over that of the head joint, upright; the second is the
    forearm's length over the upper arm's (both from the anthropometric table,
    which ``build_model`` scales together).
    """
    from footfall.client.body.skeleton import SEGMENT_INDEX, build_model

    model = build_model(height_m, torso_length_m=torso_length_m)
    offsets = model.joint_offsets
    spine = offsets[SEGMENT_INDEX["abdomen"], 2] + offsets[SEGMENT_INDEX["thorax"], 2]
    neck = offsets[SEGMENT_INDEX["neck"], 2] + offsets[SEGMENT_INDEX["head"], 2]
    shoulder = spine + offsets[SEGMENT_INDEX["left_clavicle"], 2] + offsets[
        SEGMENT_INDEX["left_upper_arm"], 2
    ]
    upper = offsets[SEGMENT_INDEX["left_forearm"], 1]
    fore = offsets[SEGMENT_INDEX["left_hand"], 1]
    return float(shoulder / (spine + neck)), float(fore / upper)


@dataclass(frozen=True)
class HeadPivot:
    """The head tracker offset a pivot fit found (``measure_head_offset``).

    Attributes:
        offset_m: Head tracker from the head joint in the head frame, m (the
            given offset along the directions the head did not turn about).
        measured_axes: How many of the three directions the data determined.
        residual_m: RMS motion of the fitted head joint in the waist frame, m
            (NaN when not fitted).
        samples: Samples with both orientations, upright.
    """

    offset_m: tuple[float, float, float]
    measured_axes: int
    residual_m: float
    samples: int


def measure_head_offset(
    waist: np.ndarray,
    waist_orientation: np.ndarray,
    head: np.ndarray,
    head_orientation: np.ndarray,
    prior_m: tuple[float, float, float],
) -> HeadPivot:
    """The head tracker's offset from the head joint by a pivot fit in the waist frame.

    Least squares over the samples: ``R_w^T (p_h - p_w) - R_w^T R_h o = c`` with
    ``o`` the offset (head frame) and ``c`` the head joint in the waist frame,
    both constant. Along the directions where the head's turn in the waist frame
    has an RMS below ``PIVOT_MIN_SPREAD_RAD`` the data say nothing: ``prior_m``
    is kept there. A fit whose joint still moves by more than
    ``PIVOT_MAX_RESIDUAL_M`` RMS (the trunk bent, not the neck) keeps ``prior_m``.

    Args:
        waist: ``(T, 3)`` waist tracker positions, m (NaN untracked).
        waist_orientation: ``(T, 4)`` its quaternions (NaN not given).
        head: ``(T, 3)`` head tracker positions, m.
        head_orientation: ``(T, 4)`` its quaternions.
        prior_m: The offset to keep where the motion does not show it, m.
    """
    prior = np.asarray(prior_m, dtype=float)
    given = (
        np.isfinite(waist).all(axis=1)
        & np.isfinite(head).all(axis=1)
        & np.isfinite(waist_orientation).all(axis=1)
        & np.isfinite(head_orientation).all(axis=1)
    )
    given &= upright_mask(np.where(given[:, None], waist, np.nan), head)
    count = int(np.count_nonzero(given))
    if count < MIN_UPRIGHT_SAMPLES:
        return HeadPivot(tuple(prior.tolist()), 0, math.nan, count)  # type: ignore[arg-type]
    rotation_w = matrix_from_quaternion(waist_orientation[given])
    rotation_h = matrix_from_quaternion(head_orientation[given])
    relative = np.einsum("tji,tjk->tik", rotation_w, rotation_h)  # R_w^T R_h
    b = np.einsum("tji,tj->ti", rotation_w, head[given] - waist[given])
    relative_c = relative - relative.mean(axis=0)
    b_c = b - b.mean(axis=0)
    normal = np.einsum("tji,tjk->ik", relative_c, relative_c) / count
    right = np.einsum("tji,tj->i", relative_c, b_c) / count
    eigenvalues, basis = np.linalg.eigh(normal)
    # components of the offset in the eigenbasis: measured where the head turned enough
    measured = eigenvalues >= PIVOT_MIN_SPREAD_RAD**2
    coefficients = basis.T @ prior
    projected = basis.T @ right
    coefficients[measured] = projected[measured] / eigenvalues[measured]
    offset = basis @ coefficients
    joints = b - relative @ offset
    residual = float(np.sqrt(np.mean(np.sum((joints - joints.mean(axis=0)) ** 2, axis=1))))
    if not measured.any() or residual > PIVOT_MAX_RESIDUAL_M:
        return HeadPivot(tuple(prior.tolist()), 0, residual, count)  # type: ignore[arg-type]
    return HeadPivot(
        tuple(float(c) for c in offset),  # type: ignore[arg-type]
        int(np.count_nonzero(measured)), residual, count,
    )


@dataclass(frozen=True)
class ArmMeasurement:
    """Arm length and shoulder width from the wrists (``measure_arms``).

    Attributes:
        arm_length_m: Shoulder to wrist joint centre, straight arm, m.
        shoulder_width_m: Between the shoulder joint centres, m.
        samples: Hand samples used (both hands).
        residual_m: RMS residual of the fit over the samples kept, m.
        bent_elbow: Whether the hands' orientations carried the elbow (else the
            arms were taken as straight at their longest reach).
    """

    arm_length_m: float
    shoulder_width_m: float
    samples: int
    residual_m: float
    bent_elbow: bool


def _trunk_axes(
    waist: np.ndarray, head: np.ndarray, waist_q: np.ndarray, head_q: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """``(up, left)`` unit axes of the trunk per sample (NaN where no heading is given)."""
    with np.errstate(invalid="ignore", divide="ignore"):
        up = head - waist
        up /= np.linalg.norm(up, axis=1, keepdims=True)
    waist_yaw = yaw_from_quaternion(waist_q)  # NaN where not given
    yaw = np.where(np.isfinite(waist_yaw), waist_yaw, yaw_from_quaternion(head_q))
    left = np.stack([-np.sin(yaw), np.cos(yaw), np.zeros_like(yaw)], axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        left -= np.sum(left * up, axis=1, keepdims=True) * up
        left /= np.linalg.norm(left, axis=1, keepdims=True)
    return up, left


def measure_arms(
    joints: np.ndarray,
    orientations: np.ndarray,
    upright: np.ndarray,
    height_m: float,
    torso_length_m: float,
) -> ArmMeasurement | None:
    """Arm length and shoulder width from the wrists around the trunk's shoulders.

    The shoulders are where the body model carries them: at its shoulder level
    on the waist-to-head line, half the width to each side along the trunk's
    left axis (across the pelvis heading; the head's where the pelvis has none:
    the shoulders turn with the pelvis, not with a head that looks around).
    A hand with its orientation puts its elbow a forearm (``k`` upper arms)
    before the wrist along its distal axis ``d``; the upper arm ``u`` then
    solves ``|w - s - k u d| = u`` (w wrist, s shoulder). The width and ``u``
    minimise the squared residuals over every sample (Gauss-Newton, samples
    beyond three median deviations dropped), with a weak prior of the table's
    width, which decides only what the poses leave open (a T-pose alone shows
    the span, not its split between shoulders and arms). Without the hands'
    orientations the arms are taken straight at their ``UPRIGHT_PERCENTILE``-th
    longest reach and the width is the table's. An arm is never shorter than
    the ``REACH_PERCENTILE``-th reach seen; a fit that leaves more than
    ``ARM_FIT_MAX_RESIDUAL_M`` (the hands do not point along the forearms:
    bent wrists, markers off the joints) gives way to the table's arm and
    width, lengthened to that reach.

    Args:
        joints: ``(T, 4, 3)`` joint positions (offsets removed), m.
        orientations: ``(T, 4, 4)`` tracker quaternions (NaN not given).
        upright: ``(T,)`` the upright samples.
        height_m: The measured height, m (the table's width and the shoulders' level).
        torso_length_m: The measured torso, m (the shoulders' level).

    Returns:
        The measurement, or None with fewer than ``MIN_ARM_SAMPLES`` hand samples.
    """
    from footfall.client.body.skeleton import table_arm_length, table_shoulder_width

    level, ratio = trunk_fractions(round(height_m, 4), round(torso_length_m, 4))
    waist, head = joints[:, PELVIS], joints[:, HEAD]
    up, left = _trunk_axes(waist, head, orientations[:, PELVIS], orientations[:, HEAD])
    centre = waist + level * (head - waist)
    rows_a, rows_side, rows_d = [], [], []
    straight_rows = []
    for hand, side in ((LEFT_HAND, 1.0), (RIGHT_HAND, -1.0)):
        wrist = joints[:, hand]
        use = upright & np.isfinite(wrist).all(axis=1) & np.isfinite(left).all(axis=1)
        quaternion = orientations[:, hand]
        oriented = use & np.isfinite(quaternion).all(axis=1)
        rotations = matrix_from_quaternion(np.where(oriented[:, None], quaternion, [1.0, 0, 0, 0]))
        distal = side * rotations[:, :, 1]  # the left hand's y, the right hand's -y
        rows_a.append((wrist - centre)[oriented])
        rows_side.append(side * left[oriented])
        rows_d.append(distal[oriented])
        straight_rows.append(((wrist - centre)[use], side * left[use]))
    a = np.concatenate(rows_a)
    lateral = np.concatenate(rows_side)
    distal = np.concatenate(rows_d)
    table_half = 0.5 * table_shoulder_width(height_m)
    if len(a) < MIN_ARM_SAMPLES:
        straight_a = np.concatenate([rows[0] for rows in straight_rows])
        straight_side = np.concatenate([rows[1] for rows in straight_rows])
        if len(straight_a) < MIN_ARM_SAMPLES:
            return None
        reach = np.linalg.norm(straight_a - table_half * straight_side, axis=1)
        length = float(np.percentile(reach, UPRIGHT_PERCENTILE))
        return ArmMeasurement(length, 2 * table_half, len(straight_a), math.nan, False)
    # Gauss-Newton on (half width, upper arm) with a weak prior on the width
    half, upper = table_half, 0.5 * float(np.median(np.linalg.norm(a, axis=1))) / (1 + ratio)
    keep = np.ones(len(a), dtype=bool)
    prior_weight = math.sqrt(len(a)) / 3.0  # as if the table's width were known to 3 data sigmas
    residual = np.zeros(len(a))
    for iteration in range(12):
        vector = a - half * lateral - (ratio * upper) * distal
        length = np.linalg.norm(vector, axis=1)
        normal = vector / np.maximum(length, 1e-9)[:, None]
        residual = length - upper
        jacobian = np.stack(
            [-np.sum(lateral * normal, axis=1), -ratio * np.sum(distal * normal, axis=1) - 1.0],
            axis=1,
        )
        if iteration >= 3:  # drop outliers once the fit has settled
            deviation = np.median(np.abs(residual - np.median(residual)))
            keep = np.abs(residual - np.median(residual)) <= 3.0 * max(deviation, 1e-3)
        rows = np.vstack([jacobian[keep], [prior_weight, 0.0]])
        values = np.concatenate([residual[keep], [prior_weight * (half - table_half)]])
        step, *_ = np.linalg.lstsq(rows, -values, rcond=None)
        half, upper = half + float(step[0]), max(upper + float(step[1]), 0.05)
        if abs(step).max() < 1e-6:
            break
    rms = float(np.sqrt(np.mean(residual[keep] ** 2)))
    straight_a = np.concatenate([rows[0] for rows in straight_rows])
    straight_side = np.concatenate([rows[1] for rows in straight_rows])
    if rms > ARM_FIT_MAX_RESIDUAL_M:
        # the elbows do not sit where the hands point (wrists bent, markers off the
        # joint): the table's arms, lengthened to every reach seen
        reach = np.linalg.norm(straight_a - table_half * straight_side, axis=1)
        longest = float(np.percentile(reach, REACH_PERCENTILE))
        length = max(table_arm_length(height_m), longest)
        return ArmMeasurement(length, 2 * table_half, len(straight_a), rms, False)
    reach = np.linalg.norm(straight_a - half * straight_side, axis=1)
    length = max(upper * (1 + ratio), float(np.percentile(reach, REACH_PERCENTILE)))
    return ArmMeasurement(length, 2 * half, int(np.count_nonzero(keep)), rms, True)


def tpose_mask(joints: np.ndarray, height_m: float, torso_length_m: float) -> np.ndarray:
    """Per sample, whether the operator holds a T-pose (arms out at shoulder height).

    Both wrists within ``TPOSE_HAND_DROP_M`` of the shoulders' height and at least
    ``TPOSE_MIN_SPAN_PER_HEIGHT`` of the height apart.
    """
    level, _ = trunk_fractions(round(height_m, 4), round(torso_length_m, 4))
    waist, head = joints[:, PELVIS], joints[:, HEAD]
    shoulder_z = waist[:, 2] + level * (head[:, 2] - waist[:, 2])
    left, right = joints[:, LEFT_HAND], joints[:, RIGHT_HAND]
    with np.errstate(invalid="ignore"):
        level_hands = (np.abs(left[:, 2] - shoulder_z) <= TPOSE_HAND_DROP_M) & (
            np.abs(right[:, 2] - shoulder_z) <= TPOSE_HAND_DROP_M
        )
        span = np.linalg.norm(left - right, axis=1) >= TPOSE_MIN_SPAN_PER_HEIGHT * height_m
    return level_hands & span


@dataclass(frozen=True)
class Calibration:
    """Everything one calibration measured.

    Attributes:
        profile: The measured body profile (what the avatar is built from).
        body: Height and torso (``measure_body`` on the joints).
        head: The head tracker's pivot fit.
        arms: The arms' fit, or None (too few hand samples: the table's arms).
        tpose_samples: Samples that held a T-pose.
    """

    profile: BodyProfile
    body: BodyMeasurement
    head: HeadPivot
    arms: ArmMeasurement | None
    tpose_samples: int

    def describe(self) -> str:
        """A few lines for a log or a terminal: what was measured, from what."""
        head = (
            f"head offset measured along {self.head.measured_axes} of 3 axes "
            f"(pivot residual {1000 * self.head.residual_m:.1f} mm)"
            if self.head.measured_axes
            else "head offset as given (the head did not turn enough to measure it)"
        )
        if self.arms is None:
            arms = "arms from the table (too few hand samples)"
        else:
            how = (
                "elbows from the hands' orientation"
                if self.arms.bent_elbow
                else "straight arms at their longest reach"
                + (
                    f": the elbow fit left {100 * self.arms.residual_m:.1f} cm"
                    if math.isfinite(self.arms.residual_m)
                    else ""
                )
            )
            arms = f"arms from {self.arms.samples} hand samples ({how})"
        return (
            f"{self.profile.describe()}\n  {self.body.describe()}; {head}; {arms}; "
            f"{self.tpose_samples} T-pose samples"
        )


def measure_profile(
    positions: np.ndarray,
    orientations: np.ndarray,
    offsets: TrackerOffsets | None = None,
    *,
    pose: str = "auto",
    mass_kg: float = 70.0,
    ground_z: float = 0.0,
    measure_head: bool = True,
) -> Calibration:
    """The operator's profile from tracked samples (see the module docstring).

    Args:
        positions: ``(T, 4, 3)`` tracker positions of ``TRACKED_PARTS``, m.
        orientations: ``(T, 4, 4)`` their quaternions (NaN where not given).
        offsets: The tracker offsets as given (the head's may be measured).
        pose: ``"auto"`` (any upright motion) or ``"tpose"`` (the samples must
            hold a T-pose for ``MIN_UPRIGHT_SAMPLES``).
        mass_kg: The operator's mass, kg (not measured: stored in the profile).
        ground_z: Height of the ground, m.
        measure_head: Whether to fit the head offset (False keeps the given one).

    Raises:
        ValueError: malformed arrays, an unknown pose, too few upright (or
            T-pose) samples, or a height out of the human range.
    """
    positions = np.asarray(positions, dtype=float)
    orientations = np.asarray(orientations, dtype=float)
    if positions.ndim != 3 or positions.shape[1:] != (4, 3):
        raise ValueError(f"positions: expected (T, 4, 3), got {positions.shape}")
    if orientations.shape != (len(positions), 4, 4):
        raise ValueError(
            f"orientations: expected ({len(positions)}, 4, 4), got {orientations.shape}"
        )
    if pose not in CALIBRATION_POSES:
        raise ValueError(f"pose: expected one of {', '.join(CALIBRATION_POSES)}, got {pose!r}")
    offsets = offsets or TrackerOffsets()
    head = HeadPivot(offsets.head_m, 0, math.nan, 0)
    if measure_head:
        head = measure_head_offset(
            positions[:, PELVIS], orientations[:, PELVIS],
            positions[:, HEAD], orientations[:, HEAD], offsets.head_m,
        )
        offsets = replace(offsets, head_m=head.offset_m)
    joints = joint_positions(positions, orientations, offsets)
    body = measure_body(joints[:, PELVIS], joints[:, HEAD], ground_z)
    upright = upright_mask(joints[:, PELVIS], joints[:, HEAD])
    tpose = tpose_mask(joints, body.height_m, body.torso_length_m) & upright
    tpose_samples = int(np.count_nonzero(tpose))
    if pose == "tpose" and tpose_samples < MIN_UPRIGHT_SAMPLES:
        raise ValueError(
            f"T-pose: {tpose_samples} samples with both arms out at shoulder height, expected "
            f"at least {MIN_UPRIGHT_SAMPLES} (stand upright, arms straight out to the sides)"
        )
    arms = measure_arms(joints, orientations, upright, body.height_m, body.torso_length_m)
    arm_length = shoulder_width = None
    if arms is not None:
        from footfall.client.body.skeleton import arm_length_range, shoulder_width_range

        shortest, longest = arm_length_range(body.height_m)
        arm_length = min(max(arms.arm_length_m, shortest * (1 + 1e-9)), longest * (1 - 1e-9))
        narrowest, widest = shoulder_width_range(body.height_m)
        shoulder_width = min(
            max(arms.shoulder_width_m, narrowest * (1 + 1e-9)), widest * (1 - 1e-9)
        )
    profile = BodyProfile(
        height_m=body.height_m,
        mass_kg=mass_kg,
        torso_length_m=body.torso_length_m,
        arm_length_m=arm_length,
        shoulder_width_m=shoulder_width,
        offsets=offsets,
        notes=(f"measured from {body.upright_samples} upright samples ({pose})",),
    )
    return Calibration(profile, body, head, arms, tpose_samples)


def calibrate_frames(
    frames: Sequence[TrackingFrame],
    offsets: TrackerOffsets | None = None,
    **options: object,
) -> Calibration:
    """``measure_profile`` over tracking frames.

    Raises:
        ValueError: as ``measure_profile``; no frames.
    """
    if len(frames) == 0:
        raise ValueError("body size: no tracking frames to measure")
    positions = np.stack([frame.positions for frame in frames])
    orientations = np.stack([frame.orientations for frame in frames])
    return measure_profile(positions, orientations, offsets, **options)  # type: ignore[arg-type]
