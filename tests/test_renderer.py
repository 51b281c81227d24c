"""Offscreen renders of known scenes on a real EGL context, checked by pixels."""

import colorsys
from dataclasses import replace

import numpy as np
import pytest

from footfall.state import SceneState, Skeleton
from footfall.viewer.body_mesh import DETAIL_LEVELS
from footfall.viewer.camera import Camera, framing, project_to_pixels
from footfall.viewer.geometry import rotate_vectors, scene_points, segment_instances
from footfall.viewer.headless import OffscreenTarget, standalone_context
from footfall.viewer.overlays import OverlayToggles, ViewerStatus, label_anchors
from footfall.viewer.renderer import Renderer, RendererConfig, separate_labels
from footfall.viewer.synthetic import stick_figure_skeleton, synthetic_scene, walking_avatars

WIDTH, HEIGHT = 320, 180
ASPECT = WIDTH / HEIGHT
BARE = OverlayToggles(
    grid=False,
    support_polygon=False,
    footprints=False,
    plan=False,
    zmp=False,
    com=False,
    names=False,
    hud=False,
)
COLOURS = {"red": (0.9, 0.15, 0.15), "blue": (0.15, 0.3, 0.9), "magenta": (0.8, 0.2, 0.8)}


@pytest.fixture(scope="module")
def ctx():
    context = standalone_context()
    yield context
    context.release()


@pytest.fixture
def target(ctx):
    offscreen = OffscreenTarget(ctx, WIDTH, HEIGHT)
    yield offscreen
    offscreen.release()
    assert ctx.error == "GL_NO_ERROR"


def scene_of(users, centres, time_s=0.0, skeletons=None):
    skeletons = skeletons or [stick_figure_skeleton(1.75, colour=COLOURS[user]) for user in users]
    states = walking_avatars(
        list(users), skeletons, np.asarray(centres, float), time_s, circle_radius_m=0.0
    )
    return SceneState(
        server_time_s=time_s,
        sequence=0,
        avatars={state.user: state for state in states},
        skeletons=dict(zip(users, skeletons, strict=True)),
    )


def camera_for(scene):
    return framing(Camera(), scene_points(scene), ASPECT)


def pixels_of(camera, points):
    pixels, in_front = project_to_pixels(
        camera.view_projection(ASPECT), np.atleast_2d(points), WIDTH, HEIGHT
    )
    assert in_front.all()
    return pixels


def hue_mask(image, rgb, tolerance=0.03):
    pixels = image.reshape(-1, 3).astype(float) / 255.0
    high, low = pixels.max(axis=1), pixels.min(axis=1)
    saturation = np.where(high > 0, (high - low) / np.maximum(high, 1e-9), 0.0)
    hues = np.array([colorsys.rgb_to_hsv(*p)[0] for p in pixels])
    hue = colorsys.rgb_to_hsv(*rgb)[0]
    near = np.abs((hues - hue + 0.5) % 1.0 - 0.5) < tolerance
    return (near & (saturation > 0.5) & (high > 0.2)).reshape(image.shape[:2])


def window(mask_or_image, pixel, radius):
    x, y = int(round(pixel[0])), int(round(pixel[1]))
    return mask_or_image[max(0, y - radius) : y + radius + 1, max(0, x - radius) : x + radius + 1]


def test_each_avatar_colour_appears_near_its_projected_position(ctx, target):
    users = ("red", "blue", "magenta")
    scene = scene_of(users, [(-2.0, 0.0), (0.0, 0.0), (2.0, 0.0)])
    camera = camera_for(scene)
    renderer = Renderer(ctx)
    report = renderer.render(target.framebuffer, scene, camera, toggles=BARE)
    image = target.read()
    assert report.avatars == 3 and report.segments == 57
    assert report.colours == COLOURS
    chest = {user: pixels_of(camera, scene.avatars[user].segment_positions[2])[0] for user in users}
    for user in users:
        mask = hue_mask(image, COLOURS[user])
        assert window(mask, chest[user], 8).sum() >= 10, user
        for other in users:
            if other != user:
                assert window(mask, chest[other], 8).sum() == 0, (user, other)
    renderer.release()


def polygon_scene():
    scene = scene_of(("red", "blue"), [(-1.5, 0.0), (1.5, 0.0)])
    avatars = {}
    square = np.array([[-0.3, -0.3], [0.3, -0.3], [0.3, 0.3], [-0.3, 0.3]])
    for user, x, offset in (("red", -1.5, (0.12, 0.12)), ("blue", 1.5, (0.7, 0.0))):
        centre = np.array([x, -1.0])
        avatars[user] = replace(
            scene.avatars[user],
            support_polygon=centre + square,
            zmp=np.array([*(centre + offset), 0.0]),
        )
    return replace(scene, avatars=avatars)


def test_support_polygon_is_green_with_the_zmp_inside_and_red_outside(ctx, target):
    scene = polygon_scene()
    camera = camera_for(scene)
    renderer = Renderer(ctx)
    toggles = replace(BARE, support_polygon=True, zmp=True)
    report = renderer.render(target.framebuffer, scene, camera, toggles=toggles)
    image = target.read().astype(int)
    assert report.zmp_inside == {"red": True, "blue": False}
    probe = {
        user: pixels_of(camera, [*(scene.avatars[user].support_polygon.mean(axis=0) - 0.12), 0.0])[
            0
        ]
        for user in ("red", "blue")
    }
    inside = np.median(window(image, probe["red"], 1).reshape(-1, 3), axis=0)
    outside = np.median(window(image, probe["blue"], 1).reshape(-1, 3), axis=0)
    assert inside[1] - inside[0] > 25 and inside[1] - inside[2] > 15, inside  # green
    assert outside[0] - outside[1] > 25 and outside[0] - outside[2] > 25, outside  # red
    zmp = pixels_of(camera, scene.avatars["red"].zmp)[0]
    near = window(image, zmp, 2).reshape(-1, 3)
    yellow = (near[:, 0] > 180) & (near[:, 1] > 150) & (near[:, 2] < 100)
    assert yellow.sum() >= 2, near  # the yellow ZMP marker
    renderer.render(target.framebuffer, scene, camera, toggles=BARE)
    plain = target.read().astype(int)
    floor = np.median(window(plain, probe["red"], 1).reshape(-1, 3), axis=0)
    assert np.ptp(floor) < 20, floor  # grey floor where the polygon was
    renderer.release()


def test_empty_scene_renders_sky_and_floor_with_grid(ctx, target):
    renderer = Renderer(ctx)
    camera = Camera(target=(0.0, 0.0, 0.9), distance_m=6.0)
    sky = np.asarray(renderer.config.background) * 255
    for scene in (None, SceneState(0.0, 0, {}, {})):
        report = renderer.render(
            target.framebuffer, scene, camera, toggles=OverlayToggles(hud=False)
        )
        image = target.read().astype(float)
        assert report.segments == 0
        assert np.abs(np.median(image[0], axis=0) - sky).max() < 2  # top row: sky
        floor = image[HEIGHT // 2 + 20 :]
        assert np.abs(floor.mean(axis=(0, 1)) - sky).max() > 15  # bottom: floor, not sky
        with_grid = floor.std()
    renderer.render(target.framebuffer, None, camera, toggles=OverlayToggles(grid=False, hud=False))
    without_grid = target.read().astype(float)[HEIGHT // 2 + 20 :].std()
    assert with_grid > without_grid + 1.0
    renderer.release()


def tiny_skeleton(colour):
    return Skeleton(
        segment_names=("a", "b", "c"),
        parents=(-1, 0, 1),
        distal_offsets=np.array([[0.0, 0.0, 0.5], [0.0, 0.0, 0.5], [0.0, 0.0, 0.4]]),
        radii=np.array([0.08, 0.06, 0.1]),
        lengths=np.array([0.5, 0.5, 0.4]),
        masses=np.array([10.0, 10.0, 5.0]),
        joint_names=(),
        height_m=1.4,
        mass_kg=25.0,
        colour=colour,
    )


def test_viewer_keeps_running_while_avatars_join_leave_and_change_skeleton(ctx, target):
    renderer = Renderer(ctx)
    base = synthetic_scene(5, 0.0)
    one = replace(
        base,
        avatars={"user00": base.avatars["user00"]},
        skeletons={"user00": base.skeletons["user00"]},
    )
    crowd = synthetic_scene(40, 0.5)
    changed_avatar = replace(
        base.avatars["user01"],
        segment_positions=np.array([[0.0, 0.0, 0.1], [0.0, 0.0, 0.6], [0.0, 0.0, 1.1]]),
        segment_orientations=np.tile([1.0, 0.0, 0.0, 0.0], (3, 1)),
    )
    changed = replace(
        base,
        avatars={"user01": changed_avatar, "user02": base.avatars["user02"]},
        skeletons={"user01": tiny_skeleton((0.1, 0.8, 0.9)), "user02": base.skeletons["user02"]},
    )
    status = ViewerStatus(source="test", fps=30.0, connected=True, scene_age_s=0.01)
    expected = [
        (one, 1, 19),
        (base, 5, 95),
        (crowd, 40, 760),
        (changed, 2, 22),
        (SceneState(1.0, 9, {}, {}), 0, 0),
        (base, 5, 95),
    ]
    for scene, avatars, segments in expected:
        camera = framing(
            Camera(),
            np.concatenate(
                [a.segment_positions for a in scene.avatars.values()] or [np.zeros((1, 3))]
            ),
            ASPECT,
        )
        report = renderer.render(target.framebuffer, scene, camera, status=status, now_s=0.0)
        assert (report.avatars, report.segments) == (avatars, segments)
        assert ctx.error == "GL_NO_ERROR"
    image = target.read()
    assert image.shape == (HEIGHT, WIDTH, 3)
    assert renderer.history.steps("user30") == ()  # left with the crowd
    renderer.release()


def test_avatar_that_disagrees_with_its_skeleton_is_skipped(ctx, target):
    scene = synthetic_scene(2, 0.0)
    broken = replace(scene.avatars["user01"], segment_orientations=np.zeros((3, 4)))
    odd = replace(scene, avatars={**scene.avatars, "user01": broken})
    renderer = Renderer(ctx)
    report = renderer.render(target.framebuffer, odd, camera_for(scene))
    assert report.skipped == ("user01",) and report.avatars == 1
    renderer.release()


def test_names_and_hud_are_drawn_and_their_text_cached(ctx, target):
    scene = scene_of(("red",), [(0.0, 0.0)])
    camera = camera_for(scene)
    renderer = Renderer(ctx, RendererConfig(hud_refresh_s=10.0))
    status = ViewerStatus(source="test", fps=12.0)
    renderer.render(target.framebuffer, scene, camera, toggles=BARE)
    bare = target.read().astype(int)
    report = renderer.render(
        target.framebuffer,
        scene,
        camera,
        toggles=replace(BARE, names=True, hud=True),
        status=status,
        now_s=0.0,
    )
    labelled = target.read().astype(int)
    rasterized = renderer.atlas.rasterized
    assert report.text_quads == 1 + 1 + 2  # name, HUD panel, two HUD lines
    instances = segment_instances(scene, report.colours)
    anchor = pixels_of(camera, label_anchors(instances) + [0.0, 0.0, 0.05])[0]
    assert np.abs(window(labelled, anchor, 6) - window(bare, anchor, 6)).sum() > 500  # the name
    assert np.abs(labelled[5:30, 5:120] - bare[5:30, 5:120]).sum() > 5000  # the HUD
    renderer.render(
        target.framebuffer,
        scene,
        camera,
        toggles=replace(BARE, names=True, hud=True),
        status=replace(status, fps=13.0),
        now_s=1.0,
    )
    assert (
        renderer.atlas.rasterized == rasterized
    )  # same strings, HUD not due: nothing re-rasterized
    renderer.render(
        target.framebuffer,
        scene,
        camera,
        toggles=replace(BARE, names=True, hud=True),
        status=replace(status, fps=13.0),
        now_s=11.0,
    )
    assert renderer.atlas.rasterized == rasterized + 1  # only the changed HUD line
    renderer.release()


def test_box_mesh_and_mesh_validation(ctx, target):
    scene = scene_of(("blue",), [(0.0, 0.0)])
    camera = camera_for(scene)
    renderer = Renderer(ctx, RendererConfig(mesh="box"))
    renderer.render(target.framebuffer, scene, camera, toggles=BARE)
    chest = pixels_of(camera, scene.avatars["blue"].segment_positions[2])[0]
    assert window(hue_mask(target.read(), COLOURS["blue"]), chest, 6).sum() >= 10
    renderer.release()
    with pytest.raises(ValueError, match=r"^mesh: expected one of capsule, box, got 'sphere'$"):
        RendererConfig(mesh="sphere")
    with pytest.raises(ValueError, match=r"^body: expected one of mesh, boxes, got 'skin'$"):
        RendererConfig(body="skin")
    renderer = Renderer(ctx)
    with pytest.raises(ValueError, match=r"^body: expected one of mesh, boxes, got 'skin'$"):
        renderer.render(target.framebuffer, scene, camera, body="skin")
    renderer.release()
    coarse = DETAIL_LEVELS[0]
    for levels in ((), (replace(coarse, min_height_px=5.0),), (coarse, coarse)):
        with pytest.raises(ValueError, match=r"^body_levels: expected min_height_px increasing"):
            RendererConfig(body_levels=levels)


def point_on(avatar, segment, local):
    """A point given in a segment's frame, in the world frame."""
    return avatar.segment_positions[segment] + rotate_vectors(
        avatar.segment_orientations[segment], np.asarray(local, float)
    )


def test_mesh_and_box_views_draw_each_avatar_where_its_segments_are(ctx, target):
    users = ("red", "blue", "magenta")
    scene = scene_of(users, [(-1.2, 0.0), (0.0, 0.0), (1.2, 0.0)])
    camera = camera_for(scene)
    renderer = Renderer(ctx)  # the mesh body by default
    images = {}
    for body in ("mesh", "boxes"):
        report = renderer.render(target.framebuffer, scene, camera, toggles=BARE, body=body)
        assert (report.body, report.parts, report.segments) == (
            body, 60 if body == "mesh" else 0, 57,  # 19 segments' parts and hair, each
        )  # fmt: skip
        images[body] = target.read()
        for user in users:
            chest = pixels_of(camera, scene.avatars[user].segment_positions[2])[0]
            assert window(hue_mask(images[body], COLOURS[user]), chest, 4).sum() >= 10, (body, user)
    assert ctx.error == "GL_NO_ERROR"
    skeleton = scene.skeletons["blue"]
    avatar = scene.avatars["blue"]
    head = pixels_of(camera, point_on(avatar, 4, 0.5 * skeleton.distal_offsets[4]))[0]
    foot = pixels_of(camera, point_on(avatar, 13, (0.3 * skeleton.distal_offsets[13][0], 0, 0)))[0]
    face_or_hair = np.median(window(images["mesh"], head, 1).reshape(-1, 3), axis=0)
    assert face_or_hair[0] > face_or_hair[2], face_or_hair  # skin or hair: not the user's blue
    assert window(hue_mask(images["mesh"], COLOURS["blue"]), head, 1).sum() == 0
    assert window(hue_mask(images["boxes"], COLOURS["blue"]), head, 1).sum() >= 5
    shoe = np.median(window(images["mesh"], foot, 1).reshape(-1, 3), axis=0)
    assert shoe.max() < 110 and shoe.mean() < 80, shoe  # dark shoes (the boxes: bright blue)
    renderer.release()


def test_overlapping_labels_are_stacked_and_apart_ones_kept():
    rects = np.array(
        [[100.0, 50.0, 40.0, 16.0], [110.0, 52.0, 40.0, 16.0], [300.0, 50.0, 40.0, 16.0]]
    )
    moved = separate_labels(rects)
    assert np.array_equal(moved[0], rects[0]) or np.array_equal(moved[1], rects[1])
    low, high = sorted(moved[:2], key=lambda rect: rect[1], reverse=True)
    assert high[1] + high[3] <= low[1]  # one above the other now
    assert np.array_equal(moved[2], rects[2])
    assert np.array_equal(separate_labels(rects[:1]), rects[:1])


@pytest.mark.parametrize("value", [np.nan, np.inf, 1e15])
def test_hostile_numbers_do_not_break_a_frame(ctx, target, value):
    scene = synthetic_scene(2, 0.0)
    avatar = scene.avatars["user01"]
    positions = avatar.segment_positions.copy()
    positions[[0, 5]] = value
    hostile = replace(
        avatar,
        segment_positions=positions,
        zmp=np.full(3, value),
        com_body=np.full(3, value),
        support_polygon=np.full((4, 2), value),
    )
    odd = replace(scene, avatars={**scene.avatars, "user01": hostile})
    renderer = Renderer(ctx)
    camera = framing(Camera(), scene_points(odd), ASPECT)
    status = ViewerStatus(source="test", fps=1.0)
    report = renderer.render(target.framebuffer, odd, camera, status=status)
    assert report.avatars == 2 and ctx.error == "GL_NO_ERROR"
    assert target.read().shape == (HEIGHT, WIDTH, 3)
    renderer.release()


def test_a_crowd_thins_its_overlays_and_names_the_nearest(ctx, target):
    scene = synthetic_scene(12, 0.5, 3)
    camera = framing(Camera(), scene_points(scene), target.size[0] / target.size[1])
    full = Renderer(ctx, RendererConfig(crowd_avatars=100))
    thin = Renderer(ctx, RendererConfig(crowd_avatars=12, crowd_labels=3))
    for renderer in (full, thin):  # a few frames: footprints and plans accumulate
        for k in range(5):
            report = renderer.render(
                target.framebuffer, synthetic_scene(12, 0.5 + 0.2 * k, 3), camera,
                toggles=replace(OverlayToggles(), hud=False),
            )  # fmt: skip
        if renderer is full:
            full_report = report
    assert report.avatars == full_report.avatars == 12  # every body is still drawn
    assert report.ground_vertices < full_report.ground_vertices  # fewer markings
    assert full_report.text_quads == 12 and report.text_quads == 3  # names: the nearest three
    with pytest.raises(ValueError, match="crowd_avatars"):
        RendererConfig(crowd_avatars=0)
    full.release()
    thin.release()


@pytest.mark.parametrize("level", range(len(DETAIL_LEVELS) - 1))
def test_each_detail_level_has_the_finest_levels_silhouette_at_its_largest(ctx, level):
    """At the top of its range (in projected height) a level covers the finest one's pixels."""
    size = 400
    offscreen = OffscreenTarget(ctx, size, size)
    scene = scene_of(["red"], [[0.0, 0.0]], time_s=0.35)
    height_px = DETAIL_LEVELS[level + 1].min_height_px - 1.0
    focal_px = 0.5 * size / np.tan(0.5 * Camera().fov_y_rad)
    camera = Camera(target=(0.0, 0.0, 0.85), distance_m=focal_px * 1.75 / height_px,
                    elevation_rad=0.2)  # fmt: skip
    masks = []
    for detail in (DETAIL_LEVELS[level].detail, DETAIL_LEVELS[-1].detail):
        only = (replace(DETAIL_LEVELS[0], detail=detail),)
        renderer = Renderer(ctx, RendererConfig(body_levels=only))
        renderer.render(offscreen.framebuffer, None, camera, toggles=BARE)
        floor = offscreen.read().astype(int)
        report = renderer.render(offscreen.framebuffer, scene, camera, toggles=BARE)
        assert report.parts == 20
        masks.append(np.abs(offscreen.read().astype(int) - floor).max(axis=2) > 8)
        renderer.release()
    coarse, finest = masks
    overlap = (coarse & finest).sum() / (coarse | finest).sum()
    rows = np.flatnonzero(finest.any(axis=1))
    assert abs((rows[-1] - rows[0] + 1) - 0.9 * height_px) < 0.15 * height_px  # the size asked
    assert overlap > 0.88, overlap  # the levels before these were at 0.91-0.98
    offscreen.release()
