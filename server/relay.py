"""A relay: the master's scene republished, so that many viewers do not load the master.

An XSUB socket connects to the upstream scene port (the master's, or another
relay's: relays chain) and an XPUB socket binds the relay's own scene port;
ZeroMQ's steerable proxy forwards between them in C, in a thread of its own:
scenes and update batches down, every viewer's (un)subscription up
(``XPUB_VERBOSER``, so the master sees each new viewer and sends every skeleton
with its next full scene: a late joiner behind a relay gets the whole scene
at once). The master sends each message once per relay, whatever the number
of viewers behind it.

With CURVE the relay is a viewer of its upstream (a pair allow-listed in the
upstream's ``authorized-viewers/``) and a server to its own viewers (the keys
folder's server pair and ``authorized-viewers/``): viewers use the same
folder for a relay as for the master.
"""

from __future__ import annotations

import logging
import struct
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import zmq
from zmq.auth.thread import ThreadAuthenticator

from footfall.server import transport

logger = logging.getLogger("footfall.relay")

STATISTICS_FIELDS = (
    "upstream_messages_in",
    "upstream_bytes_in",
    "upstream_messages_out",
    "upstream_bytes_out",
    "viewer_messages_in",
    "viewer_bytes_in",
    "viewer_messages_out",
    "viewer_bytes_out",
)
"""The proxy's counters (``zmq_proxy_steerable`` STATISTICS) of message parts (a scene
is two: topic and payload), in its order:
messages and bytes received from / sent to the upstream (scenes in,
subscriptions out) and the viewers (subscriptions in, scenes out)."""


@dataclass(frozen=True)
class RelayConfig:
    """How a relay runs.

    Attributes:
        upstream: The master (or relay) to subscribe to.
        bind_host: Interface the relay's viewers connect to.
        port: Base port; viewers connect to ``port + 1`` (as to a master),
            so ``footfall viewer --server HOST:PORT`` works for either.
        curve_dir: ``footfall keys`` folder; ``None`` runs unauthenticated.
        key_name: The viewer pair the relay presents upstream.
        high_water_mark: Messages queued per viewer (and from upstream)
            before dropping: a slow viewer loses scenes, the others do not.
    """

    upstream: transport.ServerAddress
    bind_host: str = transport.DEFAULT_HOST
    port: int = transport.DEFAULT_PORT + 10
    curve_dir: Path | None = None
    key_name: str = transport.DEFAULT_VIEWER_KEY
    high_water_mark: int = 100

    def __post_init__(self) -> None:
        """Check the port and queue length; ValueError names the parameter."""
        if not 1 <= self.port <= 65535 - transport.SCENE_PORT_OFFSET:
            raise ValueError(f"port: expected 1..65534, got {self.port}")
        if self.high_water_mark < 1:
            raise ValueError(f"high_water_mark: expected >= 1, got {self.high_water_mark}")


class Relay:
    """Forwards one upstream scene to many viewers (start with ``start``, stop with ``close``).

    Args:
        config: How to run.
        context: ZeroMQ context (a new one when ``None``).

    Raises:
        ValueError: When the CURVE folder lacks a key the relay needs.
        zmq.ZMQError: When the scene port cannot be bound.
    """

    def __init__(self, config: RelayConfig, context: zmq.Context | None = None) -> None:
        self.config = config
        self._own_context = context is None
        self.context = context or zmq.Context()
        self._authenticator: ThreadAuthenticator | None = None
        self._thread: threading.Thread | None = None
        self._sockets: list[zmq.Socket] = []
        self.started_s = time.monotonic()
        try:
            self._open(config)
        except BaseException:
            self.close()
            raise

    def _socket(self, kind: int) -> zmq.Socket:
        socket = self.context.socket(kind)
        socket.setsockopt(zmq.LINGER, 0)
        self._sockets.append(socket)
        return socket

    def _open(self, config: RelayConfig) -> None:
        client_keys = server_keys = None
        if config.curve_dir is not None:
            client_keys = transport.load_client_keys(config.curve_dir, config.key_name)
            server_keys = transport.load_server_keys(config.curve_dir)
            self._authenticator, self.allow_list = transport.start_authenticator(
                self.context, server_keys
            )
        self.upstream = self._socket(zmq.XSUB)
        self.upstream.setsockopt(zmq.RCVHWM, config.high_water_mark)
        self.upstream.setsockopt(zmq.MAXMSGSIZE, 64 * 1024 * 1024)
        self.upstream.setsockopt(zmq.RECONNECT_IVL, 100)
        self.upstream.setsockopt(zmq.RECONNECT_IVL_MAX, 1000)
        if client_keys is not None:
            transport.apply_client_curve(self.upstream, client_keys)
        transport.prepare_socket(self.upstream, config.upstream.scene)
        self.upstream.connect(config.upstream.scene)
        self.downstream = self._socket(zmq.XPUB)
        self.downstream.setsockopt(zmq.SNDHWM, config.high_water_mark)
        self.downstream.setsockopt(zmq.XPUB_VERBOSER, 1)  # every (un)subscription goes up
        self.downstream.setsockopt(zmq.MAXMSGSIZE, 1024)
        if server_keys is not None:
            transport.apply_server_curve(self.downstream, server_keys, transport.VIEWERS_DOMAIN)
        scene_port = config.port + transport.SCENE_PORT_OFFSET
        endpoint = transport.tcp_endpoint(config.bind_host, scene_port)
        transport.prepare_socket(self.downstream, endpoint)
        self.downstream.bind(endpoint)
        self.endpoint = endpoint
        name = f"inproc://footfall-relay-{id(self)}"
        self._steer = self._socket(zmq.PAIR)
        self._steer.bind(name)
        self._proxy_control = self._socket(zmq.PAIR)
        self._proxy_control.connect(name)

    def start(self) -> None:
        """Forward in a thread of its own (C code: no Python per message)."""
        self._thread = threading.Thread(
            target=self._forward, name="footfall-relay-proxy", daemon=True
        )
        self._thread.start()

    def _forward(self) -> None:
        try:
            zmq.proxy_steerable(self.downstream, self.upstream, None, self._proxy_control)
        except zmq.ContextTerminated:  # pragma: no cover - closed from outside
            pass

    def statistics(self, timeout_s: float = 1.0) -> dict[str, int] | None:
        """The proxy's counters (``STATISTICS_FIELDS``); ``None`` if it does not answer."""
        if self._thread is None or not self._thread.is_alive():
            return None
        self._steer.send(b"STATISTICS")
        if not self._steer.poll(int(timeout_s * 1000), zmq.POLLIN):
            return None
        frames = self._steer.recv_multipart()
        values = [struct.unpack("=Q", frame)[0] for frame in frames]
        # zmq_proxy_steerable reports the frontend (viewers) first, then the backend
        viewers, upstream = values[:4], values[4:8]
        return dict(zip(STATISTICS_FIELDS, (*upstream, *viewers), strict=True))

    def close(self) -> None:
        """Stop forwarding and release sockets and the CURVE handler (idempotent)."""
        if self._thread is not None and self._thread.is_alive():
            try:
                self._steer.send(b"TERMINATE")
            except zmq.ZMQError:
                pass
            self._thread.join(timeout=5)
        self._thread = None
        for socket in self._sockets:
            socket.close(linger=0)
        self._sockets.clear()
        if self._authenticator is not None:
            self._authenticator.stop()
            self._authenticator = None
        if self._own_context:
            self._own_context = False
            self.context.destroy(linger=0)
