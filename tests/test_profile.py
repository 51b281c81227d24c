"""Calibration of a whole body (sizes, offsets) and body profiles: measured, saved, reused."""

import json
import math

import numpy as np
import pytest
from operators import make_operator

from footfall.client.avatar import Avatar, AvatarConfig
from footfall.client.calibration import (
    ARM_FIT_MAX_RESIDUAL_M,
    MIN_UPRIGHT_SAMPLES,
    calibrate_frames,
    measure_profile,
)
from footfall.client.profile import (
    PROFILE_FORMAT,
    VR_TRACKERS,
    BodyProfile,
    TrackerOffsets,
    joint_positions,
    load_profile,
    save_profile,
)
from footfall.client.sources.rotations import quaternion_from_axis_angle
from footfall.client.tracking import HEAD, LEFT_HAND, PELVIS, RIGHT_HAND

OPERATORS = [(1.55, 0.94, 1.06), (1.75, 1.0, 1.0), (1.95, 1.07, 0.93)]
"""(height m, arm and torso factors on the table's): small, medium and tall operators."""


@pytest.mark.parametrize("pose", ["auto", "tpose"])
@pytest.mark.parametrize(("height", "arm", "torso"), OPERATORS)
def test_three_seconds_measure_height_and_arms_within_two_percent(height, arm, torso, pose):
    operator = make_operator(height, arm_scale=arm, torso_scale=torso, pose=pose)
    calibration = calibrate_frames(operator.recording.frames(), pose=pose)
    profile = calibration.profile
    assert len(operator.recording.times) == 301  # 3 s at 100 Hz
    assert profile.height_m == pytest.approx(height, rel=0.02)
    assert profile.arm_length_m == pytest.approx(operator.arm_length_m, rel=0.02)
    assert profile.shoulder_width_m == pytest.approx(operator.shoulder_width_m, rel=0.05)
    assert calibration.arms is not None and calibration.arms.bent_elbow
    assert (calibration.tpose_samples > MIN_UPRIGHT_SAMPLES) == (pose == "tpose")


@pytest.mark.parametrize(("height", "arm", "torso"), OPERATORS)
def test_a_headsets_offset_is_recovered_within_a_centimetre(height, arm, torso):
    worn = TrackerOffsets(head_m=(0.09, 0.01, 0.11))
    operator = make_operator(height, arm_scale=arm, torso_scale=torso, offsets=worn, seed=3)
    calibration = calibrate_frames(operator.recording.frames(), TrackerOffsets())  # no prior
    head = np.array(calibration.profile.offsets.head_m)
    assert np.linalg.norm(head - worn.head_m) < 0.01
    assert calibration.head.measured_axes == 3
    # with the offset off the headset, the torso is the body's, not the headset's
    assert calibration.profile.torso_length_m == pytest.approx(_torso(operator), rel=0.02)
    assert calibration.profile.height_m == pytest.approx(height, rel=0.02)


def _torso(operator):
    """Mid-hip to head joint of an operator's upright body, m."""
    from footfall.client.body.kinematics import Kinematics
    from footfall.client.body.skeleton import SEGMENT_INDEX

    positions = Kinematics(operator.model).forward(operator.model.rest_pose()).positions
    head, pelvis = positions[SEGMENT_INDEX["head"]], positions[SEGMENT_INDEX["pelvis"]]
    return float(np.linalg.norm(head - pelvis))


def test_a_head_that_does_not_turn_keeps_the_given_offset():
    operator = make_operator(1.7, offsets=VR_TRACKERS)
    recording = operator.recording
    orientations = recording.orientations.copy()
    orientations[:, HEAD] = orientations[:, PELVIS]  # the head turns with the pelvis only
    positions = recording.positions.copy()
    calibration = measure_profile(positions, orientations, TrackerOffsets(head_m=(0.05, 0, 0.05)))
    assert calibration.head.measured_axes == 0
    assert calibration.profile.offsets.head_m == (0.05, 0.0, 0.05)
    assert "head offset as given" in calibration.describe()


def test_hands_that_do_not_point_along_the_forearm_fall_back_to_straight_arms():
    operator = make_operator(1.75, seed=1)
    recording = operator.recording
    rng = np.random.default_rng(0)
    orientations = recording.orientations.copy()
    for hand in (LEFT_HAND, RIGHT_HAND):  # wrists bent every which way
        axis = rng.normal(size=(len(orientations), 3))
        orientations[:, hand] = quaternion_from_axis_angle(axis, rng.uniform(0.5, 1.5, len(axis)))
    calibration = measure_profile(recording.positions, orientations)
    arms = calibration.arms
    assert arms is not None and not arms.bent_elbow and arms.residual_m > ARM_FIT_MAX_RESIDUAL_M
    # never shorter than the table's, and long enough for every reach but the rarest
    from footfall.client.body.skeleton import table_arm_length

    assert calibration.profile.arm_length_m >= table_arm_length(calibration.profile.height_m)
    assert "straight arms at their longest reach" in calibration.describe()


def test_a_tpose_calibration_waits_for_the_tpose():
    operator = make_operator(1.75, pose="auto")
    with pytest.raises(ValueError, match=r"^T-pose: 0 samples with both arms out"):
        calibrate_frames(operator.recording.frames(), pose="tpose")
    with pytest.raises(ValueError, match="^pose: expected one of auto, tpose"):
        calibrate_frames(operator.recording.frames(), pose="star")


def test_the_measured_avatar_puts_its_joints_on_the_trackers_of_worn_kit():
    operator = make_operator(1.8, arm_scale=1.04, offsets=VR_TRACKERS, pose="tpose", seed=2)
    frames = operator.recording.frames()
    calibration = calibrate_frames(frames, TrackerOffsets(hand_m=VR_TRACKERS.hand_m,
                                                          waist_m=VR_TRACKERS.waist_m))
    avatar = Avatar(AvatarConfig().with_profile(calibration.profile))
    errors = []
    for frame in frames:
        avatar.step(frame)
        errors.append(avatar.last_pose.upper_body_error_max_m)
    assert np.median(errors) < 0.005 and np.percentile(errors, 95) < 0.02
    # the pelvis is the joint under the belt tracker, not the tracker
    pose = avatar.last_pose
    joints = joint_positions(frames[-1].positions, frames[-1].orientations, VR_TRACKERS)
    assert np.allclose(pose.segment_positions[0], joints[PELVIS], atol=1e-6)
    assert np.linalg.norm(pose.segment_positions[0] - frames[-1].positions[PELVIS]) > 0.1
    # and the head joint is under the headset, not at it
    head = operator.model.segment_names.index("head")
    assert np.allclose(pose.segment_positions[head], joints[HEAD], atol=1e-3)
    assert np.linalg.norm(pose.segment_positions[head] - frames[-1].positions[HEAD]) > 0.1


def test_offsets_turn_with_the_tracker_or_else_with_the_pelvis_heading():
    offsets = TrackerOffsets(head_m=(0.1, 0.0, 0.05), hand_m=(0.0, 0.07, -0.03),
                             waist_m=(-0.1, 0.0, 0.0))
    positions = np.zeros((4, 3))
    yaw = math.pi / 2  # facing +y
    quaternion = np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])
    orientations = np.tile(quaternion, (4, 1))
    joints = joint_positions(positions, orientations, offsets)
    assert np.allclose(joints[HEAD], [0.0, -0.1, -0.05])
    assert np.allclose(joints[PELVIS], [0.0, 0.1, 0.0])
    assert np.allclose(joints[LEFT_HAND], [0.07, 0.0, 0.03])  # the left hand's y is -x here
    assert np.allclose(joints[RIGHT_HAND], [-0.07, 0.0, 0.03])  # mirrored: the same place
    # no head orientation: the head's offset turns with the pelvis's heading
    orientations[HEAD] = np.nan
    assert np.allclose(joint_positions(positions, orientations, offsets)[HEAD], [0, -0.1, -0.05])
    # no orientation at all: unturned
    joints = joint_positions(positions, np.full((4, 4), np.nan), offsets)
    assert np.allclose(joints[HEAD], [-0.1, 0.0, -0.05])


def test_a_profile_round_trips_through_its_file(tmp_path):
    operator = make_operator(1.62, offsets=VR_TRACKERS)
    profile = calibrate_frames(operator.recording.frames(), VR_TRACKERS).profile
    path = tmp_path / "ann" / "ann.json"
    save_profile(path, profile)
    document = json.loads(path.read_text())
    assert document["format"] == PROFILE_FORMAT and document["version"] == 1
    loaded = load_profile(path)
    assert loaded == profile
    avatar = Avatar(AvatarConfig().with_profile(loaded))
    assert avatar.skeleton.height_m == pytest.approx(profile.height_m)
    assert AvatarConfig().with_profile(loaded).profile == BodyProfile(
        **{**loaded.__dict__, "notes": ()}
    )


@pytest.mark.parametrize(
    ("content", "message"),
    [
        ("{not json", "not JSON"),
        ('{"format": "vrm", "height_m": 1.7}', 'not a footfall profile (no "format": '),
        ('{"format": "footfall-profile", "version": 7, "height_m": 1.7}', "profile version 7"),
        ('{"format": "footfall-profile", "version": 1}', "the profile has no height_m"),
        ('{"format": "footfall-profile", "version": 1, "height_m": 1.7, "legs": 2}',
         "unknown profile key 'legs'"),
        ('{"format": "footfall-profile", "version": 1, "height_m": 3.1}',
         "height_m: expected a number in [0.5, 2.5], got 3.1"),
        ('{"format": "footfall-profile", "version": 1, "height_m": "tall"}',
         "height_m: expected a number, got 'tall'"),
        ('{"format": "footfall-profile", "version": 1, "height_m": 1.7, '
         '"offsets": {"head_m": [0, 0, 0.9]}}', "head_m: expected three finite offsets within"),
        ('{"format": "footfall-profile", "version": 1, "height_m": 1.7, '
         '"offsets": {"feet_m": [0, 0, 0]}}', "unknown offset 'feet_m'"),
        ('[1, 2]', "not a footfall profile"),
    ],
)
def test_a_bad_or_foreign_profile_gets_a_one_line_error(tmp_path, content, message):
    path = tmp_path / "bad.json"
    path.write_text(content)
    with pytest.raises(ValueError) as error:
        load_profile(path)
    text = str(error.value)
    assert text.startswith(f"{path}: ") and message in text and "\n" not in text


def test_a_missing_profile_file_is_named():
    with pytest.raises(ValueError, match=r"^nowhere\.json: cannot read the profile"):
        load_profile("nowhere.json")


@pytest.mark.parametrize(
    "clip",
    [
        "bandai2_walk_normal",  # walking: stance feet out of the straight legs' reach
        "cmu02_06_bend_scoop_iclone",  # a head beyond the spine of the tracked pelvis
        "cmu02_10_wash_self_iclone",
        "mct_walk2_markers",  # markers, not joints
    ],
)
def test_by_default_the_upper_body_is_on_the_trackers_of_real_clips(shared_data, clip):
    from footfall.client.sources import load_recording
    from footfall.evaluation.reconstruct import reconstruct

    frames = load_recording(str(shared_data / "mocap" / f"{clip}.csv")).frames()
    profile = calibrate_frames(frames).profile
    metrics = reconstruct(frames, AvatarConfig().with_profile(profile)).metrics
    assert metrics["upper_body_error_median_m"] <= 0.005
    assert metrics["upper_body_error_p95_m"] <= 0.020


def test_one_frame_and_a_whole_recording_take_their_offsets_off_alike():
    """The avatar's per-tick path (one frame, plain floats) gives the recording path's joints."""
    recording = make_operator(1.7, offsets=VR_TRACKERS, seed=5).recording
    positions, orientations = recording.positions[:40].copy(), recording.orientations[:40].copy()
    orientations[5:10, HEAD] = np.nan  # the head's orientation lost: the pelvis's heading
    orientations[10:15, PELVIS] = np.nan  # the pelvis's lost: the head's heading
    orientations[15:20, [HEAD, PELVIS]] = np.nan  # both lost: unturned
    orientations[20:25, LEFT_HAND] = np.nan
    whole = joint_positions(positions, orientations, VR_TRACKERS)
    for k in range(len(positions)):
        frame = joint_positions(positions[k], orientations[k], VR_TRACKERS)
        np.testing.assert_allclose(frame, whole[k], atol=1e-12)
    # the fallbacks were taken: without them the same frames give other joints
    intact = joint_positions(positions, recording.orientations[:40], VR_TRACKERS)
    for k in (6, 11, 16, 21):
        assert not np.allclose(whole[k], intact[k], atol=1e-6), k
