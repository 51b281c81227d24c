"""NatNet packets (footfall.client.sources.natnet_packets): our encoder, the natnet decoder."""

from __future__ import annotations

import struct

import numpy as np
import pytest
from natnet import DataFrame, Version
from natnet.packet_buffer import PacketBuffer

from footfall.client.sources.natnet_packets import (
    NAT_FRAMEOFDATA,
    SUPPORTED_VERSIONS,
    NatNetFrame,
    NatNetRigidBody,
    encode_frame,
    parse_packet,
    parse_version,
)
from footfall.client.sources.rotations import matrix_from_quaternion

HALF_TURN_ABOUT_Y = matrix_from_quaternion(np.array([np.cos(0.3), 0.0, np.sin(0.3), 0.0]))


def _frame() -> NatNetFrame:
    return NatNetFrame(
        frame_number=4_000_000_001,
        timestamp_s=3600.123456789,
        rigid_bodies={
            3: NatNetRigidBody(True, np.array([0.1, 1.2, -0.3]), HALF_TURN_ABOUT_Y, 0.0004),
            7: NatNetRigidBody(False, np.zeros(3), np.eye(3)),
        },
    )


@pytest.mark.parametrize("version", SUPPORTED_VERSIONS)
def test_encode_parse_round_trip(version: tuple[int, int]) -> None:
    frame = parse_packet(encode_frame(_frame(), version), version)
    assert frame is not None
    assert frame.frame_number == 4_000_000_001 and frame.timestamp_s == 3600.123456789
    assert set(frame.rigid_bodies) == {3, 7}
    body = frame.rigid_bodies[3]
    assert body.tracking_valid and not frame.rigid_bodies[7].tracking_valid
    np.testing.assert_allclose(body.position_m, [0.1, 1.2, -0.3], atol=1e-7)  # float32
    np.testing.assert_allclose(body.rotation, HALF_TURN_ABOUT_Y, atol=1e-7)
    assert body.mean_error_m == pytest.approx(0.0004, rel=1e-6)


@pytest.mark.parametrize("version", SUPPORTED_VERSIONS)
def test_the_natnet_library_reads_our_fields_in_their_order(version: tuple[int, int]) -> None:
    packet = encode_frame(_frame(), version)
    message_id, size = struct.unpack_from("<HH", packet)
    assert message_id == NAT_FRAMEOFDATA == 7 and size == len(packet) - 4
    buffer = PacketBuffer(packet)
    buffer.pointer = 4
    decoded = DataFrame.read_from_buffer(buffer, Version(*version, 0, 0))
    body = decoded.rigid_bodies[0]
    assert body.id_num == 3 and body.tracking_valid
    # Motive's order: qx qy qz qw, here a rotation of 0.6 rad about y.
    np.testing.assert_allclose(body.rot, [0.0, np.sin(0.3), 0.0, np.cos(0.3)], atol=1e-7)
    assert decoded.suffix.timestamp == 3600.123456789
    assert decoded.marker_sets == () and decoded.labeled_markers == ()
    # natnet 0.3 reads every byte but the 4.x precision timestamp (two uint32 words).
    assert buffer.pointer == len(packet) - (8 if version >= (4, 0) else 0)


def test_other_messages_are_not_frames() -> None:
    server_info = struct.pack("<HH", 1, 264) + b"Motive".ljust(256, b"\0") + bytes(8)
    assert parse_packet(server_info) is None


def _truncated() -> bytes:
    return encode_frame(_frame())[:60]


def _garbled_name() -> bytes:
    # one marker set whose name is not UTF-8 (NatNet 4.0: no section sizes)
    payload = struct.pack("<II", 1, 1) + b"\xff\xfe\0" + struct.pack("<I", 0)
    return struct.pack("<HH", 7, len(payload)) + payload


def _huge_count() -> bytes:
    payload = struct.pack("<IIIIIII", 1, 0, 0, 0, 0, 0xFFFFFFFF, 0)
    return struct.pack("<HH", 7, len(payload)) + payload


@pytest.mark.parametrize(
    ("packet", "version", "message"),
    [
        (b"\x07", (4, 1), "malformed NatNet packet: 1 bytes, shorter than its header"),
        (_truncated(), (4, 1), "malformed NatNet frame of 60 bytes"),
        (_garbled_name(), (4, 0), "malformed NatNet frame of 19 bytes"),
        (_huge_count(), (4, 1), "malformed NatNet frame of 32 bytes"),
    ],
)
def test_malformed_packets(packet: bytes, version: tuple[int, int], message: str) -> None:
    with pytest.raises(ValueError, match=message):
        parse_packet(packet, version)


def test_a_bad_quaternion_gives_a_nan_rotation() -> None:
    packet = bytearray(encode_frame(_frame(), (3, 0)))
    # NatNet 3.0: header 4, frame number 4, two empty sections 8, count 4, then body 3:
    # id 4, position 12, quaternion 16 -> zero the quaternion.
    start = 4 + 4 + 8 + 4 + 4 + 12
    packet[start : start + 16] = bytes(16)
    frame = parse_packet(bytes(packet), (3, 0))
    assert frame is not None
    assert np.isnan(frame.rigid_bodies[3].rotation).all()
    np.testing.assert_allclose(frame.rigid_bodies[3].position_m, [0.1, 1.2, -0.3], atol=1e-7)


@pytest.mark.parametrize(
    ("text", "expected"), [("4.1", (4, 1)), ("3.0", (3, 0)), ("2.9", None), ("four", None)]
)
def test_parse_version(text: str, expected: tuple[int, int] | None) -> None:
    if expected is None:
        with pytest.raises(ValueError, match="version: expected a NatNet version among 3.0, 3.1"):
            parse_version(text)
    else:
        assert parse_version(text) == expected


def test_encode_refuses_what_a_packet_cannot_hold() -> None:
    with pytest.raises(ValueError, match="rigid body id: expected a uint32, got -1"):
        encode_frame(NatNetFrame(0, 0.0, {-1: NatNetRigidBody(True, np.zeros(3), np.eye(3))}))
    bodies = {k: NatNetRigidBody(True, np.zeros(3), np.eye(3)) for k in range(2000)}
    with pytest.raises(ValueError, match="more than a packet's 65535"):
        encode_frame(NatNetFrame(0, 0.0, bodies))
    with pytest.raises(ValueError, match=r"version: expected one of"):
        encode_frame(_frame(), (5, 0))
