"""The GL pass of the mesh body: every part of every avatar, one instanced draw per mesh.

Built once per context. The vertex shader does what
``footfall.viewer.body_mesh.shaped_vertices`` does: a unit mesh stretched into
a part's shape in its segment's frame, then turned and moved with the segment
(its motion). The shapes stay in their GL buffers while
``body_parts.body_instances`` returns the same arrays; only the motions are
uploaded every frame. The fragment
shader lights it: a wrapped Lambert key light, a hemispheric ambient (sky
above, floor bounce below) and a soft rim toward the camera; the renderer's
debug view (segments as boxes) shades with the same fragment shader.
"""

from __future__ import annotations

from typing import cast

import moderngl
import numpy as np

from footfall.viewer.body_mesh import (
    DETAIL_LEVELS,
    MESH_KINDS,
    MOTION_FLOATS,
    DetailLevel,
    unit_meshes,
)
from footfall.viewer.body_parts import BODY_INSTANCE_FLOATS, BodyInstances
from footfall.viewer.stream_buffer import StreamBuffer

VERTEX_SHADER = """
#version 330
in vec3 in_local;
in float in_t;
in vec3 in_normal;
in vec3 i_start;
in vec3 i_end;
in vec3 i_scale_start;
in vec3 i_scale_end;
in vec3 i_axis_x;
in vec3 i_axis_z;
in vec3 i_colour;
in vec3 i_origin;
in vec4 i_orientation;
uniform mat4 view_projection;
out vec3 v_normal;
out vec3 v_colour;
out vec3 v_world;
vec3 turn(vec4 q, vec3 v) {  // v rotated by the unit quaternion q = (w, x, y, z)
    vec3 t = 2.0 * cross(q.yzw, v);
    return v + q.x * t + cross(q.yzw, t);
}
void main() {
    mat3 axes = mat3(i_axis_x, cross(i_axis_z, i_axis_x), i_axis_z);
    vec3 scale = mix(i_scale_start, i_scale_end, in_t);
    vec3 local = mix(i_start, i_end, in_t) + axes * (scale * in_local);
    vec3 normal = in_normal / scale;
    float along = dot(i_end - i_start, i_axis_z);
    if (abs(in_local.z) < 1e-6 && along > 1e-6) {  // the seam of a tapered limb
        vec2 slope = (i_scale_end.xy - i_scale_start.xy) / along;
        normal.z -= dot(in_local.xy * in_local.xy, slope / scale.xy);
    }
    vec3 world = i_origin + turn(i_orientation, local);
    v_normal = turn(i_orientation, axes * normal);
    v_colour = i_colour;
    v_world = world;
    gl_Position = view_projection * vec4(world, 1.0);
}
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
        self.program = ctx.program(vertex_shader=VERTEX_SHADER, fragment_shader=FRAGMENT_SHADER)
        light = np.asarray(light_direction, float)
        _uniform(self.program, "light_direction").value = tuple(light / np.linalg.norm(light))
        self.levels = levels
        self.meshes = tuple(unit_meshes(level.detail) for level in levels)
        self._resources: list[moderngl.Buffer] = []
        self._shapes: list[StreamBuffer] = []
        self._uploaded: list[np.ndarray | None] = []  # the shapes in each buffer
        self._motions: list[StreamBuffer] = []
        self._vaos: list[moderngl.VertexArray] = []
        for mesh in (mesh for level in self.meshes for mesh in level):
            vertices = ctx.buffer(mesh.vertices.astype(np.float32).tobytes())
            indices = ctx.buffer(mesh.indices.astype(np.int32).tobytes())
            shapes = StreamBuffer(ctx, 64 * 8 * BODY_INSTANCE_FLOATS * 4)
            motions = StreamBuffer(ctx, 64 * 8 * MOTION_FLOATS * 4)
            vao = ctx.vertex_array(
                self.program,
                [
                    (vertices, "3f 1f 3f", "in_local", "in_t", "in_normal"),
                    (
                        shapes.buffer,
                        "3f 3f 3f 3f 3f 3f 3f/i",
                        "i_start",
                        "i_end",
                        "i_scale_start",
                        "i_scale_end",
                        "i_axis_x",
                        "i_axis_z",
                        "i_colour",
                    ),
                    (motions.buffer, "3f 4f/i", "i_origin", "i_orientation"),
                ],  # fmt: skip
                index_buffer=indices,
                index_element_size=4,
            )
            self._resources += [vertices, indices, shapes.buffer, motions.buffer]
            self._shapes.append(shapes)
            self._uploaded.append(None)
            self._motions.append(motions)
            self._vaos.append(vao)

    def triangles(self, level: int) -> dict[str, int]:
        """Triangles of each unit mesh of a detail level, by ``MESH_KINDS``."""
        meshes = self.meshes[level]
        return {kind: len(mesh.indices) for kind, mesh in zip(MESH_KINDS, meshes, strict=True)}

    def draw(self, instances: BodyInstances, vp_bytes: bytes, eye: np.ndarray) -> None:
        """Draw every part: one instanced draw per unit mesh and level that has parts.

        The shapes are uploaded when they are other arrays than the last ones
        drawn with that mesh and level, the motions every time.

        Args:
            instances: The parts (``footfall.viewer.body_parts.body_instances``).
            vp_bytes: The view-projection matrix, column-major float32 bytes.
            eye: Camera position, world frame, m (for the rim light).
        """
        if len(instances.shapes) != len(self.levels):
            raise ValueError(
                f"instances: expected {len(self.levels)} detail levels, got {len(instances.shapes)}"
            )
        if not instances.parts:
            return
        _uniform(self.program, "view_projection").write(vp_bytes)
        _uniform(self.program, "eye").value = tuple(float(value) for value in eye)
        shapes = [rows for level in instances.shapes for rows in level]
        motions = [rows for level in instances.motions for rows in level]
        for k, vao in enumerate(self._vaos):
            if len(shapes[k]):
                if shapes[k] is not self._uploaded[k]:
                    self._shapes[k].upload(shapes[k])
                    self._uploaded[k] = shapes[k]
                self._motions[k].upload(motions[k])
                vao.render(moderngl.TRIANGLES, instances=len(shapes[k]))

    def release(self) -> None:
        """Free the GL objects made by this pass."""
        for vao in self._vaos:
            vao.release()
        for resource in self._resources:
            resource.release()
        self.program.release()
