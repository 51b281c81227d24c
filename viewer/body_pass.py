"""The GL pass of the mesh body: every avatar of a level and part set in one instanced draw.

Built once per context. An avatar is one instance of a *body mesh*: the unit
meshes of its parts (``footfall.viewer.body_mesh.body_mesh``) one after the
other, each vertex tagged with its part. The vertex shader reads the part's
shape and motion from two float textures (``SHAPE_TEXELS`` and
``MOTION_TEXELS`` texels a part, ``PARTS_PER_ROW`` parts a row, rows in the
order of ``body_parts.BodyInstances``) and does what
``footfall.viewer.body_mesh.shaped_vertices`` does: the unit mesh stretched
into the part's shape in its segment's frame, then turned and moved with the
segment. On llvmpipe an instance costs about a microsecond of its own, so one
instance per avatar instead of one per part. The shapes texture is written
when ``body_parts.body_instances`` returns another array, the motions every
frame. The fragment
shader lights it: a wrapped Lambert key light, a hemispheric ambient (sky
above, floor bounce below) and a soft rim toward the camera; the renderer's
debug view (segments as boxes) shades with the same fragment shader.
"""

from __future__ import annotations

from typing import cast

import moderngl
import numpy as np

from footfall.viewer.body_mesh import DETAIL_LEVELS, MESH_KINDS, DetailLevel, body_mesh, unit_meshes
from footfall.viewer.body_parts import BodyDraw, BodyInstances

PARTS_PER_ROW = 128
"""Parts in a row of the shape and motion textures."""
SHAPE_TEXELS = 6
"""RGBA texels of a part's shape and colour (21 floats of 24)."""
MOTION_TEXELS = 2
"""RGBA texels of a part's motion (7 floats of 8)."""

VERTEX_SHADER = f"""
#version 330
in vec3 in_local;
in float in_t;
in vec3 in_normal;
in float in_part;
uniform sampler2D shapes;
uniform sampler2D motions;
uniform int first_part;
uniform int parts_per_body;
uniform mat4 view_projection;
out vec3 v_normal;
out vec3 v_colour;
out vec3 v_world;
vec3 turn(vec4 q, vec3 v) {{  // v rotated by the unit quaternion q = (w, x, y, z)
    vec3 t = 2.0 * cross(q.yzw, v);
    return v + q.x * t + cross(q.yzw, t);
}}
void main() {{
    int part = first_part + gl_InstanceID * parts_per_body + int(in_part);
    int column = part % {PARTS_PER_ROW}, row = part / {PARTS_PER_ROW};
    vec4 a = texelFetch(shapes, ivec2(column * {SHAPE_TEXELS}, row), 0);
    vec4 b = texelFetch(shapes, ivec2(column * {SHAPE_TEXELS} + 1, row), 0);
    vec4 c = texelFetch(shapes, ivec2(column * {SHAPE_TEXELS} + 2, row), 0);
    vec4 d = texelFetch(shapes, ivec2(column * {SHAPE_TEXELS} + 3, row), 0);
    vec4 e = texelFetch(shapes, ivec2(column * {SHAPE_TEXELS} + 4, row), 0);
    vec4 f = texelFetch(shapes, ivec2(column * {SHAPE_TEXELS} + 5, row), 0);
    vec4 g = texelFetch(motions, ivec2(column * {MOTION_TEXELS}, row), 0);
    vec4 h = texelFetch(motions, ivec2(column * {MOTION_TEXELS} + 1, row), 0);
    vec3 i_start = a.xyz;
    vec3 i_end = vec3(a.w, b.xy);
    vec3 i_scale_start = vec3(b.zw, c.x);
    vec3 i_scale_end = c.yzw;
    vec3 i_axis_x = d.xyz;
    vec3 i_axis_z = vec3(d.w, e.xy);
    vec4 i_orientation = vec4(g.w, h.xyz);
    mat3 axes = mat3(i_axis_x, cross(i_axis_z, i_axis_x), i_axis_z);
    vec3 scale = mix(i_scale_start, i_scale_end, in_t);
    vec3 local = mix(i_start, i_end, in_t) + axes * (scale * in_local);
    vec3 normal = in_normal / scale;
    float along = dot(i_end - i_start, i_axis_z);
    if (abs(in_local.z) < 1e-6 && along > 1e-6) {{  // the seam of a tapered limb
        vec2 slope = (i_scale_end.xy - i_scale_start.xy) / along;
        normal.z -= dot(in_local.xy * in_local.xy, slope / scale.xy);
    }}
    vec3 world = g.xyz + turn(i_orientation, local);
    v_normal = turn(i_orientation, axes * normal);
    v_colour = vec3(e.zw, f.x);
    v_world = world;
    gl_Position = view_projection * vec4(world, 1.0);
}}
"""

FRAGMENT_SHADER = """
#version 330
in vec3 v_normal;
in vec3 v_colour;
in vec3 v_world;
uniform vec3 light_direction;
uniform vec3 eye;
out vec4 f_colour;
void main() {
    vec3 n = normalize(v_normal);
    vec3 view = normalize(eye - v_world);
    float key = max((dot(n, light_direction) + 0.25) / 1.25, 0.0);
    float sky = 0.5 + 0.5 * n.z;
    vec3 ambient = mix(vec3(0.30, 0.29, 0.28), vec3(0.52, 0.54, 0.57), sky);
    float rim = pow(1.0 - max(dot(n, view), 0.0), 3.0);
    vec3 shade = v_colour * (ambient + 0.62 * key) + 0.16 * rim * vec3(0.85, 0.9, 1.0);
    f_colour = vec4(min(shade, vec3(1.0)), 1.0);
}
"""


def _uniform(program: moderngl.Program, name: str) -> moderngl.Uniform:
    return cast(moderngl.Uniform, program[name])


def texture_rows(rows: np.ndarray, texels: int) -> np.ndarray:
    """``(D, F)`` part rows laid out as texture data: ``PARTS_PER_ROW`` parts a row, float32.

    Returns:
        ``(ceil(D / PARTS_PER_ROW), PARTS_PER_ROW * texels, 4)``, zero past the rows.
    """
    capacity = PARTS_PER_ROW * -(-len(rows) // PARTS_PER_ROW)
    out = np.zeros((capacity, texels * 4), np.float32)
    out[: len(rows), : rows.shape[1]] = rows
    return out.reshape(capacity // PARTS_PER_ROW, PARTS_PER_ROW * texels, 4)


def _write(texture: moderngl.Texture, data: np.ndarray) -> None:
    """Texture rows from ``texture_rows`` into the first rows of ``texture``."""
    texture.write(data, viewport=(0, 0, data.shape[1], data.shape[0]))


class BodyPass:
    """Draws ``BodyInstances`` into the bound framebuffer (depth test and culling on).

    Args:
        ctx: The context.
        light_direction: Toward the key light, world frame (normalized here).
        levels: The detail levels (one set of unit meshes each).
    """

    def __init__(
        self,
        ctx: moderngl.Context,
        light_direction: tuple[float, float, float],
        levels: tuple[DetailLevel, ...] = DETAIL_LEVELS,
    ):
        self.ctx = ctx
        self.program = ctx.program(vertex_shader=VERTEX_SHADER, fragment_shader=FRAGMENT_SHADER)
        light = np.asarray(light_direction, float)
        _uniform(self.program, "light_direction").value = tuple(light / np.linalg.norm(light))
        _uniform(self.program, "shapes").value = 0
        _uniform(self.program, "motions").value = 1
        self.levels = levels
        self.meshes = tuple(unit_meshes(level.detail) for level in levels)
        self._bodies: dict[tuple[int, tuple[int, ...]], moderngl.VertexArray] = {}
        self._buffers: list[moderngl.Buffer] = []
        self._capacity = 0  # parts the textures hold
        self._shapes: moderngl.Texture | None = None
        self._motions: moderngl.Texture | None = None
        self._uploaded: np.ndarray | None = None  # the shapes in the texture
        self._reserve(64 * 24)

    def _reserve(self, parts: int) -> tuple[moderngl.Texture, moderngl.Texture]:
        """The shape and motion textures, for at least ``parts`` parts (made anew if smaller)."""
        if self._shapes is not None and self._motions is not None and parts <= self._capacity:
            return self._shapes, self._motions
        self._release_textures()
        rows = -(-max(parts, 2 * self._capacity) // PARTS_PER_ROW)
        self._capacity = rows * PARTS_PER_ROW
        ctx = self.ctx
        self._shapes = ctx.texture((PARTS_PER_ROW * SHAPE_TEXELS, rows), 4, dtype="f4")
        self._motions = ctx.texture((PARTS_PER_ROW * MOTION_TEXELS, rows), 4, dtype="f4")
        for texture in (self._shapes, self._motions):
            texture.filter = (moderngl.NEAREST, moderngl.NEAREST)
        self._uploaded = None
        return self._shapes, self._motions

    def _vao(self, draw: BodyDraw) -> moderngl.VertexArray:
        key = (draw.level, draw.meshes)
        if key not in self._bodies:
            mesh = body_mesh(self.meshes[draw.level], draw.meshes)
            vertices = self.ctx.buffer(mesh.vertices.astype(np.float32).tobytes())
            indices = self.ctx.buffer(mesh.indices.astype(np.int32).tobytes())
            vao = self.ctx.vertex_array(
                self.program,
                [(vertices, "3f 1f 3f 1f", "in_local", "in_t", "in_normal", "in_part")],
                index_buffer=indices,
                index_element_size=4,
            )
            self._buffers += [vertices, indices]
            self._bodies[key] = vao
        return self._bodies[key]

    def triangles(self, level: int) -> dict[str, int]:
        """Triangles of each unit mesh of a detail level, by ``MESH_KINDS``."""
        meshes = self.meshes[level]
        return {kind: len(mesh.indices) for kind, mesh in zip(MESH_KINDS, meshes, strict=True)}

    def draw(self, instances: BodyInstances, vp_bytes: bytes, eye: np.ndarray) -> None:
        """Draw every avatar: one instanced draw per detail level and set of parts.

        The shapes are uploaded when they are another array than the last one
        drawn, the motions every time.

        Args:
            instances: The parts (``footfall.viewer.body_parts.body_instances``).
            vp_bytes: The view-projection matrix, column-major float32 bytes.
            eye: Camera position, world frame, m (for the rim light).
        """
        levels = {draw.level for draw in instances.draws}
        if levels and not (min(levels) >= 0 and max(levels) < len(self.levels)):
            raise ValueError(
                f"instances: expected detail levels 0 to {len(self.levels) - 1}, "
                f"got {sorted(levels)}"
            )
        if not instances.draws:
            return
        shapes, motions = self._reserve(len(instances.shapes))
        if instances.shapes is not self._uploaded:
            _write(shapes, texture_rows(instances.shapes, SHAPE_TEXELS))
            self._uploaded = instances.shapes
        _write(motions, texture_rows(instances.motions, MOTION_TEXELS))
        shapes.use(0)
        motions.use(1)
        _uniform(self.program, "view_projection").write(vp_bytes)
        _uniform(self.program, "eye").value = tuple(float(value) for value in eye)
        first, per_body = (
            _uniform(self.program, "first_part"),
            _uniform(self.program, "parts_per_body"),
        )
        for draw in instances.draws:
            first.value = draw.first
            per_body.value = len(draw.meshes)
            self._vao(draw).render(moderngl.TRIANGLES, instances=draw.bodies)

    def _release_textures(self) -> None:
        for texture in (self._shapes, self._motions):
            if texture is not None:
                texture.release()
        self._shapes = self._motions = None

    def release(self) -> None:
        """Free the GL objects made by this pass."""
        for vao in self._bodies.values():
            vao.release()
        for buffer in self._buffers:
            buffer.release()
        self._release_textures()
        self.program.release()
