"""Orbit camera math: view and projection matrices, projection to pixels, framing.

Pure numpy, no GL. Matrices are ``(4, 4)`` float64 in the usual column-vector
convention (``clip = projection @ view @ [x, y, z, 1]``); the renderer uploads
their transposes (OpenGL reads column-major).

Frames and units: world frame, z up, m and rad. Pixel coordinates have their
origin at the top-left corner of the image, x to the right and y down, which is
how an image read back from the framebuffer (flipped) is indexed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

MIN_DISTANCE_M = 0.3
MAX_DISTANCE_M = 500.0
MAX_ELEVATION_RAD = math.radians(89.0)
MIN_ELEVATION_RAD = math.radians(-10.0)


def look_at(eye: np.ndarray, target: np.ndarray, up: np.ndarray | None = None) -> np.ndarray:
    """View matrix of a camera at ``eye`` looking at ``target`` (right-handed, looks down -z).

    Args:
        eye: ``(3,)`` camera position, m.
        target: ``(3,)`` point looked at, m.
        up: ``(3,)`` world up direction; world z by default.

    Returns:
        ``(4, 4)`` world-to-camera matrix.
    """
    eye = np.asarray(eye, dtype=float)
    target = np.asarray(target, dtype=float)
    up = np.array([0.0, 0.0, 1.0]) if up is None else np.asarray(up, dtype=float)
    forward = target - eye
    norm = np.linalg.norm(forward)
    if not norm > 0.0:
        raise ValueError(f"eye: expected a point distinct from target, got {eye.tolist()}")
    forward /= norm
    right = np.cross(forward, up)
    if np.linalg.norm(right) < 1e-9:
        right = np.cross(forward, np.array([0.0, 1.0, 0.0]))
    right /= np.linalg.norm(right)
    true_up = np.cross(right, forward)
    view = np.eye(4)
    view[0, :3] = right
    view[1, :3] = true_up
    view[2, :3] = -forward
    view[:3, 3] = -view[:3, :3] @ eye
    return view


def perspective(fov_y_rad: float, aspect: float, near_m: float, far_m: float) -> np.ndarray:
    """OpenGL perspective projection matrix (depth mapped to [-1, 1]).

    Args:
        fov_y_rad: Vertical field of view, rad, in (0, pi).
        aspect: Width over height of the viewport, > 0.
        near_m: Near plane distance, m, > 0.
        far_m: Far plane distance, m, > near_m.
    """
    if not 0.0 < fov_y_rad < math.pi:
        raise ValueError(f"fov_y_rad: expected in (0, pi), got {fov_y_rad}")
    if not aspect > 0.0:
        raise ValueError(f"aspect: expected > 0, got {aspect}")
    if not 0.0 < near_m < far_m:
        raise ValueError(f"near_m, far_m: expected 0 < near_m < far_m, got {near_m}, {far_m}")
    f = 1.0 / math.tan(0.5 * fov_y_rad)
    projection = np.zeros((4, 4))
    projection[0, 0] = f / aspect
    projection[1, 1] = f
    projection[2, 2] = (far_m + near_m) / (near_m - far_m)
    projection[2, 3] = 2.0 * far_m * near_m / (near_m - far_m)
    projection[3, 2] = -1.0
    return projection


def project_to_pixels(
    view_projection: np.ndarray, points: np.ndarray, width: int, height: int
) -> tuple[np.ndarray, np.ndarray]:
    """Pixel coordinates of world points.

    Args:
        view_projection: ``(4, 4)`` projection @ view.
        points: ``(N, 3)`` world points, m.
        width: Image width, px.
        height: Image height, px.

    Returns:
        ``(N, 2)`` pixel coordinates (x right, y down, origin top-left; pixel
        centres at half-integers) and ``(N,)`` bool, True where the point is in
        front of the camera.
    """
    points = np.atleast_2d(np.asarray(points, dtype=float))
    homogeneous = np.concatenate((points, np.ones((len(points), 1))), axis=1)
    clip = homogeneous @ view_projection.T
    w = clip[:, 3]
    in_front = w > 1e-9
    safe_w = np.where(in_front, w, 1.0)
    ndc = clip[:, :2] / safe_w[:, None]
    pixels = np.empty((len(points), 2))
    pixels[:, 0] = (ndc[:, 0] + 1.0) * 0.5 * width
    pixels[:, 1] = (1.0 - ndc[:, 1]) * 0.5 * height
    return pixels, in_front


def projected_heights_px(
    view_projection: np.ndarray, points: np.ndarray, heights_m: np.ndarray, height: int
) -> np.ndarray:
    """How tall upright objects of ``heights_m`` at ``points`` look on screen, px.

    The perspective scale at each point's depth (the clip ``w``) times its
    height: ``0.5 * height * |row 1 of view_projection[:3, :3]| * heights_m / w``
    (the row's norm is the projection's y focal factor, the view being a
    rotation). Exact at the image centre, an estimate elsewhere.

    Args:
        view_projection: ``(4, 4)`` projection @ view.
        points: ``(N, 3)`` world points, m.
        heights_m: ``(N,)`` object heights, m.
        height: Image height, px.

    Returns:
        ``(N,)`` heights, px; 0 for points behind the camera.
    """
    points = np.atleast_2d(np.asarray(points, dtype=float))
    w = np.concatenate((points, np.ones((len(points), 1))), axis=1) @ view_projection[3]
    focal_px = 0.5 * height * float(np.linalg.norm(view_projection[1, :3]))
    in_front = w > 1e-9
    scale = focal_px / np.where(in_front, w, 1.0)
    return np.where(in_front, scale * np.asarray(heights_m, float), 0.0)


@dataclass(frozen=True)
class Camera:
    """An orbit camera around a target point.

    Attributes:
        target: ``(3,)`` point the camera orbits and looks at, m.
        distance_m: Distance from the target to the eye, m.
        azimuth_rad: Direction of the eye seen from the target, about world z
            from world x, rad.
        elevation_rad: Height angle of the eye above the target's horizontal
            plane, rad.
        fov_y_rad: Vertical field of view, rad.
        near_m: Near plane, m.
        far_m: Far plane, m.
    """

    target: tuple[float, float, float] = (0.0, 0.0, 0.9)
    distance_m: float = 6.0
    azimuth_rad: float = math.radians(-60.0)
    elevation_rad: float = math.radians(25.0)
    fov_y_rad: float = math.radians(45.0)
    near_m: float = 0.1
    far_m: float = 300.0

    def __post_init__(self) -> None:
        if len(self.target) != 3 or not all(math.isfinite(c) for c in self.target):
            raise ValueError(f"target: expected 3 finite numbers, got {self.target}")
        if not MIN_DISTANCE_M <= self.distance_m <= MAX_DISTANCE_M:
            raise ValueError(
                f"distance_m: expected in [{MIN_DISTANCE_M}, {MAX_DISTANCE_M}], "
                f"got {self.distance_m}"
            )
        if not MIN_ELEVATION_RAD <= self.elevation_rad <= MAX_ELEVATION_RAD:
            raise ValueError(
                f"elevation_rad: expected in [{MIN_ELEVATION_RAD:.4f}, {MAX_ELEVATION_RAD:.4f}], "
                f"got {self.elevation_rad}"
            )
        if not math.isfinite(self.azimuth_rad):
            raise ValueError(f"azimuth_rad: expected a finite number, got {self.azimuth_rad}")

    @property
    def eye(self) -> np.ndarray:
        """``(3,)`` eye position, m."""
        cos_elevation = math.cos(self.elevation_rad)
        direction = np.array(
            (
                cos_elevation * math.cos(self.azimuth_rad),
                cos_elevation * math.sin(self.azimuth_rad),
                math.sin(self.elevation_rad),
            )
        )
        return np.asarray(self.target) + self.distance_m * direction

    def view(self) -> np.ndarray:
        """``(4, 4)`` world-to-camera matrix."""
        return look_at(self.eye, np.asarray(self.target))

    def projection(self, aspect: float) -> np.ndarray:
        """``(4, 4)`` projection matrix for a viewport of the given width/height."""
        return perspective(self.fov_y_rad, aspect, self.near_m, self.far_m)

    def view_projection(self, aspect: float) -> np.ndarray:
        """``(4, 4)`` projection @ view."""
        return self.projection(aspect) @ self.view()

    def orbit(self, delta_azimuth_rad: float, delta_elevation_rad: float) -> Camera:
        """The camera turned about the target; elevation clamped to its range."""
        elevation = min(
            MAX_ELEVATION_RAD, max(MIN_ELEVATION_RAD, self.elevation_rad + delta_elevation_rad)
        )
        azimuth = math.remainder(self.azimuth_rad + delta_azimuth_rad, 2.0 * math.pi)
        return replace(self, azimuth_rad=azimuth, elevation_rad=elevation)

    def zoom(self, factor: float) -> Camera:
        """The camera with its distance multiplied by ``factor`` (> 0), clamped."""
        if not factor > 0.0:
            raise ValueError(f"factor: expected > 0, got {factor}")
        distance = min(MAX_DISTANCE_M, max(MIN_DISTANCE_M, self.distance_m * factor))
        return replace(self, distance_m=distance)

    def pan(self, dx_px: float, dy_px: float, viewport_height_px: int) -> Camera:
        """The camera and target moved so the scene follows a drag of (dx, dy) pixels.

        A drag to the right moves the scene right (the target left), a drag
        down moves the scene down; the scene point at the target moves by
        exactly the dragged number of pixels.
        """
        if viewport_height_px <= 0:
            raise ValueError(f"viewport_height_px: expected > 0, got {viewport_height_px}")
        metres_per_px = 2.0 * self.distance_m * math.tan(0.5 * self.fov_y_rad) / viewport_height_px
        view = self.view()
        right, up = view[0, :3], view[1, :3]
        shift = (-dx_px * right + dy_px * up) * metres_per_px
        return self.looking_at(np.asarray(self.target) + shift)

    def looking_at(self, target: np.ndarray) -> Camera:
        """The camera moved (same angles and distance) to orbit ``target``."""
        return replace(self, target=tuple(float(c) for c in np.asarray(target)[:3]))  # type: ignore[arg-type]

    def following(self, target: np.ndarray, dt_s: float, time_constant_s: float = 0.3) -> Camera:
        """The target moved toward ``target`` by first-order smoothing over ``dt_s``.

        Args:
            target: ``(3,)`` point to follow, m (e.g. an avatar's pelvis).
            dt_s: Time since the last frame, s (>= 0).
            time_constant_s: Smoothing time constant, s; 0 jumps at once.
        """
        if dt_s < 0.0:
            raise ValueError(f"dt_s: expected >= 0, got {dt_s}")
        target = np.asarray(target, dtype=float)[:3]
        if not np.isfinite(target).all():
            return self
        gain = 1.0 if time_constant_s <= 0.0 else 1.0 - math.exp(-dt_s / time_constant_s)
        current = np.asarray(self.target)
        return self.looking_at(current + gain * (target - current))


def framing(camera: Camera, points: np.ndarray, aspect: float, margin: float = 1.25) -> Camera:
    """The camera re-targeted and zoomed so that all ``points`` are in view.

    Keeps the camera's angles; centres on the bounding box of the points and
    sets the distance so that their bounding sphere fits the narrower field
    of view, times ``margin``.

    Args:
        camera: Camera whose angles and lens to keep.
        points: ``(N, 3)`` world points, m; non-finite rows are ignored.
        aspect: Viewport width over height.
        margin: Extra room around the sphere (>= 1).

    Returns:
        The framed camera (the input camera when there is no finite point).
    """
    if not aspect > 0.0:
        raise ValueError(f"aspect: expected > 0, got {aspect}")
    points = np.asarray(points, dtype=float).reshape(-1, 3)
    points = points[np.isfinite(points).all(axis=1)]
    if len(points) == 0:
        return camera
    low, high = points.min(axis=0), points.max(axis=0)
    centre = 0.5 * (low + high)
    radius = max(0.5 * float(np.linalg.norm(high - low)), 0.5)
    half_fov = 0.5 * camera.fov_y_rad
    half_fov_x = math.atan(math.tan(half_fov) * aspect)
    fit = radius * margin / math.sin(min(half_fov, half_fov_x))
    distance = min(MAX_DISTANCE_M, max(MIN_DISTANCE_M, fit))
    return replace(camera.looking_at(centre), distance_m=distance)


@dataclass
class CameraDirector:
    """Moves a camera smoothly to keep the scene (or one avatar) in view.

    Each ``update`` frames the given points (all avatars' segment origins, or
    those of the followed avatar) with ``framing`` and moves the current
    camera toward that framing by first-order smoothing, target and distance
    alike, so that avatars joining or leaving do not make the view jump. The
    first update with points jumps straight to the framing.

    A camera at rest stays put while the framing it would move to is within
    ``hold_fraction`` of it (target offset and distance change, relative to
    the distance): the renderer then reuses its floor picture, the costliest
    pass of a frame on a software renderer. Once it moves, it moves until it
    is within ``settle_fraction`` of the framing, and rests there.

    Attributes:
        camera: The current camera (its angles and lens are kept).
        time_constant_s: Smoothing time constant, s (0: no smoothing).
        follow_distance_m: Distance kept while following one avatar, m.
        hold_fraction: Dead zone of a camera at rest (0: always move).
        settle_fraction: How close a moving camera comes before it rests.
    """

    camera: Camera = Camera()
    time_constant_s: float = 0.6
    follow_distance_m: float = 4.0
    hold_fraction: float = 0.12
    settle_fraction: float = 0.01
    _framed: bool = False
    _moving: bool = False

    def update(
        self, points: np.ndarray | None, aspect: float, dt_s: float, follow: bool = False
    ) -> Camera:
        """The camera for the next frame.

        Args:
            points: ``(N, 3)`` world points to keep in view, m, or None (keep the camera).
            aspect: Viewport width over height.
            dt_s: Time since the previous update, s (>= 0).
            follow: Keep ``follow_distance_m`` and centre on the points'
                centroid instead of fitting them all.
        """
        if dt_s < 0.0:
            raise ValueError(f"dt_s: expected >= 0, got {dt_s}")
        if points is None or len(points) == 0:
            return self.camera
        if follow:
            finite = np.asarray(points, float).reshape(-1, 3)
            finite = finite[np.isfinite(finite).all(axis=1)]
            if len(finite) == 0:
                return self.camera
            goal = replace(
                self.camera.looking_at(finite.mean(axis=0)), distance_m=self.follow_distance_m
            )
        else:
            goal = framing(self.camera, points, aspect)
        if not self._framed or self.time_constant_s <= 0.0:
            self.camera = goal
            self._framed = True
            return self.camera
        gap = self._gap(goal)
        if not self._moving and gap <= self.hold_fraction:
            return self.camera  # at rest within the dead zone
        if gap <= self.settle_fraction:
            self._moving = False
            return self.camera
        self._moving = True
        gain = 1.0 - math.exp(-dt_s / self.time_constant_s)
        distance = self.camera.distance_m + gain * (goal.distance_m - self.camera.distance_m)
        self.camera = replace(
            self.camera.following(np.asarray(goal.target), dt_s, self.time_constant_s),
            distance_m=distance,
        )
        return self.camera

    def _gap(self, goal: Camera) -> float:
        """How far ``goal`` is from the current camera, relative to its distance."""
        distance = self.camera.distance_m
        offset = float(np.linalg.norm(np.subtract(goal.target, self.camera.target)))
        return max(offset / distance, abs(goal.distance_m / distance - 1.0))
