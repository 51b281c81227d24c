"""VMC protocol output: an avatar's humanoid bones as OSC over UDP.

The VMC protocol (Virtual Motion Capture; received by VSeeFace, Warudo,
EVMC4U in Unity, VMC4B in Blender) sends, per frame, one OSC bundle of
``/VMC/Ext/Root/Pos`` (the avatar's root), one ``/VMC/Ext/Bone/Pos`` per
humanoid bone (Unity ``HumanBodyBones`` name, local position and local
rotation), ``/VMC/Ext/OK 1`` and ``/VMC/Ext/T`` (the sender's time, s).

Frames: Unity's, left-handed, Y up, Z forward, metres:
``(x, y, z)_unity = (-y, z, x)_world`` (the Z-up world faces +x, its left is
+y). Each bone's local position is its origin in the parent's frame, its
local rotation the parent-relative one; the skeleton's rest pose (all joint
angles zero, a T-pose) has every local rotation the identity, as a Unity
humanoid's normalized pose does. The root carries nothing (origin, identity):
the hips bone carries the avatar's world pose.

Encoding: every message's address, type tags and bone name are built once
with python-osc; per frame only the seven floats are packed (building every
message with python-osc each frame costs more than the client's whole tick,
docs/experiments.md).
"""

from __future__ import annotations

import socket
import struct
from collections.abc import Sequence

import numpy as np
from pythonosc import osc_message_builder

from footfall.client.body.rotations import matrix_from_quaternion, quaternion_from_matrix
from footfall.state import Skeleton

HUMAN_BONES: dict[str, str] = {
    "pelvis": "Hips",
    "abdomen": "Spine",
    "thorax": "Chest",
    "neck": "Neck",
    "head": "Head",
    "left_clavicle": "LeftShoulder",
    "left_upper_arm": "LeftUpperArm",
    "left_forearm": "LeftLowerArm",
    "left_hand": "LeftHand",
    "right_clavicle": "RightShoulder",
    "right_upper_arm": "RightUpperArm",
    "right_forearm": "RightLowerArm",
    "right_hand": "RightHand",
    "left_thigh": "LeftUpperLeg",
    "left_shank": "LeftLowerLeg",
    "left_foot": "LeftFoot",
    "left_toes": "LeftToes",
    "right_thigh": "RightUpperLeg",
    "right_shank": "RightLowerLeg",
    "right_foot": "RightFoot",
    "right_toes": "RightToes",
}
"""Footfall segment -> Unity ``HumanBodyBones`` name."""

WORLD_TO_UNITY = np.array([[0.0, -1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])
"""``v_unity = WORLD_TO_UNITY @ v_world`` (a reflection: Unity is left-handed)."""

_BUNDLE = b"#bundle\x00" + struct.pack(">Q", 1)  # time tag 1: immediately


def _template(address: str, *leading: str | int) -> bytes:
    """An OSC message's bytes up to its float arguments (which follow, big-endian)."""
    builder = osc_message_builder.OscMessageBuilder(address=address)
    for value in leading:
        builder.add_arg(value)
    return builder.build().dgram


def _float_tags(template: bytes, floats: int) -> bytes:
    """``template`` with ``floats`` more ``f`` type tags (re-padded)."""
    head_end = template.index(b",")
    address = template[:head_end]
    tags_end = template.index(b"\x00", head_end)
    tags = template[head_end:tags_end] + b"f" * floats
    args = template[(tags_end + 4) & ~3 :]
    return address + tags + b"\x00" * (4 - len(tags) % 4) + args


def vmc_bones(
    skeleton: Skeleton, positions: np.ndarray, orientations: np.ndarray
) -> list[tuple[str, np.ndarray, np.ndarray]]:
    """Each mapped segment's bone, local position ``(3,)`` and rotation ``(4,)`` (xyzw), Unity.

    Args:
        skeleton: The avatar's skeleton.
        positions: ``(S, 3)`` world segment origins, m.
        orientations: ``(S, 4)`` world segment orientations (w, x, y, z).
    """
    to_unity = WORLD_TO_UNITY
    rotations = matrix_from_quaternion(np.asarray(orientations, float))
    positions = np.asarray(positions, float)
    parents = np.asarray(skeleton.parents)
    above = np.where(parents < 0, np.arange(len(parents)), parents)
    parent_rotations = np.where((parents < 0)[:, None, None], np.eye(3), rotations[above])
    offsets = np.where((parents < 0)[:, None], positions, positions - positions[above])
    local_rotations = np.swapaxes(parent_rotations, 1, 2) @ rotations
    local_positions = np.einsum("sji,sj->si", parent_rotations, offsets) @ to_unity.T
    wxyz = quaternion_from_matrix(to_unity @ local_rotations @ to_unity.T)
    xyzw = np.concatenate([wxyz[:, 1:], wxyz[:, :1]], axis=1)
    return [
        (HUMAN_BONES[segment], local_positions[k], xyzw[k])
        for k, segment in enumerate(skeleton.segment_names)
        if segment in HUMAN_BONES
    ]


class VmcSender:
    """Sends an avatar's pose as one VMC bundle per call, over UDP.

    Args:
        host: Receiver address.
        port: Receiver UDP port (VSeeFace and EVMC4U listen on 39539 by default).
        skeleton: The avatar's skeleton (its segment names choose the bones).

    Raises:
        ValueError: For a port out of range or a host that does not resolve.
    """

    def __init__(self, host: str, port: int, skeleton: Skeleton) -> None:
        if not 1 <= port <= 65535:
            raise ValueError(f"port: expected 1..65535, got {port}")
        try:
            info = socket.getaddrinfo(host, port, type=socket.SOCK_DGRAM)[0]
        except socket.gaierror as error:
            raise ValueError(f"host: cannot resolve {host!r}: {error}") from None
        self.address = info[4]
        self._socket = socket.socket(info[0], socket.SOCK_DGRAM)
        self._socket.setblocking(False)
        self.skeleton = skeleton
        self._bone_heads = {
            bone: _float_tags(_template("/VMC/Ext/Bone/Pos", bone), 7)
            for bone in HUMAN_BONES.values()
        }
        self._root = _float_tags(_template("/VMC/Ext/Root/Pos", "root"), 7)
        self._ok = _template("/VMC/Ext/OK", 1)
        self._time = _float_tags(_template("/VMC/Ext/T"), 1)
        self.sent = 0
        self.dropped = 0

    def bundle(self, positions: np.ndarray, orientations: np.ndarray, time_s: float) -> bytes:
        """The OSC bundle of one pose (``(S, 3)`` world origins, ``(S, 4)`` wxyz orientations)."""
        messages = [self._root + struct.pack(">7f", 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0)]
        for bone, position, rotation in vmc_bones(self.skeleton, positions, orientations):
            values = struct.pack(">7f", *position.tolist(), *rotation.tolist())
            messages.append(self._bone_heads[bone] + values)
        messages.append(self._ok)
        messages.append(self._time + struct.pack(">f", time_s))
        parts = [_BUNDLE]
        for message in messages:
            parts += (struct.pack(">i", len(message)), message)
        return b"".join(parts)

    def send(self, positions: np.ndarray, orientations: np.ndarray, time_s: float) -> bool:
        """Send one pose now (never blocks); whether the datagram went out."""
        try:
            self._socket.sendto(self.bundle(positions, orientations, time_s), self.address)
        except OSError:  # nobody listening, or a full send buffer: the next frame comes soon
            self.dropped += 1
            return False
        self.sent += 1
        return True

    def close(self) -> None:
        """Close the socket."""
        self._socket.close()


def parse_target(text: str) -> tuple[str, int]:
    """``HOST:PORT`` of a VMC receiver (``[v6]:PORT`` for IPv6)."""
    host, sep, port = text.rpartition(":")
    if not sep or not host or not port.isdigit():
        raise ValueError(f"expected HOST:PORT of a VMC receiver, got {text!r}")
    return host.strip("[]"), int(port)


def bone_names(skeleton: Skeleton) -> Sequence[str]:
    """The bones a skeleton sends, in its segment order."""
    return [HUMAN_BONES[name] for name in skeleton.segment_names if name in HUMAN_BONES]
