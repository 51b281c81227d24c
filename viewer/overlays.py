"""What the overlays show, as plain arrays: ground markings, labels and HUD lines.

Pure numpy, no GL. ``ground_triangles`` builds one batch of coloured
triangles lying on the ground for every avatar at once (support polygon,
footprints of the last steps, current soles, planned landing point, CoM
projection, measured ZMP); the renderer draws the batch in one call.
``FootprintHistory`` remembers where the last steps landed between scenes.
``hud_lines`` and ``label_anchors`` say what text to draw and where.

Frames and units: world frame, SI units (m), z up; colours RGB(A) in [0, 1].
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from footfall.state import SceneState
from footfall.viewer.geometry import SegmentInstances

GROUND_FLOATS = 7
"""Floats per ground vertex: position (3), RGBA (4)."""

INSIDE_FILL = (0.20, 0.80, 0.30, 0.35)
INSIDE_EDGE = (0.05, 0.65, 0.15, 0.95)
OUTSIDE_FILL = (0.90, 0.20, 0.20, 0.35)
OUTSIDE_EDGE = (0.85, 0.05, 0.05, 0.95)
ZMP_COLOUR = (1.0, 0.85, 0.10, 1.0)
ZMP_RIM = (0.05, 0.05, 0.05, 1.0)
COM_COLOUR = (0.08, 0.08, 0.10, 0.95)
SOLE_LENGTH_PER_HEIGHT = 0.15
SOLE_WIDTH_PER_HEIGHT = 0.055
_LAYER_M = 0.003
_SWING = {"left": 0, "right": 1}


@dataclass(frozen=True)
class OverlayToggles:
    """Which overlays to draw (each on by default)."""

    grid: bool = True
    support_polygon: bool = True
    footprints: bool = True
    plan: bool = True
    zmp: bool = True
    com: bool = True
    names: bool = True
    hud: bool = True

    def toggled(self, name: str) -> OverlayToggles:
        """A copy with overlay ``name`` switched."""
        if name not in self.__dataclass_fields__:
            raise ValueError(
                f"name: expected one of {', '.join(self.__dataclass_fields__)}, got {name!r}"
            )
        values = {key: getattr(self, key) for key in self.__dataclass_fields__}
        values[name] = not values[name]
        return OverlayToggles(**values)


@dataclass(frozen=True)
class Footprint:
    """Where a sole landed.

    Attributes:
        position: ``(3,)`` sole centre, m.
        yaw: Heading of the foot, rad.
        time_s: Scene time of the landing, s.
        foot: ``"left"`` or ``"right"``.
    """

    position: np.ndarray
    yaw: float
    time_s: float
    foot: str


@dataclass
class FootprintHistory:
    """The last steps of every avatar, updated scene by scene.

    A landing is a foot whose ``in_contact`` turns from False to True. Users
    that leave the scene, or whose client restarted (new ``session_id``), are
    forgotten.

    Attributes:
        max_steps: Footprints kept per user (>= 1).
    """

    max_steps: int = 6
    _steps: dict[str, deque[Footprint]] = field(default_factory=dict)
    _contact: dict[str, tuple[bool, bool]] = field(default_factory=dict)
    _session: dict[str, str] = field(default_factory=dict)
    _version: int = 0
    _packed_key: tuple[object, ...] = ()
    _packed: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None

    def __post_init__(self) -> None:
        if self.max_steps < 1:
            raise ValueError(f"max_steps: expected >= 1, got {self.max_steps}")

    def update(self, scene: SceneState) -> None:
        """Record the landings between the previous scene and this one."""
        for user in list(self._steps):
            if user not in scene.avatars:
                self.forget(user)
        for user, avatar in scene.avatars.items():
            if self._session.get(user) != avatar.session_id:
                self.forget(user)
                self._session[user] = avatar.session_id
            steps = self._steps.setdefault(user, deque(maxlen=self.max_steps))
            contact = (bool(avatar.feet[0].in_contact), bool(avatar.feet[1].in_contact))
            before = self._contact.get(user, contact)
            for index, name in enumerate(("left", "right")):
                if contact[index] and not before[index]:
                    foot = avatar.feet[index]
                    position = _point(foot.position, 3)
                    if np.isfinite(position).all() and math.isfinite(foot.yaw):
                        steps.append(
                            Footprint(position, float(foot.yaw), avatar.tracking_time_s, name)
                        )
                        self._version += 1
            self._contact[user] = contact

    def forget(self, user: str) -> None:
        """Drop everything remembered about ``user``."""
        if self._steps.pop(user, None):
            self._version += 1
        self._contact.pop(user, None)
        self._session.pop(user, None)

    def steps(self, user: str) -> tuple[Footprint, ...]:
        """The remembered footprints of ``user``, oldest first."""
        return tuple(self._steps.get(user, ()))

    def packed(self, users: Sequence[str]) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The footprints of ``users`` as arrays (cached until the next landing).

        Returns:
            ``(F, 3)`` sole centres (m), ``(F,)`` yaws (rad), ``(F,)`` index of
            the owner in ``users`` and ``(F,)`` freshness in (0, 1] (1 for the
            latest step of its user).
        """
        key = (tuple(users), self._version)
        if self._packed is None or key != self._packed_key:
            positions, yaws, owners, freshness = [], [], [], []
            for k, user in enumerate(users):
                steps = self._steps.get(user, ())
                for age, step in enumerate(reversed(steps)):
                    positions.append(step.position)
                    yaws.append(step.yaw)
                    owners.append(k)
                    freshness.append(1.0 - age / (len(steps) + 1.0))
            self._packed_key = key
            self._packed = (
                np.array(positions, float).reshape(-1, 3),
                np.array(yaws, float),
                np.array(owners, int),
                np.array(freshness, float),
            )
        return self._packed


def _point(value: object, size: int) -> np.ndarray:
    """The first ``size`` coordinates of ``value`` as floats, NaN when it has fewer."""
    try:
        array = np.asarray(value, dtype=float).reshape(-1)
    except (ValueError, TypeError):
        return np.full(size, np.nan)
    return array[:size] if array.size >= size else np.full(size, np.nan)


def _vertices(positions: np.ndarray, rgba: np.ndarray) -> np.ndarray:
    """``(..., 3)`` positions and broadcastable ``(..., 4)`` colours to ``(M, 7)`` rows."""
    out = np.empty((*positions.shape[:-1], GROUND_FLOATS), np.float32)
    out[..., :3] = positions
    out[..., 3:] = rgba
    return out.reshape(-1, GROUND_FLOATS)


def ribbons(
    starts: np.ndarray,
    ends: np.ndarray,
    width_m: float | np.ndarray,
    z: np.ndarray,
    rgba: np.ndarray,
) -> np.ndarray:
    """Flat quads of ``width_m`` along 2-D segments, extended by half a width at both ends.

    Args:
        starts: ``(M, 2)`` segment starts, m.
        ends: ``(M, 2)`` segment ends, m.
        width_m: Line width, m: one for all, or ``(M,)``.
        z: ``(M,)`` height of each quad, m.
        rgba: ``(M, 4)`` or ``(4,)`` colours.

    Returns:
        ``(6 M, 7)`` triangle vertices (zero-length segments give empty quads).
    """
    direction = ends - starts
    length = np.linalg.norm(direction, axis=1, keepdims=True)
    unit = np.divide(direction, length, out=np.zeros_like(direction), where=length > 1e-12)
    half = 0.5 * np.broadcast_to(np.asarray(width_m, float), (len(starts),))[:, None]
    along = unit * half * (length > 1e-12)
    normal = np.stack((-unit[:, 1], unit[:, 0]), axis=1) * half
    a = starts - along + normal
    b = starts - along - normal
    c = ends + along - normal
    d = ends + along + normal
    corners = np.stack((a, b, c, a, c, d), axis=1)
    positions = np.concatenate((corners, np.repeat(z[:, None, None], 6, axis=1)), axis=2)
    colours = np.broadcast_to(np.asarray(rgba, np.float32).reshape(-1, 1, 4), (len(starts), 6, 4))
    return _vertices(positions, colours)


def discs(
    centres: np.ndarray,
    radius_m: float | np.ndarray,
    z: np.ndarray,
    rgba: np.ndarray,
    sides: int = 16,
    inner_radius_m: float | np.ndarray | None = None,
) -> np.ndarray:
    """Flat discs (or rings, with ``inner_radius_m``) around ``(N, 2)`` centres.

    Returns:
        ``(N * sides * 3, 7)`` vertices for discs, twice that for rings.
    """
    count = len(centres)
    angles = np.linspace(0.0, 2.0 * math.pi, sides + 1)
    circle = np.stack((np.cos(angles), np.sin(angles)), axis=1)  # (sides + 1, 2)
    radius = np.broadcast_to(np.asarray(radius_m, float), (count,))
    outer = centres[:, None, :] + radius[:, None, None] * circle[None]
    if inner_radius_m is None:
        centre = np.broadcast_to(centres[:, None, :], (count, sides, 2))
        triangles = np.stack((centre, outer[:, :-1], outer[:, 1:]), axis=2)  # (N, sides, 3, 2)
    else:
        inner_r = np.broadcast_to(np.asarray(inner_radius_m, float), (count,))
        inner = centres[:, None, :] + inner_r[:, None, None] * circle[None]
        triangles = np.stack(
            (inner[:, :-1], outer[:, :-1], outer[:, 1:], inner[:, :-1], outer[:, 1:], inner[:, 1:]),
            axis=2,
        )
    return _ground_triangles(triangles, z, rgba)


def _ground_triangles(triangles: np.ndarray, z: np.ndarray, rgba: np.ndarray) -> np.ndarray:
    """Vertices of ``(N, ..., 2)`` ground triangles (x, y in m) at heights ``z`` ``(N,)``, m.

    ``rgba`` is one colour ``(4,)`` or one per shape ``(N, 4)``.
    """
    count = triangles.shape[0]
    flat = triangles.reshape(count, -1, 2)
    heights = np.broadcast_to(np.asarray(z, float)[:, None, None], (*flat.shape[:2], 1))
    positions = np.concatenate((flat, heights), axis=2)
    colours = np.broadcast_to(
        np.asarray(rgba, np.float32).reshape(-1, 1, 4), (count, flat.shape[1], 4)
    )
    return _vertices(positions, colours)


def rectangle_corners(
    centres: np.ndarray, yaws: np.ndarray, lengths: np.ndarray, widths: np.ndarray
) -> np.ndarray:
    """``(N, 4, 2)`` counter-clockwise corners of rectangles (length along the yaw)."""
    signs = np.array([[1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0], [1.0, -1.0]])
    half = 0.5 * np.stack((lengths, widths), axis=1)[:, None, :] * signs[None]
    cos, sin = np.cos(yaws)[:, None], np.sin(yaws)[:, None]
    x = cos * half[..., 0] - sin * half[..., 1]
    y = sin * half[..., 0] + cos * half[..., 1]
    return centres[:, None, :2] + np.stack((x, y), axis=2)


def filled_polygons(vertices: np.ndarray, z: np.ndarray, rgba: np.ndarray) -> np.ndarray:
    """Triangle fans of ``(N, K, 2)`` convex polygons (padded by repeating a vertex).

    Returns:
        ``(N * (K - 2) * 3, 7)`` vertices; padding gives empty triangles.
    """
    count, corners = vertices.shape[:2]
    if corners < 3 or count == 0:
        return np.zeros((0, GROUND_FLOATS), np.float32)
    first = np.broadcast_to(vertices[:, :1], (count, corners - 2, 2))
    triangles = np.stack((first, vertices[:, 1:-1], vertices[:, 2:]), axis=2)
    return _ground_triangles(triangles, z, rgba)


def polygon_outlines(
    vertices: np.ndarray, width_m: float, z: np.ndarray, rgba: np.ndarray
) -> np.ndarray:
    """Closed outlines of ``(N, K, 2)`` polygons as ribbons of ``width_m``."""
    count, corners = vertices.shape[:2]
    if count == 0 or corners < 2:
        return np.zeros((0, GROUND_FLOATS), np.float32)
    starts = vertices.reshape(-1, 2)
    ends = np.roll(vertices, -1, axis=1).reshape(-1, 2)
    colours = np.repeat(
        np.broadcast_to(np.asarray(rgba, np.float32).reshape(-1, 4), (count, 4)), corners, axis=0
    )
    return ribbons(starts, ends, width_m, np.repeat(z, corners), colours)


def pad_polygons(polygons: Sequence[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Stack polygons of different vertex counts into ``(N, K, 2)`` counter-clockwise.

    Shorter polygons repeat their last vertex (which adds only zero-length
    edges); clockwise ones are reversed.

    Returns:
        The padded vertices and ``(N,)`` bool, True where the polygon has at
        least 3 finite vertices and a non-zero area (others are all zeros).
    """
    count = len(polygons)
    shapes = [np.shape(polygon) for polygon in polygons]
    width = max([3, *(shape[0] for shape in shapes if len(shape) == 2)])
    padded = np.zeros((count, width, 2))
    valid = np.zeros(count, bool)
    for k, polygon in enumerate(polygons):
        shape = shapes[k]
        if len(shape) != 2 or shape[1] != 2 or shape[0] < 3:
            continue
        padded[k, : shape[0]] = polygon
        padded[k, shape[0] :] = polygon[-1]
        valid[k] = True
    finite = np.isfinite(padded).all(axis=(1, 2))
    padded[~finite] = 0.0
    x, y = padded[..., 0], padded[..., 1]
    x_next, y_next = np.roll(x, -1, axis=1), np.roll(y, -1, axis=1)
    area = 0.5 * (x * y_next - y * x_next).sum(axis=1)
    valid &= finite & (np.abs(area) > 1e-9)
    clockwise = valid & (area < 0.0)
    padded[clockwise] = padded[clockwise, ::-1]
    padded[~valid] = 0.0
    return padded, valid


def points_inside(padded: np.ndarray, valid: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Whether each ``(N, 2)`` point lies in its padded counter-clockwise polygon.

    Points on an edge count as inside; invalid polygons contain nothing.
    """
    edges = np.roll(padded, -1, axis=1) - padded
    relative = points[:, None, :] - padded
    with np.errstate(invalid="ignore", over="ignore"):  # non-finite points are outside
        cross = edges[..., 0] * relative[..., 1] - edges[..., 1] * relative[..., 0]
    return valid & (cross >= -1e-12).all(axis=1) & np.isfinite(points).all(axis=1)


def _rgba_rows(rgba: np.ndarray, count: int) -> np.ndarray:
    return np.broadcast_to(np.asarray(rgba, np.float32).reshape(-1, 4), (count, 4))


class _Lines:
    """Ribbon segments gathered from several overlays, built in one ``ribbons`` call."""

    def __init__(self) -> None:
        self.items: list[tuple[np.ndarray, ...]] = []

    def add(
        self,
        starts: np.ndarray,
        ends: np.ndarray,
        width_m: float,
        z: np.ndarray,
        rgba: np.ndarray,
    ) -> None:
        """Segments from ``(M, 2)`` starts to ends at heights ``(M,)``."""
        count = len(starts)
        width = np.full(count, width_m)
        self.items.append((starts, ends, width, np.asarray(z, float), _rgba_rows(rgba, count)))

    def outline(
        self, vertices: np.ndarray, width_m: float, z: np.ndarray, rgba: np.ndarray
    ) -> None:
        """The closed outlines of ``(N, K, 2)`` polygons at heights ``(N,)``."""
        count, corners = vertices.shape[:2]
        self.add(
            vertices.reshape(-1, 2),
            np.roll(vertices, -1, axis=1).reshape(-1, 2),
            width_m,
            np.repeat(z, corners),
            np.repeat(_rgba_rows(rgba, count), corners, axis=0),
        )

    def build(self) -> np.ndarray:
        """The triangles of every gathered segment, in the order added."""
        starts, ends, widths, z, rgba = (np.concatenate(c) for c in zip(*self.items, strict=True))
        return ribbons(starts, ends, widths, z, rgba)


class _Discs:
    """Discs gathered from several overlays, built in one ``discs`` call."""

    def __init__(self) -> None:
        self.items: list[tuple[np.ndarray, ...]] = []

    def add(self, centres: np.ndarray, radius_m: float, z: np.ndarray, rgba: np.ndarray) -> None:
        """Discs of ``radius_m`` around ``(N, 2)`` centres at heights ``(N,)``."""
        count = len(centres)
        self.items.append(
            (centres, np.full(count, radius_m), np.asarray(z, float), _rgba_rows(rgba, count))
        )

    def build(self, sides: int = 12) -> np.ndarray:
        """The triangles of every gathered disc, in the order added."""
        centres, radii, z, rgba = (np.concatenate(c) for c in zip(*self.items, strict=True))
        return discs(centres, radii, z, rgba, sides=sides)


@dataclass(frozen=True)
class GroundBatch:
    """One frame's ground markings.

    Attributes:
        vertices: ``(M, 7)`` float32 triangle vertices: position, RGBA.
        zmp_inside: Whether each avatar's ZMP is inside its support polygon, by user.
    """

    vertices: np.ndarray
    zmp_inside: dict[str, bool]


def ground_triangles(
    scene: SceneState,
    colours: Mapping[str, tuple[float, float, float]],
    history: FootprintHistory | None,
    toggles: OverlayToggles,
) -> GroundBatch:
    """All ground markings of all avatars, as one triangle batch.

    Drawing order (back to front): support polygon fill, past footprints,
    support polygon outline and sole outlines, planned landing, CoM
    projection, ZMP. Each layer lies a few mm above the previous one, above
    the lowest foot of its avatar.

    Args:
        scene: The scene.
        colours: RGB by user.
        history: Remembered footprints, or None for none.
        toggles: Which overlays to include.
    """
    users = sorted(scene.avatars)
    if not users:
        return GroundBatch(np.zeros((0, GROUND_FLOATS), np.float32), {})
    avatars = [scene.avatars[user] for user in users]
    heights = np.array(
        [scene.skeletons[u].height_m if u in scene.skeletons else 1.75 for u in users], float
    )
    try:
        feet = np.array(
            [[avatar.feet[0].position, avatar.feet[1].position] for avatar in avatars], float
        ).reshape(len(users), 2, 3)
        zmp = np.array([avatar.zmp[:2] for avatar in avatars], float).reshape(len(users), 2)
        com = np.array([avatar.com_body[:2] for avatar in avatars], float).reshape(len(users), 2)
    except (ValueError, TypeError, IndexError):  # a malformed avatar: take them one by one
        feet = np.array([[_point(f.position, 3) for f in avatar.feet] for avatar in avatars])
        zmp = np.array([_point(avatar.zmp, 2) for avatar in avatars])
        com = np.array([_point(avatar.com_body, 2) for avatar in avatars])
    feet_yaw = np.array([[avatar.feet[0].yaw, avatar.feet[1].yaw] for avatar in avatars], float)
    contact = np.array(
        [[avatar.feet[0].in_contact, avatar.feet[1].in_contact] for avatar in avatars], bool
    )
    foot_z = feet[..., 2]
    finite_z = np.isfinite(foot_z)
    ground = np.where(finite_z.any(axis=1), np.min(np.where(finite_z, foot_z, np.inf), axis=1), 0.0)
    padded, valid = pad_polygons([avatar.support_polygon for avatar in avatars])
    inside = points_inside(padded, valid, zmp)
    rgb = np.array([colours[user] for user in users], np.float32)
    parts: list[np.ndarray] = []
    # Lines and discs of every layer are gathered first and built in one call
    # each (in drawing order), which keeps the per-frame Python work small.
    lines = _Lines()
    dots = _Discs()

    def layer(index: int) -> np.ndarray:
        return ground + index * _LAYER_M

    if toggles.support_polygon and valid.any():
        fill = np.where(inside[:, None], INSIDE_FILL, OUTSIDE_FILL)[valid]
        parts.append(filled_polygons(padded[valid], layer(1)[valid], fill))
    if toggles.footprints and history is not None:
        positions, yaws, owners, freshness = history.packed(users)
        if len(owners):
            size = heights[owners]
            corners = rectangle_corners(
                positions[:, :2], yaws, SOLE_LENGTH_PER_HEIGHT * size, SOLE_WIDTH_PER_HEIGHT * size
            )
            tints = np.concatenate((rgb[owners], 0.55 * freshness[:, None]), axis=1)
            parts.append(filled_polygons(corners, ground[owners] + 2 * _LAYER_M, tints))
    if toggles.support_polygon:
        if valid.any():
            edge = np.where(inside[:, None], INSIDE_EDGE, OUTSIDE_EDGE)[valid]
            lines.outline(padded[valid], 0.012, layer(3)[valid], edge)
        sole_ok = np.isfinite(feet).all(axis=2) & np.isfinite(feet_yaw)
        if sole_ok.any():
            size = np.repeat(heights[:, None], 2, axis=1)[sole_ok]
            corners = rectangle_corners(
                feet[sole_ok][:, :2],
                feet_yaw[sole_ok],
                SOLE_LENGTH_PER_HEIGHT * size,
                SOLE_WIDTH_PER_HEIGHT * size,
            )
            tint = np.concatenate(
                (0.5 * np.repeat(rgb[:, None], 2, axis=1), np.where(contact, 0.9, 0.35)[..., None]),
                axis=2,
            )[sole_ok]
            lines.outline(
                corners, 0.008, np.repeat(ground, 2)[sole_ok.ravel()] + 3 * _LAYER_M, tint
            )
    if toggles.plan:
        swing = np.array(
            [
                _SWING.get(avatar.plan.swing_foot, -1) if avatar.plan.status != "none" else -1
                for avatar in avatars
            ]
        )
        try:
            landing = np.array([avatar.plan.landing[:2] for avatar in avatars], float).reshape(
                len(users), 2
            )
        except (ValueError, TypeError, IndexError):
            landing = np.array([_point(avatar.plan.landing, 2) for avatar in avatars])
        ok = (swing >= 0) & np.isfinite(landing).all(axis=1)
        if ok.any():
            index = np.flatnonzero(ok)
            yaw = feet_yaw[index, swing[index]]
            yaw = np.where(np.isfinite(yaw), yaw, 0.0)
            size = heights[index]
            corners = rectangle_corners(
                landing[index], yaw, SOLE_LENGTH_PER_HEIGHT * size, SOLE_WIDTH_PER_HEIGHT * size
            )
            tint = np.concatenate((rgb[index], np.full((len(index), 1), 0.95)), axis=1)
            z = layer(4)[index]
            lines.outline(corners, 0.014, z, tint)
            dots.add(landing[index], 0.025, z, tint)
    if toggles.com:
        ok = np.isfinite(com).all(axis=1)
        if ok.any():
            arm = 0.07
            com_xy = com[ok]
            z = layer(5)[ok]
            lines.add(
                np.concatenate((com_xy - [arm, arm], com_xy - [arm, -arm])),
                np.concatenate((com_xy + [arm, arm], com_xy + [arm, -arm])),
                0.018,
                np.concatenate((z, z)),
                np.asarray(COM_COLOUR),
            )
    if toggles.zmp:
        ok = np.isfinite(zmp).all(axis=1)
        if ok.any():
            z = layer(6)[ok]
            dots.add(zmp[ok], 0.06, z, np.asarray(ZMP_RIM))
            dots.add(zmp[ok], 0.045, z + 0.5 * _LAYER_M, np.asarray(ZMP_COLOUR))
    if lines.items:
        parts.append(lines.build())
    if dots.items:
        parts.append(dots.build())
    vertices = np.concatenate(parts) if parts else np.zeros((0, GROUND_FLOATS), np.float32)
    return GroundBatch(vertices, {user: bool(inside[k]) for k, user in enumerate(users)})


def label_anchors(instances: SegmentInstances, lift_m: float = 0.12) -> np.ndarray:
    """``(A, 3)`` points just above each drawn avatar's highest point, m.

    One row per user of ``instances.users``: the mean horizontal position of
    its segments, ``lift_m`` above its highest segment end.
    """
    if not instances.users:
        return np.zeros((0, 3))
    data = instances.data
    counts = np.asarray(instances.counts)
    offsets = np.concatenate(([0], np.cumsum(counts)[:-1]))
    top = np.maximum(data[:, 2], data[:, 5])
    anchors = np.zeros((len(counts), 3))
    nonempty = counts > 0
    starts = offsets[nonempty]  # first segment row of each user with segments
    anchors[nonempty, 2] = np.maximum.reduceat(top, starts) + lift_m
    middle = 0.5 * (data[:, 0:2] + data[:, 3:5])
    anchors[nonempty, :2] = np.add.reduceat(middle, starts, axis=0) / counts[nonempty, None]
    anchors[~nonempty] = np.nan
    return anchors


@dataclass(frozen=True)
class ViewerStatus:
    """What the HUD says about the viewer itself.

    Attributes:
        source: Where scenes come from (address or file name).
        fps: Frames drawn per second, or None before it is known.
        connected: For a live server, whether it is there; None for files.
        scene_age_s: Wall-clock age of the scene drawn, s, or None.
        playback_time_s: Time into a file being played, s, or None.
    """

    source: str = ""
    fps: float | None = None
    connected: bool | None = None
    scene_age_s: float | None = None
    playback_time_s: float | None = None


MAX_SCENE_AGE_S = 3600.0
"""Scene ages beyond this (a replay of an old recording) are shown as unknown."""
HUD_WHITE = (0.95, 0.95, 0.95)
HUD_WARNING = (1.0, 0.35, 0.30)


def hud_lines(
    scene: SceneState | None,
    status: ViewerStatus,
    colours: Mapping[str, tuple[float, float, float]],
    max_avatar_lines: int = 16,
) -> list[tuple[str, tuple[float, float, float]]]:
    """The HUD text, line by line, with a colour per line.

    First line: number of avatars, viewer FPS, scene age (or playback time).
    A "disconnected" line when a live server is gone. Then one line per avatar
    (user, contact stability, steps, plan status), at most ``max_avatar_lines``.
    """
    count = 0 if scene is None else len(scene.avatars)
    parts = [f"avatars {count}"]
    parts.append("fps --" if status.fps is None else f"fps {status.fps:.0f}")
    if status.scene_age_s is not None:
        age = status.scene_age_s
        # a replayed recording keeps its old timestamps: no meaningful age then
        parts.append(
            f"scene age {1000.0 * age:.0f} ms" if 0.0 <= age < MAX_SCENE_AGE_S else "scene age --"
        )
    if status.playback_time_s is not None:
        parts.append(f"t {status.playback_time_s:.1f} s")
    if status.source:
        parts.append(status.source)
    lines: list[tuple[str, tuple[float, float, float]]] = [("   ".join(parts), HUD_WHITE)]
    if status.connected is False:
        lines.append(("DISCONNECTED - waiting for the server to come back", HUD_WARNING))
    elif scene is None:
        lines.append(("waiting for a scene", HUD_WHITE))
    if scene is None:
        return lines
    users = sorted(scene.avatars)
    for user in users[:max_avatar_lines]:
        avatar = scene.avatars[user]
        stability = avatar.metrics.get("contact_stability")
        steps = avatar.metrics.get("steps")
        shown = "--" if stability is None else f"{stability:.2f}"
        text = f"{user}  {avatar.method}  stability {shown}"
        if steps is not None:
            text += f"  steps {steps:.0f}"
        text += f"  {avatar.plan.status}"
        rgb = colours.get(user, HUD_WHITE)
        light = tuple(0.45 + 0.55 * float(c) for c in rgb)
        lines.append((text, light))  # type: ignore[arg-type]
    if len(users) > max_avatar_lines:
        lines.append((f"... and {len(users) - max_avatar_lines} more", HUD_WHITE))
    return lines
