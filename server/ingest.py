"""The ingest check's fast path: one call from a state's wire bytes to its verdict.

``screen_state(payload, limits)`` answers for a ``ClientMessage`` payload
that holds an acceptable ``AvatarState``: its ``ScreenedState`` (the few
fields the server files it by, and the state's bytes to forward). The
compiled kernel (``server/_ingest.c``, ``SCREEN_COMPILED`` tells) reads the
wire bytes directly and leaves every doubtful message (hostile, unusual or
near a bound) to the Python twin, ``screen_state_python``, built from the
checks of ``footfall.server.validation``; both accept exactly the same states
with the same fields (``tests/test_ingest_kernel.py``). The server tries the
kernel first and takes its full Python path, with its verdicts, for the rest.
"""

from __future__ import annotations

import struct
from collections.abc import Callable
from types import ModuleType
from typing import NamedTuple

from google.protobuf.message import DecodeError

from footfall.proto.footfall.v1 import footfall_pb2 as pb
from footfall.server.validation import (
    DEFAULT_LIMITS,
    Limits,
    StateNumbers,
    Verdict,
    check_numbers,
    check_state_structure,
)

_kernel: ModuleType | None
try:
    from footfall.server import _ingest as _kernel
except ImportError:  # pragma: no cover - built without a C compiler
    _kernel = None

SCREEN_COMPILED = _kernel is not None
"""True when the compiled kernel of ``server/_ingest.c`` is built."""


class ScreenedState(NamedTuple):
    """An accepted state, as the server files and forwards it.

    Attributes:
        user: User name.
        session_id: Client session.
        sequence: The session's tick counter.
        send_time_s: Wall clock at the client's send, in s.
        segments: ``S``, segments of the body.
        joints: ``J``, joint angles.
        vertices: ``K``, support-polygon vertices.
        state: The encoded ``AvatarState`` to forward.
    """

    user: str
    session_id: str
    sequence: int
    send_time_s: float
    segments: int
    joints: int
    vertices: int
    state: bytes


def packed_limits(limits: Limits = DEFAULT_LIMITS) -> bytes:
    """``limits`` as the kernel reads them (see ``server/_ingest.c``), built once."""
    tolerance = limits.quaternion_norm_tolerance
    masks = [
        sum(1 << value for value in values if 0 <= value < 64)
        for values in (
            set(pb.Method.values()) - {pb.METHOD_UNSPECIFIED},
            pb.PlanStatus.values(),
            pb.Foot.values(),
        )
    ]
    return struct.pack(
        "<4d5q3Q",
        limits.max_abs_position_m,
        limits.max_abs_angle_rad,
        (1.0 - tolerance) ** 2,
        (1.0 + tolerance) ** 2,
        limits.max_segments,
        limits.max_joints,
        limits.max_polygon_vertices,
        limits.max_metrics,
        limits.max_name_length,
        *masks,
    )


def screened(numbers: StateNumbers) -> ScreenedState:
    """The ``ScreenedState`` of a state whose numbers passed (unknown fields dropped)."""
    state = numbers.state
    state.DiscardUnknownFields()  # forward exactly what was checked
    segments, joints, vertices = numbers.layout
    return ScreenedState(
        state.user,
        state.session_id,
        state.sequence,
        state.send_time_s,
        segments,
        joints,
        vertices,
        state.SerializeToString(),
    )


def screen_state_python(payload: bytes, limits: Limits = DEFAULT_LIMITS) -> ScreenedState | None:
    """The Python twin: the state of ``payload`` if validation accepts it, else ``None``."""
    message = pb.ClientMessageView()
    try:
        message.ParseFromString(payload)
    except (DecodeError, RuntimeError, ValueError):
        return None
    if message.WhichOneof("body") != "state":
        return None
    result = check_state_structure(message.state, limits=limits)
    if isinstance(result, Verdict) or check_numbers([result], limits)[0] is not None:
        return None
    return screened(result)


def compiled_screen(limits: Limits = DEFAULT_LIMITS) -> Callable[[bytes], tuple | None] | None:
    """The kernel bound to ``limits`` (``payload -> ScreenedState fields or None``).

    ``None`` when the kernel is not built: the server then runs its Python
    path for every message (the twin would only parse each one twice).
    """
    if _kernel is None:
        return None
    kernel, packed = _kernel.screen_state, packed_limits(limits)
    return lambda payload: kernel(payload, packed)
