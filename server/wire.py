"""Protobuf wire-format helpers: build messages from already-encoded parts.

The server never decodes and re-encodes the avatar states it forwards: a
``SceneState`` is its scalar fields followed by each avatar's encoded bytes
as a length-delimited field 3 (protobuf's repeated embedded messages are
exactly that), so scenes are built by concatenation. Recording files use the
same varint length prefix (``write_delimited`` / ``read_delimited``).
"""

from __future__ import annotations

import struct
from collections.abc import Iterable, Iterator
from typing import BinaryIO

_WIRE_VARINT = 0
_WIRE_FIXED64 = 1
_WIRE_LENGTH = 2


def varint(value: int) -> bytes:
    """The protobuf base-128 varint of a non-negative integer."""
    if value < 0:
        raise ValueError(f"value: expected a non-negative integer, got {value}")
    out = bytearray()
    while True:
        byte = value & 0x7F
        value >>= 7
        if value:
            out.append(byte | 0x80)
        else:
            out.append(byte)
            return bytes(out)


def length_field(number: int, payload: bytes) -> bytes:
    """A length-delimited field (embedded message, string or bytes)."""
    return varint(number << 3 | _WIRE_LENGTH) + varint(len(payload)) + payload


def double_field(number: int, value: float) -> bytes:
    """A ``double`` field."""
    return varint(number << 3 | _WIRE_FIXED64) + struct.pack("<d", value)


def varint_field(number: int, value: int) -> bytes:
    """A ``uint64`` / ``bool`` / enum field."""
    return varint(number << 3 | _WIRE_VARINT) + varint(value)


def repeated_length_fields(number: int, payloads: Iterable[bytes]) -> bytes:
    """Concatenated length-delimited fields, one per payload."""
    tag = varint(number << 3 | _WIRE_LENGTH)
    parts: list[bytes] = []
    for payload in payloads:  # one join, no intermediate copies of the payloads
        parts += (tag, _small_varint(len(payload)), payload)
    return b"".join(parts)


def _small_varint(value: int) -> bytes:
    """``varint`` with the one- and two-byte cases (lengths below 16 KiB) inline."""
    if value < 0x80:
        return bytes((value,))
    if value < 0x4000:
        return bytes((value & 0x7F | 0x80, value >> 7))
    return varint(value)


def write_delimited(stream: BinaryIO, payload: bytes) -> None:
    """Write one varint-length-prefixed record."""
    stream.write(varint(len(payload)))
    stream.write(payload)


def read_varint(stream: BinaryIO) -> int | None:
    """Read a varint; ``None`` at a clean end of file.

    Raises:
        ValueError: On a truncated or over-long varint.
    """
    result = 0
    for shift in range(0, 64, 7):
        byte = stream.read(1)
        if not byte:
            if shift == 0:
                return None
            raise ValueError("truncated varint length prefix")
        result |= (byte[0] & 0x7F) << shift
        if not byte[0] & 0x80:
            return result
    raise ValueError("varint length prefix longer than 10 bytes")


def read_delimited(stream: BinaryIO, max_bytes: int = 64 * 1024 * 1024) -> Iterator[bytes]:
    """Yield the records of a varint-length-prefixed stream.

    Raises:
        ValueError: On a record longer than ``max_bytes`` or cut short.
    """
    while True:
        length = read_varint(stream)
        if length is None:
            return
        if length > max_bytes:
            raise ValueError(f"record of {length} bytes exceeds the {max_bytes}-byte cap")
        payload = stream.read(length)
        if len(payload) != length:
            raise ValueError(f"truncated record: expected {length} bytes, got {len(payload)}")
        yield payload
