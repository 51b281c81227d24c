"""``footfall relay``: real server, relay and client processes, viewers on 127.0.0.1."""

import signal

from network_helpers import free_base_port, wait_for

from footfall.server import transport
from footfall.server.subscriber import SceneSubscriber

SOURCE = "synthetic:standing?duration=600"


def _scene_with(viewer, user):
    scene = viewer.poll(0.1)
    return scene if scene is not None and user in scene.avatars else None


def test_a_chain_of_relays_gives_a_late_viewer_the_whole_scene(processes):
    base, first, second = free_base_port(), free_base_port(), free_base_port()
    server = processes.start("server", "--port", str(base), name="server")
    relays = [
        processes.start("relay", "--server", f"127.0.0.1:{base}", "--port", str(first),
                        "--stats-every", "0.5", name="relay-1"),
        processes.start("relay", "--server", f"127.0.0.1:{first}", "--port", str(second),
                        name="relay-2"),
    ]
    processes.start(
        "client", "--server", f"127.0.0.1:{base}", "--user", "ann", "--source", SOURCE,
        "--height", "1.7", name="ann",
    )
    with SceneSubscriber(transport.ServerAddress("127.0.0.1", base).scene) as direct:
        wait_for(lambda: _scene_with(direct, "ann"), 60, "ann in the master's scene")
    for port in (second, first):  # late joiners, behind two relays and behind one
        address = transport.ServerAddress("127.0.0.1", port).scene
        with SceneSubscriber(address, updates=True) as viewer:
            scene = wait_for(lambda v=viewer: _scene_with(v, "ann"), 30, "ann behind a relay")
            assert "ann" in scene.skeletons  # the first complete scene has the body too
            states = [viewer.poll(0.1) for _ in range(20)]
            assert sum(s is not None for s in states) >= 10  # it keeps streaming
    wait_for(lambda: "messages from upstream" in processes.log(relays[0]), 30, "the relay's log")
    for relay in relays:
        processes.kill(relay, signal.SIGTERM)
        assert relay.returncode == 0
        log = processes.log(relay)
        assert "stopped: forwarded" in log and "CURVE is OFF" in log
    processes.kill(server, signal.SIGTERM)


def test_a_relay_outlives_a_master_restart(processes):
    base, port = free_base_port(), free_base_port()
    server = processes.start("server", "--port", str(base), name="server")
    processes.start("relay", "--server", f"127.0.0.1:{base}", "--port", str(port), name="relay")
    processes.start(
        "client", "--server", f"127.0.0.1:{base}", "--user", "ann", "--source", SOURCE,
        "--height", "1.7", name="ann",
    )
    with SceneSubscriber(transport.ServerAddress("127.0.0.1", port).scene) as viewer:
        wait_for(lambda: _scene_with(viewer, "ann"), 60, "ann behind the relay")
        processes.kill(server, signal.SIGTERM)
        processes.start("server", "--port", str(base), name="server-again")
        first = viewer.messages
        wait_for(lambda: _scene_with(viewer, "ann") and viewer.messages > first + 5, 60,
                 "ann back behind the relay after the master's restart")


def test_curve_on_both_sides_of_a_relay(tmp_path, processes):
    keys, stranger = tmp_path / "keys", tmp_path / "stranger"
    transport.make_keys(keys, ("ann",), ("viewer", "relay"))
    transport.make_keys(stranger)
    (stranger / "server.key").write_bytes((keys / "server.key").read_bytes())
    base, port = free_base_port(), free_base_port()
    processes.start("server", "--port", str(base), "--curve", str(keys), name="server")
    relay = processes.start(
        "relay", "--server", f"127.0.0.1:{base}", "--port", str(port), "--curve", str(keys),
        "--key", "relay", name="relay",
    )
    processes.start(
        "client", "--server", f"127.0.0.1:{base}", "--user", "ann", "--curve", str(keys),
        "--source", SOURCE, "--height", "1.7", name="ann",
    )
    address = transport.ServerAddress("127.0.0.1", port).scene
    with SceneSubscriber(address, curve_dir=keys) as viewer:
        wait_for(lambda: _scene_with(viewer, "ann"), 60, "ann behind the CURVE relay")
    with SceneSubscriber(address, curve_dir=stranger, key_name="viewer") as outsider:
        assert all(outsider.poll(0.1) is None for _ in range(15))  # refused by the relay
    processes.kill(relay, signal.SIGTERM)
    log = processes.log(relay)
    assert "CURVE on both sides" in log and "refused a viewer whose public key" in log


def test_bad_relay_options_are_refused_with_one_line(tmp_path, processes):
    for args, message in (
        (("--server", "no such host:x"), "footfall relay:"),
        (("--port", "70000"), "port: expected 1..65534"),
        (("--curve", str(tmp_path / "none")), "footfall relay: curve:"),
        (("--stats-every", "-1"), "--stats-every: expected seconds >= 0"),
    ):
        process = processes.start("relay", *args, name=f"bad-{len(args)}-{args[0]}")
        assert process.wait(timeout=30) == 2
        assert message in processes.log(process)


def test_bench_relay_counts_every_viewers_scenes(tmp_path):
    import json
    import subprocess
    import sys

    out = tmp_path / "relay.json"
    result = subprocess.run(
        [sys.executable, "-m", "footfall.cli", "bench", "relay", "--operators", "4",
         "--viewers", "6", "--relays", "2", "--viewer-processes", "2", "--seconds", "2",
         "--json", str(out)],
        capture_output=True, text=True, timeout=180,
    )
    assert result.returncode == 0, result.stderr
    data = json.loads(out.read_text())
    direct, relayed = data["one_viewer_on_the_master"], data["viewers_behind_relays"]
    assert direct["viewers_reporting"] == 1 and relayed["viewers_reporting"] == 6
    assert relayed["scenes_seen_per_viewer_min"] >= 60  # 2 s of 60 Hz full scenes, each viewer
    assert relayed["scenes_lost"] == 0 and len(relayed["relay_cpu_fractions"]) == 2
    assert data["master_cpu_ratio"] > 0


def test_a_scene_sequence_is_read_from_its_first_bytes():
    from footfall.proto.footfall.v1 import footfall_pb2 as pb
    from footfall.server.relay_bench import _lost, _sequence

    for sequence in (0, 1, 300, 2**40):
        payload = pb.SceneState(server_time_s=1.5, sequence=sequence).SerializeToString()
        assert _sequence(payload) == (sequence if sequence else None)  # 0 is not on the wire
    assert _sequence(b"\x00garbage") is None
    assert _lost([5, 6, 8, 8, 9]) == (1, 4) and _lost([]) == (0, 0)
