"""The master server in-process (a thread) against real sockets on 127.0.0.1."""

import itertools
import math
import threading
import time

import pytest
import zmq
from avatar_factory import make_skeleton, make_state
from network_helpers import free_base_port, wait_for

from footfall.client.publisher import Publisher
from footfall.proto.footfall.v1 import footfall_pb2 as pb
from footfall.server import codec, transport
from footfall.server.probe_cli import query
from footfall.server.service import MasterServer, ServerConfig
from footfall.server.subscriber import SceneSubscriber


@pytest.fixture(params=["compiled", "python"])
def server(request):
    """A running server; each test runs with the compiled ingest check and without."""
    base = free_base_port()
    master = MasterServer(ServerConfig(port=base, timeout_s=0.5))
    if request.param == "python":
        master._fast_screen = None
    thread = threading.Thread(target=master.run, daemon=True)
    thread.start()
    yield master
    master.stop_event.set()
    thread.join(timeout=5)
    master.close()


@pytest.fixture
def context():
    ctx = zmq.Context()
    yield ctx
    ctx.destroy(linger=0)


def address(master):
    return transport.ServerAddress("127.0.0.1", master.config.port)


def raw_client(context, master):
    socket = context.socket(zmq.DEALER)
    socket.setsockopt(zmq.LINGER, 0)
    socket.connect(address(master).ingest)
    return socket


def client_message(state=None, skeleton=None, user="alice", session="s-alice"):
    if skeleton is not None:
        return pb.ClientMessage(
            skeleton=codec.skeleton_to_proto(skeleton, user, session)
        ).SerializeToString()
    return pb.ClientMessage(state=codec.state_to_proto(state)).SerializeToString()


def publish_for(publishers, users, seconds, start=0):
    sequence = start
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        for publisher, user in zip(publishers, users, strict=True):
            publisher.publish(make_state(user, sequence, session_id=f"s-{user}"))
        sequence += 1
        time.sleep(0.01)
    return sequence


def test_publishers_appear_in_the_scene_with_skeletons(server, context):
    users = ["alice", "bob", "carol"]
    publishers = [Publisher(address(server), make_skeleton(), context=context) for _ in users]
    with SceneSubscriber(address(server).scene, context=context) as viewer:

        def complete():
            publish_for(publishers, users, 0.05)
            scene = viewer.poll(0.0)
            return scene if scene and sorted(scene.avatars) == users else None

        scene = wait_for(complete, 10, "three avatars in the scene")
        assert sorted(scene.skeletons) == users
        assert scene.skeletons["bob"].segment_names == make_skeleton().segment_names
    for publisher in publishers:
        publisher.close()


def test_hostile_input_is_rejected_counted_and_leaves_others_served(server, context):
    good = Publisher(address(server), make_skeleton(), context=context)
    hostile = raw_client(context, server)
    nan_state = make_state("mallory", 1, session_id="s-m")
    nan_message = codec.state_to_proto(nan_state)
    nan_message.zmp[0] = math.nan
    nan_payload = pb.ClientMessage(state=nan_message).SerializeToString()
    scene_payload = pb.SceneState(server_time_s=1.0, sequence=2).SerializeToString()
    sequence = 0
    for _ in range(3):
        hostile.send(b"\xff\xfe garbage \x00\x01")  # malformed
        hostile.send(scene_payload)  # wrong type
        hostile.send(b"\x0a" + b"x" * (transport.MAX_MESSAGE_BYTES + 10))  # oversized (app cap)
        hostile.send_multipart([b"a", b"b"])  # multipart
        hostile.send(nan_payload)  # NaN
    # Replays and reordering of a legitimate session:
    hostile.send(client_message(skeleton=make_skeleton(), user="replayer", session="s-r"))
    for sequence in (5, 6, 6, 3):
        hostile.send(client_message(make_state("replayer", sequence, session_id="s-r")))
    # Another session claims a live user:
    thief = Publisher(address(server), make_skeleton(), context=context)
    sequence = publish_for([good], ["alice"], 0.3)
    thief.publish(make_state("alice", 10_000, session_id="s-thief"))
    sequence = publish_for([good], ["alice"], 0.3, sequence)
    reply = wait_for(
        lambda: (
            (r := query(address(server), 2.0, context=context))
            and r.rejected.get("user_taken")
            and r
        ),
        10,
        "the rejections to be counted",
    )
    rejected = dict(reply.rejected)
    assert rejected["malformed"] == 3 and rejected["wrong_type"] == 3
    assert rejected["oversized"] == 3 and rejected["multipart"] == 3
    assert rejected["not_finite"] == 3 and rejected["stale_sequence"] == 2
    assert rejected["user_taken"] >= 1
    alice = [a for a in reply.avatars if a.user == "alice"]
    assert len(alice) == 1 and alice[0].session_id == "s-alice"
    assert not [a for a in reply.avatars if a.user == "mallory"]

    def thief_told():
        thief.publish(make_state("alice", 10_001, session_id="s-thief"))  # reads replies
        return thief.rejections.get("user_taken")

    wait_for(thief_told, 5, "the thief to be told its name is taken")
    for socket in (good, thief):
        socket.close()
    hostile.close(linger=0)


def test_unpacked_doubles_smuggled_beside_the_packed_ones_never_reach_viewers(server, context):
    import itertools
    import struct

    from footfall.server import wire

    hostile = raw_client(context, server)
    hostile.send(client_message(skeleton=make_skeleton(), user="sly", session="s-sly"))
    viewer = context.socket(zmq.SUB)
    viewer.setsockopt(zmq.LINGER, 0)
    viewer.setsockopt(zmq.SUBSCRIBE, transport.UPDATE_TOPIC)
    viewer.connect(address(server).scene)
    seen = []
    sequences = itertools.count()

    def forwarded():
        state = codec.state_to_proto(make_state("sly", next(sequences), session_id="s-sly"))
        smuggled = (
            state.SerializeToString() + wire.varint(10 << 3 | 1) + struct.pack("<d", math.nan)
        )
        assert len(pb.AvatarState.FromString(smuggled).segment_positions) == 40  # a plain parser
        hostile.send(wire.length_field(1, smuggled))
        while viewer.poll(50, zmq.POLLIN):
            update = pb.SceneState.FromString(viewer.recv_multipart()[1])
            seen.extend(update.avatars)
        seen.append(None)
        return [a for a in seen if a is not None]

    states = wait_for(forwarded, 10, "the smuggling client's states to be forwarded")
    for state in states:
        assert len(state.segment_positions) == 39
        assert all(math.isfinite(value) for value in state.segment_positions)
    hostile.close(linger=0)
    viewer.close(linger=0)


def test_a_frame_above_the_transport_cap_drops_that_peer_only(server, context):
    good = Publisher(address(server), make_skeleton(), context=context)
    hostile = raw_client(context, server)
    hostile.send(b"x" * (transport.TRANSPORT_MAX_MESSAGE_BYTES + 1))
    publish_for([good], ["alice"], 0.5)
    reply = query(address(server), 2.0, context=context)
    assert reply is not None and [a.user for a in reply.avatars] == ["alice"]
    good.close()
    hostile.close(linger=0)


def test_silent_avatar_is_removed_and_viewers_are_told_then_it_comes_back(server, context):
    publishers = [Publisher(address(server), make_skeleton(), context=context) for _ in range(2)]
    with SceneSubscriber(address(server).scene, context=context) as viewer:

        def both():
            publish_for(publishers, ["a", "b"], 0.05)
            scene = viewer.poll(0)
            return scene and sorted(scene.avatars) == ["a", "b"]

        wait_for(both, 10, "both avatars")
        removed = []

        def a_removed():
            publish_for(publishers[1:], ["b"], 0.05, 1000)
            scene = viewer.poll(0)
            if scene:
                removed.extend(scene.removed)
                return "a" in removed and sorted(scene.avatars) == ["b"]
            return False

        wait_for(a_removed, 10, "a to be removed")

        def a_back():
            publish_for(publishers, ["a", "b"], 0.05, 2000)
            scene = viewer.poll(0)
            return scene and sorted(scene.avatars) == ["a", "b"]

        wait_for(a_back, 10, "a to come back")
    for publisher in publishers:
        publisher.close()


def test_a_viewer_that_never_reads_does_not_stall_the_server(server, context):
    stuck = context.socket(zmq.SUB)
    stuck.setsockopt(zmq.LINGER, 0)
    stuck.setsockopt(zmq.RCVHWM, 1)
    stuck.setsockopt(zmq.RCVBUF, 4096)
    stuck.setsockopt(zmq.SUBSCRIBE, b"")
    stuck.connect(address(server).scene)
    publisher = Publisher(address(server), make_skeleton(), context=context)
    before = server.scenes_published
    sequence = publish_for([publisher], ["alice"], 1.5)
    with SceneSubscriber(address(server).scene, context=context, updates=True) as viewer:

        def fresh():
            publish_for([publisher], ["alice"], 0.05, sequence)
            scene = viewer.poll(0)
            return scene and "alice" in scene.avatars and scene.avatars["alice"].sequence > sequence

        wait_for(fresh, 10, "a reading viewer to get fresh states")
    assert server.scenes_published - before > 30
    stuck.close(linger=0)
    publisher.close()


def test_late_viewer_gets_every_skeleton_in_its_first_scene(server, context):
    publishers = [Publisher(address(server), make_skeleton(), context=context) for _ in range(3)]
    users = ["a", "b", "c"]
    with SceneSubscriber(address(server).scene, context=context) as first:

        def all_three():
            publish_for(publishers, users, 0.05)
            scene = first.poll(0)
            return scene and sorted(scene.avatars) == users

        wait_for(all_three, 10, "three avatars")
    sequence = publish_for(publishers, users, 1.2)  # past a keyframe: no skeleton in flight
    with SceneSubscriber(address(server).scene, context=context) as late:

        def first_scene():
            publish_for(publishers, users, 0.02, sequence)
            return late.poll(0)

        scene = wait_for(first_scene, 10, "the late viewer's first scene")
        assert sorted(scene.avatars) == users and sorted(scene.skeletons) == users
    for publisher in publishers:
        publisher.close()


def test_server_asks_for_a_missing_skeleton(server, context):
    socket = raw_client(context, server)
    socket.send(client_message(make_state("zed", 0, session_id="s-z")))
    assert socket.poll(5000, zmq.POLLIN)
    reply = pb.ServerMessage.FromString(socket.recv())
    assert reply.WhichOneof("body") == "skeleton_request"
    assert (reply.skeleton_request.user, reply.skeleton_request.session_id) == ("zed", "s-z")
    socket.close(linger=0)


def test_config_is_validated():
    with pytest.raises(ValueError, match="^timeout_s: expected a finite value > 0, got nan$"):
        ServerConfig(timeout_s=math.nan)
    with pytest.raises(ValueError, match="^port: expected 1..65533, got 65535$"):
        ServerConfig(port=65535)


def test_ingest_latency_is_taken_at_each_message_not_once_per_batch(context, monkeypatch):
    import footfall.server.service as service

    base = free_base_port()
    master = MasterServer(ServerConfig(port=base))
    try:
        socket = raw_client(context, master)
        socket.send(client_message(skeleton=make_skeleton(), user="a", session="s-a"))
        for sequence in range(5):
            socket.send(
                client_message(make_state("a", sequence, session_id="s-a", send_time_s=1.0))
            )
        wait_for(lambda: master.ingest.poll(0, zmq.POLLIN), 10, "queued messages")
        time.sleep(0.2)  # let all six arrive, so that one drain takes them as one batch
        ticks = itertools.count(1000)
        monkeypatch.setattr(service.time, "time", lambda: float(next(ticks)))
        pending: list[bytes] = []
        master._drain_ingest(pending)
        batch = len(pending)
        # a loaded machine may deliver the rest later: collect them (bounded) rather than fail
        wait_for(lambda: master._drain_ingest(pending) or len(pending) == 5, 10, "five states")
        monkeypatch.undo()
        latencies = master.latency._values[: master.latency._count].tolist()
        assert batch >= 2 and len(latencies) == 5 and len(set(latencies)) == 5
        socket.close(linger=0)
    finally:
        master.close()


def test_a_bug_on_one_message_is_counted_not_fatal(server, context, monkeypatch):
    def broken(*args, **kwargs):
        raise RuntimeError("boom")

    monkeypatch.setattr(server, "_screen", broken)
    socket = raw_client(context, server)
    socket.send(b"anything")
    socket.send(b"anything again")
    reply = wait_for(
        lambda: (
            (r := query(address(server), 1.0, context=context))
            and r.rejected.get("internal_error") == 2
            and r
        ),
        10,
        "the internal errors to be counted",
    )
    assert reply is not None
    socket.close(linger=0)


def test_probe_counts_the_viewers(server, context):
    def viewers():
        reply = query(address(server), 1.0, context=context)
        return reply.viewers if reply else None

    first = SceneSubscriber(address(server).scene, context=context)
    second = SceneSubscriber(address(server).scene, context=context, updates=True)
    wait_for(lambda: viewers() == 2, 10, "two viewers")
    second.close()
    wait_for(lambda: viewers() == 1, 10, "one viewer left")
    first.close()


def test_update_batches_are_built_only_for_update_subscribers(server, context):
    publisher = Publisher(address(server), make_skeleton(), context=context)
    with SceneSubscriber(address(server).scene, context=context) as viewer:
        wait_for(
            lambda: (
                publish_for([publisher], ["a"], 0.05) and (s := viewer.poll(0)) and "a" in s.avatars
            ),
            10,
            "the avatar in full scenes",
        )
        assert server.accepted > 0 and server.updates_published == 0
    with SceneSubscriber(address(server).scene, context=context, updates=True):
        wait_for(
            lambda: (
                publish_for([publisher], ["a"], 0.05, 10_000 + server.accepted)
                and server.updates_published > 0
            ),
            10,
            "update batches once someone listens",
        )
    publisher.close()



def test_a_server_that_fails_to_start_releases_its_ports_at_once(tmp_path):
    base = free_base_port()
    missing = tmp_path / "no-such-folder" / "scene.rec"
    expected = r"^record: cannot create .*scene\.rec: No such file"
    with pytest.raises(ValueError, match=expected) as failed:
        MasterServer(ServerConfig(port=base, record_path=missing))
    # The traceback (kept here, as a logger or a debugger keeps it) holds the half-built
    # server: its ports must be free without waiting for garbage collection.
    master = MasterServer(ServerConfig(port=base))
    del failed
    master.close()
    assert master.context.closed  # the context it made itself goes with it
    master.close()  # idempotent


def _drained(messages, compiled):
    """Counts and forwarded states after one inproc client sent ``messages``."""
    context = zmq.Context()
    master = MasterServer(ServerConfig(port=free_base_port()), context=context)
    if not compiled:
        master._fast_screen = None
    socket = context.socket(zmq.DEALER)
    try:
        master.ingest.bind("inproc://drained")
        socket.connect("inproc://drained")
        for message in messages:
            socket.send_multipart(message if isinstance(message, list) else [message])
        time.sleep(0.1)
        forwarded: list[bytes] = []
        for _ in range(100):
            count = len(forwarded)
            master._drain_ingest(forwarded)
            if len(forwarded) == count and not master.ingest.poll(0, zmq.POLLIN):
                break
        return (
            dict(master.rejections.counts),
            master.accepted,
            [pb.AvatarState.FromString(state) for state in forwarded],
        )
    finally:
        socket.close(linger=0)
        master.close()
        context.term()


def test_the_compiled_and_python_ingest_paths_give_the_same_answers():
    skeleton = make_skeleton()
    nan = codec.state_to_proto(make_state("bob", 4, session_id="s-b"))
    nan.zmp[0] = math.nan
    wide = codec.state_to_proto(make_state("bob", 5, session_id="s-b"))
    wide.user = "bob"
    del wide.joint_angles[-3:]  # another layout than the session's skeleton
    messages = [
        client_message(skeleton=skeleton, user="ann", session="s-a"),
        client_message(skeleton=skeleton, user="bob", session="s-b"),
        *(client_message(make_state("ann", k, session_id="s-a")) for k in range(1, 6)),
        client_message(make_state("ann", 3, session_id="s-a")),  # stale
        client_message(make_state("bob", 1, session_id="s-b")),
        pb.ClientMessage(state=nan).SerializeToString(),
        pb.ClientMessage(state=wide).SerializeToString(),
        client_message(make_state("bob", 2, session_id="s-other")),  # name taken
        client_message(make_state("cid", 1, session_id="s-c")),  # no skeleton yet
        b"\xff garbage",
        [b"two", b"frames"],
        client_message(make_state("bob", 6, session_id="s-b")),
    ]
    compiled, python = _drained(messages, True), _drained(messages, False)
    assert compiled == python
    counts, accepted, forwarded = compiled
    assert accepted == 8 and len(forwarded) == 7  # cid's is kept, not shown before its skeleton
    assert counts == {
        "stale_sequence": 1, "not_finite": 1, "bad_shape": 1, "user_taken": 1,
        "malformed": 1, "multipart": 1,
    }


def test_a_drain_leaves_a_flood_queued_and_serves_the_others_first():
    import footfall.server.service as service

    context = zmq.Context()
    config = ServerConfig(port=free_base_port(), connection_rate_hz=1.0, connection_burst=1.0)
    master = MasterServer(config, context=context)
    flooder, operator = context.socket(zmq.DEALER), context.socket(zmq.DEALER)
    try:
        master.ingest.bind("inproc://flood")
        for socket in (flooder, operator):
            socket.connect("inproc://flood")
        for _ in range(200):
            flooder.send(b"\xff garbage")
        operator.send(client_message(skeleton=make_skeleton(), user="ann", session="s-a"))
        time.sleep(0.1)
        master._drain_ingest([])
        first = master.budget.dropped
        assert first <= service._FLOOD_RUN + 1  # it stopped reading the flood ...
        assert "ann" in master.scene.avatars  # ... and the operator was served anyway
        for _ in range(100):
            master._drain_ingest([])
        assert master.budget.dropped == 199  # every flood message counted in the end
    finally:
        for socket in (flooder, operator):
            socket.close(linger=0)
        master.close()
        context.term()
