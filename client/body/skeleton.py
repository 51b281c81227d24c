"""The kinematic tree of the avatar: segments, joints, degrees of freedom, limits.

Rest pose: an upright T-pose facing +x with the palms down, every segment frame
parallel to the world frame (x forward, y left, z up), so that the tracked
frames of ``footfall.client.tracking`` (pelvis, head, hands) are the segment frames
themselves. A segment's origin is its proximal joint; ``joint_offsets[k]`` is
the position of that joint in the parent's frame.

Each joint turns its segment by a product of rotations about its own (moving)
axes: ``R_local = R_a1(s1 q1) R_a2(s2 q2) R_a3(s3 q3)``, the axes and signs of
``DOF_TABLE``. Right-side joints mirror the left (reflection y -> -y), so a
positive angle is the same anatomical motion on both sides and the limits are
shared. The root (pelvis) has three translations and three rotations (z, y, x:
yaw, pitch, roll). 52 degrees of freedom in all.

Segment lengths and masses come from ``footfall.client.body.anthropometry`` (de Leva
1996). Joint ranges are round figures inside the usual clinical ranges of
motion (American Academy of Orthopaedic Surgeons tables), narrowed where the
avatar should not go (e.g. no knee hyperextension).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from footfall.client.body import anthropometry
from footfall.state import Skeleton

X, Y, Z = 0, 1, 2
DEG = np.pi / 180.0

TORSO_SCALE_RANGE: tuple[float, float] = (0.6, 1.4)
"""Accepted factors between a measured torso length and the table's."""
ARM_SCALE_RANGE: tuple[float, float] = (0.7, 1.3)
"""Accepted factors between a measured arm length (shoulder to wrist) and the table's."""
SHOULDER_SCALE_RANGE: tuple[float, float] = (0.6, 1.5)
"""Accepted factors between a measured shoulder width and the table's."""

ROOT_TRANSLATION_DOFS: tuple[str, str, str] = ("pelvis_tx", "pelvis_ty", "pelvis_tz")
"""Names of the root translation coordinates (world frame, m), q[0:3]."""


@dataclass(frozen=True)
class DofSpec:
    """One rotational degree of freedom of the left (or midline) side.

    Attributes:
        name: Joint angle name without the side prefix.
        axis: Axis index (0 = x, 1 = y, 2 = z) in the joint's moving frame.
        sign: +1 or -1: the rotation is ``R_axis(sign * q)``.
        lower_deg: Lower limit, in degrees.
        upper_deg: Upper limit, in degrees.
    """

    name: str
    axis: int
    sign: float
    lower_deg: float
    upper_deg: float


# segment name -> (parent name, degrees of freedom). Sided segments are given once
# for the left side.
_ROOT_DOFS = (
    DofSpec("pelvis_yaw", Z, 1.0, -1e9, 1e9),
    DofSpec("pelvis_pitch", Y, 1.0, -1e9, 1e9),
    DofSpec("pelvis_roll", X, 1.0, -1e9, 1e9),
)
_SPINE = {
    "abdomen": (
        "pelvis",
        (
            DofSpec("lumbar_flexion", Y, 1.0, -25.0, 60.0),
            DofSpec("lumbar_lateral_bending", X, 1.0, -25.0, 25.0),
            DofSpec("lumbar_rotation", Z, 1.0, -35.0, 35.0),
        ),
    ),
    "thorax": (
        "abdomen",
        (
            DofSpec("thoracic_flexion", Y, 1.0, -25.0, 45.0),
            DofSpec("thoracic_lateral_bending", X, 1.0, -25.0, 25.0),
            DofSpec("thoracic_rotation", Z, 1.0, -35.0, 35.0),
        ),
    ),
    "neck": (
        "thorax",
        (
            DofSpec("neck_flexion", Y, 1.0, -45.0, 45.0),
            DofSpec("neck_lateral_bending", X, 1.0, -35.0, 35.0),
            DofSpec("neck_rotation", Z, 1.0, -60.0, 60.0),
        ),
    ),
    "head": (
        "neck",
        (
            DofSpec("head_flexion", Y, 1.0, -35.0, 35.0),
            DofSpec("head_lateral_bending", X, 1.0, -25.0, 25.0),
            DofSpec("head_rotation", Z, 1.0, -45.0, 45.0),
        ),
    ),
}
_ARM = {
    "clavicle": (
        "thorax",
        (
            DofSpec("clavicle_protraction", Z, -1.0, -20.0, 25.0),
            DofSpec("clavicle_elevation", X, 1.0, -10.0, 35.0),
        ),
    ),
    "upper_arm": (
        "clavicle",
        (
            DofSpec("shoulder_abduction", X, 1.0, -110.0, 110.0),
            DofSpec("shoulder_flexion", Z, -1.0, -60.0, 135.0),
            DofSpec("shoulder_rotation", Y, 1.0, -90.0, 90.0),
        ),
    ),
    "forearm": (
        "upper_arm",
        (
            DofSpec("elbow_flexion", Z, -1.0, 0.0, 150.0),
            DofSpec("forearm_supination", Y, -1.0, -20.0, 160.0),
        ),
    ),
    "hand": (
        "forearm",
        (
            DofSpec("wrist_flexion", X, -1.0, -70.0, 80.0),
            DofSpec("wrist_radial_deviation", Z, -1.0, -35.0, 25.0),
        ),
    ),
}
_LEG = {
    "thigh": (
        "pelvis",
        (
            DofSpec("hip_flexion", Y, -1.0, -30.0, 125.0),
            DofSpec("hip_abduction", X, 1.0, -30.0, 50.0),
            DofSpec("hip_external_rotation", Z, 1.0, -40.0, 40.0),
        ),
    ),
    "shank": ("thigh", (DofSpec("knee_flexion", Y, 1.0, 0.0, 150.0),)),
    "foot": (
        "shank",
        (
            DofSpec("ankle_dorsiflexion", Y, -1.0, -50.0, 40.0),
            DofSpec("ankle_inversion", X, -1.0, -20.0, 30.0),
            DofSpec("ankle_adduction", Z, 1.0, -15.0, 15.0),
        ),
    ),
    "toes": ("foot", (DofSpec("toe_dorsiflexion", Y, -1.0, -30.0, 60.0),)),
}

SEGMENT_NAMES: tuple[str, ...] = (
    "pelvis", "abdomen", "thorax", "neck", "head",
    "left_clavicle", "left_upper_arm", "left_forearm", "left_hand",
    "right_clavicle", "right_upper_arm", "right_forearm", "right_hand",
    "left_thigh", "left_shank", "left_foot", "left_toes",
    "right_thigh", "right_shank", "right_foot", "right_toes",
)  # fmt: skip
"""Segments in tree order (every parent before its children)."""

SEGMENT_INDEX: dict[str, int] = {name: k for k, name in enumerate(SEGMENT_NAMES)}
PELVIS, HEAD = SEGMENT_INDEX["pelvis"], SEGMENT_INDEX["head"]
LEFT_HAND, RIGHT_HAND = SEGMENT_INDEX["left_hand"], SEGMENT_INDEX["right_hand"]
LEFT_FOOT, RIGHT_FOOT = SEGMENT_INDEX["left_foot"], SEGMENT_INDEX["right_foot"]

MIRROR = np.diag([1.0, -1.0, 1.0])
"""Reflection across the sagittal plane (y -> -y) that maps the left side to the right."""


def _segment_dofs(name: str) -> tuple[str, tuple[DofSpec, ...], str]:
    """(parent name, dof specs, side prefix) of a segment."""
    if name == "pelvis":
        return "", _ROOT_DOFS, ""
    if name in _SPINE:
        return _SPINE[name][0], _SPINE[name][1], ""
    side, _, base = name.partition("_")
    table = _ARM if base in _ARM else _LEG
    parent, dofs = table[base]
    parent_name = parent if parent in ("thorax", "pelvis") else f"{side}_{parent}"
    return parent_name, dofs, side + "_"


@dataclass(frozen=True)
class BodyModel:
    """Numerical description of the tree, built once per body (arrays, read-only use).

    Attributes:
        segment_names: ``SEGMENT_NAMES``.
        parents: ``(S,)`` parent index, -1 for the root.
        joint_offsets: ``(S, 3)`` proximal joint of each segment in its parent's
            frame, m (zero for the root).
        distal_offsets: ``(S, 3)`` distal end in the segment's own frame, m.
        masses: ``(S,)`` segment masses, kg.
        com_local: ``(S, 3)`` segment CoM in the segment frame, m.
        inertia_local: ``(S, 3)`` principal moments about the CoM along the
            segment frame axes (x, y, z), kg m^2.
        radii: ``(S,)`` drawing radii, m.
        joint_names: ``(J,)`` names of the coordinates of ``q``: three root
            translations, then one entry per rotational DOF in segment order.
        lower: ``(J,)`` lower limits (m for translations, rad for angles).
        upper: ``(J,)`` upper limits.
        slot_dof: ``(S, 3)`` index in ``q`` of the rotation in each of a
            segment's three rotation slots, -1 for an empty slot.
        slot_axis: ``(S, 3)`` axis of each slot (0 for an empty slot).
        slot_sign: ``(S, 3)`` sign of each slot (0 for an empty slot).
        dof_segment: ``(J,)`` segment moved by each coordinate.
        levels: Segment indices grouped by depth in the tree (root excluded),
            for level-by-level forward kinematics.
        sole_centre_local: ``(3,)`` centre of the sole (ground contact), in the
            left foot frame, m (the right foot's is mirrored).
        sole_length_m: Heel to toe tip, m.
        height_m: Standing height, m.
        mass_kg: Body mass, m.
        sex: Reference population of the table.
    """

    segment_names: tuple[str, ...]
    parents: np.ndarray
    joint_offsets: np.ndarray
    distal_offsets: np.ndarray
    masses: np.ndarray
    com_local: np.ndarray
    inertia_local: np.ndarray
    radii: np.ndarray
    joint_names: tuple[str, ...]
    lower: np.ndarray
    upper: np.ndarray
    slot_dof: np.ndarray
    slot_axis: np.ndarray
    slot_sign: np.ndarray
    dof_segment: np.ndarray
    levels: tuple[np.ndarray, ...]
    sole_centre_local: np.ndarray
    sole_length_m: float
    height_m: float
    mass_kg: float
    sex: str

    @property
    def n_dofs(self) -> int:
        """Number of coordinates J of ``q``."""
        return len(self.joint_names)

    @property
    def n_segments(self) -> int:
        """Number of segments S."""
        return len(self.segment_names)

    def dof_index(self, name: str) -> int:
        """Index in ``q`` of a coordinate, e.g. ``"left_knee_flexion"``."""
        try:
            return self.joint_names.index(name)
        except ValueError:
            raise ValueError(f"name: expected one of the joint names, got {name!r}") from None

    def rest_pose(self) -> np.ndarray:
        """``(J,)`` the T-pose, every angle zero, pelvis at its standing height."""
        q = np.zeros(self.n_dofs)
        leg = (
            -self.joint_offsets[SEGMENT_INDEX["left_shank"], Z]
            - self.joint_offsets[SEGMENT_INDEX["left_foot"], Z]
        )
        q[2] = leg - self.sole_centre_local[Z]
        return q

    def clip(self, q: np.ndarray) -> np.ndarray:
        """``q`` clipped to the joint limits."""
        return np.clip(q, self.lower, self.upper)


def _table_torso_length(length: dict[str, float]) -> float:
    """Mid-hip joint centre to head joint of the table's proportions (segment lengths), m."""
    return length["trunk_cervicale"] + length["head_cervicale"] - length["head"]


def torso_length_range(height_m: float, sex: str = "male") -> tuple[float, float]:
    """Shortest and longest ``torso_length_m`` that ``build_model`` accepts for a body, m.

    ``TORSO_SCALE_RANGE`` times the table's mid-hip to head-joint distance.
    """
    table = anthropometry.segment_parameters(height_m, 70.0, sex)  # lengths scale with height
    torso = _table_torso_length({name: row.length_m for name, row in table.items()})
    low, high = TORSO_SCALE_RANGE
    return low * torso, high * torso


def table_arm_length(height_m: float, sex: str = "male") -> float:
    """Shoulder to wrist joint centre of the table's proportions (upper arm + forearm), m."""
    table = anthropometry.segment_parameters(height_m, 70.0, sex)
    return table["upper_arm"].length_m + table["forearm"].length_m


def table_shoulder_width(height_m: float) -> float:
    """Distance between the shoulder joint centres of the table's proportions, m."""
    return anthropometry.SHOULDER_WIDTH_PER_HEIGHT * height_m


def arm_length_range(height_m: float, sex: str = "male") -> tuple[float, float]:
    """Shortest and longest ``arm_length_m`` that ``build_model`` accepts for a body, m."""
    low, high = ARM_SCALE_RANGE
    arm = table_arm_length(height_m, sex)
    return low * arm, high * arm


def shoulder_width_range(height_m: float) -> tuple[float, float]:
    """Narrowest and widest ``shoulder_width_m`` that ``build_model`` accepts for a body, m."""
    low, high = SHOULDER_SCALE_RANGE
    width = table_shoulder_width(height_m)
    return low * width, high * width


def _scale_factor(name: str, measured: float | None, table: float, bounds: tuple[float, float],
                  height_m: float) -> float:
    """``measured / table`` after checking it lies within ``bounds``; 1 for ``None``."""
    if measured is None:
        return 1.0
    factor = float(measured) / table
    low, high = bounds
    if not math.isfinite(factor) or not low <= factor <= high:
        raise ValueError(
            f"{name}: expected {low * table:.3f} to {high * table:.3f} m "
            f"for a {height_m} m body, got {measured!r}"
        )
    return factor


def build_model(
    height_m: float = 1.75,
    mass_kg: float = 70.0,
    sex: str = "male",
    torso_length_m: float | None = None,
    arm_length_m: float | None = None,
    shoulder_width_m: float | None = None,
) -> BodyModel:
    """The tree scaled to one body with de Leva's table.

    Args:
        height_m: Standing height, in m.
        mass_kg: Body mass, in kg.
        sex: Reference population, ``"male"`` or ``"female"``.
        torso_length_m: Measured distance from the mid-hip joint centre (waist
            tracker) to the head joint (top of the neck) of the upright operator,
            m; when given, the pelvis, abdomen, thorax and neck lengths (and their
            CoM positions) are scaled by one factor to match it, within
            ``TORSO_SCALE_RANGE`` of the table's proportions. None: the table's.
        arm_length_m: Measured shoulder to wrist joint centre distance of the
            straight arm, m; the upper arm and forearm (lengths, CoM positions,
            radii of gyration) are scaled by one factor to match it, within
            ``ARM_SCALE_RANGE`` of the table's. None: the table's.
        shoulder_width_m: Measured distance between the shoulder joint centres,
            m, within ``SHOULDER_SCALE_RANGE`` of the table's. None: the table's.

    Returns:
        The model.

    Raises:
        ValueError: If a parameter is out of range.
    """
    table = anthropometry.segment_parameters(height_m, mass_kg, sex)
    length = {name: row.length_m for name, row in table.items()}
    neck_length = length["head_cervicale"] - length["head"]
    torso_scale = _scale_factor(
        "torso_length_m", torso_length_m, _table_torso_length(length), TORSO_SCALE_RANGE, height_m
    )
    arm_scale = _scale_factor(
        "arm_length_m", arm_length_m, length["upper_arm"] + length["forearm"], ARM_SCALE_RANGE,
        height_m,
    )
    shoulder_scale = _scale_factor(
        "shoulder_width_m", shoulder_width_m, table_shoulder_width(height_m),
        SHOULDER_SCALE_RANGE, height_m,
    )
    scaled = [("lower_trunk", torso_scale), ("middle_trunk", torso_scale),
              ("upper_trunk_cervicale", torso_scale), ("upper_arm", arm_scale),
              ("forearm", arm_scale)]  # fmt: skip
    for name, factor in scaled:
        if factor != 1.0:
            part = table[name]
            table[name] = replace(
                part,
                length_m=part.length_m * factor,
                com_from_origin_m=part.com_from_origin_m * factor,
                radii_of_gyration_m=part.radii_of_gyration_m * factor,
            )
    pelvis_length = table["lower_trunk"].length_m
    abdomen_length = table["middle_trunk"].length_m
    thorax_length = table["upper_trunk_cervicale"].length_m
    head_length = length["head"]
    neck_length *= torso_scale
    # Shoulder joint centres at the level of the suprasternale (project choice):
    # CERV-MIDH minus SUPR-MIDH below the cervicale.
    shoulder_drop = (length["trunk_cervicale"] - length["trunk"]) * torso_scale
    half_shoulder = 0.5 * table_shoulder_width(height_m) * shoulder_scale
    half_hip = 0.5 * anthropometry.HIP_WIDTH_PER_HEIGHT * height_m
    ankle_height = anthropometry.ANKLE_HEIGHT_PER_HEIGHT * height_m
    foot_length = length["foot"]
    heel_back = anthropometry.HEEL_BEHIND_ANKLE_PER_FOOT * foot_length
    ball = anthropometry.BALL_FROM_HEEL_PER_FOOT * foot_length

    def row(name: str) -> anthropometry.SegmentParameters:
        return table[name]

    # (joint offset in parent frame, distal offset, mass, com, inertia xyz) for the
    # left / midline segments; sided ones mirrored below.
    upper_arm, forearm, hand = row("upper_arm"), row("forearm"), row("hand_dactylion")
    thigh, shank, foot = row("thigh"), row("shank_ankle"), row("foot")

    def inertia(parameters: anthropometry.SegmentParameters, long_axis: int) -> np.ndarray:
        """Moments about the segment x, y, z axes, kg m^2.

        From de Leva's sagittal (antero-posterior), transverse (medio-lateral)
        and longitudinal radii of gyration.
        """
        sagittal, transverse, longitudinal = parameters.principal_inertia_kg_m2
        if long_axis == Z:  # trunk, head, legs
            return np.array([sagittal, transverse, longitudinal])
        if long_axis == Y:  # arms in the T-pose: the medio-lateral axis is vertical
            return np.array([sagittal, longitudinal, transverse])
        return np.array([longitudinal, transverse, sagittal])  # foot, along x

    lower_trunk, middle_trunk = row("lower_trunk"), row("middle_trunk")
    upper_trunk, head_row = row("upper_trunk_cervicale"), row("head_cervicale")
    geometry: dict[str, tuple[np.ndarray, np.ndarray, float, np.ndarray, np.ndarray]] = {
        "pelvis": (
            np.zeros(3),
            np.array([0.0, 0.0, pelvis_length]),
            lower_trunk.mass_kg,
            np.array([0.0, 0.0, pelvis_length - lower_trunk.com_from_origin_m]),
            inertia(lower_trunk, Z),
        ),
        "abdomen": (
            np.array([0.0, 0.0, pelvis_length]),
            np.array([0.0, 0.0, abdomen_length]),
            middle_trunk.mass_kg,
            np.array([0.0, 0.0, abdomen_length - middle_trunk.com_from_origin_m]),
            inertia(middle_trunk, Z),
        ),
        "thorax": (
            np.array([0.0, 0.0, abdomen_length]),
            np.array([0.0, 0.0, thorax_length]),
            upper_trunk.mass_kg,
            np.array([0.0, 0.0, thorax_length - upper_trunk.com_from_origin_m]),
            inertia(upper_trunk, Z),
        ),
        "neck": (
            np.array([0.0, 0.0, thorax_length]),
            np.array([0.0, 0.0, neck_length]),
            0.0,
            np.zeros(3),
            np.zeros(3),
        ),
        "head": (
            np.array([0.0, 0.0, neck_length]),
            np.array([0.0, 0.0, head_length]),
            head_row.mass_kg,
            # de Leva's head CoM is measured from the vertex towards the cervicale.
            np.array([0.0, 0.0, head_length - head_row.com_from_origin_m]),
            inertia(head_row, Z),
        ),
        "clavicle": (
            np.array([0.0, 0.0, thorax_length]),
            np.array([0.0, half_shoulder, -shoulder_drop]),
            0.0,
            np.zeros(3),
            np.zeros(3),
        ),
        "upper_arm": (
            np.array([0.0, half_shoulder, -shoulder_drop]),
            np.array([0.0, upper_arm.length_m, 0.0]),
            upper_arm.mass_kg,
            np.array([0.0, upper_arm.com_from_origin_m, 0.0]),
            inertia(upper_arm, Y),
        ),
        "forearm": (
            np.array([0.0, upper_arm.length_m, 0.0]),
            np.array([0.0, forearm.length_m, 0.0]),
            forearm.mass_kg,
            np.array([0.0, forearm.com_from_origin_m, 0.0]),
            inertia(forearm, Y),
        ),
        "hand": (
            np.array([0.0, forearm.length_m, 0.0]),
            np.array([0.0, hand.length_m, 0.0]),
            hand.mass_kg,
            np.array([0.0, hand.com_from_origin_m, 0.0]),
            inertia(hand, Y),
        ),
        "thigh": (
            np.array([0.0, half_hip, 0.0]),
            np.array([0.0, 0.0, -thigh.length_m]),
            thigh.mass_kg,
            np.array([0.0, 0.0, -thigh.com_from_origin_m]),
            inertia(thigh, Z),
        ),
        "shank": (
            np.array([0.0, 0.0, -thigh.length_m]),
            np.array([0.0, 0.0, -shank.length_m]),
            shank.mass_kg,
            np.array([0.0, 0.0, -shank.com_from_origin_m]),
            inertia(shank, Z),
        ),
        "foot": (
            np.array([0.0, 0.0, -shank.length_m]),
            np.array([ball - heel_back, 0.0, -ankle_height]),
            foot.mass_kg,
            # de Leva's foot CoM lies on the heel-toe tip line, from the heel.
            np.array([foot.com_from_origin_m - heel_back, 0.0, -ankle_height]),
            inertia(foot, X),
        ),
        "toes": (
            np.array([ball - heel_back, 0.0, -ankle_height]),
            np.array([foot_length - ball, 0.0, 0.0]),
            0.0,
            np.zeros(3),
            np.zeros(3),
        ),
    }

    n = len(SEGMENT_NAMES)
    parents = np.full(n, -1, dtype=int)
    joint_offsets = np.zeros((n, 3))
    distal_offsets = np.zeros((n, 3))
    masses = np.zeros(n)
    com_local = np.zeros((n, 3))
    inertia_local = np.zeros((n, 3))
    slot_dof = np.full((n, 3), -1, dtype=int)
    slot_axis = np.zeros((n, 3), dtype=int)
    slot_sign = np.zeros((n, 3))
    joint_names: list[str] = list(ROOT_TRANSLATION_DOFS)
    lower: list[float] = [-1e9, -1e9, -1e9]
    upper: list[float] = [1e9, 1e9, 1e9]
    dof_segment: list[int] = [0, 0, 0]
    for k, name in enumerate(SEGMENT_NAMES):
        parent_name, dofs, prefix = _segment_dofs(name)
        base = name[len(prefix) :] if prefix else name
        right = prefix == "right_"
        joint, distal, mass, com, moments = geometry[base]
        flip = MIRROR if right else np.eye(3)
        parents[k] = SEGMENT_INDEX[parent_name] if parent_name else -1
        joint_offsets[k] = flip @ joint
        distal_offsets[k] = flip @ distal
        masses[k] = mass
        com_local[k] = flip @ com
        inertia_local[k] = moments
        for slot, dof in enumerate(dofs):
            sign = dof.sign * (-1.0 if right and dof.axis in (X, Z) else 1.0)
            slot_dof[k, slot] = len(joint_names)
            slot_axis[k, slot] = dof.axis
            slot_sign[k, slot] = sign
            joint_names.append(prefix + dof.name)
            scale_limit = 1.0 if dof.lower_deg < -1e8 else DEG
            lower.append(dof.lower_deg * scale_limit)
            upper.append(dof.upper_deg * scale_limit)
            dof_segment.append(k)
    depth = np.zeros(n, dtype=int)
    for k in range(1, n):
        depth[k] = depth[parents[k]] + 1
    levels = tuple(np.flatnonzero(depth == d) for d in range(1, int(depth.max()) + 1))
    lengths = np.linalg.norm(distal_offsets, axis=1)
    radii = np.array(
        [anthropometry.drawing_radius(m, length) for m, length in zip(masses, lengths, strict=True)]
    )
    # Massless segments are drawn thin: neck like the head's lower part, clavicles
    # and toes small.
    for name, radius in (("neck", 0.3 * radii[HEAD]), ("toes", 0.5 * radii[LEFT_FOOT])):
        for k, segment in enumerate(SEGMENT_NAMES):
            if segment.endswith(name):
                radii[k] = radius
    for k, segment in enumerate(SEGMENT_NAMES):
        if segment.endswith("clavicle"):
            radii[k] = 0.5 * radii[SEGMENT_INDEX["left_upper_arm"]]
    sole_centre = np.array([0.5 * foot_length - heel_back, 0.0, -ankle_height])
    return BodyModel(
        segment_names=SEGMENT_NAMES,
        parents=parents,
        joint_offsets=joint_offsets,
        distal_offsets=distal_offsets,
        masses=masses,
        com_local=com_local,
        inertia_local=inertia_local,
        radii=radii,
        joint_names=tuple(joint_names),
        lower=np.array(lower),
        upper=np.array(upper),
        slot_dof=slot_dof,
        slot_axis=slot_axis,
        slot_sign=slot_sign,
        dof_segment=np.array(dof_segment),
        levels=levels,
        sole_centre_local=sole_centre,
        sole_length_m=foot_length,
        height_m=float(height_m),
        mass_kg=float(mass_kg),
        sex=sex,
    )


def to_skeleton(model: BodyModel, colour: tuple[float, float, float]) -> Skeleton:
    """The plain-data ``footfall.state.Skeleton`` of a model (what the network sends)."""
    return Skeleton(
        segment_names=model.segment_names,
        parents=tuple(int(p) for p in model.parents),
        distal_offsets=model.distal_offsets.copy(),
        radii=model.radii.copy(),
        lengths=np.linalg.norm(model.distal_offsets, axis=1),
        masses=model.masses.copy(),
        joint_names=model.joint_names,
        height_m=model.height_m,
        mass_kg=model.mass_kg,
        colour=(float(colour[0]), float(colour[1]), float(colour[2])),
    )
