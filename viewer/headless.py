"""Offscreen rendering: an EGL context, PNG frames, an MP4 video, a snapshot.

No window and no display are needed: ``standalone_context`` opens a headless
OpenGL 3.3 context through EGL (Mesa llvmpipe on a machine without a GPU).
``OffscreenTarget`` is a colour + depth framebuffer (optionally multisampled
and resolved) whose pixels read back as an ``(H, W, 3)`` uint8 image with
row 0 at the top. ``FrameWriter`` writes such images as numbered PNG files or
encodes them into an H.264 MP4 with PyAV.
"""

from __future__ import annotations

from fractions import Fraction
from pathlib import Path
from types import TracebackType

import moderngl
import numpy as np
from PIL import Image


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
        """Free the framebuffers."""
        for resource in (self.resolved, self._colour, self._depth):
            resource.release()
        if self.samples:
            self.framebuffer.release()
            self._ms_colour.release()
            self._ms_depth.release()


def save_png(image: np.ndarray, path: Path) -> None:
    """Write an ``(H, W, 3)`` uint8 image as PNG (parent folders created)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(np.ascontiguousarray(image)).save(path)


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
        if fps <= 0.0:
            raise ValueError(f"fps: expected > 0, got {fps}")
        self.out_dir = out_dir
        self.video = video
        self.frames = 0
        self._container = None
        self._stream = None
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
            self._stream = stream

    def write(self, image: np.ndarray) -> None:
        """Add one ``(H, W, 3)`` uint8 frame."""
        if self.out_dir is not None:
            save_png(image, self.out_dir / f"frame_{self.frames:05d}.png")
        if self._stream is not None:
            import av

            frame = av.VideoFrame.from_ndarray(np.ascontiguousarray(image), format="rgb24")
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
