"""Synthetic motions (client.sources.synthetic): determinism and human-like kinematics."""

from __future__ import annotations

import numpy as np
import pytest

from client.sources.rotations import matrix_from_quaternion, yaw_from_quaternion
from client.sources.synthetic import (
    DEFAULTS,
    SYNTHETIC_MOTIONS,
    SyntheticOptions,
    generate,
    parse_options,
)
from client.tracking import HEAD, LEFT_HAND, PELVIS, RIGHT_HAND


@pytest.mark.parametrize("motion", SYNTHETIC_MOTIONS)
def test_deterministic_finite_and_unit_quaternions(motion: str) -> None:
    options = DEFAULTS[motion]
    a = generate(motion, options, seed=3)
    b = generate(motion, options, seed=3)
    np.testing.assert_array_equal(a.positions, b.positions)
    np.testing.assert_array_equal(a.orientations, b.orientations)
    assert np.isfinite(a.positions).all() and np.isfinite(a.orientations).all()
    np.testing.assert_allclose(np.linalg.norm(a.orientations, axis=2), 1.0, atol=1e-9)
    assert len(a.times) == round(options.duration_s * 100) + 1
    # Head above pelvis above hands' lowest point; no part below the floor.
    assert (a.positions[..., 2] >= 0).all()
    assert (a.positions[:, HEAD, 2] > a.positions[:, PELVIS, 2]).all()


def test_figure8_walks_at_speed_with_sway_and_bob() -> None:
    options = SyntheticOptions(duration_s=30.0, speed_mps=1.0, height_m=1.75)
    recording = generate("figure8", options)
    pelvis = recording.positions[:, PELVIS]
    walking = (recording.times > 3.0) & (recording.times < 27.0)
    velocity = np.gradient(pelvis[:, :2], recording.times, axis=0)
    speed = np.linalg.norm(velocity, axis=1)[walking]
    assert 0.9 < np.median(speed) < 1.1
    # Waist tracker at 0.53 H; vertical bob 2-4 cm peak to peak while walking.
    assert abs(np.median(pelvis[:, 2]) - 0.53 * 1.75) < 0.01
    bob = np.ptp(pelvis[walking, 2])
    assert 0.02 <= bob <= 0.04
    # Lateral sway: distance of the pelvis from the smooth path, 2-4 cm peak to peak.
    ideal = generate("figure8", SyntheticOptions(duration_s=30.0, sway=0.0)).positions[:, PELVIS]
    lateral = np.linalg.norm(pelvis[walking, :2] - ideal[walking, :2], axis=1)
    assert 0.01 <= lateral.max() <= 0.03
    # The path is a figure-eight of the requested size.
    assert 3.9 < np.ptp(pelvis[:, 0]) < 4.1 and 1.9 < np.ptp(pelvis[:, 1]) < 2.1


def test_figure8_orientations_agree_with_travel_and_body() -> None:
    recording = generate("figure8", SyntheticOptions(duration_s=20.0))
    pelvis = recording.positions[:, PELVIS]
    velocity = np.gradient(pelvis[:, :2], recording.times, axis=0)
    walking = np.linalg.norm(velocity, axis=1) > 0.8
    travel = np.arctan2(velocity[:, 1], velocity[:, 0])
    yaw = yaw_from_quaternion(recording.orientations[:, PELVIS])
    error = np.degrees(np.abs(np.angle(np.exp(1j * (yaw - travel)))))[walking]
    assert np.median(error) < 6.0 and error.max() < 15.0
    # Left hand on the pelvis' +y side, right hand on its -y side.
    rotation = matrix_from_quaternion(recording.orientations[:, PELVIS])
    left_axis = rotation[:, :, 1]
    for part, sign in ((LEFT_HAND, 1.0), (RIGHT_HAND, -1.0)):
        offset = recording.positions[:, part] - pelvis
        assert (sign * np.sum(offset * left_axis, axis=1) > 0.1).all()
    # Hanging hands: fingers (left y, right -y) point down.
    left_fingers = matrix_from_quaternion(recording.orientations[:, LEFT_HAND])[:, :, 1]
    right_fingers = -matrix_from_quaternion(recording.orientations[:, RIGHT_HAND])[:, :, 1]
    assert (left_fingers[:, 2] < -0.9).all() and (right_fingers[:, 2] < -0.9).all()


def test_figure8_height_varies_the_com_height_by_depth() -> None:
    recording = generate("figure8-height", DEFAULTS["figure8-height"])
    flat = generate("figure8", DEFAULTS["figure8"])
    drop = flat.positions[:, PELVIS, 2] - recording.positions[:, PELVIS, 2]
    assert 0.24 <= drop.max() <= 0.25 and drop.min() >= 0
    np.testing.assert_allclose(recording.positions[:, :, :2], flat.positions[:, :, :2])


def test_standing_sways_a_little_and_hands_work_in_front() -> None:
    recording = generate("standing", DEFAULTS["standing"], seed=5)
    pelvis = recording.positions[:, PELVIS]
    assert np.ptp(pelvis[:, 0]) < 0.05 and np.ptp(pelvis[:, 1]) < 0.05
    assert 0.002 < np.std(pelvis[:, 0]) < 0.01
    hands = recording.positions[:, [LEFT_HAND, RIGHT_HAND]]
    assert (hands[..., 0] > 0.1).all()  # in front of the body, at the bench
    assert np.ptp(hands[:, 0, 1]) > 0.2  # reaches sideways


def test_squat_goes_down_by_depth_and_picks_up() -> None:
    recording = generate("squat", SyntheticOptions(duration_s=8.0, depth_m=0.4, period_s=4.0))
    pelvis_z = recording.positions[:, PELVIS, 2]
    assert 0.38 <= np.ptp(pelvis_z) <= 0.43
    hands_z = recording.positions[:, LEFT_HAND, 2]
    assert hands_z.min() < 0.1  # the pick-up reaches the floor


def test_options_parse_and_validate() -> None:
    options = parse_options("figure8", {"speed": "1.5", "size": "6"})
    assert options.speed_mps == 1.5 and options.size_m == 6.0
    with pytest.raises(ValueError, match=r"height_m: expected a number in \[0.5, 2.5\], got 3.0"):
        parse_options("standing", {"height": "3"})
    with pytest.raises(ValueError, match="rate_hz: expected a finite value > 0, got -1"):
        generate("figure8", rate_hz=-1)


def test_noise_is_seeded() -> None:
    options = SyntheticOptions(duration_s=2.0, noise_m=0.001)
    a = generate("standing", options, seed=1)
    b = generate("standing", options, seed=1)
    clean = generate("standing", SyntheticOptions(duration_s=2.0), seed=1)
    np.testing.assert_array_equal(a.positions, b.positions)
    assert 0.0005 < np.std(a.positions - clean.positions) < 0.002
