from dataclasses import replace

import pytest
from network_helpers import Processes, free_base_port, wait_for

from footfall.evaluation.result import save_result
from footfall.server.recording import SceneRecorder
from footfall.viewer.sources import FileSource, LiveSource, open_file
from footfall.viewer.synthetic import synthetic_scene


def scenes(times):
    return [synthetic_scene(1, t, k) for k, t in enumerate(times)]


def test_scene_at_gives_the_last_scene_not_after_the_time_and_rewinds():
    opened = []

    def open_scenes():
        opened.append(1)
        return iter(scenes([10.0, 10.5, 11.0]))

    source = FileSource("three", open_scenes)
    assert source.start_time_s == 10.0
    assert source.scene_at(-1.0).sequence == 0  # before the first: the first
    assert source.scene_at(0.7).sequence == 1
    assert not source.finished
    assert source.scene_at(1.0).sequence == 2
    assert source.finished
    assert source.scene_at(0.2).sequence == 0  # back in time: read again
    assert len(opened) == 2  # the constructor and the one rewind
    assert source.duration_s() == pytest.approx(1.0)


def test_a_file_without_scenes_is_refused():
    with pytest.raises(ValueError, match=r"^empty: the file holds no scene$"):
        FileSource("empty", lambda: iter(()))


def test_open_file_reads_recordings_and_results(tmp_path):
    recording = tmp_path / "walk.ffrec"
    with SceneRecorder(recording) as recorder:
        for scene in scenes([0.0, 0.1, 0.2]):
            recorder.write(scene)
    source = open_file(recording)
    assert source.name == "walk.ffrec"
    assert set(source.scene_at(0.15).avatars) == {"user00"}
    result = tmp_path / "run.npz"
    states = [
        replace(s.avatars["user00"], tracking_time_s=5.0 + 0.01 * k, send_time_s=1e9 + 1e-4 * k)
        for k, s in enumerate(scenes([0.0, 0.01, 0.02, 0.03]))
    ]
    save_result(result, synthetic_scene(1).skeletons["user00"], states)
    played = open_file(result)
    assert played.start_time_s == pytest.approx(5.0)  # the tracking clock, not the send times
    assert played.scene_at(0.025).sequence == 2


@pytest.mark.parametrize(
    ("name", "content", "message"),
    [
        ("missing.ffrec", None, r"missing.ffrec: no such file$"),
        ("junk.ffrec", b"\x05hello world", r"is not a Footfall scene recording"),
        ("junk.npz", b"not a zip", r"junk.npz"),
    ],
)
def test_open_file_explains_bad_files(tmp_path, name, content, message):
    path = tmp_path / name
    if content is not None:
        path.write_bytes(content)
    with pytest.raises(ValueError, match=message):
        open_file(path)


def test_live_source_sees_a_replay_then_its_disappearance(tmp_path):
    recording = tmp_path / "walk.ffrec"
    with SceneRecorder(recording) as recorder:
        for scene in scenes([k / 30.0 for k in range(60)]):
            recorder.write(scene)
    port = free_base_port()
    with Processes(tmp_path) as processes:
        replay = processes.start(
            "replay", str(recording), "--port", str(port), "--loop", name="replay"
        )
        source = LiveSource(f"127.0.0.1:{port}")
        try:
            assert source.name == f"tcp://127.0.0.1:{port + 1}"
            wait_for(lambda: source.poll(0.05) or source.latest, 20.0, "a scene from the replay")
            assert set(source.latest.avatars) == {"user00"}
            assert source.connected
            processes.kill(replay)
            wait_for(
                lambda: source.poll(0.05) or not source.connected, 5.0, "the replay to be missed"
            )
            assert not source.connected
        finally:
            source.close()
