"""Unit meshes of the humanoid body and how a body part shapes one (no GL).

The mesh body (``footfall.viewer.body_parts``) draws every part as one of
five unit meshes (an avatar's one after the other in a ``body_mesh``, one
instance of it per avatar): a ``limb`` (a capsule: a unit sphere cut
at its equator into two hemispheres; coarse, its caps are mostly hidden in
the joints), a ``round`` capsule (finer, for the torso), a ``head`` capsule
(for head and hair, which stay round when small), a ``foot`` (heel to ball)
and the ``toes`` (ball to tip). Each part stretches its unit
mesh with a *shape*: two centres, a scale at each, and the part's axes, in the
frame of the segment the part is attached to; the segment's *motion* (its
origin and orientation) then turns and moves it into the world.
``shaped_vertices`` is the vertex shader's arithmetic in numpy, the reference
the tests check both the shapes and the shader against.
``DETAIL_LEVELS`` gives the meshes' resolution by projected body height.

Mesh frame: a vertex row is ``local (3), t (1), normal (3)``. For the capsules,
``local`` is a point of the unit sphere (z along the part's axis, the start
hemisphere at ``t = 0`` has z <= 0, the end one z >= 0). For the foot and the
toes, x runs forward from 0 (the back of the heel; the ball) to 1 (the ball;
the tip of the toes), with a short rounded overlap past the joint between
them, y to the left, z up from the sole (z = 0); every vertex has ``t = 0``.
Triangles are counter-clockwise seen from outside.

Shape (a row of ``SHAPE_FLOATS``, m, in its segment's frame):
``start`` (3) and ``end`` (3) centres, ``scale_start`` (3) and ``scale_end``
(3) along the part's axes, ``axis_x`` (3) and ``axis_z`` (3) unit and
perpendicular (``axis_y = axis_z x axis_x``). A vertex lands at
``mix(start, end, t) + axes @ (mix(scale_start, scale_end, t) * local)``; its
normal is ``axes @ (normal / scale)``, the inverse transpose of that scaling,
and on the seam of a tapered limb (``local.z == 0``) it leans along the axis by
the taper's slope. ``end - start`` runs along ``axis_z``.

Motion (a row of ``MOTION_FLOATS``): the segment's ``origin`` (3), world
frame, m, and ``orientation`` (4), a unit quaternion ``(w, x, y, z)`` from the
segment frame to the world frame. A vertex of the segment frame lands at
``origin + orientation * vertex`` and its normal turns with the orientation.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from footfall.viewer.geometry import Mesh, capsule_mesh, rotate_vectors

MESH_KINDS: tuple[str, ...] = ("limb", "round", "head", "foot", "toes")
"""The unit meshes, in the order of ``BodyInstances.shapes``."""
SHAPE_FLOATS = 18
"""Floats of a shape: start (3), end (3), scale_start (3), scale_end (3), axis_x (3), axis_z (3)."""
START, END, SCALE_START, SCALE_END, AXIS_X, AXIS_Z = (slice(k, k + 3) for k in range(0, 18, 3))
"""Column slices of a shape row."""
MOTION_FLOATS = 7
"""Floats of a motion: origin (3), orientation (4, a unit quaternion ``w, x, y, z``)."""
ORIGIN, ORIENTATION = slice(0, 3), slice(3, 7)
"""Column slices of a motion row."""

FOOT_BALL_HEIGHT = 0.42
"""Height of the foot mesh's top at the ball (x = 1), in units of its height scale."""
_CROSS_SECTION_EXPONENT = 3.0
"""Superellipse exponent of a foot's cross-section (2: round, larger: boxier)."""
_END_EXPONENT = 2.5
"""Superellipse exponent of the rounding at a foot's or toes' ends."""


@dataclass(frozen=True)
class BodyDetail:
    """Resolution of the unit meshes (software rasterizers pay for every triangle).

    Attributes:
        limb_sides: Vertices around a limb capsule (>= 3).
        limb_rings: Latitude rings per limb cap, pole excluded (>= 1).
        round_sides: Vertices around a torso capsule (>= 3).
        round_rings: Latitude rings per torso cap (>= 1).
        around: Segments of a foot's or toes' cross-section arch (>= 2).
        head_sides: Vertices around the head and hair capsule (>= 3).
        head_rings: Latitude rings per head or hair cap (>= 1).
        foot_rounding: Cross-sections in each rounded end of a foot or toes
            (>= 1); None: ``max(2, around // 2)``.
    """

    limb_sides: int = 6
    limb_rings: int = 2
    round_sides: int = 12
    round_rings: int = 3
    around: int = 4
    head_sides: int = 12
    head_rings: int = 3
    foot_rounding: int | None = None

    def __post_init__(self) -> None:
        sides = (self.limb_sides, self.round_sides, self.head_sides)
        rings = (self.limb_rings, self.round_rings, self.head_rings)
        if min(sides) < 3 or min(rings) < 1:
            raise ValueError(
                f"sides, rings: expected >= 3 and >= 1, got limb {self.limb_sides}, "
                f"{self.limb_rings}, round {self.round_sides}, {self.round_rings} and head "
                f"{self.head_sides}, {self.head_rings}"
            )
        if self.around < 2:
            raise ValueError(f"around: expected >= 2, got {self.around}")
        if self.foot_rounding is not None and self.foot_rounding < 1:
            raise ValueError(f"foot_rounding: expected >= 1 or None, got {self.foot_rounding}")


@dataclass(frozen=True)
class DetailLevel:
    """A mesh resolution for bodies that look at least this tall on screen.

    Attributes:
        min_height_px: Smallest projected body height drawn at this level, px.
        detail: The meshes' resolution.
    """

    min_height_px: float
    detail: BodyDetail


DETAIL_LEVELS: tuple[DetailLevel, ...] = (
    DetailLevel(0.0, BodyDetail(4, 1, 6, 1, 2, head_sides=6, head_rings=2, foot_rounding=1)),
    DetailLevel(90.0, BodyDetail(5, 1, 8, 1, 3, head_sides=8, head_rings=2, foot_rounding=1)),
    DetailLevel(120.0, BodyDetail(6, 1, 8, 2, 3, head_sides=10, head_rings=2, foot_rounding=2)),
    DetailLevel(240.0, BodyDetail()),
    DetailLevel(360.0, BodyDetail(14, 3, 20, 6, 10, head_sides=20, head_rings=6)),
)
"""Coarse meshes for small bodies, finer ones for bodies large on screen: the
number of triangles drawn then follows the screen area bodies cover rather than
the number of avatars. Each level looks like the next finer one at its sizes;
limbs and torso go coarse first (a limb a few pixels wide shows no sides, caps
hide in the joints; with three sides it looks thin), the head keeps two rings
per cap (with one it is a diamond)."""


def detail_levels(heights_px: np.ndarray, levels: tuple[DetailLevel, ...]) -> np.ndarray:
    """``(N,)`` index in ``levels`` (by increasing ``min_height_px``, from 0) of each height, px."""
    thresholds = [level.min_height_px for level in levels]
    heights = np.asarray(heights_px, float)
    heights = np.where(heights > 0.0, heights, 0.0)  # NaN and negative heights: the coarsest
    return np.maximum(np.searchsorted(thresholds, heights, side="right") - 1, 0)


def _loft(
    x: np.ndarray,
    half_width: np.ndarray,
    top: np.ndarray,
    bottom: np.ndarray,
    poles: tuple[tuple[float, float], tuple[float, float]],
    around: int,
) -> Mesh:
    """A closed solid swept along x through cross-sections with a flat bottom.

    Station ``i`` is a cross-section at ``x[i]``: a superellipse arch from
    ``(y, z) = (half_width, bottom)`` over ``top`` to ``(-half_width, bottom)``,
    closed by the straight bottom (the sole, its own vertices and normals, so
    the edge between sole and sides stays sharp). ``poles`` are ``(x, z)`` of
    the two end points (on ``y = 0``) that close the first and last station.
    Normals are the area-weighted means of the faces around each vertex.
    """
    stations = len(x)
    theta = np.linspace(0.0, np.pi, around + 1)
    power = 2.0 / _CROSS_SECTION_EXPONENT
    across = np.sign(np.cos(theta)) * np.abs(np.cos(theta)) ** power
    up = np.abs(np.sin(theta)) ** power
    up[[0, around]] = 0.0  # both edges exactly on the sole (sin(pi) is not 0 in floats)
    arc = np.empty((stations, around + 1, 3))
    arc[..., 0] = x[:, None]
    arc[..., 1] = half_width[:, None] * across[None]
    arc[..., 2] = bottom[:, None] + (top - bottom)[:, None] * up[None]
    sole = arc[:, [0, around]]  # left (+y) and right (-y) edge of each station
    (first_x, first_z), (last_x, last_z) = poles
    pole_points = np.array([[first_x, 0.0, first_z], [last_x, 0.0, last_z]])
    positions = np.concatenate((arc.reshape(-1, 3), pole_points, sole.reshape(-1, 3), pole_points))
    width = around + 1

    def a(i: int, j: int) -> int:
        return i * width + j

    arc_first, arc_last = stations * width, stations * width + 1
    sole_base = stations * width + 2
    sole_first, sole_last = sole_base + 2 * stations, sole_base + 2 * stations + 1

    def left(i: int) -> int:
        return sole_base + 2 * i

    def right(i: int) -> int:
        return sole_base + 2 * i + 1

    triangles: list[tuple[int, int, int]] = []
    for i in range(stations - 1):
        for j in range(around):
            triangles.append((a(i, j), a(i, j + 1), a(i + 1, j + 1)))
            triangles.append((a(i, j), a(i + 1, j + 1), a(i + 1, j)))
        triangles.append((left(i), left(i + 1), right(i + 1)))
        triangles.append((left(i), right(i + 1), right(i)))
    last = stations - 1
    for j in range(around):
        triangles.append((arc_first, a(0, j + 1), a(0, j)))
        triangles.append((arc_last, a(last, j), a(last, j + 1)))
    triangles.append((sole_first, left(0), right(0)))
    triangles.append((sole_last, right(last), left(last)))
    indices = np.asarray(triangles, np.int32)
    corners = positions[indices]
    face_normals = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    normals = np.zeros_like(positions)
    for corner in range(3):
        np.add.at(normals, indices[:, corner], face_normals)
    normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-12)
    vertices = np.column_stack((positions, np.zeros(len(positions)), normals))
    return Mesh(vertices.astype(np.float32), indices)


def _rounding(distance: np.ndarray, radius: float) -> np.ndarray:
    """Cross-section scale near an end: 0 at the end, 1 from ``radius`` in (a superellipse)."""
    inside = 1.0 - np.clip(distance / radius, 0.0, 1.0)
    inside[inside < 1e-9] = 0.0  # a station at the rounding's end lies on the flat sole
    return (1.0 - inside**_END_EXPONENT) ** (1.0 / _END_EXPONENT)


def _rounded_loft(
    profile: tuple[np.ndarray, np.ndarray, np.ndarray],
    ends: tuple[tuple[float, float], tuple[float, float]],
    around: int,
    rounding: int | None = None,
) -> Mesh:
    """A loft whose cross-sections shrink toward a pole at each end.

    Args:
        profile: Control points ``(x, half_width, top)`` interpolated at the
            stations; the first and last x are the poles.
        ends: ``(radius, pole_z)`` of the rounding at the back and at the front:
            over ``radius`` (in x) the cross-section shrinks toward the pole,
            at height ``pole_z``.
        around: Segments of each cross-section's arch; the number of stations
            grows with it (each rounding gets ``max(2, around // 2)``, denser
            toward the pole, and the part between them ``max(1, around // 2)``).
        rounding: Stations of each rounding instead (>= 1).
    """
    control_x, control_width, control_top = profile
    (back_radius, back_z), (front_radius, front_z) = ends
    back, front = float(control_x[0]), float(control_x[-1])
    stations = max(2, around // 2) if rounding is None else rounding
    shrink = (np.arange(1, stations + 1) / stations) ** 2
    middle = np.linspace(back + back_radius, front - front_radius, max(1, around // 2) + 2)
    x = np.unique(
        np.concatenate((back + back_radius * shrink, middle, front - front_radius * shrink))
    )
    half_width = np.interp(x, control_x, control_width)
    top = np.interp(x, control_x, control_top)
    back_scale = _rounding(x - back, back_radius)
    front_scale = _rounding(front - x, front_radius)
    scale = np.minimum(back_scale, front_scale)
    pole_z = np.where(back_scale < front_scale, back_z, front_z)
    return _loft(
        x,
        scale * half_width,
        pole_z + scale * (top - pole_z),
        pole_z * (1.0 - scale),
        ((back, back_z), (front, front_z)),
        around,
    )


def foot_mesh(around: int = 5, rounding: int | None = None) -> Mesh:
    """The foot from the back of the heel (x = 0) to the ball (x = 1), sole at z = 0.

    A shoe-like solid: the heel rounded in plan and at its lower back edge, the
    widest and highest cross-section over the ankle (``top = 1`` at x = 0.3,
    half-width 1 at the ball), the top falling to ``FOOT_BALL_HEIGHT`` at the
    ball; past the ball a short rounded nose (to x = 1.12) fills the crease
    under bent toes. The sole is flat from x = 0.12 to 1.

    Args:
        around: Segments of each cross-section's arch (>= 2).
        rounding: Cross-sections of each rounded end (>= 1); None: ``max(2, around // 2)``.
    """
    if around < 2:
        raise ValueError(f"around: expected >= 2, got {around}")
    profile = (
        np.array([0.0, 0.2, 0.45, 0.8, 1.0, 1.12]),
        np.array([0.62, 0.66, 0.74, 0.96, 1.0, 1.0]),
        np.array([0.72, 0.93, 0.98, 0.7, FOOT_BALL_HEIGHT, 0.4]),
    )
    return _rounded_loft(profile, ((0.12, 0.3), (0.12, 0.2)), around, rounding)


def toes_mesh(around: int = 5, rounding: int | None = None) -> Mesh:
    """The toes from the ball (x = 0) to the tip (x = 1), sole at z = 0.

    Half-width 1 and height 1 at the ball (the foot mesh's ball, in its
    units), narrowing and lowering to a tip rounded in plan over the front
    half; a short rounded back (from x = -0.1) fills the crease when the
    toes bend.

    Args:
        around: Segments of each cross-section's arch (>= 2).
        rounding: Cross-sections of each rounded end (>= 1); None: ``max(2, around // 2)``.
    """
    if around < 2:
        raise ValueError(f"around: expected >= 2, got {around}")
    profile = (
        np.array([-0.1, 0.0, 0.5, 1.0]),
        np.array([1.0, 1.0, 0.9, 0.78]),
        np.array([1.0, 1.0, 0.84, 0.62]),
    )
    return _rounded_loft(profile, ((0.1, 0.4), (0.5, 0.3)), around, rounding)


def unit_meshes(detail: BodyDetail | None = None) -> tuple[Mesh, ...]:
    """The meshes of ``MESH_KINDS``, in that order (capsules: ``geometry.capsule_mesh``)."""
    detail = detail or BodyDetail()
    return (
        capsule_mesh(detail.limb_sides, detail.limb_rings),
        capsule_mesh(detail.round_sides, detail.round_rings),
        capsule_mesh(detail.head_sides, detail.head_rings),
        foot_mesh(detail.around, detail.foot_rounding),
        toes_mesh(detail.around, detail.foot_rounding),
    )


def body_mesh(meshes: tuple[Mesh, ...], parts: tuple[int, ...]) -> Mesh:
    """The unit meshes of a body's parts one after the other, each vertex tagged with its part.

    Args:
        meshes: The unit meshes, by ``MESH_KINDS``.
        parts: Mesh of each part, in part order.

    Returns:
        ``(V, 8)`` vertices: the unit mesh's row (``local``, ``t``, ``normal``)
        and the part's index; the triangles of every part.
    """
    rows, triangles, first = [], [], 0
    for part, kind in enumerate(parts):
        mesh = meshes[kind]
        rows.append(np.column_stack((mesh.vertices, np.full(len(mesh.vertices), float(part)))))
        triangles.append(mesh.indices + first)
        first += len(mesh.vertices)
    if not rows:
        return Mesh(np.zeros((0, 8), np.float32), np.zeros((0, 3), np.int32))
    return Mesh(np.concatenate(rows).astype(np.float32), np.concatenate(triangles).astype(np.int32))


def shaped_vertices(
    mesh: Mesh, shapes: np.ndarray, motions: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Where the vertex shader puts a mesh's vertices for each shape and motion.

    Args:
        mesh: A unit mesh (``MESH_KINDS``).
        shapes: ``(P, SHAPE_FLOATS)`` shapes (the module docstring's layout), m.
        motions: ``(P, MOTION_FLOATS)`` motions of their segments; None: the
            vertices stay in the segment frames.

    Returns:
        ``(P, V, 3)`` positions, m, and ``(P, V, 3)`` unit normals, world frame
        (segment frame without ``motions``).
    """
    shapes = np.atleast_2d(np.asarray(shapes, float))
    if shapes.shape[1] != SHAPE_FLOATS:
        raise ValueError(f"shapes: expected (P, {SHAPE_FLOATS}), got {shapes.shape}")
    if motions is not None:
        motions = np.atleast_2d(np.asarray(motions, float))
        if motions.shape != (len(shapes), MOTION_FLOATS):
            raise ValueError(
                f"motions: expected ({len(shapes)}, {MOTION_FLOATS}), got {motions.shape}"
            )
    local = mesh.vertices[:, 0:3].astype(float)
    t = mesh.vertices[:, 3:4].astype(float)
    normal = mesh.vertices[:, 4:7].astype(float)
    axis_x, axis_z = shapes[:, AXIS_X], shapes[:, AXIS_Z]
    axes = np.stack((axis_x, np.cross(axis_z, axis_x), axis_z), axis=2)  # (P, 3, 3) columns
    start, end = shapes[:, None, START], shapes[:, None, END]
    scale_start, scale_end = shapes[:, None, SCALE_START], shapes[:, None, SCALE_END]
    scale = scale_start + t[None] * (scale_end - scale_start)
    centre = start + t[None] * (end - start)
    positions = centre + np.einsum("pij,pvj->pvi", axes, scale * local[None])
    along = np.einsum("pi,pi->p", shapes[:, END] - shapes[:, START], axis_z)
    slope = (scale_end - scale_start)[:, :, 0:2] / np.maximum(along, 1e-6)[:, None, None]
    lean = -np.einsum("vj,pvj->pv", local[:, 0:2] ** 2, slope / scale[:, :, 0:2])
    seam = (np.abs(local[:, 2]) < 1e-6)[None] & (along > 1e-6)[:, None]
    shaped = normal[None] / scale
    shaped[:, :, 2] += np.where(seam, lean, 0.0)
    normals = np.einsum("pij,pvj->pvi", axes, shaped)
    normals /= np.linalg.norm(normals, axis=2, keepdims=True)
    if motions is not None:
        orientation = motions[:, None, ORIENTATION]
        positions = motions[:, None, ORIGIN] + rotate_vectors(orientation, positions)
        normals = rotate_vectors(orientation, normals)
    return positions, normals
