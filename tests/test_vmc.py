"""VMC output: bundles parsed by python-osc, the avatar rebuilt from what arrived."""

import threading
import time

import numpy as np
import pytest
from body_poses import random_solved_poses, random_upper_body_q
from network_helpers import free_base_port, wait_for
from pythonosc.dispatcher import Dispatcher
from pythonosc.osc_bundle import OscBundle
from pythonosc.osc_server import BlockingOSCUDPServer

from footfall.client.body import Body
from footfall.client.body.rotations import matrix_from_quaternion, quaternion_from_matrix
from footfall.client.vmc import HUMAN_BONES, WORLD_TO_UNITY, VmcSender, bone_names, parse_target

SOURCE = "synthetic:figure8?duration=600"


class Receiver:
    """An OSC server on 127.0.0.1 keeping the latest bones and counting bundles."""

    def __init__(self):
        self.bones = {}
        self.root = None
        self.frames = 0
        self.lock = threading.Lock()
        dispatcher = Dispatcher()
        dispatcher.map("/VMC/Ext/Bone/Pos", self._bone)
        dispatcher.map("/VMC/Ext/Root/Pos", self._root)
        dispatcher.map("/VMC/Ext/T", self._time)
        self.server = BlockingOSCUDPServer(("127.0.0.1", 0), dispatcher)
        self.port = self.server.server_address[1]
        self.thread = threading.Thread(target=self.server.serve_forever, daemon=True)
        self.thread.start()

    def _bone(self, address, name, *values):
        with self.lock:
            self.bones[name] = np.array(values, float)

    def _root(self, address, name, *values):
        self.root = np.array(values, float)

    def _time(self, address, value):
        with self.lock:
            self.frames += 1

    def close(self):
        self.server.shutdown()
        self.server.server_close()


@pytest.fixture
def receiver():
    listening = Receiver()
    yield listening
    listening.close()


def rebuild(skeleton, bones):
    """Joint positions (Unity axes) composed from received local bones, in skeleton order."""
    rotation, position = {}, {}
    for k, segment in enumerate(skeleton.segment_names):
        values = bones[HUMAN_BONES[segment]]
        x, y, z, w = values[3:]
        local = matrix_from_quaternion(np.array([w, x, y, z]))
        parent = skeleton.parents[k]
        if parent < 0:
            rotation[k], position[k] = local, values[:3]
        else:
            rotation[k] = rotation[parent] @ local
            position[k] = position[parent] + rotation[parent] @ values[:3]
    return np.array([position[k] for k in range(len(skeleton.segment_names))])


def test_a_receiver_rebuilds_the_avatar_within_a_centimetre(receiver):
    body = Body()
    sender = VmcSender("127.0.0.1", receiver.port, body.skeleton)
    try:
        for pose in random_solved_poses(body, 5, 5):
            receiver.bones.clear()
            assert sender.send(pose.segment_positions, pose.segment_orientations, 1.0)
            wait_for(lambda: len(receiver.bones) == len(HUMAN_BONES), 5, "every bone")
            with receiver.lock:
                rebuilt = rebuild(body.skeleton, dict(receiver.bones))
            expected = np.asarray(pose.segment_positions) @ WORLD_TO_UNITY.T
            assert np.abs(rebuilt - expected).max() < 0.01
            assert np.allclose(receiver.root, [0, 0, 0, 0, 0, 0, 1])
    finally:
        sender.close()


def test_the_rest_pose_is_the_identity_in_every_bone():
    body = Body()
    sender = VmcSender("127.0.0.1", 9, body.skeleton)
    rest = np.zeros_like(random_upper_body_q(body.model, np.random.default_rng(0)))
    rest[2] = 1.0  # the pelvis above the floor; every angle zero: the T-pose
    pose = body.kinematics.forward(rest)
    quaternions = quaternion_from_matrix(pose.rotations)
    bundle = OscBundle(sender.bundle(pose.positions, quaternions, 0.5))
    messages = [item for item in bundle if hasattr(item, "address")]
    bones = [m for m in messages if m.address == "/VMC/Ext/Bone/Pos"]
    assert [m.params[0] for m in bones] == list(bone_names(body.skeleton))
    for message in bones[1:]:  # the hips carry the world pose
        assert np.allclose(message.params[4:], [0, 0, 0, 1], atol=1e-6)
    assert [m.address for m in messages][-2:] == ["/VMC/Ext/OK", "/VMC/Ext/T"]
    sender.close()


def test_bad_targets_are_refused():
    for text in ("nohost", ":39539", "host:port", ""):
        with pytest.raises(ValueError, match="HOST:PORT"):
            parse_target(text)
    assert parse_target("[::1]:39539") == ("::1", 39539)
    with pytest.raises(ValueError, match="port"):
        VmcSender("127.0.0.1", 70000, Body().skeleton)


def test_a_client_and_the_bridge_stream_at_the_tick_rate(processes, receiver):
    base = free_base_port()
    processes.start("server", "--port", str(base), name="server")
    processes.start(
        "client", "--server", f"127.0.0.1:{base}", "--user", "ann", "--source", SOURCE,
        "--height", "1.7", "--vmc", f"127.0.0.1:{receiver.port}", name="ann",
    )
    from footfall.server import transport
    from footfall.server.probe_cli import query

    wait_for(lambda: receiver.frames > 10, 60, "the client's VMC frames")
    address = transport.ServerAddress("127.0.0.1", base)
    first, accepted, started = receiver.frames, query(address, 2.0).accepted, time.monotonic()
    time.sleep(3.0)
    sent = query(address, 2.0).accepted - accepted  # the client's ticks meanwhile
    received = receiver.frames - first
    rate = received / (time.monotonic() - started)
    # one VMC frame per tick, at the tick rate (100 Hz, less only if the machine is loaded)
    assert received >= 0.9 * sent and rate >= 50.0, (received, sent, rate)  # UDP: no resend
    bridge_receiver = Receiver()
    try:
        bridge = processes.start(
            "vmc", "--server", f"127.0.0.1:{base}", "--user", "ann",
            "--to", f"127.0.0.1:{bridge_receiver.port}", "--seconds", "4", name="bridge",
        )
        wait_for(lambda: bridge_receiver.frames > 100, 30, "the bridge's VMC frames")
        assert bridge.wait(timeout=30) == 0
        assert "frames sent" in processes.log(bridge)
        assert set(bridge_receiver.bones) == set(HUMAN_BONES.values())
    finally:
        bridge_receiver.close()
    bad = processes.start("vmc", "--user", "ann", "--to", "nowhere", name="bad")
    assert bad.wait(timeout=30) == 2 and "HOST:PORT" in processes.log(bad)
