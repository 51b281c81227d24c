"""NatNet packets (OptiTrack Motive's stream): decoded by the ``natnet`` client, encoded here.

Pure functions, no sockets. A NatNet packet is a little-endian ``uint16``
message id, a ``uint16`` payload size in bytes, then the payload. Message 7
(``NAT_FRAMEOFDATA``) is a frame of motion-capture data; its layout in
NatNet 3.0 to 4.1 (the version is not in the packet: it is the server's,
set in Motive's streaming settings), as ``encode_frame`` writes it:

* ``uint32`` frame number;
* sections, each a ``uint32`` count (NatNet 4.1: then a ``uint32`` size of
  the section in bytes) and its items: marker sets, legacy unlabelled
  markers, **rigid bodies**, skeletons, assets (4.1 only), labelled
  markers, force plates, devices. Only rigid bodies are written;
* a rigid body: ``uint32`` id (Motive's streaming id), position ``x y z``
  ``float32`` in m, orientation quaternion ``qx qy qz qw`` ``float32``
  (rigid body to the room of Motive, Y up by default), ``float32`` mean
  marker error in m, ``uint16`` parameters (bit 0x01: tracking valid);
* the suffix: ``uint32`` timecode and sub-timecode, ``float64`` timestamp in
  s (Motive's clock since it started), three ``uint64`` high-resolution
  stamps (camera mid-exposure, data received, transmit, in ticks), from
  NatNet 4.0 two ``uint32`` precision timestamp words (s, fraction), then
  ``uint16`` frame parameters (bit 0x01 recording, 0x02 models changed).

``parse_packet`` decodes with the ``natnet`` package's ``DataFrame``, which
reads every field above but the 4.x precision timestamp (so its frame
parameters of a 4.x frame are wrong; nothing here uses them).
"""

from __future__ import annotations

import struct
from dataclasses import dataclass, field

import numpy as np
from natnet import DataFrame, NatNetClient, Version
from natnet.packet_buffer import PacketBuffer

from footfall.client.sources.rotations import matrix_from_quaternion, quaternion_from_matrix

NAT_FRAMEOFDATA: int = NatNetClient.NAT_FRAMEOFDATA
"""Message id of a frame of motion-capture data (7)."""

SUPPORTED_VERSIONS: tuple[tuple[int, int], ...] = ((3, 0), (3, 1), (4, 0), (4, 1))
"""NatNet bitstream versions (major, minor) decoded and encoded: Motive 2.x streams 3.x,
Motive 3.0 streams 4.0, Motive 3.1 streams 4.1."""

DEFAULT_VERSION: tuple[int, int] = (4, 1)

_HEADER = struct.Struct("<HH")
_COUNT = struct.Struct("<I")
_RIGID_BODY = struct.Struct("<I3f4ffH")
_SUFFIX = struct.Struct("<IId3Q")
_PRECISION_TIMESTAMP = struct.Struct("<II")
_PARAMETERS = struct.Struct("<H")
_TRACKING_VALID = 0x01
_MAX_PAYLOAD = 0xFFFF


@dataclass(frozen=True)
class NatNetRigidBody:
    """One rigid body of a frame, in Motive's room frame.

    Attributes:
        tracking_valid: Whether Motive tracked it in this frame.
        position_m: ``(3,)`` position, in m.
        rotation: ``(3, 3)`` rotation matrix, rigid body to room (NaN when
            the quaternion is not a unit quaternion).
        mean_error_m: Mean marker error, in m.
    """

    tracking_valid: bool
    position_m: np.ndarray
    rotation: np.ndarray
    mean_error_m: float = 0.0

    @property
    def tracked(self) -> bool:
        """Whether Motive tracked it (its tracking-valid bit)."""
        return self.tracking_valid


@dataclass(frozen=True)
class NatNetFrame:
    """The content of one frame of data that matters here.

    Attributes:
        frame_number: Motive's frame counter.
        timestamp_s: Motive's timestamp of the frame, in s.
        rigid_bodies: Rigid bodies by streaming id.
    """

    frame_number: int
    timestamp_s: float
    rigid_bodies: dict[int, NatNetRigidBody] = field(default_factory=dict)


def parse_version(text: str) -> tuple[int, int]:
    """``"4.1"`` -> ``(4, 1)``, one of ``SUPPORTED_VERSIONS``.

    Raises:
        ValueError: On another text.
    """
    supported = ", ".join(f"{major}.{minor}" for major, minor in SUPPORTED_VERSIONS)
    major, _, minor = text.partition(".")
    try:
        version = (int(major), int(minor))
    except ValueError:
        version = None
    if version not in SUPPORTED_VERSIONS:
        raise ValueError(f"version: expected a NatNet version among {supported}, got {text!r}")
    return version


def check_version(version: tuple[int, int]) -> None:
    """Raise ``ValueError`` unless ``version`` is one of ``SUPPORTED_VERSIONS``."""
    if tuple(version) not in SUPPORTED_VERSIONS:
        raise ValueError(
            f"version: expected one of {SUPPORTED_VERSIONS} (major, minor), got {version!r}"
        )


def _rotation(quaternion_xyzw: tuple[float, ...]) -> np.ndarray:
    x, y, z, w = quaternion_xyzw
    q = np.array([w, x, y, z], dtype=float)
    norm = float(np.linalg.norm(q))
    if not (np.isfinite(norm) and 0.5 < norm < 2.0):
        return np.full((3, 3), np.nan)
    return matrix_from_quaternion(q / norm)


def parse_packet(data: bytes, version: tuple[int, int] = DEFAULT_VERSION) -> NatNetFrame | None:
    """Decode one NatNet packet (pure function).

    Args:
        data: The whole UDP payload.
        version: The server's NatNet version (major, minor).

    Returns:
        The frame, or ``None`` for another message (server info, model
        definitions, ...). A header size that disagrees with the packet's is
        not an error, as in the ``natnet`` client.

    Raises:
        ValueError: On a packet too short for its header or a frame that
            cannot be decoded (truncated, garbled).
    """
    check_version(version)
    if len(data) < _HEADER.size:
        raise ValueError(f"malformed NatNet packet: {len(data)} bytes, shorter than its header")
    message_id, _ = _HEADER.unpack_from(data)
    if message_id != NAT_FRAMEOFDATA:
        return None
    buffer = PacketBuffer(data)
    buffer.pointer = _HEADER.size
    try:
        frame = DataFrame.read_from_buffer(buffer, Version(*version, 0, 0))
    except (struct.error, UnicodeDecodeError, ValueError, IndexError) as error:
        raise ValueError(f"malformed NatNet frame of {len(data)} bytes: {error}") from None
    bodies = {
        int(body.id_num): NatNetRigidBody(
            tracking_valid=bool(body.tracking_valid),
            position_m=np.array(body.pos, dtype=float),
            rotation=_rotation(body.rot),
            mean_error_m=float(body.marker_error),
        )
        for body in frame.rigid_bodies
    }
    return NatNetFrame(int(frame.prefix.frame_number), float(frame.suffix.timestamp), bodies)


def encode_frame(frame: NatNetFrame, version: tuple[int, int] = DEFAULT_VERSION) -> bytes:
    """Write one ``NAT_FRAMEOFDATA`` packet (for replays and tests), the layout of the module.

    A rigid body whose rotation is not finite is sent with the identity
    quaternion; every section but the rigid bodies is empty; timecode,
    stamps and parameters are 0.

    Raises:
        ValueError: On an unsupported version, an id or frame number out of
            ``uint32``, or more bodies than one packet holds.
    """
    check_version(version)
    sized = version >= (4, 1)

    def section(count: int, items: bytes = b"") -> bytes:
        size = _COUNT.pack(len(items)) if sized else b""
        return _COUNT.pack(count) + size + items

    rigid_bodies = []
    for body_id, body in sorted(frame.rigid_bodies.items()):
        if not 0 <= body_id <= 0xFFFFFFFF:
            raise ValueError(f"rigid body id: expected a uint32, got {body_id}")
        rotation = np.asarray(body.rotation, dtype=float)
        w, x, y, z = (
            quaternion_from_matrix(rotation) if np.isfinite(rotation).all() else (1, 0, 0, 0)
        )
        rigid_bodies.append(
            _RIGID_BODY.pack(
                body_id,
                *np.asarray(body.position_m, dtype=float),
                x,
                y,
                z,
                w,
                body.mean_error_m,
                _TRACKING_VALID if body.tracking_valid else 0,
            )
        )
    if not 0 <= frame.frame_number <= 0xFFFFFFFF:
        raise ValueError(f"frame_number: expected a uint32, got {frame.frame_number}")
    suffix = _SUFFIX.pack(0, 0, frame.timestamp_s, 0, 0, 0)
    if version >= (4, 0):
        suffix += _PRECISION_TIMESTAMP.pack(0, 0)
    payload = b"".join(
        [
            _COUNT.pack(frame.frame_number),
            section(0),  # marker sets
            section(0),  # legacy unlabelled markers
            section(len(rigid_bodies), b"".join(rigid_bodies)),
            section(0),  # skeletons
            section(0) if sized else b"",  # assets (NatNet 4.1)
            section(0),  # labelled markers
            section(0),  # force plates
            section(0),  # devices
            suffix,
            _PARAMETERS.pack(0),
        ]
    )
    if len(payload) > _MAX_PAYLOAD:
        raise ValueError(
            f"rigid_bodies: {len(rigid_bodies)} bodies need {len(payload)} bytes, "
            f"more than a packet's {_MAX_PAYLOAD}"
        )
    return _HEADER.pack(NAT_FRAMEOFDATA, len(payload)) + payload
