"""Plausible ``Skeleton`` and ``AvatarState`` objects for network tests.

A test double for the avatar (contract G): the network code only needs
objects of the right shapes with believable values, not a balanced body.
"""

from __future__ import annotations

import time

import numpy as np

from footfall.state import AvatarState, FootState, Skeleton, StepPlanState

SEGMENTS: tuple[str, ...] = (
    "pelvis",
    "torso",
    "head",
    "left_upper_arm",
    "left_forearm",
    "right_upper_arm",
    "right_forearm",
    "left_thigh",
    "left_shank",
    "left_foot",
    "right_thigh",
    "right_shank",
    "right_foot",
)
PARENTS: tuple[int, ...] = (-1, 0, 1, 1, 3, 1, 5, 0, 7, 8, 0, 10, 11)
JOINTS: tuple[str, ...] = tuple(
    f"{segment}_{axis}" for segment in SEGMENTS[1:] for axis in ("x", "y", "z")
)


def make_skeleton(height_m: float = 1.75, colour=(0.8, 0.3, 0.2)) -> Skeleton:
    """A 13-segment skeleton scaled with ``height_m``."""
    count = len(SEGMENTS)
    rng = np.random.default_rng(1)
    offsets = np.zeros((count, 3))
    offsets[:, 2] = -height_m * rng.uniform(0.1, 0.3, count)
    lengths = np.linalg.norm(offsets, axis=1)
    return Skeleton(
        segment_names=SEGMENTS,
        parents=PARENTS,
        distal_offsets=offsets,
        radii=np.full(count, 0.05),
        lengths=lengths,
        masses=np.full(count, 70.0 / count),
        joint_names=JOINTS,
        height_m=height_m,
        mass_kg=70.0,
        colour=colour,
    )


def make_state(
    user: str = "alice",
    sequence: int = 0,
    *,
    session_id: str = "session-alice",
    seed: int = 0,
    send_time_s: float | None = None,
    skeleton: Skeleton | None = None,
) -> AvatarState:
    """A plausible avatar state of ``skeleton`` (default ``make_skeleton()``)."""
    skeleton = skeleton or make_skeleton()
    rng = np.random.default_rng(seed * 100003 + sequence)
    count = len(skeleton.segment_names)
    t = 0.01 * sequence
    root = np.array([np.cos(t), np.sin(t), 0.95])
    quaternions = rng.normal(size=(count, 4))
    quaternions /= np.linalg.norm(quaternions, axis=1, keepdims=True)
    left = FootState(
        position=root * [1, 1, 0] + [0, 0.1, 0], yaw=0.1, in_contact=True, roll_rad=0.25
    )
    right = FootState(
        position=root * [1, 1, 0] + [0, -0.1, 0], yaw=-0.1, in_contact=sequence % 2 == 0
    )
    return AvatarState(
        user=user,
        session_id=session_id,
        sequence=sequence,
        tracking_time_s=t,
        send_time_s=time.time() if send_time_s is None else send_time_s,
        method="cps",
        root_position=root,
        root_orientation=np.array([1.0, 0.0, 0.0, 0.0]),
        joint_angles=rng.uniform(-1, 1, len(skeleton.joint_names)),
        segment_positions=root + rng.uniform(-0.5, 0.5, (count, 3)),
        segment_orientations=quaternions,
        feet=(left, right),
        com_tracked=root.copy(),
        com_body=root + [0.0, 0.0, 0.02],
        zmp=root * [1, 1, 0],
        support_polygon=np.array([[0.1, 0.1], [-0.1, 0.1], [-0.1, -0.1], [0.1, -0.1]]) + root[:2],
        plan=StepPlanState(
            status="feasible",
            swing_foot="right",
            landing=np.array([0.3, -0.1, 0.0]),
            duration_s=0.4,
            alpha=0.5,
            omega_i=3.2,
            region_index=2,
        ),
        metrics={"contact_stability": 0.97, "steps": float(sequence // 50)},
        sample_time_s=time.time() - 0.002,
    )
