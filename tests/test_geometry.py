import colorsys
import zlib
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


def plain_generated_colour(index):
    """The generated hue number ``index`` of the plain rules."""
    hue = (0.13 + 0.618033988749895 * index) % 1.0
    return colorsys.hsv_to_rgb(hue, 0.65 + 0.25 * (index % 2), 0.85)


def reference_user_colours(scene):
    """``user_colours`` as it was before it was made fast: the rules, written plainly.

    Cubic in the users (every candidate scans every colour taken); the fast one
    must give exactly these colours. A crowd (no generated hue free) takes the
    generated hue farthest from every colour taken.
    """
    taken = []
    colours = {}

    def free(candidate):
        return all(
            max(abs(a - b) for a, b in zip(candidate, other, strict=True)) > 0.08 for other in taken
        )

    for user in sorted(scene.avatars):
        skeleton = scene.skeletons.get(user)
        chosen = None
        if skeleton is not None:
            own = (float(skeleton.colour[0]), float(skeleton.colour[1]), float(skeleton.colour[2]))
            if free(own):
                chosen = own
        if chosen is None:
            start = zlib.crc32(user.encode("utf-8")) % len(PALETTE)
            for k in range(len(PALETTE)):
                if free(PALETTE[(start + k) % len(PALETTE)]):
                    chosen = PALETTE[(start + k) % len(PALETTE)]
                    break
        hues = [plain_generated_colour(index) for index in range(4 * len(scene.avatars) + 2)]
        if chosen is None:
            chosen = next((hue for hue in hues if free(hue)), None)
        if chosen is None:

            def nearest(candidate):
                return min(
                    max(abs(a - b) for a, b in zip(candidate, other, strict=True))
                    for other in taken
                )

            chosen = max(hues, key=nearest)  # the first of the farthest
        taken.append(chosen)
        colours[user] = chosen
    return colours


NAME_LETTERS = "abcdefgxyz0123456789_-.éüß山"
CLASHING = {
    "uniform": 1,
    "same": 1,
    "near": 1,
    "threshold": 1,
    "palette": 1,
    "generated": 1,
    "grid": 1,
}
"""Kinds of skeleton colour and their weights in a crowded colour space (searches give up)."""
HUES = {"generated": 3, "same": 2, "palette": 1}
"""The same with the generated hues taken first: the hue search gives up for many users."""
SPREAD = {"spaced": 18, "same": 0.5, "near": 0.5, "threshold": 0.5, "palette": 0.5}
"""The same in a spread-out one: most users keep their colours, a few search (the plain rules
are cubic in the users that search, so only these scenes have hundreds of users)."""


def random_name(rng):
    return "".join(rng.choice(list(NAME_LETTERS), size=int(rng.integers(1, 9))))


def random_colour(rng, kind, earlier, users, spaced):
    """A skeleton colour of a kind: often the same as, or close to, a colour that is taken."""
    if kind in ("same", "near", "threshold") and not earlier:
        kind = "uniform"
    if kind == "uniform":
        colour = rng.uniform(0.0, 1.0, 3)
    elif kind == "spaced":  # grid points 0.09 apart, each used once: never clash
        colour = np.array(spaced.pop()) * 0.09
    elif kind == "same":
        colour = np.array(earlier[rng.integers(len(earlier))])
    elif kind == "near":
        colour = np.array(earlier[rng.integers(len(earlier))]) + rng.uniform(-0.1, 0.1, 3)
    elif kind == "threshold":  # one channel off by the separation, give or take a rounding
        colour = np.array(earlier[rng.integers(len(earlier))])
        colour[rng.integers(3)] += rng.choice([-1.0, 1.0]) * rng.choice(
            [0.08, 0.08 + 1e-12, 0.0799]
        )
    elif kind == "palette":
        colour = np.array(PALETTE[rng.integers(len(PALETTE))]) + rng.choice([0.0, 0.05, 0.081])
    elif kind == "generated":  # the hues the search tries: blocks it, up to giving up
        colour = np.array(plain_generated_colour(int(rng.integers(4 * users + 2))))
    else:  # on a grid of 0.04: differences of 0.08 that round either way
        colour = rng.integers(0, 26, 3) * 0.04
    return tuple(float(channel) for channel in np.clip(colour, 0.0, 1.0))


def random_scene(seed, sizes, kinds):
    """A scene of ``sizes`` (low, high) users with random names and skeleton colours.

    Only the users and the skeleton colours matter to ``user_colours``: every
    avatar is one synthetic figure's, every skeleton one figure's recoloured.
    One user in ten has no skeleton.
    """
    rng = np.random.default_rng(seed)
    template = synthetic_scene(1, 0.0)
    avatar, skeleton = template.avatars["user00"], template.skeletons["user00"]
    size = int(rng.integers(*sizes))
    names = set()
    while len(names) < size:
        names.add(random_name(rng))
    grid = np.stack(np.meshgrid(*[np.arange(12)] * 3), axis=-1).reshape(-1, 3)
    spaced = [tuple(point) for point in rng.permutation(grid)]
    weights = np.array(list(kinds.values()), dtype=float)
    earlier = []
    skeletons = {}
    ordered = sorted(names)  # a set's order changes with the string hash seed
    for name in (ordered[index] for index in rng.permutation(len(ordered))):
        if rng.uniform() < 0.1:
            continue
        kind = rng.choice(list(kinds), p=weights / weights.sum())
        earlier.append(random_colour(rng, kind, earlier, len(names), spaced))
        skeletons[name] = replace(skeleton, colour=earlier[-1])
    return SceneState(0.0, seed, dict.fromkeys(names, avatar), skeletons)


@pytest.mark.parametrize(
    ("seed", "sizes", "kinds"),
    [(seed, (0, 121), CLASHING) for seed in range(32)]
    + [(seed, (40, 121), HUES) for seed in range(40, 48)]
    + [(seed, (200, 301), SPREAD) for seed in range(48, 51)]
    + [(51, (300, 301), SPREAD)],
)
def test_user_colours_are_the_plain_rules_colours(seed, sizes, kinds):
    scene = random_scene(seed, sizes, kinds)
    assert user_colours(scene) == reference_user_colours(scene)


def test_one_skeleton_colour_for_all_gives_a_crowd_distinct_colours():
    # 78 colours farther apart than the separation, as reference_user_colours
    # gives (checked once: it takes seconds at 256 users); then, no hue free,
    # each user takes the hue farthest from every colour given: none shared.
    scene = synthetic_scene(256, 0.0)
    grey = {
        user: replace(skeleton, colour=(0.5, 0.5, 0.5))
        for user, skeleton in scene.skeletons.items()
    }
    colours = user_colours(replace(scene, skeletons=grey))
    users = sorted(colours)
    assert colours[users[0]] == (0.5, 0.5, 0.5)
    assert {colours[user] for user in users[1:13]} == set(PALETTE)
    spread = np.array([colours[user] for user in users[:78]])
    gaps = np.abs(spread[:, None] - spread[None]).max(axis=2) + np.eye(len(spread))
    assert gaps.min() > 0.08
    everyone = np.array([colours[user] for user in users])
    gaps = np.abs(everyone[:, None] - everyone[None]).max(axis=2) + np.eye(len(everyone))
    assert gaps.min() > 0.0  # 256 distinct colours
    assert len(set(colours.values())) == 256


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
