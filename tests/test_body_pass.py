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
    body_mesh,
    shaped_vertices,
    unit_meshes,
)
from footfall.viewer.body_parts import BODY_INSTANCE_FLOATS, FOOT, LIMB, BodyDraw, BodyInstances
from footfall.viewer.body_pass import (
    MOTION_TEXELS,
    PARTS_PER_ROW,
    SHAPE_TEXELS,
    VERTEX_SHADER,
    BodyPass,
    texture_rows,
)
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


def part_textures(ctx, shapes, motions):
    """The pass's two textures holding these part rows."""
    textures = []
    for rows, texels in ((shapes, SHAPE_TEXELS), (motions, MOTION_TEXELS)):
        data = texture_rows(np.asarray(rows, np.float32), texels)
        assert data.shape == (-(-len(rows) // PARTS_PER_ROW), PARTS_PER_ROW * texels, 4)
        textures.append(ctx.texture(data.shape[1::-1], 4, data.tobytes(), dtype="f4"))
    return textures


@pytest.mark.parametrize("level", range(len(DETAIL_LEVELS)))
def test_the_vertex_shader_places_vertices_and_normals_as_the_numpy_twin(ctx, level):
    target = OffscreenTarget(ctx, 16, 16)  # EGL has no default framebuffer to draw into
    target.framebuffer.use()
    program = ctx.program(vertex_shader=VERTEX_SHADER, varyings=["v_world", "v_normal"])
    program["view_projection"].write(np.eye(4, dtype=np.float32).tobytes())
    program["shapes"].value, program["motions"].value = 0, 1
    meshes = unit_meshes(DETAIL_LEVELS[level].detail)
    parts = tuple(range(len(MESH_KINDS)))  # a body of one part of each mesh
    body = body_mesh(meshes, parts)
    first, bodies = 3, 2  # rows before the first body's, as of an earlier draw
    count = first + bodies * len(parts)
    shapes = random_shapes(count, seed=level)
    rows = np.column_stack((shapes, np.full((count, 3), 0.5)))
    motions = random_motions(count, seed=level)
    textures = part_textures(ctx, rows, motions)
    for unit, texture in enumerate(textures):
        texture.use(unit)
    program["first_part"].value, program["parts_per_body"].value = first, len(parts)
    vertices = ctx.buffer(body.vertices.tobytes())
    vao = ctx.vertex_array(
        program, [(vertices, "3f 1f 3f 1f", "in_local", "in_t", "in_normal", "in_part")]
    )
    out = ctx.buffer(reserve=bodies * len(body.vertices) * 6 * 4)
    vao.transform(out, moderngl.POINTS, vertices=len(body.vertices), instances=bodies)
    captured = np.frombuffer(out.read(), np.float32).reshape(bodies, -1, 6)
    for instance in range(bodies):
        start = 0
        for part, kind in enumerate(parts):
            mesh, row = meshes[kind], first + instance * len(parts) + part
            positions, normals = shaped_vertices(mesh, shapes[row], motions[row])
            mine = captured[instance, start : start + len(mesh.vertices)]
            start += len(mesh.vertices)
            assert np.allclose(mine[:, 0:3], positions[0], atol=5e-5), MESH_KINDS[kind]
            gl_normals = mine[:, 3:6] / np.linalg.norm(mine[:, 3:6], axis=1, keepdims=True)
            assert np.allclose(gl_normals, normals[0], atol=2e-4), MESH_KINDS[kind]
    for resource in (vao, vertices, out, *textures, program):
        resource.release()
    target.release()
    assert ctx.error == "GL_NO_ERROR"


def test_a_body_mesh_is_its_parts_meshes_one_after_the_other():
    meshes = unit_meshes(DETAIL_LEVELS[0].detail)
    body = body_mesh(meshes, (LIMB, FOOT, LIMB))
    sizes = [len(meshes[kind].vertices) for kind in (LIMB, FOOT, LIMB)]
    assert body.vertices[:, 7].tolist() == [0.0] * sizes[0] + [1.0] * sizes[1] + [2.0] * sizes[2]
    assert np.array_equal(body.vertices[:, 0:7], np.concatenate([meshes[LIMB].vertices,
                          meshes[FOOT].vertices, meshes[LIMB].vertices]))  # fmt: skip
    assert len(body.indices) == 2 * len(meshes[LIMB].indices) + len(meshes[FOOT].indices)
    assert body.indices[-1].min() >= sizes[0] + sizes[1]  # the last limb's own vertices
    assert body_mesh(meshes, ()).vertices.shape == (0, 8)


def test_the_pass_draws_every_level_and_refuses_a_wrong_level(ctx):
    target = OffscreenTarget(ctx, 64, 64)
    target.framebuffer.use()
    body_pass = BodyPass(ctx, (0.3, -0.4, 0.8))
    levels = len(DETAIL_LEVELS)
    assert [body_pass.triangles(level)["limb"] for level in range(levels)] == [16, 20, 24, 48, 168]
    row = np.zeros(BODY_INSTANCE_FLOATS, np.float32)
    row[START], row[END] = (0.0, 0.0, -0.2), (0.0, 0.0, 0.2)
    row[SCALE_START], row[SCALE_END] = (0.3,) * 3, (0.3,) * 3
    row[AXIS_X], row[AXIS_Z] = (1.0, 0.0, 0.0), (0.0, 1.0, 0.0)  # the axis along y, across view
    row[18:21] = (0.0, 0.8, 0.0)
    turned = np.array([[0.0, 0.0, 0.0, 0.5, 0.5, 0.5, 0.5]], np.float32)  # z -> x -> y -> z
    eye = np.array([0.0, 0.0, 5.0])
    vp = np.eye(4, dtype=np.float32).tobytes()
    for level in range(levels):
        limb = body_pass.meshes[level][LIMB]
        for motion in (turned, turned + np.float32([0.0, 0.3, 0, 0, 0, 0, 0])):
            target.framebuffer.clear(0.0, 0.0, 0.0, 1.0)
            draw = BodyDraw(level, (LIMB,), 0, 1)
            body_pass.draw(BodyInstances(row[None], motion, (draw,), 1), vp, eye)
            image = target.read().astype(int)[::-1]  # row 0 at the bottom, as y
            drawn = image.max(axis=2) > 20
            world, _ = shaped_vertices(limb, row[None, :18], motion)
            expected = 32.0 * (1.0 + world[0, :, 0:2])  # NDC to pixels
            centre = image[tuple(np.round(expected.mean(axis=0)[::-1]).astype(int))]
            assert centre[1] > 100 and centre[1] > 2 * max(centre[0], centre[2])  # lit green
            for axis, found in ((0, drawn.any(axis=0)), (1, drawn.any(axis=1))):
                pixels = np.flatnonzero(found)
                assert abs(pixels.min() - expected[:, axis].min()) < 3.0, (axis, pixels)
                assert abs(pixels.max() + 1.0 - expected[:, axis].max()) < 3.0, (axis, pixels)
            assert np.ptp(expected[:, 0]) > 1.5 * np.ptp(expected[:, 1])  # along x once turned
    wrong = BodyInstances(row[None], turned, (BodyDraw(levels, (LIMB,), 0, 1),), 1)
    with pytest.raises(ValueError, match=r"^instances: expected detail levels 0 to 4, got \[5\]$"):
        body_pass.draw(wrong, b"", eye)
    body_pass.release()
    target.release()
    assert ctx.error == "GL_NO_ERROR"


def test_the_textures_grow_with_the_parts_and_take_the_shapes_again(ctx):
    target = OffscreenTarget(ctx, 32, 32)
    target.framebuffer.use()
    body_pass = BodyPass(ctx, (0.3, -0.4, 0.8))
    row = np.zeros(BODY_INSTANCE_FLOATS, np.float32)
    row[SCALE_START], row[SCALE_END] = (0.3,) * 3, (0.3,) * 3
    row[AXIS_X], row[AXIS_Z], row[18:21] = (1.0, 0.0, 0.0), (0.0, 0.0, 1.0), (0.9, 0.9, 0.9)
    still = np.array([[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0]], np.float32)
    vp, eye = np.eye(4, dtype=np.float32).tobytes(), np.array([0.0, 0.0, 5.0])
    one = BodyInstances(row[None], still, (BodyDraw(0, (LIMB,), 0, 1),), 1)
    crowd = 5000  # more parts than the textures first hold: they are made anew
    far = np.repeat(still, crowd, axis=0)
    far[:, 0] = 5.0  # out of view
    many = BodyInstances(np.repeat(row[None], crowd, axis=0), far,
                         (BodyDraw(0, (LIMB,), 0, crowd),), crowd)  # fmt: skip
    for instances, lit in ((one, True), (many, False), (one, True)):
        target.framebuffer.clear(0.0, 0.0, 0.0, 1.0)
        body_pass.draw(instances, vp, eye)
        assert (target.read()[16, 16] > 100).all() == lit
    body_pass.release()
    target.release()
    assert ctx.error == "GL_NO_ERROR"
