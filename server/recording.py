"""Scene recordings: a header, then full scenes, length-delimited protobuf.

File layout: a varint-length-prefixed ``RecordingHeader`` (magic
``"footfall-scene-recording"``, schema ``"footfall.v1"``, schema version 1),
then one varint-length-prefixed ``SceneState`` per full scene in publishing
order. Skeletons appear in the first scene that shows an avatar (and on
keyframes); ``read_scenes`` carries them forward so each scene it yields is
complete.
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from pathlib import Path
from typing import BinaryIO

from google.protobuf.message import DecodeError

from footfall.proto.footfall.v1 import footfall_pb2 as pb
from footfall.server import codec, wire
from footfall.server.assembly import SceneAssembler
from footfall.state import SceneState, Skeleton

MAGIC = "footfall-scene-recording"
SCHEMA_VERSION = 1


class SceneRecorder:
    """Writes a scene recording.

    Args:
        path: File to create (replaced if it exists).
        producer: Who wrote it, stored in the header.

    Raises:
        ValueError: When the file cannot be created.
    """

    def __init__(self, path: Path | str, producer: str = "footfall") -> None:
        self.path = Path(path)
        try:
            self._file = self.path.open("wb")
        except OSError as error:
            raise ValueError(f"record: cannot create {self.path}: {error.strerror}") from None
        header = pb.RecordingHeader(
            magic=MAGIC,
            schema=codec.SCHEMA,
            schema_version=SCHEMA_VERSION,
            created_time_s=time.time(),
            producer=producer,
        )
        wire.write_delimited(self._file, header.SerializeToString())
        self._file.flush()
        self._written: dict[str, Skeleton] = {}
        self.scenes = 0

    def write(self, scene: SceneState) -> None:
        """Append one scene (skeletons written when new or changed)."""
        message = codec.scene_to_proto(scene, include_skeletons=False)
        for user, skeleton in scene.skeletons.items():
            if self._written.get(user) is not skeleton:
                session_id = scene.avatars[user].session_id if user in scene.avatars else ""
                codec.skeleton_to_proto(skeleton, user, session_id, message.skeletons.add())
                self._written[user] = skeleton
        for user in list(self._written):
            if user not in scene.skeletons:
                del self._written[user]
        self.write_bytes(message.SerializeToString())

    def write_bytes(self, scene: bytes) -> None:
        """Append one already-encoded full ``SceneState``."""
        wire.write_delimited(self._file, scene)
        self._file.flush()
        self.scenes += 1

    def close(self) -> None:
        """Close the file."""
        self._file.close()

    def __enter__(self) -> SceneRecorder:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def read_header(path: Path | str) -> pb.RecordingHeader:
    """The header of a recording.

    Raises:
        ValueError: When the file is missing, not a recording, or of another schema.
    """
    header, stream, _ = _open(Path(path))
    stream.close()
    return header


def _open(path: Path) -> tuple[pb.RecordingHeader, BinaryIO, Iterator[bytes]]:
    """Header, open file and its remaining records; the caller closes the file."""
    try:
        stream = path.open("rb")
    except OSError as error:
        raise ValueError(f"recording: cannot open {path}: {error.strerror}") from None
    records = wire.read_delimited(stream)
    try:
        first = next(records, None)
        header = pb.RecordingHeader()
        if first is None:
            raise ValueError(f"recording: {path} is empty")
        header.ParseFromString(first)
    except (ValueError, DecodeError) as error:
        stream.close()
        raise ValueError(f"recording: {path} is not a Footfall scene recording ({error})") from None
    if header.magic != MAGIC:
        stream.close()
        raise ValueError(
            f"recording: {path} is not a Footfall scene recording "
            f"(expected magic {MAGIC!r}, got {header.magic!r})"
        )
    if header.schema != codec.SCHEMA or header.schema_version != SCHEMA_VERSION:
        stream.close()
        raise ValueError(
            f"recording: {path} has schema {header.schema} version {header.schema_version}, "
            f"this build reads {codec.SCHEMA} version {SCHEMA_VERSION}"
        )
    return header, stream, records


def read_scene_messages(path: Path | str) -> Iterator[pb.SceneState]:
    """The recorded ``SceneState`` messages, as stored (skeletons not carried forward).

    Raises:
        ValueError: For a file that is not a recording, or a damaged record.
    """
    _, stream, records = _open(Path(path))
    with stream:
        for index, record in enumerate(records):
            message = pb.SceneState()
            try:
                message.ParseFromString(record)
            except DecodeError:
                raise ValueError(f"recording: {path}: scene {index} is damaged") from None
            yield message


def read_scenes(path: Path | str) -> Iterator[SceneState]:
    """Every recorded scene, complete (skeletons included), in order.

    Raises:
        ValueError: For a file that is not a recording, or a damaged record.
    """
    assembler = SceneAssembler()
    for message in read_scene_messages(path):
        assembler.add(message)
        scene = assembler.scene()
        if scene is not None:
            yield scene
