import dataclasses
import threading
import time

import pytest
import zmq
from avatar_factory import make_skeleton, make_state
from network_helpers import free_base_port, wait_for

from footfall.client.publisher import Publisher
from footfall.proto.footfall.v1 import footfall_pb2 as pb
from footfall.server import transport


def _bound_router(context: zmq.Context) -> tuple[int, zmq.Socket]:
    """A ROUTER standing in for the server, bound on a free loopback port: (port, socket)."""
    base = free_base_port()
    router = context.socket(zmq.ROUTER)
    router.setsockopt(zmq.LINGER, 0)
    router.bind(f"tcp://127.0.0.1:{base}")
    return base, router


def test_publish_without_a_server_drops_at_once_and_never_blocks():
    base = free_base_port()
    with Publisher(f"127.0.0.1:{base}", make_skeleton()) as publisher:
        results = [publisher.publish(make_state("a", k)) for k in range(500)]
    assert not any(results)
    assert publisher.dropped == 501 and publisher.sent == 0  # 500 states and the skeleton


def test_first_message_is_the_skeleton_then_states_stamped_at_send():
    context = zmq.Context()
    base, router = _bound_router(context)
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
    context = zmq.Context()
    base, router = _bound_router(context)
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


class FreezingProxy:
    """A TCP relay on 127.0.0.1 whose open connections can be frozen.

    A frozen connection stays open but carries nothing more, as when a
    container is cut off the network: no FIN, no RST, only silence. New
    connections are relayed normally.
    """

    def __init__(self, target_port: int) -> None:
        import socket as socket_module

        self._socket_module = socket_module
        self.target_port = target_port
        self.listener = socket_module.socket()
        self.listener.bind(("127.0.0.1", 0))
        self.listener.listen(8)
        self.listener.settimeout(0.05)
        self.port = self.listener.getsockname()[1]
        self.frozen: list[threading.Event] = []
        self.stop = threading.Event()
        self.sockets: list[socket_module.socket] = []
        self.threads = [threading.Thread(target=self._accept, daemon=True)]
        self.threads[0].start()

    def _accept(self) -> None:
        while not self.stop.is_set():
            try:
                downstream, _ = self.listener.accept()
            except TimeoutError:
                continue
            upstream = self._socket_module.create_connection(("127.0.0.1", self.target_port))
            frozen = threading.Event()
            self.frozen.append(frozen)
            self.sockets += [downstream, upstream]
            for source, sink in ((downstream, upstream), (upstream, downstream)):
                thread = threading.Thread(
                    target=self._pump, args=(source, sink, frozen), daemon=True
                )
                thread.start()
                self.threads.append(thread)

    def _pump(self, source, sink, frozen: threading.Event) -> None:
        import select

        while not self.stop.is_set():
            if frozen.is_set():
                time.sleep(0.02)
                continue
            readable, _, _ = select.select([source], [], [], 0.05)
            if not readable:
                continue
            try:
                data = source.recv(65536)
                if not data:
                    return
                sink.sendall(data)
            except OSError:
                return

    def freeze_open_connections(self) -> None:
        for frozen in self.frozen:
            frozen.set()

    def close(self) -> None:
        self.stop.set()
        for thread in self.threads:
            thread.join(timeout=2)
        for sock in [*self.sockets, self.listener]:
            sock.close()


def test_a_silently_dead_connection_is_dropped_and_replaced():
    # Regression: a client cut off the network (docker network disconnect and
    # back) kept writing into its dead TCP connection and never came back.
    context = zmq.Context()
    base, router = _bound_router(context)
    proxy = FreezingProxy(base)
    publisher = Publisher(
        transport.ServerAddress("127.0.0.1", proxy.port), make_skeleton(), context=context
    )

    def received_kinds(seconds: float, sequence: list[int]) -> list[str]:
        kinds: list[str] = []
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            publisher.publish(make_state("a", sequence[0]))
            sequence[0] += 1
            while router.poll(10, zmq.POLLIN):
                message = pb.ClientMessage.FromString(router.recv_multipart()[1])
                kinds.append(message.WhichOneof("body"))
            if kinds.count("skeleton") and kinds.count("state"):
                break
        return kinds

    try:
        sequence = [0]
        first = received_kinds(10, sequence)
        assert "skeleton" in first and "state" in first
        proxy.freeze_open_connections()
        time.sleep(0.5)
        while router.poll(10, zmq.POLLIN):
            router.recv_multipart()
        again = received_kinds(15, sequence)
        assert "skeleton" in again and "state" in again  # a fresh connection, skeleton re-sent
    finally:
        publisher.close()
        proxy.close()
        router.close(linger=0)
        context.term()


@pytest.mark.parametrize("refusals", [2, 3])
def test_a_skeleton_zeromq_refused_at_the_handshake_goes_out_with_the_next_state(
    monkeypatch, refusals
):
    # the handshake event can be read before the connection's pipe is attached;
    # IMMEDIATE then refuses the skeleton. It must not be lost (a bare ROUTER never asks),
    # and no state may overtake it: with a third refusal (the retry in the same
    # publish) the state of that tick used to reach the server first
    context = zmq.Context()
    base, router = _bound_router(context)
    publisher = Publisher(f"127.0.0.1:{base}", make_skeleton(), context=context)
    real_send = publisher._send
    refused: list[bool] = []

    def send(payload: bytes) -> bool:
        # refuse the skeleton at join, the one sent on the handshake event (and its retry)
        if len(refused) < refusals and pb.ClientMessage.FromString(payload).HasField("skeleton"):
            refused.append(publisher.connected)
            publisher.dropped += 1
            return False
        return real_send(payload)

    monkeypatch.setattr(publisher, "_send", send)
    kinds: list[str] = []
    sequence = 0
    try:
        deadline = time.monotonic() + 10
        while "skeleton" not in kinds and time.monotonic() < deadline:
            publisher.publish(make_state("a", sequence))
            sequence += 1
            while router.poll(20, zmq.POLLIN):
                message = pb.ClientMessage.FromString(router.recv_multipart()[1])
                kinds.append(message.WhichOneof("body"))
        assert refused == [False] + [True] * (refusals - 1)  # then the handshake's
        assert kinds.count("skeleton") == 1
        assert kinds[0] == "skeleton"
    finally:
        publisher.close()
        router.close(linger=0)
        context.term()
