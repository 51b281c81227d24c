"""CURVE: ``footfall keys``, an allow-listed client works, an unknown key is refused."""

import shutil
import signal

import pytest
from network_helpers import Processes, free_base_port, wait_for

from footfall.server import transport
from footfall.server.probe_cli import query
from footfall.server.subscriber import SceneSubscriber

SOURCE = "synthetic:standing?duration=600"


@pytest.fixture
def processes(tmp_path):
    with Processes(tmp_path) as group:
        yield group


def test_keys_command_makes_server_client_and_allow_list(tmp_path, processes):
    keys = processes.start("keys", str(tmp_path / "k"), "--client", "alice", name="keys")
    assert keys.wait(timeout=30) == 0
    names = sorted(p.relative_to(tmp_path / "k").as_posix() for p in (tmp_path / "k").rglob("*"))
    assert names == [
        "alice.key",
        "alice.key_secret",
        "authorized",
        "authorized/alice.key",
        "server.key",
        "server.key_secret",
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
        "client", *common, "--user", "stranger", "--curve", str(stranger_dir), name="stranger"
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
    processes.kill(server, signal.SIGTERM)
    log = processes.log(server)
    assert "CURVE on" in log and "CURVE is OFF" not in log
    assert "refused a client whose public key" in log
