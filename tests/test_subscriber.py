import math
import threading

import pytest
import zmq
from avatar_factory import make_skeleton, make_state
from network_helpers import free_base_port, wait_for

from footfall.server import codec, transport
from footfall.server.subscriber import SceneSubscriber
from footfall.state import SceneState


def scene(sequence, users):
    skeleton = make_skeleton()
    return SceneState(
        float(sequence),
        sequence,
        {u: make_state(u, sequence, session_id=f"s-{u}") for u in users},
        {u: skeleton for u in users},
    )


@pytest.fixture
def publisher():
    base = free_base_port()
    context = zmq.Context()
    socket = context.socket(zmq.XPUB)
    socket.setsockopt(zmq.LINGER, 0)
    socket.bind(transport.ServerAddress("127.0.0.1", base).scene)
    yield base, socket
    socket.close(linger=0)
    context.term()


def test_merges_full_scenes_and_reports_connection(publisher):
    base, socket = publisher
    with SceneSubscriber(f"127.0.0.1:{base}") as subscriber:
        assert subscriber.address == f"tcp://127.0.0.1:{base + 1}"
        assert not subscriber.connected and subscriber.poll(0) is None
        assert socket.poll(10_000, zmq.POLLIN)  # the subscription arrived
        socket.recv()

        def got():
            payload = codec.scene_to_proto(scene(1, ["a", "b"])).SerializeToString()
            socket.send_multipart([transport.SCENE_TOPIC, payload])
            return subscriber.poll(0.05)

        first = wait_for(got, 10, "a scene")
        assert sorted(first.avatars) == ["a", "b"] and subscriber.connected
        payload = codec.scene_to_proto(scene(2, ["b"]), include_skeletons=False)
        socket.send_multipart([transport.SCENE_TOPIC, payload.SerializeToString()])
        second = wait_for(lambda: subscriber.poll(0.05), 10, "the second scene")
        assert list(second.avatars) == ["b"] and second.removed == ("a",)
        assert list(second.skeletons) == ["b"]  # kept from the first scene


def test_bad_messages_are_ignored(publisher):
    base, socket = publisher
    with SceneSubscriber(f"tcp://127.0.0.1:{base + 1}") as subscriber:
        assert socket.poll(10_000, zmq.POLLIN)
        socket.recv()
        socket.send_multipart([transport.SCENE_TOPIC, b"\xff\xff\xff"])
        socket.send(b"scene, but one frame only")
        wait_for(lambda: subscriber.poll(0.05) is None and subscriber.messages >= 2, 10, "both")


def test_poll_refuses_a_negative_timeout():
    with SceneSubscriber(f"127.0.0.1:{free_base_port()}") as subscriber:
        for bad in (-1, math.inf, math.nan):
            expected = f"^timeout_s: expected a finite value >= 0, got {bad}$"
            with pytest.raises(ValueError, match=expected):
                subscriber.poll(bad)


def test_unusable_curve_keys_raise_before_any_socket_is_opened(tmp_path):
    context = zmq.Context()
    expected = f"^curve: expected the key file {tmp_path / 'server.key'}, which does not exist$"
    with pytest.raises(ValueError, match=expected) as failed:
        SceneSubscriber(f"127.0.0.1:{free_base_port()}", tmp_path, context=context)
    ending = threading.Thread(target=context.term, daemon=True)
    ending.start()
    ending.join(timeout=10)
    assert not ending.is_alive(), "a socket of the failed subscriber is still open"
    del failed


def test_an_endpoint_zeromq_refuses_is_a_value_error():
    context = zmq.Context()
    # a wildcard host passes the address check (servers bind to it) but cannot be connected to
    with pytest.raises(
        ValueError, match=r"^address: cannot connect to 'tcp://\*:5571': Invalid argument"
    ):
        SceneSubscriber("tcp://*:5571", context=context)
    with pytest.raises(ValueError, match=r"^server: expected HOST\[:PORT\], got 'tcp://exa mple"):
        SceneSubscriber("tcp://exa mple:5571", context=context)
    ending = threading.Thread(target=context.term, daemon=True)
    ending.start()
    ending.join(timeout=10)
    assert not ending.is_alive(), "the refused subscriber's socket is still open"
