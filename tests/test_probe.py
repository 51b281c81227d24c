"""``footfall probe`` against a real server subprocess."""

import argparse
import json
import math
import re
import signal

import pytest
from avatar_factory import make_skeleton, make_state
from network_helpers import free_base_port, wait_for

from footfall.client.publisher import Publisher
from footfall.proto.footfall.v1 import footfall_pb2 as pb
from footfall.server import codec, probe_cli, transport
from footfall.server.probe_cli import query


def test_probe_reports_avatars_rates_latency_and_rejections(processes):
    base = free_base_port()
    address = transport.ServerAddress("127.0.0.1", base)
    server = processes.start("server", "--port", str(base), name="server")
    wait_for(lambda: query(address, 1.0), 60, "the server to answer")
    publisher = Publisher(address, make_skeleton())
    sequence = 0

    def publish_some():
        nonlocal sequence
        for _ in range(5):
            publisher.publish(make_state("alice", sequence))
            sequence += 1
        reply = query(address, 1.0)
        return reply and any(a.has_skeleton for a in reply.avatars)

    wait_for(publish_some, 20, "alice to join")
    bad = codec.state_to_proto(make_state("alice", 10**9))
    bad.zmp[0] = math.nan
    publisher._send(pb.ClientMessage(state=bad).SerializeToString())
    probe = processes.start(
        "probe", "--server", f"127.0.0.1:{base}", "--json", "--seconds", "1.5", name="probe"
    )
    while probe.poll() is None:
        publish_some()
    assert probe.returncode == 0, processes.log(probe)
    data = json.loads(processes.log(probe))
    assert [a["user"] for a in data["avatars"]] == ["alice"]
    alice = data["avatars"][0]
    assert alice["rate_hz"] > 0 and alice["age_s"] >= 0 and alice["has_skeleton"]
    assert data["latency_ms"]["samples"] > 0
    assert 0 < data["latency_ms"]["p50"] <= data["latency_ms"]["p99"]
    assert data["rejected"] == {"not_finite": 1}
    assert data["curve"] is False and data["viewers"] == 0
    text = processes.start("probe", "--server", f"127.0.0.1:{base}", "--seconds", "0", name="text")
    assert text.wait(timeout=30) == 0
    out = processes.log(text)
    assert "CURVE OFF (unauthenticated)" in out and "alice" in out and "not_finite 1" in out
    publisher.close()
    processes.kill(server, signal.SIGTERM)


def test_probe_without_a_server_says_so_and_exits_1(processes):
    base = free_base_port()
    probe = processes.start(
        "probe", "--server", f"127.0.0.1:{base}", "--timeout", "0.3", name="nobody"
    )
    assert probe.wait(timeout=30) == 1
    assert processes.log(probe).strip() == (
        f"footfall probe: no server answered at tcp://127.0.0.1:{base + 2} within 0.3 s"
    )


def test_probe_rejects_a_bad_address_with_exit_2(processes):
    probe = processes.start("probe", "--server", "localhost:http", name="bad")
    assert probe.wait(timeout=30) == 2
    assert processes.log(probe).strip() == (
        "footfall probe: server: expected an integer PORT in HOST[:PORT], got 'localhost:http'"
    )


@pytest.mark.parametrize(
    ("spec", "expected"),
    [
        (None, ("127.0.0.1", 5570)),
        ("", ("127.0.0.1", 5570)),
        ("example.org", ("example.org", 5570)),
        ("10.0.0.2:6000", ("10.0.0.2", 6000)),
        ("tcp://host:7000", ("host", 7000)),
        ("[::1]:7100", ("::1", 7100)),
    ],
)
def test_server_specs(spec, expected):
    address = transport.parse_server(spec)
    assert (address.host, address.port) == expected
    assert address.scene.endswith(f":{expected[1] + 1}")


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        (":5570", "server: expected HOST[:PORT], got ':5570'"),
        ("host:0", "server: expected PORT in 1..65533, got 0"),
        ("host:65535", "server: expected PORT in 1..65533, got 65535"),
        ("exa mple", "server: expected HOST[:PORT], got 'exa mple'"),
        ("host/path:5570", "server: expected HOST[:PORT], got 'host/path:5570'"),
        ("::1", "server: expected HOST[:PORT] with an IPv6 address in brackets "
                "([::1]:5570), got '::1'"),
        ("[exa mple]:5570", "server: expected HOST[:PORT], got '[exa mple]:5570'"),
    ],
)
def test_bad_server_specs(spec, message):
    with pytest.raises(ValueError, match=f"^{re.escape(message)}$"):
        transport.parse_server(spec)


@pytest.mark.parametrize(
    ("arguments", "shown"),
    [
        (["--timeout", "inf"], "1.0, inf"),
        (["--seconds", "inf"], "inf, 2.0"),
        (["--timeout", "nan"], "1.0, nan"),
        (["--seconds", "-1"], "-1.0, 2.0"),
    ],
)
def test_probe_rejects_non_finite_or_negative_durations_with_exit_2(arguments, shown, capsys):
    parser = argparse.ArgumentParser()
    probe_cli.add_arguments(parser)
    assert probe_cli.run(parser.parse_args(arguments)) == 2
    assert capsys.readouterr().err.strip() == (
        "footfall probe: --seconds must be finite and >= 0 and --timeout finite and > 0, got "
        + shown
    )



PROBE_FOR_5_S = """
import time
from footfall.server import probe_cli, transport

class SlowForOneSecond:  # a probe that falls behind, as on a loaded machine
    begin = time.monotonic()

    def observe(self, state, server_time_s, received_s):
        if 1.0 < time.monotonic() - self.begin < 2.0:
            time.sleep(0.001)

    def drawn(self, states, drawn_s):
        pass

address = transport.ServerAddress("127.0.0.1", {base})
states = probe_cli.end_to_end_latency_ms(address, 5.0, tracker=SlowForOneSecond()).size
# this process's own peak: a forked child's rusage counts its parent's pages too
with open("/proc/self/status") as status:
    peak_kb = next(int(line.split()[1]) for line in status if line.startswith("VmHWM:"))
print(states, peak_kb)
"""

PROBE_BASELINE_MB = 150.0
"""A probe process's own memory with its queue full: Python, numpy, zmq and protobuf
(about 60 MB) and 64 + 8 scenes of 95 kB in the queues, with room for allocator slack."""


def test_a_probe_that_cannot_keep_up_holds_bounded_memory():
    """Scenes sent as fast as a publisher can, the probe slowed to 1 ms a state for 1 s of 5.

    Two faults made it grow with what it received: a upb message reused for every
    ParseFromString keeps all it ever parsed (1.5x its bytes), and a receive queue of
    10,000 scenes held up to 1 GB of them when the probe fell behind.
    """
    import subprocess
    import sys
    import threading

    import zmq

    base = free_base_port()
    address = transport.ServerAddress("127.0.0.1", base)
    scene = pb.SceneState(sequence=1)
    for k in range(64):
        scene.avatars.append(codec.state_to_proto(make_state(f"user-{k}", k)))
    payload = scene.SerializeToString()
    context = zmq.Context()
    publisher = context.socket(zmq.PUB)
    publisher.setsockopt(zmq.LINGER, 0)
    publisher.setsockopt(zmq.SNDHWM, 8)  # the probe's own queue is what is under test
    publisher.bind(address.scene)
    stop = threading.Event()

    def publish() -> None:  # as fast as ZeroMQ takes them: more than any probe parses
        while not stop.is_set():
            publisher.send_multipart([transport.UPDATE_TOPIC, payload])

    sender = threading.Thread(target=publish, daemon=True)
    sender.start()
    try:
        probe = subprocess.Popen(
            [sys.executable, "-c", PROBE_FOR_5_S.format(base=base)],
            stdout=subprocess.PIPE, text=True,
        )  # fmt: skip
        output, _ = probe.communicate(timeout=60)
        states, peak_kb = (int(value) for value in output.split())
    finally:
        stop.set()
        sender.join(timeout=10)
        publisher.close()
        context.term()
    parsed_mb = states / 64 * len(payload) / 2**20
    peak_mb = peak_kb / 1024.0
    assert probe.returncode == 0
    assert parsed_mb > PROBE_BASELINE_MB, f"only {parsed_mb:.0f} MB parsed: proves nothing"
    assert peak_mb < PROBE_BASELINE_MB, (peak_mb, parsed_mb)
