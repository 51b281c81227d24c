"""The master server process: sockets, the event loop, and what it counts.

One thread, one ``zmq.Poller`` over three sockets (``footfall.server.transport``):
ingest (ROUTER), scene (XPUB) and control (ROUTER). Each wake-up drains the
ingest socket, checks every message (``footfall.server.validation``), files accepted
ones into the ``footfall.server.scene.Scene`` and forwards them at once to viewers as
one ``update`` batch; every ``1 / scene_rate_hz`` it expires silent avatars
and publishes the full scene (``scene`` topic), with every skeleton when a
viewer has just subscribed and once per ``keyframe_interval_s``.

Nothing a client or viewer does can block it: sends are non-blocking with
small high-water marks (a slow viewer loses messages, it does not queue them
in the server), inbound frames are capped, and every failure of a message is
a counted rejection, never an exception out of the loop.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import zmq
from google.protobuf.message import DecodeError
from zmq.auth.thread import ThreadAuthenticator

from footfall.proto.footfall.v1 import footfall_pb2 as pb
from footfall.server import transport
from footfall.server.fairness import ConnectionBudget
from footfall.server.ingest import ScreenedState, compiled_screen, screened
from footfall.server.recording import SceneRecorder
from footfall.server.scene import Avatar, Scene, update_scene
from footfall.server.validation import (
    DEFAULT_LIMITS,
    Limits,
    RejectionLog,
    StateNumbers,
    Verdict,
    check_numbers,
    check_skeleton,
    check_state_structure,
)

logger = logging.getLogger("footfall.server")

_DRAIN_LIMIT = 256
"""Most ingest messages handled per wake-up before publishing again."""

_FLOOD = Verdict("flood", "more messages than one connection may send; dropped unread")
_BUDGET_IDLE_S = 10.0
"""Connections silent this long are forgotten by the ingest budget."""
_FLOOD_RUN = 16
"""A drain stops after this many over-budget messages in a row: the ROUTER
fair-queues its connections, so what is left is mostly flood, and reading it
now would cost the server the time it owes the other connections (their next
messages come first at the next wake-up, the flood stays queued in ZeroMQ
and, once its queue is full, in the flooder's TCP connection)."""

_NOBLOCK = int(zmq.NOBLOCK)
_SNDMORE = int(zmq.SNDMORE)
"""Plain ints: pyzmq turns an enum member back into an enum on every call."""


@dataclass(frozen=True)
class ServerConfig:
    """How the master server runs.

    Attributes:
        bind_host: Interface to listen on (``0.0.0.0`` for every interface).
        port: Base port (ingest); scene ``port + 1``, control ``port + 2``.
        scene_rate_hz: Full-scene publishing rate, in Hz.
        timeout_s: Silence after which an avatar is removed, in s.
        keyframe_interval_s: Period of full scenes carrying every skeleton, in s.
        max_message_bytes: Largest accepted client frame, in bytes.
        curve_dir: ``footfall keys`` folder; ``None`` runs unauthenticated.
        record_path: Scene recording file; ``None`` records nothing.
        viewer_high_water_mark: Messages queued per viewer before dropping.
        max_avatars: Most avatars at once; new users beyond are rejected.
        batch_interval_s: Least time between two ingest wake-ups, in s: under
            load, states that arrive meanwhile are handled and forwarded as one
            batch (fewer wake-ups and sends; adds at most this to latency).
        connection_rate_hz: Messages per second one connection may have handled
            on average (``footfall.server.fairness``); what it sends beyond is
            dropped unparsed and counted as ``flood``. A client sends one state
            per tick (at most 1000 Hz) and the odd heartbeat or skeleton.
        connection_burst: Messages one connection may send at once after a pause.
        limits: Plausibility bounds of ``footfall.server.validation``.
    """

    bind_host: str = transport.DEFAULT_HOST
    port: int = transport.DEFAULT_PORT
    scene_rate_hz: float = 60.0
    timeout_s: float = 1.0
    keyframe_interval_s: float = 1.0
    max_message_bytes: int = transport.MAX_MESSAGE_BYTES
    curve_dir: Path | None = None
    record_path: Path | None = None
    viewer_high_water_mark: int = 32
    batch_interval_s: float = 0.001
    max_avatars: int = 256
    connection_rate_hz: float = 1500.0
    connection_burst: float = 150.0
    limits: Limits = field(default=DEFAULT_LIMITS)

    def __post_init__(self) -> None:
        """Check every value; ValueError names the parameter."""
        if not 1 <= self.port <= 65535 - transport.CONTROL_PORT_OFFSET:
            raise ValueError(f"port: expected 1..65533, got {self.port}")
        for name in ("scene_rate_hz", "timeout_s", "keyframe_interval_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name}: expected a finite value > 0, got {value}")
        if self.scene_rate_hz > 1000:
            raise ValueError(f"scene_rate_hz: expected at most 1000, got {self.scene_rate_hz}")
        if not 1024 <= self.max_message_bytes <= transport.TRANSPORT_MAX_MESSAGE_BYTES:
            raise ValueError(
                f"max_message_bytes: expected 1024..{transport.TRANSPORT_MAX_MESSAGE_BYTES}, "
                f"got {self.max_message_bytes}"
            )
        if not 0.0 <= self.batch_interval_s <= 0.1:
            raise ValueError(f"batch_interval_s: expected 0..0.1, got {self.batch_interval_s}")
        if not (math.isfinite(self.connection_rate_hz) and self.connection_rate_hz >= 1.0):
            raise ValueError(
                f"connection_rate_hz: expected a finite rate >= 1, got {self.connection_rate_hz}"
            )
        if not (math.isfinite(self.connection_burst) and self.connection_burst >= 1.0):
            raise ValueError(
                f"connection_burst: expected a finite count >= 1, got {self.connection_burst}"
            )
        if self.max_avatars < 1:
            raise ValueError(f"max_avatars: expected >= 1, got {self.max_avatars}")
        if self.viewer_high_water_mark < 1:
            raise ValueError(
                f"viewer_high_water_mark: expected >= 1, got {self.viewer_high_water_mark}"
            )


def _source(identity: bytes, *names: str) -> str:
    """How logs name where a message came from: its connection, and user/session."""
    label = f"connection {identity[:8].hex()}"
    named = "/".join(name for name in names if name)
    return f"{label} ({named})" if named else label


class LatencyWindow:
    """The latest latencies (a ring buffer), in ms."""

    def __init__(self, size: int = 4096) -> None:
        self._values = np.zeros(size)
        self._count = 0

    def add(self, value_ms: float) -> None:
        """Record one latency."""
        self._values[self._count % self._values.size] = value_ms
        self._count += 1

    def stats(self) -> pb.LatencyStats:
        """Percentiles of the window."""
        values = self._values[: min(self._count, self._values.size)]
        if values.size == 0:
            return pb.LatencyStats(samples=0)
        p50, p99 = np.percentile(values, [50, 99])
        return pb.LatencyStats(
            samples=self._count, p50_ms=float(p50), p99_ms=float(p99), max_ms=float(values.max())
        )


class MasterServer:
    """Aggregates every client's avatar and publishes the scene to viewers.

    Args:
        config: How to run.
        context: ZeroMQ context (a new one when ``None``).

    Raises:
        ValueError: When the CURVE folder is unusable.
        zmq.ZMQError: When a port cannot be bound.
    """

    def __init__(self, config: ServerConfig, context: zmq.Context | None = None) -> None:
        self.config = config
        self._own_context = context is None
        self.context = context or zmq.Context()
        self.scene = Scene(timeout_s=config.timeout_s, max_avatars=config.max_avatars)
        self.rejections = RejectionLog(logger)
        self.latency = LatencyWindow()
        self.budget = ConnectionBudget(config.connection_rate_hz, config.connection_burst)
        self._fast_screen = compiled_screen(config.limits)
        """The compiled check of usual states; ``None``: every message takes the Python path."""
        self._flooders: set[bytes] = set()
        self.accepted = 0
        self.scenes_published = 0
        self.updates_published = 0
        self.stop_event = threading.Event()
        self._started_s = time.monotonic()
        self._authenticator: ThreadAuthenticator | None = None
        self._allow_list: transport.AllowList | None = None
        self._speakers: dict[str, str] = {}
        """With CURVE: an operator key (z85 text, ZeroMQ's User-Id) -> the user it speaks for."""
        self.recorder: SceneRecorder | None = None
        try:
            self._open(config)
        except BaseException:  # a bad record path or a busy port: release what was opened
            self.close()
            raise

    def _open(self, config: ServerConfig) -> None:
        """Keys, sockets, binds and the recording (``close`` releases whatever exists)."""
        keys = transport.load_server_keys(config.curve_dir) if config.curve_dir else None
        if keys is not None:
            self._authenticator, self._allow_list = transport.start_authenticator(
                self.context, keys
            )
            self._speakers = {key.decode(): name for key, name in keys.operators.items()}
        self.ingest = self._socket(zmq.ROUTER, keys, transport.CLIENTS_DOMAIN)
        self.ingest.setsockopt(zmq.MAXMSGSIZE, transport.TRANSPORT_MAX_MESSAGE_BYTES)
        # per connection: a flood left queued (see _FLOOD_RUN) stops at 1000 messages and
        # then waits in its own TCP connection; a client at 100 Hz queues 10 s in that room
        self.ingest.setsockopt(zmq.RCVHWM, 1000)
        self.ingest.setsockopt(zmq.SNDHWM, 100)
        self.publisher = self._socket(zmq.XPUB, keys, transport.VIEWERS_DOMAIN)
        self.publisher.setsockopt(zmq.SNDHWM, config.viewer_high_water_mark)
        self.publisher.setsockopt(zmq.XPUB_VERBOSER, 1)  # every (un)subscription
        self.viewers = 0
        self.update_subscribers = 0
        self.publisher.setsockopt(zmq.MAXMSGSIZE, 1024)
        self.control = self._socket(zmq.ROUTER, keys, transport.VIEWERS_DOMAIN)
        self.control.setsockopt(zmq.MAXMSGSIZE, 64 * 1024)
        self.control.setsockopt(zmq.SNDHWM, 100)
        host = config.bind_host
        for socket, offset in (
            (self.ingest, 0),
            (self.publisher, transport.SCENE_PORT_OFFSET),
            (self.control, transport.CONTROL_PORT_OFFSET),
        ):
            endpoint = transport.tcp_endpoint(host, config.port + offset)
            transport.prepare_socket(socket, endpoint)
            socket.bind(endpoint)
        self.recorder = SceneRecorder(config.record_path) if config.record_path else None
        self.curve = keys is not None

    def _socket(self, kind: int, keys: transport.ServerKeys | None, domain: str) -> zmq.Socket:
        socket = self.context.socket(kind)
        socket.setsockopt(zmq.LINGER, 0)
        if keys is not None:
            transport.apply_server_curve(socket, keys, domain)
        return socket

    # -- ingest ---------------------------------------------------------------

    def _reject(self, identity: bytes, source: str | bytes, verdict: Verdict, notify: bool) -> None:
        if isinstance(source, bytes):
            source = _source(source)
        if self.rejections.reject(source, verdict) and notify:
            reply = pb.ServerMessage(
                rejection=pb.Rejection(reason=verdict.reason, detail=verdict.detail)
            )
            self._send_client(identity, reply)

    def _send_client(self, identity: bytes, message: pb.ServerMessage) -> None:
        try:
            self.ingest.send_multipart([identity, message.SerializeToString()], zmq.NOBLOCK)
        except zmq.ZMQError:
            pass  # the client is gone or not reading: nothing to do

    def _screen(
        self, frames: list[bytes], now_s: float, speaker: str | None = None
    ) -> StateNumbers | None:
        """First phase for one ingest message: everything but the array numbers.

        Skeletons and heartbeats are handled here and then; a state that
        passes its structural checks is returned for the batched numbers check.
        With CURVE, ``speaker`` is the user the sending key speaks for: a
        message for any other user is refused as ``impersonation``.
        """
        identity = frames[0]
        if len(frames) != 2:
            size = sum(len(frame) for frame in frames[1:])
            if size > self.config.max_message_bytes:
                verdict = Verdict("oversized", f"{size} bytes > {self.config.max_message_bytes}")
            else:
                verdict = Verdict("multipart", f"{len(frames) - 1} frames, expected 1")
            self._reject(identity, identity, verdict, notify=False)
            return None
        payload = frames[1]
        if len(payload) > self.config.max_message_bytes:
            verdict = Verdict(
                "oversized", f"{len(payload)} bytes > {self.config.max_message_bytes}"
            )
            self._reject(identity, identity, verdict, notify=False)
            return None
        message = pb.ClientMessageView()
        try:
            message.ParseFromString(payload)
        except (DecodeError, RuntimeError, ValueError) as error:
            self._reject(identity, identity, Verdict("malformed", str(error)[:200]), notify=False)
            return None
        kind = message.WhichOneof("body")
        if self.curve and kind in ("state", "skeleton", "heartbeat"):
            user = getattr(message, kind).user
            if user != speaker:
                detail = f"the key of {speaker!r} sent a {kind} for {user!r}"
                self._reject(identity, _source(identity, speaker or "?"),
                             Verdict("impersonation", detail), notify=True)
                return None
        if kind == "state":
            state = message.state
            known = self.scene.avatars.get(state.user)
            segments = joints = None
            same_session = known is not None and known.session_id == state.session_id
            if known is not None and same_session:
                segments, joints = known.segment_count, known.joint_count
            result = check_state_structure(
                state, segments, joints, self.config.limits, same_session
            )
            if isinstance(result, Verdict):
                self._reject(identity, _source(identity, state.user), result, notify=True)
                return None
            return result
        if kind == "skeleton":
            self._handle_skeleton(identity, message.skeleton, now_s)
        elif kind == "heartbeat":
            heartbeat = message.heartbeat
            avatar = self.scene.avatars.get(heartbeat.user)
            if avatar is not None and avatar.session_id == heartbeat.session_id:
                self.scene.touch(avatar, now_s)
                avatar.identity = identity
                self._maybe_request_skeleton(avatar, now_s)
        else:
            verdict = Verdict("wrong_type", "not a state, skeleton or heartbeat ClientMessage")
            self._reject(identity, identity, verdict, notify=False)
        return None

    def handle_frames(
        self, frames: list[bytes], now_s: float, wall_s: float, speaker: str | None = None
    ) -> bytes | None:
        """Handle one ingest message; the encoded state to forward, if accepted.

        (The loop does the same for a whole drained batch, with one numbers
        check for all its states.)

        Args:
            frames: ``[identity, payload]`` as received from the ROUTER.
            now_s: Monotonic time, in s.
            wall_s: Wall-clock time, in s.
            speaker: With CURVE, the user the sending key speaks for.
        """
        numbers = self._screen(frames, now_s, speaker)
        if numbers is None:
            return None
        verdict = check_numbers([numbers], self.config.limits)[0]
        if verdict is not None:
            self._reject(frames[0], _source(frames[0], numbers.state.user), verdict, notify=True)
            return None
        return self._admit(frames[0], screened(numbers), now_s, wall_s)

    def _claim(self, identity: bytes, user: str, session_id: str, now_s: float) -> Avatar | None:
        avatar = self.scene.claim(user, session_id, identity, now_s)
        if avatar is None and user not in self.scene.avatars:
            verdict = Verdict("scene_full", f"the scene holds {self.scene.max_avatars} avatars")
            self._reject(identity, _source(identity, user, session_id), verdict, notify=True)
        elif avatar is None:
            verdict = Verdict("user_taken", f"user {user!r} belongs to another live session")
            self._reject(identity, _source(identity, user, session_id), verdict, notify=True)
        return avatar

    def _admit(
        self, identity: bytes, state: ScreenedState, now_s: float, wall_s: float
    ) -> bytes | None:
        """Second phase for one checked state: session, sequence, storage; what to forward."""
        user = state.user
        avatar = self._claim(identity, user, state.session_id, now_s)
        if avatar is None:
            return None
        if avatar.segment_count is not None and (
            state.segments != avatar.segment_count or state.joints != avatar.joint_count
        ):  # a new skeleton arrived after this state was screened
            verdict = Verdict("bad_shape", "the state does not match the session's skeleton")
            self._reject(identity, _source(identity, user), verdict, notify=True)
            return None
        encoded = state.state
        if not self.scene.accept_state(avatar, state.sequence, encoded, now_s):
            verdict = Verdict(
                "stale_sequence",
                f"sequence {state.sequence} not above {avatar.last_sequence}",
            )
            self._reject(identity, _source(identity, user), verdict, notify=False)
            return None
        self.accepted += 1
        self.latency.add((wall_s - state.send_time_s) * 1000.0)
        if avatar.skeleton is None:
            self._maybe_request_skeleton(avatar, now_s)
            return None  # not visible before its skeleton
        if not self.scene.may_update(avatar):
            return None  # reshaped: the next full scene carries it with its skeleton
        return encoded

    def _handle_skeleton(self, identity: bytes, skeleton: pb.Skeleton, now_s: float) -> None:
        verdict = check_skeleton(skeleton, self.config.limits)
        if verdict is not None:
            self._reject(identity, _source(identity, skeleton.user), verdict, notify=True)
            return
        avatar = self._claim(identity, skeleton.user, skeleton.session_id, now_s)
        if avatar is None:
            return
        new = avatar.skeleton is None
        self.scene.accept_skeleton(
            avatar,
            skeleton.SerializeToString(),
            len(skeleton.segment_names),
            len(skeleton.joint_names),
            now_s,
        )
        if new:
            logger.info("avatar %r joined (session %s)", avatar.user, avatar.session_id)

    def _maybe_request_skeleton(self, avatar: Avatar, now_s: float) -> None:
        if self.scene.wants_skeleton(avatar, now_s):
            request = pb.SkeletonRequest(user=avatar.user, session_id=avatar.session_id)
            self._send_client(avatar.identity, pb.ServerMessage(skeleton_request=request))

    def _drain_ingest(self, pending: list[bytes]) -> None:
        """Receive, check and file what has arrived (up to ``_DRAIN_LIMIT`` messages).

        A live session's usual state, vouched for by the compiled check, is
        filed at once; everything else (or everything, without the kernel)
        takes the Python path: structure first, then one numbers check for
        the batch, then admission in arrival order.
        """
        arrived: list[tuple[bytes, ScreenedState | StateNumbers, float]] = []
        slow: list[StateNumbers] = []
        receive = self.ingest.recv
        curve, speakers = self.curve, self._speakers
        speaker: str | None = None
        allow, drain_s = self.budget.allow, time.monotonic()
        fast_screen, largest = self._fast_screen, self.config.max_message_bytes
        avatars, scene, latency = self.scene.avatars, self.scene, self.latency
        flood_run = 0
        for _ in range(_DRAIN_LIMIT):
            # recv_multipart without its socket-option calls: a ROUTER message is
            # the identity and at least one frame; each frame says if more follow
            try:
                identity = receive(_NOBLOCK)
            except zmq.Again:
                break
            frame = receive(_NOBLOCK, copy=False)
            if curve:  # the frame's metadata names the key that sent it
                speaker = speakers.get(str(frame.get("User-Id")))
            frames = [identity, frame.bytes]
            while frame.more:
                frame = receive(_NOBLOCK, copy=False)
                frames.append(frame.bytes)
            if not allow(identity, drain_s):  # beyond its budget: dropped before parsing
                if identity not in self._flooders:  # counted by the budget, logged once
                    self._note_flooder(identity)
                flood_run += 1
                if flood_run >= _FLOOD_RUN:
                    break  # only floods left: the rest waits (fair-queued) for the next wake
                continue
            flood_run = 0
            wall_s = time.time()
            try:
                payload = frames[1]
                hit = (
                    fast_screen(payload)
                    if fast_screen is not None and len(frames) == 2 and len(payload) <= largest
                    else None
                )
                if hit is not None and (not curve or hit[0] == speaker):
                    avatar = avatars.get(hit[0])
                    if (  # the steady stream of a live, visible session
                        not arrived  # else after what arrived before it
                        and avatar is not None
                        and avatar.session_id == hit[1]
                        and avatar.identity == identity
                        and avatar.skeleton is not None
                        and avatar.segment_count == hit[4]
                        and avatar.joint_count == hit[5]
                        and scene.may_update(avatar)
                        and scene.accept_state(avatar, hit[2], hit[7], drain_s)
                    ):
                        self.accepted += 1
                        latency.add((wall_s - hit[3]) * 1000.0)
                        pending.append(hit[7])
                        continue
                    if avatar is None or avatar.session_id != hit[1] or (
                        avatar.segment_count in (None, hit[4])
                        and avatar.joint_count in (None, hit[5])
                    ):  # admitted with its verdicts below (new, stale, reconnected, ...)
                        arrived.append((identity, ScreenedState._make(hit), wall_s))
                        continue
                numbers = self._screen(frames, time.monotonic(), speaker)
            except Exception:  # a bug must not let one message take the server down
                self._internal_error(identity)
                continue
            if numbers is not None:
                arrived.append((identity, numbers, wall_s))
                slow.append(numbers)
        if not arrived:
            return
        verdicts = iter(check_numbers(slow, self.config.limits)) if slow else iter(())
        now_s = time.monotonic()
        for identity, checked, wall_s in arrived:  # in arrival order (sequences per session)
            try:
                if isinstance(checked, StateNumbers):
                    verdict = next(verdicts)
                    if verdict is not None:
                        source = _source(identity, checked.state.user)
                        self._reject(identity, source, verdict, notify=True)
                        continue
                    checked = screened(checked)
                encoded = self._admit(identity, checked, now_s, wall_s)
            except Exception:
                self._internal_error(identity)
                continue
            if encoded is not None:
                pending.append(encoded)

    def _note_flooder(self, identity: bytes) -> None:
        """Log a connection's first message beyond its budget (the budget counts them all)."""
        if len(self._flooders) < 10_000:
            self._flooders.add(identity)
            logger.warning(
                "rejected flood from %s: %s (further ones are counted, not logged)",
                _source(identity), _FLOOD.detail,
            )

    def _internal_error(self, identity: bytes) -> None:
        source = _source(identity)
        if self.rejections.reject(source, Verdict("internal_error", "see traceback")):
            logger.exception("internal error on a message from %s", source)

    # -- viewers and control --------------------------------------------------

    def _drain_subscriptions(self) -> bool:
        joined = False
        for _ in range(_DRAIN_LIMIT):
            try:
                event = self.publisher.recv(zmq.NOBLOCK)
            except zmq.Again:
                break
            if event[:1] not in (b"\x00", b"\x01"):
                continue
            step = 1 if event[:1] == b"\x01" else -1
            topic = event[1:]
            if step == 1:
                joined = True
            if transport.SCENE_TOPIC.startswith(topic):  # b"" subscribes to everything
                self.viewers = max(0, self.viewers + step)
            if transport.UPDATE_TOPIC.startswith(topic):
                self.update_subscribers = max(0, self.update_subscribers + step)
        return joined

    def probe_reply(self) -> pb.ProbeReply:
        """What the server sees now (the probe's answer)."""
        now_s = time.monotonic()
        reply = pb.ProbeReply(
            server_time_s=time.time(),
            uptime_s=now_s - self._started_s,
            ingest_latency=self.latency.stats(),
            scenes_published=self.scenes_published,
            updates_published=self.updates_published,
            accepted=self.accepted,
            curve=self.curve,
            scene_rate_hz=self.config.scene_rate_hz,
            timeout_s=self.config.timeout_s,
            viewers=self.viewers,
        )
        for avatar in self.scene.avatars.values():
            reply.avatars.add(
                user=avatar.user,
                session_id=avatar.session_id,
                rate_hz=avatar.rate_hz(now_s),
                age_s=now_s - avatar.last_seen_s,
                accepted=avatar.accepted,
                has_skeleton=avatar.skeleton is not None,
            )
        for reason, count in self.rejections.counts.items():
            reply.rejected[reason] = count
        if self.budget.dropped:
            reply.rejected[_FLOOD.reason] = self.budget.dropped
        if self._allow_list is not None:  # refused by CURVE before any message
            for reason, count in (
                ("client_refused", self._allow_list.refused_clients),
                ("viewer_refused", self._allow_list.refused_viewers),
            ):
                if count:
                    reply.rejected[reason] = count
        return reply

    def _drain_control(self) -> None:
        for _ in range(64):
            try:
                frames = self.control.recv_multipart(zmq.NOBLOCK)
            except zmq.Again:
                return
            envelope, payload = frames[:-1], frames[-1]
            request = pb.ControlRequest()
            try:
                request.ParseFromString(payload)
                kind = request.WhichOneof("body")
            except (DecodeError, RuntimeError, ValueError):
                kind = None
            if kind == "probe":
                reply = pb.ControlReply(probe=self.probe_reply())
            else:
                verdict = Verdict("wrong_type", "control socket expects a ControlRequest")
                self.rejections.reject(f"control {envelope[0].hex()}", verdict)
                reply = pb.ControlReply(
                    rejection=pb.Rejection(reason=verdict.reason, detail=verdict.detail)
                )
            try:
                self.control.send_multipart([*envelope, reply.SerializeToString()], zmq.NOBLOCK)
            except zmq.ZMQError:
                pass

    def _publish(self, topic: bytes, payload: bytes) -> None:
        try:  # send_multipart, without its per-frame enum conversions
            self.publisher.send(topic, _SNDMORE | _NOBLOCK)
            self.publisher.send(payload, _NOBLOCK)
        except zmq.Again:  # pragma: no cover - XPUB drops rather than raising
            pass

    # -- loop -----------------------------------------------------------------

    def run(self) -> None:
        """Serve until ``stop_event`` is set."""
        config = self.config
        period = 1.0 / config.scene_rate_hz
        poller = zmq.Poller()
        poller.register(self.ingest, zmq.POLLIN)
        poller.register(self.publisher, zmq.POLLIN)
        poller.register(self.control, zmq.POLLIN)
        next_scene = time.monotonic()
        next_keyframe = next_scene
        keyframe_due = True
        sequence = 0
        pending: list[bytes] = []
        while not self.stop_event.is_set():
            timeout_ms = max(0.0, (next_scene - time.monotonic()) * 1000.0)
            events = dict(poller.poll(math.ceil(min(timeout_ms, 100.0))))
            woke_s = time.monotonic()
            if self.ingest in events:
                self._drain_ingest(pending)
                if pending:
                    if self.update_subscribers:  # nobody listening: nothing to build
                        self._publish(
                            transport.UPDATE_TOPIC, update_scene(time.time(), sequence, pending)
                        )
                        self.updates_published += 1
                    pending.clear()
            if self.publisher in events and self._drain_subscriptions():
                keyframe_due = True
            if self.control in events:
                self._drain_control()
            now_s = time.monotonic()
            if now_s >= next_scene:
                for user in self.scene.expire(now_s):
                    logger.info(
                        "avatar %r removed: silent for more than %.2f s", user, config.timeout_s
                    )
                if now_s >= next_keyframe:
                    keyframe_due = True
                    next_keyframe = now_s + config.keyframe_interval_s
                    self.budget.prune(now_s, _BUDGET_IDLE_S)
                sequence += 1
                scene = self.scene.full_scene(time.time(), sequence, keyframe_due)
                keyframe_due = False
                self._publish(transport.SCENE_TOPIC, scene)
                if self.recorder is not None:
                    try:
                        self.recorder.write_bytes(scene)
                    except OSError as error:
                        logger.error(
                            "recording stopped: cannot write %s: %s", self.recorder.path, error
                        )
                        self.recorder.close()
                        self.recorder = None
                self.scenes_published += 1
                next_scene += period
                if next_scene < now_s:  # fell behind: do not burst to catch up
                    next_scene = now_s + period
            if self.ingest in events:  # under load: let a batch gather
                rest = config.batch_interval_s - (time.monotonic() - woke_s)
                if rest > 0:
                    time.sleep(max(0.0, min(rest, next_scene - time.monotonic())))

    def close(self) -> None:
        """Close sockets, the recording, the CURVE handler and a context made here (idempotent)."""
        for name in ("ingest", "publisher", "control"):
            socket = getattr(self, name, None)
            if socket is not None:
                socket.close(linger=0)
        recorder = getattr(self, "recorder", None)
        if recorder is not None:
            recorder.close()
        if self._authenticator is not None:
            self._authenticator.stop()
            self._authenticator = None
        if self._own_context:  # its I/O thread ends with it (sockets closed above)
            self._own_context = False
            self.context.destroy(linger=0)
