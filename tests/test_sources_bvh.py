"""BVH input (footfall.client.sources.bvh): parsing, forward kinematics checked by hand, mapping."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from footfall.client.sources import load_recording, open_source
from footfall.client.sources.bvh import (
    axis_matrix,
    forward_kinematics,
    parse_bvh,
    read_bvh_tracking,
    rig_family,
)
from footfall.client.sources.rotations import matrix_from_quaternion
from footfall.client.tracking import HEAD, LEFT_HAND, PELVIS, RIGHT_HAND

# A tiny CMU-style rig in centimetres, Y up, facing +Z, left = +X.
HIERARCHY = """HIERARCHY
ROOT {hips}
{{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT Spine
  {{
    OFFSET 0 10 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    JOINT {head}
    {{
      OFFSET 0 50 0
      CHANNELS 3 Zrotation Xrotation Yrotation
      End Site
      {{
        OFFSET 0 10 0
      }}
    }}
    JOINT LeftArm
    {{
      OFFSET 20 40 0
      CHANNELS 3 Zrotation Xrotation Yrotation
      JOINT {left_hand}
      {{
        OFFSET 50 0 0
        CHANNELS 3 Zrotation Xrotation Yrotation
        End Site
        {{
          OFFSET 10 0 0
        }}
      }}
    }}
    JOINT RightArm
    {{
      OFFSET -20 40 0
      CHANNELS 3 Zrotation Xrotation Yrotation
      JOINT RightHand
      {{
        OFFSET -50 0 0
        CHANNELS 3 Zrotation Xrotation Yrotation
        End Site
        {{
          OFFSET -10 0 0
        }}
      }}
    }}
  }}
  JOINT LeftUpLeg
  {{
    OFFSET 10 0 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    JOINT LeftFoot
    {{
      OFFSET 0 -80 0
      CHANNELS 3 Zrotation Xrotation Yrotation
      JOINT LeftToeBase
      {{
        OFFSET 0 -5 15
        End Site
        {{
          OFFSET 0 0 5
        }}
      }}
    }}
  }}
  JOINT RightUpLeg
  {{
    OFFSET -10 0 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    JOINT RightFoot
    {{
      OFFSET 0 -80 0
      CHANNELS 3 Zrotation Xrotation Yrotation
      End Site
      {{
        OFFSET 0 -5 15
      }}
    }}
  }}
}}
"""
CHANNELS = 6 + 3 * 10


def _write(
    tmp_path: Path,
    frames: list[list[float]],
    names: dict[str, str] | None = None,
    frame_time: float = 1 / 30,
) -> Path:
    names = {"hips": "Hips", "head": "Head", "left_hand": "LeftHand", **(names or {})}
    rows = "\n".join(" ".join(f"{v:g}" for v in row) for row in frames)
    text = HIERARCHY.format(**names) + (
        f"MOTION\nFrames: {len(frames)}\nFrame Time: {frame_time}\n{rows}\n"
    )
    path = tmp_path / "tiny.bvh"
    path.write_text(text)
    return path


def _frame(
    root: tuple[float, float, float], **rotations: tuple[float, float, float]
) -> list[float]:
    """One MOTION row: root position, then (Z, X, Y) degrees per joint in file order."""
    order = [
        "Hips",
        "Spine",
        "Head",
        "LeftArm",
        "LeftHand",
        "RightArm",
        "RightHand",
        "LeftUpLeg",
        "LeftFoot",
        "RightUpLeg",
        "RightFoot",
    ]
    row = list(root)
    for name in order:
        row += list(rotations.get(name, (0.0, 0.0, 0.0)))
    return row


def test_parse_hierarchy_and_channels(tmp_path: Path) -> None:
    path = _write(tmp_path, [_frame((0, 90, 0))])
    bvh = parse_bvh(path.read_text())
    names = [joint.name for joint in bvh.joints]
    assert names[:3] == ["Hips", "Spine", "Head"]
    assert "Head/End" in names and "RightFoot/End" in names
    assert bvh.motion.shape == (1, CHANNELS)
    assert bvh.joints[bvh.index("lefthand")].parent == bvh.index("LeftArm")


def test_positions_match_hand_computed_forward_kinematics(tmp_path: Path) -> None:
    rest = _frame((0, 90, 0))
    turned = _frame((10, 90, 20), Hips=(0.0, 0.0, 90.0))  # Yrotation 90° at the root
    bent = _frame((0, 90, 0), Spine=(0.0, 90.0, 0.0))  # spine pitched 90° about X
    raw = read_bvh_tracking(_write(tmp_path, [rest, turned, bent]))
    # Floor: the lowest toe point is at y = 90 - 85 = 5 cm in every frame -> z -= 0.05 m.
    # Rest, BVH (x, y, z) -> world (x, -z, y), cm -> m.
    np.testing.assert_allclose(raw.positions[0, PELVIS], [0.0, 0.0, 0.85], atol=1e-12)
    np.testing.assert_allclose(raw.positions[0, HEAD], [0.0, 0.0, 1.45], atol=1e-12)
    np.testing.assert_allclose(raw.positions[0, LEFT_HAND], [0.7, 0.0, 1.35], atol=1e-12)
    np.testing.assert_allclose(raw.positions[0, RIGHT_HAND], [-0.7, 0.0, 1.35], atol=1e-12)
    # Turned: Ry(90°) maps the arm vector (70, 50, 0) to (0, 50, -70); plus root (10, 90, 20).
    np.testing.assert_allclose(raw.positions[1, LEFT_HAND], [0.10, 0.50, 1.35], atol=1e-12)
    # Bent: Rx(90°) maps the spine-to-head (0, 50, 0) to (0, 0, 50): head at (0, 100, 50).
    np.testing.assert_allclose(raw.positions[2, HEAD], [0.0, -0.5, 0.95], atol=1e-12)
    assert raw.truth is not None
    np.testing.assert_allclose(raw.truth[0, 0], [0.1, 0.0, 0.05], atol=1e-12)  # left ankle
    np.testing.assert_allclose(raw.truth[0, 2], [0.1, -0.15, 0.0], atol=1e-12)  # left toe
    assert np.isnan(raw.truth[:, 3]).all()  # no right toe joint in this rig
    np.testing.assert_allclose(raw.times, [0.0, 1 / 30, 2 / 30])


def test_orientations_are_segment_frames(tmp_path: Path) -> None:
    rest = _frame((0, 90, 0))
    turned = _frame((0, 90, 0), Hips=(0.0, 0.0, 90.0))
    raw = read_bvh_tracking(_write(tmp_path, [rest, turned]))
    rotation = matrix_from_quaternion(raw.orientations)
    # At rest the actor faces +Z_bvh = -y in the world, left +X_bvh = +x, up +z.
    np.testing.assert_allclose(rotation[0, PELVIS], [[0, 1, 0], [-1, 0, 0], [0, 0, 1]], atol=1e-12)
    # Yrotation 90° turns the facing direction to +X_bvh = +x.
    np.testing.assert_allclose(rotation[1, PELVIS][:, 0], [1, 0, 0], atol=1e-12)
    np.testing.assert_allclose(rotation[1, HEAD][:, 0], [1, 0, 0], atol=1e-12)


def test_options_scale_up_root_offset_floor(tmp_path: Path) -> None:
    path = _write(tmp_path, [_frame((0, 90, 0))])
    metres = read_bvh_tracking(path, options={"scale": "1", "floor": "none"})
    np.testing.assert_allclose(metres.positions[0, PELVIS], [0.0, 0.0, 90.0])
    z_up = read_bvh_tracking(path, options={"up": "z", "floor": "none"})
    np.testing.assert_allclose(z_up.positions[0, HEAD], [0.0, 1.5, 0.0], atol=1e-12)
    text = path.read_text().replace("ROOT Hips\n{\n  OFFSET 0 0 0", "ROOT Hips\n{\n  OFFSET 0 5 0")
    path.write_text(text)
    added = read_bvh_tracking(path, options={"floor": "none"})
    ignored = read_bvh_tracking(path, options={"floor": "none", "root_offset": "ignore"})
    np.testing.assert_allclose(added.positions[0, PELVIS, 2], 0.95)
    np.testing.assert_allclose(ignored.positions[0, PELVIS, 2], 0.90)


@pytest.mark.parametrize(
    ("names", "family"),
    [
        ({}, "standard"),
        ({"hips": "CC_Base_Hip", "head": "CC_Base_Head", "left_hand": "CC_Base_L_Hand"}, "iclone"),
        ({"left_hand": "Hand_L"}, "bandai"),
    ],
)
def test_joint_names_of_common_rigs(tmp_path: Path, names: dict[str, str], family: str) -> None:
    path = _write(tmp_path, [_frame((0, 90, 0))], names)
    bvh = parse_bvh(path.read_text())
    assert rig_family(bvh) == family
    raw = read_bvh_tracking(path)
    np.testing.assert_allclose(raw.positions[0, LEFT_HAND], [0.7, 0.0, 1.35], atol=1e-12)


def test_body_map_overrides_and_missing_joint(tmp_path: Path) -> None:
    path = _write(tmp_path, [_frame((0, 90, 0))], {"head": "Skull", "left_hand": "Paw"})
    with pytest.raises(ValueError, match="no joint for head, left_hand"):
        read_bvh_tracking(path)
    raw = read_bvh_tracking(path, body_map={"head": "skull", "left_hand": ["Nope", "Paw"]})
    np.testing.assert_allclose(raw.positions[0, HEAD], [0.0, 0.0, 1.45], atol=1e-12)
    with pytest.raises(ValueError, match="body_map: expected parts among head"):
        read_bvh_tracking(path, body_map={"tail": "Hips"})


def test_open_source_with_options_in_the_spec(tmp_path: Path) -> None:
    frames = [_frame((0.0, 90.0, 3.0 * k)) for k in range(31)]  # walks 3 cm/frame along +Z_bvh
    path = _write(tmp_path, frames)
    recording = load_recording(f"{path}?floor=none", rate_hz=100.0)
    assert len(recording.times) == 101
    np.testing.assert_allclose(recording.positions[:, PELVIS, 1], -0.9 * recording.times, atol=1e-9)
    source = open_source(str(path), body_map={"waist": "Hips"})
    assert source.name == "tiny"


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"units": "cm"}, "BVH option: expected one of scale, up, root_offset, floor"),
        ({"up": "x"}, "up: expected 'y' or 'z', got 'x'"),
        ({"scale": "big"}, "scale: expected 'auto' or a number, got 'big'"),
        ({"axes_head": "+x+x+y"}, "axes: expected a right-handed forward/left/up triple"),
    ],
)
def test_bad_options(tmp_path: Path, options: dict[str, str], message: str) -> None:
    path = _write(tmp_path, [_frame((0, 90, 0))])
    with pytest.raises(ValueError, match=message.replace("(", r"\(")):
        read_bvh_tracking(path, options=options)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("MOTION", "expected 'HIERARCHY', got 'MOTION'"),
        ("HIERARCHY\nROOT Hips\n{\nOFFSET 0 0", "unexpected end of file"),
        ("HIERARCHY\nROOT Hips\n{\nOFFSET 0 0 0\nCHANNELS 1 Wrotation\n}", "unknown channel"),
        (
            "HIERARCHY\nROOT Hips\n{\nOFFSET 0 0 0\nCHANNELS 1 Xrotation\n}\n"
            "MOTION\nFrames: 2\nFrame Time: 0.1\n0\n",
            "expected 2 frames of 1 channels, got 1 values",
        ),
    ],
)
def test_malformed_files(text: str, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        parse_bvh(text, "x.bvh")


def test_axis_matrix() -> None:
    np.testing.assert_array_equal(axis_matrix("+z+x+y"), [[0, 1, 0], [0, 0, 1], [1, 0, 0]])
    with pytest.raises(ValueError, match="expected three signed axes like"):
        axis_matrix("zxy")


def test_forward_kinematics_with_position_channels_on_every_joint() -> None:
    text = (
        "HIERARCHY\nROOT A\n{\nOFFSET 0 0 0\nCHANNELS 3 Xposition Yposition Zposition\n"
        "JOINT B\n{\nOFFSET 0 1 0\nCHANNELS 6 Xposition Yposition Zposition Zrotation "
        "Xrotation Yrotation\nEnd Site\n{\nOFFSET 0 1 0\n}\n}\n}\n"
        "MOTION\nFrames: 2\nFrame Time: 0.1\n0 0 0 0 1 0 0 0 0\n0 0 0 0 1 0 90 0 0\n"
    )
    positions, _ = forward_kinematics(parse_bvh(text))
    np.testing.assert_allclose(positions[0, 1], [0, 1, 0])  # channels equal the OFFSET: replace
    np.testing.assert_allclose(positions[1, 2], [-1, 1, 0], atol=1e-12)  # Rz(90°) (0,1,0)
