import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from footfall.viewer.camera import (
    MAX_DISTANCE_M,
    MIN_DISTANCE_M,
    Camera,
    CameraDirector,
    framing,
    look_at,
    perspective,
    project_to_pixels,
    projected_heights_px,
)

WIDTH, HEIGHT = 640, 360


def test_look_at_maps_eye_to_origin_and_target_down_minus_z():
    eye = np.array([3.0, -2.0, 1.5])
    target = np.array([0.0, 1.0, 0.5])
    view = look_at(eye, target)
    assert np.allclose(view @ [*eye, 1.0], [0, 0, 0, 1])
    in_camera = view @ [*target, 1.0]
    assert np.allclose(in_camera[:2], 0.0, atol=1e-12)
    assert in_camera[2] == pytest.approx(-np.linalg.norm(target - eye))
    assert np.allclose(view[:3, :3] @ view[:3, :3].T, np.eye(3))


def test_look_at_straight_down_is_still_a_rotation():
    view = look_at(np.array([0.0, 0.0, 5.0]), np.zeros(3))
    assert np.allclose(view[:3, :3] @ view[:3, :3].T, np.eye(3))


def test_look_at_rejects_eye_on_target():
    with pytest.raises(
        ValueError, match=r"^eye: expected a point distinct from target, got \[1.0, 2.0, 3.0\]$"
    ):
        look_at(np.array([1.0, 2.0, 3.0]), np.array([1.0, 2.0, 3.0]))


def test_perspective_maps_near_and_far_planes_to_minus_one_and_one():
    projection = perspective(math.radians(60), 16 / 9, 0.1, 100.0)
    near = projection @ [0, 0, -0.1, 1]
    far = projection @ [0, 0, -100.0, 1]
    assert near[2] / near[3] == pytest.approx(-1.0)
    assert far[2] / far[3] == pytest.approx(1.0)


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        ((0.0, 1.0, 0.1, 10.0), r"^fov_y_rad: expected in \(0, pi\), got 0.0$"),
        ((1.0, 0.0, 0.1, 10.0), r"^aspect: expected > 0, got 0.0$"),
        ((1.0, 1.0, 1.0, 0.5), r"^near_m, far_m: expected 0 < near_m < far_m, got 1.0, 0.5$"),
    ],
)
def test_perspective_validates(arguments, message):
    with pytest.raises(ValueError, match=message):
        perspective(*arguments)


def test_target_projects_to_the_image_centre():
    camera = Camera(target=(1.0, 2.0, 0.9))
    pixels, in_front = project_to_pixels(
        camera.view_projection(WIDTH / HEIGHT), np.array([camera.target]), WIDTH, HEIGHT
    )
    assert in_front.all()
    assert np.allclose(pixels[0], [WIDTH / 2, HEIGHT / 2])


def test_points_behind_the_camera_are_flagged():
    camera = Camera(target=(0.0, 0.0, 1.0))
    behind = camera.eye + (camera.eye - np.asarray(camera.target))
    _, in_front = project_to_pixels(
        camera.view_projection(WIDTH / HEIGHT), np.array([behind]), WIDTH, HEIGHT
    )
    assert not in_front[0]


def test_projected_heights_match_the_pixels_of_an_upright_pole_at_the_centre():
    camera = Camera(target=(1.0, 2.0, 0.9), elevation_rad=0.0, distance_m=6.0)
    view_projection = camera.view_projection(WIDTH / HEIGHT)
    base = np.asarray(camera.target)
    ends, _ = project_to_pixels(view_projection, np.array([base - [0, 0, 0.5], base + [0, 0, 0.5]]),
                                WIDTH, HEIGHT)  # fmt: skip
    heights = projected_heights_px(view_projection, np.array([base, base]), np.array([1.0, 2.0]),
                                   HEIGHT)  # fmt: skip
    assert heights[0] == pytest.approx(ends[0, 1] - ends[1, 1], rel=1e-9)
    assert heights[1] == pytest.approx(2.0 * heights[0])
    twice = np.array([2 * base - camera.eye])
    farther = projected_heights_px(view_projection, twice, np.array([1.0]), HEIGHT)
    assert farther[0] == pytest.approx(0.5 * heights[0])  # twice as far: half as tall
    behind = camera.eye + (camera.eye - base)
    assert projected_heights_px(view_projection, np.array([behind]), np.ones(1), HEIGHT)[0] == 0


def test_up_is_up_in_pixels():
    camera = Camera(target=(0.0, 0.0, 1.0), elevation_rad=0.1)
    points = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 1.5]])
    pixels, _ = project_to_pixels(camera.view_projection(WIDTH / HEIGHT), points, WIDTH, HEIGHT)
    assert pixels[1, 1] < pixels[0, 1]  # higher in the world = smaller row


def test_orbit_keeps_distance_and_clamps_elevation():
    camera = Camera(target=(0.5, 0.0, 1.0), distance_m=5.0)
    turned = camera.orbit(1.0, 10.0)
    assert np.linalg.norm(turned.eye - np.asarray(turned.target)) == pytest.approx(5.0)
    assert turned.elevation_rad == pytest.approx(math.radians(89.0))
    assert turned.azimuth_rad == pytest.approx(
        math.remainder(camera.azimuth_rad + 1.0, 2 * math.pi)
    )


def test_zoom_multiplies_distance_within_limits():
    camera = Camera(distance_m=6.0)
    assert camera.zoom(0.5).distance_m == pytest.approx(3.0)
    assert camera.zoom(1e-9).distance_m == MIN_DISTANCE_M
    assert camera.zoom(1e9).distance_m == MAX_DISTANCE_M
    with pytest.raises(ValueError, match=r"^factor: expected > 0, got -1.0$"):
        camera.zoom(-1.0)


def test_pan_moves_the_scene_with_the_drag_by_exactly_the_dragged_pixels():
    camera = Camera(target=(0.0, 0.0, 1.0), distance_m=4.0)
    point = np.array([camera.target])
    before, _ = project_to_pixels(camera.view_projection(WIDTH / HEIGHT), point, WIDTH, HEIGHT)
    moved = camera.pan(30.0, -12.0, HEIGHT)
    after, _ = project_to_pixels(moved.view_projection(WIDTH / HEIGHT), point, WIDTH, HEIGHT)
    assert np.allclose(after[0] - before[0], [30.0, -12.0], atol=1e-6)


def test_following_converges_and_ignores_nan():
    camera = Camera(target=(0.0, 0.0, 1.0))
    goal = np.array([2.0, -1.0, 1.0])
    for _ in range(200):
        camera = camera.following(goal, 0.05, 0.3)
    assert np.allclose(camera.target, goal, atol=1e-6)
    assert camera.following(np.array([np.nan, 0, 0]), 0.1) == camera
    assert np.allclose(Camera().following(goal, 0.0, 0.0).target, goal)


@pytest.mark.parametrize(
    ("fields", "message"),
    [
        ({"distance_m": 0.0}, r"^distance_m: expected in \[0.3, 500.0\], got 0.0$"),
        (
            {"target": (0.0, float("nan"), 0.0)},
            r"^target: expected 3 finite numbers, got \(0.0, nan, 0.0\)$",
        ),
        ({"azimuth_rad": float("inf")}, r"^azimuth_rad: expected a finite number, got inf$"),
        ({"elevation_rad": 2.0}, r"^elevation_rad: expected in \[-0.1745, 1.5533\], got 2.0$"),
    ],
)
def test_camera_validates(fields, message):
    with pytest.raises(ValueError, match=message):
        Camera(**fields)


@settings(max_examples=60, derandomize=True, deadline=None)
@given(
    centre=st.tuples(*[st.floats(-50, 50)] * 2),
    spread=st.floats(0.1, 20.0),
    azimuth=st.floats(-math.pi, math.pi),
    elevation=st.floats(0.05, 1.4),
    aspect=st.floats(0.5, 3.0),
    seed=st.integers(0, 1000),
)
def test_framing_keeps_every_point_in_view(centre, spread, azimuth, elevation, aspect, seed):
    rng = np.random.default_rng(seed)
    points = np.column_stack(
        (
            centre[0] + spread * rng.uniform(-1, 1, 20),
            centre[1] + spread * rng.uniform(-1, 1, 20),
            rng.uniform(0.0, 2.0, 20),
        )
    )
    camera = framing(Camera(azimuth_rad=azimuth, elevation_rad=elevation), points, aspect)
    width, height = int(400 * aspect), 400
    pixels, in_front = project_to_pixels(camera.view_projection(aspect), points, width, height)
    assert in_front.all()
    assert (pixels[:, 0] >= 0).all() and (pixels[:, 0] <= width).all()
    assert (pixels[:, 1] >= 0).all() and (pixels[:, 1] <= height).all()


def test_framing_without_finite_points_keeps_the_camera():
    camera = Camera()
    assert framing(camera, np.full((3, 3), np.nan), 1.5) == camera
    with pytest.raises(ValueError, match=r"^aspect: expected > 0, got 0.0$"):
        framing(camera, np.zeros((1, 3)), 0.0)


def test_director_jumps_first_then_smooths_then_follows():
    director = CameraDirector(time_constant_s=0.5)
    first = director.update(np.array([[0.0, 0.0, 0.0], [1.0, 1.0, 1.7]]), 16 / 9, 0.1)
    assert np.allclose(first.target, [0.5, 0.5, 0.85])
    far = np.array([[10.0, 0.0, 0.0], [11.0, 1.0, 1.7]])
    second = director.update(far, 16 / 9, 0.1)
    assert 0.5 < second.target[0] < 10.5  # moved part of the way only
    for _ in range(100):
        camera = director.update(far, 16 / 9, 0.1)
    # it rests once within settle_fraction of the framing
    assert abs(camera.target[0] - 10.5) <= director.settle_fraction * camera.distance_m
    for _ in range(100):
        camera = director.update(far[:1], 16 / 9, 0.1, follow=True)
    assert camera.distance_m == pytest.approx(
        director.follow_distance_m, rel=2 * director.settle_fraction
    )
    assert director.update(None, 16 / 9, 0.1) == camera
    with pytest.raises(ValueError, match=r"^dt_s: expected >= 0, got -1.0$"):
        director.update(far, 1.0, -1.0)


def test_a_camera_at_rest_holds_still_for_small_motions_and_moves_for_large_ones():
    director = CameraDirector(time_constant_s=0.5)
    points = np.array([[0.0, 0.0, 0.0], [1.0, 1.0, 1.7]])
    rest = director.update(points, 16 / 9, 0.1)
    shift = 0.5 * director.hold_fraction * rest.distance_m  # inside the dead zone
    for _ in range(20):
        assert director.update(points + [shift, 0.0, 0.0], 16 / 9, 0.1) == rest
    far = points + [2.0 * director.hold_fraction * rest.distance_m, 0.0, 0.0]
    moved = director.update(far, 16 / 9, 0.1)
    assert moved.target[0] > rest.target[0]
    for _ in range(200):
        camera = director.update(far, 16 / 9, 0.1)
    assert director.update(far, 16 / 9, 0.1) == camera  # settled: still again
    assert CameraDirector(hold_fraction=0.0, settle_fraction=0.0).hold_fraction == 0.0
