"""Plausible synthetic scenes: walking stick figures for tests, benchmarks and demos.

Each avatar is a 19-segment stick figure (pelvis, spine, head, arms, legs with
feet and toes) walking on a circle with a simple periodic gait: the joint
angles are sinusoids of the gait phase and a small forward kinematics turns
them into segment origins and orientations. Feet, ZMP, support polygon, plan
and metrics are filled consistently enough to exercise every overlay. It is a
picture generator, not a model of balance.

Frames and units: world frame, SI units, z up, ground at z = 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial import ConvexHull

from footfall.state import AvatarState, FootState, SceneState, Skeleton, StepPlanState
from footfall.viewer.geometry import (
    PALETTE,
    quaternion_from_axis_angle,
    quaternion_multiply,
    rotate_vectors,
)


@dataclass(frozen=True)
class _SegmentSpec:
    name: str
    parent: int
    joint: tuple[float, float, float]  # origin in the parent frame, in body heights
    distal: tuple[float, float, float]  # distal end in the segment frame, in body heights
    radius: float  # in body heights
    mass_fraction: float


_SEGMENTS: tuple[_SegmentSpec, ...] = (
    _SegmentSpec("pelvis", -1, (0.0, 0.0, 0.0), (0.0, 0.0, 0.08), 0.060, 0.14),
    _SegmentSpec("abdomen", 0, (0.0, 0.0, 0.08), (0.0, 0.0, 0.10), 0.055, 0.14),
    _SegmentSpec("chest", 1, (0.0, 0.0, 0.10), (0.0, 0.0, 0.12), 0.062, 0.22),
    _SegmentSpec("neck", 2, (0.0, 0.0, 0.12), (0.0, 0.0, 0.04), 0.025, 0.01),
    _SegmentSpec("head", 3, (0.0, 0.0, 0.04), (0.0, 0.0, 0.09), 0.055, 0.07),
    _SegmentSpec("left_upper_arm", 2, (0.0, 0.11, 0.10), (0.0, 0.0, -0.17), 0.025, 0.03),
    _SegmentSpec("left_forearm", 5, (0.0, 0.0, -0.17), (0.0, 0.0, -0.15), 0.021, 0.02),
    _SegmentSpec("left_hand", 6, (0.0, 0.0, -0.15), (0.0, 0.0, -0.06), 0.022, 0.01),
    _SegmentSpec("right_upper_arm", 2, (0.0, -0.11, 0.10), (0.0, 0.0, -0.17), 0.025, 0.03),
    _SegmentSpec("right_forearm", 8, (0.0, 0.0, -0.17), (0.0, 0.0, -0.15), 0.021, 0.02),
    _SegmentSpec("right_hand", 9, (0.0, 0.0, -0.15), (0.0, 0.0, -0.06), 0.022, 0.01),
    _SegmentSpec("left_thigh", 0, (0.0, 0.055, 0.0), (0.0, 0.0, -0.245), 0.036, 0.10),
    _SegmentSpec("left_shank", 11, (0.0, 0.0, -0.245), (0.0, 0.0, -0.245), 0.028, 0.045),
    _SegmentSpec("left_foot", 12, (0.0, 0.0, -0.245), (0.074, 0.0, -0.039), 0.018, 0.012),
    _SegmentSpec("left_toes", 13, (0.074, 0.0, -0.039), (0.042, 0.0, 0.0), 0.014, 0.003),
    _SegmentSpec("right_thigh", 0, (0.0, -0.055, 0.0), (0.0, 0.0, -0.245), 0.036, 0.10),
    _SegmentSpec("right_shank", 15, (0.0, 0.0, -0.245), (0.0, 0.0, -0.245), 0.028, 0.045),
    _SegmentSpec("right_foot", 16, (0.0, 0.0, -0.245), (0.074, 0.0, -0.039), 0.018, 0.012),
    _SegmentSpec("right_toes", 17, (0.074, 0.0, -0.039), (0.042, 0.0, 0.0), 0.014, 0.003),
)
SEGMENT_COUNT = len(_SEGMENTS)
HIP_HEIGHT = 0.53
"""Pelvis origin (hip centre) height, in body heights."""
STEP_FREQUENCY_HZ = 0.9
"""Gait cycles per second (two steps each)."""
SOLE_LENGTH = 0.15
SOLE_WIDTH = 0.055
"""Sole size, in body heights."""

_Y = np.array([0.0, 1.0, 0.0])
_X = np.array([1.0, 0.0, 0.0])
_Z = np.array([0.0, 0.0, 1.0])


def stick_figure_skeleton(
    height_m: float = 1.75,
    mass_kg: float = 70.0,
    colour: tuple[float, float, float] = (0.9, 0.3, 0.25),
) -> Skeleton:
    """The skeleton of a synthetic stick figure.

    Args:
        height_m: Body height, m (> 0).
        mass_kg: Body mass, kg (> 0).
        colour: RGB in [0, 1].
    """
    if not height_m > 0.0:
        raise ValueError(f"height_m: expected > 0, got {height_m}")
    if not mass_kg > 0.0:
        raise ValueError(f"mass_kg: expected > 0, got {mass_kg}")
    distal = height_m * np.array([spec.distal for spec in _SEGMENTS])
    fractions = np.array([spec.mass_fraction for spec in _SEGMENTS])
    return Skeleton(
        segment_names=tuple(spec.name for spec in _SEGMENTS),
        parents=tuple(spec.parent for spec in _SEGMENTS),
        distal_offsets=distal,
        radii=height_m * np.array([spec.radius for spec in _SEGMENTS]),
        lengths=np.linalg.norm(distal, axis=1),
        masses=mass_kg * fractions / fractions.sum(),
        joint_names=tuple(f"{spec.name}_pitch" for spec in _SEGMENTS),
        height_m=height_m,
        mass_kg=mass_kg,
        colour=colour,
    )


def _pose(
    root: np.ndarray, yaw: np.ndarray, phase: np.ndarray, height_m: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Forward kinematics of ``N`` figures at once.

    Returns:
        ``(N, S, 3)`` segment origins, ``(N, S, 4)`` orientations and ``(N, S)``
        joint pitch angles.
    """
    count = len(root)
    angles = np.zeros((count, SEGMENT_COUNT))
    swing = np.sin(phase)
    angles[:, 11] = -0.45 * swing  # left hip flexion (negative pitch swings forward)
    angles[:, 15] = 0.45 * swing
    angles[:, 12] = 0.6 * np.clip(np.sin(phase - 1.2), 0.0, None)  # knees bend back
    angles[:, 16] = 0.6 * np.clip(np.sin(phase + math.pi - 1.2), 0.0, None)
    angles[:, 13] = -(angles[:, 11] + angles[:, 12])  # keep the feet near flat
    angles[:, 17] = -(angles[:, 15] + angles[:, 16])
    angles[:, 5] = 0.35 * swing  # arms swing against the legs
    angles[:, 8] = -0.35 * swing
    angles[:, 6] = -0.3 - 0.15 * np.abs(swing)  # elbows bend forward
    angles[:, 9] = -0.3 - 0.15 * np.abs(swing)
    angles[:, 2] = 0.04 * np.sin(2.0 * phase)
    positions = np.zeros((count, SEGMENT_COUNT, 3))
    orientations = np.zeros((count, SEGMENT_COUNT, 4))
    heading = quaternion_from_axis_angle(_Z, yaw)
    bob = 0.012 * np.cos(2.0 * phase)
    for index, spec in enumerate(_SEGMENTS):
        local = quaternion_from_axis_angle(_Y, angles[:, index])
        if spec.parent < 0:
            orientations[:, index] = quaternion_multiply(heading, local)
            positions[:, index] = root + (bob * height_m)[:, None] * _Z
            continue
        parent_q = orientations[:, spec.parent]
        joint = height_m[:, None] * np.asarray(spec.joint)
        positions[:, index] = positions[:, spec.parent] + rotate_vectors(parent_q, joint)
        orientations[:, index] = quaternion_multiply(parent_q, local)
    return positions, orientations, angles


def _sole_corners(centre: np.ndarray, yaw: float, length: float, width: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    half = np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]]) * 0.5 * np.array([length, width])
    rotation = np.array([[c, -s], [s, c]])
    return centre[:2] + half @ rotation.T


def walking_avatars(
    users: list[str],
    skeletons: list[Skeleton],
    centres: np.ndarray,
    time_s: float,
    *,
    circle_radius_m: float = 0.8,
) -> list[AvatarState]:
    """Avatar states of figures walking on circles at time ``time_s``.

    Args:
        users: User names.
        skeletons: Their skeletons (from ``stick_figure_skeleton``).
        centres: ``(N, 2)`` circle centres, m.
        time_s: Time, s.
        circle_radius_m: Radius of each walking circle, m (0 to walk on the spot).
    """
    count = len(users)
    if len(skeletons) != count or np.shape(centres) != (count, 2):
        raise ValueError(
            f"skeletons, centres: expected {count} skeletons and ({count}, 2) centres, "
            f"got {len(skeletons)} and {np.shape(centres)}"
        )
    if count == 0:
        return []
    height = np.array([skeleton.height_m for skeleton in skeletons])
    offset = np.arange(count) * 0.7
    speed_rad_s = 0.35
    angle = speed_rad_s * time_s + offset
    root = np.zeros((count, 3))
    root[:, 0] = centres[:, 0] + circle_radius_m * np.cos(angle)
    root[:, 1] = centres[:, 1] + circle_radius_m * np.sin(angle)
    root[:, 2] = HIP_HEIGHT * height
    yaw = angle + 0.5 * math.pi
    phase = 2.0 * math.pi * STEP_FREQUENCY_HZ * time_s + 1.3 * offset
    positions, orientations, angles = _pose(root, yaw, phase, height)
    states = []
    for k, user in enumerate(users):
        h = float(height[k])
        feet = []
        for foot_index, foot_phase in ((13, phase[k]), (17, phase[k] + math.pi)):
            ankle = positions[k, foot_index]
            centre = ankle + rotate_vectors(orientations[k, 0], np.array([0.05 * h, 0.0, 0.0]))
            centre = np.array([centre[0], centre[1], 0.0])
            feet.append(FootState(centre, float(yaw[k]), bool(math.cos(foot_phase) >= -0.2)))
        contact = [foot for foot in feet if foot.in_contact]
        corners = np.concatenate(
            [_sole_corners(f.position, f.yaw, SOLE_LENGTH * h, SOLE_WIDTH * h) for f in contact]
        )
        polygon = corners[ConvexHull(corners).vertices]
        com = root[k] + np.array([0.0, 0.0, 0.1 * h])
        lean = 0.9 * (0.5 * (feet[0].position + feet[1].position)[:2] - com[:2])
        wobble = 0.06 * h * np.array([math.cos(3.1 * phase[k]), math.sin(2.3 * phase[k])])
        zmp = np.array([*(com[:2] + lean + wobble), 0.0])
        swing = 0 if not feet[0].in_contact else 1
        heading = np.array([math.cos(yaw[k]), math.sin(yaw[k]), 0.0])
        landing = feet[1 - swing].position + heading * 0.35 * h
        states.append(
            AvatarState(
                user=user,
                session_id=f"synthetic-{k}",
                sequence=int(round(time_s * 100.0)),
                tracking_time_s=time_s,
                send_time_s=time_s,
                method="cps",
                root_position=root[k].copy(),
                root_orientation=orientations[k, 0].copy(),
                joint_angles=angles[k].copy(),
                segment_positions=positions[k],
                segment_orientations=orientations[k],
                feet=(feet[0], feet[1]),
                com_tracked=root[k].copy(),
                com_body=com,
                zmp=zmp,
                support_polygon=polygon,
                plan=StepPlanState(
                    status="feasible",
                    swing_foot=("left", "right")[swing],
                    landing=landing,
                    duration_s=0.3,
                    alpha=0.5,
                    omega_i=3.3,
                    region_index=0,
                ),
                metrics={
                    "contact_stability": round(0.9 + 0.1 * math.cos(0.1 * time_s + k), 3),
                    "steps": float(int(2.0 * STEP_FREQUENCY_HZ * time_s)),
                },
            )
        )
    return states


def grid_centres(count: int, spacing_m: float = 2.6) -> np.ndarray:
    """``(count, 2)`` centres on a square grid around the origin, m."""
    side = max(1, math.ceil(math.sqrt(count)))
    index = np.arange(count)
    centres = np.stack((index % side, index // side), axis=1).astype(float)
    return (centres - 0.5 * (side - 1)) * spacing_m


def synthetic_scene(avatars: int, time_s: float = 0.0, sequence: int = 0) -> SceneState:
    """A scene of ``avatars`` figures walking on a grid of circles.

    Users are ``user00``, ``user01``, ...; heights vary from 1.55 m to 1.95 m;
    colours come from ``footfall.viewer.geometry.PALETTE``.

    Args:
        avatars: Number of avatars (>= 0).
        time_s: Scene time, s; also the scene's ``server_time_s``.
        sequence: Scene sequence number.
    """
    if avatars < 0:
        raise ValueError(f"avatars: expected >= 0, got {avatars}")
    users = [f"user{k:02d}" for k in range(avatars)]
    skeletons = [
        stick_figure_skeleton(1.55 + 0.4 * ((7 * k) % 11) / 10.0, colour=PALETTE[k % len(PALETTE)])
        for k in range(avatars)
    ]
    states = walking_avatars(users, skeletons, grid_centres(avatars), time_s)
    return SceneState(
        server_time_s=time_s,
        sequence=sequence,
        avatars={state.user: state for state in states},
        skeletons=dict(zip(users, skeletons, strict=True)),
    )
