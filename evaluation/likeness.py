"""How much the avatar's legs look like the operator's own (SPEC §7, against recorded feet).

Pure numpy. The recorded feet are ground truth (ankle and toe markers of the
tracking file), never an input of the avatar. Each figure answers one question
a user asks when watching the avatar beside the operator:

* ``phase_agreement``: is each foot down when the operator's is down?
* ``touchdown_errors``: does a foot land when the operator's lands (and late or early)?
* ``foot_position_error``: is the avatar's ankle where the operator's ankle is?
* ``cadence``: does the avatar step as often?
* ``whole_body_balance``: is the avatar, as drawn, balanced on its own feet?

Frames and units: world frame, SI units (m, s), z up. Foot index 0 is the left
foot and 1 the right one.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from footfall.evaluation.reference import contact_stability, reference_zmp

WALKING_GAP_S = 1.5
"""Longest interval between two landings that still counts as one walking bout, in s."""


def _check(name: str, array: np.ndarray, shape: tuple[int, ...]) -> np.ndarray:
    """``array`` as a float or bool array of ``shape`` (``-1``: any length), else ValueError."""
    value = np.asarray(array)
    if value.ndim != len(shape) or any(
        want not in (-1, got) for want, got in zip(shape, value.shape, strict=True)
    ):
        raise ValueError(f"{name}: expected shape {shape} (-1: any), got {value.shape}")
    return value


def phase_agreement(avatar_contact: np.ndarray, recorded_flat: np.ndarray) -> float:
    """Fraction of foot-ticks whose avatar foot-flat state equals the recorded one.

    Args:
        avatar_contact: ``(T, 2)`` whether each avatar sole is flat on the ground
            (``Trace.feet_flat``: bearing weight and not rolled onto ball or heel).
        recorded_flat: ``(T, 2)`` whether each recorded foot is flat on the ground.

    Returns:
        The fraction over both feet and every tick, in [0, 1]; NaN for no ticks.
    """
    avatar_contact = _check("avatar_contact", avatar_contact, (-1, 2)).astype(bool)
    recorded_flat = _check("recorded_flat", recorded_flat, (len(avatar_contact), 2)).astype(bool)
    if not avatar_contact.size:
        return math.nan
    return float(np.mean(avatar_contact == recorded_flat))


def touchdown_errors(
    avatar_landings_s: Sequence[float], recorded_landings_s: Sequence[float]
) -> tuple[float, float]:
    """Mean absolute and signed touchdown time error of matched steps, in s.

    Args:
        avatar_landings_s: Landing time of each matched avatar step, in s.
        recorded_landings_s: Start of the foot-flat of the recorded step it
            matched, in s (same order).

    Returns:
        ``(mean |Δt|, mean Δt)`` with Δt = avatar − recorded: a positive signed
        mean says the avatar lands late. NaN for no steps.
    """
    avatar = np.asarray(avatar_landings_s, dtype=float)
    recorded = np.asarray(recorded_landings_s, dtype=float)
    if avatar.shape != recorded.shape or avatar.ndim != 1:
        raise ValueError(
            f"landings: expected two equal 1-D sequences, got {avatar.shape} and {recorded.shape}"
        )
    if not avatar.size:
        return math.nan, math.nan
    delta = avatar - recorded
    return float(np.mean(np.abs(delta))), float(np.mean(delta))


def foot_position_error(avatar_ankles: np.ndarray, recorded_ankles: np.ndarray) -> float:
    """Mean distance from each avatar ankle to the recorded ankle, over frames and feet, in m.

    Args:
        avatar_ankles: ``(T, 2, 3)`` avatar ankle joints, left then right, in m.
        recorded_ankles: ``(T, 2, 3)`` recorded ankle markers, NaN where not tracked.

    Returns:
        The mean over the foot-frames where both are finite; NaN where none is.
    """
    avatar_ankles = _check("avatar_ankles", avatar_ankles, (-1, 2, 3)).astype(float)
    recorded_ankles = _check(
        "recorded_ankles", recorded_ankles, (len(avatar_ankles), 2, 3)
    ).astype(float)
    distance = np.linalg.norm(avatar_ankles - recorded_ankles, axis=-1)
    finite = np.isfinite(distance)
    return float(np.mean(distance[finite])) if finite.any() else math.nan


def cadence(landings_s: Sequence[float], walking_gap_s: float = WALKING_GAP_S) -> float:
    """Steps per second while walking: one over the median interval between landings.

    Intervals longer than ``walking_gap_s`` (standing between two walks) are
    left out, so a pause does not lower the cadence.

    Args:
        landings_s: Landing times of one walker's steps, both feet, in s.
        walking_gap_s: Longest interval that belongs to a walk, in s.

    Returns:
        The cadence, in steps/s; NaN with fewer than two landings in a walk.
    """
    times = np.sort(np.asarray(landings_s, dtype=float))
    gaps = np.diff(times)
    gaps = gaps[(gaps > 0.0) & (gaps <= walking_gap_s)]
    return float(1.0 / np.median(gaps)) if gaps.size else math.nan


def whole_body_balance(
    times: np.ndarray,
    com_positions: np.ndarray,
    support_polygons: Sequence[np.ndarray],
    ground_z: float = 0.0,
) -> float:
    """Fraction of ticks where the ZMP of the avatar's whole-body CoM is inside its support.

    The CoM comes from the segment masses of the body as drawn; its ZMP from
    the same fixed reference estimator as the paper's contact stability
    (``footfall.evaluation.reference``), so the two figures compare.

    Args:
        times: ``(T,)`` tick times, in s, increasing.
        com_positions: ``(T, 3)`` whole-body CoM, world frame, in m.
        support_polygons: One ``(K, 2)`` polygon per tick, the hull of the
            avatar's soles in contact (empty: none).
        ground_z: Ground height, in m.

    Returns:
        The fraction, in [0, 1]; NaN for no tick with a finite CoM.
    """
    times = _check("times", times, (-1,)).astype(float)
    com_positions = _check("com_positions", com_positions, (len(times), 3)).astype(float)
    if len(support_polygons) != len(times):
        raise ValueError(
            f"support_polygons: expected {len(times)} polygons, got {len(support_polygons)}"
        )
    finite = np.isfinite(com_positions).all(axis=1)
    if not finite.any():
        return math.nan
    return float(contact_stability(reference_zmp(times, com_positions, ground_z),
                                   support_polygons, finite))
