import dataclasses
import threading
import time

import pytest
import zmq
from avatar_factory import make_skeleton, make_state
from network_helpers import free_base_port, wait_for

from client.publisher import Publisher
from proto.footfall.v1 import footfall_pb2 as pb
from server import transport


def test_publish_without_a_server_drops_at_once_and_never_blocks():
    base = free_base_port()
    with Publisher(f"127.0.0.1:{base}", make_skeleton()) as publisher:
        results = [publisher.publish(make_state("a", k)) for k in range(500)]
    assert not any(results)
    assert publisher.dropped == 501 and publisher.sent == 0  # 500 states and the skeleton


def test_first_message_is_the_skeleton_then_states_stamped_at_send():
    base = free_base_port()
    context = zmq.Context()
    router = context.socket(zmq.ROUTER)
    router.setsockopt(zmq.LINGER, 0)
    router.bind(f"tcp://127.0.0.1:{base}")
    publisher = Publisher(
        transport.ServerAddress("127.0.0.1", base), make_skeleton(), context=context
    )
    try:
        received = []
        deadline = time.monotonic() + 10
        sequence = 0
        while len(received) < 3 and time.monotonic() < deadline:
            publisher.publish(make_state("a", sequence, send_time_s=1.0))
            sequence += 1
            while router.poll(20, zmq.POLLIN):
                received.append(pb.ClientMessage.FromString(router.recv_multipart()[1]))
        kinds = [message.WhichOneof("body") for message in received]
        assert kinds[0] == "skeleton" and "state" in kinds
        state = next(m.state for m in received if m.WhichOneof("body") == "state")
        assert state.send_time_s > 1e9  # the publisher's wall clock, not the tick's 1.0
    finally:
        publisher.close()
        router.close(linger=0)
        context.term()


def test_answers_a_skeleton_request():
    base = free_base_port()
    context = zmq.Context()
    router = context.socket(zmq.ROUTER)
    router.setsockopt(zmq.LINGER, 0)
    router.bind(f"tcp://127.0.0.1:{base}")
    publisher = Publisher(f"127.0.0.1:{base}", make_skeleton(), context=context)
    sequence = 0
    identities: list[bytes] = []

    def receive(kinds: list[str]) -> int:
        nonlocal sequence
        publisher.publish(make_state("a", sequence))
        sequence += 1
        count = 0
        while router.poll(20, zmq.POLLIN):
            identity, payload = router.recv_multipart()
            identities.append(identity)
            kinds.append(pb.ClientMessage.FromString(payload).WhichOneof("body"))
            count += 1
        return count

    try:
        before: list[str] = []
        wait_for(
            lambda: receive(before) >= 0 and {"skeleton", "state"} <= set(before),
            10,
            "the join skeleton and a state",
        )
        request = pb.ServerMessage(skeleton_request=pb.SkeletonRequest(user="a"))
        router.send_multipart([identities[-1], request.SerializeToString()])
        after: list[str] = []
        wait_for(lambda: receive(after) >= 0 and "skeleton" in after, 10, "the answer")
    finally:
        publisher.close()
        router.close(linger=0)
        context.term()


def test_a_publisher_serves_one_user_and_session():
    base = free_base_port()
    with Publisher(f"127.0.0.1:{base}", make_skeleton()) as publisher:
        publisher.publish(make_state("a", 0))
        other = dataclasses.replace(make_state("a", 1), session_id="another")
        with pytest.raises(
            ValueError, match="^state: expected user/session a/session-alice, got a/another$"
        ):
            publisher.publish(other)


def test_close_is_idempotent():
    publisher = Publisher(f"127.0.0.1:{free_base_port()}", make_skeleton())
    publisher.close()
    publisher.close()


def test_unusable_curve_keys_raise_before_any_socket_is_opened(tmp_path):
    context = zmq.Context()
    expected = f"^curve: expected the key file {tmp_path / 'server.key'}, which does not exist$"
    with pytest.raises(ValueError, match=expected) as failed:
        Publisher(f"127.0.0.1:{free_base_port()}", make_skeleton(), tmp_path, context=context)
    # the traceback (kept) holds the constructor's frame: a socket made there would stay open
    # and the context could not end
    ending = threading.Thread(target=context.term, daemon=True)
    ending.start()
    ending.join(timeout=10)
    assert not ending.is_alive(), "a socket of the failed publisher is still open"
    del failed


def test_an_endpoint_zeromq_refuses_is_a_value_error_and_leaves_no_socket():
    context = zmq.Context()
    with pytest.raises(
        ValueError, match=r"^server: cannot connect to 'tcp://exa mple:5570': Invalid argument"
    ):
        Publisher(transport.ServerAddress("exa mple"), make_skeleton(), context=context)
    ending = threading.Thread(target=context.term, daemon=True)
    ending.start()
    ending.join(timeout=10)
    assert not ending.is_alive(), "a socket of the refused publisher is still open"
