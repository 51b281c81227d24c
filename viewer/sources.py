"""Where the viewer's scenes come from: a live server, a scene recording, a result.

Two kinds of source, one small interface each:

- ``LiveSource`` wraps ``footfall.server.subscriber.SceneSubscriber``: ``poll`` gives
  the newest scene when one arrived, ``connected`` says whether the server is
  there (ZeroMQ reconnects by itself when it comes back).
- ``FileSource`` plays a file along its own clock: a scene recording
  (``footfall server --record``, read by ``footfall.server.recording.read_scenes``) or
  a ``footfall reconstruct`` result (``.npz``, read by
  ``footfall.evaluation.result.result_scenes`` and played on its tracking clock).
  ``scene_at(t)`` is the last scene at or before ``t`` seconds after the first
  one; the file is read lazily, scene by scene, and read again from the start
  for a rewind.

``open_file`` tells the two file kinds apart and reports a bad file as a
``ValueError`` with a message for the command line.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import replace
from pathlib import Path

from footfall.latency import LatencyTracker
from footfall.state import SceneState

RESULT_SUFFIX = ".npz"


class LiveSource:
    """Scenes of a running server (or of ``footfall replay``).

    Args:
        server: ``HOST[:PORT]`` (the server's base port) or ``tcp://HOST:PORT``
            of its scene endpoint; None for this machine's default server.
        curve_dir: ``footfall keys`` folder for a CURVE server, or None.
        key_name: The viewer pair of ``curve_dir`` to present.
        tracker: Told of every state received (motion-to-photon figures).

    The server's update batches are merged too: a state is drawn with the next
    frame after it reached the server, not after the next full scene.
    """

    live = True

    def __init__(
        self,
        server: str | None = None,
        curve_dir: Path | None = None,
        key_name: str = "viewer",
        tracker: LatencyTracker | None = None,
    ):
        from footfall.server.subscriber import (
            SceneSubscriber,  # imported here: ZeroMQ only when live
        )

        self.tracker = tracker
        self._subscriber = SceneSubscriber(
            server, curve_dir, key_name=key_name, updates=True,
            on_state=None if tracker is None else tracker.observe,
        )  # fmt: skip
        self.name = self._subscriber.address
        self.latest: SceneState | None = None

    @property
    def connected(self) -> bool:
        """Whether the server was heard from within the last second."""
        return bool(self._subscriber.connected)

    def poll(self, timeout_s: float = 0.0) -> SceneState | None:
        """The newest scene if one arrived within ``timeout_s``, else None."""
        scene = self._subscriber.poll(timeout_s)
        if scene is not None:
            self.latest = scene
        return scene

    def close(self) -> None:
        """Close the socket."""
        self._subscriber.close()


class FileSource:
    """A file of scenes played along its own time axis.

    Args:
        name: What to call the source (the file name).
        open_scenes: Opens the file again and yields its scenes in time order.
    """

    live = False
    connected = None

    def __init__(self, name: str, open_scenes: Callable[[], Iterator[SceneState]]):
        self.name = name
        self._open = open_scenes
        self._iterator: Iterator[SceneState] = iter(())
        self._current: SceneState | None = None
        self._next: SceneState | None = None
        self.start_time_s = 0.0
        self.finished = False
        self._rewind()
        if self._next is None:
            raise ValueError(f"{name}: the file holds no scene")
        self.start_time_s = self._next.server_time_s

    def _rewind(self) -> None:
        self._iterator = self._open()
        self._current = None
        self._next = next(self._iterator, None)
        self.finished = self._next is None

    def scene_at(self, time_s: float) -> SceneState:
        """The last scene at or before ``time_s`` after the first scene (the first before it).

        Going back in time reads the file again from its start.
        """
        if self._current is not None and time_s < self._current.server_time_s - self.start_time_s:
            self._rewind()
        while self._next is not None and self._next.server_time_s - self.start_time_s <= time_s:
            self._current = self._next
            self._next = next(self._iterator, None)
        if self._next is None:
            self.finished = True
        if self._current is None:
            if self._next is None:  # pragma: no cover - the constructor saw a scene
                raise ValueError(f"{self.name}: the file holds no scene")
            return self._next
        return self._current

    def duration_s(self) -> float:
        """Time from the first to the last scene, s (reads the whole file once)."""
        last = self.start_time_s
        for scene in self._open():
            last = scene.server_time_s
        return max(0.0, last - self.start_time_s)

    def close(self) -> None:
        """Drop the open reader."""
        self._iterator = iter(())


def open_file(path: Path) -> FileSource:
    """A ``FileSource`` for a scene recording or a reconstruct result (``.npz``).

    Raises:
        ValueError: When the file is missing or is neither kind, saying so.
    """
    if not path.is_file():
        raise ValueError(f"{path}: no such file")
    if path.suffix.lower() == RESULT_SUFFIX:
        from footfall.evaluation.result import result_scenes

        def open_result() -> Iterator[SceneState]:
            # A reconstruct runs faster than real time: its send times are the
            # wall clock of the computation, so play it on the tracking clock.
            for scene in result_scenes(path):
                times = [avatar.tracking_time_s for avatar in scene.avatars.values()]
                yield replace(scene, server_time_s=min(times)) if times else scene

        return FileSource(path.name, open_result)
    from footfall.server.recording import read_header, read_scenes

    read_header(path)  # a clear ValueError for a file that is not a recording

    def open_recording() -> Iterator[SceneState]:
        return read_scenes(path)

    return FileSource(path.name, open_recording)
