"""The humanoid body of a skeleton: one shaped part per segment, and its instances.

``body_parts`` turns a ``footfall.state.Skeleton`` into parts made from its
segment lengths and radii (no art): every part is rigidly attached to one
segment (rigid skinning, one bone per vertex) and drawn as one of the unit
meshes of ``footfall.viewer.body_mesh``. Limbs are tapered capsules whose
joint spheres coincide with the next segment's (knees, elbows and shoulders
stay closed at any angle); clavicles are thick limbs from the neck to the
shoulder; pelvis, abdomen and thorax are elliptical capsules (wider than deep,
their cross-section area within 15 % of a circle of the segment's drawing
radius); the head is an ellipsoid with its top at the segment's end, and a
second part on it, the hair, covers its crown and back; neck and hands are
sized from lengths (the radii of those segments are not drawn sizes); hands
are flat mitts; feet run from the heel to the ball with a flat sole at the
ball's height, the toes on to the tip. Segments of other names are round
capsules of their radius.

Frames and units: every shape is in its segment's own frame, m. The segment
frames are Footfall's (``footfall.client.body.skeleton``): origin at the
proximal joint, x forward, y to the left, z up in the rest pose. Chained
segments (pelvis-abdomen-thorax, clavicle-upper arm-forearm, thigh-shank) are
taken to start at their parent's distal end, and the sole to lie at the height
of the foot's distal end (the ball), as in Footfall's skeletons.

``body_instances`` lists every part of every avatar of a scene, one row per
part (its shape in its segment's frame) and the motion of its segment (the
vertex shader turns and moves the shape with it), avatars sorted by detail
level and set of parts: one instanced draw, one instance per avatar, for each.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from footfall.state import SceneState, Skeleton
from footfall.viewer.body_mesh import (
    AXIS_X,
    AXIS_Z,
    END,
    FOOT_BALL_HEIGHT,
    MESH_KINDS,
    MOTION_FLOATS,
    ORIENTATION,
    ORIGIN,
    SCALE_END,
    SCALE_START,
    SHAPE_FLOATS,
    START,
)
from footfall.viewer.geometry import SegmentInstances, SkeletonCache

BODIES: tuple[str, str] = ("mesh", "boxes")
"""How the viewer draws avatars: this module's mesh body, or the debug view (every
segment a capsule or box, ``footfall.viewer.geometry``)."""
LIMB, ROUND, HEAD_MESH, FOOT, TOES = (
    MESH_KINDS.index(kind) for kind in ("limb", "round", "head", "foot", "toes")
)
BODY_INSTANCE_FLOATS = SHAPE_FLOATS + 3
"""Floats per part instance: shape in the world frame (18), colour (3)."""

KINDS: tuple[str, ...] = (
    "pelvis", "abdomen", "thorax", "neck", "head", "clavicle", "upper_arm", "forearm", "hand",
    "thigh", "shank", "foot", "toes", "other",
)  # fmt: skip
"""Segment kinds, from the segment names without their ``left_`` / ``right_`` side."""
_ALIASES = {"chest": "thorax"}

TORSO: dict[str, tuple[tuple[float, float], tuple[float, float]]] = {
    "pelvis": ((0.82, 1.36), (0.80, 1.14)),
    "abdomen": ((0.80, 1.14), (0.80, 1.16)),
    "thorax": ((0.80, 1.16), (0.86, 1.32)),
}
"""Half-depth (along x) and half-width of a torso part at its start and end, in segment radii."""
LIMBS: dict[str, tuple[float, float]] = {
    "upper_arm": (1.05, 0.85),
    "forearm": (1.0, 0.72),
    "thigh": (1.05, 0.66),
    "shank": (1.05, 0.70),
    "other": (1.0, 1.0),
}
"""Radius of a round limb at its start and end, in segment radii."""
CHAINS: frozenset[tuple[str, str]] = frozenset(
    {
        ("pelvis", "abdomen"),
        ("abdomen", "thorax"),
        ("clavicle", "upper_arm"),
        ("upper_arm", "forearm"),
        ("thigh", "shank"),
    }
)
"""(parent, child) kinds whose joint cross-section the two share (the mean of both)."""
PELVIS_BELOW = 0.6
"""How far the pelvis reaches below its origin (the hip joints), in its radii."""
THORAX_TOP = 0.45
"""Axial half-extent of the thorax's upper cap, in its lengths (its top at the segment's end)."""
HEAD = (0.08, 0.52, 0.52, 0.40, 0.50, 0.48)
"""Head ellipsoid in head lengths: centre forward, centre up, half-depth, half-width,
half-height below and above the centre (the top at the segment's end)."""
HAIR = (0.06, 0.06, 0.02)
"""Hair on the head, in head lengths: an ellipsoid set back and up from the head's and
larger by the last figure, so that it covers the crown and the back but not the face."""
NECK_PER_HEAD_LENGTH = 0.25
"""Neck radius, in lengths of the head above it."""
HAND = (0.16, 0.06, 0.25, 0.07, 0.33)
"""Hand in hand lengths: half-width (along x) and half-thickness at the wrist, at the
knuckles, and the axial half-extent of the fingertip cap (its tip at the segment's end)."""
HEEL_BEHIND_ANKLE = 0.44
"""Heel behind the ankle, in the foot's forward reach (ankle to ball)."""
FOOT_HALF_WIDTH = 0.2
"""Half-width of the foot at the ball, in heel-to-toe-tip lengths."""
FOOT_HEIGHT = 1.2
"""Height scale of the foot mesh, in ankle heights above the sole."""
TOES_PER_FOOT = 0.3
"""Toe length when the foot has no toes segment, in heel-to-ball lengths."""
MIN_SCALE_M = 1e-4
"""Smallest scale of a part, m (a zero scale has no normal)."""

MATERIALS: dict[str, tuple[tuple[float, float, float], float]] = {
    "shirt": ((0.0, 0.0, 0.0), 0.0),
    "trousers": ((0.16, 0.17, 0.2), 0.45),
    "skin": ((0.89, 0.72, 0.6), 0.92),
    "hair": ((0.23, 0.16, 0.11), 0.9),
    "shoes": ((0.2, 0.2, 0.22), 0.85),
}
"""Material -> (colour, weight): a part's RGB is the user's mixed toward the colour by weight."""
MATERIAL_OF: dict[str, str] = {
    "pelvis": "trousers", "thigh": "trousers", "shank": "trousers",
    "neck": "skin", "head": "skin", "hand": "skin",
    "foot": "shoes", "toes": "shoes",
}  # fmt: skip
"""Material by segment kind; ``shirt`` (the user's own colour) for the others."""


def segment_kind(name: str) -> str:
    """The kind of a segment (one of ``KINDS``) from its name, e.g. ``left_thigh`` -> ``thigh``."""
    for side in ("left_", "right_"):
        if name.startswith(side):
            name = name[len(side) :]
            break
    name = _ALIASES.get(name, name)
    return name if name in KINDS else "other"


@dataclass(frozen=True)
class BodyParts:
    """The parts of one skeleton's mesh body.

    Attributes:
        segments: ``(P,)`` segment each part is attached to.
        meshes: ``(P,)`` index of each part's mesh in ``MESH_KINDS``.
        shapes: ``(P, SHAPE_FLOATS)`` shapes in the segment frames, m
            (``footfall.viewer.body_mesh``).
        materials: Material of each part (a key of ``MATERIALS``).
    """

    segments: np.ndarray
    meshes: np.ndarray
    shapes: np.ndarray
    materials: tuple[str, ...]


def _unit(vector: np.ndarray, fallback: np.ndarray) -> np.ndarray:
    norm = float(np.linalg.norm(vector))
    return vector / norm if norm > 1e-9 and np.isfinite(norm) else fallback


def _cross_axis(axis_z: np.ndarray) -> np.ndarray:
    """The segment's x axis made perpendicular to ``axis_z`` (its z axis if x is along it)."""
    for candidate in (np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.0, 1.0])):
        across = candidate - np.dot(candidate, axis_z) * axis_z
        if np.linalg.norm(across) > 0.3:
            return across / np.linalg.norm(across)
    return np.array([0.0, 1.0, 0.0])


def _shape(
    start: np.ndarray,
    end: np.ndarray,
    scale_start: Sequence[float],
    scale_end: Sequence[float],
    axis_x: np.ndarray,
    axis_z: np.ndarray,
) -> np.ndarray:
    row = np.empty(SHAPE_FLOATS)
    row[START], row[END] = start, end
    row[SCALE_START] = np.maximum(scale_start, MIN_SCALE_M)
    row[SCALE_END] = np.maximum(scale_end, MIN_SCALE_M)
    row[AXIS_X], row[AXIS_Z] = axis_x, axis_z
    return row


def _children(skeleton: Skeleton, parent: int, kind: str, kinds: list[str]) -> list[int]:
    return [k for k, p in enumerate(skeleton.parents) if p == parent and kinds[k] == kind]


def body_parts(skeleton: Skeleton) -> BodyParts:
    """The mesh body of a skeleton: one part per segment, and hair on the head.

    Args:
        skeleton: The skeleton (segment names, parents, distal offsets and
            radii, m, in the segment frames).

    Returns:
        The parts, in segment order (the hair after its head).

    Raises:
        ValueError: If the skeleton's arrays do not have one row per segment.
    """
    count = len(skeleton.segment_names)
    offsets = np.asarray(skeleton.distal_offsets, float)
    radii = np.asarray(skeleton.radii, float)
    if offsets.shape != (count, 3) or radii.shape != (count,) or len(skeleton.parents) != count:
        raise ValueError(
            f"skeleton: expected {count} parents, ({count}, 3) distal_offsets and ({count},) "
            f"radii, got {len(skeleton.parents)}, {offsets.shape} and {radii.shape}"
        )
    kinds = [segment_kind(name) for name in skeleton.segment_names]
    lengths = np.linalg.norm(offsets, axis=1)
    up = np.array([0.0, 0.0, 1.0])
    # Cross-sections (along axis_x, along axis_y) at each segment's two ends, m;
    # torso and round limbs only: the ones CHAINS may share.
    ends: dict[int, list[np.ndarray]] = {}
    for k, kind in enumerate(kinds):
        if kind in TORSO:
            (depth0, width0), (depth1, width1) = TORSO[kind]
            ends[k] = [radii[k] * np.array([depth0, width0]), radii[k] * np.array([depth1, width1])]
        elif kind in LIMBS:
            start, end = LIMBS[kind]
            ends[k] = [np.full(2, start * radii[k]), np.full(2, end * radii[k])]
        elif kind == "neck":
            heads = _children(skeleton, k, "head", kinds)
            radius = NECK_PER_HEAD_LENGTH * lengths[heads[0]] if heads else radii[k]
            ends[k] = [np.full(2, radius), np.full(2, radius)]
        elif kind == "clavicle":
            arms = _children(skeleton, k, "upper_arm", kinds)
            shoulder = LIMBS["upper_arm"][0] * radii[arms[0]] if arms else radii[k]
            ends[k] = [np.full(2, 0.8 * shoulder), np.full(2, shoulder)]
    for k in ends:
        parent = skeleton.parents[k]
        if parent in ends and (kinds[parent], kinds[k]) in CHAINS:
            shared = 0.5 * (ends[parent][1] + ends[k][0])
            ends[parent][1] = ends[k][0] = shared

    shapes: list[np.ndarray] = []
    meshes: list[int] = []
    segments: list[int] = []
    materials: list[str] = []
    for k, kind in enumerate(kinds):
        extra: tuple[np.ndarray, int, str] | None = None
        length = lengths[k]
        axis_z = _unit(offsets[k], up)
        origin, distal = np.zeros(3), offsets[k]
        mesh = ROUND if kind in TORSO else LIMB
        if k in ends:
            section0, section1 = ends[k]
            axis_x = _cross_axis(axis_z)
            cap0, cap1 = float(section0.min()), float(section1.min())
            end = distal
            if kind == "pelvis":
                cap0 = PELVIS_BELOW * radii[k]
            elif kind == "thorax":
                cap1 = THORAX_TOP * length
                end = distal - cap1 * axis_z
            shape = _shape(origin, end, (*section0, cap0), (*section1, cap1), axis_x, axis_z)
        elif kind == "head":
            forward, centre, depth, width, below, above = (length * f for f in HEAD)
            axis_x = _cross_axis(axis_z)
            middle = centre * axis_z + forward * axis_x
            shape = _shape(middle, middle, (depth, width, below), (depth, width, above),
                           axis_x, axis_z)  # fmt: skip
            mesh = HEAD_MESH
            back, lift, grow = (length * f for f in HAIR)
            hair = middle + lift * axis_z - back * axis_x
            size = (depth + grow, width + grow, above + grow)
            extra = (_shape(hair, hair, size, size, axis_x, axis_z), HEAD_MESH, "hair")
        elif kind == "hand":
            wrist_width, wrist_thickness, width, thickness, tip = (length * f for f in HAND)
            axis_x = _cross_axis(axis_z)
            shape = _shape(
                origin, distal - tip * axis_z, (wrist_width, wrist_thickness, wrist_thickness),
                (width, thickness, tip), axis_x, axis_z,
            )  # fmt: skip
        elif kind == "foot" and offsets[k, 0] > 0.0 and offsets[k, 2] < 0.0:
            toes = _children(skeleton, k, "toes", kinds)
            reach = float(offsets[k, 0])
            heel_to_ball = (1.0 + HEEL_BEHIND_ANKLE) * reach
            toe_length = lengths[toes[0]] if toes else TOES_PER_FOOT * heel_to_ball
            half_width = FOOT_HALF_WIDTH * (heel_to_ball + toe_length)
            height = FOOT_HEIGHT * -float(offsets[k, 2])
            heel = np.array([reach - heel_to_ball, float(offsets[k, 1]), float(offsets[k, 2])])
            scale = (heel_to_ball, half_width, height)
            shape = _shape(heel, heel, scale, scale, np.array([1.0, 0.0, 0.0]), up)
            mesh = FOOT
        elif kind == "toes" and skeleton.parents[k] >= 0 and kinds[skeleton.parents[k]] == "foot":
            foot = skeleton.parents[k]
            foot_reach = (1.0 + HEEL_BEHIND_ANKLE) * max(float(offsets[foot, 0]), 0.0)
            half_width = FOOT_HALF_WIDTH * (foot_reach + length)
            height = FOOT_BALL_HEIGHT * FOOT_HEIGHT * max(-float(offsets[foot, 2]), radii[k])
            axis_x = _unit(offsets[k] - np.dot(offsets[k], up) * up, np.array([1.0, 0.0, 0.0]))
            scale = (length, half_width, height)
            shape = _shape(origin, origin, scale, scale, axis_x, up)
            mesh = TOES
        else:  # a foot or toes of another shape: a round capsule
            axis_x = _cross_axis(axis_z)
            radius = radii[k]
            shape = _shape(origin, distal, (radius,) * 3, (radius,) * 3, axis_x, axis_z)
        placed = [(shape, mesh, MATERIAL_OF.get(kind, "shirt"))]
        if extra is not None:
            placed.append(extra)
        for part_shape, part_mesh, material in placed:
            shapes.append(part_shape)
            meshes.append(part_mesh)
            segments.append(k)
            materials.append(material)
    return BodyParts(
        segments=np.asarray(segments, np.int64),
        meshes=np.asarray(meshes, np.int64),
        shapes=np.asarray(shapes, float).reshape(len(shapes), SHAPE_FLOATS),
        materials=tuple(materials),
    )


def part_colours(parts: BodyParts, colour: tuple[float, float, float]) -> np.ndarray:
    """``(P, 3)`` RGB in [0, 1] of each part of a user drawn in ``colour``."""
    rgb = np.asarray(colour, float)
    rows = []
    for material in parts.materials:
        target, weight = MATERIALS[material]
        rows.append((1.0 - weight) * rgb + weight * np.asarray(target))
    return np.asarray(rows, float).reshape(len(parts.materials), 3)


@dataclass(frozen=True)
class BodyDraw:
    """One instanced draw of the mesh body: avatars of one detail level and one set of parts.

    Attributes:
        level: The detail level.
        meshes: Mesh (index in ``MESH_KINDS``) of each part of such an avatar,
            in part order: the parts of every avatar drawn here.
        first: The first avatar's first row in ``BodyInstances.shapes``.
        bodies: Avatars drawn (one instance each; their rows follow one another).
    """

    level: int
    meshes: tuple[int, ...]
    first: int
    bodies: int


@dataclass(frozen=True)
class BodyInstances:
    """Every part of every avatar of a scene, ready to upload, and the draws that show them.

    Attributes:
        shapes: ``(D, BODY_INSTANCE_FLOATS)`` float32, every part of every
            avatar in draw order (``draws``): its shape in its segment's frame
            (18, m: ``footfall.viewer.body_mesh``), RGB (3); a part not drawn
            (its segment dropped, or its shape not finite) has a zero shape,
            all its vertices in one point. The same array object from frame to
            frame while the avatars drawn, their skeletons, colours and levels
            stay, so that a pass uploads it only then.
        motions: ``(D, MOTION_FLOATS)`` float32, the motion of each part's
            segment (``footfall.viewer.body_mesh``): origin, world frame, m,
            and orientation.
        draws: The draws, in row order.
        parts: Parts drawn (rows of a zero shape left out).
    """

    shapes: np.ndarray
    motions: np.ndarray
    draws: tuple[BodyDraw, ...]
    parts: int


def empty_body_instances() -> BodyInstances:
    """No parts."""
    return BodyInstances(
        np.zeros((0, BODY_INSTANCE_FLOATS), np.float32),
        np.zeros((0, MOTION_FLOATS), np.float32),
        (),
        0,
    )


@dataclass(frozen=True)
class _UserBody:
    skeleton: Skeleton
    colour: tuple[float, float, float]
    parts: BodyParts
    fixed: np.ndarray  # (P, SHAPE_FLOATS + 3) float32: shape and colour
    key: bytes  # _arrays_key of the skeleton
    arrays: object  # the skeleton's entry in the SkeletonCache of segment_instances, or None


def _draws_alike(body: _UserBody, skeleton: Skeleton, arrays: object) -> bool:
    """Whether ``skeleton`` makes the parts of ``body`` (its skeleton, or one with equal arrays).

    ``arrays`` is the skeleton's entry in the ``SkeletonCache`` that made this
    frame's segment instances: while it is the entry the body was made with,
    the skeleton's offsets and radii are those of the body's (that cache
    checked them), and only names and parents are left to compare.
    """
    cached = body.skeleton
    return cached is skeleton or (
        ((arrays is not None and arrays is body.arrays) or body.key == _arrays_key(skeleton))
        and cached.segment_names == skeleton.segment_names
        and cached.parents == skeleton.parents
    )


def _arrays_key(skeleton: Skeleton) -> bytes:
    """The bytes of a skeleton's distal offsets and radii (cheaper to compare than arrays)."""
    offsets = np.ascontiguousarray(skeleton.distal_offsets, float)
    return offsets.tobytes() + np.ascontiguousarray(skeleton.radii, float).tobytes()


@dataclass(frozen=True)
class _Layout:
    """The parts of the avatars of a frame, concatenated in user order."""

    fixed: np.ndarray  # (P, BODY_INSTANCE_FLOATS) float32: shapes (segment frames), colours
    segments: np.ndarray  # (P,) segment of each part
    users: np.ndarray  # (P,) index of each part's avatar


@dataclass(frozen=True)
class _Placement:
    """The parts of a frame in draw order, and the segment row each one moves with."""

    layout: _Layout
    key: tuple[object, ...]  # segment rows (users' counts, segments) and levels
    rows: np.ndarray  # (D,) row of ``SegmentInstances`` of each part, in draw order; -1: none
    shapes: np.ndarray  # BodyInstances.shapes
    draws: tuple[BodyDraw, ...]
    parts: int  # parts drawn


def _placement(
    layout: _Layout, bodies: list[_UserBody], instances: SegmentInstances, levels: np.ndarray
) -> _Placement:
    """The parts of ``layout`` that ``instances`` draws, avatars sorted by level and part set."""
    stride = int(instances.segments.max()) + 1
    row_key = np.repeat(np.arange(len(instances.counts)), instances.counts) * stride
    row_key += instances.segments
    part_key = layout.users * stride + layout.segments
    row = np.minimum(np.searchsorted(row_key, part_key), len(row_key) - 1)
    drawn = (row_key[row] == part_key) & np.isfinite(layout.fixed).all(axis=1)
    sets: dict[bytes, int] = {}
    kinds = [sets.setdefault(body.parts.meshes.tobytes(), len(sets)) for body in bodies]
    avatar_order = np.lexsort((np.asarray(kinds), levels))  # by level, part set, user order
    firsts = np.concatenate(([0], np.cumsum([len(body.fixed) for body in bodies])))
    order = np.concatenate([np.arange(firsts[u], firsts[u + 1]) for u in avatar_order])
    draws: list[BodyDraw] = []
    first = 0
    for u in avatar_order:
        meshes = tuple(int(mesh) for mesh in bodies[u].parts.meshes)
        last = draws[-1] if draws else None
        if last is not None and last.level == int(levels[u]) and last.meshes == meshes:
            draws[-1] = BodyDraw(last.level, meshes, last.first, last.bodies + 1)
        else:
            draws.append(BodyDraw(int(levels[u]), meshes, first, 1))
        first += len(meshes)
    shapes = np.where(drawn[order, None], layout.fixed[order], np.float32(0.0))
    return _Placement(
        layout=layout,
        key=_placement_key(instances, levels),
        rows=np.where(drawn[order], row[order], -1),
        shapes=shapes.astype(np.float32),
        draws=tuple(draws),
        parts=int(drawn.sum()),
    )


def _placement_key(instances: SegmentInstances, levels: np.ndarray) -> tuple[object, ...]:
    return (instances.counts, instances.segments.tobytes(), levels.tobytes())


@dataclass
class BodyCache:
    """What ``body_instances`` keeps between frames (one per renderer).

    Attributes:
        bodies: Parts of each user's skeleton, by user.
    """

    bodies: dict[str, _UserBody] = field(default_factory=dict)
    _layout_key: tuple[int, ...] = ()
    _layout: _Layout | None = None
    _placement: _Placement | None = None

    def layout(self, bodies: list[_UserBody]) -> _Layout:
        """The concatenated parts of ``bodies``, kept while they stay the same objects."""
        key = tuple(id(body) for body in bodies)
        if self._layout is None or key != self._layout_key:
            self._layout_key = key
            self._layout = _Layout(
                fixed=np.concatenate([body.fixed for body in bodies]),
                segments=np.concatenate([body.parts.segments for body in bodies]),
                users=np.repeat(np.arange(len(bodies)), [len(body.fixed) for body in bodies]),
            )
        return self._layout

    def placement(
        self, bodies: list[_UserBody], instances: SegmentInstances, levels: np.ndarray
    ) -> _Placement:
        """The parts in draw order, kept while the bodies, segment rows and levels stay."""
        layout = self.layout(bodies)
        placement = self._placement
        if (
            placement is None
            or placement.layout is not layout
            or placement.key != _placement_key(instances, levels)
        ):
            placement = self._placement = _placement(layout, bodies, instances, levels)
        return placement


def body_instances(
    scene: SceneState,
    instances: SegmentInstances,
    colours: Mapping[str, tuple[float, float, float]],
    cache: BodyCache | None = None,
    levels: np.ndarray | None = None,
    skeletons: SkeletonCache | None = None,
) -> BodyInstances:
    """The part instances of the avatars that ``instances`` draws.

    Args:
        scene: The scene (its skeletons).
        instances: Its segment instances (``footfall.viewer.geometry.segment_instances``):
            the avatars drawn, each segment's world origin and orientation; a
            part whose segment was dropped (non-finite numbers) is dropped too,
            and so is a part of non-finite shape.
        colours: RGB by user.
        cache: What is kept between frames: each user's parts, rebuilt
            when the skeleton or colour changes, and the draw order of the
            parts (updated in place).
        levels: ``(U,)`` detail level of each avatar of ``instances.users``
            (``footfall.viewer.body_mesh.detail_levels``); None: all at level 0.
        skeletons: The cache that ``segment_instances`` made ``instances``
            with, if any (its entries tell skeletons that did not change at a
            glance).

    Returns:
        The instances, users in the order of ``instances``.
    """
    cache = BodyCache() if cache is None else cache
    for user in [user for user in cache.bodies if user not in scene.skeletons]:
        del cache.bodies[user]
    if not len(instances.data):
        return empty_body_instances()
    bodies: list[_UserBody] = []
    for user in instances.users:
        skeleton = scene.skeletons[user]
        arrays = None if skeletons is None else skeletons.get(user)
        body = cache.bodies.get(user)
        if body is None or body.colour != colours[user] or not _draws_alike(body, skeleton, arrays):
            parts = body_parts(skeleton)
            fixed = np.column_stack((parts.shapes, part_colours(parts, colours[user])))
            body = _UserBody(
                skeleton, colours[user], parts, fixed.astype(np.float32), _arrays_key(skeleton),
                arrays,
            )  # fmt: skip
            cache.bodies[user] = body
        bodies.append(body)
    user_levels = np.zeros(len(bodies), np.int64) if levels is None else np.asarray(levels)
    if np.shape(user_levels) != (len(bodies),):
        raise ValueError(f"levels: expected ({len(bodies)},), got {np.shape(user_levels)}")
    placement = cache.placement(bodies, instances, user_levels.astype(np.int64))
    motion = np.empty((len(instances.data) + 1, MOTION_FLOATS), np.float32)
    motion[:-1, ORIGIN] = instances.data[:, 0:3]
    motion[:-1, ORIENTATION] = instances.orientations
    motion[-1] = (0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0)  # rows -1: parts not drawn, at rest
    return BodyInstances(placement.shapes, motion[placement.rows], placement.draws, placement.parts)
