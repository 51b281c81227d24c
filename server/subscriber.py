"""``SceneSubscriber``: a viewer's live view of a server's scene.

Connects a SUB socket to the server's scene endpoint (``footfall.server.transport``),
merges full scenes and (optionally) update batches with
``footfall.server.assembly.SceneAssembler`` and hands out the latest complete
``SceneState``, skeletons included. Never blocks longer than asked; a slow
caller just skips intermediate scenes (bounded receive queue).

Example::

    with SceneSubscriber() as subscriber:          # tcp://127.0.0.1:5571
        while True:
            scene = subscriber.poll(0.1)
            if scene is not None:
                draw(scene)
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable
from pathlib import Path

import zmq
from google.protobuf.message import DecodeError

from footfall.proto.footfall.v1 import footfall_pb2 as pb
from footfall.server import transport
from footfall.server.assembly import SceneAssembler
from footfall.state import SceneState

logger = logging.getLogger(__name__)

CONNECTED_TIMEOUT_S = 1.0
"""Silence after which ``connected`` turns false (the server sends full
scenes at its scene rate, 60 Hz by default)."""


class SceneSubscriber:
    """Receives a server's (or a replay's) scene stream.

    Args:
        address: Scene endpoint ``tcp://HOST:PORT`` (the server's base port
            + 1), or a ``HOST[:BASEPORT]`` server spec; ``None`` is this
            machine's default server.
        curve_dir: ``footfall keys`` folder holding ``server.key`` and the viewer
            pair ``key_name``; ``None`` for a server without CURVE.
        updates: Also merge the server's update batches (lowest latency, more
            CPU); by default only the fixed-rate full scenes.
        context: ZeroMQ context (the process-wide instance when ``None``).
        key_name: The viewer pair to present (``footfall keys DIR --viewer NAME``).
        on_state: Called with every state received, its message's
            ``server_time_s`` and the wall-clock receipt time (latency figures).

    Raises:
        ValueError: For a malformed address or an unusable CURVE folder.
    """

    def __init__(
        self,
        address: str | None = None,
        curve_dir: Path | str | None = None,
        *,
        updates: bool = False,
        context: zmq.Context | None = None,
        key_name: str = transport.DEFAULT_VIEWER_KEY,
        on_state: Callable[[pb.AvatarStateView, float, float], None] | None = None,
    ) -> None:
        self.address = transport.parse_scene_address(address)
        keys = None if curve_dir is None else transport.load_client_keys(
            Path(curve_dir), key_name
        )
        self._socket = (context or zmq.Context.instance()).socket(zmq.SUB)
        self._socket.setsockopt(zmq.LINGER, 0)
        self._socket.setsockopt(zmq.RCVHWM, 256)
        self._socket.setsockopt(zmq.MAXMSGSIZE, 64 * 1024 * 1024)
        self._socket.setsockopt(zmq.RECONNECT_IVL, 100)
        self._socket.setsockopt(zmq.RECONNECT_IVL_MAX, 1000)
        if keys is not None:
            transport.apply_client_curve(self._socket, keys)
        self._socket.setsockopt(zmq.SUBSCRIBE, transport.SCENE_TOPIC)
        if updates:
            self._socket.setsockopt(zmq.SUBSCRIBE, transport.UPDATE_TOPIC)
        try:
            transport.prepare_socket(self._socket, self.address)
            self._socket.connect(self.address)
        except zmq.ZMQError as error:
            self._socket.close(linger=0)
            raise ValueError(f"address: cannot connect to {self.address!r}: {error}") from None
        self._receipt_s = 0.0
        self._assembler = SceneAssembler(
            None
            if on_state is None
            else lambda state, server_s: on_state(state, server_s, self._receipt_s)  # type: ignore[arg-type]
        )
        self._last_receipt_s = -1e9
        self._bad_messages = 0
        self.messages = 0

    @property
    def connected(self) -> bool:
        """Whether a scene message arrived within ``CONNECTED_TIMEOUT_S``."""
        return time.monotonic() - self._last_receipt_s <= CONNECTED_TIMEOUT_S

    def _handle(self, frames: list[bytes]) -> None:
        self._last_receipt_s = time.monotonic()
        self._receipt_s = time.time()
        self.messages += 1
        message = pb.SceneStateView()
        try:
            if len(frames) != 2:
                raise ValueError(f"expected 2 frames, got {len(frames)}")
            message.ParseFromString(frames[1])
            self._assembler.add(message)
        except (DecodeError, ValueError) as error:
            self._bad_messages += 1
            if self._bad_messages == 1:
                logger.warning("ignored a bad scene message from %s: %s", self.address, error)

    def poll(self, timeout_s: float = 0.0) -> SceneState | None:
        """The latest complete scene if anything new arrived, else ``None``.

        Waits up to ``timeout_s`` for the first message, then takes every
        message already queued (a bounded number) and merges them.

        Args:
            timeout_s: Longest wait, in s (0 = do not wait).

        Returns:
            The merged scene (``removed`` = users gone since the previous
            returned scene), or ``None`` when nothing new came in time or no
            full scene has arrived yet.
        """
        if not 0 <= timeout_s < math.inf:
            raise ValueError(f"timeout_s: expected a finite value >= 0, got {timeout_s}")
        if self._socket.poll(int(timeout_s * 1000.0 + 0.999), zmq.POLLIN):
            for _ in range(10_000):
                try:
                    frames = self._socket.recv_multipart(zmq.NOBLOCK)
                except zmq.Again:
                    break
                self._handle(frames)
        if not self._assembler.changed:
            return None
        try:
            return self._assembler.scene()
        except ValueError as error:
            self._bad_messages += 1
            logger.warning("ignored an undecodable scene from %s: %s", self.address, error)
            return None

    def close(self) -> None:
        """Close the socket (idempotent)."""
        self._socket.close(linger=0)

    def __enter__(self) -> SceneSubscriber:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
