"""glTF export, read back with an independent library (pygltflib)."""

import struct
import subprocess
import sys

import numpy as np
import pytest
from body_poses import random_solved_poses

from footfall.client.body import Body
from footfall.client.gltf_export import WORLD_TO_GLTF, write_gltf

pygltflib = pytest.importorskip("pygltflib")


@pytest.fixture(scope="module")
def run():
    body = Body()
    return body, random_solved_poses(body, 12, 11)


def accessor(gltf, index):
    """An accessor's values as floats ``(count, components)``, from the file's own bytes."""
    item = gltf.accessors[index]
    view = gltf.bufferViews[item.bufferView]
    blob = gltf.binary_blob()
    width = {"SCALAR": 1, "VEC3": 3, "VEC4": 4, "MAT4": 16}[item.type]
    dtype = {5126: "<f4", 5123: "<u2", 5125: "<u4"}[item.componentType]
    start = view.byteOffset + (item.byteOffset or 0)
    data = np.frombuffer(blob, dtype, item.count * width, start)
    return data.reshape(item.count, width).astype(float)


def quaternion_matrix(xyzw):
    x, y, z, w = xyzw
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])  # fmt: skip


def joint_positions(gltf, frame):
    """World joint positions at one animation sample, composed from the node tree (glTF axes)."""
    animation = gltf.animations[0]
    local = {}
    for channel in animation.channels:
        values = accessor(gltf, animation.samplers[channel.sampler].output)[frame]
        local.setdefault(channel.target.node, {})[channel.target.path] = values
    parent = {child: k for k, node in enumerate(gltf.nodes) for child in (node.children or [])}
    world = {}

    def place(k):
        if k in world:
            return world[k]
        rotation = quaternion_matrix(local[k]["rotation"])
        translation = local[k]["translation"]
        if k in parent:
            parent_rotation, parent_position = place(parent[k])
            world[k] = (parent_rotation @ rotation, parent_position + parent_rotation @ translation)
        else:
            world[k] = (rotation, translation)
        return world[k]

    joints = gltf.skins[0].joints
    return np.array([place(k)[1] for k in joints])


def test_an_independent_reader_gets_the_run_back_within_a_millimetre(tmp_path, run):
    body, poses = run
    path = write_gltf(tmp_path / "run.glb", body.skeleton, poses, 0.01)
    gltf = pygltflib.GLTF2().load(str(path))
    names = [gltf.nodes[k].name for k in gltf.skins[0].joints]
    assert names == list(body.skeleton.segment_names)  # the BVH's joint names
    times = accessor(gltf, gltf.animations[0].samplers[0].input)[:, 0]
    assert len(times) == len(poses) and times[-1] == pytest.approx(0.01 * (len(poses) - 1))
    for frame in np.linspace(0, len(poses) - 1, 10).round().astype(int):
        expected = np.asarray(poses[frame].segment_positions) @ WORLD_TO_GLTF.T
        assert np.abs(joint_positions(gltf, frame) - expected).max() < 1e-3


def test_the_mesh_is_skinned_to_its_segments_in_the_bind_pose(tmp_path, run):
    body, poses = run
    gltf = pygltflib.GLTF2().load(str(write_gltf(tmp_path / "run.glb", body.skeleton, poses, 0.01)))
    primitive = gltf.meshes[0].primitives[0]
    vertices = accessor(gltf, primitive.attributes.POSITION)
    joints = accessor(gltf, primitive.attributes.JOINTS_0)[:, 0].astype(int)
    weights = accessor(gltf, primitive.attributes.WEIGHTS_0)
    count = len(body.skeleton.segment_names)
    assert sorted(set(joints)) == list(range(count)) and np.allclose(weights.sum(axis=1), 1.0)
    inverse_bind = accessor(gltf, gltf.skins[0].inverseBindMatrices).reshape(count, 4, 4)
    bind = np.linalg.inv(inverse_bind.transpose(0, 2, 1))  # column-major in the file
    origins = np.asarray(poses[0].segment_positions) @ WORLD_TO_GLTF.T
    assert np.abs(bind[:, :3, 3] - origins).max() < 1e-5
    for k in range(count):  # each box starts at its segment's origin, within its radius
        mine = vertices[joints == k]
        radius = max(float(body.skeleton.radii[k]), 0.01)
        assert np.linalg.norm(mine - origins[k], axis=1).min() <= 1.8 * radius + 1e-6
    assert gltf.asset.version == "2.0" and gltf.scenes[0].nodes[-1] == count


def test_the_file_is_a_valid_glb_container(tmp_path, run):
    body, poses = run
    data = write_gltf(tmp_path / "run.glb", body.skeleton, poses, 0.01).read_bytes()
    magic, version, length = struct.unpack_from("<4sII", data)
    assert (magic, version, length) == (b"glTF", 2, len(data)) and length % 4 == 0
    json_length, kind = struct.unpack_from("<I4s", data, 12)
    assert kind == b"JSON" and json_length % 4 == 0
    assert struct.unpack_from("<I4s", data, 20 + json_length)[1] == b"BIN\x00"
    with pytest.raises(ValueError, match="frame_time_s"):
        write_gltf(tmp_path / "bad.glb", body.skeleton, poses, 0.0)


def test_reconstruct_writes_a_glb_and_refuses_another_suffix(tmp_path):
    run = [sys.executable, "-m", "footfall.cli", "reconstruct", "synthetic:figure8?duration=2",
           "--height", "1.7", "--quiet"]  # fmt: skip
    glb, gltf_text = tmp_path / "r.glb", tmp_path / "s.gltf"
    ok = subprocess.run(
        [*run, "--out", str(tmp_path / "r.npz"), "--gltf", str(glb)],
        capture_output=True, text=True, timeout=300,
    )
    assert ok.returncode == 0, ok.stderr
    gltf = pygltflib.GLTF2().load(str(tmp_path / "r.glb"))
    frames = gltf.accessors[gltf.animations[0].samplers[0].input].count
    assert frames >= 150 and len(gltf.skins[0].joints) == len(gltf.nodes) - 1
    bad = subprocess.run(
        [*run, "--out", str(tmp_path / "s.npz"), "--gltf", str(gltf_text)],
        capture_output=True, text=True, timeout=120,
    )
    assert bad.returncode == 2 and "--gltf: expected a .glb file name" in bad.stderr
