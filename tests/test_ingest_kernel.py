"""The compiled ingest check against its Python twin (footfall.server.ingest).

Where the kernel answers, it must answer exactly as the Python validation
does; it may leave a message to Python (``None``), never accept one Python
refuses. The clients' own messages must take the compiled path.
"""

import math
import struct
import time

import numpy as np
import pytest
from avatar_factory import make_skeleton, make_state
from test_validation import STATE_CASES

from footfall.proto.footfall.v1 import footfall_pb2 as pb
from footfall.server import codec, ingest, wire
from footfall.server.bench import _messages
from footfall.server.validation import DEFAULT_LIMITS, Limits

pytestmark = pytest.mark.skipif(
    not ingest.SCREEN_COMPILED, reason="server/_ingest.c is not built (no C compiler)"
)


def kernel(payload, limits=DEFAULT_LIMITS):
    from footfall.server import _ingest

    return _ingest.screen_state(payload, ingest.packed_limits(limits))


def payload_of(state_message):
    return pb.ClientMessage(state=state_message).SerializeToString()


def client_payloads():
    """What real clients send: the codec's states of several bodies, and the bench's."""
    payloads = []
    for seed in range(5):
        for height in (1.55, 1.95):
            skeleton = make_skeleton(height)
            state = make_state("ann", 10 + seed, seed=seed, skeleton=skeleton)
            payloads.append(payload_of(codec.state_to_proto(state)))
    for segments in (13, 21):
        _, base = _messages("bench-000", segments)
        stamp = struct.pack("<d", time.time())
        inner = b"".join((base, wire.varint_field(3, 7), b"\x21", stamp, b"\x29", stamp))
        payloads.append(wire.length_field(1, inner))
    return payloads


def agrees(payload, limits=DEFAULT_LIMITS):
    """The kernel answers as the twin, or leaves the message to it; what it answered."""
    fast = kernel(payload, limits)
    slow = ingest.screen_state_python(payload, limits)
    if fast is None:
        return None
    assert slow is not None, "the kernel accepted a state the Python checks refuse"
    fast = ingest.ScreenedState._make(fast)
    assert fast[:7] == slow[:7]
    assert pb.AvatarState.FromString(fast.state) == pb.AvatarState.FromString(slow.state)
    return fast


def test_the_clients_own_states_take_the_compiled_path():
    for payload in client_payloads():
        answer = agrees(payload)
        assert answer is not None
        assert answer.state == payload[len(wire.varint(len(answer.state))) + 1 :]


@pytest.mark.parametrize(
    "mutate", [case[1] for case in STATE_CASES], ids=[case[0] for case in STATE_CASES]
)
def test_every_hostile_state_is_left_to_python(mutate):
    message = codec.state_to_proto(make_state("ann", 3))
    mutate(message)
    payload = payload_of(message)
    assert kernel(payload) is None
    assert ingest.screen_state_python(payload) is None


def noise(rng, most):
    return rng.integers(0, 256, int(rng.integers(1, most)), dtype=np.uint8).tobytes()


def test_random_corruption_never_gets_past_the_kernel_alone():
    """Bit flips, cuts, insertions and appended fields over valid states (seeded)."""
    rng = np.random.default_rng(7)
    bases = client_payloads()
    answered = 0
    for trial in range(4000):
        data = bytearray(bases[trial % len(bases)])
        for _ in range(int(rng.integers(1, 4))):
            kind = int(rng.integers(0, 4))
            at = int(rng.integers(0, len(data)))
            if kind == 0:
                data[at] ^= 1 << int(rng.integers(0, 8))
            elif kind == 1:
                del data[at : at + int(rng.integers(1, 16))]
            elif kind == 2:
                data[at:at] = noise(rng, 9)
            else:
                data += noise(rng, 12)
        if agrees(bytes(data)) is not None:
            answered += 1
    assert answered > 100  # flips inside doubles stay valid: the comparison has teeth


def test_values_at_the_bounds_agree_or_go_to_python():
    limits = Limits(max_abs_position_m=2.0, max_abs_angle_rad=1.0, quaternion_norm_tolerance=0.05)
    for value in (1.0, 2.0, 2.0000000001, -2.0, math.nextafter(2.0, 3.0)):
        message = codec.state_to_proto(make_state("ann", 3))
        message.com_body[2] = value
        agrees(payload_of(message), limits)
    for scale in (0.95, 0.9500001, 1.05, 1.0499999, 1.0500001):
        message = codec.state_to_proto(make_state("ann", 3))
        message.segment_orientations[0:4] = [scale, 0.0, 0.0, 0.0]
        agrees(payload_of(message), limits)
    for angle in (1.0, math.nextafter(1.0, 2.0)):
        message = codec.state_to_proto(make_state("ann", 3))
        message.joint_angles[0] = angle
        message.left_foot.yaw = angle
        message.right_foot.roll = -angle
        agrees(payload_of(message), limits)


def test_the_kernel_leaves_unusual_but_valid_states_to_python():
    message = codec.state_to_proto(make_state("ann", 3))
    message.user = "Zoë"  # non-ASCII: Python's isprintable decides
    payload = payload_of(message)
    assert kernel(payload) is None
    assert ingest.screen_state_python(payload) is not None
    duplicated = payload_of(codec.state_to_proto(make_state("ann", 3)))
    extra = wire.double_field(5, time.time())  # a repeated field: last one wins in Python
    inner = duplicated[len(wire.varint(len(duplicated))) + 1 :] + extra
    payload = wire.length_field(1, inner)
    assert kernel(payload) is None
    assert ingest.screen_state_python(payload) is not None


def test_skeletons_heartbeats_and_garbage_are_left_to_python():
    skeleton = codec.skeleton_to_proto(make_skeleton(), "ann", "s")
    heartbeat = pb.Heartbeat(user="ann", session_id="s", send_time_s=1.0)
    for payload in (
        pb.ClientMessage(skeleton=skeleton).SerializeToString(),
        pb.ClientMessage(heartbeat=heartbeat).SerializeToString(),
        b"",
        b"\x0a",
        b"\x0a\xff\xff\xff\xff\xff\xff\xff\xff\xff\xff\x01",
        b"\xff" * 64,
    ):
        assert kernel(payload) is None


def test_bad_arguments_are_refused():
    from footfall.server import _ingest

    with pytest.raises(ValueError, match="limits"):
        _ingest.screen_state(b"", b"short")
    with pytest.raises(TypeError):
        _ingest.screen_state("text", ingest.packed_limits())
