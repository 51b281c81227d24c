import math
from pathlib import Path

import av
import numpy as np
import pytest
from network_helpers import free_base_port
from PIL import Image

from footfall.server.recording import SceneRecorder
from footfall.viewer.camera import Camera
from footfall.viewer.headless import (
    FrameWriter,
    HeadlessOptions,
    OffscreenTarget,
    run_headless,
    save_png,
    standalone_context,
)
from footfall.viewer.overlays import HUD_WARNING
from footfall.viewer.renderer import Renderer
from footfall.viewer.sources import LiveSource, open_file
from footfall.viewer.synthetic import synthetic_scene

SIZE = (160, 96)


@pytest.fixture(scope="module")
def recording(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("recording") / "walk.ffrec"
    with SceneRecorder(path) as recorder:
        for k in range(31):  # 1 s at 30 scenes/s
            recorder.write(synthetic_scene(2, k / 30.0, k))
    return path


@pytest.mark.parametrize("samples", [0, 4])
def test_offscreen_image_has_row_zero_at_the_top(samples):
    ctx = standalone_context()
    target = OffscreenTarget(ctx, *SIZE, samples=samples)
    renderer = Renderer(ctx)
    renderer.render(target.framebuffer, None, Camera(elevation_rad=0.3))
    image = target.read()
    sky = np.asarray(renderer.config.background) * 255
    assert image.shape == (SIZE[1], SIZE[0], 3) and image.dtype == np.uint8
    assert np.abs(image[0, 0] - sky).max() < 2  # sky above
    assert np.abs(image[-1, 0].astype(float) - sky).max() > 15  # floor below
    renderer.release()
    target.release()
    assert ctx.error == "GL_NO_ERROR"
    ctx.release()
    with pytest.raises(ValueError, match=r"^width, height: expected >= 16 px, got 8x8$"):
        OffscreenTarget(None, 8, 8)  # type: ignore[arg-type]


def test_frame_writer_writes_numbered_pngs_and_an_h264_video(tmp_path):
    frames = [np.full((SIZE[1], SIZE[0], 3), 40 * k, np.uint8) for k in range(5)]
    with FrameWriter(tmp_path / "frames", tmp_path / "out.mp4", 10.0, SIZE) as writer:
        for frame in frames:
            writer.write(frame)
    assert sorted(p.name for p in (tmp_path / "frames").iterdir()) == [
        f"frame_{k:05d}.png" for k in range(5)
    ]
    assert np.array_equal(
        np.asarray(Image.open(tmp_path / "frames" / "frame_00003.png")), frames[3]
    )
    with av.open(str(tmp_path / "out.mp4")) as container:
        stream = container.streams.video[0]
        assert stream.codec_context.name == "h264"
        decoded = [frame.to_ndarray(format="rgb24") for frame in container.decode(stream)]
    assert len(decoded) == 5 and decoded[0].shape == (SIZE[1], SIZE[0], 3)
    assert abs(int(decoded[4].mean()) - 160) < 6
    with pytest.raises(
        ValueError, match=r"^size: expected even width and height for video, got \(161, 96\)$"
    ):
        FrameWriter(None, tmp_path / "odd.mp4", 10.0, (161, 96))
    for fps in (0.0, math.inf, math.nan):
        with pytest.raises(ValueError, match=rf"^fps: {POSITIVE} {fps}$"):
            FrameWriter(None, None, fps, SIZE)


def test_save_png_leaves_no_partial_file(tmp_path):
    save_png(np.zeros((4, 4, 3), np.uint8), tmp_path / "deep" / "a.png")
    assert [p.name for p in (tmp_path / "deep").iterdir()] == ["a.png"]


@pytest.mark.parametrize(
    ("fields", "limit"),
    [
        ({"frames": 7, "out_dir": Path("x")}, 7),
        ({"seconds": 1.0, "fps": 30.0, "video": Path("x.mp4")}, 30),
        ({"snapshot": Path("x.png")}, 1),
        ({"out_dir": Path("x")}, None),
    ],
)
def test_frame_limit(fields, limit):
    assert HeadlessOptions(**fields).frame_limit == limit


POSITIVE = "expected a finite value > 0, got"


@pytest.mark.parametrize(
    ("fields", "message"),
    [
        ({}, r"^output: expected at least one of out_dir, video, snapshot$"),
        ({"snapshot": Path("x"), "fps": 0.0}, rf"^fps: {POSITIVE} 0.0$"),
        ({"snapshot": Path("x"), "fps": math.inf}, rf"^fps: {POSITIVE} inf$"),
        ({"snapshot": Path("x"), "fps": math.nan}, rf"^fps: {POSITIVE} nan$"),
        ({"snapshot": Path("x"), "frames": 0}, r"^frames: expected >= 1, got 0$"),
        ({"snapshot": Path("x"), "seconds": -1.0}, rf"^seconds: {POSITIVE} -1.0$"),
        ({"snapshot": Path("x"), "seconds": math.inf}, rf"^seconds: {POSITIVE} inf$"),
        ({"snapshot": Path("x"), "speed": 0.0}, rf"^speed: {POSITIVE} 0.0$"),
        ({"snapshot": Path("x"), "speed": math.nan}, rf"^speed: {POSITIVE} nan$"),
        (
            {"snapshot": Path("x"), "wait_s": math.nan},
            r"^wait_s: expected a finite value >= 0, got nan$",
        ),
    ],
)
def test_options_validate(fields, message):
    with pytest.raises(ValueError, match=message):
        HeadlessOptions(**fields)


def test_a_recording_plays_to_its_end_with_the_snapshot_as_last_frame(recording, tmp_path):
    options = HeadlessOptions(
        width=SIZE[0],
        height=SIZE[1],
        samples=0,
        fps=30.0,
        out_dir=tmp_path / "frames",
        snapshot=tmp_path / "last.png",
    )
    messages: list[str] = []
    assert run_headless(open_file(recording), options, say=messages.append) == 0
    frames = sorted((tmp_path / "frames").iterdir())
    assert len(frames) == 31
    assert np.array_equal(
        np.asarray(Image.open(frames[-1])), np.asarray(Image.open(tmp_path / "last.png"))
    )
    assert messages[-1].startswith("rendered 31 frame(s) into ")


def test_a_failure_before_the_first_frame_releases_the_gl_context(
    recording, tmp_path, monkeypatch
):
    import footfall.viewer.headless as headless

    contexts = []

    def recorded_context():
        contexts.append(standalone_context())
        return contexts[-1]

    def broken_scene_at(time_s):
        raise ValueError("recording: a broken scene")

    monkeypatch.setattr(headless, "standalone_context", recorded_context)
    source = open_file(recording)
    monkeypatch.setattr(source, "scene_at", broken_scene_at)  # fails while priming footprints
    options = HeadlessOptions(
        width=SIZE[0], height=SIZE[1], samples=0, start_s=0.5, snapshot=tmp_path / "x.png"
    )
    with pytest.raises(ValueError, match="^recording: a broken scene$"):
        run_headless(source, options, say=lambda message: None)
    assert type(contexts[0].mglo).__name__ == "InvalidObject"  # released


def test_a_snapshot_alone_is_one_frame_from_the_middle(recording, tmp_path):
    options = HeadlessOptions(
        width=SIZE[0], height=SIZE[1], samples=0, snapshot=tmp_path / "one.png"
    )
    assert run_headless(open_file(recording), options, say=lambda message: None) == 0
    assert Image.open(tmp_path / "one.png").size == SIZE


def test_a_missing_server_gives_disconnected_frames_and_status_one(tmp_path):
    source = LiveSource(f"127.0.0.1:{free_base_port()}")
    options = HeadlessOptions(
        width=480, height=270, samples=0, fps=20.0, frames=2, wait_s=0.2, out_dir=tmp_path
    )
    try:
        assert run_headless(source, options, say=lambda message: None) == 1
    finally:
        source.close()
    image = np.asarray(Image.open(tmp_path / "frame_00001.png")).astype(int)
    warning = np.asarray(HUD_WARNING) * 255
    hud = image[:60, :400].reshape(-1, 3)
    assert (np.abs(hud - warning).max(axis=1) < 40).sum() > 20  # the red DISCONNECTED line


def test_video_slots_keep_wall_time_across_skipped_frames(tmp_path):
    with FrameWriter(None, tmp_path / "gaps.mp4", 10.0, SIZE) as writer:
        for slot in (0, 1, 5, 20):
            writer.write(np.full((SIZE[1], SIZE[0], 3), 50, np.uint8), slot)
        writer.write(np.zeros((SIZE[1], SIZE[0], 3), np.uint8))  # next slot: 21
    with av.open(str(tmp_path / "gaps.mp4")) as container:
        times = [
            round(float(frame.time), 3) for frame in container.decode(container.streams.video[0])
        ]
    assert times == [0.0, 0.1, 0.5, 2.0, 2.1]
