"""Pose and target factories shared by the body tests (not a test module)."""

from __future__ import annotations

import numpy as np

from footfall.client.body import Body, BodyTargets
from footfall.client.body.kinematics import KinematicState
from footfall.client.body.rotations import quaternion_from_matrix, yaw_of
from footfall.client.body.skeleton import SEGMENT_INDEX, BodyModel
from footfall.state import FootState

NAN3 = np.full(3, np.nan)
NAN4 = np.full(4, np.nan)


def standing_targets(
    body: Body,
    *,
    waist: tuple[float, float, float] | None = None,
    yaw: float = 0.0,
    feet_apart_m: float | None = None,
    left_foot: tuple[float, float] | None = None,
    right_foot: tuple[float, float] | None = None,
    left_yaw: float | None = None,
    right_yaw: float | None = None,
) -> BodyTargets:
    """Waist and feet only (head and hands not given), upright pelvis with heading ``yaw``."""
    model = body.model
    half = (
        model.joint_offsets[SEGMENT_INDEX["left_thigh"], 1]
        if feet_apart_m is None
        else (0.5 * feet_apart_m)
    )
    rest = model.rest_pose()
    position = np.array(waist) if waist is not None else np.array([0.0, 0.0, rest[2] - 0.03])
    heading = np.array([np.cos(yaw), np.sin(yaw)])
    left = np.array([-heading[1], heading[0]])

    def foot(offset: tuple[float, float] | None, side: float) -> np.ndarray:
        if offset is None:
            xy = position[:2] + side * half * left
        else:
            xy = np.array(offset, dtype=float)
        return np.array([xy[0], xy[1], 0.0])

    quaternion = np.array([np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)])
    return BodyTargets(
        waist_position=position,
        waist_orientation=quaternion,
        head_position=NAN3,
        head_orientation=NAN4,
        left_hand_position=NAN3,
        left_hand_orientation=NAN4,
        right_hand_position=NAN3,
        right_hand_orientation=NAN4,
        left_foot=FootState(foot(left_foot, 1.0), yaw if left_yaw is None else left_yaw, True),
        right_foot=FootState(foot(right_foot, -1.0), yaw if right_yaw is None else right_yaw, True),
    )


def targets_from_state(
    body: Body, state: KinematicState, feet: tuple[FootState, FootState] | None = None
) -> BodyTargets:
    """Targets read off a kinematic state: exactly reachable by construction."""
    index = SEGMENT_INDEX
    rotations, positions = state.rotations, state.positions

    def quaternion(name: str) -> np.ndarray:
        return quaternion_from_matrix(rotations[index[name]])

    if feet is None:
        soles = body.kinematics.points(
            state, np.array([index["left_foot"], index["right_foot"]]), body._sole_local
        )
        feet = (
            FootState(soles[0], float(yaw_of(rotations[index["left_foot"]])), True),
            FootState(soles[1], float(yaw_of(rotations[index["right_foot"]])), True),
        )
    return BodyTargets(
        waist_position=positions[index["pelvis"]],
        waist_orientation=quaternion("pelvis"),
        head_position=positions[index["head"]],
        head_orientation=quaternion("head"),
        left_hand_position=positions[index["left_hand"]],
        left_hand_orientation=quaternion("left_hand"),
        right_hand_position=positions[index["right_hand"]],
        right_hand_orientation=quaternion("right_hand"),
        left_foot=feet[0],
        right_foot=feet[1],
    )


def random_upper_body_q(
    model: BodyModel, rng: np.random.Generator, spine_fraction: float = 0.3
) -> np.ndarray:
    """A random reachable pose: random root, moderate spine, arms in the middle of their ranges.

    Legs are left at rest (the feet targets come separately); clavicles at rest.
    """
    q = model.rest_pose()
    q[0:2] = rng.uniform(-1.0, 1.0, 2)
    q[2] -= rng.uniform(0.06, 0.25)
    q[3] = rng.uniform(-np.pi, np.pi)
    q[4:6] = rng.uniform(-0.1, 0.1, 2)
    for segment in ("abdomen", "thorax", "neck", "head"):
        for dof in model.slot_dof[SEGMENT_INDEX[segment]]:
            half = spine_fraction * 0.5 * (model.upper[dof] - model.lower[dof])
            q[dof] = rng.uniform(max(model.lower[dof], -half), min(model.upper[dof], half))
    for side in ("left", "right"):
        for segment in ("upper_arm", "forearm", "hand"):
            for dof in model.slot_dof[SEGMENT_INDEX[f"{side}_{segment}"]]:
                if dof >= 0:
                    q[dof] = model.lower[dof] + (model.upper[dof] - model.lower[dof]) * rng.uniform(
                        0.3, 0.7
                    )
    return q


def feet_under_hips(
    body: Body, state: KinematicState, rng: np.random.Generator
) -> tuple[FootState, FootState]:
    """Flat stance feet near below the hips of ``state``, yaw near the pelvis heading."""
    index = SEGMENT_INDEX
    yaw = float(yaw_of(state.rotations[index["pelvis"]]))
    heading = np.array([np.cos(yaw), np.sin(yaw)])
    left = np.array([-heading[1], heading[0]])
    feet = []
    for side, sign in (("left", 1.0), ("right", -1.0)):
        hip = state.positions[index[f"{side}_thigh"], :2]
        xy = hip + rng.uniform(-0.12, 0.12) * heading + sign * rng.uniform(0.0, 0.08) * left
        feet.append(FootState(np.array([xy[0], xy[1], 0.0]), yaw + rng.uniform(-0.25, 0.25), True))
    return feet[0], feet[1]


def random_solved_poses(body: Body, count: int, seed: int) -> list:
    """``count`` solved poses of random upper bodies with the feet under the hips (export tests)."""
    rng = np.random.default_rng(seed)
    poses = []
    for _ in range(count):
        state = body.kinematics.forward(random_upper_body_q(body.model, rng))
        poses.append(body.solve(targets_from_state(body, state, feet_under_hips(body, state, rng))))
    return poses
