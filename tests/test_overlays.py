from dataclasses import replace

import numpy as np
import pytest

from footfall.state import FootState, SceneState, StepPlanState
from footfall.viewer.geometry import segment_instances, user_colours
from footfall.viewer.overlays import (
    GROUND_FLOATS,
    INSIDE_FILL,
    OUTSIDE_FILL,
    ZMP_COLOUR,
    FootprintHistory,
    OverlayToggles,
    ViewerStatus,
    discs,
    ground_triangles,
    hud_lines,
    label_anchors,
    pad_polygons,
    points_inside,
    rectangle_corners,
    ribbons,
)
from footfall.viewer.synthetic import synthetic_scene

SQUARE = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])


def test_pad_polygons_orients_pads_and_flags_degenerate():
    padded, valid = pad_polygons(
        [SQUARE[::-1], SQUARE[:3], np.zeros((0, 2)), np.full((4, 2), np.nan), SQUARE * 0]
    )
    assert valid.tolist() == [True, True, False, False, False]
    assert padded.shape == (5, 4, 2)
    for row in padded[:2]:
        x, y = row[:, 0], row[:, 1]
        assert 0.5 * (x @ np.roll(y, -1) - y @ np.roll(x, -1)) > 0  # counter-clockwise now
    assert np.allclose(padded[1, 3], padded[1, 2])  # padded by repeating the last vertex


def test_points_inside_with_padding_and_orientation():
    padded, valid = pad_polygons([SQUARE, SQUARE[::-1], SQUARE[:3], np.zeros((0, 2))])
    points = np.array([[0.5, 0.5], [1.5, 0.5], [0.2, 0.7], [0.5, 0.5]])
    assert points_inside(padded, valid, points).tolist() == [True, False, False, False]
    edge = points_inside(padded[:1], valid[:1], np.array([[1.0, 0.5]]))
    assert edge.tolist() == [True]
    assert points_inside(padded[:1], valid[:1], np.array([[np.nan, 0.5]])).tolist() == [False]


def test_shape_builders_put_vertices_where_asked():
    ribbon = ribbons(
        np.array([[0.0, 0.0]]),
        np.array([[2.0, 0.0]]),
        0.2,
        np.array([0.01]),
        np.array([1, 0, 0, 1.0]),
    )
    assert ribbon.shape == (6, GROUND_FLOATS)
    assert ribbon[:, 0].min() == pytest.approx(-0.1) and ribbon[:, 0].max() == pytest.approx(2.1)
    assert np.allclose(np.abs(ribbon[:, 1]), 0.1) and np.allclose(ribbon[:, 2], 0.01)
    disc = discs(np.array([[1.0, 2.0]]), 0.5, np.array([0.0]), np.array([0, 1, 0, 1.0]), sides=8)
    assert disc.shape == (24, GROUND_FLOATS)
    assert np.linalg.norm(disc[:, :2] - [1, 2], axis=1).max() == pytest.approx(0.5, rel=1e-6)
    ring = discs(
        np.array([[0.0, 0.0]]),
        0.5,
        np.array([0.0]),
        np.array([0, 1, 0, 1.0]),
        sides=8,
        inner_radius_m=0.4,
    )
    assert np.linalg.norm(ring[:, :2], axis=1).min() == pytest.approx(0.4, rel=1e-6)
    corners = rectangle_corners(
        np.array([[0.0, 0.0]]), np.array([np.pi / 2]), np.array([2.0]), np.array([1.0])
    )
    assert np.allclose(np.abs(corners[0]), [[0.5, 1.0]] * 4)


def has_colour(vertices, rgba):
    return bool(np.any(np.all(np.isclose(vertices[:, 3:], rgba, atol=1e-6), axis=1)))


def scene_with_zmp(inside: bool):
    scene = synthetic_scene(1, 0.0)
    avatar = scene.avatars["user00"]
    centre = avatar.root_position[:2]
    polygon = centre + 0.2 * (SQUARE - 0.5)
    zmp = np.array([*(centre + (0.0 if inside else 0.5)), 0.0])
    return replace(scene, avatars={"user00": replace(avatar, support_polygon=polygon, zmp=zmp)})


@pytest.mark.parametrize("inside", [True, False])
def test_support_polygon_colour_follows_the_zmp(inside):
    scene = scene_with_zmp(inside)
    batch = ground_triangles(scene, user_colours(scene), None, OverlayToggles())
    assert batch.zmp_inside == {"user00": inside}
    fill = INSIDE_FILL if inside else OUTSIDE_FILL
    other = OUTSIDE_FILL if inside else INSIDE_FILL
    assert has_colour(batch.vertices, fill) and not has_colour(batch.vertices, other)
    zmp_rows = batch.vertices[np.all(np.isclose(batch.vertices[:, 3:], ZMP_COLOUR), axis=1)]
    assert np.allclose(zmp_rows[:, :2].mean(axis=0), scene.avatars["user00"].zmp[:2], atol=1e-6)


def test_toggles_remove_their_overlays():
    scene = synthetic_scene(2, 0.4)
    colours = user_colours(scene)
    everything = ground_triangles(scene, colours, None, OverlayToggles())
    nothing = ground_triangles(
        scene,
        colours,
        None,
        OverlayToggles(support_polygon=False, plan=False, zmp=False, com=False),
    )
    assert len(everything.vertices) > 0 and len(nothing.vertices) == 0
    no_zmp = ground_triangles(scene, colours, None, OverlayToggles(zmp=False))
    assert not np.any(np.all(np.isclose(no_zmp.vertices[:, 3:], ZMP_COLOUR), axis=1))
    assert OverlayToggles().toggled("grid").grid is False
    with pytest.raises(ValueError, match=r"^name: expected one of grid, .*, hud, got 'legs'$"):
        OverlayToggles().toggled("legs")


def test_malformed_avatar_numbers_do_not_break_the_batch():
    scene = synthetic_scene(2, 0.0)
    bad = replace(
        scene.avatars["user01"],
        zmp=np.array([np.nan]),
        support_polygon=np.zeros((2, 2)),
        plan=StepPlanState(status="feasible", swing_foot="left", landing=np.array([np.inf, 0, 0])),
    )
    odd = replace(scene, avatars={**scene.avatars, "user01": bad})
    batch = ground_triangles(odd, user_colours(odd), None, OverlayToggles())
    assert np.isfinite(batch.vertices).all()
    assert batch.zmp_inside["user01"] is False


def walking(contacts, session="a"):
    scene = synthetic_scene(1, 0.0)
    avatar = scene.avatars["user00"]
    scenes = []
    for k, (left, right) in enumerate(contacts):
        feet = (
            FootState(np.array([0.1 * k, 0.1, 0.0]), 0.0, left),
            FootState(np.array([0.1 * k, -0.1, 0.0]), 0.0, right),
        )
        scenes.append(
            replace(
                scene,
                avatars={
                    "user00": replace(avatar, feet=feet, session_id=session, tracking_time_s=k)
                },
            )
        )
    return scenes


def test_footprint_history_records_landings_and_forgets_leavers():
    history = FootprintHistory(max_steps=2)
    for scene in walking(
        [
            (True, True),
            (True, False),
            (True, True),
            (False, True),
            (True, True),
            (True, False),
            (True, True),
        ]
    ):
        history.update(scene)
    steps = history.steps("user00")
    assert [step.foot for step in steps] == ["left", "right"]  # 3 landings, the last 2 kept
    assert [step.time_s for step in steps] == [4, 6]
    positions, yaws, owners, freshness = history.packed(["user00"])
    assert positions.shape == (2, 3) and owners.tolist() == [0, 0]
    assert freshness[0] == pytest.approx(1.0) and freshness[1] < 1.0
    history.update(walking([(True, True)], session="b")[0])  # client restarted
    assert history.steps("user00") == ()
    history.update(SceneState(0.0, 0, {}, {}))
    assert history.packed(["user00"])[0].shape == (0, 3)
    with pytest.raises(ValueError, match=r"^max_steps: expected >= 1, got 0$"):
        FootprintHistory(max_steps=0)


def test_footprints_are_drawn_in_the_user_colour():
    history = FootprintHistory()
    scenes = walking([(True, True), (False, True), (True, True)])
    for scene in scenes:
        history.update(scene)
    colours = user_colours(scenes[-1])
    with_steps = ground_triangles(scenes[-1], colours, history, OverlayToggles())
    without = ground_triangles(scenes[-1], colours, history, OverlayToggles(footprints=False))
    extra = len(with_steps.vertices) - len(without.vertices)
    assert extra == 6  # one sole rectangle: two triangles
    rgb = np.asarray(colours["user00"], np.float32)
    assert np.any(np.all(np.isclose(with_steps.vertices[:, 3:6], rgb), axis=1))


def test_label_anchors_sit_above_each_avatar():
    scene = synthetic_scene(2, 0.0)
    instances = segment_instances(scene, user_colours(scene))
    anchors = label_anchors(instances, lift_m=0.2)
    for k, user in enumerate(instances.users):
        positions = scene.avatars[user].segment_positions
        assert anchors[k, 2] > positions[:, 2].max() + 0.2 - 1e-9
        assert np.linalg.norm(anchors[k, :2] - positions[0, :2]) < 0.3


def test_hud_lines_say_avatars_fps_age_stability_and_disconnection():
    scene = synthetic_scene(3, 0.0)
    colours = user_colours(scene)
    lines = hud_lines(
        scene,
        ViewerStatus(source="tcp://x:1", fps=59.6, connected=True, scene_age_s=0.0123),
        colours,
    )
    assert lines[0][0] == "avatars 3   fps 60   scene age 12 ms   tcp://x:1"
    assert lines[1][0].startswith("user00  cps  stability ")  # the method tells baselines apart
    assert len(lines) == 4
    gone = hud_lines(scene, ViewerStatus(connected=False, scene_age_s=1e12), colours)
    assert gone[0][0] == "avatars 3   fps --   scene age --"
    assert gone[1][0] == "DISCONNECTED - waiting for the server to come back"
    waiting = hud_lines(None, ViewerStatus(playback_time_s=1.25), {})
    assert [line for line, _ in waiting] == ["avatars 0   fps --   t 1.2 s", "waiting for a scene"]
    many = hud_lines(synthetic_scene(20, 0.0), ViewerStatus(), {}, max_avatar_lines=5)
    assert many[-1][0] == "... and 15 more" and len(many) == 7
