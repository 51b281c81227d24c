"""``Publisher``: one client's avatar states to the master server, never blocking.

A DEALER socket connected to the server's ingest endpoint
(``footfall.server.transport``), with ``IMMEDIATE`` set: while the server is down no
message is queued and ``publish`` drops the state at once (counted in
``dropped``); ZeroMQ reconnects by itself every 0.1-1 s, and on every
(re)connection the skeleton is sent again, as it is whenever the server asks
for it (``SkeletonRequest``). The publisher stamps ``send_time_s`` with the
wall clock at the moment of sending. ZMTP heartbeats replace a connection
that went silent without closing (``HEARTBEAT_TIMEOUT_MS``).
"""

from __future__ import annotations

import logging
import time
from pathlib import Path

import zmq
from google.protobuf.message import DecodeError
from zmq.utils.monitor import recv_monitor_message

from footfall.proto.footfall.v1 import footfall_pb2 as pb
from footfall.server import codec, transport
from footfall.state import AvatarState, Skeleton

logger = logging.getLogger(__name__)

HEARTBEAT_INTERVAL_MS = 500
"""How often the client pings the server when nothing else is heard, in ms."""
HEARTBEAT_TIMEOUT_MS = 2000
"""Silence after a ping that ends the connection (then ZeroMQ reconnects), in ms."""


class Publisher:
    """Publishes one avatar's states.

    Args:
        server: ``HOST[:PORT]`` of the server (base port), a
            ``footfall.server.transport.ServerAddress``, or ``None`` for this machine.
        skeleton: The avatar's skeleton (sent on join and on request).
        curve_dir: ``footfall keys`` folder with ``server.key`` and
            ``client.key_secret``; ``None`` for a server without CURVE.
        context: ZeroMQ context (the process-wide instance when ``None``).
        key_name: Name of the client pair in ``curve_dir``.

    Raises:
        ValueError: For a malformed server address or unusable CURVE keys.
    """

    def __init__(
        self,
        server: str | transport.ServerAddress | None,
        skeleton: Skeleton,
        curve_dir: Path | str | None = None,
        *,
        context: zmq.Context | None = None,
        key_name: str = "client",
    ) -> None:
        address = server if isinstance(server, transport.ServerAddress) else None
        self.address = address or transport.parse_server(server)  # type: ignore[arg-type]
        self.skeleton = skeleton
        keys = None if curve_dir is None else transport.load_client_keys(Path(curve_dir), key_name)
        context = context or zmq.Context.instance()
        socket = context.socket(zmq.DEALER)
        socket.setsockopt(zmq.LINGER, 0)
        socket.setsockopt(zmq.IMMEDIATE, 1)
        socket.setsockopt(zmq.SNDHWM, 64)
        socket.setsockopt(zmq.RCVHWM, 64)
        socket.setsockopt(zmq.RECONNECT_IVL, 100)
        socket.setsockopt(zmq.RECONNECT_IVL_MAX, 1000)
        socket.setsockopt(zmq.MAXMSGSIZE, 1024 * 1024)
        # ZMTP heartbeats: a connection that goes silent (a cable pulled, a
        # container cut off the network: no FIN, no RST) is dropped after
        # HEARTBEAT_TIMEOUT_MS and replaced by a fresh one, instead of
        # swallowing states until TCP gives up many minutes later.
        socket.setsockopt(zmq.HEARTBEAT_IVL, HEARTBEAT_INTERVAL_MS)
        socket.setsockopt(zmq.HEARTBEAT_TIMEOUT, HEARTBEAT_TIMEOUT_MS)
        if keys is not None:
            transport.apply_client_curve(socket, keys)
        self._monitor = socket.get_monitor_socket(
            zmq.EVENT_HANDSHAKE_SUCCEEDED
            | zmq.EVENT_DISCONNECTED
            | zmq.EVENT_HANDSHAKE_FAILED_AUTH
            | zmq.EVENT_HANDSHAKE_FAILED_PROTOCOL
        )
        try:
            transport.prepare_socket(socket, self.address.ingest)
            socket.connect(self.address.ingest)
        except zmq.ZMQError as error:
            socket.disable_monitor()
            self._monitor.close(linger=0)
            socket.close(linger=0)
            raise ValueError(
                f"server: cannot connect to {self.address.ingest!r}: {error}"
            ) from None
        self._socket = socket
        self._user: str | None = None
        self._session_id: str | None = None
        self._skeleton_message: bytes | None = None
        self._skeleton_due = False
        self._message = pb.ClientMessage()
        self._warned: set[str] = set()
        self.connected = False
        self.sent = 0
        self.dropped = 0
        self.rejections: dict[str, int] = {}

    def _events(self) -> None:
        while True:
            try:
                event = recv_monitor_message(self._monitor, zmq.NOBLOCK)
            except zmq.Again:
                return
            kind = event["event"]
            if kind == zmq.EVENT_HANDSHAKE_SUCCEEDED:
                self.connected = True
                logger.info("connected to the server at %s", self.address.ingest)
                self._send_skeleton()
            elif kind == zmq.EVENT_DISCONNECTED:
                if self.connected:
                    logger.warning(
                        "lost the server at %s; keeping the avatar and reconnecting",
                        self.address.ingest,
                    )
                self.connected = False
            elif kind == zmq.EVENT_HANDSHAKE_FAILED_AUTH:
                self._warn_once(
                    "auth", "the server at %s refused our CURVE key", self.address.ingest
                )
            elif kind == zmq.EVENT_HANDSHAKE_FAILED_PROTOCOL:
                self._warn_once(
                    "protocol",
                    "handshake with %s failed (CURVE on one side only?)",
                    self.address.ingest,
                )

    def _warn_once(self, key: str, text: str, *args: object) -> None:
        if key not in self._warned:
            self._warned.add(key)
            logger.warning(text, *args)

    def _replies(self) -> None:
        for _ in range(64):
            try:
                payload = self._socket.recv(zmq.NOBLOCK)
            except zmq.Again:
                return
            reply = pb.ServerMessage()
            try:
                reply.ParseFromString(payload)
            except DecodeError:
                continue
            kind = reply.WhichOneof("body")
            if kind == "skeleton_request":
                self._send_skeleton()
            elif kind == "rejection":
                reason = reply.rejection.reason
                self.rejections[reason] = self.rejections.get(reason, 0) + 1
                self._warn_once(
                    f"rejection:{reason}",
                    "the server rejected our messages: %s (%s)",
                    reason,
                    reply.rejection.detail,
                )

    def _send(self, payload: bytes) -> bool:
        try:
            self._socket.send(payload, zmq.NOBLOCK)
        except zmq.Again:
            self.dropped += 1
            return False
        self.sent += 1
        return True

    def _send_skeleton(self) -> None:
        """Send the skeleton now; if ZeroMQ cannot take it, keep it due for the next send.

        The handshake event can be read before the new connection's pipe is
        attached to the socket (``IMMEDIATE`` then refuses the message): a
        skeleton dropped there would leave the server without it until it asks.
        While connected, ``publish`` and ``heartbeat`` retry a due skeleton first.
        """
        self._skeleton_due = True
        if self._user is None or self._session_id is None:
            return
        if self._skeleton_message is None:
            skeleton = codec.skeleton_to_proto(self.skeleton, self._user, self._session_id)
            self._skeleton_message = pb.ClientMessage(skeleton=skeleton).SerializeToString()
        self._skeleton_due = not self._send(self._skeleton_message)

    def publish(self, state: AvatarState) -> bool:
        """Send one state now (never blocks).

        Returns:
            Whether it was handed to ZeroMQ (``False``: no server connected,
            or the skeleton of this connection not out yet; the state was
            dropped).

        Raises:
            ValueError: When ``state`` changes user or session, or has a
                method/plan value outside the schema.
        """
        if self._user is None:
            self._user, self._session_id = state.user, state.session_id
            self._send_skeleton()
        elif (state.user, state.session_id) != (self._user, self._session_id):
            raise ValueError(
                f"state: expected user/session {self._user}/{self._session_id}, "
                f"got {state.user}/{state.session_id}"
            )
        self._events()
        self._replies()
        if self._skeleton_due and self.connected:
            self._send_skeleton()
        if self._skeleton_due:
            # no state before the skeleton of this connection: the pipe can attach
            # between a refused skeleton and the next send, before the handshake
            # event is read, and the state would then reach the server first
            self.dropped += 1
            return False
        message = self._message
        codec.state_to_proto(state, message.state)
        message.state.send_time_s = time.time()
        return self._send(message.SerializeToString())

    def heartbeat(self) -> bool:
        """Tell the server the session is alive without a new state."""
        self._events()
        self._replies()
        if self._user is None or self._session_id is None:
            return False
        if self._skeleton_due and self.connected:
            self._send_skeleton()
        if self._skeleton_due:  # as in ``publish``: nothing before the skeleton
            self.dropped += 1
            return False
        heartbeat = pb.Heartbeat(
            user=self._user, session_id=self._session_id, send_time_s=time.time()
        )
        return self._send(pb.ClientMessage(heartbeat=heartbeat).SerializeToString())

    def close(self) -> None:
        """Close the sockets (idempotent)."""
        if self._socket.closed:
            return
        self._socket.disable_monitor()
        self._monitor.close(linger=0)
        self._socket.close(linger=0)

    def __enter__(self) -> Publisher:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
