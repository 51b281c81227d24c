"""CURVE: ``footfall keys``, an allow-listed client works, an unknown key is refused."""

import shutil
import signal
import time

from network_helpers import free_base_port, wait_for

from footfall.server import transport
from footfall.server.probe_cli import query
from footfall.server.subscriber import SceneSubscriber

SOURCE = "synthetic:standing?duration=600"


def test_keys_command_makes_server_client_and_allow_list(tmp_path, processes):
    keys = processes.start("keys", str(tmp_path / "k"), "--client", "alice", name="keys")
    assert keys.wait(timeout=30) == 0
    names = sorted(p.relative_to(tmp_path / "k").as_posix() for p in (tmp_path / "k").rglob("*"))
    assert names == [
        "alice.key",
        "alice.key_secret",
        "authorized",
        "authorized-viewers",
        "authorized-viewers/viewer.key",
        "authorized/alice.key",
        "server.key",
        "server.key_secret",
        "viewer.key",
        "viewer.key_secret",
    ]
    server_secret = (tmp_path / "k" / "server.key_secret").read_bytes()
    again = processes.start("keys", str(tmp_path / "k"), "--client", "alice", name="keys-again")
    assert again.wait(timeout=30) == 0 and "all keys already exist" in processes.log(again)
    assert (tmp_path / "k" / "server.key_secret").read_bytes() == server_secret


def test_keys_refuses_a_bad_client_name(tmp_path, processes):
    keys = processes.start("keys", str(tmp_path), "--client", "server", name="bad-keys")
    assert keys.wait(timeout=30) == 2
    assert "clients: expected plain names other than 'server', got 'server'" in processes.log(keys)


def test_only_allow_listed_clients_publish_and_viewers_need_the_server_key(tmp_path, processes):
    allowed_dir, stranger_dir = tmp_path / "keys", tmp_path / "stranger"
    transport.make_keys(allowed_dir, ("friend",))
    transport.make_keys(stranger_dir)  # its own client pair, unknown to the server
    shutil.copyfile(allowed_dir / "server.key", stranger_dir / "server.key")
    base = free_base_port()
    address = transport.ServerAddress("127.0.0.1", base)
    server = processes.start(
        "server", "--port", str(base), "--curve", str(allowed_dir), name="server"
    )
    common = ("--server", f"127.0.0.1:{base}", "--source", SOURCE)
    processes.start(
        "client",
        *common,
        "--user",
        "friend",
        "--curve",
        str(allowed_dir),
        "--key",
        "friend",
        name="friend",
    )
    stranger = processes.start(
        "client", *common, "--user", "stranger", "--curve", str(stranger_dir), "--key", "client",
        name="stranger",
    )
    with SceneSubscriber(address.scene, curve_dir=allowed_dir) as viewer:

        def friend_seen():
            scene = viewer.poll(0.1)
            return scene if scene and "friend" in scene.avatars else None

        scene = wait_for(friend_seen, 60, "the allow-listed client in the scene")
        assert "stranger" not in scene.avatars
    wait_for(
        lambda: "refused our CURVE key" in processes.log(stranger), 30, "the stranger's warning"
    )
    reply = query(address, 2.0, curve_dir=allowed_dir)
    assert reply is not None and reply.curve
    assert [a.user for a in reply.avatars] == ["friend"]
    assert query(address, 0.5) is None  # a probe without the server key gets nothing
    with SceneSubscriber(address.scene) as plain:  # a viewer without the key sees nothing
        assert all(plain.poll(0.1) is None for _ in range(5))
        assert not plain.connected
    # nor does one with the server key whose own key is not in authorized-viewers/
    assert query(address, 0.5, curve_dir=stranger_dir) is None
    with SceneSubscriber(address.scene, curve_dir=stranger_dir) as outsider:
        assert all(outsider.poll(0.1) is None for _ in range(10))
    # an operator's key is no viewer's key either
    assert query(address, 0.5, curve_dir=allowed_dir, key_name="friend") is None
    reply = query(address, 2.0, curve_dir=allowed_dir)
    assert reply is not None and reply.rejected["viewer_refused"] >= 3
    processes.kill(server, signal.SIGTERM)
    log = processes.log(server)
    assert "CURVE on" in log and "CURVE is OFF" not in log
    assert "refused a client whose public key" in log
    assert "refused a viewer whose public key" in log


def test_a_key_speaks_for_its_operator_only(tmp_path, processes):
    """Ann's key may publish as ann, never as ben: not while ben streams, nor once he is gone."""
    from footfall.client.avatar import Avatar, AvatarConfig
    from footfall.client.publisher import Publisher
    from footfall.client.sources import load_recording

    keys = tmp_path / "keys"
    transport.make_keys(keys, ("ann", "ben"))
    base = free_base_port()
    address = transport.ServerAddress("127.0.0.1", base)
    server = processes.start("server", "--port", str(base), "--curve", str(keys),
                             "--timeout", "0.5", name="server")
    ben = processes.start("client", "--server", f"127.0.0.1:{base}", "--source", SOURCE,
                          "--user", "ben", "--curve", str(keys), "--height", "1.7", name="ben")
    with SceneSubscriber(address.scene, curve_dir=keys) as viewer:
        wait_for(lambda: (s := viewer.poll(0.1)) and "ben" in s.avatars, 60, "ben in the scene")
    frames = load_recording("synthetic:standing?duration=1").frames()

    def impersonate(count):
        """Ann's key publishing ``count`` states (and a skeleton) under ben's name."""
        avatar = Avatar(AvatarConfig(user="ben", height_m=1.6))
        publisher = Publisher(address, avatar.skeleton, keys, key_name="ann")
        try:
            for frame in frames[:count]:
                publisher.publish(avatar.step(frame))
                time.sleep(0.01)
        finally:
            publisher.close()

    impersonate(50)  # while ben streams
    reply = wait_for(
        lambda: (r := query(address, 2.0, curve_dir=keys)) and r.rejected["impersonation"] and r,
        30, "the impersonation counted",
    )
    first = reply.rejected["impersonation"]
    assert [a.user for a in reply.avatars] == ["ben"]
    processes.kill(ben, signal.SIGTERM)  # ben falls silent, his name is free...
    wait_for(lambda: not query(address, 2.0, curve_dir=keys).avatars, 30, "ben gone")
    impersonate(50)  # ...but not for ann's key
    with SceneSubscriber(address.scene, curve_dir=keys) as viewer:
        scenes = [viewer.poll(0.1) for _ in range(10)]
        assert all(scene is None or "ben" not in scene.avatars for scene in scenes)
    reply = query(address, 2.0, curve_dir=keys)
    assert not reply.avatars and reply.rejected["impersonation"] > first
    assert reply.accepted > 0  # ben's own states were accepted
    processes.kill(server, signal.SIGTERM)
    log = processes.log(server)
    # logged once per source (each impersonation came over its own connection), not per message
    assert log.count("rejected impersonation") == 2
    assert "the key of 'ann' sent a" in log
