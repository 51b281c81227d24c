"""Export a run of avatar poses as a binary glTF 2.0 file (``.glb``): a skinned body, animated.

One joint (node) per segment of the ``Skeleton``, named as the segments (the
same names as the BVH export), parented as the skeleton; a skinned mesh of one
box per segment (its length along the distal offset, its width twice the
segment radius), each vertex bound to its segment's joint alone; one
animation with every joint's translation and rotation at every tick of the
run (linear interpolation). The bind pose is the run's first frame.

glTF's conventions: metres, Y up, right-handed; the Z-up world maps to it by
``(x, y, z)_gltf = (y, z, x)_world`` (the BVH export's mapping), a rotation.
Quaternions are written ``(x, y, z, w)``. Written by hand (JSON and one binary
buffer): the format is small, and tests read it back with an independent
library.
"""

from __future__ import annotations

import json
import struct
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from footfall.client.body.rotations import quaternion_from_matrix
from footfall.client.bvh_export import WORLD_TO_BVH, _pose_arrays
from footfall.state import Skeleton

WORLD_TO_GLTF = WORLD_TO_BVH
"""``v_gltf = WORLD_TO_GLTF @ v_world``: the Z-up world to glTF's Y-up axes."""

_FLOAT, _UNSIGNED_SHORT, _UNSIGNED_INT = 5126, 5123, 5125
_ARRAY_BUFFER, _ELEMENT_ARRAY_BUFFER = 34962, 34963
_MIN_HALF_WIDTH_M = 0.01

# The 24 corners of a unit box (4 per face, for flat normals), its 6 normals and 36 indices.
_FACES = (
    ((1, 0, 0), ((1, -1, -1), (1, 1, -1), (1, 1, 1), (1, -1, 1))),
    ((-1, 0, 0), ((-1, -1, -1), (-1, -1, 1), (-1, 1, 1), (-1, 1, -1))),
    ((0, 1, 0), ((-1, 1, -1), (-1, 1, 1), (1, 1, 1), (1, 1, -1))),
    ((0, -1, 0), ((-1, -1, -1), (1, -1, -1), (1, -1, 1), (-1, -1, 1))),
    ((0, 0, 1), ((-1, -1, 1), (1, -1, 1), (1, 1, 1), (-1, 1, 1))),
    ((0, 0, -1), ((-1, -1, -1), (-1, 1, -1), (1, 1, -1), (1, -1, -1))),
)


def _box(start: np.ndarray, end: np.ndarray, half_width: float) -> tuple[np.ndarray, np.ndarray]:
    """Corners and normals ``(24, 3)`` of a box from ``start`` to ``end`` (one frame)."""
    axis = end - start
    length = float(np.linalg.norm(axis))
    along = axis / length if length > 1e-9 else np.array([0.0, 0.0, -1.0])
    helper = np.array([1.0, 0.0, 0.0]) if abs(along[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    side = np.cross(along, helper)
    side /= np.linalg.norm(side)
    up = np.cross(along, side)
    frame = np.stack([side, up, along], axis=1)  # unit-box x, y, z -> world
    centre = 0.5 * (start + end)
    scale = np.array([half_width, half_width, max(0.5 * length, half_width)])
    corners, normals = [], []
    for normal, quad in _FACES:
        for corner in quad:
            corners.append(centre + frame @ (np.asarray(corner, float) * scale))
            normals.append(frame @ np.asarray(normal, float))
    return np.array(corners), np.array(normals)


def _box_indices(count: int) -> np.ndarray:
    quad = np.array([0, 1, 2, 0, 2, 3])
    faces = np.arange(6 * count)[:, None] * 4 + quad[None, :]
    return faces.ravel().astype(np.uint32)


def gltf_motion(
    skeleton: Skeleton, positions: np.ndarray, rotations: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Every joint's local translation ``(T, S, 3)`` and rotation ``(T, S, 4)`` (xyzw), glTF axes.

    Args:
        skeleton: The avatar's skeleton.
        positions: ``(T, S, 3)`` world segment origins, m.
        rotations: ``(T, S, 3, 3)`` world segment rotations.
    """
    to_gltf = WORLD_TO_GLTF
    world_positions = positions @ to_gltf.T
    world_rotations = to_gltf @ rotations @ to_gltf.T
    translation = np.empty_like(world_positions)
    local = np.empty_like(world_rotations)
    for k, parent in enumerate(skeleton.parents):
        if parent < 0:
            translation[:, k] = world_positions[:, k]
            local[:, k] = world_rotations[:, k]
            continue
        parent_rotation = world_rotations[:, parent]
        translation[:, k] = np.einsum(
            "tji,tj->ti", parent_rotation, world_positions[:, k] - world_positions[:, parent]
        )
        local[:, k] = np.swapaxes(parent_rotation, 1, 2) @ world_rotations[:, k]
    wxyz = quaternion_from_matrix(local)
    # one hemisphere along time, so that interpolating two ticks never turns the long way
    flips = np.cumsum(np.sum(wxyz[1:] * wxyz[:-1], axis=-1) < 0.0, axis=0) % 2
    wxyz[1:] *= np.where(flips[..., None] == 1, -1.0, 1.0)
    return translation, np.concatenate([wxyz[..., 1:], wxyz[..., :1]], axis=-1)


class _Buffer:
    """The binary chunk, its buffer views and accessors, as they are appended."""

    def __init__(self) -> None:
        self.data = bytearray()
        self.views: list[dict[str, Any]] = []
        self.accessors: list[dict[str, Any]] = []

    def add(
        self,
        array: np.ndarray,
        kind: str,
        component: int,
        target: int | None = None,
        bounds: bool = False,
    ) -> int:
        """Append ``array`` (one accessor, one view); its accessor index."""
        while len(self.data) % 4:
            self.data.append(0)
        raw = np.ascontiguousarray(array).tobytes()
        view: dict[str, Any] = {"buffer": 0, "byteOffset": len(self.data), "byteLength": len(raw)}
        if target is not None:
            view["target"] = target
        self.data += raw
        self.views.append(view)
        count = len(array)
        accessor: dict[str, Any] = {
            "bufferView": len(self.views) - 1,
            "componentType": component,
            "count": count,
            "type": kind,
        }
        if bounds:
            flat = np.asarray(array, float).reshape(count, -1)
            accessor["min"] = flat.min(axis=0).tolist()
            accessor["max"] = flat.max(axis=0).tolist()
        self.accessors.append(accessor)
        return len(self.accessors) - 1


def gltf_document(
    skeleton: Skeleton,
    poses: Sequence[Any] | tuple[np.ndarray, np.ndarray],
    frame_time_s: float,
    name: str = "footfall avatar",
) -> tuple[dict[str, Any], bytes]:
    """The glTF JSON and its binary buffer for a run (see the module docstring).

    Raises:
        ValueError: For a frame time that is not positive, or poses that do not
            match the skeleton.
    """
    if not frame_time_s > 0.0:
        raise ValueError(f"frame_time_s: expected > 0, got {frame_time_s}")
    count = len(skeleton.segment_names)
    positions, rotations = _pose_arrays(poses, count)
    translation, rotation = gltf_motion(skeleton, positions, rotations)
    frames = len(positions)
    buffer = _Buffer()
    # the mesh, in the first frame's pose (the bind pose), glTF axes
    corners, normals, joints = [], [], []
    distal = np.asarray(skeleton.distal_offsets, float).reshape(count, 3)
    radii = np.asarray(skeleton.radii, float)
    for k in range(count):
        start = positions[0, k]
        end = start + rotations[0, k] @ distal[k]
        box, box_normals = _box(start, end, max(float(radii[k]), _MIN_HALF_WIDTH_M))
        corners.append(box @ WORLD_TO_GLTF.T)
        normals.append(box_normals @ WORLD_TO_GLTF.T)
        joints.append(np.full(len(box), k))
    vertices = np.concatenate(corners).astype(np.float32)
    attributes = {
        "POSITION": buffer.add(vertices, "VEC3", _FLOAT, _ARRAY_BUFFER, bounds=True),
        "NORMAL": buffer.add(
            np.concatenate(normals).astype(np.float32), "VEC3", _FLOAT, _ARRAY_BUFFER
        ),
        "JOINTS_0": buffer.add(
            np.stack([np.concatenate(joints), *([np.zeros(len(vertices), int)] * 3)], axis=1)
            .astype(np.uint16),
            "VEC4", _UNSIGNED_SHORT, _ARRAY_BUFFER,
        ),  # fmt: skip
        "WEIGHTS_0": buffer.add(
            np.tile(np.array([1.0, 0.0, 0.0, 0.0], np.float32), (len(vertices), 1)),
            "VEC4", _FLOAT, _ARRAY_BUFFER,
        ),  # fmt: skip
    }
    indices = buffer.add(_box_indices(count), "SCALAR", _UNSIGNED_INT, _ELEMENT_ARRAY_BUFFER)
    # joints: the bind pose's global transforms, inverted
    bind = np.zeros((count, 4, 4))
    bind[:, :3, :3] = WORLD_TO_GLTF @ rotations[0] @ WORLD_TO_GLTF.T
    bind[:, :3, 3] = positions[0] @ WORLD_TO_GLTF.T
    bind[:, 3, 3] = 1.0
    inverse_bind = np.linalg.inv(bind).transpose(0, 2, 1)  # glTF matrices are column-major
    inverse_bind_accessor = buffer.add(inverse_bind.astype(np.float32), "MAT4", _FLOAT)
    times = np.arange(frames, dtype=np.float32) * np.float32(frame_time_s)
    time_accessor = buffer.add(times, "SCALAR", _FLOAT, bounds=True)
    nodes: list[dict[str, Any]] = []
    for k, segment in enumerate(skeleton.segment_names):
        node: dict[str, Any] = {
            "name": segment,
            "translation": translation[0, k].tolist(),
            "rotation": rotation[0, k].tolist(),
        }
        children = [c for c, parent in enumerate(skeleton.parents) if parent == k]
        if children:
            node["children"] = children
        nodes.append(node)
    root = int(next(k for k, parent in enumerate(skeleton.parents) if parent < 0))
    nodes.append({"name": name, "mesh": 0, "skin": 0})
    samplers, channels = [], []
    for k in range(count):
        for path, values, kind in (
            ("translation", translation[:, k], "VEC3"),
            ("rotation", rotation[:, k], "VEC4"),
        ):
            output = buffer.add(values.astype(np.float32), kind, _FLOAT)
            samplers.append({"input": time_accessor, "output": output, "interpolation": "LINEAR"})
            channels.append({"sampler": len(samplers) - 1, "target": {"node": k, "path": path}})
    document: dict[str, Any] = {
        "asset": {"version": "2.0", "generator": "footfall"},
        "scene": 0,
        "scenes": [{"name": name, "nodes": [root, count]}],
        "nodes": nodes,
        "meshes": [
            {
                "name": name,
                "primitives": [{"attributes": attributes, "indices": indices, "mode": 4}],
            }
        ],
        "skins": [
            {
                "name": name,
                "joints": list(range(count)),
                "skeleton": root,
                "inverseBindMatrices": inverse_bind_accessor,
            }
        ],
        "animations": [{"name": "run", "samplers": samplers, "channels": channels}],
        "accessors": buffer.accessors,
        "bufferViews": buffer.views,
        "buffers": [{"byteLength": len(buffer.data)}],
    }
    return document, bytes(buffer.data)


def write_gltf(
    path: str | Path,
    skeleton: Skeleton,
    poses: Sequence[Any] | tuple[np.ndarray, np.ndarray],
    frame_time_s: float,
) -> Path:
    """Write a run as one ``.glb`` file (binary glTF 2.0); the path written."""
    document, binary = gltf_document(skeleton, poses, frame_time_s, name=Path(path).stem)
    text = json.dumps(document, separators=(",", ":")).encode()
    text += b" " * (-len(text) % 4)
    binary += b"\x00" * (-len(binary) % 4)
    length = 12 + 8 + len(text) + 8 + len(binary)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("wb") as out:
        out.write(struct.pack("<4sII", b"glTF", 2, length))
        out.write(struct.pack("<I4s", len(text), b"JSON") + text)
        out.write(struct.pack("<I4s", len(binary), b"BIN\x00") + binary)
    return path
