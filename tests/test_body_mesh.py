import numpy as np
import pytest

from footfall.viewer.body_mesh import (
    AXIS_X,
    AXIS_Z,
    DETAIL_LEVELS,
    END,
    FOOT_BALL_HEIGHT,
    MESH_KINDS,
    SCALE_END,
    SCALE_START,
    SHAPE_FLOATS,
    START,
    BodyDetail,
    DetailLevel,
    detail_levels,
    foot_mesh,
    shaped_vertices,
    toes_mesh,
    unit_meshes,
)
from footfall.viewer.geometry import Mesh


def shape(start, end, scale_start, scale_end, axis_x=(1, 0, 0), axis_z=(0, 0, 1)):
    row = np.zeros(SHAPE_FLOATS)
    row[START], row[END] = start, end
    row[SCALE_START], row[SCALE_END] = scale_start, scale_end
    row[AXIS_X], row[AXIS_Z] = axis_x, axis_z
    return row


def winding_numbers(positions, indices, points):
    """Generalized winding number of each point (1 inside a closed outward mesh, 0 outside)."""
    corners = positions[indices][None] - points[:, None, None]  # (N, T, 3, 3)
    a, b, c = corners[:, :, 0], corners[:, :, 1], corners[:, :, 2]
    la, lb, lc = (np.linalg.norm(v, axis=2) for v in (a, b, c))
    numerator = np.einsum("ntk,ntk->nt", a, np.cross(b, c))
    denominator = (
        la * lb * lc
        + np.einsum("ntk,ntk->nt", a, b) * lc
        + np.einsum("ntk,ntk->nt", a, c) * lb
        + np.einsum("ntk,ntk->nt", b, c) * la
    )
    return (2.0 * np.arctan2(numerator, denominator)).sum(axis=1) / (4.0 * np.pi)


def welded_edges_are_shared_twice(positions, indices):
    _, weld = np.unique(np.round(positions, 9), axis=0, return_inverse=True)
    triangles = weld.reshape(-1)[indices]
    distinct = (triangles != np.roll(triangles, 1, axis=1)).all(axis=1)
    triangles = triangles[distinct]  # welding collapses the poles' zero-area triangles
    edges = np.concatenate([triangles[:, [0, 1]], triangles[:, [1, 2]], triangles[:, [2, 0]]])
    directed = {tuple(edge) for edge in edges.tolist()}
    undirected, counts = np.unique(np.sort(edges, axis=1), axis=0, return_counts=True)
    # closed: every edge has two triangles, and they run it in opposite directions
    return (counts == 2).all() and all((b, a) in directed for a, b in undirected.tolist())


def check_closed_and_outward(positions, normals, indices):
    assert welded_edges_are_shared_twice(positions, indices)
    corners = positions[indices]
    face = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    area = np.linalg.norm(face, axis=1)
    big = area > 1e-6 * area.max()
    centres = corners.mean(axis=1)[big]
    unit = face[big] / area[big, None]
    step = 1e-4 * np.ptp(positions, axis=0).max()
    outside = winding_numbers(positions, indices, centres + step * unit)
    inside = winding_numbers(positions, indices, centres - step * unit)
    assert np.abs(outside).max() < 1e-3 and np.abs(inside - 1.0).max() < 1e-3
    # vertex normals agree with the faces around them
    for corner in range(3):
        assert (np.einsum("ij,ij->i", normals[indices[big, corner]], unit) > 0.0).all()


ALL_MESHES = [
    (f"{kind} at level {level}", mesh)
    for level, detail in enumerate(DETAIL_LEVELS)
    for kind, mesh in zip(MESH_KINDS, unit_meshes(detail.detail), strict=True)
]


@pytest.mark.parametrize(("name", "mesh"), ALL_MESHES, ids=[name for name, _ in ALL_MESHES])
def test_unit_meshes_are_closed_with_outward_faces_and_normals(name, mesh):
    assert isinstance(mesh, Mesh) and mesh.vertices.shape[1] == 7
    assert np.allclose(np.linalg.norm(mesh.vertices[:, 4:7], axis=1), 1.0, atol=1e-6)
    positions = mesh.vertices[:, 0:3].astype(float)
    positions[:, 2] += 3.0 * mesh.vertices[:, 3]  # a capsule's end hemisphere up its axis
    check_closed_and_outward(positions, mesh.vertices[:, 4:7].astype(float), mesh.indices)


@pytest.mark.parametrize(
    ("mesh", "flat"),
    [(foot_mesh(5), (0.12, 1.0)), (toes_mesh(5), (0.0, 0.5))],
    ids=["foot", "toes"],
)
def test_foot_and_toes_stand_on_a_flat_sole(mesh, flat):
    local, normal = mesh.vertices[:, 0:3], mesh.vertices[:, 4:7]
    assert local[:, 2].min() == 0.0 and (mesh.vertices[:, 3] == 0.0).all()
    on_sole = local[:, 2] == 0.0
    assert local[on_sole, 0].min() <= flat[0] and local[on_sole, 0].max() >= flat[1]
    inside = on_sole & (local[:, 0] > flat[0] + 1e-6) & (local[:, 0] < flat[1] - 1e-6)
    sole = inside & (normal[:, 2] < -0.5)
    assert sole.sum() >= 2 and np.allclose(normal[sole], [0.0, 0.0, -1.0], atol=1e-6)


def test_foot_runs_heel_to_ball_and_toes_ball_to_tip_with_matching_ends():
    foot, toes = foot_mesh(6).vertices[:, 0:3], toes_mesh(6).vertices[:, 0:3]  # arches with tops
    assert foot[:, 0].min() == pytest.approx(0.0) and foot[:, 0].max() == pytest.approx(1.12)
    assert toes[:, 0].min() == pytest.approx(-0.1) and toes[:, 0].max() == pytest.approx(1.0)
    ball = np.isclose(foot[:, 0], 1.0)
    assert foot[ball, 2].max() == pytest.approx(FOOT_BALL_HEIGHT)  # = the toes' height 1 there
    assert np.abs(foot[ball, 1]).max() == pytest.approx(1.0)
    start = np.isclose(toes[:, 0], 0.0)
    assert toes[start, 2].max() == pytest.approx(1.0) and np.abs(toes[start, 1]).max() == 1.0
    assert foot[:, 2].max() <= 1.0 and np.abs(foot[:, 1]).max() <= 1.0


def test_a_tapered_limb_spans_its_length_and_radii_in_metres():
    limb = unit_meshes()[0]
    length, radius_start, radius_end = 0.42, 0.1, 0.06
    row = shape((0, 0, 0), (0, 0, length), (radius_start,) * 3, (radius_end,) * 3)
    positions, normals = shaped_vertices(limb, row)
    positions, normals = positions[0], normals[0]
    assert positions[:, 2].min() == pytest.approx(-radius_start)
    assert positions[:, 2].max() == pytest.approx(length + radius_end)
    radial = np.linalg.norm(positions[:, 0:2], axis=1)
    assert radial[positions[:, 2] <= 0].max() == pytest.approx(radius_start)
    assert radial[positions[:, 2] >= length].max() == pytest.approx(radius_end)
    assert np.allclose(np.linalg.norm(normals, axis=1), 1.0)
    # the seam rings lean along the taper, as the side of the frustum does
    seam = np.isclose(limb.vertices[:, 2], 0.0)
    slope = (radius_start - radius_end) / length
    lean = normals[seam, 2] / np.linalg.norm(normals[seam, 0:2], axis=1)
    assert np.allclose(lean, slope, atol=1e-9)
    axis_point = np.column_stack(
        (np.zeros((len(positions), 2)), np.clip(positions[:, 2], 0, length))
    )
    assert (np.einsum("ij,ij->i", normals, positions - axis_point) > 0).all()


def test_an_ellipsoid_keeps_its_half_axes_and_exact_normals_in_a_turned_frame():
    round_mesh = unit_meshes(BodyDetail(round_sides=16))[1]  # vertices on both cross axes
    turn = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])  # 90 deg about z
    axis_x, axis_z = turn @ [1.0, 0.0, 0.0], turn @ [0.0, 0.0, 1.0]
    centre, half = np.array([0.2, -0.1, 1.6]), np.array([0.1, 0.08, 0.12])
    row = shape(centre, centre, half, half, axis_x, axis_z)
    positions, normals = (values[0] for values in shaped_vertices(round_mesh, row))
    local = (positions - centre) @ turn  # back in the part's own axes
    assert np.allclose(((local / half) ** 2).sum(axis=1), 1.0)
    assert np.allclose(np.ptp(local, axis=0), 2.0 * half)
    exact = turn @ (local / half**2).T
    assert np.allclose(normals, (exact / np.linalg.norm(exact, axis=0)).T, atol=1e-9)


def test_a_scaled_foot_keeps_normals_perpendicular_to_its_surface():
    foot = foot_mesh(7)
    row = shape(
        (-0.06, 0.0, -0.07), (-0.06, 0.0, -0.07), (0.19, 0.052, 0.082), (0.19, 0.052, 0.082)
    )
    positions, normals = (values[0] for values in shaped_vertices(foot, row))
    assert positions[:, 2].min() == pytest.approx(-0.07)
    assert np.ptp(positions[:, 0]) == pytest.approx(1.12 * 0.19)
    check_closed_and_outward(positions, normals, foot.indices)


def test_shapes_of_the_wrong_width_are_refused():
    with pytest.raises(ValueError, match=r"^shapes: expected \(P, 18\), got \(1, 17\)$"):
        shaped_vertices(unit_meshes()[0], np.zeros(17))


SIDES = r"^sides, rings: expected >= 3 and >= 1, got "


@pytest.mark.parametrize(
    ("fields", "message"),
    [
        ({"limb_sides": 2}, SIDES + r"limb 2, 2, round 12, 3 and head 12, 3$"),
        ({"round_rings": 0}, SIDES + r"limb 6, 2, round 12, 0 and head 12, 3$"),
        ({"head_sides": 2}, SIDES + r"limb 6, 2, round 12, 3 and head 2, 3$"),
        ({"around": 1}, r"^around: expected >= 2, got 1$"),
        ({"foot_rounding": 0}, r"^foot_rounding: expected >= 1 or None, got 0$"),
    ],
)
def test_detail_validates(fields, message):
    with pytest.raises(ValueError, match=message):
        BodyDetail(**fields)


def test_detail_levels_pick_the_finest_level_a_height_reaches():
    levels = (DetailLevel(0.0, BodyDetail()), DetailLevel(100.0, BodyDetail()),
              DetailLevel(300.0, BodyDetail()))  # fmt: skip
    heights = np.array([0.0, 99.9, 100.0, 299.0, 300.0, 5000.0, np.nan, -3.0])
    assert detail_levels(heights, levels).tolist() == [0, 0, 1, 1, 2, 2, 0, 0]
    sizes = np.array([[len(mesh.indices) for mesh in unit_meshes(level.detail)]
                      for level in DETAIL_LEVELS])  # fmt: skip
    assert (np.diff(sizes, axis=0) > 0).all()  # every mesh finer at every next level
    assert [level.min_height_px for level in DETAIL_LEVELS][0] == 0.0
