import bvhio
import numpy as np
import pytest
from body_poses import random_solved_poses

from footfall.client.body import Body
from footfall.client.bvh_export import JOINT_CHANNELS, ROOT_CHANNELS, WORLD_TO_BVH, write_bvh


@pytest.fixture(scope="module")
def run():
    body = Body()
    return body, random_solved_poses(body, 6, 8)


def read_positions(path, names):
    """World joint positions of every frame, as the independent reader computes them."""
    root = bvhio.readAsHierarchy(str(path))
    frames = []
    for frame in range(len(root.Keyframes)):
        root.loadPose(frame)
        by_name = {joint.Name: np.array(joint.PositionWorld) for joint, _, _ in root.layout()}
        frames.append(np.array([by_name[name] for name in names]))
    return np.array(frames)


@pytest.mark.parametrize(("unit", "scale"), [("cm", 100.0), ("m", 1.0)])
def test_independent_reader_gets_the_same_joint_positions_within_a_millimetre(
    tmp_path, run, unit, scale
):
    body, poses = run
    path = write_bvh(tmp_path / "run.bvh", body.skeleton, poses, 0.01, unit=unit)
    read = read_positions(path, body.skeleton.segment_names)
    expected = np.array([pose.segment_positions for pose in poses]) @ WORLD_TO_BVH.T * scale
    assert read.shape == expected.shape
    assert np.abs(read - expected).max() / scale < 1e-3


def test_file_declares_one_hierarchy_channels_and_the_frame_time(tmp_path, run):
    body, poses = run
    path = write_bvh(tmp_path / "run.bvh", body.skeleton, poses, 1.0 / 120.0)
    text = path.read_text()
    assert text.count("ROOT ") == 1
    assert text.count("JOINT ") == len(body.skeleton.segment_names) - 1
    assert f"CHANNELS 6 {' '.join(ROOT_CHANNELS)}" in text
    assert text.count(f"CHANNELS 3 {' '.join(JOINT_CHANNELS)}") == 20
    assert "Frames: 6" in text
    assert "Frame Time: 0.00833333" in text
    container = bvhio.readAsBvh(str(path))
    assert container.FrameTime == pytest.approx(1.0 / 120.0, rel=1e-6)
    assert container.FrameCount == 6


def test_rest_pose_offsets_are_the_skeleton_in_centimetres_y_up(tmp_path):
    body = Body()
    state = body.kinematics.forward(body.model.rest_pose())
    arrays = (state.positions[None], np.tile([1.0, 0.0, 0.0, 0.0], (1, 21, 1)))
    path = write_bvh(tmp_path / "rest.bvh", body.skeleton, arrays, 0.01)
    root = bvhio.readAsBvh(str(path)).Root
    thigh = next(joint for joint, _, _ in root.layout() if joint.Name == "left_thigh")
    hip = body.model.joint_offsets[body.model.segment_names.index("left_thigh")] * 100.0
    # World (x forward, y left, z up) -> BVH (x left, y up, z forward).
    assert tuple(thigh.Offset) == pytest.approx((hip[1], hip[2], hip[0]), abs=1e-6)


def test_avatar_states_or_arrays_are_accepted(tmp_path, run):
    body, poses = run
    arrays = (
        np.array([p.segment_positions for p in poses]),
        np.array([p.segment_orientations for p in poses]),
    )
    from_arrays = write_bvh(tmp_path / "a.bvh", body.skeleton, arrays, 0.01).read_text()
    from_poses = write_bvh(tmp_path / "b.bvh", body.skeleton, poses, 0.01).read_text()
    assert from_arrays == from_poses


@pytest.mark.parametrize(
    ("poses", "frame_time", "unit", "message"),
    [
        ([], 0.01, "cm", "poses: expected at least one pose, got none"),
        (None, 0.0, "cm", "frame_time_s: expected a finite time > 0 s, got 0.0"),
        (None, 0.01, "mm", "unit: expected one of ('cm', 'm'), got 'mm'"),
    ],
)
def test_bad_input_is_rejected(tmp_path, run, poses, frame_time, unit, message):
    body, good = run
    with pytest.raises(ValueError) as error:
        write_bvh(
            tmp_path / "x.bvh", body.skeleton, good if poses is None else poses, frame_time, unit
        )
    assert str(error.value) == message
