from dataclasses import replace

import numpy as np
import pytest

from footfall.client.body.kinematics import forward_kinematics
from footfall.client.body.rotations import quaternion_from_matrix
from footfall.client.body.skeleton import build_model, to_skeleton
from footfall.state import AvatarState, FootState, SceneState, Skeleton, StepPlanState
from footfall.viewer.body_mesh import (
    AXIS_X,
    AXIS_Z,
    DETAIL_LEVELS,
    END,
    MESH_KINDS,
    ORIENTATION,
    ORIGIN,
    SCALE_END,
    SCALE_START,
    shaped_vertices,
    unit_meshes,
)
from footfall.viewer.body_parts import (
    FOOT,
    HEEL_BEHIND_ANKLE,
    LIMB,
    LIMBS,
    MATERIALS,
    ROUND,
    TOES,
    BodyCache,
    BodyDraw,
    body_instances,
    body_parts,
    part_colours,
    segment_kind,
)
from footfall.viewer.geometry import capsule_mesh, rotate_vectors, segment_instances
from footfall.viewer.synthetic import stick_figure_skeleton, synthetic_scene

MODEL = build_model(1.75, 70.0)
SKELETON = to_skeleton(MODEL, (0.2, 0.45, 0.9))
INDEX = {name: k for k, name in enumerate(SKELETON.segment_names)}
MESHES = unit_meshes()


def standing_scene(yaw_rad=0.0, user="ada"):
    """Footfall's body in its rest pose (arms out, feet flat), balls of the feet at z = 0."""
    q = np.zeros(MODEL.n_dofs)
    q[MODEL.dof_index("pelvis_yaw")] = yaw_rad
    state = forward_kinematics(MODEL, q)
    ball = state.positions[INDEX["left_toes"]]
    q[0:3] = -ball[2] * np.array([0.0, 0.0, 1.0])
    state = forward_kinematics(MODEL, q)
    orientations = np.array([quaternion_from_matrix(rotation) for rotation in state.rotations])
    foot = FootState(np.zeros(3), yaw_rad, True)
    avatar = AvatarState(
        user, "session", 0, 0.0, 0.0, "cps", state.positions[0], orientations[0], q,
        state.positions, orientations, (foot, foot), np.zeros(3), np.zeros(3), np.zeros(3),
        np.zeros((0, 2)), StepPlanState(),
    )  # fmt: skip
    return SceneState(0.0, 0, {user: avatar}, {user: SKELETON})


def world_parts(scene):
    """Every part's world vertices and normals, by (user, segment name)."""
    colours = {user: skeleton.colour for user, skeleton in scene.skeletons.items()}
    instances = segment_instances(scene, colours)
    drawn = body_instances(scene, instances, colours)
    out = {}
    for kind, (shapes, motions) in rows_by_mesh(drawn).items():
        out[kind] = shaped_vertices(MESHES[kind], shapes[:, :18], motions)
    return out


def rows_by_mesh(drawn):
    """The shape and motion rows of every part drawn with each mesh, in row order."""
    meshes = np.concatenate([np.tile(draw.meshes, draw.bodies) for draw in drawn.draws])
    return {kind: (drawn.shapes[meshes == kind], drawn.motions[meshes == kind])
            for kind in range(len(MESH_KINDS))}  # fmt: skip


@pytest.mark.parametrize("yaw_rad", [0.0, 0.7])
def test_footfalls_body_stands_flat_on_its_soles_and_nothing_goes_below(yaw_rad):
    parts = world_parts(standing_scene(yaw_rad))
    for kind in (FOOT, TOES):
        positions, normals = parts[kind]
        assert len(positions) == 2  # left and right
        assert np.abs(positions[:, :, 2].min(axis=1)).max() < 1e-9
        sole = np.abs(positions[:, :, 2]) < 1e-9
        assert (sole.sum(axis=1) >= 4).all()  # a flat sole, not a point
        facing_down = sole & (normals[:, :, 2] < -0.5)
        assert np.allclose(normals[facing_down][:, 2], -1.0, atol=0.05)
    for kind in (LIMB, ROUND):
        assert parts[kind][0][:, :, 2].min() > 0.01  # shanks and thighs end above the shoes


def own_part(parts, segment):
    """The index of a segment's own part (the first on it; the head also has hair)."""
    return int(np.flatnonzero(parts.segments == segment)[0])


def segment_frame(name):
    """(parts, index of the segment's part, its vertices and normals in the segment frame)."""
    parts = body_parts(SKELETON)
    k = own_part(parts, INDEX[name])
    positions, normals = shaped_vertices(MESHES[parts.meshes[k]], parts.shapes[k])
    return parts, k, positions[0], normals[0]


@pytest.mark.parametrize("name", ["left_upper_arm", "right_forearm", "left_thigh", "right_shank"])
def test_limbs_span_their_segment_with_joint_spheres_at_both_ends(name):
    parts, k, positions, _ = segment_frame(name)
    offset, radius = SKELETON.distal_offsets[INDEX[name]], SKELETON.radii[INDEX[name]]
    length = np.linalg.norm(offset)
    along = positions @ (offset / length)
    start, end = parts.shapes[k, SCALE_START][0], parts.shapes[k, SCALE_END][0]
    assert along.min() == pytest.approx(-start) and along.max() == pytest.approx(length + end)
    assert parts.meshes[k] == LIMB
    nominal = np.array(LIMBS[segment_kind(name)]) * radius
    assert np.abs(np.array([start, end]) - nominal).max() < 0.2 * radius  # only joints averaged


CHAINED = [
    ("left_thigh", "left_shank"),
    ("right_upper_arm", "right_forearm"),
    ("left_clavicle", "left_upper_arm"),
    ("pelvis", "abdomen"),
    ("abdomen", "thorax"),
]


@pytest.mark.parametrize(("parent", "child"), CHAINED)
def test_chained_segments_share_their_joint_cross_section(parent, child):
    parts = body_parts(SKELETON)
    end = parts.shapes[own_part(parts, INDEX[parent]), SCALE_END]
    assert np.allclose(end[:2], parts.shapes[own_part(parts, INDEX[child]), SCALE_START][:2])


@pytest.mark.parametrize(("name", "axis"), [("head", 2), ("thorax", 2), ("left_hand", 1),
                                            ("right_hand", 1), ("left_toes", 0)])  # fmt: skip
def test_end_parts_reach_exactly_the_segment_end(name, axis):
    _, _, positions, _ = segment_frame(name)
    distal = SKELETON.distal_offsets[INDEX[name]][axis]
    reach = positions[:, axis].max() if distal > 0 else positions[:, axis].min()
    assert reach == pytest.approx(distal)


def test_the_foot_runs_from_the_heel_behind_the_ankle_to_the_ball_at_the_sole():
    parts, _, positions, normals = segment_frame("left_foot")
    reach, _, ball_z = SKELETON.distal_offsets[INDEX["left_foot"]]
    assert positions[:, 2].min() == pytest.approx(ball_z)  # the sole at the ball's height
    assert positions[:, 0].min() == pytest.approx(-HEEL_BEHIND_ANKLE * reach)
    assert positions[:, 0].max() > reach  # its nose runs on under the toes
    assert positions[:, 2].max() > 0.0  # up over the ankle joint
    toes = own_part(parts, INDEX["left_toes"])
    toe_positions = shaped_vertices(MESHES[TOES], parts.shapes[toes])[0][0]
    ball_height = positions[np.isclose(positions[:, 0], reach), 2].max() - ball_z
    assert toe_positions[np.isclose(toe_positions[:, 0], 0.0), 2].max() == pytest.approx(
        ball_height, rel=0.1
    )  # the toes start as high as the foot ends


@pytest.mark.parametrize("name", ["pelvis", "abdomen", "thorax"])
def test_torso_parts_are_wider_than_deep_with_about_the_segment_area(name):
    parts, k, positions, _ = segment_frame(name)
    radius = SKELETON.radii[INDEX[name]]
    for scale in (parts.shapes[k, SCALE_START], parts.shapes[k, SCALE_END]):
        depth, width = scale[0], scale[1]
        assert width > 1.3 * depth
        assert 0.85 < depth * width / radius**2 < 1.15
    assert np.allclose(parts.shapes[k, AXIS_X], [1.0, 0.0, 0.0])  # depth along x: forward
    assert parts.meshes[k] == ROUND


def test_unknown_segments_are_round_capsules_of_their_radius():
    skeleton = Skeleton(("root", "tail"), (-1, 0), np.array([[0.0, 0.0, 0.2], [0.3, 0.0, 0.0]]),
                        np.array([0.05, 0.02]), np.array([0.2, 0.3]), np.ones(2), (), 1.0, 1.0,
                        (1.0, 0.0, 0.0))  # fmt: skip
    parts = body_parts(skeleton)
    assert [segment_kind(name) for name in skeleton.segment_names] == ["other", "other"]
    assert parts.meshes.tolist() == [LIMB, LIMB] and parts.materials == ("shirt", "shirt")
    assert np.allclose(parts.shapes[1, SCALE_START], 0.02)
    assert np.allclose(parts.shapes[1, END], [0.3, 0.0, 0.0])
    assert np.allclose(parts.shapes[1, AXIS_Z], [1.0, 0.0, 0.0])
    assert np.allclose(parts.shapes[1, AXIS_X], [0.0, 0.0, 1.0])  # x is along it: z across


def test_segment_kinds_drop_the_side_and_know_the_synthetic_chest():
    assert segment_kind("left_thigh") == "thigh" and segment_kind("right_toes") == "toes"
    assert segment_kind("chest") == "thorax" and segment_kind("left_wing") == "other"


def test_mismatched_skeleton_arrays_are_refused():
    broken = replace(SKELETON, radii=SKELETON.radii[:-1])
    with pytest.raises(
        ValueError,
        match=r"^skeleton: expected 21 parents, \(21, 3\) distal_offsets and \(21,\) radii, got "
        r"21, \(21, 3\) and \(20,\)$",
    ):
        body_parts(broken)


def test_colours_follow_the_materials():
    parts = body_parts(SKELETON)
    rgb = (0.2, 0.45, 0.9)
    colours = part_colours(parts, rgb)
    for k, material in enumerate(parts.materials):
        target, weight = MATERIALS[material]
        assert np.allclose(colours[k], (1 - weight) * np.array(rgb) + weight * np.array(target))
    by_name = {name: parts.materials[own_part(parts, k)] for name, k in INDEX.items()}
    head = INDEX["head"]
    assert [parts.materials[k] for k in np.flatnonzero(parts.segments == head)] == ["skin", "hair"]
    assert by_name["thorax"] == "shirt" and by_name["left_forearm"] == "shirt"
    assert by_name["head"] == "skin" and by_name["right_hand"] == "skin"
    assert by_name["pelvis"] == "trousers" and by_name["left_shank"] == "trousers"
    assert by_name["left_foot"] == "shoes" and by_name["right_toes"] == "shoes"


def synthetic(count=2, time_s=0.4):
    scene = synthetic_scene(count, time_s)
    colours = {user: skeleton.colour for user, skeleton in scene.skeletons.items()}
    return scene, colours


def test_instances_are_the_parts_with_the_motions_of_their_segments():
    scene, colours = synthetic()
    instances = segment_instances(scene, colours)
    by_mesh = rows_by_mesh(body_instances(scene, instances, colours))
    shapes, motions = ({kind: rows[k] for kind, rows in by_mesh.items()} for k in (0, 1))
    assert [len(shapes[kind]) for kind in range(len(MESH_KINDS))] == [22, 6, 4, 4, 4]  # head, hair
    assert [len(motions[kind]) for kind in motions] == [len(shapes[kind]) for kind in shapes]
    user = "user01"
    avatar, parts = scene.avatars[user], body_parts(scene.skeletons[user])
    thigh = 11
    limbs = parts.segments[parts.meshes == LIMB].tolist()
    mine = len(limbs) + limbs.index(thigh)  # user01's rows come after user00's
    assert np.allclose(shapes[LIMB][mine, :18], parts.shapes[own_part(parts, thigh)])
    assert np.allclose(
        shapes[LIMB][mine, 18:21], part_colours(parts, colours[user])[own_part(parts, thigh)]
    )
    origin, rotation = avatar.segment_positions[thigh], avatar.segment_orientations[thigh]
    assert np.allclose(motions[LIMB][mine, ORIGIN], origin, atol=1e-6)
    assert np.allclose(motions[LIMB][mine, ORIENTATION], rotation, atol=1e-6)
    world, _ = shaped_vertices(MESHES[LIMB], shapes[LIMB][mine, :18], motions[LIMB][mine])
    local, _ = shaped_vertices(MESHES[LIMB], shapes[LIMB][mine, :18])
    assert np.allclose(world[0], origin + rotate_vectors(rotation[None], local[0]), atol=1e-5)


def test_the_draw_order_is_kept_while_avatars_segments_and_levels_stay():
    scene, colours = synthetic(3)
    cache = BodyCache()
    levels = np.array([1, 0, 1])
    first = body_instances(scene, segment_instances(scene, colours), colours, cache, levels)
    meshes = tuple(body_parts(scene.skeletons["user00"]).meshes.tolist())
    assert first.draws == (BodyDraw(0, meshes, 0, 1), BodyDraw(1, meshes, 20, 2))  # by level
    assert first.parts == len(first.shapes) == 60
    user01 = body_parts(scene.skeletons["user01"]).shapes
    assert np.allclose(first.shapes[0:20, :18], user01)  # the level 0 avatar first
    later = synthetic_scene(3, 0.9)  # the same skeletons' avatars, moved on
    instances = segment_instances(later, colours)
    again = body_instances(later, instances, colours, cache, levels)
    assert again.shapes is first.shapes and again.draws is first.draws
    assert not np.allclose(first.motions, again.motions)
    moved = body_instances(later, instances, colours, cache, np.array([1, 1, 0]))
    assert moved.shapes is not again.shapes
    assert moved.draws == (BodyDraw(0, meshes, 0, 1), BodyDraw(1, meshes, 20, 2))
    user02 = body_parts(later.skeletons["user02"]).shapes
    assert np.allclose(moved.shapes[0:20, :18], user02)


def test_avatars_of_other_parts_get_a_draw_of_their_own():
    scene, colours = synthetic(3)
    footfall = standing_scene(user="ada")
    mixed = SceneState(0.0, 0, {**scene.avatars, **footfall.avatars},
                       {**scene.skeletons, **footfall.skeletons})  # fmt: skip
    colours = {**colours, "ada": (0.2, 0.45, 0.9)}
    drawn = body_instances(mixed, segment_instances(mixed, colours), colours)
    synthetic_meshes = tuple(body_parts(scene.skeletons["user00"]).meshes.tolist())
    footfall_meshes = tuple(body_parts(SKELETON).meshes.tolist())
    assert [(draw.meshes, draw.first, draw.bodies) for draw in drawn.draws] == [
        (footfall_meshes, 0, 1), (synthetic_meshes, len(footfall_meshes), 3)]  # fmt: skip


def test_levels_split_the_avatars_and_broken_segments_lose_their_part():
    scene, colours = synthetic(3)
    avatar = scene.avatars["user01"]
    positions = avatar.segment_positions.copy()
    positions[4] = np.nan  # user01's head
    broken = replace(
        scene, avatars={**scene.avatars, "user01": replace(avatar, segment_positions=positions)}
    )
    instances = segment_instances(broken, colours)
    drawn = body_instances(broken, instances, colours, None, np.array([0, 2, 0]))
    meshes = tuple(body_parts(scene.skeletons["user01"]).meshes.tolist())
    assert drawn.draws == (BodyDraw(0, meshes, 0, 2), BodyDraw(2, meshes, 40, 1))
    assert drawn.parts == 58 and len(drawn.shapes) == 60
    empty = ~drawn.shapes.any(axis=1)
    assert np.flatnonzero(empty).tolist() == [44, 45]  # user01's head and hair: no area
    assert np.isfinite(drawn.shapes).all() and np.isfinite(drawn.motions).all()
    with pytest.raises(ValueError, match=r"^levels: expected \(3,\), got \(2,\)$"):
        body_instances(broken, instances, colours, None, np.array([0, 1]))


def test_the_cache_keeps_parts_until_a_skeleton_or_colour_changes():
    scene, colours = synthetic()
    cache = BodyCache()
    instances = segment_instances(scene, colours)
    body_instances(scene, instances, colours, cache)
    first = dict(cache.bodies)
    layout = cache.layout([first["user00"], first["user01"]])
    body_instances(scene, instances, colours, cache)
    assert cache.bodies == first and cache.layout(list(first.values())) is layout
    taller = stick_figure_skeleton(1.95, colour=colours["user00"])
    grown = replace(scene, skeletons={**scene.skeletons, "user00": taller})
    body_instances(grown, segment_instances(grown, colours), colours, cache)
    assert cache.bodies["user00"] is not first["user00"]
    assert cache.bodies["user01"] is first["user01"]
    recoloured = {**colours, "user01": (0.1, 0.9, 0.1)}
    body_instances(grown, segment_instances(grown, recoloured), recoloured, cache)
    assert cache.bodies["user01"] is not first["user01"]
    alone = SceneState(0.0, 0, {"user00": grown.avatars["user00"]}, {"user00": taller})
    body_instances(alone, segment_instances(alone, colours), colours, cache)
    assert list(cache.bodies) == ["user00"]


def test_each_level_draws_the_figure_in_so_many_triangles():
    parts = body_parts(stick_figure_skeleton(1.75))
    per_mesh = np.bincount(parts.meshes, minlength=len(MESH_KINDS))
    assert per_mesh.tolist() == [11, 3, 2, 2, 2]  # limbs, torso, head and hair, feet, toes
    triangles = [
        int(per_mesh @ [len(mesh.indices) for mesh in unit_meshes(level.detail)])
        for level in DETAIL_LEVELS
    ]
    assert triangles == [416, 540, 776, 1488, 5568]
    boxes = len(capsule_mesh(6, 1).indices) * len(stick_figure_skeleton(1.75).segment_names)
    assert triangles[0] < boxes == 456  # the debug view's capsules (RendererConfig's defaults)


def test_the_skeleton_cache_of_the_segments_vouches_for_unchanged_arrays():
    scene, colours = synthetic()
    cache, skeletons = BodyCache(), {}
    body_instances(scene, segment_instances(scene, colours, skeletons), colours, cache,
                   skeletons=skeletons)  # fmt: skip
    first = dict(cache.bodies)
    again = synthetic_scene(2, 0.4)  # equal skeletons, new objects
    assert again.skeletons["user00"] is not scene.skeletons["user00"]
    body_instances(again, segment_instances(again, colours, skeletons), colours, cache,
                   skeletons=skeletons)  # fmt: skip
    assert cache.bodies == first
    skeleton = again.skeletons["user00"]
    names = ("root", *skeleton.segment_names[1:])  # the pelvis renamed: other parts
    other = replace(skeleton, segment_names=names)
    renamed = replace(again, skeletons={**again.skeletons, "user00": other})
    body_instances(renamed, segment_instances(renamed, colours, skeletons), colours, cache,
                   skeletons=skeletons)  # fmt: skip
    assert cache.bodies["user00"] is not first["user00"]
    assert cache.bodies["user01"] is first["user01"]
    assert cache.bodies["user00"].parts.meshes[0] == LIMB  # "root" is a round limb
