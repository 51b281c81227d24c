import math

import numpy as np
import pytest

from footfall.viewer.camera import Camera, CameraDirector
from footfall.viewer.controls import KEYS, OVERLAY_KEYS, SEEK_S, ViewerControls
from footfall.viewer.synthetic import synthetic_scene


def test_overlay_keys_toggle_their_overlay_twice_back():
    controls = ViewerControls()
    for key, overlay in OVERLAY_KEYS.items():
        controls.key(key)
        assert getattr(controls.toggles, overlay) is False
        controls.key(key)
        assert getattr(controls.toggles, overlay) is True
    assert set(KEYS) >= {"F", "A", "S", "SPACE", "LEFT", "RIGHT", "ESCAPE", "Q"}


def test_b_switches_the_body_between_mesh_and_boxes():
    controls = ViewerControls()
    assert controls.body == "mesh" and "B" in KEYS
    controls.key("B")
    assert controls.body == "boxes" and controls.toggles == ViewerControls().toggles
    controls.key("B")
    assert controls.body == "mesh"
    assert ViewerControls(body="boxes").body == "boxes"


def test_f_cycles_through_users_then_back_to_all_and_a_frames_all():
    controls = ViewerControls()
    users = ["cleo", "ada", "ben"]
    seen = []
    for _ in range(4):
        controls.key("F", users)
        seen.append(controls.follow)
    assert seen == ["ada", "ben", "cleo", None]
    assert controls.auto_frame
    controls.key("F", users)
    assert controls.follow == "ada" and not controls.auto_frame
    controls.key("A")
    assert controls.follow is None and controls.auto_frame
    controls.key("F", [])
    assert controls.follow is None


def test_playback_quit_and_snapshot_keys():
    controls = ViewerControls(playback_s=2.0)
    controls.key("SPACE")
    assert controls.paused
    controls.key("RIGHT")
    assert controls.playback_s == pytest.approx(2.0 + SEEK_S)
    controls.key("LEFT")
    controls.key("LEFT")
    assert controls.playback_s == 0.0
    controls.key("S")
    assert controls.snapshot
    controls.key("Q")
    assert controls.quit
    controls.key("unknown")  # ignored


def test_drags_orbit_and_pan_and_stop_auto_framing():
    controls = ViewerControls(
        director=CameraDirector(camera=Camera(target=(0.0, 0.0, 1.0))), follow="ada"
    )
    before = controls.director.camera
    controls.drag("left", 50, -20, 720)
    turned = controls.director.camera
    assert turned.azimuth_rad == pytest.approx(
        math.remainder(before.azimuth_rad - 0.4, 2 * math.pi)
    )
    assert turned.elevation_rad == pytest.approx(before.elevation_rad - 0.16)
    assert not controls.auto_frame and controls.follow == "ada"
    controls.drag("right", 30, 0, 720)
    assert controls.follow is None
    assert not np.allclose(controls.director.camera.target, turned.target)
    controls.drag("none", 30, 0, 720)  # no button: nothing
    controls.scroll(2)
    assert controls.director.camera.distance_m == pytest.approx(turned.distance_m * 0.88**2)


def test_camera_follows_frames_or_stays():
    scene = synthetic_scene(3, 0.0)
    controls = ViewerControls(director=CameraDirector(time_constant_s=0.0))
    framed = controls.camera_for(scene, 16 / 9, 0.1)
    centre = np.asarray(framed.target)
    controls.key("F", list(scene.avatars))
    followed = controls.camera_for(scene, 16 / 9, 0.1)
    assert followed.distance_m == pytest.approx(controls.director.follow_distance_m)
    assert (
        np.linalg.norm(np.asarray(followed.target[:2]) - scene.avatars["user00"].root_position[:2])
        < 0.3
    )
    controls.drag("left", 10, 0, 720)
    controls.key("A")
    assert np.allclose(controls.camera_for(scene, 16 / 9, 0.1).target, centre)
    controls.drag("right", 10, 0, 720)
    assert (
        controls.camera_for(scene, 16 / 9, 0.1) == controls.director.camera
    )  # left as the user put it
