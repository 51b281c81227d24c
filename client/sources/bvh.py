"""BVH motion files as tracking input (positions and orientations by forward kinematics).

Parsing and forward kinematics (pure numpy, vectorized over frames):

* Rotation channels are applied in the order listed, as intrinsic rotations
  (``ZXY`` means ``R = Rz · Rx · Ry``); a joint's world transform is its
  parent's times ``T(translation) · R``.
* Translation of a joint: its ``OFFSET``, or its position channels. For the
  root, ``root_offset="add"`` (default) uses OFFSET + channels,
  ``"ignore"`` the channels alone (some exporters write absolute root
  positions and a non-zero OFFSET). A non-root joint with position channels
  uses them in place of its OFFSET when their first frame equals the OFFSET
  (the usual "all joints have 6 channels" export), else adds them.
* Units: ``scale`` in metres per file unit; ``"auto"`` (default) takes
  centimetres (0.01) when the rest skeleton is taller than 10 units, else
  metres (1.0). Inches need ``scale=0.0254``.
* Axes: BVH is Y-up by convention; ``up="y"`` (default) maps a BVH vector to
  the Z-up world by a +90° rotation about x, ``(x, y, z) -> (x, -z, y)``;
  ``up="z"`` keeps the axes.
* Floor: ``floor="feet"`` (default) shifts z so that the lowest foot or toe
  point over the clip is 0 (as the shared mocap CSVs); ``floor="none"``
  keeps the file's heights (also used when the file has no feet).

Joint names: ``DEFAULT_JOINTS`` lists, per part, candidate joint names of
common rigs (CMU/Motionbuilder ``Hips/Head/LeftHand``, Bandai
``Hips/Head/Hand_L``, iClone ``CC_Base_Hip/CC_Base_L_Hand``, Daz
``hip/head/lHand``, Mixamo ``mixamorig:LeftHand``, 3ds Max Biped
``Bip01 L Hand``); the first joint found (case-insensitive) is used, the
pelvis falls back to the root. ``body_map`` overrides it part by part with a
joint name or a list of candidates.

Orientations: ``O = R0 · R_world(joint) · C``, where R0 is the axis change
above and ``C`` is the rest-pose correction of the part: a signed axis
permutation telling which local axes of the joint are the segment's forward,
left and up (``footfall.client.tracking``: x forward, y left, z up; hands in the
palms-down T-pose frame). ``AXIS_MAPS`` holds them per rig family, written
``"+z+x+y"`` = forward +z, left +x, up +y (the BVH convention of a T-pose
facing +Z). Override with the option ``axes_<part>=+z+x+y``.

Truth: ankle (``left_foot``/``right_foot``) and toe joints, when present.
Options of a spec ``walk.bvh?key=value``: ``scale``, ``up``,
``root_offset``, ``floor``, ``axes_<part>``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from footfall.client.sources.base import RawSamples
from footfall.client.sources.rotations import make_continuous, quaternion_from_matrix
from footfall.client.tracking import TRACKED_PARTS, TRUTH_PARTS

ALL_PARTS = TRACKED_PARTS + TRUTH_PARTS

DEFAULT_JOINTS: dict[str, tuple[str, ...]] = {
    "head": ("Head", "CC_Base_Head", "mixamorig:Head", "Bip01 Head", "head"),
    "left_hand": (
        "LeftHand",
        "Hand_L",
        "lHand",
        "CC_Base_L_Hand",
        "mixamorig:LeftHand",
        "Bip01 L Hand",
        "LeftWrist",
        "l_wrist",
        "L_Hand",
    ),
    "right_hand": (
        "RightHand",
        "Hand_R",
        "rHand",
        "CC_Base_R_Hand",
        "mixamorig:RightHand",
        "Bip01 R Hand",
        "RightWrist",
        "r_wrist",
        "R_Hand",
    ),
    "pelvis": ("Hips", "hip", "Pelvis", "CC_Base_Hip", "mixamorig:Hips", "Bip01 Pelvis", "Root"),
    "left_foot": (
        "LeftFoot",
        "Foot_L",
        "lFoot",
        "CC_Base_L_Foot",
        "mixamorig:LeftFoot",
        "Bip01 L Foot",
        "LeftAnkle",
        "L_Ankle",
    ),
    "right_foot": (
        "RightFoot",
        "Foot_R",
        "rFoot",
        "CC_Base_R_Foot",
        "mixamorig:RightFoot",
        "Bip01 R Foot",
        "RightAnkle",
        "R_Ankle",
    ),
    "left_toe": (
        "LeftToeBase",
        "LeftToe",
        "Toes_L",
        "Toe_L",
        "lToe",
        "CC_Base_L_ToeBase",
        "mixamorig:LeftToeBase",
        "Bip01 L Toe0",
    ),
    "right_toe": (
        "RightToeBase",
        "RightToe",
        "Toes_R",
        "Toe_R",
        "rToe",
        "CC_Base_R_ToeBase",
        "mixamorig:RightToeBase",
        "Bip01 R Toe0",
    ),
}
"""Candidate joint names per part, tried in order (case-insensitive)."""

STANDARD_AXES = "+z+x+y"
"""Forward/left/up of a joint in the BVH convention: a T-pose facing +Z, Y up."""

AXIS_MAPS: dict[str, dict[str, str]] = {
    "standard": {part: STANDARD_AXES for part in TRACKED_PARTS},
    "iclone": {
        "head": STANDARD_AXES,
        "pelvis": STANDARD_AXES,
        "left_hand": "+z+y-x",
        "right_hand": "+z-y+x",
    },
    "bandai": {
        "pelvis": "+z-y+x",
        "head": "+y+z+x",
        "left_hand": "+z+x+y",
        "right_hand": "-z+x-y",
    },
}
"""Rest-pose corrections per rig family (forward/left/up local axes of each
part's joint). ``standard``: rigs whose zero-rotation pose is an upright
T-pose facing +Z, palms down (CMU, Daz, PyMO, Mixamo); ``iclone``:
Character Creator bone-aligned hands (``CC_Base_*``); ``bandai``: the
bone-aligned Bandai Namco rig (``Hand_L``/``UpperLeg_L``). The rig is
recognized from the joint names (``rig_family``)."""

OPTIONS = ("scale", "up", "root_offset", "floor") + tuple(f"axes_{p}" for p in TRACKED_PARTS)


@dataclass(frozen=True)
class BvhJoint:
    """One joint of a BVH hierarchy.

    Attributes:
        name: Joint name (``"<parent>/End"`` for an End Site).
        parent: Index of the parent joint, ``-1`` for the root.
        offset: ``(3,)`` OFFSET in file units.
        channels: Channel names, e.g. ``("Xposition", "Zrotation")``.
        first_channel: Column of the first channel in a MOTION row.
    """

    name: str
    parent: int
    offset: np.ndarray
    channels: tuple[str, ...]
    first_channel: int


@dataclass(frozen=True)
class BvhMotion:
    """A parsed BVH file.

    Attributes:
        joints: Joints in file order (parents before children).
        frame_time_s: Time between frames, in s.
        motion: ``(F, C)`` channel values (degrees for rotations).
    """

    joints: tuple[BvhJoint, ...]
    frame_time_s: float
    motion: np.ndarray

    def index(self, name: str) -> int:
        """Index of a joint by name (case-insensitive); -1 when absent."""
        lowered = name.lower()
        for k, joint in enumerate(self.joints):
            if joint.name.lower() == lowered:
                return k
        return -1


def parse_bvh(text: str, source: str = "BVH") -> BvhMotion:
    """Parse the text of a BVH file.

    Args:
        text: File contents.
        source: Name used in error messages (e.g. the path).

    Raises:
        ValueError: On a malformed hierarchy or motion section.
    """
    tokens = text.split()
    position = 0

    def take() -> str:
        nonlocal position
        if position >= len(tokens):
            raise ValueError(f"{source}: unexpected end of file in the HIERARCHY section")
        token = tokens[position]
        position += 1
        return token

    def expect(word: str) -> None:
        token = take()
        if token.upper() != word:
            raise ValueError(f"{source}: expected {word!r}, got {token!r}")

    def number(what: str) -> float:
        token = take()
        try:
            return float(token)
        except ValueError:
            raise ValueError(f"{source}: expected a number for {what}, got {token!r}") from None

    expect("HIERARCHY")
    joints: list[BvhJoint] = []
    stack: list[int] = []
    channel_count = 0
    keyword = take()
    if keyword.upper() != "ROOT":
        raise ValueError(f"{source}: expected 'ROOT', got {keyword!r}")
    while True:
        if keyword.upper() in ("ROOT", "JOINT"):
            name_tokens = []
            while position < len(tokens) and tokens[position] != "{":
                name_tokens.append(take())
            name = " ".join(name_tokens)
            take()
            expect("OFFSET")
            offset = np.array([number(f"the OFFSET of {name}") for _ in range(3)])
            channels: tuple[str, ...] = ()
            if position < len(tokens) and tokens[position].upper() == "CHANNELS":
                take()
                count = int(number(f"the CHANNELS count of {name}"))
                channels = tuple(take() for _ in range(count))
                for channel in channels:
                    if channel.lower() not in _CHANNEL_AXES:
                        raise ValueError(f"{source}: unknown channel {channel!r} of joint {name}")
            parent = stack[-1] if stack else -1
            joints.append(BvhJoint(name, parent, offset, channels, channel_count))
            channel_count += len(channels)
            stack.append(len(joints) - 1)
        elif keyword.upper() == "END":
            expect("SITE")
            expect("{")
            expect("OFFSET")
            offset = np.array([number("an End Site OFFSET") for _ in range(3)])
            if not stack:
                raise ValueError(f"{source}: End Site outside a joint")
            parent = stack[-1]
            joints.append(BvhJoint(f"{joints[parent].name}/End", parent, offset, (), channel_count))
            expect("}")
        elif keyword == "}" and stack:
            stack.pop()
            if not stack:
                break
        else:
            raise ValueError(f"{source}: expected JOINT, End Site or '}}', got {keyword!r}")
        keyword = take()
    expect("MOTION")
    expect("FRAMES:")
    frames = int(number("Frames"))
    expect("FRAME")
    expect("TIME:")
    frame_time = number("Frame Time")
    if not frame_time > 0:
        raise ValueError(f"{source}: expected a Frame Time > 0, got {frame_time}")
    values = tokens[position:]
    if len(values) < frames * channel_count:
        raise ValueError(
            f"{source}: expected {frames} frames of {channel_count} channels, "
            f"got {len(values)} values"
        )
    try:
        motion = np.array(values[: frames * channel_count], dtype=float)
    except ValueError:
        raise ValueError(f"{source}: expected numbers in the MOTION section") from None
    return BvhMotion(tuple(joints), frame_time, motion.reshape(frames, channel_count))


_CHANNEL_AXES = {
    "xposition": 0,
    "yposition": 1,
    "zposition": 2,
    "xrotation": 0,
    "yrotation": 1,
    "zrotation": 2,
}


def _axis_rotation(axis: int, angle_rad: np.ndarray) -> np.ndarray:
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    out = np.zeros(angle_rad.shape + (3, 3))
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    out[..., axis, axis] = 1.0
    out[..., i, i] = c
    out[..., j, j] = c
    out[..., i, j] = -s
    out[..., j, i] = s
    return out


def forward_kinematics(bvh: BvhMotion, root_offset: str = "add") -> tuple[np.ndarray, np.ndarray]:
    """World positions and rotations of every joint, in file units and axes.

    Args:
        bvh: The parsed file.
        root_offset: ``"add"`` or ``"ignore"`` (see the module docstring).

    Returns:
        ``(F, J, 3)`` positions and ``(F, J, 3, 3)`` rotations (joint frame to
        BVH world).
    """
    frames = len(bvh.motion)
    count = len(bvh.joints)
    positions = np.zeros((frames, count, 3))
    rotations = np.zeros((frames, count, 3, 3))
    for k, joint in enumerate(bvh.joints):
        local_rotation = np.broadcast_to(np.eye(3), (frames, 3, 3)).copy()
        translation = np.broadcast_to(joint.offset, (frames, 3)).copy()
        position_channels = [
            (c, ch) for c, ch in enumerate(joint.channels) if ch.lower().endswith("position")
        ]
        if position_channels:
            moved = np.zeros((frames, 3))
            for c, channel in position_channels:
                moved[:, _CHANNEL_AXES[channel.lower()]] = bvh.motion[:, joint.first_channel + c]
            if joint.parent < 0:
                translation = moved + (joint.offset if root_offset == "add" else 0.0)
            elif frames and np.allclose(moved[0], joint.offset, rtol=1e-3, atol=1e-6):
                translation = moved
            else:
                translation = moved + joint.offset
        for c, channel in enumerate(joint.channels):
            if channel.lower().endswith("rotation"):
                angle = np.radians(bvh.motion[:, joint.first_channel + c])
                local_rotation = local_rotation @ _axis_rotation(
                    _CHANNEL_AXES[channel.lower()], angle
                )
        if joint.parent < 0:
            positions[:, k] = translation
            rotations[:, k] = local_rotation
        else:
            parent_rotation = rotations[:, joint.parent]
            positions[:, k] = positions[:, joint.parent] + np.einsum(
                "fij,fj->fi", parent_rotation, translation
            )
            rotations[:, k] = parent_rotation @ local_rotation
    return positions, rotations


def rig_family(bvh: BvhMotion) -> str:
    """Rig family of ``AXIS_MAPS`` recognized from the joint names."""
    names = {joint.name for joint in bvh.joints}
    if any(name.startswith("CC_Base_") for name in names):
        return "iclone"
    if "Hand_L" in names and "Hips" in names:
        return "bandai"
    return "standard"


def axis_matrix(spec: str) -> np.ndarray:
    """Rest-pose correction ``C`` from ``"+z+x+y"`` (forward, left, up local axes).

    Raises:
        ValueError: Unless three signed distinct axes forming a rotation.
    """
    text = spec.replace(" ", "+").strip().lower()
    if len(text) != 6 or any(text[k] not in "+-" or text[k + 1] not in "xyz" for k in (0, 2, 4)):
        raise ValueError(f"axes: expected three signed axes like '+z+x+y', got {spec!r}")
    columns = []
    for k in (0, 2, 4):
        vector = np.zeros(3)
        vector["xyz".index(text[k + 1])] = 1.0 if text[k] == "+" else -1.0
        columns.append(vector)
    matrix = np.stack(columns, axis=1)
    if abs(np.linalg.det(matrix) - 1.0) > 1e-9:
        raise ValueError(f"axes: expected a right-handed forward/left/up triple, got {spec!r}")
    return matrix


def _scale(bvh: BvhMotion, option: str, up_axis: int) -> float:
    if option != "auto":
        try:
            value = float(option)
        except ValueError:
            raise ValueError(f"scale: expected 'auto' or a number, got {option!r}") from None
        if not (np.isfinite(value) and value > 0):
            raise ValueError(f"scale: expected a number > 0, got {option!r}")
        return value
    rest = np.zeros((len(bvh.joints), 3))
    for k, joint in enumerate(bvh.joints):
        rest[k] = joint.offset + (rest[joint.parent] if joint.parent >= 0 else 0.0)
    height = float(np.ptp(rest[:, up_axis]))
    return 0.01 if height > 10.0 else 1.0


def _resolve(bvh: BvhMotion, body_map: Mapping[str, object] | None, source: str) -> dict[str, int]:
    table: dict[str, tuple[str, ...]] = dict(DEFAULT_JOINTS)
    for part, names in (body_map or {}).items():
        key = "pelvis" if part == "waist" else part
        if key not in ALL_PARTS:
            raise ValueError(f"body_map: expected parts among {', '.join(ALL_PARTS)}, got {part!r}")
        if isinstance(names, str):
            table[key] = (names,)
        elif isinstance(names, Sequence) and all(isinstance(n, str) for n in names):
            table[key] = tuple(str(n) for n in names)
        else:
            raise ValueError(f"body_map[{part!r}]: expected a joint name or a list, got {names!r}")
    found: dict[str, int] = {}
    for part in ALL_PARTS:
        for name in table[part]:
            index = bvh.index(name)
            if index >= 0:
                found[part] = index
                break
    if "pelvis" not in found:
        found["pelvis"] = 0
    missing = [part for part in TRACKED_PARTS if part not in found]
    if missing:
        raise ValueError(
            f"{source}: no joint for {', '.join(missing)} (tried "
            + "; ".join(f"{p}: {', '.join(table[p])}" for p in missing)
            + "); pass body_map={part: joint name}"
        )
    return found


def read_bvh_tracking(
    path: str | Path,
    *,
    body_map: Mapping[str, object] | None = None,
    options: Mapping[str, str] | None = None,
) -> RawSamples:
    """Read a BVH file as raw tracking samples (Z-up world, metres).

    Args:
        path: The file.
        body_map: Part name to joint name (or candidates), over ``DEFAULT_JOINTS``.
        options: ``scale``, ``up``, ``root_offset``, ``floor``, ``axes_<part>``
            (see the module docstring).

    Returns:
        Raw samples at the file's frame rate.

    Raises:
        ValueError: On a missing or malformed file, an unknown option or
            value, or a tracked part with no joint.
    """
    path = Path(path)
    options = dict(options or {})
    unknown = sorted(set(options) - set(OPTIONS))
    if unknown:
        raise ValueError(f"BVH option: expected one of {', '.join(OPTIONS)}, got {unknown[0]!r}")
    try:
        text = path.read_text(encoding="utf-8", errors="replace")
    except FileNotFoundError:
        raise ValueError(f"{path}: no such file") from None
    bvh = parse_bvh(text, str(path))
    if len(bvh.motion) == 0:
        raise ValueError(f"{path}: expected at least one frame, got none")
    up = options.get("up", "y").lower()
    if up not in ("y", "z"):
        raise ValueError(f"up: expected 'y' or 'z', got {up!r}")
    root_offset = options.get("root_offset", "add").lower()
    if root_offset not in ("add", "ignore"):
        raise ValueError(f"root_offset: expected 'add' or 'ignore', got {root_offset!r}")
    floor = options.get("floor", "feet").lower()
    if floor not in ("feet", "none"):
        raise ValueError(f"floor: expected 'feet' or 'none', got {floor!r}")
    scale = _scale(bvh, options.get("scale", "auto"), 1 if up == "y" else 2)
    joints = _resolve(bvh, body_map, str(path))
    axis_change = (
        np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]) if up == "y" else np.eye(3)
    )
    family = AXIS_MAPS[rig_family(bvh)]

    world_positions, world_rotations = forward_kinematics(bvh, root_offset)
    frames = len(bvh.motion)
    positions = np.full((frames, len(TRACKED_PARTS), 3), np.nan)
    orientations = np.full((frames, len(TRACKED_PARTS), 4), np.nan)
    for p, part in enumerate(TRACKED_PARTS):
        k = joints[part]
        positions[:, p] = scale * world_positions[:, k] @ axis_change.T
        correction = axis_matrix(options.get(f"axes_{part}", family[part]))
        matrices = axis_change @ world_rotations[:, k] @ correction
        orientations[:, p] = quaternion_from_matrix(matrices)
    truth: np.ndarray | None = None
    if any(part in joints for part in TRUTH_PARTS):
        truth = np.full((frames, len(TRUTH_PARTS), 3), np.nan)
        for p, part in enumerate(TRUTH_PARTS):
            if part in joints:
                truth[:, p] = scale * world_positions[:, joints[part]] @ axis_change.T
        if floor == "feet":
            lowest = float(np.nanmin(truth[..., 2]))
            positions[..., 2] -= lowest
            truth[..., 2] -= lowest
    return RawSamples(
        times=np.arange(frames) * bvh.frame_time_s,
        positions=positions,
        orientations=make_continuous(orientations),
        truth=truth,
    )
