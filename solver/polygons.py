"""Convex polygons on the ground plane: hulls, half-planes, containment, crossings.

Pure numpy, no state. Everything here works in one horizontal frame (the
caller's, usually the world x-y plane), in metres. A polygon is a ``(K, 2)``
array of counter-clockwise vertices; its half-plane form is ``F r <= p`` with
``F`` the ``(K, 2)`` outward unit normals of the edges (edge k runs from vertex
k to vertex k+1) and ``p`` the ``(K,)`` offsets (SPEC §4, step 1).
"""

from __future__ import annotations

import math

import numpy as np

PLAIN_FLOAT_MAX_EDGES = 8
"""Polygons with at most this many edges take the plain-float paths of
``_nearest_on_boundary`` and ``_offset_vertices`` (the planner's soles, hulls
and reachable areas: four to eight edges, several calls a tick), where a
dozen numpy calls on arrays of four rows cost more than the arithmetic. The
plain-float paths do the same operations in the same order; tests hold them
equal to the array paths."""

#: Relative tolerance (times the polygon's size) below which lengths, areas and
#: turns count as zero.
GEOMETRY_TOLERANCE = 1e-9


def _as_points(name: str, points: np.ndarray | list[list[float]], minimum: int = 1) -> np.ndarray:
    array = np.asarray(points, dtype=float)
    if array.ndim != 2 or array.shape[1] != 2:
        raise ValueError(f"{name}: expected an (N, 2) array, got shape {array.shape}")
    if array.shape[0] < minimum:
        raise ValueError(f"{name}: expected at least {minimum} points, got {array.shape[0]}")
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{name}: expected finite coordinates, got NaN or inf")
    return array


def _as_point(name: str, point: np.ndarray | list[float]) -> np.ndarray:
    array = np.asarray(point, dtype=float)
    if array.shape != (2,):
        raise ValueError(f"{name}: expected shape (2,), got {array.shape}")
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{name}: expected finite coordinates, got {array.tolist()}")
    return array


def _cross(o: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    return float((a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]))


def convex_hull(points: np.ndarray) -> np.ndarray:
    """Convex hull of planar points (Andrew's monotone chain).

    Args:
        points: ``(N, 2)`` points, in m, N >= 1, finite.

    Returns:
        ``(K, 2)`` hull vertices, counter-clockwise, starting from the
        lowest-x (then lowest-y) point, with no duplicate and no collinear
        vertices. K < 3 when the points are all collinear (K = 2: the two
        extreme points) or all equal (K = 1); such a hull is degenerate and
        ``halfplanes`` rejects it.

    Raises:
        ValueError: ``points`` is not a finite ``(N, 2)`` array with N >= 1.
    """
    array = _as_points("points", points)
    ordered = np.unique(array, axis=0)  # sorted by x, then y; duplicates removed
    if ordered.shape[0] <= 2:
        return ordered.copy()
    scale = float(np.max(np.ptp(ordered, axis=0)))
    tolerance = GEOMETRY_TOLERANCE * scale * scale

    def chain(sequence: np.ndarray) -> list[np.ndarray]:
        kept: list[np.ndarray] = []
        for point in sequence:
            while len(kept) >= 2 and _cross(kept[-2], kept[-1], point) <= tolerance:
                kept.pop()
            kept.append(point)
        return kept

    lower = chain(ordered)
    upper = chain(ordered[::-1])
    hull = np.array(lower[:-1] + upper[:-1])
    if hull.shape[0] < 3:
        # all collinear: the chains keep only the two extreme points
        return np.array([ordered[0], ordered[-1]])
    return hull


def halfplanes(vertices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Half-plane form ``F r <= p`` of a convex counter-clockwise polygon.

    Args:
        vertices: ``(K, 2)`` counter-clockwise vertices, in m, K >= 3, finite.
            Collinear vertices are accepted (they give repeated rows).

    Returns:
        ``(F, p)``: ``F`` ``(K, 2)`` outward unit normals (row k for the edge
        from vertex k to vertex k+1), ``p`` ``(K,)`` offsets in m; a point r is
        inside when ``F @ r <= p`` holds row by row.

    Raises:
        ValueError: not a finite ``(K, 2)`` array with K >= 3, a repeated
            vertex, zero area (degenerate), clockwise order, or not convex
            (a right turn, or edges winding more than once).
    """
    polygon = _as_points("vertices", vertices, minimum=3)
    following = np.concatenate((polygon[1:], polygon[:1]))
    edges = following - polygon
    lengths = np.hypot(edges[:, 0], edges[:, 1])
    scale = float((polygon.max(axis=0) - polygon.min(axis=0)).max())
    if scale <= 0.0 or lengths.min() <= GEOMETRY_TOLERANCE * scale:
        raise ValueError(
            "vertices: expected a polygon with distinct consecutive vertices, "
            f"got a repeated vertex in {polygon.tolist()}"
        )
    area = 0.5 * float((polygon[:, 0] * following[:, 1] - following[:, 0] * polygon[:, 1]).sum())
    if abs(area) <= GEOMETRY_TOLERANCE * scale * scale:
        raise ValueError(f"vertices: expected a polygon of non-zero area, got area {area:.3g} m^2")
    if area < 0.0:
        raise ValueError("vertices: expected counter-clockwise vertices, got clockwise order")
    directions = edges / lengths[:, None]
    next_directions = np.concatenate((directions[1:], directions[:1]))
    turns = directions[:, 0] * next_directions[:, 1] - directions[:, 1] * next_directions[:, 0]
    if turns.min() < -GEOMETRY_TOLERANCE:
        raise ValueError(
            "vertices: expected a convex polygon, got a right turn at vertex "
            f"{(int(np.argmin(turns)) + 1) % len(turns)}"
        )
    normals = np.column_stack((directions[:, 1], -directions[:, 0]))
    offsets = (normals * polygon).sum(axis=1)
    # only left turns, yet a vertex beyond an edge line: the edges wind more than once
    if (polygon @ normals.T - offsets > GEOMETRY_TOLERANCE * scale).any():
        total_turn = float(np.arctan2(turns, (directions * next_directions).sum(axis=1)).sum())
        raise ValueError(
            "vertices: expected a convex polygon winding once, got a total turn of "
            f"{total_turn / (2.0 * np.pi):.3g} turns"
        )
    return normals, offsets


def contains(vertices: np.ndarray, points: np.ndarray, margin: float = 0.0) -> np.ndarray:
    """Whether points lie strictly inside a convex polygon by more than ``margin``.

    Args:
        vertices: ``(K, 2)`` convex counter-clockwise polygon, in m.
        points: ``(..., 2)`` points, in m. Non-finite points are never inside.
        margin: Distance the points must keep from every edge line, in m.

    Returns:
        Boolean array of shape ``points.shape[:-1]``: ``F r < p - margin`` for
        every row.

    Raises:
        ValueError: as ``halfplanes`` for the polygon; ``points`` without a
            trailing axis of 2; a non-finite ``margin``.
    """
    normals, offsets = halfplanes(vertices)
    array = np.asarray(points, dtype=float)
    if array.ndim < 1 or array.shape[-1] != 2:
        raise ValueError(f"points: expected shape (..., 2), got {array.shape}")
    if not np.isfinite(margin):
        raise ValueError(f"margin: expected a finite distance in m, got {margin}")
    return contains_halfplanes(normals, offsets, array, margin)


def contains_halfplanes(
    normals: np.ndarray, offsets: np.ndarray, points: np.ndarray, margin: float = 0.0
) -> np.ndarray:
    """``contains`` on a polygon already in half-plane form (no validation).

    Args:
        normals: ``(K, 2)`` outward unit normals F.
        offsets: ``(K,)`` offsets p, in m.
        points: ``(..., 2)`` points, in m.
        margin: Distance to keep from every edge line, in m.

    Returns:
        Boolean array of shape ``points.shape[:-1]``.
    """
    slack = offsets - margin - points @ normals.T
    with np.errstate(invalid="ignore"):
        return np.all(slack > 0.0, axis=-1)


def clip_halfplanes(normals: np.ndarray, offsets: np.ndarray, bound: float) -> np.ndarray:
    """Vertices of ``{r : F r <= p}`` intersected with the square ``|r|_inf <= bound``.

    Sutherland-Hodgman clipping of the square by each half-plane in turn.

    Args:
        normals: ``(K, 2)`` outward normals F.
        offsets: ``(K,)`` offsets p, in m.
        bound: Half-side of the bounding square, in m.

    Returns:
        ``(M, 2)`` counter-clockwise vertices, M = 0 when the intersection is
        empty. Collinear or repeated vertices may remain.
    """
    polygon = np.array([[-bound, -bound], [bound, -bound], [bound, bound], [-bound, bound]])
    for normal, offset in zip(normals, offsets, strict=True):
        if polygon.shape[0] == 0:
            break
        slack = offset - polygon @ normal
        inside = slack >= 0.0
        if np.all(inside):
            continue
        kept: list[np.ndarray] = []
        count = polygon.shape[0]
        for index in range(count):
            following = (index + 1) % count
            if inside[index]:
                kept.append(polygon[index])
            if inside[index] != inside[following]:
                fraction = slack[index] / (slack[index] - slack[following])
                kept.append(polygon[index] + fraction * (polygon[following] - polygon[index]))
        polygon = np.array(kept) if kept else np.zeros((0, 2))
    return polygon


def _nearest_on_boundary(polygon: np.ndarray, point: np.ndarray) -> np.ndarray:
    if polygon.shape[0] <= PLAIN_FLOAT_MAX_EDGES:
        return _nearest_on_boundary_plain(polygon, point)
    return _nearest_on_boundary_numpy(polygon, point)


def _nearest_on_boundary_plain(polygon: np.ndarray, point: np.ndarray) -> np.ndarray:
    """``_nearest_on_boundary_numpy`` in plain floats (the first nearest edge point wins)."""
    x, y = point.tolist()
    vertices = polygon.tolist()
    count = len(vertices)
    best_x = best_y = best_distance = math.nan
    for index in range(count):
        start_x, start_y = vertices[index]
        end_x, end_y = vertices[(index + 1) % count]
        edge_x, edge_y = end_x - start_x, end_y - start_y
        squared = edge_x * edge_x + edge_y * edge_y
        safe = squared if squared > 0.0 else 1.0
        fraction = ((x - start_x) * edge_x + (y - start_y) * edge_y) / safe
        fraction = min(max(fraction, 0.0), 1.0)
        candidate_x = start_x + fraction * edge_x
        candidate_y = start_y + fraction * edge_y
        distance = (candidate_x - x) * (candidate_x - x) + (candidate_y - y) * (candidate_y - y)
        if index == 0 or distance < best_distance:
            best_x, best_y, best_distance = candidate_x, candidate_y, distance
    return np.array([best_x, best_y])


def _nearest_on_boundary_numpy(polygon: np.ndarray, point: np.ndarray) -> np.ndarray:
    starts = polygon
    edges = np.concatenate((polygon[1:], polygon[:1])) - starts
    squared = (edges * edges).sum(axis=1)
    safe = np.where(squared > 0.0, squared, 1.0)
    fractions = np.clip(((point - starts) * edges).sum(axis=1) / safe, 0.0, 1.0)
    candidates = starts + fractions[:, None] * edges
    distances = ((candidates - point) ** 2).sum(axis=1)
    return np.asarray(candidates[int(np.argmin(distances))])


def project_inside(vertices: np.ndarray, point: np.ndarray, margin: float = 0.0) -> np.ndarray:
    """Nearest point of the polygon shrunk by ``margin`` (the point itself if inside).

    Args:
        vertices: ``(K, 2)`` convex counter-clockwise polygon, in m.
        point: ``(2,)`` point, in m.
        margin: Inward offset of every edge, in m, >= 0.

    Returns:
        ``(2,)`` the point when ``F r <= p - margin`` already holds, otherwise
        the closest point (Euclidean) of ``{r : F r <= p - margin}``.

    Raises:
        ValueError: as ``halfplanes`` for the polygon; a bad ``point``; a
            negative or non-finite ``margin``, or one that leaves nothing of
            the polygon.
    """
    normals, offsets = halfplanes(vertices)
    target = _as_point("point", point)
    if not np.isfinite(margin) or margin < 0.0:
        raise ValueError(f"margin: expected a finite distance >= 0 in m, got {margin}")
    result = project_inside_halfplanes(normals, offsets, target, margin)
    if result is None:
        raise ValueError(
            f"margin: expected less than the polygon's inradius, got {margin} m "
            "(the shrunk polygon is empty)"
        )
    return result


def _offset_vertices(normals: np.ndarray, offsets: np.ndarray) -> np.ndarray | None:
    """Vertices of a convex ``F r <= p`` from consecutive edge-line intersections.

    Returns ``None`` when that shortcut does not give the polygon (an edge of
    zero or negative length after shrinking, parallel consecutive edges).
    """
    if normals.shape[0] <= PLAIN_FLOAT_MAX_EDGES:
        return _offset_vertices_plain(normals, offsets)
    return _offset_vertices_numpy(normals, offsets)


def _offset_vertices_plain(normals: np.ndarray, offsets: np.ndarray) -> np.ndarray | None:
    """``_offset_vertices_numpy`` in plain floats."""
    rows = normals.tolist()
    values = offsets.tolist()
    count = len(rows)
    vertices = []
    for index in range(count):
        previous_x, previous_y = rows[index - 1]
        normal_x, normal_y = rows[index]
        previous_offset, offset = values[index - 1], values[index]
        determinant = previous_x * normal_y - previous_y * normal_x
        if abs(determinant) <= 1e-12:
            return None
        vertices.append((
            (previous_offset * normal_y - offset * previous_y) / determinant,
            (previous_x * offset - normal_x * previous_offset) / determinant,
        ))
    scale = 1e-9 * (1.0 + max(abs(value) for value in values))
    for vertex_x, vertex_y in vertices:
        for (normal_x, normal_y), offset in zip(rows, values, strict=True):
            if vertex_x * normal_x + vertex_y * normal_y - offset > scale:
                return None
    # each edge must keep a positive length in its own direction
    for index in range(count):
        start_x, start_y = vertices[index]
        end_x, end_y = vertices[(index + 1) % count]
        normal_x, normal_y = rows[index]
        if (end_x - start_x) * -normal_y + (end_y - start_y) * normal_x <= 0.0:
            return None
    return np.array(vertices)


def _offset_vertices_numpy(normals: np.ndarray, offsets: np.ndarray) -> np.ndarray | None:
    """The array form of ``_offset_vertices`` (any number of edges)."""
    previous_normals = np.concatenate((normals[-1:], normals[:-1]))
    previous_offsets = np.concatenate((offsets[-1:], offsets[:-1]))
    determinant = previous_normals[:, 0] * normals[:, 1] - previous_normals[:, 1] * normals[:, 0]
    if np.abs(determinant).min() <= 1e-12:
        return None
    x = (previous_offsets * normals[:, 1] - offsets * previous_normals[:, 1]) / determinant
    y = (previous_normals[:, 0] * offsets - normals[:, 0] * previous_offsets) / determinant
    vertices = np.column_stack((x, y))
    scale = 1e-9 * (1.0 + float(np.abs(offsets).max()))
    if (vertices @ normals.T - offsets > scale).any():
        return None
    # each edge must keep a positive length in its own direction
    following = np.concatenate((vertices[1:], vertices[:1]))
    edges = following - vertices
    directions = np.column_stack((-normals[:, 1], normals[:, 0]))
    if ((edges * directions).sum(axis=1) <= 0.0).any():
        return None
    return vertices


def project_inside_halfplanes(
    normals: np.ndarray, offsets: np.ndarray, point: np.ndarray, margin: float = 0.0
) -> np.ndarray | None:
    """``project_inside`` on a polygon in half-plane form (no validation).

    Args:
        normals: ``(K, 2)`` outward unit normals F.
        offsets: ``(K,)`` offsets p, in m.
        point: ``(2,)`` point, in m.
        margin: Inward offset of every edge, in m.

    Returns:
        ``(2,)`` projected point, or ``None`` when the shrunk polygon is empty.
    """
    shrunk = offsets - margin
    if (normals @ point <= shrunk).all():
        return np.array(point, dtype=float)
    return nearest_in_vertices(shrunk_vertices(normals, offsets, margin), point)


def shrunk_vertices(normals: np.ndarray, offsets: np.ndarray, margin: float) -> np.ndarray:
    """Vertices of ``{r : F r <= p - margin}`` (counter-clockwise; ``(0, 2)`` if empty).

    Args:
        normals: ``(K, 2)`` outward unit normals F of a convex polygon.
        offsets: ``(K,)`` offsets p, in m.
        margin: Inward offset of every edge, in m.

    Returns:
        ``(M, 2)`` vertices, in m; repeated or collinear ones may remain.
    """
    shrunk = offsets - margin
    polygon = _offset_vertices(normals, shrunk)
    if polygon is None:  # an edge vanished in the shrink: clip in general
        bound = float(np.max(np.abs(shrunk))) + 1.0
        polygon = clip_halfplanes(normals, shrunk, bound)
    return polygon


def nearest_in_vertices(vertices: np.ndarray, point: np.ndarray) -> np.ndarray | None:
    """Nearest point of a convex polygon's boundary to an outside ``point``.

    Args:
        vertices: ``(M, 2)`` convex polygon (from ``shrunk_vertices``).
        point: ``(2,)`` a point outside it, in m.

    Returns:
        ``(2,)`` nearest point, or ``None`` when ``vertices`` is empty.
    """
    if vertices.shape[0] == 0:
        return None
    if vertices.shape[0] == 1:
        return np.array(vertices[0], dtype=float)
    return _nearest_on_boundary(vertices, point)


def segment_exit_fraction(vertices: np.ndarray, start: np.ndarray, end: np.ndarray) -> float:
    """Fraction mu along ``start -> end`` where the segment leaves the polygon.

    Args:
        vertices: ``(K, 2)`` convex counter-clockwise polygon, in m.
        start: ``(2,)`` start point, in m, expected inside the polygon.
        end: ``(2,)`` end point, in m.

    Returns:
        mu in [0, 1] with ``start + mu (end - start)`` on the boundary; 1.0 when
        the whole segment is inside; 0.0 when ``start`` is already outside.

    Raises:
        ValueError: as ``halfplanes`` for the polygon; bad ``start`` / ``end``.
    """
    normals, offsets = halfplanes(vertices)
    first = _as_point("start", start)
    last = _as_point("end", end)
    return float(exit_fraction_halfplanes(normals, offsets, first, last[None, :])[0])


def exit_fraction_halfplanes(
    normals: np.ndarray, offsets: np.ndarray, start: np.ndarray, ends: np.ndarray
) -> np.ndarray:
    """Batched ``segment_exit_fraction`` on a polygon in half-plane form.

    Args:
        normals: ``(K, 2)`` outward unit normals F.
        offsets: ``(K,)`` offsets p, in m.
        start: ``(2,)`` common start point, in m.
        ends: ``(B, 2)`` end points, in m.

    Returns:
        ``(B,)`` fractions mu in [0, 1]; 0 for every end when ``start`` is
        outside (beyond an edge line by more than ``GEOMETRY_TOLERANCE`` times
        the offsets' scale), even for a segment heading back inside.
    """
    slack = offsets - normals @ start  # (K,), >= 0 when start is inside
    if slack.min() < -GEOMETRY_TOLERANCE * (1.0 + float(np.abs(offsets).max())):
        return np.zeros(ends.shape[0])
    rates = (ends - start) @ normals.T  # (B, K)
    limits = np.divide(slack, rates, out=np.full(rates.shape, np.inf), where=rates > 0.0)
    return np.minimum(np.maximum(limits.min(axis=1), 0.0), 1.0)


def polygons_overlap(first: np.ndarray, second: np.ndarray, gap: float = 0.0) -> bool:
    """Whether two convex polygons overlap, or come closer than ``gap`` along some edge normal.

    The separating-axis test over both polygons' edge normals: they are apart
    when the projections on one normal are separated by more than ``gap``
    (polygons that only touch are apart for ``gap = 0``).

    Args:
        first: ``(K, 2)`` counter-clockwise vertices, in m.
        second: ``(M, 2)`` counter-clockwise vertices, in m.
        gap: Clearance to require along the separating normal, in m, >= 0.

    Returns:
        ``True`` when no edge normal separates them by more than ``gap``.

    Raises:
        ValueError: either polygon is not convex and counter-clockwise
            (``halfplanes``).
    """
    a = np.asarray(first, dtype=float)
    b = np.asarray(second, dtype=float)
    for polygon in (a, b):
        normals, _ = halfplanes(polygon)
        on_a = a @ normals.T
        on_b = b @ normals.T
        apart = (on_a.min(axis=0) >= on_b.max(axis=0) + gap) | (
            on_b.min(axis=0) >= on_a.max(axis=0) + gap
        )
        if bool(apart.any()):
            return False
    return True


def sole_polygon(centre: np.ndarray, yaw: float, length: float, width: float) -> np.ndarray:
    """Rectangle of a rigid sole on the ground.

    Args:
        centre: ``(2,)`` sole centre, horizontal, in m.
        yaw: Heading of the sole's long axis about z, in rad.
        length: Sole length along the heading, in m, > 0.
        width: Sole width across the heading, in m, > 0.

    Returns:
        ``(4, 2)`` counter-clockwise vertices, starting at the rear right corner.

    Raises:
        ValueError: bad ``centre``, non-finite ``yaw``, non-positive size.
    """
    middle = _as_point("centre", centre)
    if not np.isfinite(yaw):
        raise ValueError(f"yaw: expected a finite angle in rad, got {yaw}")
    for name, value in (("length", length), ("width", width)):
        if not np.isfinite(value) or value <= 0.0:
            raise ValueError(f"{name}: expected a positive size in m, got {value}")
    half_length, half_width = 0.5 * length, 0.5 * width
    local = np.array(
        [
            [-half_length, -half_width],
            [half_length, -half_width],
            [half_length, half_width],
            [-half_length, half_width],
        ]
    )
    cosine, sine = np.cos(yaw), np.sin(yaw)
    rotation = np.array([[cosine, -sine], [sine, cosine]])
    return np.asarray(middle + local @ rotation.T)


def sole_halfplanes(
    centre: np.ndarray, yaw: float, length: float, width: float
) -> tuple[np.ndarray, np.ndarray]:
    """``halfplanes(sole_polygon(...))`` in closed form, for a hot path (no validation).

    Args:
        centre: ``(2,)`` sole centre, horizontal, in m.
        yaw: Heading of the sole's long axis about z, in rad.
        length: Sole length along the heading, in m.
        width: Sole width across the heading, in m.

    Returns:
        ``(4, 2)`` outward unit normals (right, front, left, rear edge, in the
        order of ``halfplanes`` on ``sole_polygon``'s vertices) and ``(4,)``
        offsets, in m.
    """
    cosine, sine = math.cos(yaw), math.sin(yaw)
    normals = np.array([[sine, -cosine], [cosine, sine], [-sine, cosine], [-cosine, -sine]])
    half = np.array([0.5 * width, 0.5 * length, 0.5 * width, 0.5 * length])
    return normals, normals @ np.asarray(centre, dtype=float)[:2] + half
