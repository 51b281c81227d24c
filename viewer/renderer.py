"""The moderngl renderer: avatars, floor, ground overlays, labels and HUD.

Built once per GL context; every frame only updates buffers in place and
issues a handful of draws:

1. the floor, one quad with a grid computed in the fragment shader;
2. the bodies: by default the humanoid mesh body, one instance per avatar in
   one instanced draw per level of detail (and set of parts, when skeletons
   differ in their segments: ``footfall.viewer.body_pass``); or the debug
   view, every segment in ONE instanced draw of a shared mesh (a low-poly
   capsule or a box stretched between the segment's end points);
3. every ground marking of every avatar in one triangle batch (alpha blended);
4. every label and HUD line in one instanced draw of textured quads, the
   strings cached in a ``footfall.viewer.text.TextAtlas``.

The renderer draws into whatever framebuffer it is given (an offscreen one in
``footfall.viewer.headless``, the window's screen in ``footfall.viewer.window``); it never
creates a context itself.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, field, replace
from typing import cast

import moderngl
import numpy as np

from footfall.state import SceneState
from footfall.viewer.body_mesh import DETAIL_LEVELS, DetailLevel, detail_levels
from footfall.viewer.body_parts import BODIES, BodyCache, body_instances
from footfall.viewer.body_pass import FRAGMENT_SHADER, BodyPass
from footfall.viewer.camera import Camera, project_to_pixels, projected_heights_px
from footfall.viewer.geometry import (
    INSTANCE_FLOATS,
    SegmentInstances,
    SkeletonCache,
    box_mesh,
    capsule_mesh,
    segment_instances,
    user_colours,
)
from footfall.viewer.overlays import (
    GROUND_FLOATS,
    FootprintHistory,
    OverlayToggles,
    ViewerStatus,
    ground_triangles,
    hud_lines,
    label_anchors,
)
from footfall.viewer.stream_buffer import StreamBuffer
from footfall.viewer.text import TextAtlas

MESHES = ("capsule", "box")
"""Segment shapes of the debug view."""
TEXT_FLOATS = 12
"""Floats per text quad: rect x, y, w, h (px), uv (4), RGBA (4)."""

_BODY_VERTEX = """
#version 330
in vec3 in_local;
in float in_t;
in vec3 in_normal;
in vec3 i_start;
in vec3 i_end;
in float i_radius;
in vec3 i_colour;
in vec3 i_side;
uniform mat4 view_projection;
out vec3 v_normal;
out vec3 v_colour;
out vec3 v_world;
void main() {
    vec3 axis = i_end - i_start;
    float len = length(axis);
    vec3 w = len > 1e-6 ? axis / len : vec3(0.0, 0.0, 1.0);
    vec3 u = i_side - dot(i_side, w) * w;  // the segment's side axis, made perpendicular
    if (dot(u, u) < 1e-6) {
        vec3 helper = abs(w.z) < 0.9 ? vec3(0.0, 0.0, 1.0) : vec3(1.0, 0.0, 0.0);
        u = cross(helper, w);
    }
    u = normalize(u);
    vec3 v = cross(w, u);
    vec3 centre = mix(i_start, i_end, in_t);
    vec3 world = centre + i_radius * (in_local.x * u + in_local.y * v + in_local.z * w);
    v_normal = in_normal.x * u + in_normal.y * v + in_normal.z * w;
    v_colour = i_colour;
    v_world = world;
    gl_Position = view_projection * vec4(world, 1.0);
}
"""

_FLOOR_VERTEX = """
#version 330
in vec2 in_position;
uniform mat4 view_projection;
uniform vec3 floor_origin;
uniform float floor_half_size;
out vec3 v_world;
void main() {
    vec3 world = floor_origin + vec3(in_position * floor_half_size, 0.0);
    v_world = world;
    gl_Position = view_projection * vec4(world, 1.0);
}
"""

_FLOOR_FRAGMENT = """
#version 330
in vec3 v_world;
uniform vec3 eye;
uniform vec3 background;
uniform bool show_grid;
out vec4 f_colour;
float grid_line(vec2 p) {
    vec2 width = fwidth(p);
    vec2 distance_px = abs(fract(p - 0.5) - 0.5) / max(width, vec2(1e-6));
    return 1.0 - min(min(distance_px.x, distance_px.y), 1.0);
}
void main() {
    float dist = length(v_world.xy - eye.xy);
    vec3 colour = vec3(0.74, 0.76, 0.79);
    if (show_grid) {
        float fade = exp(-0.04 * dist);
        colour = mix(colour, vec3(0.56, 0.59, 0.64), 0.7 * fade * grid_line(v_world.xy));
        colour = mix(colour, vec3(0.40, 0.43, 0.49), 0.9 * fade * grid_line(v_world.xy / 5.0));
    }
    float haze = 1.0 - exp(-0.012 * dist);
    f_colour = vec4(mix(colour, background, haze), 1.0);
}
"""

_GROUND_VERTEX = """
#version 330
in vec3 in_position;
in vec4 in_colour;
uniform mat4 view_projection;
out vec4 v_colour;
void main() {
    v_colour = in_colour;
    gl_Position = view_projection * vec4(in_position, 1.0);
}
"""

_GROUND_FRAGMENT = """
#version 330
in vec4 v_colour;
out vec4 f_colour;
void main() {
    f_colour = v_colour;
}
"""

_TEXT_VERTEX = """
#version 330
in vec2 in_corner;
in vec4 i_rect;
in vec4 i_uv;
in vec4 i_colour;
uniform vec2 viewport;
out vec2 v_uv;
out vec4 v_colour;
void main() {
    vec2 pixel = i_rect.xy + in_corner * i_rect.zw;
    v_uv = mix(i_uv.xy, i_uv.zw, in_corner);
    v_colour = i_colour;
    vec2 ndc = vec2(2.0 * pixel.x / viewport.x - 1.0, 1.0 - 2.0 * pixel.y / viewport.y);
    gl_Position = vec4(ndc, 0.0, 1.0);
}
"""

_TEXT_FRAGMENT = """
#version 330
in vec2 v_uv;
in vec4 v_colour;
uniform sampler2D atlas;
out vec4 f_colour;
void main() {
    vec2 coverage = texture(atlas, v_uv).rg;  // glyphs, drop shadow
    float alpha = max(coverage.r, 0.85 * coverage.g);
    vec3 rgb = v_colour.rgb * (coverage.r / max(alpha, 1e-3));
    f_colour = vec4(rgb, v_colour.a * alpha);
}
"""


@dataclass(frozen=True)
class RendererConfig:
    """How the renderer draws.

    Attributes:
        body: How avatars are drawn, one of ``BODIES`` (``render`` can override it).
        mesh: Segment shape of the ``boxes`` view, one of ``MESHES``.
        capsule_sides: Vertices around a capsule.
        capsule_rings: Latitude rings per capsule cap.
        body_levels: Detail levels of the mesh body: each avatar is drawn with
            the finest level whose ``min_height_px`` its projected height
            reaches (sorted, the first at 0 px).
        background: Clear colour (sky), RGB in [0, 1].
        floor_z_m: Height of the floor, m.
        floor_half_size_m: Half the side of the floor square, m.
        font_size_px: Label and HUD font size, px.
        hud_refresh_s: The HUD text changes at most this often, s (its
            strings are rasterized again only when they change).
        light_direction: Direction toward the key light, world frame.
        crowd_avatars: From this many avatars in a scene on, the overlays
            thin out (level of detail): no footprints, planned landings or
            CoM marks, and names over the ``crowd_labels`` avatars nearest
            the camera only. The bodies, support polygons and ZMPs stay.
        crowd_labels: Names shown in a crowd.
    """

    body: str = "mesh"
    mesh: str = "capsule"
    capsule_sides: int = 6
    capsule_rings: int = 1
    body_levels: tuple[DetailLevel, ...] = DETAIL_LEVELS
    background: tuple[float, float, float] = (0.86, 0.89, 0.93)
    floor_z_m: float = 0.0
    floor_half_size_m: float = 60.0
    font_size_px: int = 15
    hud_refresh_s: float = 0.5
    light_direction: tuple[float, float, float] = (0.35, -0.45, 0.82)
    crowd_avatars: int = 32
    crowd_labels: int = 16

    def __post_init__(self) -> None:
        if self.crowd_avatars < 1 or self.crowd_labels < 0:
            raise ValueError(
                f"crowd_avatars, crowd_labels: expected >= 1 and >= 0, got "
                f"{self.crowd_avatars}, {self.crowd_labels}"
            )
        if self.mesh not in MESHES:
            raise ValueError(f"mesh: expected one of {', '.join(MESHES)}, got {self.mesh!r}")
        if self.body not in BODIES:
            raise ValueError(f"body: expected one of {', '.join(BODIES)}, got {self.body!r}")
        thresholds = [level.min_height_px for level in self.body_levels]
        if not thresholds or thresholds[0] != 0.0 or thresholds != sorted(set(thresholds)):
            raise ValueError(
                f"body_levels: expected min_height_px increasing from 0, got {thresholds}"
            )
        if self.floor_half_size_m <= 0.0:
            raise ValueError(f"floor_half_size_m: expected > 0, got {self.floor_half_size_m}")
        if self.hud_refresh_s < 0.0:
            raise ValueError(f"hud_refresh_s: expected >= 0, got {self.hud_refresh_s}")


@dataclass(frozen=True)
class FrameReport:
    """What one ``Renderer.render`` call drew.

    Attributes:
        segments: Segments of the avatars drawn.
        avatars: Avatars drawn.
        skipped: Users not drawn (state and skeleton disagree).
        ground_vertices: Ground overlay vertices drawn.
        text_quads: Text and HUD quads drawn.
        zmp_inside: Whether each avatar's ZMP is in its support polygon, by user.
        colours: RGB of each user.
        body: How the avatars were drawn (one of ``BODIES``).
        parts: Mesh body parts drawn (0 in the ``boxes`` view).
    """

    segments: int
    avatars: int
    skipped: tuple[str, ...]
    ground_vertices: int
    text_quads: int
    zmp_inside: dict[str, bool] = field(default_factory=dict)
    colours: dict[str, tuple[float, float, float]] = field(default_factory=dict)
    body: str = "mesh"
    parts: int = 0


MAX_SEPARATED_LABELS = 16
"""Up to this many labels are moved apart; a larger crowd is drawn as it stands
(moving them costs a loop per label, and a crowd's labels overlap anyway)."""


def separate_labels(rects: np.ndarray, max_moves: int = 6) -> np.ndarray:
    """Label rectangles moved up, one line at a time, until they overlap no lower label.

    Args:
        rects: ``(L, 4)`` rectangles ``x, y, width, height`` in pixels (y down).
        max_moves: Most lines a label is moved up.

    Returns:
        The rectangles; labels lower on screen keep their place, a label that
        would cover one of them goes up (at most ``max_moves`` lines). More
        than ``MAX_SEPARATED_LABELS`` labels are returned unchanged.
    """
    if len(rects) < 2 or len(rects) > MAX_SEPARATED_LABELS:
        return rects
    x, y, w, h = rects.T
    overlap = (
        (x[:, None] < (x + w)[None])
        & (x[None] < (x + w)[:, None])
        & (y[:, None] < (y + h)[None])
        & (y[None] < (y + h)[:, None])
    )
    np.fill_diagonal(overlap, False)
    if not overlap.any():  # the usual case: nothing to move
        return rects
    order = np.argsort(-(rects[:, 1] + rects[:, 3]))  # lowest label first
    placed = np.zeros((0, 4))
    out = rects.copy()
    for index in order:
        rect = out[index].copy()
        for _ in range(max_moves):
            overlap = (
                (rect[0] < placed[:, 0] + placed[:, 2])
                & (placed[:, 0] < rect[0] + rect[2])
                & (rect[1] < placed[:, 1] + placed[:, 3])
                & (placed[:, 1] < rect[1] + rect[3])
            )
            if not overlap.any():
                break
            rect[1] = placed[overlap, 1].min() - rect[3]
        out[index] = rect
        placed = np.vstack((placed, rect))
    return out


def _uniform(program: moderngl.Program, name: str) -> moderngl.Uniform:
    return cast(moderngl.Uniform, program[name])


class Renderer:
    """Draws scenes with a camera into a framebuffer of a moderngl context.

    Args:
        ctx: The context (standalone EGL for headless, the window's otherwise).
        config: Drawing options.
    """

    def __init__(self, ctx: moderngl.Context, config: RendererConfig | None = None):
        self.ctx = ctx
        self.config = config or RendererConfig()
        self.history = FootprintHistory()
        self.atlas = TextAtlas(font_size_px=self.config.font_size_px)
        mesh = (
            capsule_mesh(self.config.capsule_sides, self.config.capsule_rings)
            if self.config.mesh == "capsule"
            else box_mesh()
        )
        self.mesh_triangles = len(mesh.indices)
        self._body_program = ctx.program(
            vertex_shader=_BODY_VERTEX, fragment_shader=FRAGMENT_SHADER
        )
        self._floor_program = ctx.program(
            vertex_shader=_FLOOR_VERTEX, fragment_shader=_FLOOR_FRAGMENT
        )
        self._ground_program = ctx.program(
            vertex_shader=_GROUND_VERTEX, fragment_shader=_GROUND_FRAGMENT
        )
        self._text_program = ctx.program(vertex_shader=_TEXT_VERTEX, fragment_shader=_TEXT_FRAGMENT)
        self._body_pass = BodyPass(ctx, self.config.light_direction, self.config.body_levels)
        self._body_cache = BodyCache()
        light = np.asarray(self.config.light_direction, float)
        _uniform(self._body_program, "light_direction").value = tuple(light / np.linalg.norm(light))
        self._mesh_vertices = ctx.buffer(mesh.vertices.astype(np.float32).tobytes())
        self._mesh_indices = ctx.buffer(mesh.indices.astype(np.int32).tobytes())
        self._instances = StreamBuffer(ctx, 64 * 20 * INSTANCE_FLOATS * 4)
        self._body_vao = ctx.vertex_array(
            self._body_program,
            [
                (self._mesh_vertices, "3f 1f 3f", "in_local", "in_t", "in_normal"),
                (
                    self._instances.buffer,
                    "3f 3f 1f 3f 3f/i",
                    "i_start",
                    "i_end",
                    "i_radius",
                    "i_colour",
                    "i_side",
                ),
            ],
            index_buffer=self._mesh_indices,
            index_element_size=4,
        )
        square = np.array([[-1, -1], [1, -1], [1, 1], [-1, -1], [1, 1], [-1, 1]], np.float32)
        self._floor_vao = ctx.vertex_array(
            self._floor_program, [(ctx.buffer(square.tobytes()), "2f", "in_position")]
        )
        self._ground = StreamBuffer(ctx, 64 * 600 * GROUND_FLOATS * 4)
        self._ground_vao = ctx.vertex_array(
            self._ground_program, [(self._ground.buffer, "3f 4f", "in_position", "in_colour")]
        )
        corners = np.array([[0, 0], [1, 0], [0, 1], [1, 1]], np.float32)
        self._text = StreamBuffer(ctx, 256 * TEXT_FLOATS * 4)
        self._text_vao = ctx.vertex_array(
            self._text_program,
            [
                (ctx.buffer(corners.tobytes()), "2f", "in_corner"),
                (self._text.buffer, "4f 4f 4f/i", "i_rect", "i_uv", "i_colour"),
            ],
        )
        self._atlas_texture = ctx.texture(
            (self.atlas.width_px, self.atlas.height_px), 2, dtype="f1"
        )
        self._atlas_texture.filter = (moderngl.NEAREST, moderngl.NEAREST)
        self._background: moderngl.Framebuffer | None = None
        self._background_colour: moderngl.Renderbuffer | None = None
        self._background_key: tuple[object, ...] = ()
        self._last_scene: SceneState | None = None
        self._skeleton_cache: SkeletonCache = {}
        self._colour_key: tuple[object, ...] = ()
        self._colours: dict[str, tuple[float, float, float]] = {}
        self._hud_time_s = -math.inf
        self._hud_key: tuple[object, ...] = ()
        self._hud: list[tuple[str, tuple[float, float, float]]] = []

    # ------------------------------------------------------------------ state

    def colours(self, scene: SceneState) -> dict[str, tuple[float, float, float]]:
        """The colour of each user (cached while users and skeleton colours stay)."""
        key = tuple(
            (user, scene.skeletons[user].colour if user in scene.skeletons else None)
            for user in sorted(scene.avatars)
        )
        if key != self._colour_key:
            self._colour_key = key
            self._colours = user_colours(scene)
        return self._colours

    def observe(self, scene: SceneState | None) -> None:
        """Take note of a scene without drawing it (its steps join the footprints).

        ``render`` calls this itself; call it for scenes that are skipped.
        """
        if scene is None or scene is self._last_scene:
            return
        self._last_scene = scene
        self.history.update(scene)

    # ------------------------------------------------------------------ draws

    def render(
        self,
        framebuffer: moderngl.Framebuffer,
        scene: SceneState | None,
        camera: Camera,
        *,
        toggles: OverlayToggles | None = None,
        status: ViewerStatus | None = None,
        now_s: float = 0.0,
        body: str | None = None,
    ) -> FrameReport:
        """Clear ``framebuffer`` and draw one frame of ``scene`` seen by ``camera``.

        Args:
            framebuffer: Target; its full size is the viewport.
            scene: The scene, or None (nothing received yet: floor and HUD only).
            camera: The camera.
            toggles: Overlays to draw (all by default).
            status: What the HUD says about the viewer; None for no HUD text.
            now_s: Clock for the HUD refresh, s (any monotonic time base).
            body: How to draw the avatars, one of ``BODIES``; None for the config's.

        Returns:
            What was drawn.
        """
        body = self.config.body if body is None else body
        if body not in BODIES:
            raise ValueError(f"body: expected one of {', '.join(BODIES)}, got {body!r}")
        toggles = toggles or OverlayToggles()
        crowd = scene is not None and len(scene.avatars) >= self.config.crowd_avatars
        if crowd:
            toggles = replace(toggles, footprints=False, plan=False, com=False)
        ctx = self.ctx
        width, height = framebuffer.size
        framebuffer.use()
        ctx.viewport = (0, 0, width, height)
        view_projection = camera.view_projection(width / height)
        vp_bytes = view_projection.T.astype(np.float32).tobytes()
        self.observe(scene)
        colours = self.colours(scene) if scene is not None else {}
        self._draw_background(framebuffer, camera, vp_bytes, toggles.grid)
        ctx.enable(moderngl.DEPTH_TEST | moderngl.CULL_FACE)
        ctx.disable(moderngl.BLEND)

        instances = (
            segment_instances(scene, colours, self._skeleton_cache)
            if scene is not None
            else SegmentInstances(np.zeros((0, INSTANCE_FLOATS), np.float32), (), (), ())
        )
        parts = 0
        anchors = label_anchors(instances)
        if len(instances.data) and body == "mesh" and scene is not None:
            heights_m = [scene.skeletons[user].height_m for user in instances.users]
            heights_px = projected_heights_px(
                view_projection, anchors, np.asarray(heights_m), height
            )
            levels = self.config.body_levels
            rows = body_instances(
                scene, instances, colours, self._body_cache,
                detail_levels(heights_px, levels), self._skeleton_cache,
            )  # fmt: skip
            self._body_pass.draw(rows, vp_bytes, camera.eye)
            parts = rows.parts
        elif len(instances.data):
            self._instances.upload(instances.data)
            _uniform(self._body_program, "view_projection").write(vp_bytes)
            _uniform(self._body_program, "eye").value = tuple(float(v) for v in camera.eye)
            self._body_vao.render(moderngl.TRIANGLES, instances=len(instances.data))

        ground_vertices = 0
        zmp_inside: dict[str, bool] = {}
        if scene is not None and scene.avatars:
            batch = ground_triangles(scene, colours, self.history, toggles)
            zmp_inside = batch.zmp_inside
            ground_vertices = len(batch.vertices)
            if ground_vertices:
                self._ground.upload(batch.vertices)
                ctx.disable(moderngl.CULL_FACE)
                ctx.enable(moderngl.BLEND)
                ctx.blend_func = moderngl.SRC_ALPHA, moderngl.ONE_MINUS_SRC_ALPHA
                framebuffer.depth_mask = False
                framebuffer.use()
                _uniform(self._ground_program, "view_projection").write(vp_bytes)
                self._ground_vao.render(moderngl.TRIANGLES, vertices=ground_vertices)
                framebuffer.depth_mask = True
                framebuffer.use()

        quads = self._text_quads(
            scene,
            instances,
            anchors,
            colours,
            view_projection,
            width,
            height,
            toggles,
            status,
            now_s,
            self.config.crowd_labels if crowd else None,
        )
        if len(quads):
            self._upload_atlas()
            self._text.upload(quads)
            ctx.disable(moderngl.DEPTH_TEST | moderngl.CULL_FACE)
            ctx.enable(moderngl.BLEND)
            ctx.blend_func = moderngl.SRC_ALPHA, moderngl.ONE_MINUS_SRC_ALPHA
            self._atlas_texture.use(0)
            _uniform(self._text_program, "atlas").value = 0
            _uniform(self._text_program, "viewport").value = (float(width), float(height))
            self._text_vao.render(moderngl.TRIANGLE_STRIP, vertices=4, instances=len(quads))
        ctx.disable(moderngl.BLEND)
        ctx.enable(moderngl.DEPTH_TEST)
        return FrameReport(
            segments=len(instances.data),
            avatars=len(instances.users),
            skipped=instances.skipped,
            ground_vertices=ground_vertices,
            text_quads=len(quads),
            zmp_inside=zmp_inside,
            colours=dict(colours),
            body=body,
            parts=parts,
        )

    def _draw_background(
        self, framebuffer: moderngl.Framebuffer, camera: Camera, vp_bytes: bytes, grid: bool
    ) -> None:
        """Sky and floor: drawn once per camera and size, then copied frame after frame.

        The floor shader touches most pixels of the frame; while the camera
        stands still its picture is the same, so it is kept in a framebuffer
        of the target's size and sample count and blitted. The depth buffer is
        then cleared: avatars and overlays are drawn over the floor.
        """
        ctx = self.ctx
        key = (camera, framebuffer.size, framebuffer.samples, grid)
        if self._background is None or self._background_key[1:3] != key[1:3]:
            self._release_background()
            size, samples = framebuffer.size, framebuffer.samples
            self._background_colour = ctx.renderbuffer(size, 4, samples=samples)
            self._background = ctx.framebuffer(self._background_colour)
            self._background_key = ()
        if self._background_key != key:
            self._background_key = key
            self._background.use()
            self._background.clear(*self.config.background, 1.0)
            ctx.disable(moderngl.DEPTH_TEST | moderngl.CULL_FACE | moderngl.BLEND)
            program = self._floor_program
            _uniform(program, "view_projection").write(vp_bytes)
            _uniform(program, "eye").value = tuple(camera.eye)
            _uniform(program, "background").value = self.config.background
            _uniform(program, "show_grid").value = grid
            _uniform(program, "floor_half_size").value = self.config.floor_half_size_m
            _uniform(program, "floor_origin").value = (
                float(np.round(camera.target[0])),
                float(np.round(camera.target[1])),
                self.config.floor_z_m,
            )
            self._floor_vao.render(moderngl.TRIANGLES)
            framebuffer.use()
        ctx.copy_framebuffer(framebuffer, self._background)
        framebuffer.use()
        mask = framebuffer.color_mask
        framebuffer.color_mask = (False, False, False, False)
        framebuffer.clear(depth=1.0)
        framebuffer.color_mask = mask
        framebuffer.use()  # applies the restored colour mask

    def _release_background(self) -> None:
        if self._background is not None and self._background_colour is not None:
            self._background.release()
            self._background_colour.release()
            self._background = None

    def _upload_atlas(self) -> None:
        rows = self.atlas.take_dirty_rows()
        if rows is None:
            return
        first, end = rows
        data = np.ascontiguousarray(self.atlas.image[first:end])
        self._atlas_texture.write(
            data.tobytes(), viewport=(0, first, self.atlas.width_px, end - first)
        )

    def _hud_text(
        self,
        scene: SceneState | None,
        status: ViewerStatus,
        colours: dict[str, tuple[float, float, float]],
        now_s: float,
    ) -> list[tuple[str, tuple[float, float, float]]]:
        key = (
            None if scene is None else tuple(sorted(scene.avatars)),
            status.connected,
            status.source,
        )
        if key != self._hud_key or now_s - self._hud_time_s >= self.config.hud_refresh_s:
            self._hud_key = key
            self._hud_time_s = now_s
            self._hud = hud_lines(scene, status, colours)
        return self._hud

    def _text_quads(
        self,
        scene: SceneState | None,
        instances: SegmentInstances,
        anchors: np.ndarray,
        colours: dict[str, tuple[float, float, float]],
        view_projection: np.ndarray,
        width: int,
        height: int,
        toggles: OverlayToggles,
        status: ViewerStatus | None,
        now_s: float,
        most_labels: int | None = None,
    ) -> np.ndarray:
        rows: list[tuple[float, ...]] = []
        atlas = self.atlas
        # Entries are requested first: a full atlas is cleared during a request,
        # which would invalidate rectangles taken earlier in the same frame.
        labels: list[tuple[str, float, float, tuple[float, float, float]]] = []
        if toggles.names and scene is not None and instances.users:
            pixels, in_front = project_to_pixels(view_projection, anchors, width, height)
            order: Iterable[int] = range(len(instances.users))
            if most_labels is not None:  # a crowd: the names nearest the camera
                depth = np.c_[anchors, np.ones(len(anchors))] @ view_projection[3]  # clip w
                depth = np.where(in_front, depth, np.inf)
                order = sorted(np.argsort(depth, kind="stable")[:most_labels].tolist())
            for k in order:
                user = instances.users[k]
                x, y = pixels[k]
                if in_front[k] and -200 < x < width + 200 and -50 < y < height + 50:
                    rgb = colours.get(user, (1.0, 1.0, 1.0))
                    light = (0.5 + 0.5 * rgb[0], 0.5 + 0.5 * rgb[1], 0.5 + 0.5 * rgb[2])
                    labels.append((user, float(x), float(y), light))
        hud = self._hud_text(scene, status, colours, now_s) if toggles.hud and status else []
        texts = [label[0] for label in labels] + [line[0] for line in hud]
        generation = atlas.generation
        entries = [atlas.entry(text) for text in texts]
        if atlas.generation != generation:
            entries = [atlas.entry(text) for text in texts]
        if labels:
            label_entries = entries[: len(labels)]
            rects = np.array(
                [
                    (
                        round(x - 0.5 * entry.width_px),
                        round(y - entry.height_px),
                        entry.width_px,
                        entry.height_px,
                    )
                    for (_user, x, y, _rgb), entry in zip(labels, label_entries, strict=True)
                ],
                float,
            )
            rects = separate_labels(rects)
            for (_user, _x, _y, rgb), entry, rect in zip(labels, label_entries, rects, strict=True):
                rows.append((*rect, *entry.uv, *rgb, 1.0))
        if hud:
            hud_entries = entries[len(labels) :]
            line = atlas.line_height_px
            panel_width = max(entry.width_px for entry in hud_entries) + 12
            rows.append(
                (4, 4, panel_width, line * len(hud) + 8, *atlas.white_uv, 0.0, 0.0, 0.0, 0.55)
            )
            for index, ((_text, rgb), entry) in enumerate(zip(hud, hud_entries, strict=True)):
                rows.append(
                    (10, 8 + index * line, entry.width_px, entry.height_px, *entry.uv, *rgb, 1.0)
                )
        if not rows:
            return np.zeros((0, TEXT_FLOATS), np.float32)
        return np.asarray(rows, np.float32)

    def release(self) -> None:
        """Free the GL objects made by this renderer."""
        for resource in (
            self._body_vao,
            self._floor_vao,
            self._ground_vao,
            self._text_vao,
            self._body_program,
            self._floor_program,
            self._ground_program,
            self._text_program,
            self._mesh_vertices,
            self._mesh_indices,
            self._instances.buffer,
            self._ground.buffer,
            self._text.buffer,
            self._atlas_texture,
        ):
            resource.release()
        self._body_pass.release()
        self._release_background()
