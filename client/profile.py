"""An operator's body profile: sizes, tracker offsets, mass; and its JSON file.

A profile is what calibration measured (``footfall.client.calibration``) or what
the flags gave, kept so that an operator is calibrated once: ``--save-profile
ann.json`` writes it, ``--profile ann.json`` reads it (client, reconstruct,
eval). The file format is documented in docs/inputs.md and checked here: a
bad or foreign file is refused with one line saying what is wrong.

Tracker offsets are where each tracker sits in the frame of the segment it is
strapped to, measured from the joint the avatar puts on it (frames of
``footfall.client.tracking``: x forward, y left, z up for an upright operator;
hands in the palms-down T-pose frame, x to the thumb, z to the back of the
hand, y distal for the left hand). The joints are the head joint (top of the
neck), the wrists and the mid-hip joint centre. The right hand's offset is the
left's mirrored (y -> -y), which is the same physical place on the other hand.

Pure data and JSON text: no numpy beyond applying offsets.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field, replace
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np

from footfall.client.body import scalar
from footfall.client.options import MAX_OFFSET_M
from footfall.client.sources.rotations import matrix_from_quaternion, yaw_from_quaternion
from footfall.client.tracking import HEAD, LEFT_HAND, PELVIS, RIGHT_HAND

PROFILE_FORMAT = "footfall-profile"
"""Value of the ``format`` key of a profile file."""
PROFILE_VERSION = 1
"""Version of the profile file format this code writes and reads."""

Offset = tuple[float, float, float]


def _offset(name: str, value: object) -> Offset:
    """A checked ``(x, y, z)`` offset in m."""
    try:
        x, y, z = (float(c) for c in value)  # type: ignore[attr-defined]
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected three numbers (x, y, z) in m, got {value!r}") from None
    if not all(math.isfinite(c) and abs(c) <= MAX_OFFSET_M for c in (x, y, z)):
        raise ValueError(
            f"{name}: expected three finite offsets within {MAX_OFFSET_M} m, got {value!r}"
        )
    return (x, y, z)


@dataclass(frozen=True)
class TrackerOffsets:
    """Where the trackers sit on their segments, m (see the module docstring for frames).

    Attributes:
        head_m: Head tracker from the head joint, in the head frame: a headset
            sits in front of and above it.
        hand_m: Left hand tracker from the left wrist, in the left hand frame; the
            right hand's is this mirrored (y -> -y). A controller held in the fist
            is distal of the wrist and on the palm side.
        waist_m: Waist tracker from the mid-hip joint centre, in the pelvis frame:
            a belt tracker sits behind and above it.
    """

    head_m: Offset = (0.0, 0.0, 0.0)
    hand_m: Offset = (0.0, 0.0, 0.0)
    waist_m: Offset = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        for name in ("head_m", "hand_m", "waist_m"):
            object.__setattr__(self, name, _offset(name, getattr(self, name)))

    @property
    def any(self) -> bool:
        """Whether any offset is non-zero."""
        return any(c != 0.0 for c in (*self.head_m, *self.hand_m, *self.waist_m))

    def local(self) -> np.ndarray:
        """``(4, 3)`` offsets of ``footfall.client.tracking.TRACKED_PARTS`` in their frames, m."""
        offsets = np.zeros((4, 3))
        offsets[HEAD] = self.head_m
        offsets[LEFT_HAND] = self.hand_m
        offsets[RIGHT_HAND] = (self.hand_m[0], -self.hand_m[1], self.hand_m[2])
        offsets[PELVIS] = self.waist_m
        return offsets


RECORDED_JOINTS = TrackerOffsets()
"""Offsets of a recording whose columns are the joints themselves (mocap files, BVH)."""
VR_TRACKERS = TrackerOffsets(head_m=(0.08, 0.0, 0.10), hand_m=(0.0, 0.07, -0.03),
                             waist_m=(-0.10, 0.0, 0.08))  # fmt: skip
"""Offsets of typical VR kit (live sources): a headset about 0.08 m before and 0.10 m above
the head joint, a controller held in the fist 0.07 m distal of the wrist on the palm side,
a belt tracker at the back 0.10 m behind and 0.08 m above the hip joint centres (round
figures of the usual anatomy; set the flags, or calibrate, for other kit)."""


def joint_positions(
    positions: np.ndarray, orientations: np.ndarray, offsets: TrackerOffsets
) -> np.ndarray:
    """The joints under the trackers: ``tracker - R_tracker offset`` (world frame, m).

    Args:
        positions: ``(..., 4, 3)`` tracker positions of ``TRACKED_PARTS``, m (NaN untracked).
        orientations: ``(..., 4, 4)`` their quaternions (NaN where not given).
        offsets: The tracker offsets.

    Returns:
        ``(..., 4, 3)`` joint positions. Where a tracker's orientation is not
        given, its offset is turned by the heading of the pelvis's orientation
        (else the head's), or left unturned about z when neither is given:
        the trackers' usual placement on an upright operator.
    """
    positions = np.asarray(positions, dtype=float)
    if not offsets.any:
        return positions.copy()
    orientations = np.asarray(orientations, dtype=float)
    if positions.shape == (4, 3):
        return _frame_joints(positions, orientations, offsets)
    given = np.isfinite(orientations).all(axis=-1)
    if not given.all():  # the heading of the pelvis (else the head), as a quaternion about z
        yaw_source = np.where(
            given[..., PELVIS, None], orientations[..., PELVIS, :], orientations[..., HEAD, :]
        )
        known = np.isfinite(yaw_source).all(axis=-1)
        half = 0.5 * np.where(known, yaw_from_quaternion(np.nan_to_num(yaw_source)), 0.0)
        zero = np.zeros_like(half)
        heading = np.stack([np.cos(half), zero, zero, np.sin(half)], axis=-1)
        orientations = np.where(given[..., None], orientations, heading[..., None, :])
    rotations = matrix_from_quaternion(orientations)
    return positions - (rotations @ _local(offsets)[..., None])[..., 0]


def _frame_joints(
    positions: np.ndarray, orientations: np.ndarray, offsets: TrackerOffsets
) -> np.ndarray:
    """``joint_positions`` of one frame, in plain floats.

    The avatar's tick: four parts cost about a tenth as floats as they do as
    small arrays. The same rules as the vectorized path (tests check they agree).
    """
    quaternions = orientations.tolist()
    finite = [all(math.isfinite(c) for c in q) for q in quaternions]
    heading = [1.0, 0.0, 0.0, 0.0]
    if not all(finite):
        source = quaternions[PELVIS] if finite[PELVIS] else quaternions[HEAD]
        yaw = 0.0
        if finite[PELVIS] or finite[HEAD]:
            w, x, y, z = source
            yaw = math.atan2(2.0 * (x * y + w * z), 1.0 - 2.0 * (y * y + z * z))
        heading = [math.cos(0.5 * yaw), 0.0, 0.0, math.sin(0.5 * yaw)]
    joints = positions.copy()
    for part, offset in enumerate(_local(offsets).tolist()):
        rotation = scalar.from_quaternion(*(quaternions[part] if finite[part] else heading))
        joints[part] -= scalar.apply(rotation, (offset[0], offset[1], offset[2]))
    return joints


@cache
def _local(offsets: TrackerOffsets) -> np.ndarray:
    """``offsets.local()``, built once per offsets (read-only)."""
    local = offsets.local()
    local.flags.writeable = False
    return local


@dataclass(frozen=True)
class BodyProfile:
    """One operator's body, as calibration measured it or the flags gave it.

    Attributes:
        height_m: Standing height of the body model, m.
        mass_kg: Body mass, kg.
        torso_length_m: Mid-hip joint centre to head joint, upright, m (None: the
            anthropometric table's for the height).
        arm_length_m: Shoulder to wrist joint centre of the straight arm, m (None:
            the table's).
        shoulder_width_m: Between the shoulder joint centres, m (None: the table's).
        offsets: Where the trackers sit on their segments.
        notes: What was measured and how (free text lines, kept in the file).
    """

    height_m: float = 1.75
    mass_kg: float = 70.0
    torso_length_m: float | None = None
    arm_length_m: float | None = None
    shoulder_width_m: float | None = None
    offsets: TrackerOffsets = field(default_factory=TrackerOffsets)
    notes: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        _checked("height_m", self.height_m, 0.5, 2.5)
        _checked("mass_kg", self.mass_kg, 10.0, 300.0)
        for name, low, high in (
            ("torso_length_m", 0.2, 1.2),
            ("arm_length_m", 0.2, 1.2),
            ("shoulder_width_m", 0.1, 0.8),
        ):
            value = getattr(self, name)
            if value is not None:
                _checked(name, value, low, high)
        if not isinstance(self.offsets, TrackerOffsets):
            raise ValueError(
                f"offsets: expected TrackerOffsets, got {type(self.offsets).__name__}"
            )

    def describe(self) -> str:
        """One line for a log or a terminal."""

        def length(value: float | None) -> str:
            return "table" if value is None else f"{value:.3f} m"

        def offset(value: Offset) -> str:
            return "(" + ", ".join(f"{c:+.3f}" for c in value) + ") m"

        return (
            f"height {self.height_m:.3f} m, torso {length(self.torso_length_m)}, "
            f"arm {length(self.arm_length_m)}, shoulders {length(self.shoulder_width_m)}, "
            f"mass {self.mass_kg:g} kg; offsets head {offset(self.offsets.head_m)}, "
            f"hand {offset(self.offsets.hand_m)}, waist {offset(self.offsets.waist_m)}"
        )

    def sizes(self) -> dict[str, float | None]:
        """Height, torso, arm, shoulder width (m) and mass (kg), for reports."""
        return {
            "height_m": self.height_m,
            "torso_length_m": self.torso_length_m,
            "arm_length_m": self.arm_length_m,
            "shoulder_width_m": self.shoulder_width_m,
            "mass_kg": self.mass_kg,
        }

    def to_json(self) -> dict[str, Any]:
        """The file's content (``save_profile`` writes it)."""
        return {
            "format": PROFILE_FORMAT,
            "version": PROFILE_VERSION,
            "height_m": self.height_m,
            "mass_kg": self.mass_kg,
            "torso_length_m": self.torso_length_m,
            "arm_length_m": self.arm_length_m,
            "shoulder_width_m": self.shoulder_width_m,
            "offsets": {
                "head_m": list(self.offsets.head_m),
                "hand_m": list(self.offsets.hand_m),
                "waist_m": list(self.offsets.waist_m),
            },
            "notes": list(self.notes),
        }

    @classmethod
    def from_json(cls, document: object) -> BodyProfile:
        """A profile from a file's parsed content.

        Raises:
            ValueError: not a footfall profile, another version, a missing or
                unknown key, or a value out of range (one line saying which).
        """
        if not isinstance(document, dict) or document.get("format") != PROFILE_FORMAT:
            raise ValueError(f"not a footfall profile (no \"format\": \"{PROFILE_FORMAT}\")")
        if document.get("version") != PROFILE_VERSION:
            raise ValueError(
                f"profile version {document.get('version')!r}, this footfall reads "
                f"version {PROFILE_VERSION}"
            )
        known = {"format", "version", "height_m", "mass_kg", "torso_length_m", "arm_length_m",
                 "shoulder_width_m", "offsets", "notes"}  # fmt: skip
        unknown = sorted(set(document) - known)
        if unknown:
            raise ValueError(f"unknown profile key {unknown[0]!r}")
        if "height_m" not in document:
            raise ValueError("the profile has no height_m")
        offsets = document.get("offsets", {})
        if not isinstance(offsets, dict):
            raise ValueError(f"offsets: expected an object, got {offsets!r}")
        unknown = sorted(set(offsets) - {"head_m", "hand_m", "waist_m"})
        if unknown:
            raise ValueError(f"unknown offset {unknown[0]!r}")
        notes = document.get("notes", [])
        if not isinstance(notes, list) or not all(isinstance(line, str) for line in notes):
            raise ValueError("notes: expected a list of strings")

        def number(name: str, optional: bool) -> float | None:
            value = document.get(name)
            if value is None and optional:
                return None
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise ValueError(f"{name}: expected a number, got {value!r}")
            return float(value)

        height = number("height_m", optional=False)
        mass = number("mass_kg", optional=True)
        assert height is not None
        return cls(
            height_m=height,
            mass_kg=70.0 if mass is None else mass,
            torso_length_m=number("torso_length_m", optional=True),
            arm_length_m=number("arm_length_m", optional=True),
            shoulder_width_m=number("shoulder_width_m", optional=True),
            offsets=TrackerOffsets(**{name: tuple(value) for name, value in offsets.items()}),
            notes=tuple(notes),
        )

    def with_offsets(self, offsets: TrackerOffsets) -> BodyProfile:
        """A copy with other tracker offsets."""
        return replace(self, offsets=offsets)


def _checked(name: str, value: object, low: float, high: float) -> None:
    if isinstance(value, bool) or not isinstance(value, int | float) or not (
        math.isfinite(value) and low <= value <= high
    ):
        raise ValueError(f"{name}: expected a number in [{low:g}, {high:g}], got {value!r}")


def save_profile(path: str | Path, profile: BodyProfile) -> None:
    """Write ``profile`` as JSON to ``path`` (parent folders made)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(profile.to_json(), indent=2) + "\n")


def load_profile(path: str | Path) -> BodyProfile:
    """Read a profile file.

    Raises:
        ValueError: unreadable, not JSON, or not a valid profile; the message
            names the file and says what is wrong in one line.
    """
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as error:
        raise ValueError(f"{path}: cannot read the profile ({error.strerror or error})") from None
    try:
        document = json.loads(text)
    except ValueError as error:
        raise ValueError(f"{path}: not JSON ({error})") from None
    try:
        return BodyProfile.from_json(document)
    except (TypeError, ValueError) as error:
        raise ValueError(f"{path}: {error}") from None
