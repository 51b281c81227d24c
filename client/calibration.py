"""The operator's body size, measured from the tracked waist and head.

A VR session sizes the avatar to its operator before it starts; this does it
from the trackers the avatar already has. Two lengths are measured on the
*upright* samples (the head above the waist, the trunk within
``UPRIGHT_LEAN_RAD`` of vertical, so a bow, a squat or a reach to the floor
does not count):

* the **waist height** above the ground, the ``UPRIGHT_PERCENTILE``-th
  percentile of those samples (a walk lowers the pelvis a few centimetres
  twice a step, a standing operator shifts weight): it is the leg length the
  gait scales its reach and soles by, so the height is the one of the body
  model (``footfall.client.body.skeleton.build_model``) whose standing waist is there:
  ``height_m = waist_height_m / standing_waist_fraction()``;
* the **torso length**, waist tracker to head tracker, the same percentile of
  their distance, which the body fits its trunk and neck to
  (``BodyConfig.torso_length_m``), clamped to what the model accepts for that
  height (``footfall.client.body.skeleton.torso_length_range``).

Frames and units: world frame, z up, metres. The waist tracker is taken as the
mid-hip joint centre and the head tracker as the head joint (top of the neck),
the conventions of ``footfall.client.body``. A waist tracker that sits higher makes the
avatar taller (pelvis markers at the iliac spines add about 0.1 m of waist
height, 0.19 m of body height); a headset above and before the head joint
makes its trunk longer.

Pure numpy in, dataclass out: no I/O.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cache

import numpy as np

from footfall.client.tracking import HEAD, PELVIS, TrackingFrame

UPRIGHT_LEAN_RAD = math.radians(20.0)
"""Largest lean of the waist-to-head line from vertical for a sample to count as upright."""
UPRIGHT_PERCENTILE = 95.0
"""Percentile of the upright samples' waist heights and torso lengths that is measured."""
MIN_UPRIGHT_SAMPLES = 30
"""Fewest upright samples a measurement needs (0.3 s at 100 Hz)."""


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


def measure_frames(frames: Sequence[TrackingFrame], ground_z: float = 0.0) -> BodyMeasurement:
    """``measure_body`` over tracking frames (their waist and head positions).

    Raises:
        ValueError: as ``measure_body``; no frames.
    """
    if len(frames) == 0:
        raise ValueError("body size: no tracking frames to measure")
    positions = np.stack([frame.positions for frame in frames])
    return measure_body(positions[:, PELVIS], positions[:, HEAD], ground_z)
