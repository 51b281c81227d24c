"""The avatar's body: targets in, a whole-body pose out, every tick (SPEC §6).

``Body.solve`` puts the pelvis on the tracked waist, the soles flat on the
gait's feet (sole centre and yaw), the head joint and the wrists on the
trackers, with closed forms for the legs, spine and arms
(``footfall.client.body.analytic``). Priorities: the trackers' positions first
(in VR the operator sees the avatar from its head and its hands at the
controllers); a stance sole out of its leg's reach rolls onto its ball or its
heel as a walker's does at push-off and heel strike, and what the roll cannot
absorb shows as a foot error; a head beyond the spine's reach tilts the pelvis
toward it, against the waist tracker's orientation. Where
the closed forms leave a head or hand target more than ``BodyConfig.tolerance_m``
away although it is within its chain's reach, a damped least-squares refinement
with joint limits (``footfall.client.body.ik``) works on trunk and arms, warm-started
from the last refined tick and kept only if it helps without moving the head.
Errors that remain (a target out of reach, a joint at its limit) are measured
on the final pose by forward kinematics and reported in ``BodyPose.errors``,
never hidden.

Frames and units: world frame, SI units, z up; quaternions ``(w, x, y, z)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from footfall.client.body import scalar
from footfall.client.body.analytic import SpineSolver, solve_arm, solve_leg
from footfall.client.body.ik import DlsSettings, DlsSolver, OrientationTask, PositionTask
from footfall.client.body.kinematics import Kinematics, KinematicState
from footfall.client.body.rotations import (
    quaternions_about_heading,
)
from footfall.client.body.skeleton import MIRROR, SEGMENT_INDEX, BodyModel, build_model, to_skeleton
from footfall.state import FootState, Skeleton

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
TRUNK_TWIST_SHARE = 0.4
"""Share of the head's yaw relative to the pelvis taken by the trunk (the rest by neck, head)."""
REFINE_MAX_ITERATIONS = 4
"""Iteration cap of the DLS refinement inside a tick (it goes on from there next tick)."""
REFINE_WARM_ITERATIONS = 2
"""Iteration cap when warm-started from last tick's refined pose (already near)."""
LEG_SWIVEL_STEPS_RAD = (0.15, 0.3, 0.45, 0.6)
"""Outward knee swivels tried, in order, when the legs cross and touch, rad."""
REFINE_RETRY_TICKS = 25
"""Ticks after a rejected refinement before it is tried again on similar misses."""
REFINE_RETRY_CHANGE_M = 0.005
"""Change of a closed-form miss that makes a rejected refinement worth trying again, m."""
HEAD_WEIGHT = 10.0
"""Weight of the head position against a hand's in the refinement (the head leads)."""
ORIENTATION_WEIGHT_M_PER_RAD = 0.1
"""Weight of orientation errors against position errors in the DLS, m per rad."""
HEEL_RISE_MAX_RAD = math.radians(45.0)
"""Largest heel rise of a stance sole rolled onto its ball (a push-off), rad."""
TOE_RISE_MAX_RAD = math.radians(25.0)
"""Largest toe rise of a stance sole rolled onto its heel (a heel strike), rad."""
TRACKER_TARGETS: tuple[str, ...] = ("head", "left_hand", "right_hand")
"""The targets the DLS refinement works for (the pelvis stays on the waist)."""
ORIENTATION_ERROR_NAMES: tuple[str, ...] = (
    "waist_orientation_rad",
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
        torso_length_m: Measured mid-hip (waist tracker) to head joint distance of
            the upright operator, m, to fit the trunk and neck to (see
            ``footfall.client.body.skeleton.build_model``); None keeps the table's proportions.
        arm_length_m: Measured shoulder to wrist distance of the straight arm, m
            (``build_model``); None keeps the table's.
        shoulder_width_m: Measured distance between the shoulder joint centres, m;
            None keeps the table's.
    """

    height_m: float = 1.75
    mass_kg: float = 70.0
    colour: tuple[float, float, float] = (0.8, 0.6, 0.4)
    sex: str = "male"
    tolerance_m: float = 1e-3
    refine: bool = True
    method: str = "hybrid"
    torso_length_m: float | None = None
    arm_length_m: float | None = None
    shoulder_width_m: float | None = None

    def __post_init__(self) -> None:
        if len(self.colour) != 3 or not all(
            isinstance(c, int | float) and 0.0 <= c <= 1.0 for c in self.colour
        ):
            raise ValueError(f"colour: expected three numbers in [0, 1], got {self.colour!r}")
        if not np.isfinite(self.tolerance_m) or self.tolerance_m <= 0.0:
            raise ValueError(f"tolerance_m: expected a finite value > 0, got {self.tolerance_m!r}")
        if self.method not in ("hybrid", "dls"):
            raise ValueError(f"method: expected 'hybrid' or 'dls', got {self.method!r}")


def _vector(name: str, value: np.ndarray, size: int, allow_nan: bool) -> list[float]:
    """The values of a ``(size,)`` vector, checked (plain floats: cheap for tiny arrays)."""
    array = np.asarray(value, dtype=float)
    if array.shape != (size,):
        raise ValueError(f"{name}: expected shape ({size},), got {array.shape}")
    values = array.tolist()
    finite = [math.isfinite(v) for v in values]
    if all(finite):
        return values
    if allow_nan and all(math.isnan(v) for v in values):
        return values
    expected = "finite values or all NaN" if allow_nan else "finite values"
    raise ValueError(f"{name}: expected {expected}, got {values}")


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
            length = math.sqrt(sum(v * v for v in quaternion))
            if math.isfinite(length) and not 0.5 < length < 1.5:
                raise ValueError(f"{name}: expected a unit quaternion, got norm {length:.3g}")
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
        com_upper_body: ``(3,)`` CoM of the segments above the legs (pelvis,
            trunk, head, arms), m.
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
    com_upper_body: np.ndarray = field(default_factory=lambda: np.full(3, np.nan))
    errors: dict[str, float] = field(default_factory=dict)
    upper_body_error_max_m: float = 0.0
    refined: bool = False


class Body:
    """One avatar's body: skeleton, closed-form + DLS IK, state kept between ticks.

    Args:
        config: Body configuration.
    """

    def __init__(self, config: BodyConfig | None = None) -> None:
        self.config = config or BodyConfig()
        self.model: BodyModel = build_model(
            self.config.height_m,
            self.config.mass_kg,
            self.config.sex,
            self.config.torso_length_m,
            self.config.arm_length_m,
            self.config.shoulder_width_m,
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
        self._leg_lower_array = model.lower[self._leg_dofs[0]]
        self._leg_upper_array = model.upper[self._leg_dofs[0]]
        self._arm_lower_array = model.lower[self._arm_dofs[0]]
        self._arm_upper_array = model.upper[self._arm_dofs[0]]
        self._spine_lower_array = model.lower[self._spine_dofs]
        self._spine_upper_array = model.upper[self._spine_dofs]
        # the ball (toe joint) and the heel of the left sole, in its foot frame (y = 0:
        # the same for the right foot)
        self._ball_local = _as_vector(model.joint_offsets[index["left_toes"]])
        heel_back = float(model.sole_centre_local[0] - 0.5 * model.sole_length_m)
        self._heel_local: scalar.Vector = (heel_back, 0.0, float(model.sole_centre_local[2]))
        self._toe_angles = [0.0, 0.0]
        self._pelvis_rotation: scalar.Matrix = scalar.IDENTITY
        self._sole_left = model.sole_centre_local
        self._sole_local = np.stack([model.sole_centre_local, MIRROR @ model.sole_centre_local])
        self._foot_segments = np.array([index["left_foot"], index["right_foot"]])
        self._thigh_radius = float(model.radii[index["left_thigh"]])
        self._shank_radius = float(model.radii[index["left_shank"]])
        self._hip_tuple = _as_vector(self._hip_offset)
        self._hip_tuples = (self._hip_tuple, scalar.mirror_vector(self._hip_tuple))
        self._sole_tuples = (_as_vector(self._sole_local[0]), _as_vector(self._sole_local[1]))
        self._lumbar_tuple = _as_vector(self._lumbar_offset)
        self._thoracic_tuple = _as_vector(self._thoracic_offset)
        self._clavicle_tuple = _as_vector(self._clavicle_offset)
        self._clavicle_vector_tuple = _as_vector(self._clavicle_vector)
        self._shoulder_in_thorax = scalar.add(self._clavicle_tuple, self._clavicle_vector_tuple)
        arm_length = self._upper_arm_length + self._forearm_length
        self._hang_tuple = (0.05 * arm_length, 0.0, -0.97 * arm_length)
        self._leg_lower = self._leg_lower_array.tolist()
        self._leg_upper = self._leg_upper_array.tolist()
        self._arm_lower = self._arm_lower_array.tolist()
        self._arm_upper = self._arm_upper_array.tolist()
        self._spine_lower = self._spine_lower_array.tolist()
        self._spine_upper = self._spine_upper_array.tolist()
        self._dls = DlsSolver(self.kinematics, free=self._free_mask(), settings=DlsSettings())
        upper_dofs = [self._spine_dofs, self._arm_dofs.reshape(-1)]
        self._upper_dofs = np.concatenate(upper_dofs)
        upper_free = np.zeros(model.n_dofs, dtype=bool)
        upper_free[self._upper_dofs] = True
        self._upper_dls = DlsSolver(
            self.kinematics,
            free=upper_free,
            settings=DlsSettings(max_iterations=REFINE_MAX_ITERATIONS),
        )
        self._upper_dls_warm = DlsSolver(
            self.kinematics,
            free=upper_free,
            settings=DlsSettings(max_iterations=REFINE_WARM_ITERATIONS),
        )
        spine_lengths = [model.joint_offsets[index[n], 2] for n in ("thorax", "neck", "head")]
        self._spine_reach = float(sum(spine_lengths))
        self._spine_shortest = self._spine.shortest_distance
        # From the shoulder: the arm, plus what the clavicle's range can move the shoulder.
        clavicle_swing = float(
            max(
                abs(model.lower[self._arm_dofs[0, :2]]).max(),
                model.upper[self._arm_dofs[0, :2]].max(),
            )
        )
        self._arm_reach = float(
            self._upper_arm_length
            + self._forearm_length
            + 2.0 * np.linalg.norm(self._clavicle_vector) * math.sin(0.5 * clavicle_swing)
        )
        self._elbow_swivels = [0.0, 0.0]
        self._refined_last = False
        self._rejected_errors: list[float] | None = None
        self._rejected_ticks = 0
        self._q = model.rest_pose()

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
        self._elbow_swivels = [0.0, 0.0]
        self._refined_last = False
        self._rejected_errors = None
        self._rejected_ticks = 0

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
        goals = _Goals.of(targets)
        self._pelvis_rotation = self._pelvis_toward_head(goals, targets)
        goals = self._rolled(goals, targets)
        refined = False
        if self.config.method == "dls":
            q = self._solve_dls(targets, goals, self._q, refine_only=False)
            refined = True
        else:
            q = self._solve_analytic(targets, goals)
        state = self.kinematics.forward(q)
        errors = self._measure(state, goals)
        upper = _largest(errors, UPPER_BODY_TARGETS)
        if self._should_refine(errors, goals, state) and self._refine_due(errors):
            start = q.copy()
            if self._refined_last:
                # Warm start: last tick's refined trunk and arms on this tick's root and legs.
                start[self._upper_dofs] = self._q[self._upper_dofs]
            refined_q = self._refine(goals, start, warm=self._refined_last)
            refined_state = self.kinematics.forward(refined_q)
            refined_errors = self._measure(refined_state, goals)
            refined_upper = _largest(refined_errors, TRACKER_TARGETS)
            before = _largest(errors, TRACKER_TARGETS)
            head_kept = refined_errors["head"] <= max(errors["head"], self.config.tolerance_m)
            if refined_upper < before and (head_kept or not math.isfinite(errors["head"])):
                q, state, errors = refined_q, refined_state, refined_errors
                upper = _largest(errors, UPPER_BODY_TARGETS)
                refined = True
            else:
                # Rejected: remember what the closed forms missed, to skip similar ticks.
                self._rejected_errors = [errors[name] for name in TRACKER_TARGETS]
                self._rejected_ticks = 0
        self._refined_last = refined
        self._q = q
        com, com_upper_body = self.kinematics.coms(state)
        return BodyPose(
            joint_angles=q.copy(),
            segment_positions=state.positions.copy(),
            segment_orientations=quaternions_about_heading(state.rotations, float(q[3])),
            com=com,
            com_upper_body=com_upper_body,
            errors=errors,
            upper_body_error_max_m=float(upper),
            refined=refined,
        )

    def _solve_analytic(self, targets: BodyTargets, goals: _Goals) -> np.ndarray:
        """Closed-form solution: legs, spine, then arms hanging from the thorax."""
        q = self._q.copy()
        pelvis_rotation = self._pelvis_rotation
        waist = goals.waist_position
        # Mirrored problems for the right side.
        mirrored = [lambda v: v, scalar.mirror_vector]
        mirrored_matrix = [lambda m: m, scalar.mirror_matrix]
        pelvis_position = waist  # trackers first: the pelvis stays on the waist
        q[:3] = pelvis_position
        q[3:6] = _root_angles(pelvis_rotation, q[3:6])
        legs = []
        for side in range(2):
            legs.append(self._solve_leg(side, pelvis_position, pelvis_rotation, goals, 0.0))
        legs = self._uncross_legs(legs, pelvis_position, pelvis_rotation, goals)
        for side in range(2):
            q[self._leg_dofs[side]] = legs[side][0]
        q[self._toe_dofs] = self._toe_angles
        lumbar_position = scalar.add(
            pelvis_position, scalar.apply(pelvis_rotation, self._lumbar_tuple)
        )
        head_target = goals.head_position
        head_rotation = goals.head_rotation
        if head_target is not None:
            spine, abdomen, thorax = self._spine.solve(
                lumbar_position,
                pelvis_rotation,
                head_target,
                head_rotation,
                TRUNK_TWIST_SHARE,
                self._spine_lower,
                self._spine_upper,
            )
        else:
            spine = [
                scalar.clip(0.0, lo, hi)
                for lo, hi in zip(self._spine_lower, self._spine_upper, strict=True)
            ]
            abdomen = thorax = pelvis_rotation
        q[self._spine_dofs] = spine
        thorax_position = scalar.add(lumbar_position, scalar.apply(abdomen, self._thoracic_tuple))
        for side in range(2):
            thorax_side = mirrored_matrix[side](thorax)
            thorax_position_side = mirrored[side](thorax_position)
            wrist = goals.hand_positions[side]
            hand_rotation = goals.hand_rotations[side]
            if wrist is None:
                # Not tracked: the arm hangs, the wrist a little in front of the shoulder.
                shoulder = scalar.add(
                    thorax_position_side,
                    scalar.apply(
                        thorax_side, scalar.add(self._clavicle_tuple, self._clavicle_vector_tuple)
                    ),
                )
                wrist = scalar.add(shoulder, scalar.apply(thorax_side, self._hang_tuple))
                hand_rotation = None
            else:
                wrist = mirrored[side](wrist)
                if hand_rotation is not None:
                    hand_rotation = mirrored_matrix[side](hand_rotation)
            angles, self._elbow_swivels[side] = solve_arm(
                thorax_position_side,
                thorax_side,
                self._clavicle_tuple,
                self._clavicle_vector_tuple,
                self._upper_arm_length,
                self._forearm_length,
                wrist,
                hand_rotation,
                self._arm_lower,
                self._arm_upper,
                self._elbow_swivels[side],
                self._q[self._arm_dofs[side]].tolist(),
            )
            q[self._arm_dofs[side]] = angles
        return q

    def _solve_leg(
        self,
        side: int,
        pelvis_position: scalar.Vector,
        pelvis_rotation: scalar.Matrix,
        goals: _Goals,
        swivel: float,
    ) -> tuple[list[float], tuple[scalar.Vector, scalar.Vector, scalar.Vector]]:
        """One leg's angles and world joint centres (the right one solved mirrored)."""
        if side == 0:
            return solve_leg(
                pelvis_position,
                pelvis_rotation,
                self._hip_tuple,
                self._thigh_length,
                self._shank_length,
                self._sole_tuples[0],
                goals.soles[0],
                goals.foot_rotations[0],
                self._leg_lower,
                self._leg_upper,
                swivel,
            )
        angles, joints = solve_leg(
            scalar.mirror_vector(pelvis_position),
            scalar.mirror_matrix(pelvis_rotation),
            self._hip_tuple,
            self._thigh_length,
            self._shank_length,
            self._sole_tuples[0],
            scalar.mirror_vector(goals.soles[1]),
            scalar.mirror_matrix(goals.foot_rotations[1]),
            self._leg_lower,
            self._leg_upper,
            swivel,
        )
        hip, knee, ankle = (scalar.mirror_vector(point) for point in joints)
        return angles, (hip, knee, ankle)

    def _leg_clearance(
        self, joints: list[tuple[scalar.Vector, scalar.Vector, scalar.Vector]]
    ) -> float:
        """Smallest gap between the legs' surfaces around the knees, m (negative: overlap).

        Thigh against thigh is left out: the thighs meet at the crotch in any stance.
        """
        (left_hip, left_knee, left_ankle), (right_hip, right_knee, right_ankle) = joints
        thigh, shank = self._thigh_radius, self._shank_radius
        return min(
            scalar.segment_distance(left_knee, left_ankle, right_knee, right_ankle) - 2 * shank,
            scalar.segment_distance(left_knee, left_ankle, right_hip, right_knee) - shank - thigh,
            scalar.segment_distance(left_hip, left_knee, right_knee, right_ankle) - shank - thigh,
        )

    def _uncross_legs(
        self,
        legs: list[tuple[list[float], tuple[scalar.Vector, scalar.Vector, scalar.Vector]]],
        pelvis_position: scalar.Vector,
        pelvis_rotation: scalar.Matrix,
        goals: _Goals,
    ) -> list[tuple[list[float], tuple[scalar.Vector, scalar.Vector, scalar.Vector]]]:
        """Turn the knees outward, as little as needed, when one leg crosses the other."""
        # Only when the ankles are closer sideways than two shanks (or swapped).
        left_ankle, right_ankle = legs[0][1][2], legs[1][1][2]
        sideways = scalar.apply_transpose(pelvis_rotation, scalar.sub(left_ankle, right_ankle))[1]
        if sideways > 2.0 * self._shank_radius + 0.05:
            return legs
        clearance = self._leg_clearance([legs[0][1], legs[1][1]])
        if clearance >= 0.0:
            return legs
        best = (clearance, legs)
        for swivel in LEG_SWIVEL_STEPS_RAD:
            candidate = [
                self._solve_leg(side, pelvis_position, pelvis_rotation, goals, swivel)
                for side in range(2)
            ]
            gap = self._leg_clearance([candidate[0][1], candidate[1][1]])
            if gap > best[0]:
                best = (gap, candidate)
            if gap >= 0.0:
                break
        return best[1]

    def _pelvis_toward_head(self, goals: _Goals, targets: BodyTargets) -> scalar.Matrix:
        """The pelvis rotation: the tracked one, tilted toward a head beyond the spine's reach.

        The spine starts at the lumbar joint, a pelvis length above the mid-hip
        along the pelvis's z axis. A head target farther from there than the
        straight spine reaches, while it is within the whole torso's reach of
        the waist, is a pelvis whose tracked tilt differs from the body's (a
        posterior tilt, a twist): the pelvis turns about the mid-hip toward the
        head by the least angle that brings the head in reach, so the head and
        hand trackers keep priority over the waist tracker's orientation (its
        error is ``waist_orientation_rad``).
        """
        rotation = goals.waist_rotation or self._heading_rotation(targets)
        head = goals.head_position
        if head is None:
            return rotation
        waist = goals.waist_position
        lumbar = scalar.add(waist, scalar.apply(rotation, self._lumbar_tuple))
        reach = self._spine_reach * (1.0 - 1e-6)
        if math.dist(head, lumbar) <= reach:
            return rotation
        pelvis_length = scalar.norm(self._lumbar_tuple)
        to_head = scalar.sub(head, waist)
        distance = scalar.norm(to_head)
        axis_z = scalar.column(rotation, 2)
        turn_axis = scalar.cross(axis_z, to_head)
        turn_norm = scalar.norm(turn_axis)
        if turn_norm < 1e-9 or distance < 1e-9:
            return rotation
        angle = math.acos(max(-1.0, min(1.0, scalar.dot(axis_z, to_head) / distance)))
        # |head - lumbar(psi)|^2 = D^2 + P^2 - 2 D P cos(angle - psi) = reach^2
        cosine = (distance**2 + pelvis_length**2 - reach**2) / (2.0 * distance * pelvis_length)
        left = math.acos(max(-1.0, min(1.0, cosine)))  # angle still between them at reach
        psi = max(0.0, angle - left)
        turn = scalar.axis_angle_rotation(scalar.scale(turn_axis, 1.0 / turn_norm), psi)
        return scalar.matmul(turn, rotation)

    def _rolled(self, goals: _Goals, targets: BodyTargets) -> _Goals:
        """The goals with soles rolled onto heel or ball: out of reach, or pushing off.

        A flat stance sole farther from its hip than the straight leg reaches is
        turned about its ball (heel up, behind the hip: push-off) or its heel
        (toes up, ahead of it: heel strike) by the least angle that brings the
        ankle in reach, within ``HEEL_RISE_MAX_RAD`` and ``TOE_RISE_MAX_RAD``;
        a sole whose foot asks for a heel rise (``FootState.roll_rad``: the
        gait's pre-swing, and its release in the swing) turns about its ball
        by at least that much. The rolling point stays where the gait put it
        and the toes stay flat behind a raised heel (``self._toe_angles``).
        The pelvis stays on the tracked waist (trackers first); what the roll
        cannot absorb shows as a foot error.
        """
        self._toe_angles = [0.0, 0.0]
        rotation = self._pelvis_rotation
        waist = goals.waist_position
        feet = (targets.left_foot, targets.right_foot)
        reach = self._leg_reach * (1.0 - 1e-6)
        soles, rotations = list(goals.soles), list(goals.foot_rotations)
        changed = False
        for side in range(2):
            asked = min(max(float(feet[side].roll_rad), 0.0), HEEL_RISE_MAX_RAD)
            if not feet[side].in_contact and asked == 0.0:
                continue  # a swinging sole asking for no heel rise stays as the gait put it
            flat = rotations[side]
            ankle = scalar.sub(soles[side], scalar.apply(flat, self._sole_tuples[side]))
            hip = scalar.add(waist, scalar.apply(rotation, self._hip_tuples[side]))
            beyond = feet[side].in_contact and math.dist(ankle, hip) > reach
            if not beyond and asked == 0.0:
                continue
            ahead = beyond and scalar.dot(scalar.sub(ankle, hip), scalar.column(flat, 0)) > 0.0
            pivot_local = self._heel_local if ahead else self._ball_local
            pivot = scalar.add(
                soles[side],
                scalar.apply(flat, scalar.sub(pivot_local, self._sole_tuples[side])),
            )
            sign, limit = (-1.0, TOE_RISE_MAX_RAD) if ahead else (1.0, HEEL_RISE_MAX_RAD)
            theta = 0.0
            if beyond:
                theta = _roll_angle(
                    scalar.sub(pivot, hip), scalar.sub(ankle, pivot), scalar.column(flat, 1),
                    sign, reach, limit,
                )  # fmt: skip
            if not ahead:
                theta = max(theta, asked)
            rotations[side] = scalar.matmul(flat, scalar.axis_rotation(1, sign * theta))
            soles[side] = scalar.add(
                pivot,
                scalar.apply(rotations[side], scalar.sub(self._sole_tuples[side], pivot_local)),
            )
            if not ahead:
                self._toe_angles[side] = theta  # the toes stay flat behind the heel
            changed = True
        if not changed:
            return goals
        return replace(
            goals,
            soles=(soles[0], soles[1]),
            foot_rotations=(rotations[0], rotations[1]),
        )

    def _heading_rotation(self, targets: BodyTargets) -> scalar.Matrix:
        """Pelvis rotation when the waist orientation is not given: upright, feet's mean yaw."""
        left, right = float(targets.left_foot.yaw), float(targets.right_foot.yaw)
        yaw = math.atan2(math.sin(left) + math.sin(right), math.cos(left) + math.cos(right))
        return scalar.axis_rotation(2, yaw)

    def _solve_dls(
        self, targets: BodyTargets, goals: _Goals, start: np.ndarray, refine_only: bool
    ) -> np.ndarray:
        """General DLS toward all targets from ``start``; the root stays where ``start`` has it.

        With ``refine_only`` False (the ``"dls"`` method) the root is first put on
        the waist and the rest of ``start`` (the last tick) is the warm start.
        """
        index = SEGMENT_INDEX
        q0 = start.copy()
        if not refine_only:
            rotation = _matrix_or_none(targets.waist_orientation)
            if rotation is None:
                rotation = self._heading_rotation(targets)
            q0[:3] = targets.waist_position
            q0[3:6] = _root_angles(rotation, q0[3:6])
        positions, orientations = _upper_body_tasks(goals)
        feet = (targets.left_foot, targets.right_foot)
        for side, name in enumerate(("left_foot", "right_foot")):
            weight = 2.0 if feet[side].in_contact else 0.3
            positions.append(
                PositionTask(
                    index[name], self._sole_local[side], np.array(goals.soles[side]), weight
                )
            )
            orientations.append(
                OrientationTask(index[name], _array(goals.foot_rotations[side]), 0.2 * weight)
            )
        return self._dls.solve(q0, positions, orientations, posture=q0).q

    def _should_refine(
        self, errors: dict[str, float], goals: _Goals, state: KinematicState
    ) -> bool:
        """Whether the DLS refinement may improve on the closed forms this tick."""
        if self.config.method != "hybrid" or not self.config.refine:
            return False
        names = [name for name in TRACKER_TARGETS if errors[name] > self.config.tolerance_m]
        # A target beyond its chain's full reach from where the root and legs put the
        # body cannot be helped by the trunk and arms: only the others count.
        # The trunk serves the head first: with the head out of the spine's reach
        # (beyond the straight spine or closer than its full curl) the trunk stays
        # committed to it and the arms keep their closed-form best.
        positions = state.positions
        reachable = []
        for name in names:
            if name == "head" and goals.head_position is not None:
                lumbar = positions[SEGMENT_INDEX["abdomen"]].tolist()
                distance = math.dist(lumbar, goals.head_position)
                if not self._spine_shortest <= distance <= self._spine_reach:
                    return False
                reachable.append(True)
                continue
            side = 0 if name == "left_hand" else 1
            wrist = goals.hand_positions[side]
            if wrist is None:
                continue
            shoulder = positions[SEGMENT_INDEX[f"{name.split('_')[0]}_upper_arm"]].tolist()
            reachable.append(math.dist(shoulder, wrist) <= self._arm_reach)
        return any(reachable)

    def _refine_due(self, errors: dict[str, float]) -> bool:
        """False while the closed forms miss like they did when a refinement last failed.

        A rejected refinement leaves the body on the closed-form branch; skipping the
        same hopeless refinement on the next, similar ticks keeps it there (no jump)
        and costs nothing. It is tried again when the misses change by more than
        ``REFINE_RETRY_CHANGE_M`` or after ``REFINE_RETRY_TICKS`` ticks.
        """
        if self._refined_last or self._rejected_errors is None:
            return True
        self._rejected_ticks += 1
        if self._rejected_ticks >= REFINE_RETRY_TICKS:
            return True
        current = [errors[name] for name in TRACKER_TARGETS]
        for now, then in zip(current, self._rejected_errors, strict=True):
            if math.isfinite(now) != math.isfinite(then):
                return True
            if math.isfinite(now) and abs(now - then) > REFINE_RETRY_CHANGE_M:
                return True
        return False

    def _refine(self, goals: _Goals, start: np.ndarray, warm: bool = False) -> np.ndarray:
        """DLS over trunk and arms toward head and hands (root and legs stay as solved)."""
        positions, orientations = _upper_body_tasks(goals)
        solver = self._upper_dls_warm if warm else self._upper_dls
        return solver.solve(start, positions, orientations).q

    def _measure(self, state: KinematicState, goals: _Goals) -> dict[str, float]:
        """Position (m) and orientation (rad) errors of the pose against the goals."""
        index = SEGMENT_INDEX
        positions = state.positions
        rotations = state.rotations
        nan = float("nan")

        def distance(point: np.ndarray, target: scalar.Vector | None) -> float:
            if target is None:
                return nan
            return math.dist(point.tolist(), target)

        def angle(segment: str, target: scalar.Matrix | None) -> float:
            if target is None:
                return nan
            current = rotations[index[segment]].reshape(-1).tolist()
            trace = sum(target[k] * current[k] for k in range(9))
            return math.acos(max(-1.0, min(1.0, 0.5 * (trace - 1.0))))

        soles = self.kinematics.points(state, self._foot_segments, self._sole_local)
        return {
            "waist": distance(positions[index["pelvis"]], goals.waist_position),
            "head": distance(positions[index["head"]], goals.head_position),
            "left_hand": distance(positions[index["left_hand"]], goals.hand_positions[0]),
            "right_hand": distance(positions[index["right_hand"]], goals.hand_positions[1]),
            "left_foot": distance(soles[0], goals.soles[0]),
            "right_foot": distance(soles[1], goals.soles[1]),
            "waist_orientation_rad": angle("pelvis", goals.waist_rotation),
            "head_orientation_rad": angle("head", goals.head_rotation),
            "left_hand_orientation_rad": angle("left_hand", goals.hand_rotations[0]),
            "right_hand_orientation_rad": angle("right_hand", goals.hand_rotations[1]),
            "left_foot_orientation_rad": angle("left_foot", goals.foot_rotations[0]),
            "right_foot_orientation_rad": angle("right_foot", goals.foot_rotations[1]),
        }



def _roll_angle(
    pivot_from_hip: scalar.Vector,
    ankle_from_pivot: scalar.Vector,
    axis: scalar.Vector,
    sign: float,
    reach: float,
    limit: float,
) -> float:
    """Least roll of a sole about its pivot that brings its ankle within ``reach`` of the hip.

    The roll t lies in [0, limit]; where no roll there reaches, the one that
    brings the ankle nearest. The sole turns by ``sign * t`` about the unit
    ``axis`` (its lateral axis). With w = pivot - hip, v = ankle - pivot and
    Rodrigues' formula,
    |w + R v|^2 = C + A cos t + s B sin t, with C = |w|^2 + |v|^2 + 2 (w.n)(n.v),
    A = 2 (w.v - (w.n)(n.v)) and B = 2 w.(n x v): the first crossing of reach^2
    is t = phi + acos((reach^2 - C) / M), M = hypot(A, sB), phi = atan2(sB, A).
    """
    w, v, n = pivot_from_hip, ankle_from_pivot, axis
    wn, nv = scalar.dot(w, n), scalar.dot(n, v)
    c = scalar.dot(w, w) + scalar.dot(v, v) + 2.0 * wn * nv
    a = 2.0 * (scalar.dot(w, v) - wn * nv)
    b = 2.0 * sign * scalar.dot(w, scalar.cross(n, v))
    size = math.hypot(a, b)
    phi = math.atan2(b, a)
    if size > 0.0 and reach * reach - c >= -size:
        first = (phi + math.acos(min(1.0, (reach * reach - c) / size))) % (2.0 * math.pi)
        if first <= limit:
            return first
    # out of reach at every roll allowed: the nearest, where A cos t + sB sin t is least
    nearest = (phi + math.pi) % (2.0 * math.pi)
    if nearest <= limit:
        return nearest
    ends = (0.0, limit)
    return min(ends, key=lambda t: a * math.cos(t) + b * math.sin(t))


@dataclass(frozen=True)
class _Goals:
    """The targets of one tick as plain tuples (None where not given)."""

    waist_position: scalar.Vector
    waist_rotation: scalar.Matrix | None
    head_position: scalar.Vector | None
    head_rotation: scalar.Matrix | None
    hand_positions: tuple[scalar.Vector | None, scalar.Vector | None]
    hand_rotations: tuple[scalar.Matrix | None, scalar.Matrix | None]
    soles: tuple[scalar.Vector, scalar.Vector]
    foot_rotations: tuple[scalar.Matrix, scalar.Matrix]

    @classmethod
    def of(cls, targets: BodyTargets) -> _Goals:
        """The goals of ``targets``."""
        feet = (targets.left_foot, targets.right_foot)
        waist_rotation = _matrix_or_none(targets.waist_orientation)
        head_position = _vector_or_none(targets.head_position)
        head_rotation = _matrix_or_none(targets.head_orientation)
        return cls(
            waist_position=_as_vector(targets.waist_position),
            waist_rotation=waist_rotation,
            head_position=head_position,
            head_rotation=head_rotation,
            hand_positions=(
                _vector_or_none(targets.left_hand_position),
                _vector_or_none(targets.right_hand_position),
            ),
            hand_rotations=(
                _matrix_or_none(targets.left_hand_orientation),
                _matrix_or_none(targets.right_hand_orientation),
            ),
            soles=(_as_vector(feet[0].position), _as_vector(feet[1].position)),
            foot_rotations=(
                scalar.axis_rotation(2, float(feet[0].yaw)),
                scalar.axis_rotation(2, float(feet[1].yaw)),
            ),
        )


def _as_vector(value: np.ndarray) -> scalar.Vector:
    x, y, z = np.asarray(value, dtype=float).tolist()
    return (x, y, z)


def _vector_or_none(value: np.ndarray) -> scalar.Vector | None:
    vector = _as_vector(value)
    if not all(math.isfinite(v) for v in vector):
        return None
    return vector


def _upper_body_tasks(goals: _Goals) -> tuple[list[PositionTask], list[OrientationTask]]:
    """IK tasks toward the tracked head and hands (world frame, m; orientation weight in m/rad).

    Given targets only; the head weighs ``HEAD_WEIGHT``, the hands 1.
    """
    positions: list[PositionTask] = []
    orientations: list[OrientationTask] = []
    for name, position, rotation in (
        ("head", goals.head_position, goals.head_rotation),
        ("left_hand", goals.hand_positions[0], goals.hand_rotations[0]),
        ("right_hand", goals.hand_positions[1], goals.hand_rotations[1]),
    ):
        segment = SEGMENT_INDEX[name]
        weight = HEAD_WEIGHT if name == "head" else 1.0
        if position is not None:
            positions.append(PositionTask(segment, np.zeros(3), np.array(position), weight))
        if rotation is not None:
            orientations.append(
                OrientationTask(segment, _array(rotation), weight * ORIENTATION_WEIGHT_M_PER_RAD)
            )
    return positions, orientations


def _matrix_or_none(quaternion: np.ndarray) -> scalar.Matrix | None:
    w, x, y, z = np.asarray(quaternion, dtype=float).tolist()
    if not all(math.isfinite(v) for v in (w, x, y, z)):
        return None
    return scalar.from_quaternion(w, x, y, z)


def _array(matrix: scalar.Matrix) -> np.ndarray:
    return np.array(matrix).reshape(3, 3)


def _largest(errors: dict[str, float], names: tuple[str, ...]) -> float:
    """Largest finite error among ``names`` (0 when none is finite)."""
    return max((errors[name] for name in names if math.isfinite(errors[name])), default=0.0)


def _root_angles(rotation: scalar.Matrix, previous: np.ndarray) -> tuple[float, float, float]:
    """Yaw, pitch, roll (z, y, x) of the pelvis rotation, yaw unwrapped near ``previous``."""
    yaw, pitch, roll = scalar.euler(rotation, (2, 1, 0))
    last = float(previous[0])
    yaw = last + (yaw - last + math.pi) % (2 * math.pi) - math.pi
    return yaw, pitch, roll
