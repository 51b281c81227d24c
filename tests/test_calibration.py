"""``footfall.client.calibration``: the operator's size from the tracked waist and head."""

import math

import numpy as np
import pytest

from footfall.client.avatar import Avatar, AvatarConfig
from footfall.client.body.kinematics import Kinematics
from footfall.client.body.skeleton import SEGMENT_INDEX, TORSO_SCALE_RANGE, torso_length_range
from footfall.client.calibration import (
    MIN_UPRIGHT_SAMPLES,
    calibrate_frames,
    measure_body,
    standing_waist_fraction,
    upright_mask,
)
from footfall.client.sources import open_source
from footfall.client.sources.synthetic import HEAD_FRACTION, PELVIS_FRACTION
from footfall.client.tracking import HEAD, PELVIS


def _tracks(spec):
    source = open_source(spec, rate_hz=100.0, seed=0)
    try:
        frames = list(source.frames())
    finally:
        source.close()
    positions = np.stack([frame.positions for frame in frames])
    return frames, positions[:, PELVIS].copy(), positions[:, HEAD].copy()


@pytest.mark.parametrize("motion", ["figure8", "standing"])
@pytest.mark.parametrize("height", [1.55, 1.75, 1.9])
def test_a_synthetic_actor_is_measured_at_its_height(motion, height):
    frames, waist, head = _tracks(f"synthetic:{motion}?height={height}&duration=10")
    measurement = calibrate_frames(frames).body
    # the synthetic actor's pelvis sits at PELVIS_FRACTION of its height, the model's at
    # standing_waist_fraction(): the height is the model's with that waist
    expected = PELVIS_FRACTION * height / standing_waist_fraction()
    assert measurement.height_m == pytest.approx(expected, rel=0.015)
    assert measurement.height_m == pytest.approx(height, rel=0.02)
    # its head at HEAD_FRACTION above the ground, a little lower while it works standing
    assert measurement.torso_length_m == pytest.approx(
        (HEAD_FRACTION - PELVIS_FRACTION) * height, rel=0.04
    )
    assert not measurement.torso_clamped
    assert measurement.upright_samples == measurement.samples == len(frames)
    assert f"height {measurement.height_m:.3f} m" in measurement.describe()


def test_bows_and_untracked_samples_do_not_count():
    _, waist, head = _tracks("synthetic:standing?height=1.7&duration=10")
    upright = measure_body(waist, head)
    bowed_waist, bowed_head = waist.copy(), head.copy()
    bow = slice(0, 400)  # 40 % of the samples: trunk 60 degrees forward, pelvis 0.1 m down
    bowed_waist[bow, 2] -= 0.10
    torso = np.linalg.norm(head[bow] - waist[bow], axis=1)
    bowed_head[bow] = bowed_waist[bow] + torso[:, None] * [
        math.sin(math.radians(60.0)), 0.0, math.cos(math.radians(60.0))
    ]
    bowed_waist[400:450] = np.nan  # and the waist tracker lost for half a second
    assert not upright_mask(bowed_waist, bowed_head)[:450].any()
    measured = measure_body(bowed_waist, bowed_head)
    assert measured.upright_samples == len(waist) - 450
    assert measured.height_m == pytest.approx(upright.height_m, abs=0.005)
    assert measured.torso_length_m == pytest.approx(upright.torso_length_m, abs=0.003)


def test_the_measured_avatar_stands_on_the_tracked_waist_and_reaches_the_head():
    _, waist, head = _tracks("synthetic:standing?height=1.6&duration=5")
    measurement = measure_body(waist, head)
    avatar = Avatar(
        AvatarConfig(height_m=measurement.height_m, torso_length_m=measurement.torso_length_m)
    )
    model = avatar.body.model
    rest = model.rest_pose()
    assert rest[2] == pytest.approx(measurement.waist_height_m, abs=1e-9)
    positions = Kinematics(model).forward(rest).positions
    torso = np.linalg.norm(positions[SEGMENT_INDEX["head"]] - positions[SEGMENT_INDEX["pelvis"]])
    assert torso == pytest.approx(measurement.torso_length_m, abs=1e-9)
    assert avatar.skeleton.height_m == pytest.approx(measurement.height_m)


def test_a_torso_outside_the_models_range_is_clamped_into_it():
    times = np.arange(200) / 100.0
    waist = np.column_stack([np.zeros_like(times), np.zeros_like(times), np.full_like(times, 0.9)])
    head = waist + [0.0, 0.0, 0.25]  # a head tracker worn on the chest
    measurement = measure_body(waist, head)
    assert measurement.torso_clamped
    assert measurement.measured_torso_length_m == pytest.approx(0.25)
    assert measurement.torso_length_m > 0.25
    assert "outside the body's range" in measurement.describe()
    # the clamped length is one the body accepts, at the range's end
    assert measurement.torso_length_m == pytest.approx(
        torso_length_range(measurement.height_m)[0], rel=1e-6
    )
    avatar = Avatar(
        AvatarConfig(height_m=measurement.height_m, torso_length_m=measurement.torso_length_m)
    )
    positions = Kinematics(avatar.body.model).forward(avatar.body.model.rest_pose()).positions
    torso = np.linalg.norm(positions[SEGMENT_INDEX["head"]] - positions[SEGMENT_INDEX["pelvis"]])
    assert torso == pytest.approx(measurement.torso_length_m, abs=1e-9)


@pytest.mark.parametrize(
    ("waist", "head", "message"),
    [
        (np.zeros((10, 3)), np.zeros((10, 2)), r"^waist, head: expected two \(T, 3\) arrays"),
        (
            np.tile([0.0, 0.0, 0.9], (MIN_UPRIGHT_SAMPLES - 1, 1)),
            np.tile([0.0, 0.0, 1.5], (MIN_UPRIGHT_SAMPLES - 1, 1)),
            rf"^body size: {MIN_UPRIGHT_SAMPLES - 1} upright samples",
        ),
        (
            np.tile([0.0, 0.0, 0.9], (50, 1)),
            np.tile([0.5, 0.0, 1.0], (50, 1)),  # leaning 79 degrees: never upright
            r"^body size: 0 upright samples",
        ),
        (
            np.tile([0.0, 0.0, 2.0], (50, 1)),
            np.tile([0.0, 0.0, 2.6], (50, 1)),
            r"gives a height of 3\.74\d m, outside \(0\.5, 2\.5\) m",
        ),
    ],
)
def test_bad_tracks_are_refused_with_a_reason(waist, head, message):
    with pytest.raises(ValueError, match=message):
        measure_body(waist, head)


def test_no_frames_and_a_bad_ground_are_refused():
    with pytest.raises(ValueError, match="^body size: no tracking frames"):
        calibrate_frames([])
    with pytest.raises(ValueError, match="^ground_z: expected a finite height"):
        measure_body(np.zeros((50, 3)), np.ones((50, 3)), ground_z=math.nan)


def test_the_ground_height_is_taken_off_the_waist():
    _, waist, head = _tracks("synthetic:standing?height=1.7&duration=5")
    on_floor = measure_body(waist, head)
    raised = measure_body(waist + [0.0, 0.0, 0.3], head + [0.0, 0.0, 0.3], ground_z=0.3)
    assert raised.height_m == pytest.approx(on_floor.height_m, abs=1e-9)
    assert raised.waist_height_m == pytest.approx(on_floor.waist_height_m, abs=1e-9)


def test_the_torso_range_is_the_one_build_model_accepts():
    from footfall.client.body.skeleton import build_model

    shortest, longest = torso_length_range(1.7)
    assert longest / shortest == pytest.approx(TORSO_SCALE_RANGE[1] / TORSO_SCALE_RANGE[0])
    table = Kinematics(build_model(1.7)).forward(build_model(1.7).rest_pose()).positions
    table_torso = np.linalg.norm(table[SEGMENT_INDEX["head"]] - table[SEGMENT_INDEX["pelvis"]])
    assert shortest == pytest.approx(TORSO_SCALE_RANGE[0] * table_torso, rel=1e-12)
    for inside in (shortest * 1.000001, longest * 0.999999):
        build_model(1.7, torso_length_m=inside)
    for outside in (shortest * 0.9999, longest * 1.0001):
        with pytest.raises(ValueError, match="^torso_length_m: expected"):
            build_model(1.7, torso_length_m=outside)


def test_avatar_config_refuses_a_bad_torso_length():
    with pytest.raises(ValueError, match="^torso_length_m: expected a finite length"):
        AvatarConfig(torso_length_m=-0.1)
    with pytest.raises(ValueError, match="^torso_length_m: expected"):
        Avatar(AvatarConfig(height_m=1.75, torso_length_m=0.1))  # outside the model's range
