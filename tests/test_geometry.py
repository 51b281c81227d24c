from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from footfall.state import SceneState
from footfall.viewer.geometry import (
    INSTANCE_FLOATS,
    PALETTE,
    box_mesh,
    capsule_mesh,
    quaternion_from_axis_angle,
    quaternion_multiply,
    rotate_vectors,
    scene_points,
    segment_instances,
    user_colours,
)
from footfall.viewer.synthetic import stick_figure_skeleton, synthetic_scene


def matrix(q):
    w, x, y, z = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


unit_quaternions = (
    st.lists(st.floats(-1, 1), min_size=4, max_size=4)
    .filter(lambda q: np.linalg.norm(q) > 0.1)
    .map(lambda q: np.asarray(q) / np.linalg.norm(q))
)


@settings(max_examples=50, derandomize=True, deadline=None)
@given(q=unit_quaternions, r=unit_quaternions, v=st.lists(st.floats(-5, 5), min_size=3, max_size=3))
def test_quaternion_rotation_matches_matrix_and_composes(q, r, v):
    v = np.asarray(v)
    assert np.allclose(rotate_vectors(q, v), matrix(q) @ v, atol=1e-9)
    assert np.allclose(
        rotate_vectors(quaternion_multiply(q, r), v), matrix(q) @ matrix(r) @ v, atol=1e-9
    )


def test_axis_angle_quarter_turn_about_z():
    q = quaternion_from_axis_angle(np.array([0.0, 0.0, 1.0]), np.pi / 2)
    assert np.allclose(rotate_vectors(q, np.array([1.0, 0.0, 0.0])), [0.0, 1.0, 0.0])


def test_segment_ends_are_origin_plus_rotated_distal_offset():
    scene = synthetic_scene(2, 0.7)
    colours = user_colours(scene)
    instances = segment_instances(scene, colours)
    assert instances.users == ("user00", "user01")
    assert instances.counts == (19, 19)
    assert instances.data.shape == (38, INSTANCE_FLOATS)
    avatar = scene.avatars["user01"]
    skeleton = scene.skeletons["user01"]
    k = 7
    expected = (
        avatar.segment_positions[k]
        + matrix(avatar.segment_orientations[k]) @ skeleton.distal_offsets[k]
    )
    row = instances.data[19 + k]
    assert np.allclose(row[:3], avatar.segment_positions[k], atol=1e-6)
    assert np.allclose(row[3:6], expected, atol=1e-5)
    assert row[6] == pytest.approx(skeleton.radii[k])
    assert np.allclose(row[7:10], colours["user01"])


def test_mismatched_or_skeletonless_avatars_are_skipped_and_nan_segments_dropped():
    scene = synthetic_scene(3, 0.2)
    broken = replace(scene.avatars["user01"], segment_positions=np.zeros((5, 3)))
    nan_positions = scene.avatars["user02"].segment_positions.copy()
    nan_positions[3] = np.nan
    holed = replace(scene.avatars["user02"], segment_positions=nan_positions)
    skeletons = dict(scene.skeletons)
    del skeletons["user00"]
    odd = replace(
        scene, avatars={**scene.avatars, "user01": broken, "user02": holed}, skeletons=skeletons
    )
    instances = segment_instances(odd, user_colours(odd))
    assert instances.skipped == ("user00", "user01")
    assert instances.users == ("user02",)
    assert instances.counts == (18,)
    assert np.isfinite(instances.data).all()


def test_skeleton_cache_follows_a_skeleton_change():
    scene = synthetic_scene(1, 0.0)
    cache: dict = {}
    colours = user_colours(scene)
    first = segment_instances(scene, colours, cache)
    taller = stick_figure_skeleton(2.2, colour=scene.skeletons["user00"].colour)
    changed = replace(scene, skeletons={"user00": taller})
    second = segment_instances(changed, colours, cache)
    assert second.data[:, 6].max() > first.data[:, 6].max()
    assert cache["user00"].skeleton is taller
    segment_instances(replace(scene, avatars={}, skeletons={}), {}, cache)
    assert cache == {}


def test_empty_scene_gives_no_instances():
    instances = segment_instances(SceneState(0.0, 0, {}, {}), {})
    assert instances.data.shape == (0, INSTANCE_FLOATS)
    assert scene_points(SceneState(0.0, 0, {}, {})) is None


def test_user_colours_are_distinct_and_keep_skeleton_colours_when_free():
    scene = synthetic_scene(40, 0.0)
    same = {
        user: replace(skeleton, colour=(0.5, 0.5, 0.5))
        for user, skeleton in scene.skeletons.items()
    }
    for candidate in (scene, replace(scene, skeletons=same)):
        colours = user_colours(candidate)
        values = np.array(list(colours.values()))
        gaps = np.abs(values[:, None] - values[None]).max(axis=2) + np.eye(len(values))
        assert gaps.min() > 0.08
    colours = user_colours(synthetic_scene(3, 0.0))
    assert colours["user01"] == PALETTE[1]
    assert user_colours(synthetic_scene(3, 5.0)) == colours  # stable


def closed_and_outward(mesh):
    local = mesh.vertices[:, :3].astype(float)
    local[:, 2] += 2.0 * mesh.vertices[:, 3]  # stretch: end point 2 radii up the axis
    triangles = local[mesh.indices]
    normals = np.cross(triangles[:, 1] - triangles[:, 0], triangles[:, 2] - triangles[:, 0])
    centres = triangles.mean(axis=1)
    axis_point = np.column_stack(
        (np.zeros(len(centres)), np.zeros(len(centres)), np.clip(centres[:, 2], 0, 2))
    )
    outward = np.einsum("ij,ij->i", normals, centres - axis_point)
    volume = (
        np.einsum("ij,ij->i", triangles[:, 0], np.cross(triangles[:, 1], triangles[:, 2])).sum() / 6
    )
    edges = np.sort(
        np.concatenate([mesh.indices[:, [0, 1]], mesh.indices[:, [1, 2]], mesh.indices[:, [2, 0]]]),
        axis=1,
    )
    return (outward > -1e-9).all(), volume, edges


def test_capsule_is_closed_and_wound_outward():
    mesh = capsule_mesh(6, 1)
    ok, volume, edges = closed_and_outward(mesh)
    assert ok and volume > 0
    _, counts = np.unique(edges, axis=0, return_counts=True)
    assert (counts == 2).all()  # every edge shared by two triangles: closed surface
    assert len(capsule_mesh(8, 2).indices) == 8 * 2 + 8 * 2 * 3


def test_box_is_wound_outward():
    ok, volume, _ = closed_and_outward(box_mesh())
    assert ok and volume == pytest.approx(2 * 2 * 4)


@pytest.mark.parametrize(
    ("arguments", "message"),
    [((2, 1), r"^sides: expected >= 3, got 2$"), ((6, 0), r"^rings: expected >= 1, got 0$")],
)
def test_capsule_validates(arguments, message):
    with pytest.raises(ValueError, match=message):
        capsule_mesh(*arguments)


def test_scene_points_follow_one_user_or_all():
    scene = synthetic_scene(3, 0.0)
    assert scene_points(scene).shape == (114, 3)
    own = scene_points(scene, "user02")
    avatar, skeleton = scene.avatars["user02"], scene.skeletons["user02"]
    assert np.allclose(own[:19], avatar.segment_positions)
    ends = avatar.segment_positions + np.einsum(
        "kij,kj->ki",
        np.array([matrix(q) for q in avatar.segment_orientations]),
        skeleton.distal_offsets,
    )
    assert np.allclose(own[19:], ends)
    assert scene_points(scene, "nobody").shape == (114, 3)


def test_side_axes_are_unit_segment_frame_axes_across_the_segment():
    scene = synthetic_scene(2, 0.3)
    instances = segment_instances(scene, user_colours(scene))
    data = instances.data.astype(float)
    axis = data[:, 3:6] - data[:, 0:3]
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    side = data[:, 10:13]
    assert np.allclose(np.linalg.norm(side, axis=1), 1.0, atol=1e-5)
    assert np.abs(np.einsum("ij,ij->i", axis, side)).max() < 1e-5  # every offset has a zero axis
    avatar = scene.avatars["user00"]
    thigh = 11  # distal along -z of its frame: the side is the frame's x axis
    assert np.allclose(side[thigh], matrix(avatar.segment_orientations[thigh])[:, 0], atol=1e-5)


def test_rows_carry_their_segment_and_its_unit_orientation_past_dropped_rows():
    scene = synthetic_scene(2, 0.3)
    avatar = scene.avatars["user00"]
    positions = avatar.segment_positions.copy()
    positions[3] = np.nan  # user00's neck is dropped
    orientations = 2.0 * avatar.segment_orientations  # not unit: rows are normalized
    broken = replace(avatar, segment_positions=positions, segment_orientations=orientations)
    scene = replace(scene, avatars={**scene.avatars, "user00": broken})
    instances = segment_instances(scene, user_colours(scene))
    assert instances.counts == (18, 19)
    assert instances.segments.tolist() == [k for k in range(19) if k != 3] + list(range(19))
    assert np.allclose(instances.orientations[:3], avatar.segment_orientations[:3])
    assert np.allclose(instances.orientations[3], avatar.segment_orientations[4])
    assert np.allclose(instances.orientations[18:], scene.avatars["user01"].segment_orientations)
