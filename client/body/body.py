"""The avatar's body: targets in, a whole-body pose out, every tick (SPEC §6).

``Body.solve`` puts the pelvis on the tracked waist, the soles on the gait's
feet (flat, at the sole centre and yaw), the head joint and the wrists on the
trackers, in that order of priority, with closed forms for the legs, spine and
arms (``client.body.analytic``) and, where they leave an upper-body target more
than ``BodyConfig.tolerance_m`` away, a damped least-squares refinement with
joint limits (``client.body.ik``) warm-started from them. Errors that remain
(a target out of reach, a joint at its limit) are measured on the final pose by
forward kinematics and reported in ``BodyPose.errors``, never hidden.

Frames and units: world frame, SI units, z up; quaternions ``(w, x, y, z)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from client.body.analytic import SpineSolver, solve_arms, solve_legs
from client.body.ik import DlsSettings, DlsSolver, OrientationTask, PositionTask
from client.body.kinematics import Kinematics, KinematicState
from client.body.rotations import (
    elementary_rotations,
    matrix_from_quaternion,
    quaternion_from_matrix,
    rotation_angle,
)
from client.body.skeleton import MIRROR, SEGMENT_INDEX, BodyModel, build_model, to_skeleton
from client.state import FootState, Skeleton

TARGET_NAMES: tuple[str, ...] = (
    "waist",
    "head",
    "left_hand",
    "right_hand",
    "left_foot",
    "right_foot",
)
"""Keys of ``BodyPose.errors`` (position errors, m)."""
UPPER_BODY_TARGETS: tuple[str, ...] = ("waist", "head", "left_hand", "right_hand")
"""The targets whose largest error is ``BodyPose.upper_body_error_max_m``."""
TRACKER_TARGETS: tuple[str, ...] = ("head", "left_hand", "right_hand")
"""The targets the DLS refinement works for (the pelvis stays on the waist)."""
ORIENTATION_ERROR_NAMES: tuple[str, ...] = (
    "head_orientation_rad",
    "left_hand_orientation_rad",
    "right_hand_orientation_rad",
    "left_foot_orientation_rad",
    "right_foot_orientation_rad",
)
"""Extra keys of ``BodyPose.errors``: orientation errors, rad (NaN where not given)."""


@dataclass(frozen=True)
class BodyConfig:
    """Configuration of one avatar body.

    Attributes:
        height_m: Standing height, m.
        mass_kg: Body mass, kg.
        colour: RGB drawing colour in [0, 1].
        sex: Reference population of the anthropometric table (``"male"``/``"female"``).
        tolerance_m: Upper-body error above which the DLS refinement runs, m.
        refine: Whether to run the DLS refinement at all.
        method: ``"hybrid"`` (closed forms + DLS refinement, the default) or
            ``"dls"`` (damped least squares alone, warm-started from the last tick).
    """

    height_m: float = 1.75
    mass_kg: float = 70.0
    colour: tuple[float, float, float] = (0.8, 0.6, 0.4)
    sex: str = "male"
    tolerance_m: float = 1e-3
    refine: bool = True
    method: str = "hybrid"

    def __post_init__(self) -> None:
        if len(self.colour) != 3 or not all(
            isinstance(c, int | float) and 0.0 <= c <= 1.0 for c in self.colour
        ):
            raise ValueError(f"colour: expected three numbers in [0, 1], got {self.colour!r}")
        if not np.isfinite(self.tolerance_m) or self.tolerance_m <= 0.0:
            raise ValueError(f"tolerance_m: expected a finite value > 0, got {self.tolerance_m!r}")
        if self.method not in ("hybrid", "dls"):
            raise ValueError(f"method: expected 'hybrid' or 'dls', got {self.method!r}")


def _vector(name: str, value: np.ndarray, size: int, allow_nan: bool) -> np.ndarray:
    array = np.asarray(value, dtype=float)
    if array.shape != (size,):
        raise ValueError(f"{name}: expected shape ({size},), got {array.shape}")
    if allow_nan:
        if np.isinf(array).any() or (np.isnan(array).any() and not np.isnan(array).all()):
            raise ValueError(f"{name}: expected finite values or all NaN, got {array.tolist()}")
    elif not np.isfinite(array).all():
        raise ValueError(f"{name}: expected finite values, got {array.tolist()}")
    return array


def _foot(name: str, foot: FootState) -> FootState:
    if not isinstance(foot, FootState):
        raise ValueError(f"{name}: expected a FootState, got {type(foot).__name__}")
    _vector(f"{name}.position", foot.position, 3, allow_nan=False)
    if not math.isfinite(foot.yaw):
        raise ValueError(f"{name}.yaw: expected a finite angle, got {foot.yaw!r}")
    return foot


@dataclass(frozen=True)
class BodyTargets:
    """What the body should reach at one tick (world frame, m; quaternions w, x, y, z).

    Attributes:
        waist_position: ``(3,)`` waist tracker (pelvis origin, mid-hip joint centre).
        waist_orientation: ``(4,)`` pelvis orientation, all NaN when not given.
        head_position: ``(3,)`` head joint (top of the neck); all NaN = not given.
        head_orientation: ``(4,)`` head orientation, all NaN when not given.
        left_hand_position: ``(3,)`` left wrist joint; all NaN = not given.
        left_hand_orientation: ``(4,)`` left hand orientation, NaN when not given.
        right_hand_position: ``(3,)`` right wrist joint; all NaN = not given.
        right_hand_orientation: ``(4,)`` right hand orientation, NaN when not given.
        left_foot: Left sole (centre on the ground, yaw, contact) from the gait.
        right_foot: Right sole.
    """

    waist_position: np.ndarray
    waist_orientation: np.ndarray
    head_position: np.ndarray
    head_orientation: np.ndarray
    left_hand_position: np.ndarray
    left_hand_orientation: np.ndarray
    right_hand_position: np.ndarray
    right_hand_orientation: np.ndarray
    left_foot: FootState
    right_foot: FootState

    def __post_init__(self) -> None:
        _vector("waist_position", self.waist_position, 3, allow_nan=False)
        for name in ("head_position", "left_hand_position", "right_hand_position"):
            _vector(name, getattr(self, name), 3, allow_nan=True)
        for name in (
            "waist_orientation",
            "head_orientation",
            "left_hand_orientation",
            "right_hand_orientation",
        ):
            quaternion = _vector(name, getattr(self, name), 4, allow_nan=True)
            if np.isfinite(quaternion).all() and not 0.5 < np.linalg.norm(quaternion) < 1.5:
                raise ValueError(
                    f"{name}: expected a unit quaternion, got norm {np.linalg.norm(quaternion):.3g}"
                )
        _foot("left_foot", self.left_foot)
        _foot("right_foot", self.right_foot)


@dataclass(frozen=True)
class BodyPose:
    """The solved body at one tick.

    Attributes:
        joint_angles: ``(J,)`` coordinates in ``Skeleton.joint_names`` order: root
            translation (m), then angles (rad).
        segment_positions: ``(S, 3)`` world origin (proximal joint) of every segment, m.
        segment_orientations: ``(S, 4)`` world orientation of every segment (w, x, y, z).
        com: ``(3,)`` whole-body CoM from the segment masses, m.
        errors: Distance from each target of ``TARGET_NAMES`` to the point of the
            body that should be on it, m (NaN where the target is not given),
            plus the orientation errors of ``ORIENTATION_ERROR_NAMES``, rad.
        upper_body_error_max_m: Largest error of ``UPPER_BODY_TARGETS``, m.
        refined: Whether the DLS refinement ran this tick.
    """

    joint_angles: np.ndarray
    segment_positions: np.ndarray
    segment_orientations: np.ndarray
    com: np.ndarray
    errors: dict[str, float] = field(default_factory=dict)
    upper_body_error_max_m: float = 0.0
    refined: bool = False


def _rotation_or_none(quaternion: np.ndarray) -> np.ndarray | None:
    if not np.isfinite(quaternion).all():
        return None
    return matrix_from_quaternion(quaternion)


def _yaw_rotation(yaw: float) -> np.ndarray:
    return elementary_rotations(np.array(2), np.array(yaw))


class Body:
    """One avatar's body: skeleton, closed-form + DLS IK, state kept between ticks.

    Args:
        config: Body configuration.
    """

    def __init__(self, config: BodyConfig | None = None) -> None:
        self.config = config or BodyConfig()
        self.model: BodyModel = build_model(
            self.config.height_m, self.config.mass_kg, self.config.sex
        )
        self.skeleton: Skeleton = to_skeleton(self.model, self.config.colour)
        self.kinematics = Kinematics(self.model)
        model = self.model
        index = SEGMENT_INDEX
        self._hip_offset = model.joint_offsets[index["left_thigh"]]
        self._thigh_length = float(-model.joint_offsets[index["left_shank"], 2])
        self._shank_length = float(-model.joint_offsets[index["left_foot"], 2])
        self._leg_reach = self._thigh_length + self._shank_length
        self._clavicle_offset = model.joint_offsets[index["left_clavicle"]]
        self._clavicle_vector = model.joint_offsets[index["left_upper_arm"]]
        self._upper_arm_length = float(model.joint_offsets[index["left_forearm"], 1])
        self._forearm_length = float(model.joint_offsets[index["left_hand"], 1])
        self._lumbar_offset = model.joint_offsets[index["abdomen"]]
        self._thoracic_offset = model.joint_offsets[index["thorax"]]
        neck = model.joint_offsets[index["head"], 2]
        spine = [model.slot_dof[index[name]] for name in ("abdomen", "thorax", "neck", "head")]
        self._spine_dofs = np.concatenate(spine)
        self._spine = SpineSolver(
            float(self._thoracic_offset[2]),
            float(model.joint_offsets[index["neck"], 2]),
            float(neck),
            float(min(model.upper[self._spine_dofs[3]], model.upper[self._spine_dofs[6]])),
        )

        def limb_dofs(side: str, segments: tuple[str, ...]) -> np.ndarray:
            slots = [model.slot_dof[index[f"{side}_{name}"]] for name in segments]
            flat = np.concatenate(slots)
            return flat[flat >= 0]

        leg = ("thigh", "shank", "foot")
        arm = ("clavicle", "upper_arm", "forearm", "hand")
        self._leg_dofs = np.stack([limb_dofs("left", leg), limb_dofs("right", leg)])
        self._arm_dofs = np.stack([limb_dofs("left", arm), limb_dofs("right", arm)])
        self._toe_dofs = np.array(
            [model.dof_index("left_toe_dorsiflexion"), model.dof_index("right_toe_dorsiflexion")]
        )
        self._leg_lower = model.lower[self._leg_dofs[0]]
        self._leg_upper = model.upper[self._leg_dofs[0]]
        self._arm_lower = model.lower[self._arm_dofs[0]]
        self._arm_upper = model.upper[self._arm_dofs[0]]
        self._spine_lower = model.lower[self._spine_dofs]
        self._spine_upper = model.upper[self._spine_dofs]
        self._sole_left = model.sole_centre_local
        self._sole_local = np.stack([model.sole_centre_local, MIRROR @ model.sole_centre_local])
        self._dls = DlsSolver(self.kinematics, free=self._free_mask(), settings=DlsSettings())
        self._q = model.rest_pose()
        self._solves = 0

    def _free_mask(self) -> np.ndarray:
        free = np.ones(self.model.n_dofs, dtype=bool)
        free[:6] = False
        return free

    @property
    def joint_angles(self) -> np.ndarray:
        """``(J,)`` coordinates of the last solve (the warm start of the next)."""
        return self._q.copy()

    def reset(self) -> None:
        """Forget the last pose (the next solve starts from the T-pose)."""
        self._q = self.model.rest_pose()

    # -- targets ---------------------------------------------------------------
    def _pelvis_rotation(self, targets: BodyTargets) -> np.ndarray:
        rotation = _rotation_or_none(targets.waist_orientation)
        if rotation is not None:
            return rotation
        yaw = math.atan2(
            math.sin(targets.left_foot.yaw) + math.sin(targets.right_foot.yaw),
            math.cos(targets.left_foot.yaw) + math.cos(targets.right_foot.yaw),
        )
        return _yaw_rotation(yaw)

    def _pelvis_drop(
        self, position: np.ndarray, rotation: np.ndarray, ankles: np.ndarray, stance: np.ndarray
    ) -> float:
        """How far the pelvis must come down so that every stance ankle is in reach, m."""
        if not stance.any():
            return 0.0
        hips = position + (rotation @ self._hip_offset_both().T).T
        reach = self._leg_reach * (1.0 - 1e-6)
        drop = 0.0
        for k in np.flatnonzero(stance):
            offset = ankles[k] - hips[k]
            horizontal = float(offset[0] ** 2 + offset[1] ** 2)
            if horizontal >= reach**2:
                continue  # no drop brings it in reach: the foot error says so
            needed = -float(offset[2]) - math.sqrt(reach**2 - horizontal)
            drop = max(drop, needed)
        return max(0.0, min(drop, 0.5 * self._leg_reach))

    def _hip_offset_both(self) -> np.ndarray:
        return np.stack([self._hip_offset, MIRROR @ self._hip_offset])

    # -- solve -----------------------------------------------------------------
    def solve(self, targets: BodyTargets) -> BodyPose:
        """Solve the whole body for one tick's targets.

        Args:
            targets: The tick's targets.

        Returns:
            The pose, with the errors it leaves.

        Raises:
            ValueError: If the targets are malformed (``BodyTargets`` checks them).
        """
        if not isinstance(targets, BodyTargets):
            raise ValueError(f"targets: expected BodyTargets, got {type(targets).__name__}")
        feet = (targets.left_foot, targets.right_foot)
        foot_rotations = np.stack([_yaw_rotation(foot.yaw) for foot in feet])
        sole_targets = np.stack([np.asarray(foot.position, dtype=float) for foot in feet])
        head_rotation = _rotation_or_none(targets.head_orientation)
        hand_positions = np.stack([targets.left_hand_position, targets.right_hand_position]).astype(
            float
        )
        hand_rotations_given = [
            _rotation_or_none(targets.left_hand_orientation),
            _rotation_or_none(targets.right_hand_orientation),
        ]
        if self.config.method == "dls":
            q = self._solve_dls(
                targets,
                foot_rotations,
                sole_targets,
                head_rotation,
                hand_positions,
                hand_rotations_given,
                self._q,
                refine_only=False,
            )
            refined = True
        else:
            q = self._solve_analytic(
                targets,
                foot_rotations,
                sole_targets,
                head_rotation,
                hand_positions,
                hand_rotations_given,
            )
            refined = False
        state = self.kinematics.forward(q)
        errors = self._measure(
            state,
            targets,
            foot_rotations,
            sole_targets,
            head_rotation,
            hand_positions,
            hand_rotations_given,
        )
        upper = max(
            (errors[name] for name in UPPER_BODY_TARGETS if math.isfinite(errors[name])),
            default=0.0,
        )
        if (
            self.config.method == "hybrid"
            and self.config.refine
            and _largest(errors, TRACKER_TARGETS) > self.config.tolerance_m
        ):
            refined_q = self._solve_dls(
                targets,
                foot_rotations,
                sole_targets,
                head_rotation,
                hand_positions,
                hand_rotations_given,
                q,
                refine_only=True,
            )
            refined_state = self.kinematics.forward(refined_q)
            refined_errors = self._measure(
                refined_state,
                targets,
                foot_rotations,
                sole_targets,
                head_rotation,
                hand_positions,
                hand_rotations_given,
            )
            refined_upper = _largest(refined_errors, UPPER_BODY_TARGETS)
            feet_ok = all(
                refined_errors[n] <= max(errors[n], 1e-3) + 1e-9
                for n, foot in zip(("left_foot", "right_foot"), feet, strict=True)
                if foot.in_contact
            )
            if refined_upper < upper and feet_ok:
                q, state, errors, upper, refined = (
                    refined_q,
                    refined_state,
                    refined_errors,
                    refined_upper,
                    True,
                )
        self._q = q
        self._solves += 1
        return BodyPose(
            joint_angles=q.copy(),
            segment_positions=state.positions.copy(),
            segment_orientations=quaternion_from_matrix(state.rotations),
            com=self.kinematics.com(state),
            errors=errors,
            upper_body_error_max_m=float(upper),
            refined=refined,
        )

    def _solve_analytic(
        self,
        targets: BodyTargets,
        foot_rotations: np.ndarray,
        sole_targets: np.ndarray,
        head_rotation: np.ndarray | None,
        hand_positions: np.ndarray,
        hand_rotations_given: list[np.ndarray | None],
    ) -> np.ndarray:
        model = self.model
        q = self._q.copy()
        pelvis_rotation = self._pelvis_rotation(targets)
        pelvis_position = np.asarray(targets.waist_position, dtype=float).copy()
        ankles = sole_targets - np.einsum("nij,nj->ni", foot_rotations, self._sole_local)
        stance = np.array([targets.left_foot.in_contact, targets.right_foot.in_contact])
        pelvis_position[2] -= self._pelvis_drop(pelvis_position, pelvis_rotation, ankles, stance)
        q[:3] = pelvis_position
        yaw, pitch, roll = _root_angles(pelvis_rotation, q[3:6])
        q[3:6] = (yaw, pitch, roll)
        # Legs: left, and right solved as a mirrored left.
        mirrored_rotation = MIRROR @ pelvis_rotation @ MIRROR
        legs = solve_legs(
            np.stack([pelvis_position, MIRROR @ pelvis_position]),
            np.stack([pelvis_rotation, mirrored_rotation]),
            self._hip_offset,
            self._thigh_length,
            self._shank_length,
            self._sole_left,
            np.stack([sole_targets[0], MIRROR @ sole_targets[1]]),
            np.stack([foot_rotations[0], MIRROR @ foot_rotations[1] @ MIRROR]),
            self._leg_lower,
            self._leg_upper,
        )
        q[self._leg_dofs] = legs
        q[self._toe_dofs] = 0.0
        # Spine.
        lumbar_position = pelvis_position + pelvis_rotation @ self._lumbar_offset
        head_target = np.asarray(targets.head_position, dtype=float)
        if np.isfinite(head_target).all():
            spine = self._spine.solve(
                lumbar_position,
                pelvis_rotation,
                head_target,
                head_rotation,
                0.4,
                self._spine_lower,
                self._spine_upper,
            )
            q[self._spine_dofs] = spine
        else:
            q[self._spine_dofs] = np.clip(0.0, self._spine_lower, self._spine_upper)
        # Thorax pose from the spine angles (before the arms, which hang from it).
        elementary = self.kinematics.local_rotations(q)
        abdomen_local = elementary[1, 0] @ elementary[1, 1] @ elementary[1, 2]
        thorax_local = elementary[2, 0] @ elementary[2, 1] @ elementary[2, 2]
        abdomen = pelvis_rotation @ abdomen_local
        thorax = abdomen @ thorax_local
        thorax_position = lumbar_position + abdomen @ self._thoracic_offset
        given = np.array([rotation is not None for rotation in hand_rotations_given])
        hand_rotations = np.stack(
            [rotation if rotation is not None else np.eye(3) for rotation in hand_rotations_given]
        )
        wrist_targets = hand_positions.copy()
        for side in range(2):
            if not np.isfinite(wrist_targets[side]).all():
                # Not tracked: let the arm hang.
                hang = np.array([0.0, 0.0, -(self._upper_arm_length + self._forearm_length) * 0.98])
                shoulder = thorax_position + thorax @ (
                    self._clavicle_offset
                    + (self._clavicle_vector if side == 0 else MIRROR @ self._clavicle_vector)
                )
                wrist_targets[side] = shoulder + thorax @ (hang + np.array([0.02, 0.0, 0.0]))
        arms = solve_arms(
            np.stack([thorax_position, MIRROR @ thorax_position]),
            np.stack([thorax, MIRROR @ thorax @ MIRROR]),
            self._clavicle_offset,
            self._clavicle_vector,
            self._upper_arm_length,
            self._forearm_length,
            np.stack([wrist_targets[0], MIRROR @ wrist_targets[1]]),
            np.stack([hand_rotations[0], MIRROR @ hand_rotations[1] @ MIRROR]),
            given,
            self._arm_lower,
            self._arm_upper,
        )
        q[self._arm_dofs] = arms
        return model.clip(q)

    def _solve_dls(
        self,
        targets: BodyTargets,
        foot_rotations: np.ndarray,
        sole_targets: np.ndarray,
        head_rotation: np.ndarray | None,
        hand_positions: np.ndarray,
        hand_rotations_given: list[np.ndarray | None],
        start: np.ndarray,
        refine_only: bool,
    ) -> np.ndarray:
        """General DLS toward all targets from ``start`` (root fixed at the start's pelvis)."""
        index = SEGMENT_INDEX
        q0 = start.copy()
        if not refine_only:
            pelvis_rotation = self._pelvis_rotation(targets)
            q0[:3] = targets.waist_position
            q0[3:6] = _root_angles(pelvis_rotation, q0[3:6])
        positions: list[PositionTask] = []
        orientations: list[OrientationTask] = []
        head = np.asarray(targets.head_position, dtype=float)
        if np.isfinite(head).all():
            positions.append(PositionTask(index["head"], np.zeros(3), head, 1.0))
        if head_rotation is not None:
            orientations.append(OrientationTask(index["head"], head_rotation, 0.1))
        for side, name in enumerate(("left_hand", "right_hand")):
            if np.isfinite(hand_positions[side]).all():
                positions.append(PositionTask(index[name], np.zeros(3), hand_positions[side], 1.0))
            rotation = hand_rotations_given[side]
            if rotation is not None:
                orientations.append(OrientationTask(index[name], rotation, 0.1))
        for side, (name, foot) in enumerate(
            zip(("left_foot", "right_foot"), (targets.left_foot, targets.right_foot), strict=True)
        ):
            weight = 2.0 if foot.in_contact else 0.3
            positions.append(
                PositionTask(index[name], self._sole_local[side], sole_targets[side], weight)
            )
            orientations.append(OrientationTask(index[name], foot_rotations[side], 0.2 * weight))
        result = self._dls.solve(q0, positions, orientations, posture=q0)
        return result.q

    def _measure(
        self,
        state: KinematicState,
        targets: BodyTargets,
        foot_rotations: np.ndarray,
        sole_targets: np.ndarray,
        head_rotation: np.ndarray | None,
        hand_positions: np.ndarray,
        hand_rotations_given: list[np.ndarray | None],
    ) -> dict[str, float]:
        index = SEGMENT_INDEX
        positions = state.positions
        rotations = state.rotations
        nan = float("nan")

        def distance(point: np.ndarray, target: np.ndarray) -> float:
            if not np.isfinite(target).all():
                return nan
            return float(np.linalg.norm(point - target))

        soles = positions[[index["left_foot"], index["right_foot"]]] + np.einsum(
            "nij,nj->ni",
            rotations[[index["left_foot"], index["right_foot"]]],
            self._sole_local,
        )
        errors = {
            "waist": distance(positions[index["pelvis"]], np.asarray(targets.waist_position)),
            "head": distance(positions[index["head"]], np.asarray(targets.head_position)),
            "left_hand": distance(positions[index["left_hand"]], hand_positions[0]),
            "right_hand": distance(positions[index["right_hand"]], hand_positions[1]),
            "left_foot": distance(soles[0], sole_targets[0]),
            "right_foot": distance(soles[1], sole_targets[1]),
        }
        targets_rotations = (
            head_rotation,
            hand_rotations_given[0],
            hand_rotations_given[1],
            foot_rotations[0],
            foot_rotations[1],
        )
        segments = ("head", "left_hand", "right_hand", "left_foot", "right_foot")
        for key, segment, target in zip(
            ORIENTATION_ERROR_NAMES, segments, targets_rotations, strict=True
        ):
            if target is None:
                errors[key] = nan
            else:
                errors[key] = float(rotation_angle(target.T @ rotations[index[segment]]))
        return errors


def _largest(errors: dict[str, float], names: tuple[str, ...]) -> float:
    """Largest finite error among ``names`` (0 when none is finite)."""
    return max((errors[name] for name in names if math.isfinite(errors[name])), default=0.0)


def _root_angles(rotation: np.ndarray, previous: np.ndarray) -> tuple[float, float, float]:
    """Yaw, pitch, roll (z, y, x) of the pelvis rotation, yaw unwrapped near ``previous``."""
    from client.body.rotations import euler_from_matrix

    yaw, pitch, roll = euler_from_matrix(rotation, (2, 1, 0))
    yaw = float(previous[0] + (yaw - previous[0] + math.pi) % (2 * math.pi) - math.pi)
    return yaw, float(pitch), float(roll)
