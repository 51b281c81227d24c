"""What the viewer window's mouse and keys do, as plain state (no window, no GL).

``footfall.viewer.window`` translates pyglet events into calls here: ``key`` with a
key name, ``drag`` with the held button, ``scroll`` with wheel steps; each
frame it asks ``camera_for`` for the camera. Keeping this apart from the
window lets it be tested without a display.

Mouse: left drag orbits, right (or middle) drag pans, the wheel zooms.
Keys: ``F`` follow the next avatar (after the last: all again), ``A`` frame
all avatars again, ``G`` grid, ``P`` support polygons, ``T`` footprints,
``L`` planned landing points, ``Z`` ZMP, ``C`` CoM projections, ``N`` names,
``H`` HUD, ``B`` the body (humanoid mesh or debug boxes), ``S`` snapshot,
``SPACE`` pause a file, ``LEFT`` / ``RIGHT`` seek a file by ``SEEK_S``,
``ESCAPE`` or ``Q`` quit.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

from footfall.state import SceneState
from footfall.viewer.body_parts import BODIES
from footfall.viewer.camera import Camera, CameraDirector
from footfall.viewer.geometry import scene_points
from footfall.viewer.overlays import OverlayToggles

ORBIT_RAD_PER_PX = 0.008
"""Camera turn per dragged pixel, rad."""
ZOOM_PER_WHEEL_STEP = 0.88
"""Distance factor per wheel step toward the scene."""
SEEK_S = 5.0
"""File seek per arrow key, s."""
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
"""Key -> overlay it toggles."""
BODY_KEY = "B"
"""Key that switches the body between the mesh and the boxes."""
KEYS = (*OVERLAY_KEYS, BODY_KEY, "F", "A", "S", "SPACE", "LEFT", "RIGHT", "ESCAPE", "Q")
"""Every key name ``ViewerControls.key`` understands."""


@dataclass
class ViewerControls:
    """The user's view of the scene: camera, overlays, following, playback.

    Attributes:
        director: Camera and its smooth framing.
        toggles: Overlays shown.
        body: How avatars are drawn, one of ``footfall.viewer.body_parts.BODIES``.
        follow: User followed by the camera, or None for all avatars.
        auto_frame: Whether the camera keeps every avatar framed (until the
            user orbits, pans or zooms).
        paused: File playback paused.
        playback_s: Time into a file, s.
        quit: The user asked to close the window.
        snapshot: The user asked for a snapshot (the window clears it).
    """

    director: CameraDirector = field(default_factory=CameraDirector)
    toggles: OverlayToggles = field(default_factory=OverlayToggles)
    body: str = "mesh"
    follow: str | None = None
    auto_frame: bool = True
    paused: bool = False
    playback_s: float = 0.0
    quit: bool = False
    snapshot: bool = False

    def key(self, name: str, users: Sequence[str] = ()) -> None:
        """React to a key press.

        Args:
            name: One of ``KEYS`` (others are ignored).
            users: Users of the scene shown, for ``F``.
        """
        if name in OVERLAY_KEYS:
            self.toggles = self.toggles.toggled(OVERLAY_KEYS[name])
        elif name == BODY_KEY:
            self.body = BODIES[(BODIES.index(self.body) + 1) % len(BODIES)]
        elif name in ("ESCAPE", "Q"):
            self.quit = True
        elif name == "F":
            self._follow_next(sorted(users))
        elif name == "A":
            self.follow = None
            self.auto_frame = True
        elif name == "S":
            self.snapshot = True
        elif name == "SPACE":
            self.paused = not self.paused
        elif name == "LEFT":
            self.playback_s = max(0.0, self.playback_s - SEEK_S)
        elif name == "RIGHT":
            self.playback_s += SEEK_S

    def _follow_next(self, users: list[str]) -> None:
        if not users:
            self.follow = None
        elif self.follow not in users:
            self.follow = users[0]
        else:
            index = users.index(self.follow) + 1
            self.follow = users[index] if index < len(users) else None
        self.auto_frame = self.follow is None

    def drag(self, button: str, dx_px: float, dy_px: float, viewport_height_px: int) -> None:
        """A mouse drag of (dx, dy) pixels (y down) with ``button`` held.

        ``"left"`` orbits (right drag turns the scene to the right, up drag
        looks from higher up); ``"right"`` or ``"middle"`` pans and stops
        following. Either stops the automatic framing.
        """
        camera = self.director.camera
        if button == "left":
            camera = camera.orbit(-dx_px * ORBIT_RAD_PER_PX, dy_px * ORBIT_RAD_PER_PX)
        elif button in ("right", "middle"):
            camera = camera.pan(dx_px, dy_px, viewport_height_px)
            self.follow = None
        else:
            return
        self.director.camera = camera
        self.auto_frame = False

    def scroll(self, steps: float) -> None:
        """Wheel ``steps`` (positive: toward the scene) zoom the camera."""
        self.director.camera = self.director.camera.zoom(ZOOM_PER_WHEEL_STEP**steps)
        self.auto_frame = False

    def camera_for(self, scene: SceneState | None, aspect: float, dt_s: float) -> Camera:
        """The camera of the next frame: following, framing all, or as the user left it."""
        following = self.follow is not None and scene is not None and self.follow in scene.avatars
        if following or self.auto_frame:
            points = scene_points(scene, self.follow if following else None)
            return self.director.update(points, aspect, dt_s, follow=following)
        return self.director.camera
