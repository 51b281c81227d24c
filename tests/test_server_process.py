"""Server and clients as real ``footfall`` subprocesses on 127.0.0.1."""

import signal
import socket
import time

import zmq
from network_helpers import free_base_port, wait_for

from footfall.proto.footfall.v1 import footfall_pb2 as pb
from footfall.server import transport
from footfall.server.probe_cli import query
from footfall.server.recording import read_scenes
from footfall.server.subscriber import SceneSubscriber

SOURCE = "synthetic:standing?duration=600"
STARTUP_S = 60.0  # bound on a loaded 2-core machine, not a timing claim


def start_server(processes, base, *extra, name="server"):
    return processes.start("server", "--port", str(base), "--timeout", "1.0", *extra, name=name)


def start_client(processes, base, user):
    return processes.start(
        "client", "--server", f"127.0.0.1:{base}", "--user", user, "--source", SOURCE, name=user
    )


def scene_with(viewer, users, also=lambda scene: True):
    def check():
        scene = viewer.poll(0.1)
        if scene is not None and sorted(scene.avatars) == sorted(users) and also(scene):
            return scene
        return None

    return check


def send_hostile_traffic(address):
    context = zmq.Context.instance()
    hostile = context.socket(zmq.DEALER)
    hostile.setsockopt(zmq.LINGER, 0)
    hostile.connect(address.ingest)
    scene = pb.SceneState(sequence=1).SerializeToString()
    for _ in range(5):
        hostile.send(b"\x00\xff definitely not protobuf")
        hostile.send(scene)
        hostile.send(b"\x0a" + b"\x01" * (transport.MAX_MESSAGE_BYTES + 1))
    hostile.send(b"x" * (transport.TRANSPORT_MAX_MESSAGE_BYTES + 1))  # ZeroMQ drops this peer
    time.sleep(0.3)
    hostile.close(linger=0)
    raw = socket.create_connection(("127.0.0.1", address.port), timeout=5)  # not even ZMTP
    raw.sendall(b"GET / HTTP/1.0\r\n\r\n" + bytes(range(256)) * 4)
    raw.close()


def test_clients_join_survive_garbage_vanish_when_killed_and_return_after_a_server_restart(
    processes, tmp_path
):
    base = free_base_port()
    address = transport.ServerAddress("127.0.0.1", base)
    record = tmp_path / "scenes.ffrec"
    server = start_server(processes, base, "--record", str(record))
    users = ["ann", "ben", "cat"]
    clients = {user: start_client(processes, base, user) for user in users}
    with SceneSubscriber(address.scene) as viewer:
        scene = wait_for(scene_with(viewer, users), STARTUP_S, "three avatars in the scene")
        assert sorted(scene.skeletons) == users

        # Garbage, wrong types, oversized frames and a non-ZMTP peer: still serving.
        send_hostile_traffic(address)
        reply = wait_for(
            lambda: (r := query(address, 2.0)) and r.rejected.get("oversized", 0) >= 5 and r,
            10,
            "the hostile frames to be counted",
        )
        assert reply.rejected["malformed"] >= 5 and reply.rejected["wrong_type"] >= 5
        before = {u: s.sequence for u, s in viewer.poll(1.0).avatars.items()}
        wait_for(
            scene_with(
                viewer, users, lambda s: all(s.avatars[u].sequence > before[u] for u in users)
            ),
            10,
            "fresh states from every client after the garbage",
        )
        assert server.poll() is None

        # kill -9 of a client: its avatar goes, the viewer is told.
        processes.kill(clients["ann"], signal.SIGKILL)
        removed = []

        def ann_removed():
            scene = viewer.poll(0.1)
            if scene is not None:
                removed.extend(scene.removed)
                return "ann" in removed and sorted(scene.avatars) == ["ben", "cat"]
            return False

        wait_for(ann_removed, 10, "ann's avatar to be removed")

        # kill -9 of the server, a new one on the same ports: every avatar back, same clients.
        sessions = {a.user: a.session_id for a in query(address, 2.0).avatars}
        processes.kill(server, signal.SIGKILL)
        restarted_at = time.time()
        server = start_server(processes, base, name="server-again")

        def back():
            reply = query(address, 1.0)
            live = reply and {a.user: a.session_id for a in reply.avatars if a.has_skeleton}
            return live if live and sorted(live) == ["ben", "cat"] else None

        again = wait_for(back, STARTUP_S, "ben and cat back in the new server")
        assert again == {user: sessions[user] for user in ("ben", "cat")}  # same client runs
        wait_for(
            scene_with(viewer, ["ben", "cat"], lambda s: s.server_time_s > restarted_at),
            10,
            "the viewer to see them from the new server",
        )
        assert all(clients[user].poll() is None for user in ("ben", "cat"))

    # A late viewer gets the whole scene, skeletons included, in its first scene.
    with SceneSubscriber(address.scene) as late:
        first = wait_for(lambda: late.poll(0.1), 10, "the late viewer's first scene")
        assert sorted(first.avatars) == ["ben", "cat"] and sorted(first.skeletons) == ["ben", "cat"]

    # The first server's recording holds the scenes it published.
    recorded = list(read_scenes(record))
    assert any(sorted(scene.avatars) == users for scene in recorded)
    assert [scene.sequence for scene in recorded] == sorted({s.sequence for s in recorded})


def test_server_refuses_a_busy_port_and_bad_options(processes):
    base = free_base_port()
    holder = socket.socket()
    holder.bind(("127.0.0.1", base + 1))
    holder.listen()
    try:
        busy = start_server(processes, base, name="busy")
        assert busy.wait(timeout=30) == 1
        assert f"cannot listen on 127.0.0.1:{base}..{base + 2}" in processes.log(busy)
    finally:
        holder.close()
    bad = processes.start("server", "--port", str(base), "--rate", "0", name="bad")
    assert bad.wait(timeout=30) == 2
    log = processes.log(bad)
    assert "footfall server: scene_rate_hz: expected a finite value > 0, got 0.0" in log
    assert "Traceback" not in log


def test_server_says_traffic_is_unauthenticated_without_curve(processes):
    base = free_base_port()
    server = start_server(processes, base)
    address = transport.ServerAddress("127.0.0.1", base)
    wait_for(lambda: query(address, 1.0), STARTUP_S, "the server to answer")
    processes.kill(server, signal.SIGTERM)
    log = processes.log(server)
    assert "CURVE is OFF: traffic is unauthenticated and unencrypted" in log
    assert server.returncode == 0 and "stopped:" in log


def test_a_flooding_connection_is_dropped_beyond_its_budget_and_the_operator_keeps_streaming(
    processes,
):
    base = free_base_port()
    address = transport.ServerAddress("127.0.0.1", base)
    server = start_server(processes, base)
    start_client(processes, base, "ann")
    with SceneSubscriber(address.scene) as viewer:
        wait_for(scene_with(viewer, ["ann"]), STARTUP_S, "ann in the scene")
    context = zmq.Context.instance()
    flooder = context.socket(zmq.DEALER)
    flooder.setsockopt(zmq.LINGER, 0)
    flooder.setsockopt(zmq.SNDHWM, 100_000)
    flooder.connect(address.ingest)
    garbage = b"\x00\xff definitely not protobuf"
    sent, stop = 0, time.monotonic() + 3.0  # bounded: 3 s or 200,000 messages
    while time.monotonic() < stop and sent < 200_000:
        try:
            flooder.send(garbage, zmq.NOBLOCK)
            sent += 1
        except zmq.Again:
            time.sleep(0.001)
    flooder.close(linger=10_000)  # deliver what is queued (bounded), so every sent one counts
    reply = wait_for(
        lambda: (r := query(address, 2.0)) and r.rejected["flood"] > 0 and r, 30, "flood counted"
    )
    # one connection at far more than a client's rate: most of it dropped unread, the
    # rest (its budget) parsed and rejected as malformed; every message counted once
    assert sent > 5_000
    flood, malformed = reply.rejected["flood"], reply.rejected["malformed"]
    assert flood > malformed
    def counted():
        reply = query(address, 2.0)
        return reply is not None and reply.rejected["flood"] + reply.rejected["malformed"] >= sent

    wait_for(counted, 30, "every flooded message counted")
    ann = next(a for a in query(address, 2.0).avatars if a.user == "ann")
    assert ann.rate_hz > 80.0 and ann.age_s < 0.5
    processes.kill(server, signal.SIGTERM)
    assert processes.log(server).count("rejected flood") == 1  # logged once for the source
