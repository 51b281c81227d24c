"""Closed-form inverse kinematics of the limbs and the spine (the fast path of ``Body``).

Limbs are solved on the *left* side: a right limb is the mirror image
(``M p``, ``M R M`` with ``M = diag(1, -1, 1)``) of a left one, which the joint
conventions of ``footfall.client.body.skeleton`` make exact (a positive angle is the
same anatomical motion on both sides). World frame, m, rad; rotations are
segment-to-world matrices as 9-tuples (``footfall.client.body.scalar``: one limb's
algebra is a few hundred flops, cheaper in plain floats than in numpy calls).
Results are joint angles clipped to the limits; the caller recomputes the
reached poses by forward kinematics, so a clipped angle shows as an error and
is never hidden.

``solve_leg`` and the arm's per-pole solve run as compiled twins
(``client/body/_analytic.c``) when they are built (``ANALYTIC_COMPILED``
tells): the same operations in the same order, equal to the last bit
(tests/test_analytic.py), without the interpreter's cost per operation.
``solve_leg_python`` and ``arm_from_pole_python`` are the Python ones.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Callable
from types import ModuleType

from footfall.client.body import scalar
from footfall.client.body.scalar import Matrix, Vector

_kernel: ModuleType | None
try:
    from footfall.client.body import _analytic as _kernel
except ImportError:  # pragma: no cover - only without a compiler
    _kernel = None

ANALYTIC_COMPILED = _kernel is not None
"""True when ``solve_leg`` and the arms' per-pole solve run compiled."""

PREFERRED_SUPINATION_RAD = 0.5
"""Forearm twist from the palms-down rest that the elbow swivel aims for, rad."""

ELBOW_SWIVEL_STEPS_RAD = (0.5, -0.5, 1.0, -1.0, 1.6, -1.6, 2.3, -2.3)
"""Elbow swivels about the shoulder-wrist line tried when the preferred one would take
the shoulder or the wrist past a limit, rad (the nearest fitting one is then refined)."""
SWIVEL_BISECTIONS = 6
"""Bisection steps between the preferred swivel and the first one that fits the limits."""
SWIVEL_MISS_TIE_M = 0.005
"""Wrist misses closer than this count as a tie when no swivel fits the limits, m: the
one tried first (last tick's side) or clipped least then stays."""

CLAVICLE_REACH_BAND = 0.08
"""Fraction of arm reach over which the clavicle comes in as the wrist goes out of reach."""

_HIP_AXES, _HIP_SIGNS = (1, 0, 2), (-1.0, 1.0, 1.0)
_ANKLE_AXES, _ANKLE_SIGNS = (1, 0, 2), (-1.0, -1.0, 1.0)
_SHOULDER_AXES, _SHOULDER_SIGNS = (0, 2, 1), (1.0, -1.0, 1.0)
_WRIST_AXES, _WRIST_SIGNS = (1, 0, 2), (-1.0, -1.0, -1.0)
_SPINE_AXES, _SPINE_SIGNS = (1, 0, 2), (1.0, 1.0, 1.0)


def two_bone(
    root: Vector, target: Vector, pole: Vector, upper_length: float, lower_length: float
) -> tuple[Vector, Vector, Vector, Vector]:
    """Middle joint of a two-bone chain from its root to a target, bending toward a pole.

    The chain is straight toward the target when the target is out of reach and
    as folded as the bones allow when it is too close.

    Args:
        root: Root joint (hip, shoulder), m.
        target: End joint target (ankle, wrist), m.
        pole: Direction the middle joint should point to (any length); only its
            part perpendicular to root->target counts.
        upper_length: Length of the root bone, m.
        lower_length: Length of the end bone, m.

    Returns:
        ``(middle, end, axis_unit, bend)``: the middle joint, the end joint
        actually reached, the unit root->target direction and the unit
        direction, perpendicular to it, toward which the middle joint bends.
    """
    offset = scalar.sub(target, root)
    distance = scalar.norm(offset)
    axis_unit = scalar.unit(offset, (0.0, 0.0, -1.0))
    reach = scalar.clip(
        distance,
        abs(upper_length - lower_length) + 1e-6,
        (upper_length + lower_length) * (1.0 - 1e-9),
    )
    bend = scalar.sub(pole, scalar.scale(axis_unit, scalar.dot(pole, axis_unit)))
    if scalar.norm(bend) < 1e-9:
        # A pole along the chain axis (the caller's to avoid): any perpendicular.
        helper = (1.0, 0.0, 0.0) if abs(axis_unit[0]) < 0.9 else (0.0, 0.0, -1.0)
        bend = scalar.sub(helper, scalar.scale(axis_unit, scalar.dot(helper, axis_unit)))
    bend = scalar.unit(bend)
    cos_root = (upper_length**2 + reach**2 - lower_length**2) / (2.0 * upper_length * reach)
    cos_root = scalar.clip(cos_root, -1.0, 1.0)
    sin_root = math.sqrt(1.0 - cos_root * cos_root)
    middle = scalar.add(
        root,
        scalar.add(
            scalar.scale(axis_unit, upper_length * cos_root),
            scalar.scale(bend, upper_length * sin_root),
        ),
    )
    end = scalar.add(root, scalar.scale(axis_unit, reach))
    return middle, end, axis_unit, bend


def _summed_gaps(wanted: list[float], got: list[float]) -> float:
    """Sum of |wanted - got|, added left to right, as the compiled twin adds.

    (``sum`` of floats compensates its rounding from Python 3.12 on.)
    """
    total = 0.0
    for w, g in zip(wanted, got, strict=True):
        total += abs(w - g)
    return total


def _clipped(values: list[float], lower: list[float], upper: list[float]) -> list[float]:
    return [scalar.clip(v, lo, hi) for v, lo, hi in zip(values, lower, upper, strict=True)]


def solve_leg_python(
    pelvis_position: Vector,
    pelvis_rotation: Matrix,
    hip_offset: Vector,
    thigh_length: float,
    shank_length: float,
    sole_centre_local: Vector,
    sole_target: Vector,
    foot_rotation: Matrix,
    lower: list[float],
    upper: list[float],
    swivel: float = 0.0,
) -> tuple[list[float], tuple[Vector, Vector, Vector]]:
    """Hip (3), knee (1) and ankle (3) angles of a left leg.

    The knee bends in the plane through hip and ankle that contains the foot's
    forward axis, so it points the way the foot does and the ankle can put the
    sole flat; the knee never hyperextends (its lower limit).

    Args:
        pelvis_position: Pelvis origin (mid-hip), m.
        pelvis_rotation: Pelvis rotation.
        hip_offset: Left hip joint in the pelvis frame, m.
        thigh_length: Hip to knee, m.
        shank_length: Knee to ankle, m.
        sole_centre_local: Sole centre in the foot frame, m.
        sole_target: Sole centre target, m.
        foot_rotation: Foot rotation target.
        lower: Lower limits of hip (3), knee, ankle (3), rad.
        upper: Upper limits, rad.
        swivel: Rotation of the knee's plane about the hip-ankle line away from the
            foot's forward axis, rad (positive turns the knee outward); the ankle's
            inversion and adduction take up the difference.

    Returns:
        ``(angles, (hip, knee, ankle))``: hip flexion, abduction, external
        rotation, knee flexion, ankle dorsiflexion, inversion, adduction; and the
        joint centres of the solution (before limits), m.
    """
    hip = scalar.add(pelvis_position, scalar.apply(pelvis_rotation, hip_offset))
    forward = scalar.column(foot_rotation, 0)
    target_rotation = foot_rotation
    angles: list[float] = []
    for _ in range(3):
        # Later passes only when the ankle could not hold the foot's orientation: the
        # sole centre is then aimed at with the foot as the clipped ankle leaves it.
        ankle = scalar.sub(sole_target, scalar.apply(target_rotation, sole_centre_local))
        pole = forward
        if swivel != 0.0:
            # The hip-ankle line points down: turning by -swivel about it turns the pole
            # to the left of the foot's forward axis, the outside of a left leg.
            axis = scalar.unit(scalar.sub(ankle, hip))
            pole = scalar.apply(scalar.axis_angle_rotation(axis, -swivel), forward)
        knee, ankle_reached, axis_unit, bend = two_bone(
            hip, ankle, pole, thigh_length, shank_length
        )
        thigh_z = scalar.scale(scalar.sub(hip, knee), 1.0 / thigh_length)
        thigh_y = scalar.unit(scalar.cross(bend, axis_unit))
        thigh_x = scalar.cross(thigh_y, thigh_z)
        thigh = scalar.from_columns(thigh_x, thigh_y, thigh_z)
        hip_angles = scalar.joint_angles(
            scalar.transpose_matmul(pelvis_rotation, thigh), _HIP_AXES, _HIP_SIGNS
        )
        hip_angles = _clipped(hip_angles, lower[:3], upper[:3])
        thigh = scalar.matmul(
            pelvis_rotation, scalar.joint_rotation(_HIP_AXES, _HIP_SIGNS, hip_angles)
        )
        shank_direction = scalar.apply_transpose(thigh, scalar.sub(ankle_reached, knee))
        knee_angle = scalar.clip(
            math.atan2(-shank_direction[0], -shank_direction[2]), lower[3], upper[3]
        )
        shank = scalar.matmul(thigh, scalar.axis_rotation(1, knee_angle))
        wanted = scalar.joint_angles(
            scalar.transpose_matmul(shank, foot_rotation), _ANKLE_AXES, _ANKLE_SIGNS
        )
        ankle_angles = _clipped(wanted, lower[4:], upper[4:])
        angles = [*hip_angles, knee_angle, *ankle_angles]
        if ankle_angles == wanted:
            break
        target_rotation = scalar.matmul(
            shank, scalar.joint_rotation(_ANKLE_AXES, _ANKLE_SIGNS, ankle_angles)
        )
    return angles, (hip, knee, ankle_reached)


def solve_arm(
    thorax_position: Vector,
    thorax_rotation: Matrix,
    clavicle_offset: Vector,
    clavicle_vector: Vector,
    upper_arm_length: float,
    forearm_length: float,
    wrist_target: Vector,
    hand_rotation: Matrix | None,
    lower: list[float],
    upper: list[float],
    previous_swivel: float = 0.0,
    previous_angles: list[float] | None = None,
) -> tuple[list[float], float]:
    """Clavicle (2), shoulder (3), elbow (1), forearm (1) and wrist (2) angles of a left arm.

    The elbow swivel is chosen so that, with the hand orientation given, the
    forearm twist lands near ``PREFERRED_SUPINATION_RAD`` with a straight wrist
    (the elbow then points along -x of the untwisted forearm frame), and down,
    back and out otherwise.

    Args:
        thorax_position: Thorax origin, m.
        thorax_rotation: Thorax rotation.
        clavicle_offset: Sternoclavicular joint in the thorax frame, m.
        clavicle_vector: Clavicle joint to shoulder joint, clavicle frame, m.
        upper_arm_length: Shoulder to elbow, m.
        forearm_length: Elbow to wrist, m.
        wrist_target: Wrist target, m.
        hand_rotation: Hand rotation target, or None when not given.
        lower: Lower limits in the order of the returned angles, rad.
        upper: Upper limits, rad.
        previous_swivel: The swivel this arm used last tick (its side is tried first).
        previous_angles: This arm's 9 angles last tick (to stay on the same of two
            equivalent shoulder angle sets).

    Returns:
        ``(angles, swivel)``: clavicle protraction, elevation; shoulder abduction,
        flexion, rotation; elbow flexion; forearm supination; wrist flexion, radial
        deviation; and the elbow swivel about the shoulder-wrist line away from the
        preferred one (0 unless that one would pass a limit), rad.
    """
    clavicle_origin = scalar.add(thorax_position, scalar.apply(thorax_rotation, clavicle_offset))
    shoulder = scalar.add(clavicle_origin, scalar.apply(thorax_rotation, clavicle_vector))
    # The clavicle stays at rest unless the wrist is out of the arm's reach; then it
    # turns the shoulder toward the target (protraction forward, elevation up), fully
    # once the target is CLAVICLE_REACH_BAND of the reach beyond it.
    reach = upper_arm_length + forearm_length
    overreach = scalar.norm(scalar.sub(wrist_target, shoulder)) - reach
    clavicle_angles = [0.0, 0.0]
    clavicle = thorax_rotation
    if overreach > 0.0:
        share = min(1.0, overreach / (CLAVICLE_REACH_BAND * reach))
        local = scalar.apply_transpose(thorax_rotation, scalar.sub(wrist_target, clavicle_origin))
        protraction = math.atan2(local[0], max(local[1], 1e-9))
        rest_elevation = math.atan2(clavicle_vector[2], clavicle_vector[1])
        elevation = math.atan2(local[2], math.hypot(local[0], local[1])) - rest_elevation
        clavicle_angles = _clipped([share * protraction, share * elevation], lower[:2], upper[:2])
        clavicle = scalar.matmul(
            thorax_rotation, scalar.joint_rotation((2, 0), (-1.0, 1.0), clavicle_angles)
        )
        shoulder = scalar.add(clavicle_origin, scalar.apply(clavicle, clavicle_vector))
    default_direction = scalar.apply(thorax_rotation, (-0.35, 0.35, -1.0))
    if hand_rotation is None:
        pole = default_direction
    else:
        twist = PREFERRED_SUPINATION_RAD
        hint = scalar.apply(hand_rotation, (-math.cos(twist), 0.0, math.sin(twist)))
        pole = scalar.add(hint, scalar.scale(default_direction, 0.2))
    axis = scalar.unit(scalar.sub(wrist_target, shoulder))

    def attempt(swivel: float) -> tuple[float, list[float]]:
        turned = pole
        if swivel:
            turned = scalar.apply(scalar.axis_angle_rotation(axis, swivel), pole)
        return arm_from_pole(
            clavicle,
            shoulder,
            wrist_target,
            turned,
            upper_arm_length,
            forearm_length,
            hand_rotation,
            lower,
            upper,
            previous_angles,
        )

    def miss(angles: list[float]) -> float:
        """How far the clipped shoulder and elbow angles leave the wrist from its target, m."""
        reached = arm_wrist(clavicle, shoulder, angles, upper_arm_length, forearm_length)
        return scalar.norm(scalar.sub(reached, wrist_target))

    violation, angles = attempt(0.0)
    if violation <= 1e-9:
        return [*clavicle_angles, *angles], 0.0
    # The preferred swivel passes a limit: the least swivel that does not, searched on
    # last tick's side first (no flip between two equally good sides), then refined
    # by bisection so the elbow moves continuously with the targets. Should none fit
    # (a wrist the limits keep the hand from, such as one at the shoulder), the one
    # leaving the wrist nearest its target: the clipped angles alone say little about
    # where the hand ends up (one far swivel clipped least but put the hand 0.6 m off).
    best = (violation, angles, 0.0, miss(angles))
    steps = sorted(ELBOW_SWIVEL_STEPS_RAD, key=lambda step: (step * previous_swivel < 0, abs(step)))
    for swivel in steps:
        violation, angles = attempt(swivel)
        if violation <= 1e-9:
            best = (violation, angles, swivel, 0.0)
            inside, outside = swivel, 0.0
            for _ in range(SWIVEL_BISECTIONS):
                middle = 0.5 * (inside + outside)
                middle_violation, middle_angles = attempt(middle)
                if middle_violation <= 1e-9:
                    inside, best = middle, (middle_violation, middle_angles, middle, 0.0)
                else:
                    outside = middle
            break
        distance = miss(angles)
        if distance < best[3] - SWIVEL_MISS_TIE_M or (
            distance <= best[3] + SWIVEL_MISS_TIE_M and violation < best[0] - 1e-9
        ):
            best = (violation, angles, swivel, distance)
    return [*clavicle_angles, *best[1]], best[2]


def arm_wrist(
    clavicle: Matrix,
    shoulder: Vector,
    angles: list[float],
    upper_arm_length: float,
    forearm_length: float,
) -> Vector:
    """Wrist of a left arm from its shoulder and elbow angles (``arm_from_pole``'s first 4), m.

    The forearm's supination and the wrist angles turn the hand about the wrist:
    they do not move it.
    """
    upper_arm = scalar.matmul(
        clavicle, scalar.joint_rotation(_SHOULDER_AXES, _SHOULDER_SIGNS, angles[:3])
    )
    elbow = scalar.add(shoulder, scalar.apply(upper_arm, (0.0, upper_arm_length, 0.0)))
    forearm = scalar.matmul(upper_arm, scalar.axis_rotation(2, -angles[3]))
    return scalar.add(elbow, scalar.apply(forearm, (0.0, forearm_length, 0.0)))


def arm_from_pole_python(
    clavicle: Matrix,
    shoulder: Vector,
    wrist_target: Vector,
    pole: Vector,
    upper_arm_length: float,
    forearm_length: float,
    hand_rotation: Matrix | None,
    lower: list[float],
    upper: list[float],
    previous_angles: list[float] | None = None,
) -> tuple[float, list[float]]:
    """Shoulder, elbow, forearm and wrist angles for one elbow pole.

    Returns:
        ``(violation, angles)``: how far shoulder, elbow and wrist angles had to
        be clipped (rad, summed; the elbow's only beyond the clip the target's
        distance forces) and the 7 angles.
    """
    elbow, wrist, axis_unit, bend = two_bone(
        shoulder, wrist_target, pole, upper_arm_length, forearm_length
    )
    arm_y = scalar.scale(scalar.sub(elbow, shoulder), 1.0 / upper_arm_length)
    arm_z = scalar.cross(axis_unit, bend)
    arm_z = scalar.unit(scalar.sub(arm_z, scalar.scale(arm_y, scalar.dot(arm_z, arm_y))))
    arm_x = scalar.cross(arm_y, arm_z)
    upper_arm = scalar.from_columns(arm_x, arm_y, arm_z)
    wanted = scalar.joint_angles_within(
        scalar.transpose_matmul(clavicle, upper_arm),
        _SHOULDER_AXES,
        _SHOULDER_SIGNS,
        lower[2:5],
        upper[2:5],
        None if previous_angles is None else previous_angles[2:5],
    )
    shoulder_angles = _clipped(wanted, lower[2:5], upper[2:5])
    violation = _summed_gaps(wanted, shoulder_angles)
    upper_arm = scalar.matmul(
        clavicle, scalar.joint_rotation(_SHOULDER_AXES, _SHOULDER_SIGNS, shoulder_angles)
    )
    forearm_direction = scalar.apply_transpose(upper_arm, scalar.sub(wrist, elbow))
    elbow_wanted = math.atan2(forearm_direction[0], forearm_direction[1])
    elbow_angle = scalar.clip(elbow_wanted, lower[5], upper[5])
    # The elbow's clip counts beyond what the target's distance alone forces (a wrist
    # closer to the shoulder than the folded arm reaches): the rest comes from a clipped
    # shoulder turning the forearm away, which can leave the wrist far off its target.
    forearm_unit = scalar.scale(scalar.sub(wrist, elbow), 1.0 / forearm_length)
    folded = math.atan2(
        scalar.norm(scalar.cross(arm_y, forearm_unit)), scalar.dot(arm_y, forearm_unit)
    )
    forced = abs(folded - scalar.clip(folded, lower[5], upper[5]))
    violation += max(0.0, abs(elbow_wanted - elbow_angle) - forced)
    if hand_rotation is None:
        # No orientation given: a relaxed, half-supinated hand in line with the forearm.
        wrist_wanted = [0.8, 0.0, 0.0]
    else:
        forearm = scalar.matmul(upper_arm, scalar.axis_rotation(2, -elbow_angle))
        wrist_wanted = scalar.joint_angles(
            scalar.transpose_matmul(forearm, hand_rotation), _WRIST_AXES, _WRIST_SIGNS
        )
    wrist_angles = _clipped(wrist_wanted, lower[6:], upper[6:])
    violation += _summed_gaps(wrist_wanted, wrist_angles)
    return violation, [*shoulder_angles, elbow_angle, *wrist_angles]


solve_leg: Callable[..., tuple[list[float], tuple[Vector, Vector, Vector]]] = (
    solve_leg_python if _kernel is None else _kernel.solve_leg
)
"""``solve_leg_python``, compiled when built."""
arm_from_pole: Callable[..., tuple[float, list[float]]] = (
    arm_from_pole_python if _kernel is None else _kernel.arm_from_pole
)
"""``arm_from_pole_python``, compiled when built."""


class SpineSolver:
    """Lumbar, thoracic, neck and head angles that put the head joint on its target.

    The thoracic and neck joints share one flexion angle theta (the spine curls
    evenly, which sets the lumbar-to-head distance); the lumbar joint aims the
    curled chain at the target and carries the trunk's twist (a rotation about
    the lumbar-to-head line, which leaves the head where it is); the neck's own
    twist (about its long axis, which does not move the head joint either) and
    the head joint give the head its orientation.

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
        count = 2048
        thetas = [max_flexion * k / count for k in range(count + 1)]
        distances = [scalar.norm(self._chain_end(theta)) for theta in thetas]
        # Distance falls as theta grows: store ascending distance for bisection.
        self._distances = distances[::-1]
        self._thetas = thetas[::-1]
        self.shortest_distance = self._distances[0]
        """Lumbar-to-head distance of the fully curled chain, m."""

    def _chain_end(self, theta: float) -> Vector:
        first, second, third = self.lengths
        return (
            second * math.sin(theta) + third * math.sin(2 * theta),
            0.0,
            first + second * math.cos(theta) + third * math.cos(2 * theta),
        )

    def flexion_for_distance(self, distance: float) -> float:
        """Shared flexion theta whose curled chain spans ``distance`` m (clipped to the range)."""
        distances = self._distances
        if distance <= distances[0]:
            return self._thetas[0]
        if distance >= distances[-1]:
            return 0.0
        k = bisect.bisect_left(distances, distance)
        fraction = (distance - distances[k - 1]) / (distances[k] - distances[k - 1])
        return self._thetas[k - 1] + fraction * (self._thetas[k] - self._thetas[k - 1])

    def solve(
        self,
        lumbar_position: Vector,
        pelvis_rotation: Matrix,
        head_target: Vector,
        head_rotation: Matrix | None,
        twist_share: float,
        lower: list[float],
        upper: list[float],
    ) -> tuple[list[float], Matrix, Matrix]:
        """Spine angles for one head target.

        Args:
            lumbar_position: Lumbar joint in the world, m.
            pelvis_rotation: Pelvis rotation.
            head_target: Head joint target, m.
            head_rotation: Head rotation target, or None when not given.
            twist_share: Fraction of the head's yaw relative to the pelvis that the
                trunk takes (the rest goes to neck and head).
            lower: Lower limits of lumbar, thoracic, neck, head (3 each), rad.
            upper: Upper limits, rad.

        Returns:
            ``(angles, abdomen_rotation, thorax_rotation)``: the 12 angles
            (flexion, lateral bending, rotation of each joint) and the world
            rotations of abdomen and thorax they give.
        """
        target = scalar.apply_transpose(pelvis_rotation, scalar.sub(head_target, lumbar_position))
        distance = scalar.norm(target)
        theta = self.flexion_for_distance(distance)
        theta = min(max(theta, lower[3], lower[6]), upper[3], upper[6])
        end_unit = scalar.unit(self._chain_end(theta))
        target_unit = scalar.unit(target)
        aim = scalar.rotation_between(end_unit, target_unit)
        relative_yaw = 0.0
        if head_rotation is not None:
            relative = scalar.transpose_matmul(pelvis_rotation, head_rotation)
            relative_yaw = math.atan2(relative[3], relative[0])
        twist = scalar.axis_angle_rotation(target_unit, twist_share * relative_yaw)
        lumbar = scalar.joint_angles(scalar.matmul(twist, aim), _SPINE_AXES, _SPINE_SIGNS)
        lumbar = _clipped(lumbar, lower[:3], upper[:3])
        thoracic = _clipped([theta, 0.0, 0.0], lower[3:6], upper[3:6])
        abdomen = scalar.matmul(
            pelvis_rotation, scalar.joint_rotation(_SPINE_AXES, _SPINE_SIGNS, lumbar)
        )
        thorax = scalar.matmul(abdomen, scalar.joint_rotation(_SPINE_AXES, _SPINE_SIGNS, thoracic))
        if head_rotation is None:
            neck = _clipped([theta, 0.0, 0.0], lower[6:9], upper[6:9])
            head = _clipped([0.0, 0.0, 0.0], lower[9:], upper[9:])
        else:
            bent = scalar.matmul(thorax, scalar.axis_rotation(1, theta))
            remaining = scalar.transpose_matmul(bent, head_rotation)
            neck_twist = 0.5 * math.atan2(remaining[3], remaining[0])
            neck = _clipped([theta, 0.0, neck_twist], lower[6:9], upper[6:9])
            neck_rotation = scalar.matmul(
                thorax, scalar.joint_rotation(_SPINE_AXES, _SPINE_SIGNS, neck)
            )
            head = scalar.joint_angles(
                scalar.transpose_matmul(neck_rotation, head_rotation), _SPINE_AXES, _SPINE_SIGNS
            )
            head = _clipped(head, lower[9:], upper[9:])
        return [*lumbar, *thoracic, *neck, *head], abdomen, thorax
