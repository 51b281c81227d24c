"""Closed-form inverse kinematics of the limbs and the spine (the fast path of ``Body``).

Every function here is pure numpy and works on the *left* side: a right limb
is solved as the mirror image (``M p``, ``M R M`` with ``M = diag(1, -1, 1)``)
of a left one, which the joint conventions of ``client.body.skeleton`` make
exact. Limbs come in batches of two (left, mirrored right) so each numpy call
serves both. World frame, m, rad; rotations are segment-to-world matrices.
Results are joint angles clipped to the limits; the caller recomputes the
reached poses by forward kinematics, so a clipped angle shows as an error and
is never hidden.
"""

from __future__ import annotations

import numpy as np

from client.body.rotations import (
    elementary_rotations,
    euler_from_matrix,
    rotation_between,
)

PREFERRED_SUPINATION_RAD = 0.5
"""Forearm twist from the palms-down rest that the elbow swivel aims for, rad."""


def _normalize(vectors: np.ndarray) -> np.ndarray:
    norm = np.linalg.norm(vectors, axis=-1, keepdims=True)
    return vectors / np.maximum(norm, 1e-300)


def _perpendicular(vectors: np.ndarray, unit_axis: np.ndarray) -> np.ndarray:
    """Component of ``vectors`` perpendicular to ``unit_axis`` (both ``(N, 3)``)."""
    return vectors - np.sum(vectors * unit_axis, axis=-1, keepdims=True) * unit_axis


def _columns(x: np.ndarray, y: np.ndarray, z: np.ndarray) -> np.ndarray:
    return np.stack([x, y, z], axis=-1)


def two_bone(
    root: np.ndarray,
    target: np.ndarray,
    pole: np.ndarray,
    upper_length: float,
    lower_length: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Middle joint of a two-bone chain from its root to a target, bending toward a pole.

    The chain is straight toward the target when the target is out of reach and
    as folded as the bones allow when it is too close.

    Args:
        root: ``(N, 3)`` root joint positions (hip, shoulder), m.
        target: ``(N, 3)`` end joint targets (ankle, wrist), m.
        pole: ``(N, 3)`` direction the middle joint should point to (any length);
            only its part perpendicular to root->target counts.
        upper_length: Length of the root bone, m.
        lower_length: Length of the end bone, m.

    Returns:
        ``(middle (N, 3), end (N, 3), axis_unit (N, 3), bend_direction (N, 3))``:
        the middle joint, the end joint actually reached, the unit root->target
        direction and the unit perpendicular direction toward the pole.
    """
    offset = target - root
    distance = np.linalg.norm(offset, axis=-1)
    axis_unit = offset / np.maximum(distance, 1e-12)[:, None]
    reach = np.clip(
        distance,
        abs(upper_length - lower_length) + 1e-6,
        (upper_length + lower_length) * (1.0 - 1e-9),
    )
    bend = _perpendicular(pole, axis_unit)
    bend_norm = np.linalg.norm(bend, axis=-1)
    # A pole along the chain axis: any perpendicular will do (this is the caller's
    # job to avoid; here it only has to stay finite).
    fallback = _perpendicular(np.broadcast_to([0.0, 0.0, -1.0], bend.shape), axis_unit)
    fallback = np.where(
        (np.linalg.norm(fallback, axis=-1) < 1e-6)[:, None],
        _perpendicular(np.broadcast_to([1.0, 0.0, 0.0], bend.shape), axis_unit),
        fallback,
    )
    bend = np.where((bend_norm < 1e-9)[:, None], fallback, bend)
    bend = _normalize(bend)
    cos_root = (upper_length**2 + reach**2 - lower_length**2) / (2.0 * upper_length * reach)
    cos_root = np.clip(cos_root, -1.0, 1.0)
    sin_root = np.sqrt(1.0 - cos_root**2)
    middle = root + upper_length * (cos_root[:, None] * axis_unit + sin_root[:, None] * bend)
    end = root + reach[:, None] * axis_unit
    return middle, end, axis_unit, bend


def _joint_angles(local: np.ndarray, axes: tuple[int, int, int], signs: np.ndarray) -> np.ndarray:
    return euler_from_matrix(local, axes) / signs


def _rotations(axes: tuple[int, ...], signs: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """``(N, 3, 3)`` product of the elementary rotations of one joint for ``angles (N, k)``."""
    elementary = elementary_rotations(np.array(axes)[None, :], angles * signs)
    out = elementary[:, 0]
    for index in range(1, len(axes)):
        out = out @ elementary[:, index]
    return out


def solve_legs(
    pelvis_position: np.ndarray,
    pelvis_rotation: np.ndarray,
    hip_offset: np.ndarray,
    thigh_length: float,
    shank_length: float,
    sole_centre_local: np.ndarray,
    sole_targets: np.ndarray,
    foot_rotations: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
) -> np.ndarray:
    """Hip (3), knee (1) and ankle (3) angles of two left-side legs.

    The knee bends in the plane through hip and ankle that contains the foot's
    forward axis (so it points the way the foot does and the ankle can put the
    sole flat); the knee never hyperextends.

    Args:
        pelvis_position: ``(2, 3)`` pelvis origin (mid-hip), m.
        pelvis_rotation: ``(2, 3, 3)`` pelvis rotation.
        hip_offset: ``(3,)`` left hip joint in the pelvis frame, m.
        thigh_length: Hip to knee, m.
        shank_length: Knee to ankle, m.
        sole_centre_local: ``(3,)`` sole centre in the foot frame, m.
        sole_targets: ``(2, 3)`` sole centre targets, m.
        foot_rotations: ``(2, 3, 3)`` foot rotation targets.
        lower: ``(7,)`` lower limits of hip (3), knee, ankle (3), rad.
        upper: ``(7,)`` upper limits, rad.

    Returns:
        ``(2, 7)`` angles: hip flexion, abduction, external rotation, knee
        flexion, ankle dorsiflexion, inversion, adduction.
    """
    hip = pelvis_position + pelvis_rotation @ hip_offset
    ankle = sole_targets - foot_rotations @ sole_centre_local
    forward = foot_rotations[:, :, 0]
    knee, ankle_reached, axis_unit, bend = two_bone(hip, ankle, forward, thigh_length, shank_length)
    thigh_z = (hip - knee) / thigh_length
    thigh_y = _normalize(np.cross(bend, axis_unit))
    thigh_x = np.cross(thigh_y, thigh_z)
    thigh = _columns(thigh_x, thigh_y, thigh_z)
    hip_local = np.swapaxes(pelvis_rotation, 1, 2) @ thigh
    hip_signs = np.array([-1.0, 1.0, 1.0])
    hip_angles = np.clip(_joint_angles(hip_local, (1, 0, 2), hip_signs), lower[:3], upper[:3])
    thigh = pelvis_rotation @ _rotations((1, 0, 2), hip_signs, hip_angles)
    shank_direction = np.einsum("nji,nj->ni", thigh, ankle_reached - knee)
    knee_angle = np.arctan2(-shank_direction[:, 0], -shank_direction[:, 2])
    knee_angle = np.clip(knee_angle, lower[3], upper[3])
    shank = thigh @ elementary_rotations(np.array(1), knee_angle)
    ankle_local = np.swapaxes(shank, 1, 2) @ foot_rotations
    ankle_signs = np.array([-1.0, -1.0, 1.0])
    ankle_angles = np.clip(_joint_angles(ankle_local, (1, 0, 2), ankle_signs), lower[4:], upper[4:])
    return np.concatenate([hip_angles, knee_angle[:, None], ankle_angles], axis=1)


def solve_arms(
    thorax_position: np.ndarray,
    thorax_rotation: np.ndarray,
    clavicle_offset: np.ndarray,
    clavicle_vector: np.ndarray,
    upper_arm_length: float,
    forearm_length: float,
    wrist_targets: np.ndarray,
    hand_rotations: np.ndarray,
    has_orientation: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
) -> np.ndarray:
    """Clavicle (2), shoulder (3), elbow (1), forearm (1) and wrist (2) angles of two left arms.

    The elbow swivel is chosen so that the forearm lies along the hand's
    proximal axis when the hand orientation is given (the wrist then has
    little to do), and down and back otherwise.

    Args:
        thorax_position: ``(2, 3)`` thorax origin, m.
        thorax_rotation: ``(2, 3, 3)`` thorax rotation.
        clavicle_offset: ``(3,)`` sternoclavicular joint in the thorax frame, m.
        clavicle_vector: ``(3,)`` clavicle joint to shoulder joint, clavicle frame, m.
        upper_arm_length: Shoulder to elbow, m.
        forearm_length: Elbow to wrist, m.
        wrist_targets: ``(2, 3)`` wrist targets, m.
        hand_rotations: ``(2, 3, 3)`` hand rotation targets (ignored where not given).
        has_orientation: ``(2,)`` bool, whether each hand rotation is given.
        lower: ``(9,)`` lower limits in the order of the returned angles, rad.
        upper: ``(9,)`` upper limits, rad.

    Returns:
        ``(2, 9)`` angles: clavicle protraction, elevation; shoulder abduction,
        flexion, rotation; elbow flexion; forearm supination; wrist flexion,
        radial deviation.
    """
    clavicle_origin = thorax_position + thorax_rotation @ clavicle_offset
    clavicle_angles = np.zeros((2, 2))
    clavicle = thorax_rotation
    shoulder = clavicle_origin + clavicle @ clavicle_vector
    # Elbow swivel hint. With the hand orientation given: the elbow where it points when
    # the wrist is straight and the forearm is supinated by PREFERRED_SUPINATION from the
    # palms-down rest (the elbow points along -x of the forearm before its twist);
    # otherwise down, back and out.
    default_direction = thorax_rotation @ np.array([-0.35, 0.35, -1.0])
    twist = PREFERRED_SUPINATION_RAD
    hand_hint = -hand_rotations @ np.array([np.cos(twist), 0.0, -np.sin(twist)])
    pole = np.where(
        has_orientation[:, None], hand_hint + 0.2 * default_direction, default_direction
    )
    elbow, wrist, axis_unit, bend = two_bone(
        shoulder, wrist_targets, pole, upper_arm_length, forearm_length
    )
    arm_y = (elbow - shoulder) / upper_arm_length
    arm_z = _normalize(np.cross(axis_unit, bend))
    arm_z = _normalize(_perpendicular(arm_z, arm_y))
    arm_x = np.cross(arm_y, arm_z)
    upper_arm = _columns(arm_x, arm_y, arm_z)
    shoulder_signs = np.array([1.0, -1.0, 1.0])
    shoulder_local = np.swapaxes(clavicle, 1, 2) @ upper_arm
    shoulder_angles = np.clip(
        _joint_angles(shoulder_local, (0, 2, 1), shoulder_signs), lower[2:5], upper[2:5]
    )
    upper_arm = clavicle @ _rotations((0, 2, 1), shoulder_signs, shoulder_angles)
    forearm_direction = np.einsum("nji,nj->ni", upper_arm, wrist - elbow)
    elbow_angle = np.clip(
        np.arctan2(forearm_direction[:, 0], forearm_direction[:, 1]), lower[5], upper[5]
    )
    forearm = upper_arm @ elementary_rotations(np.array(2), -elbow_angle)
    wrist_signs = np.array([-1.0, -1.0, -1.0])
    wrist_local = np.swapaxes(forearm, 1, 2) @ hand_rotations
    wrist_angles = _joint_angles(wrist_local, (1, 0, 2), wrist_signs)
    # No orientation given: a relaxed, half-pronated hand in line with the forearm.
    relaxed = np.array([0.8, 0.0, 0.0])
    wrist_angles = np.where(has_orientation[:, None], wrist_angles, relaxed)
    wrist_angles = np.clip(wrist_angles, lower[6:], upper[6:])
    return np.concatenate(
        [clavicle_angles, shoulder_angles, elbow_angle[:, None], wrist_angles], axis=1
    )


class SpineSolver:
    """Lumbar, thoracic, neck and head angles that put the head joint on its target.

    The thoracic and neck joints share one flexion angle theta (the spine curls
    evenly, which sets the pelvis-to-head distance); the lumbar joint aims the
    curled chain at the target and carries the trunk's twist (a rotation about
    the lumbar-to-head line, which leaves the head where it is); the neck's own
    twist and the head joint give the head its orientation.

    Args:
        abdomen_length: Lumbar to thoracic joint, m.
        thorax_length: Thoracic to neck joint, m.
        neck_length: Neck to head joint, m.
        max_flexion: Largest shared flexion theta, rad.
    """

    def __init__(
        self, abdomen_length: float, thorax_length: float, neck_length: float, max_flexion: float
    ) -> None:
        self.lengths = (abdomen_length, thorax_length, neck_length)
        theta = np.linspace(0.0, max_flexion, 2049)
        end = self._chain_end(theta)
        self._theta = theta
        self._distance_ascending = np.linalg.norm(end, axis=1)[::-1].copy()
        self._theta_for_distance = theta[::-1].copy()

    def _chain_end(self, theta: np.ndarray) -> np.ndarray:
        first, second, third = self.lengths
        return np.stack(
            [
                second * np.sin(theta) + third * np.sin(2 * theta),
                np.zeros_like(theta),
                first + second * np.cos(theta) + third * np.cos(2 * theta),
            ],
            axis=-1,
        )

    def flexion_for_distance(self, distance: float) -> float:
        """Shared flexion theta whose curled chain spans ``distance`` m (clipped to the range)."""
        return float(np.interp(distance, self._distance_ascending, self._theta_for_distance))

    def solve(
        self,
        lumbar_position: np.ndarray,
        pelvis_rotation: np.ndarray,
        head_target: np.ndarray,
        head_rotation: np.ndarray | None,
        twist_share: float,
        lower: np.ndarray,
        upper: np.ndarray,
    ) -> np.ndarray:
        """Spine angles for one head target.

        Args:
            lumbar_position: ``(3,)`` lumbar joint in the world, m.
            pelvis_rotation: ``(3, 3)`` pelvis rotation.
            head_target: ``(3,)`` head joint target, m.
            head_rotation: ``(3, 3)`` head rotation target, or None when not given.
            twist_share: Fraction of the head's yaw relative to the pelvis that the
                trunk takes (the rest goes to neck and head).
            lower: ``(12,)`` lower limits of lumbar, thoracic, neck, head (3 each), rad.
            upper: ``(12,)`` upper limits, rad.

        Returns:
            ``(12,)`` angles: flexion, lateral bending, rotation of each joint.
        """
        target = pelvis_rotation.T @ (head_target - lumbar_position)
        distance = float(np.linalg.norm(target))
        theta = self.flexion_for_distance(distance)
        theta = min(max(theta, lower[4], lower[7]), upper[4], upper[7])
        end = self._chain_end(np.array(theta))
        end_unit = end / np.linalg.norm(end)
        target_unit = target / distance if distance > 1e-9 else np.array([0.0, 0.0, 1.0])
        aim = rotation_between(end_unit, target_unit)
        relative_yaw = 0.0
        if head_rotation is not None:
            relative = pelvis_rotation.T @ head_rotation
            relative_yaw = float(np.arctan2(relative[1, 0], relative[0, 0]))
        twist = elementary_rotations(np.array(2), np.array(twist_share * relative_yaw))
        # Twist about the target line: R = A Rz(tau) A^T-like about target_unit.
        frame = rotation_between(np.array([0.0, 0.0, 1.0]), target_unit)
        lumbar_local = frame @ twist @ frame.T @ aim
        signs = np.ones(3)
        lumbar = np.clip(
            _joint_angles(lumbar_local[None], (1, 0, 2), signs)[0], lower[:3], upper[:3]
        )
        thoracic = np.clip(np.array([theta, 0.0, 0.0]), lower[3:6], upper[3:6])
        axes = (1, 0, 2)
        trunk = pelvis_rotation @ _rotations(axes, signs, lumbar[None])[0]
        thorax = trunk @ _rotations(axes, signs, thoracic[None])[0]
        neck = np.array([theta, 0.0, 0.0])
        if head_rotation is None:
            head = np.zeros(3)
            neck = np.clip(neck, lower[6:9], upper[6:9])
        else:
            bent = thorax @ elementary_rotations(np.array(1), np.array(theta))
            remaining = bent.T @ head_rotation
            neck[2] = 0.5 * float(np.arctan2(remaining[1, 0], remaining[0, 0]))
            neck = np.clip(neck, lower[6:9], upper[6:9])
            neck_rotation = thorax @ _rotations(axes, signs, neck[None])[0]
            head = _joint_angles((neck_rotation.T @ head_rotation)[None], axes, signs)[0]
            head = np.clip(head, lower[9:12], upper[9:12])
        return np.concatenate([lumbar, thoracic, neck, head])
