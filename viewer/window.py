"""The interactive viewer window (moderngl-window on pyglet).

Imported only for a window: headless rendering never loads it (nor pyglet).
The loop is ours: each iteration polls the source (a live server without
blocking; a file is played on the wall clock and loops), asks
``footfall.viewer.controls.ViewerControls`` for the camera and renders through the
same ``footfall.viewer.renderer.Renderer`` as headless mode into the window's
framebuffer. Mouse and keys are described in ``footfall.viewer.controls``.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import moderngl_window

from footfall.state import SceneState
from footfall.viewer.controls import KEYS, ViewerControls
from footfall.viewer.headless import OffscreenTarget, save_png
from footfall.viewer.overlays import OverlayToggles, ViewerStatus
from footfall.viewer.renderer import Renderer, RendererConfig
from footfall.viewer.sources import FileSource, LiveSource


@dataclass(frozen=True)
class WindowOptions:
    """How the window opens.

    Attributes:
        width: Window width, px.
        height: Window height, px.
        samples: Multisampling samples.
        follow: User to follow at start, or None.
        speed: File playback speed.
        start_s: Where file playback starts, s.
        seconds: Close the window after this long, s (None: when the user closes it).
        toggles: Overlays shown at start.
        snapshot_dir: Where ``S`` saves snapshots.
    """

    width: int = 1280
    height: int = 720
    samples: int = 4
    follow: str | None = None
    speed: float = 1.0
    start_s: float = 0.0
    seconds: float | None = None
    toggles: OverlayToggles = field(default_factory=OverlayToggles)
    snapshot_dir: Path = Path(".")


class ViewerWindow:
    """A window showing a source; ``run`` is its loop."""

    def __init__(
        self,
        source: LiveSource | FileSource,
        options: WindowOptions,
        config: RendererConfig | None = None,
    ):
        self.source = source
        self.options = options
        window_cls = moderngl_window.get_local_window_cls("pyglet")
        self.window: Any = window_cls(
            title=f"Footfall viewer - {source.name}",
            size=(options.width, options.height),
            resizable=True,
            gl_version=(3, 3),
            samples=options.samples,
            vsync=True,
        )
        moderngl_window.activate_context(window=self.window)
        self.ctx = self.window.ctx
        self.renderer = Renderer(self.ctx, config)
        self.controls = ViewerControls(
            toggles=options.toggles,
            body=self.renderer.config.body,
            follow=options.follow,
            playback_s=options.start_s,
        )
        self.frame_times: list[float] = []
        self._status = ViewerStatus(source=source.name)
        self._scene: SceneState | None = None
        keys = self.window.keys
        self._key_names = {getattr(keys, name): name for name in KEYS}
        self.window.key_event_func = self.on_key
        self.window.mouse_drag_event_func = self.on_drag
        self.window.mouse_scroll_event_func = self.on_scroll

    def on_key(self, key: Any, action: Any, modifiers: Any) -> None:
        """A key event: presses go to the controls."""
        if action == self.window.keys.ACTION_PRESS and key in self._key_names:
            users = list(self._scene.avatars) if self._scene is not None else []
            self.controls.key(self._key_names[key], users)

    def on_drag(self, x: int, y: int, dx: int, dy: int) -> None:
        """A mouse drag, with the held button."""
        states = self.window.mouse_states
        button = "left" if states.left else "right" if states.right else "middle"
        if states.left or states.right or states.middle:
            self.controls.drag(button, dx, dy, self.window.buffer_size[1])

    def on_scroll(self, x_offset: float, y_offset: float) -> None:
        """The mouse wheel."""
        self.controls.scroll(y_offset)

    def _snapshot(self) -> Path:
        """Render the current view once more offscreen and save it as PNG.

        (Reading the window's own framebuffer back is not reliable across
        platforms; an offscreen framebuffer of the same size is.)
        """
        width, height = self.window.buffer_size
        target = OffscreenTarget(self.ctx, max(16, width), max(16, height), self.options.samples)
        try:
            self.renderer.render(
                target.framebuffer,
                self._scene,
                self.controls.director.camera,
                toggles=self.controls.toggles,
                status=self._status,
                now_s=time.monotonic(),
                body=self.controls.body,
            )
            image = target.read()
        finally:
            target.release()
        path = self.options.snapshot_dir / time.strftime("footfall-viewer-%Y%m%d-%H%M%S.png")
        save_png(image, path)
        print(f"footfall viewer: saved {path}", flush=True)
        return path

    def frame(self, dt_s: float) -> None:
        """Poll the source, move the camera, draw one frame into the window."""
        now = time.monotonic()
        controls = self.controls
        scene: SceneState | None
        if isinstance(self.source, FileSource):
            if not controls.paused:
                controls.playback_s += dt_s * self.options.speed
            scene = self.source.scene_at(controls.playback_s)
            last_s = scene.server_time_s - self.source.start_time_s
            if self.source.finished and controls.playback_s > last_s + 1.0:  # loop the file
                controls.playback_s = 0.0
                scene = self.source.scene_at(0.0)
            status = ViewerStatus(
                source=self.source.name, fps=self._fps(now), playback_time_s=controls.playback_s
            )
        else:
            self.source.poll(0.0)
            scene = self.source.latest
            age = None if scene is None else max(0.0, time.time() - scene.server_time_s)
            status = ViewerStatus(
                source=self.source.name,
                fps=self._fps(now),
                connected=self.source.connected,
                scene_age_s=age,
            )
        self._scene, self._status = scene, status
        width, height = self.window.buffer_size
        camera = controls.camera_for(scene, width / max(height, 1), dt_s)
        self.renderer.render(
            self.window.fbo,
            scene,
            camera,
            toggles=controls.toggles,
            status=status,
            now_s=now,
            body=controls.body,
        )
        if controls.snapshot:
            controls.snapshot = False
            self._snapshot()

    def _fps(self, now: float) -> float | None:
        self.frame_times.append(now)
        del self.frame_times[:-60]
        span = self.frame_times[-1] - self.frame_times[0]
        return (len(self.frame_times) - 1) / span if span > 0 else None

    def run(self) -> int:
        """The loop, until the window closes, Esc/Q, or ``seconds`` pass."""
        start = last = time.monotonic()
        while not self.window.is_closing and not self.controls.quit:
            now = time.monotonic()
            self.frame(min(now - last, 0.25))
            last = now
            self.window.swap_buffers()
            if self.options.seconds is not None and now - start >= self.options.seconds:
                break
        error = self.ctx.error
        self.renderer.release()
        self.window.destroy()
        if error != "GL_NO_ERROR":
            print(f"footfall viewer: OpenGL reported {error}", flush=True)
            return 1
        return 0


def run_window(
    source: LiveSource | FileSource,
    options: WindowOptions,
    config: RendererConfig | None = None,
) -> int:
    """Open the window and run it until it is closed; returns the exit code."""
    if not math.isfinite(options.speed) or options.speed <= 0.0:
        raise ValueError(f"speed: expected > 0, got {options.speed}")
    return ViewerWindow(source, options, config).run()
