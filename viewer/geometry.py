"""Pure geometry of the avatar bodies: quaternions, segment end points, meshes.

Nothing here touches GL. The renderer uploads what these functions return:
one instance per segment (start, end, radius, colour) and one shared mesh
(a low-poly capsule or a box) that the vertex shader stretches between the
two end points.

Frames and units: world frame, SI units (m), z up. Quaternions are unit,
scalar first ``(w, x, y, z)``, active rotation from the segment frame to the
world frame (as in ``footfall.state``).
"""

from __future__ import annotations

import colorsys
import zlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from footfall.state import SceneState, Skeleton

INSTANCE_FLOATS = 13
"""Floats per segment instance: start (3), end (3), radius (1), colour (3), side (3)."""

PALETTE: tuple[tuple[float, float, float], ...] = (
    (0.90, 0.30, 0.25),
    (0.20, 0.45, 0.90),
    (0.95, 0.65, 0.10),
    (0.55, 0.30, 0.85),
    (0.10, 0.70, 0.75),
    (0.90, 0.35, 0.65),
    (0.45, 0.65, 0.20),
    (0.60, 0.40, 0.25),
    (0.30, 0.30, 0.35),
    (0.95, 0.55, 0.45),
    (0.35, 0.60, 0.95),
    (0.75, 0.75, 0.20),
)
"""Distinct user colours (RGB in [0, 1]) for users whose skeleton colours clash."""


def rotate_vectors(quaternions: np.ndarray, vectors: np.ndarray) -> np.ndarray:
    """Rotate vectors by unit quaternions, element by element.

    Args:
        quaternions: ``(..., 4)`` unit quaternions ``(w, x, y, z)``.
        vectors: ``(..., 3)`` vectors in the rotated (segment) frame.

    Returns:
        ``(..., 3)`` vectors in the world frame: ``v + 2 w (u x v) + 2 u x (u x v)``.
    """
    w = quaternions[..., :1]
    u = quaternions[..., 1:]
    t = 2.0 * np.cross(u, vectors)
    return vectors + w * t + np.cross(u, t)


def quaternion_multiply(left: np.ndarray, right: np.ndarray) -> np.ndarray:
    """Hamilton product ``left ⊗ right`` of ``(..., 4)`` quaternions (w, x, y, z)."""
    w1, x1, y1, z1 = np.moveaxis(left, -1, 0)
    w2, x2, y2, z2 = np.moveaxis(right, -1, 0)
    return np.stack(
        (
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
        ),
        axis=-1,
    )


def quaternion_from_axis_angle(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Quaternions ``(..., 4)`` of rotations by ``angle`` (rad) about unit ``axis`` (3,)."""
    half = 0.5 * np.asarray(angle, dtype=float)[..., None]
    return np.concatenate((np.cos(half), np.sin(half) * np.asarray(axis, dtype=float)), axis=-1)


@dataclass(frozen=True)
class SegmentInstances:
    """Every drawable segment of a scene, ready to upload.

    Attributes:
        data: ``(N, INSTANCE_FLOATS)`` float32 rows: start (3), end (3),
            radius (1), colour RGB (3), side (3); world frame, m. ``side`` is
            the unit axis of the segment's own frame that is most nearly
            perpendicular to the segment (the shader turns the mesh about the
            segment to face it, so boxes follow the body: feet flat, torso
            facing forward).
        users: User of each avatar drawn, in row-block order.
        counts: Number of rows of each user's block.
        skipped: Users whose avatar state did not match their skeleton (or had
            no skeleton) and were not drawn.
        orientations: ``(N, 4)`` unit quaternions ``(w, x, y, z)`` of each
            row's segment, segment frame to world frame.
        segments: ``(N,)`` index of each row's segment in its user's skeleton.
    """

    data: np.ndarray
    users: tuple[str, ...]
    counts: tuple[int, ...]
    skipped: tuple[str, ...]
    orientations: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))
    segments: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))


COLOUR_SEPARATION = 0.08
"""Least Chebyshev distance (largest RGB channel difference) between two users' colours."""


def _generated_colour(index: int) -> tuple[float, float, float]:
    hue = (0.13 + 0.618033988749895 * index) % 1.0
    red, green, blue = colorsys.hsv_to_rgb(hue, 0.65 + 0.25 * (index % 2), 0.85)
    return (red, green, blue)


def _chebyshev_distances(channels: np.ndarray, colour: np.ndarray) -> np.ndarray:
    """``(K,)`` largest channel difference between colours ``channels`` (3, K) and ``colour`` (3,).

    Channels first: three element-wise maxima are much faster than a
    reduction along an axis of length 3, and give the same values.
    """
    red, green, blue = np.abs(channels - colour[:, None])
    return np.maximum(np.maximum(red, green), blue)


@dataclass
class _TakenColours:
    """The colours given so far, in a ``(3, users)`` array filled from the left.

    Attributes:
        channels: Room for every user's colour; columns ``[:count]`` are given.
        count: How many colours are given.
    """

    channels: np.ndarray
    count: int = 0

    def free(self, colour: np.ndarray) -> bool:
        """Whether ``colour`` (3,) is farther than the separation from every colour given."""
        if self.count == 0:
            return True
        distances = _chebyshev_distances(self.channels[:, : self.count], colour)
        return bool(distances.min() > COLOUR_SEPARATION)

    def take(self, colour: np.ndarray) -> None:
        """Record ``colour`` (3,) as given."""
        self.channels[:, self.count] = colour
        self.count += 1


@dataclass
class _Candidates:
    """Colours a user may be given, each with its distance to the nearest colour given.

    The distances are kept up to date as colours are given, so whether a
    candidate is free is one comparison, not a scan of every colour given.

    Attributes:
        colours: The candidates, exactly as they are handed out.
        channels: ``(3, K)`` the same as an array, channels first.
        nearest_taken: ``(K,)`` Chebyshev distance from each candidate to the
            nearest colour given so far (infinite while none is).
    """

    colours: Sequence[tuple[float, float, float]]
    channels: np.ndarray
    nearest_taken: np.ndarray

    @classmethod
    def of(cls, colours: Sequence[tuple[float, float, float]]) -> _Candidates:
        """Candidates ``colours`` with no colour given yet."""
        channels = np.array(colours, dtype=float).reshape(-1, 3).T.copy()
        return cls(colours, channels, np.full(len(colours), np.inf))

    def take(self, colour: np.ndarray) -> None:
        """Record ``colour`` (3,) as given: it may now be the nearest to some candidates."""
        distances = _chebyshev_distances(self.channels, colour)
        np.minimum(self.nearest_taken, distances, out=self.nearest_taken)

    def first_free(self, start: int = 0) -> int | None:
        """Index of the first free candidate from ``start`` on (wrapping round), or None."""
        order = (start + np.arange(len(self.colours))) % max(len(self.colours), 1)
        free = self.nearest_taken[order] > COLOUR_SEPARATION
        return int(order[np.argmax(free)]) if free.any() else None


def _skeleton_colour(skeleton: Skeleton | None) -> tuple[float, float, float] | None:
    if skeleton is None:
        return None
    return (float(skeleton.colour[0]), float(skeleton.colour[1]), float(skeleton.colour[2]))


def user_colours(scene: SceneState) -> dict[str, tuple[float, float, float]]:
    """One colour per user of the scene: distinct while free colours last.

    Users are served in sorted order. A user keeps its skeleton's colour if it
    is free (farther than ``COLOUR_SEPARATION`` from every colour given
    before); else it takes the first free palette colour, starting from one
    chosen by a stable hash of the name; else the first free generated hue.
    When none of the 4 N + 2 generated hues (N users) is free, a crowd, the
    user takes the one farthest from every colour given (the first among
    equals): crowds get colours closer than the separation, but not one
    shared colour.

    Each candidate keeps its distance to the nearest colour given, so a user
    costs time linear in the users and the candidates rather than their
    product: the renderer calls this whenever a user joins or leaves.

    Args:
        scene: The scene; users without a skeleton get a palette colour.
            Skeleton colours are finite (the server refuses others).

    Returns:
        RGB in [0, 1] by user name.
    """
    users = sorted(scene.avatars)
    given = _TakenColours(np.empty((3, len(users))))
    palette = _Candidates.of(PALETTE)
    generated = _Candidates.of([_generated_colour(index) for index in range(4 * len(users) + 2)])
    colours: dict[str, tuple[float, float, float]] = {}
    for user in users:
        chosen = _skeleton_colour(scene.skeletons.get(user))
        if chosen is not None and not given.free(np.array(chosen)):
            chosen = None
        if chosen is None:
            index = palette.first_free(zlib.crc32(user.encode("utf-8")) % len(PALETTE))
            chosen = None if index is None else palette.colours[index]
        if chosen is None:
            index = generated.first_free()
            if index is None:  # a crowd: the least crowded hue
                index = int(np.argmax(generated.nearest_taken))
            chosen = generated.colours[index]
        value = np.array(chosen)
        given.take(value)
        palette.take(value)
        generated.take(value)
        colours[user] = chosen
    return colours


@dataclass(frozen=True)
class _SkeletonArrays:
    skeleton: Skeleton
    colour: tuple[float, float, float]
    count: int
    offsets: np.ndarray
    radii: np.ndarray
    rgb: np.ndarray
    sides: np.ndarray
    ok: bool


def _skeleton_arrays(skeleton: Skeleton, colour: tuple[float, float, float]) -> _SkeletonArrays:
    count = len(skeleton.segment_names)
    offsets = np.asarray(skeleton.distal_offsets, dtype=float)
    radii = np.asarray(skeleton.radii, dtype=float)
    ok = offsets.shape == (count, 3) and radii.shape == (count,)
    rgb = np.broadcast_to(np.asarray(colour, dtype=float), (count, 3))
    sides = np.zeros((count, 3))
    if ok:
        sides[np.arange(count), np.argmin(np.abs(offsets), axis=1)] = 1.0
    return _SkeletonArrays(skeleton, colour, count, offsets, radii, rgb, sides, ok)


def _same(arrays: _SkeletonArrays, skeleton: Skeleton) -> bool:
    """Whether ``skeleton`` draws like the cached one (the same object, or equal arrays)."""
    if arrays.skeleton is skeleton:
        return True
    same = (
        len(skeleton.segment_names) == arrays.count
        and np.array_equal(skeleton.distal_offsets, arrays.offsets)
        and np.array_equal(skeleton.radii, arrays.radii)
    )
    if same:
        object.__setattr__(arrays, "skeleton", skeleton)
    return same


SkeletonCache = dict[str, _SkeletonArrays]
"""Per-user arrays derived from skeletons, kept between frames by the caller."""


def segment_instances(
    scene: SceneState,
    colours: Mapping[str, tuple[float, float, float]],
    cache: SkeletonCache | None = None,
) -> SegmentInstances:
    """Segment instances of all avatars of a scene, in one vectorized pass.

    Segment ``k`` runs from its origin ``p_k`` to ``p_k + R_k @ distal_offsets[k]``
    (``footfall.state.Skeleton``). Segments with non-finite numbers are dropped;
    an avatar whose arrays do not match its skeleton's segment count is skipped.

    Args:
        scene: The scene to draw.
        colours: RGB by user (``user_colours``).
        cache: Arrays derived from each user's skeleton, reused while the
            skeleton object and colour stay the same (updated in place).

    Returns:
        The instances, users in sorted order.
    """
    cache = {} if cache is None else cache
    for user in [user for user in cache if user not in scene.skeletons]:
        del cache[user]
    positions: list[np.ndarray] = []
    orientations: list[np.ndarray] = []
    offsets: list[np.ndarray] = []
    radii: list[np.ndarray] = []
    rgb: list[np.ndarray] = []
    sides: list[np.ndarray] = []
    users: list[str] = []
    counts: list[int] = []
    skipped: list[str] = []
    for user in sorted(scene.avatars):
        avatar = scene.avatars[user]
        skeleton = scene.skeletons.get(user)
        if skeleton is None:
            skipped.append(user)
            continue
        arrays = cache.get(user)
        if arrays is None or arrays.colour != colours[user] or not _same(arrays, skeleton):
            arrays = cache[user] = _skeleton_arrays(skeleton, colours[user])
        avatar_positions = avatar.segment_positions
        avatar_orientations = avatar.segment_orientations
        if (
            not arrays.ok
            or np.shape(avatar_positions) != (arrays.count, 3)
            or np.shape(avatar_orientations) != (arrays.count, 4)
        ):
            skipped.append(user)
            continue
        positions.append(avatar_positions)
        orientations.append(avatar_orientations)
        offsets.append(arrays.offsets)
        radii.append(arrays.radii)
        rgb.append(arrays.rgb)
        sides.append(arrays.sides)
        users.append(user)
        counts.append(arrays.count)
    if not positions:
        return SegmentInstances(np.zeros((0, INSTANCE_FLOATS), np.float32), (), (), tuple(skipped))
    start = np.concatenate(positions)
    quaternion = np.concatenate(orientations)
    norm = np.linalg.norm(quaternion, axis=1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        quaternion = quaternion / norm
    end = start + rotate_vectors(quaternion, np.concatenate(offsets))
    data = np.empty((len(start), INSTANCE_FLOATS), np.float32)
    data[:, 0:3] = start
    data[:, 3:6] = end
    data[:, 6] = np.concatenate(radii)
    data[:, 7:10] = np.concatenate(rgb)
    data[:, 10:13] = rotate_vectors(quaternion, np.concatenate(sides))
    segments = np.arange(len(data)) - np.repeat(np.cumsum(counts) - counts, counts)
    finite = np.isfinite(data).all(axis=1)
    if not finite.all():
        block = np.repeat(np.arange(len(counts)), counts)
        counts = [int(n) for n in np.bincount(block[finite], minlength=len(counts))]
        data, quaternion, segments = data[finite], quaternion[finite], segments[finite]
    return SegmentInstances(data, tuple(users), tuple(counts), tuple(skipped), quaternion, segments)


@dataclass(frozen=True)
class Mesh:
    """A segment mesh in the unit segment frame.

    Attributes:
        vertices: ``(V, 7)`` float32 rows: local offset (3) in radii, end blend
            ``t`` (1, 0 at the start point, 1 at the end point), normal (3).
            The local z axis runs along the segment.
        indices: ``(T, 3)`` int32 triangles, counter-clockwise seen from outside.
    """

    vertices: np.ndarray
    indices: np.ndarray


def capsule_mesh(sides: int = 10, rings: int = 2) -> Mesh:
    """A capsule: a cylinder of unit radius with hemispherical caps.

    Args:
        sides: Vertices around the axis (>= 3).
        rings: Latitude rings per hemisphere, pole excluded (>= 1).

    Returns:
        The mesh; caps extend one radius beyond the segment's end points.
    """
    if sides < 3:
        raise ValueError(f"sides: expected >= 3, got {sides}")
    if rings < 1:
        raise ValueError(f"rings: expected >= 1, got {rings}")
    azimuth = np.linspace(0.0, 2.0 * np.pi, sides, endpoint=False)
    # latitudes from the start pole (-pi/2) to the end pole (+pi/2); the equator
    # ring appears twice, once per end point, which makes the cylinder.
    lower = np.linspace(-0.5 * np.pi, 0.0, rings + 1)[1:]
    upper = np.linspace(0.0, 0.5 * np.pi, rings + 1)[:-1]
    rows: list[np.ndarray] = []
    rows.append(np.array([[0.0, 0.0, -1.0, 0.0, 0.0, 0.0, -1.0]]))
    for t, latitudes in ((0.0, lower), (1.0, upper)):
        for latitude in latitudes:
            x = np.cos(latitude) * np.cos(azimuth)
            y = np.cos(latitude) * np.sin(azimuth)
            z = np.full(sides, np.sin(latitude))
            rows.append(np.stack((x, y, z, np.full(sides, t), x, y, z), axis=1))
    rows.append(np.array([[0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 1.0]]))
    vertices = np.concatenate(rows).astype(np.float32)
    ring_count = 2 * rings
    triangles: list[tuple[int, int, int]] = []

    def ring_index(ring: int, k: int) -> int:
        return 1 + ring * sides + (k % sides)

    for k in range(sides):
        triangles.append((0, ring_index(0, k + 1), ring_index(0, k)))
    for ring in range(ring_count - 1):
        for k in range(sides):
            a, b = ring_index(ring, k), ring_index(ring, k + 1)
            c, d = ring_index(ring + 1, k), ring_index(ring + 1, k + 1)
            triangles.append((a, b, d))
            triangles.append((a, d, c))
    top = len(vertices) - 1
    for k in range(sides):
        triangles.append((top, ring_index(ring_count - 1, k), ring_index(ring_count - 1, k + 1)))
    return Mesh(vertices, np.asarray(triangles, dtype=np.int32))


def box_mesh() -> Mesh:
    """A box of half-width one radius around the segment, capped one radius beyond the ends."""
    rows: list[list[float]] = []
    triangles: list[tuple[int, int, int]] = []
    for axis in range(3):
        for sign in (-1.0, 1.0):
            normal = np.zeros(3)
            normal[axis] = sign
            u = np.zeros(3)
            u[(axis + 1) % 3] = 1.0
            v = np.cross(normal, u)
            base = len(rows)
            for a, b in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
                corner = normal + a * u + b * v
                t = 1.0 if corner[2] > 0 else 0.0
                rows.append([*corner, t, *normal])
            triangles.append((base, base + 1, base + 2))
            triangles.append((base, base + 2, base + 3))
    return Mesh(np.asarray(rows, np.float32), np.asarray(triangles, np.int32))


def scene_points(scene: SceneState | None, follow: str | None = None) -> np.ndarray | None:
    """Points for the camera to keep in view: both ends of every avatar's segments.

    Args:
        scene: The scene, or None.
        follow: A user to keep in view alone; when that user is not in the
            scene, every avatar is taken.

    Returns:
        ``(N, 3)`` world points, m (segment origins, and their distal ends
        where the skeleton matches), or None when there is no avatar.
    """
    if scene is None or not scene.avatars:
        return None
    users = [follow] if follow is not None and follow in scene.avatars else list(scene.avatars)
    points: list[np.ndarray] = []
    for user in users:
        avatar = scene.avatars[user]
        if np.size(avatar.segment_positions) % 3:
            continue
        origins = np.asarray(avatar.segment_positions, float).reshape(-1, 3)
        points.append(origins)
        skeleton = scene.skeletons.get(user)
        orientations = np.asarray(avatar.segment_orientations, float)
        if (
            skeleton is not None
            and orientations.shape == (len(origins), 4)
            and np.shape(skeleton.distal_offsets) == (len(origins), 3)
        ):
            points.append(
                origins + rotate_vectors(orientations, np.asarray(skeleton.distal_offsets))
            )
    return np.concatenate(points) if points else None
