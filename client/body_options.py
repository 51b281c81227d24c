"""The body flags of client, reconstruct and eval, resolved into a ``BodyProfile``.

``footfall.client.options.add_body_arguments`` declares the flags; this turns
them into the operator's body: a profile file (``--profile``), a fixed height
(``--height M``), or a measurement of the tracked operator (the default,
``footfall.client.calibration``), with the tracker offsets of the flags, else of
the file, else the source's usual ones (``default_offsets``).
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from dataclasses import replace

from footfall.client.calibration import Calibration, calibrate_frames
from footfall.client.options import AUTO_HEIGHT
from footfall.client.profile import (
    RECORDED_JOINTS,
    VR_TRACKERS,
    BodyProfile,
    TrackerOffsets,
    load_profile,
    save_profile,
)
from footfall.client.tracking import TrackingFrame

LIVE_SCHEMES: tuple[str, ...] = ("dtrack://", "natnet://")
"""Sources whose trackers are worn VR kit (``VR_TRACKERS`` offsets by default)."""


def default_offsets(source: str) -> TrackerOffsets:
    """The usual tracker offsets of a source: VR kit for live tracking, none for recordings.

    Recordings (CSV, BVH, C3D) and synthetic motions give the joints themselves.
    """
    return VR_TRACKERS if source.startswith(LIVE_SCHEMES) else RECORDED_JOINTS


def wants_measurement(args: argparse.Namespace) -> bool:
    """Whether the flags ask for the operator to be measured (no profile, no fixed height)."""
    return args.profile is None and (args.height is None or args.height == AUTO_HEIGHT)


def _offsets(args: argparse.Namespace, base: TrackerOffsets) -> TrackerOffsets:
    return TrackerOffsets(
        head_m=args.head_offset or base.head_m,
        hand_m=args.hand_offset or base.hand_m,
        waist_m=args.waist_offset or base.waist_m,
    )


def given_profile(args: argparse.Namespace, source: str) -> BodyProfile:
    """The body the flags give without a measurement, or the prior of one.

    Raises:
        ValueError: both ``--profile`` and ``--height M``, an unreadable or invalid
            profile file, or a mass out of range (one line).
    """
    mass = args.mass
    if args.profile is not None:
        if args.height is not None:
            raise ValueError("--profile and --height: give one (the profile has a height)")
        profile = load_profile(args.profile)
        profile = profile.with_offsets(_offsets(args, profile.offsets))
        return profile if mass is None else replace(profile, mass_kg=mass)
    height = 1.75 if args.height is None or args.height == AUTO_HEIGHT else float(args.height)
    return BodyProfile(
        height_m=height,
        mass_kg=70.0 if mass is None else mass,
        offsets=_offsets(args, default_offsets(source)),
    )


def measure(
    args: argparse.Namespace,
    frames: Sequence[TrackingFrame],
    source: str,
    ground_z: float = 0.0,
) -> Calibration:
    """Measure the operator over ``frames`` with the flags' offsets and pose.

    Raises:
        ValueError: as ``footfall.client.calibration.measure_profile``.
    """
    prior = given_profile(args, source)
    return calibrate_frames(
        frames, prior.offsets, pose=args.calibrate, mass_kg=prior.mass_kg, ground_z=ground_z
    )


def save_if_asked(args: argparse.Namespace, profile: BodyProfile) -> str | None:
    """Write ``profile`` to ``--save-profile`` when given; the path written, or None."""
    path = getattr(args, "save_profile", None)
    if path is None:
        return None
    save_profile(path, profile)
    return str(path)
