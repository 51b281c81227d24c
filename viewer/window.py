"""The interactive viewer window (moderngl-window on pyglet).

Imported only for a window: headless rendering never loads it (nor pyglet).
The loop is ours: each iteration polls the source (a live server is polled
without blocking; a file is played on the wall clock), updates the camera
and renders through the same ``viewer.renderer.Renderer`` as headless mode
into the window's framebuffer.

Mouse: left drag orbits, right (or middle) drag pans, the wheel zooms.
Keys: ``F`` follow the next avatar (then back to all), ``A`` frame all
avatars again, ``G`` grid, ``P`` support polygons, ``T`` footprints (steps),
``L`` planned landing points, ``Z`` ZMP, ``C`` CoM projections, ``N`` names,
``H`` HUD, ``S`` save a PNG snapshot, ``Space`` pause a file, ``Left`` /
``Right`` seek a file by 5 s, ``Esc`` or ``Q`` quit.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import moderngl_window

from client.state import SceneState
from viewer.camera import CameraDirector
from viewer.geometry import scene_points
from viewer.headless import OffscreenTarget, save_png
from viewer.overlays import OverlayToggles, ViewerStatus
from viewer.renderer import Renderer, RendererConfig
from viewer.sources import FileSource, LiveSource

ORBIT_RAD_PER_PX = 0.008
ZOOM_PER_WHEEL_STEP = 0.88
OVERLAY_KEYS = {
    "G": "grid",
    "P": "support_polygon",
    "T": "footprints",
    "L": "plan",
    "Z": "zmp",
    "C": "com",
    "N": "names",
    "H": "hud",
}
"""Key letter -> overlay it toggles."""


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
    """State and event handlers of the window (the loop is ``run``)."""

    def __init__(
        self, source: LiveSource | FileSource, options: WindowOptions, config: RendererConfig | None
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
        self.director = CameraDirector()
        self.toggles = options.toggles
        self.follow = options.follow
        self.auto_frame = True
        self.paused = False
        self.playback_s = options.start_s
        self.frame_times: list[float] = []
        self._status = ViewerStatus(source=source.name)
        keys = self.window.keys
        self._keys = keys
        self.window.key_event_func = self.on_key
        self.window.mouse_drag_event_func = self.on_drag
        self.window.mouse_scroll_event_func = self.on_scroll

    # ---------------------------------------------------------------- events

    def on_key(self, key: Any, action: Any, modifiers: Any) -> None:
        """Keyboard: overlays, follow, framing, pause, seek, snapshot, quit."""
        keys = self._keys
        if action != keys.ACTION_PRESS:
            return
        if key in (keys.ESCAPE, keys.Q):
            self.window.close()
        elif key == keys.F:
            self._follow_next()
        elif key == keys.A:
            self.follow = None
            self.auto_frame = True
        elif key == keys.SPACE:
            self.paused = not self.paused
        elif key == keys.LEFT:
            self.playback_s = max(0.0, self.playback_s - 5.0)
        elif key == keys.RIGHT:
            self.playback_s += 5.0
        elif key == keys.S:
            self._snapshot()
        else:
            for letter, overlay in OVERLAY_KEYS.items():
                if key == getattr(keys, letter):
                    self.toggles = self.toggles.toggled(overlay)

    def on_drag(self, x: int, y: int, dx: int, dy: int) -> None:
        """Left drag orbits; right or middle drag pans."""
        states = self.window.mouse_states
        camera = self.director.camera
        if states.left:
            camera = camera.orbit(-dx * ORBIT_RAD_PER_PX, dy * ORBIT_RAD_PER_PX)
        elif states.right or states.middle:
            camera = camera.pan(dx, dy, self.window.buffer_size[1])
            self.follow = None
        else:
            return
        self.director.camera = camera
        self.auto_frame = False

    def on_scroll(self, x_offset: float, y_offset: float) -> None:
        """The wheel zooms."""
        self.director.camera = self.director.camera.zoom(ZOOM_PER_WHEEL_STEP**y_offset)
        self.auto_frame = False

    def _follow_next(self) -> None:
        scene = self._scene()
        users = sorted(scene.avatars) if scene is not None else []
        if not users:
            self.follow = None
            return
        if self.follow not in users:
            self.follow = users[0]
        else:
            index = users.index(self.follow) + 1
            self.follow = users[index] if index < len(users) else None
        self.auto_frame = self.follow is None

    def _snapshot(self) -> None:
        """Render the current view once more into an offscreen target and save it.

        (Reading the window's own framebuffer back is not reliable across
        platforms; an offscreen framebuffer of the same size is.)
        """
        width, height = self.window.buffer_size
        target = OffscreenTarget(self.ctx, max(16, width), max(16, height), self.options.samples)
        try:
            self.renderer.render(
                target.framebuffer,
                self._scene(),
                self.director.camera,
                toggles=self.toggles,
                status=self._status,
                now_s=time.monotonic(),
            )
            image = target.read()
        finally:
            target.release()
        path = self.options.snapshot_dir / time.strftime("footfall-viewer-%Y%m%d-%H%M%S.png")
        save_png(image, path)
        print(f"footfall viewer: saved {path}", flush=True)

    # ---------------------------------------------------------------- frames

    def _scene(self) -> Any:
        if isinstance(self.source, FileSource):
            return self.source.scene_at(self.playback_s)
        return self.source.latest

    def frame(self, dt_s: float) -> None:
        """Poll, move the camera, draw one frame."""
        now = time.monotonic()
        scene: SceneState | None
        if isinstance(self.source, FileSource):
            if not self.paused:
                self.playback_s += dt_s * self.options.speed
            scene = self.source.scene_at(self.playback_s)
            if self.source.finished and not self.paused:
                last = scene.server_time_s - self.source.start_time_s
                if self.playback_s > last + 1.0:  # loop the file
                    self.playback_s = 0.0
                    scene = self.source.scene_at(0.0)
            status = ViewerStatus(
                source=self.source.name, fps=self._fps(now), playback_time_s=self.playback_s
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
        width, height = self.window.buffer_size
        aspect = width / max(height, 1)
        following = self.follow is not None and scene is not None and self.follow in scene.avatars
        if following or self.auto_frame:
            self.director.update(scene_points(scene, self.follow), aspect, dt_s, follow=following)
        self._status = status
        self.renderer.render(
            self.window.fbo,
            scene,
            self.director.camera,
            toggles=self.toggles,
            status=status,
            now_s=now,
        )

    def _fps(self, now: float) -> float | None:
        self.frame_times.append(now)
        del self.frame_times[:-60]
        span = self.frame_times[-1] - self.frame_times[0]
        return (len(self.frame_times) - 1) / span if span > 0 else None

    def run(self) -> int:
        """The loop, until the window closes (or ``seconds`` pass)."""
        start = last = time.monotonic()
        while not self.window.is_closing:
            now = time.monotonic()
            self.frame(min(now - last, 0.25))
            last = now
            self.window.swap_buffers()
            if self.options.seconds is not None and now - start >= self.options.seconds:
                self.window.close()
        error = self.ctx.error
        self.renderer.release()
        self.window.destroy()
        if error != "GL_NO_ERROR":
            print(f"footfall viewer: OpenGL reported {error}", flush=True)
            return 1
        return 0


def run_window(
    source: LiveSource | FileSource, options: WindowOptions, config: RendererConfig | None = None
) -> int:
    """Open the window and run it until it is closed; returns the exit code."""
    if not math.isfinite(options.speed) or options.speed <= 0.0:
        raise ValueError(f"speed: expected > 0, got {options.speed}")
    return ViewerWindow(source, options, config).run()
