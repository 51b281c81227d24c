import io

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from footfall.proto.footfall.v1 import footfall_pb2 as pb
from footfall.server import wire


@settings(max_examples=100, derandomize=True)
@given(st.integers(0, 2**64 - 1))
def test_varint_matches_protobuf(value):
    expected = pb.AvatarState(sequence=value).SerializeToString()
    assert wire.varint_field(3, value) == (expected if value else b"\x18\x00")


def test_concatenated_fields_parse_as_the_message():
    inner = pb.AvatarState(user="a", sequence=9).SerializeToString()
    data = (
        wire.double_field(1, 2.5)
        + wire.varint_field(2, 4)
        + wire.repeated_length_fields(3, [inner, inner])
        + wire.length_field(5, b"gone")
    )
    scene = pb.SceneState.FromString(data)
    assert (scene.server_time_s, scene.sequence, len(scene.avatars)) == (2.5, 4, 2)
    assert scene.avatars[1].user == "a" and list(scene.removed) == ["gone"]


def test_delimited_records_roundtrip_and_detect_truncation():
    stream = io.BytesIO()
    for payload in (b"", b"x" * 300, b"abc"):
        wire.write_delimited(stream, payload)
    stream.seek(0)
    assert list(wire.read_delimited(stream)) == [b"", b"x" * 300, b"abc"]
    cut = io.BytesIO(stream.getvalue()[:-1])
    with pytest.raises(ValueError, match="^truncated record: expected 3 bytes, got 2$"):
        list(wire.read_delimited(cut))


def test_oversized_record_is_refused_before_reading_it():
    stream = io.BytesIO(wire.varint(10_000) + b"x")
    with pytest.raises(ValueError, match="^record of 10000 bytes exceeds the 100-byte cap$"):
        list(wire.read_delimited(stream, max_bytes=100))


def test_negative_varint_is_refused():
    with pytest.raises(ValueError, match="^value: expected a non-negative integer, got -1$"):
        wire.varint(-1)


@pytest.mark.parametrize("size", [0, 1, 0x7F, 0x80, 0x3FFF, 0x4000, 70_000])
def test_repeated_fields_of_every_length_class_parse(size):
    payload = pb.AvatarState(user="u" * size).SerializeToString() if size else b""
    data = wire.repeated_length_fields(3, [payload, payload])
    scene = pb.SceneState.FromString(data)
    assert len(scene.avatars) == 2 and scene.avatars[1].SerializeToString() == payload
