import gc
import time
import warnings

import pytest
import zmq
from avatar_factory import make_skeleton, make_state
from network_helpers import free_base_port, wait_for

from footfall.proto.footfall.v1 import footfall_pb2 as pb
from footfall.server import transport, wire
from footfall.server.assembly import SceneAssembler
from footfall.server.recording import SceneRecorder, read_header, read_scene_messages, read_scenes
from footfall.state import SceneState


def scenes(count=30, start=1000.0):
    skeleton = make_skeleton()
    out = []
    for index in range(count):
        users = ["a", "b"] if index < count // 2 else ["b", "c"]
        out.append(
            SceneState(
                server_time_s=start + 0.01 * index,
                sequence=index + 1,
                avatars={u: make_state(u, index, session_id=f"s-{u}") for u in users},
                skeletons={u: skeleton for u in users},
                removed=("a",) if index == count // 2 else (),
            )
        )
    return out


def summary(scene):
    return (
        scene.sequence,
        scene.server_time_s,
        tuple(sorted((u, s.sequence, s.session_id) for u, s in scene.avatars.items())),
        tuple(sorted(scene.skeletons)),
        scene.removed,
    )


def test_recording_roundtrip_keeps_every_scene_and_writes_skeletons_once(tmp_path):
    path = tmp_path / "scenes.ffrec"
    written = scenes()
    with SceneRecorder(path, producer="test") as recorder:
        for scene in written:
            recorder.write(scene)
    header = read_header(path)
    assert (header.magic, header.schema, header.schema_version, header.producer) == (
        "footfall-scene-recording",
        "footfall.v1",
        1,
        "test",
    )
    assert [summary(s) for s in read_scenes(path)] == [summary(s) for s in written]
    skeleton_counts = [len(m.skeletons) for m in read_scene_messages(path)]
    assert skeleton_counts[0] == 2 and sum(skeleton_counts) == 3  # a, b, then c


def test_reading_the_header_closes_the_file(tmp_path):
    path = tmp_path / "one.ffrec"
    with SceneRecorder(path) as recorder:
        for recorded in scenes(2):
            recorder.write(recorded)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ResourceWarning)
        assert read_header(path).magic == "footfall-scene-recording"
        gc.collect()
    assert [w for w in caught if issubclass(w.category, ResourceWarning)] == []


def test_not_a_recording_is_refused_clearly(tmp_path):
    path = tmp_path / "junk.bin"
    with path.open("wb") as stream:
        wire.write_delimited(stream, pb.RecordingHeader(magic="other").SerializeToString())
    with pytest.raises(ValueError, match="expected magic 'footfall-scene-recording', got 'other'"):
        read_header(path)
    with pytest.raises(ValueError, match="^recording: cannot open .*missing: No such file"):
        read_header(tmp_path / "missing")


def test_a_recording_of_another_schema_version_is_refused(tmp_path):
    path = tmp_path / "v2.ffrec"
    header = pb.RecordingHeader(magic="footfall-scene-recording", schema="footfall.v2")
    header.schema_version = 1
    with path.open("wb") as stream:
        wire.write_delimited(stream, header.SerializeToString())
    with pytest.raises(ValueError, match="has schema footfall.v2 version 1, this build reads"):
        list(read_scenes(path))


def test_truncated_recording_raises_after_the_good_scenes(tmp_path):
    path = tmp_path / "cut.ffrec"
    with SceneRecorder(path) as recorder:
        for scene in scenes(4):
            recorder.write(scene)
    path.write_bytes(path.read_bytes()[:-10])
    reader = read_scenes(path)
    assert len([next(reader) for _ in range(3)]) == 3
    with pytest.raises(ValueError, match="truncated record"):
        next(reader)


def test_replay_publishes_the_same_scene_sequence(tmp_path, processes):
    path = tmp_path / "scenes.ffrec"
    written = scenes(40)
    with SceneRecorder(path) as recorder:
        for scene in written:
            recorder.write(scene)
    base = free_base_port()
    replay = processes.start(
        "replay", str(path), "--port", str(base), "--wait", "20", "--speed", "2", name="replay"
    )
    context = zmq.Context.instance()
    socket = context.socket(zmq.SUB)
    socket.setsockopt(zmq.LINGER, 0)
    socket.setsockopt(zmq.SUBSCRIBE, b"")
    socket.connect(transport.ServerAddress("127.0.0.1", base).scene)
    assembler = SceneAssembler()
    received = []
    deadline = time.monotonic() + 30
    try:
        while len(received) < len(written) and time.monotonic() < deadline:
            if socket.poll(200, zmq.POLLIN):
                topic, payload = socket.recv_multipart()
                assert topic == transport.SCENE_TOPIC
                assembler.add(pb.SceneState.FromString(payload))
                received.append(summary(assembler.scene()))
    finally:
        socket.close(linger=0)
    assert received == [summary(s) for s in written]
    wait_for(lambda: replay.poll() is not None, 10, "the replay to end")
    assert replay.returncode == 0, processes.log(replay)


def test_replay_of_a_bad_file_exits_2(tmp_path, processes):
    path = tmp_path / "bad.ffrec"
    path.write_bytes(b"\x05hello")
    replay = processes.start("replay", str(path), name="bad-replay")
    assert replay.wait(timeout=30) == 2
    assert "footfall replay: recording:" in processes.log(replay)
    assert "Traceback" not in processes.log(replay)
