"""Offscreen rendering: an EGL context, PNG frames, an MP4 video, a snapshot.

No window and no display are needed: ``standalone_context`` opens a headless
OpenGL 3.3 context through EGL (Mesa llvmpipe on a machine without a GPU).
``OffscreenTarget`` is a colour + depth framebuffer (optionally multisampled
and resolved) whose pixels read back as an ``(H, W, 3)`` uint8 image with
row 0 at the top. ``FrameWriter`` writes such images as numbered PNG files or
encodes them into an H.264 MP4 with PyAV.
"""

from __future__ import annotations

import math
import os
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from fractions import Fraction
from pathlib import Path
from types import TracebackType

import moderngl
import numpy as np
from PIL import Image

from footfall.state import SceneState
from footfall.viewer.camera import CameraDirector
from footfall.viewer.geometry import scene_points
from footfall.viewer.overlays import OverlayToggles, ViewerStatus
from footfall.viewer.renderer import Renderer, RendererConfig
from footfall.viewer.sources import FileSource, LiveSource


class HeadlessError(RuntimeError):
    """Offscreen OpenGL could not be set up (no EGL, no driver)."""


def standalone_context() -> moderngl.Context:
    """A headless OpenGL >= 3.3 context through EGL.

    Raises:
        HeadlessError: When EGL or an OpenGL driver is missing, with what to install.
    """
    try:
        return moderngl.create_standalone_context(require=330, backend="egl")  # type: ignore[arg-type]
    except Exception as error:  # moderngl raises plain Exception for a missing driver
        raise HeadlessError(
            f"cannot open a headless OpenGL 3.3 context through EGL ({error}); "
            "install libegl1 libgl1 libegl-mesa0 (scripts/run does)"
        ) from error


class OffscreenTarget:
    """A framebuffer to render into without a window.

    Args:
        ctx: The context.
        width: Width, px (>= 16).
        height: Height, px (>= 16).
        samples: Multisampling samples (0 for none; 2, 4, ... for smoother edges).
    """

    def __init__(self, ctx: moderngl.Context, width: int, height: int, samples: int = 0):
        if width < 16 or height < 16:
            raise ValueError(f"width, height: expected >= 16 px, got {width}x{height}")
        if samples < 0:
            raise ValueError(f"samples: expected >= 0, got {samples}")
        self.ctx = ctx
        self.size = (width, height)
        self.samples = samples
        self._colour = ctx.renderbuffer(self.size, 4)
        self._depth = ctx.depth_renderbuffer(self.size)
        self.resolved = ctx.framebuffer(self._colour, self._depth)
        if samples:
            self._ms_colour = ctx.renderbuffer(self.size, 4, samples=samples)
            self._ms_depth = ctx.depth_renderbuffer(self.size, samples=samples)
            self.framebuffer = ctx.framebuffer(self._ms_colour, self._ms_depth)
        else:
            self.framebuffer = self.resolved

    def read(self) -> np.ndarray:
        """The rendered image, ``(H, W, 3)`` uint8, row 0 at the top."""
        if self.samples:
            self.ctx.copy_framebuffer(self.resolved, self.framebuffer)
        width, height = self.size
        data = self.resolved.read(components=3, alignment=1)
        return np.frombuffer(data, np.uint8).reshape(height, width, 3)[::-1]

    def release(self) -> None:
        """Free the framebuffers (binding the default framebuffer first).

        moderngl re-binds the current framebuffer after creating a new one;
        were that one of ours, already deleted, GL would report
        GL_INVALID_OPERATION.
        """
        self.ctx.detect_framebuffer(0).use()
        for resource in (self.resolved, self._colour, self._depth):
            resource.release()
        if self.samples:
            self.framebuffer.release()
            self._ms_colour.release()
            self._ms_depth.release()


def save_png(image: np.ndarray, path: Path, compress_level: int = 6) -> None:
    """Write an ``(H, W, 3)`` uint8 image as PNG, atomically (parent folders created).

    The picture goes to a temporary file beside ``path`` first and is then
    renamed, so a reader never sees a half-written file. ``compress_level``
    is zlib's (1 fast and larger, 9 slow and smallest).
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    partial = path.with_name(f".{path.name}.partial")
    Image.fromarray(np.ascontiguousarray(image)).save(
        partial, format="PNG", compress_level=compress_level
    )
    os.replace(partial, path)


class FrameWriter:
    """Numbered PNG files in a folder, or an MP4 video, frame after frame.

    Args:
        out_dir: Folder for ``frame_00000.png``, ``frame_00001.png``, ... or None.
        video: Path of an ``.mp4`` to encode (H.264, yuv420p) or None.
        fps: Frame rate of the video, frames/s.
        size: ``(width, height)`` of the frames, px (even numbers for video).
    """

    def __init__(
        self,
        out_dir: Path | None,
        video: Path | None,
        fps: float,
        size: tuple[int, int],
    ):
        if not 0.0 < fps < math.inf:
            raise ValueError(f"fps: expected a finite value > 0, got {fps}")
        self.out_dir = out_dir
        self.video = video
        self.frames = 0
        self._container = None
        self._stream = None
        self._next_pts = 0
        self._time_base = Fraction(1)
        if out_dir is not None:
            out_dir.mkdir(parents=True, exist_ok=True)
        if video is not None:
            if size[0] % 2 or size[1] % 2:
                raise ValueError(f"size: expected even width and height for video, got {size}")
            import av  # imported here: only video output needs FFmpeg

            video.parent.mkdir(parents=True, exist_ok=True)
            self._container = av.open(str(video), mode="w")
            rate = Fraction(fps).limit_denominator(1000)
            stream = self._container.add_stream("libx264", rate=rate)  # type: ignore[union-attr]
            stream.width, stream.height = size
            stream.pix_fmt = "yuv420p"
            stream.options = {"crf": "20", "preset": "veryfast"}
            stream.codec_context.time_base = 1 / rate
            self._time_base = 1 / rate
            self._stream = stream

    def write(self, image: np.ndarray, slot: int | None = None) -> None:
        """Add one ``(H, W, 3)`` uint8 frame.

        Args:
            image: The frame.
            slot: Its place on the video's time axis, in frames (``slot / fps``
                seconds), increasing; None for right after the previous one.
                A gap holds the previous frame on screen. PNG files are
                numbered consecutively whatever the slot.
        """
        if self.out_dir is not None:
            save_png(image, self.out_dir / f"frame_{self.frames:05d}.png", compress_level=1)
        if self._stream is not None:
            import av

            frame = av.VideoFrame.from_ndarray(np.ascontiguousarray(image), format="rgb24")
            pts = self._next_pts if slot is None else max(slot, self._next_pts)
            frame.pts = pts
            frame.time_base = self._time_base
            self._next_pts = pts + 1
            for packet in self._stream.encode(frame):
                self._container.mux(packet)  # type: ignore[union-attr]
        self.frames += 1

    def close(self) -> None:
        """Flush and close the video, if any."""
        if self._stream is not None:
            for packet in self._stream.encode():
                self._container.mux(packet)  # type: ignore[union-attr]
            self._container.close()  # type: ignore[union-attr]
            self._stream = None
            self._container = None

    def __enter__(self) -> FrameWriter:
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        value: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        self.close()


@dataclass(frozen=True)
class HeadlessOptions:
    """What a headless run renders and writes.

    Attributes:
        width: Frame width, px.
        height: Frame height, px.
        samples: Multisampling samples (0: none).
        fps: Frame rate of the output, frames/s; also the pace of a live run.
        frames: Number of frames, or None (see ``seconds``).
        seconds: Length of the run, s, or None: a file plays to its end, a
            snapshot alone is one frame. A file gives ceil(seconds * fps)
            frames; a live server is sampled on the wall clock for that long
            (slots missed while drawing are skipped, so the video keeps real
            time).
        out_dir: Folder for numbered PNG frames, or None.
        video: MP4 file to encode, or None.
        snapshot: PNG of the last frame rendered, or None.
        follow: User the camera follows, or None to frame every avatar.
        start_s: Time into a file where playback starts, s; None for 0 (or
            the middle of the file for a snapshot alone).
        speed: Playback speed of a file (1 = real time).
        wait_s: A live run first waits this long for a scene, s.
        toggles: Overlays to draw.
    """

    width: int = 1280
    height: int = 720
    samples: int = 4
    fps: float = 30.0
    frames: int | None = None
    seconds: float | None = None
    out_dir: Path | None = None
    video: Path | None = None
    snapshot: Path | None = None
    follow: str | None = None
    start_s: float | None = None
    speed: float = 1.0
    wait_s: float = 10.0
    toggles: OverlayToggles = field(default_factory=OverlayToggles)

    def __post_init__(self) -> None:
        for name in ("fps", "seconds", "speed"):
            value = getattr(self, name)
            if value is not None and not 0.0 < value < math.inf:
                raise ValueError(f"{name}: expected a finite value > 0, got {value}")
        if self.frames is not None and self.frames < 1:
            raise ValueError(f"frames: expected >= 1, got {self.frames}")
        if not 0.0 <= self.wait_s < math.inf:
            raise ValueError(f"wait_s: expected a finite value >= 0, got {self.wait_s}")
        if self.out_dir is None and self.video is None and self.snapshot is None:
            raise ValueError("output: expected at least one of out_dir, video, snapshot")

    @property
    def frame_limit(self) -> int | None:
        """Frames to render, or None for 'until the file ends'."""
        if self.frames is not None:
            return self.frames
        if self.seconds is not None:
            return max(1, math.ceil(self.seconds * self.fps - 1e-9))
        if self.out_dir is None and self.video is None:
            return 1
        return None


def _say(message: str) -> None:
    print(f"footfall viewer: {message}", file=sys.stderr, flush=True)


def run_headless(
    source: LiveSource | FileSource,
    options: HeadlessOptions,
    config: RendererConfig | None = None,
    say: Callable[[str], None] = _say,
) -> int:
    """Render frames of a source offscreen and write them.

    A file is played along its own clock (frame ``i`` shows the scene at
    ``start + i * speed / fps``); a live server is sampled at ``fps`` in wall
    time, after waiting up to ``wait_s`` for its first scene, skipping the
    slots that pass while a frame is drawn. The camera
    frames every avatar (or follows one), smoothly.

    Returns:
        0 when every frame was written; 1 when a live server sent no scene at
        all (the frames then show the "disconnected" state).
    """
    live = isinstance(source, LiveSource)
    tracker = source.tracker if isinstance(source, LiveSource) else None
    live_seconds = options.seconds if live and options.frames is None else None
    limit = None if live_seconds is not None else options.frame_limit
    if options.video is not None and (options.width % 2 or options.height % 2):
        raise ValueError(
            f"size: expected even width and height for video, got {options.width}x{options.height}"
        )
    ctx = standalone_context()
    target: OffscreenTarget | None = None
    renderer: Renderer | None = None
    try:
        target = OffscreenTarget(ctx, options.width, options.height, options.samples)
        renderer = Renderer(ctx, config)
        director = CameraDirector()
        aspect = options.width / options.height
        step_s = 1.0 / options.fps
        start_s = options.start_s
        if isinstance(source, FileSource):
            if start_s is None:
                alone = limit == 1 and options.frames is None  # a snapshot alone: the middle
                start_s = 0.5 * source.duration_s() if alone else 0.0
            # steps of the last seconds before the start join the footprints
            for k in range(int(min(start_s, 3.0) * options.fps), 0, -1):
                renderer.observe(source.scene_at(start_s - k * step_s * options.speed))
        elif options.wait_s > 0.0:
            deadline = time.monotonic() + options.wait_s
            while source.latest is None and time.monotonic() < deadline:
                source.poll(min(0.1, max(0.0, deadline - time.monotonic())))
            if source.latest is None:
                say(f"no scene from {source.name} within {options.wait_s:g} s")
        image = None
        frame = 0
        rendered_times: list[float] = []
        begin = time.monotonic()
        last_progress = begin
        scene: SceneState | None = None
        with FrameWriter(options.out_dir, options.video, options.fps, target.size) as writer:
            slot = 0  # frame slot on the output time axis (slot / fps seconds)
            last_frame_s = time.monotonic()
            while limit is None or frame < limit:
                if isinstance(source, FileSource):
                    playback_s = (start_s or 0.0) + slot * step_s * options.speed
                    scene = source.scene_at(playback_s)
                    if (
                        limit is None
                        and source.finished
                        and frame > 0
                        and (scene.server_time_s - source.start_time_s < playback_s - 0.5 * step_s)
                    ):
                        break
                    status = ViewerStatus(
                        source=source.name, fps=_rate(rendered_times), playback_time_s=playback_s
                    )
                    dt_s = step_s * options.speed
                else:
                    if live_seconds is not None and slot * step_s >= live_seconds:
                        break
                    due = begin + slot * step_s
                    while True:
                        source.poll(max(0.0, min(0.05, due - time.monotonic())))
                        if time.monotonic() >= due:
                            break
                    scene = source.latest
                    age = None if scene is None else max(0.0, time.time() - scene.server_time_s)
                    status = ViewerStatus(
                        source=source.name,
                        fps=_rate(rendered_times),
                        connected=source.connected,
                        scene_age_s=age,
                    )
                    now = time.monotonic()
                    dt_s, last_frame_s = now - last_frame_s, now
                following = (
                    options.follow is not None
                    and scene is not None
                    and options.follow in scene.avatars
                )
                camera = director.update(
                    scene_points(scene, options.follow), aspect, dt_s, follow=following
                )
                renderer.render(
                    target.framebuffer,
                    scene,
                    camera,
                    toggles=options.toggles,
                    status=status,
                    now_s=slot * step_s,
                )
                image = target.read()
                if tracker is not None and scene is not None:
                    tracker.drawn(scene.avatars, time.time())
                writer.write(image, slot)
                rendered_times.append(time.monotonic())
                frame += 1
                slot += 1
                now = time.monotonic()
                if isinstance(source, LiveSource):
                    # a live scene is sampled on the wall clock: slots whose time
                    # has passed while this frame was drawn are skipped (the
                    # video holds the frame), so the output keeps real time
                    slot = max(slot, int((now - begin) * options.fps))
                if now - last_progress >= 2.0:
                    last_progress = now
                    total = "" if limit is None else f"/{limit}"
                    say(f"frame {frame}{total} ({_rate(rendered_times) or 0.0:.0f} frames/s)")
        if options.snapshot is not None and image is not None:
            save_png(image, options.snapshot)
    finally:
        error = ctx.error
        if renderer is not None:
            renderer.release()
        if target is not None:
            target.release()
        ctx.release()
    written = [str(p) for p in (options.out_dir, options.video, options.snapshot) if p is not None]
    say(f"rendered {frame} frame(s) into {', '.join(written)}")
    if error != "GL_NO_ERROR":
        say(f"OpenGL reported {error}")
        return 1
    if isinstance(source, LiveSource) and source.latest is None:
        return 1
    return 0


def _rate(times: list[float], window: int = 30) -> float | None:
    """Frames per second over the last ``window`` frame times, or None."""
    if len(times) < 2:
        return None
    recent = times[-window:]
    span = recent[-1] - recent[0]
    return (len(recent) - 1) / span if span > 0 else None
