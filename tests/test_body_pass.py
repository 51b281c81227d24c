"""The mesh body's GL pass on a real EGL context: its vertex shader against the numpy twin."""

import moderngl
import numpy as np
import pytest

from footfall.viewer.body_mesh import (
    AXIS_X,
    AXIS_Z,
    DETAIL_LEVELS,
    END,
    MESH_KINDS,
    SCALE_END,
    SCALE_START,
    SHAPE_FLOATS,
    START,
    shaped_vertices,
    unit_meshes,
)
from footfall.viewer.body_parts import BODY_INSTANCE_FLOATS, BodyInstances
from footfall.viewer.body_pass import VERTEX_SHADER, BodyPass
from footfall.viewer.headless import OffscreenTarget, standalone_context


@pytest.fixture(scope="module")
def ctx():
    context = standalone_context()
    yield context
    context.release()


def random_shapes(count, seed):
    rng = np.random.default_rng(seed)
    rows = np.zeros((count, SHAPE_FLOATS))
    for row in rows:
        axes, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        axes *= np.sign(np.linalg.det(axes))  # right-handed
        start = rng.normal(scale=2.0, size=3)
        row[START], row[END] = start, start + rng.uniform(0.0, 0.5) * axes[:, 2]
        row[SCALE_START], row[SCALE_END] = rng.uniform(0.01, 0.2, 3), rng.uniform(0.01, 0.2, 3)
        row[AXIS_X], row[AXIS_Z] = axes[:, 0], axes[:, 2]
    return rows


def random_motions(count, seed):
    """Origins up to a few metres out and unit quaternions (w, x, y, z) of any turn."""
    rng = np.random.default_rng(seed + 1000)
    quaternions = rng.normal(size=(count, 4))
    quaternions /= np.linalg.norm(quaternions, axis=1, keepdims=True)
    return np.column_stack((rng.normal(scale=3.0, size=(count, 3)), quaternions))


@pytest.mark.parametrize("level", range(len(DETAIL_LEVELS)))
def test_the_vertex_shader_places_vertices_and_normals_as_the_numpy_twin(ctx, level):
    target = OffscreenTarget(ctx, 16, 16)  # EGL has no default framebuffer to draw into
    target.framebuffer.use()
    program = ctx.program(vertex_shader=VERTEX_SHADER, varyings=["v_world", "v_normal"])
    program["view_projection"].write(np.eye(4, dtype=np.float32).tobytes())
    for kind, mesh in zip(MESH_KINDS, unit_meshes(DETAIL_LEVELS[level].detail), strict=True):
        shapes = random_shapes(5, seed=level * 10 + len(kind))
        rows = np.column_stack((shapes, np.full((len(shapes), 3), 0.5))).astype(np.float32)
        motions = random_motions(len(shapes), seed=level * 10 + len(kind))
        vertices = ctx.buffer(mesh.vertices.astype(np.float32).tobytes())
        instances = ctx.buffer(rows.tobytes())
        moved = ctx.buffer(motions.astype(np.float32).tobytes())
        vao = ctx.vertex_array(
            program,
            [
                (vertices, "3f 1f 3f", "in_local", "in_t", "in_normal"),
                (instances, "3f 3f 3f 3f 3f 3f 3x4/i", "i_start", "i_end", "i_scale_start",
                 "i_scale_end", "i_axis_x", "i_axis_z"),  # the colour is not captured
                (moved, "3f 4f/i", "i_origin", "i_orientation"),
            ],
        )  # fmt: skip
        out = ctx.buffer(reserve=len(shapes) * len(mesh.vertices) * 6 * 4)
        vao.transform(out, moderngl.POINTS, vertices=len(mesh.vertices), instances=len(shapes))
        captured = np.frombuffer(out.read(), np.float32).reshape(len(shapes), -1, 6)
        positions, normals = shaped_vertices(mesh, shapes, motions)
        assert np.allclose(captured[..., 0:3], positions, atol=2e-5), kind
        gl_normals = captured[..., 3:6] / np.linalg.norm(captured[..., 3:6], axis=2, keepdims=True)
        assert np.allclose(gl_normals, normals, atol=2e-4), kind
        for resource in (vao, vertices, instances, moved, out):
            resource.release()
    program.release()
    target.release()
    assert ctx.error == "GL_NO_ERROR"


def test_the_pass_draws_every_level_and_refuses_a_wrong_level_count(ctx):
    target = OffscreenTarget(ctx, 64, 64)
    target.framebuffer.use()
    target.framebuffer.clear(0.0, 0.0, 0.0, 1.0)
    body_pass = BodyPass(ctx, (0.3, -0.4, 0.8))
    levels = len(DETAIL_LEVELS)
    assert [body_pass.triangles(level)["limb"] for level in range(levels)] == [12, 20, 24, 48, 168]
    row = np.zeros(BODY_INSTANCE_FLOATS, np.float32)
    row[START], row[END] = (0.0, 0.0, -0.2), (0.0, 0.0, 0.2)
    row[SCALE_START], row[SCALE_END] = (0.3,) * 3, (0.3,) * 3
    row[AXIS_X], row[AXIS_Z] = (1.0, 0.0, 0.0), (0.0, 1.0, 0.0)  # the axis along y, across view
    row[18:21] = (0.0, 0.8, 0.0)
    turned = np.array([[0.0, 0.0, 0.0, 0.5, 0.5, 0.5, 0.5]], np.float32)  # z -> x -> y -> z
    limb = body_pass.meshes[3][0]

    def one_part(part, empty):
        return tuple(
            tuple(part if (kind, level) == (0, 3) else empty for kind in range(len(MESH_KINDS)))
            for level in range(levels)
        )

    shapes = one_part(row[None], np.zeros((0, 21), np.float32))
    eye = np.array([0.0, 0.0, 5.0])
    vp = np.eye(4, dtype=np.float32).tobytes()
    for motion in (turned, turned + np.float32([0.0, 0.3, 0, 0, 0, 0, 0])):
        target.framebuffer.clear(0.0, 0.0, 0.0, 1.0)
        body_pass.draw(BodyInstances(shapes, one_part(motion, turned[:0])), vp, eye)
        image = target.read().astype(int)[::-1]  # row 0 at the bottom, as y
        drawn = image.max(axis=2) > 20
        world, _ = shaped_vertices(limb, row[None, :18], motion)
        expected = 32.0 * (1.0 + world[0, :, 0:2])  # NDC to pixels
        centre = image[tuple(np.round(expected.mean(axis=0)[::-1]).astype(int))]
        assert centre[1] > 100 and centre[0] < 40 and centre[2] < 40  # lit green in the middle
        for axis, found in ((0, drawn.any(axis=0)), (1, drawn.any(axis=1))):
            pixels = np.flatnonzero(found)
            assert abs(pixels.min() - expected[:, axis].min()) < 3.0, (axis, pixels)
            assert abs(pixels.max() + 1.0 - expected[:, axis].max()) < 3.0, (axis, pixels)
        assert np.ptp(expected[:, 0]) > 1.5 * np.ptp(expected[:, 1])  # along x once turned
    with pytest.raises(ValueError, match=r"^instances: expected 5 detail levels, got 1$"):
        body_pass.draw(BodyInstances((shapes[3],), (shapes[3],)), b"", eye)
    body_pass.release()
    target.release()
    assert ctx.error == "GL_NO_ERROR"
