"""IPv6 endpoints: bracketed in every ZeroMQ endpoint, with ``zmq.IPV6`` set.

ZeroMQ wants ``tcp://[::1]:PORT`` and refuses IPv6 unless the socket has
``zmq.IPV6``; before this, ``--server [::1]:PORT`` produced
``tcp://::1:PORT`` and a viewer's ``tcp://[::1]:PORT`` was read as a base port.
"""

from __future__ import annotations

import json
import signal
import socket
import time

import pytest
from avatar_factory import make_skeleton, make_state
from network_helpers import Processes, free_base_port, wait_for

from footfall.client.publisher import Publisher
from footfall.server import transport
from footfall.server.probe_cli import query
from footfall.server.subscriber import SceneSubscriber


def _ipv6_loopback() -> bool:
    try:
        with socket.socket(socket.AF_INET6) as probe:
            probe.bind(("::1", 0))
        return True
    except OSError:
        return False


def test_ipv6_hosts_are_bracketed_in_endpoints():
    address = transport.ServerAddress("::1", 6000)
    assert address.ingest == "tcp://[::1]:6000"
    assert address.scene == "tcp://[::1]:6001"
    assert address.control == "tcp://[::1]:6002"
    assert transport.parse_server("[::1]:6000") == address
    assert transport.tcp_endpoint("[fe80::1]", 7) == "tcp://[fe80::1]:7"
    assert transport.tcp_endpoint("127.0.0.1", 7) == "tcp://127.0.0.1:7"


def test_a_tcp_scene_endpoint_is_taken_as_given_for_ipv6_too():
    assert transport.parse_scene_address("tcp://[::1]:6001") == "tcp://[::1]:6001"
    assert transport.parse_scene_address("tcp://127.0.0.1:6001") == "tcp://127.0.0.1:6001"
    assert transport.parse_scene_address("[::1]:6000") == "tcp://[::1]:6001"
    with pytest.raises(ValueError, match="expected"):
        transport.parse_scene_address("tcp://[::1]:http")


def test_an_unbracketed_ipv6_address_is_refused_with_the_bracket_form():
    with pytest.raises(ValueError, match=r"in brackets \(\[::1\]:5570\)"):
        transport.parse_server("::1")


def test_only_ipv6_endpoints_switch_ipv6_on():
    import zmq

    context = zmq.Context.instance()
    for endpoint, expected in (("tcp://[::1]:6000", 1), ("tcp://127.0.0.1:6000", 0)):
        sock = context.socket(zmq.DEALER)
        try:
            transport.prepare_socket(sock, endpoint)
            assert sock.getsockopt(zmq.IPV6) == expected
        finally:
            sock.close(0)


@pytest.mark.skipif(not _ipv6_loopback(), reason="this machine has no IPv6 loopback (::1)")
def test_server_client_probe_and_viewer_meet_on_ipv6_loopback(tmp_path):
    base = free_base_port()
    address = transport.ServerAddress("::1", base)
    with Processes(tmp_path) as processes:
        server = processes.start("server", "--bind", "::1", "--port", str(base), name="server")
        wait_for(lambda: query(address, 1.0), 60, "the server to answer on [::1]")
        publisher = Publisher(address, make_skeleton())
        viewer = SceneSubscriber(f"tcp://[::1]:{base + transport.SCENE_PORT_OFFSET}")
        sequence = 0
        seen: set[str] = set()
        deadline = time.monotonic() + 20.0
        while time.monotonic() < deadline and "alice" not in seen:
            publisher.publish(make_state("alice", sequence))
            sequence += 1
            scene = viewer.poll(0.05)
            if scene is not None:
                seen |= set(scene.avatars)
        assert "alice" in seen
        probe = processes.start(
            "probe", "--server", f"[::1]:{base}", "--json", "--seconds", "0", name="probe"
        )
        assert probe.wait(timeout=30) == 0, processes.log(probe)
        assert [a["user"] for a in json.loads(processes.log(probe))["avatars"]] == ["alice"]
        viewer.close()
        publisher.close()
        processes.kill(server, signal.SIGTERM)
