"""``footfall probe``: print what a running server sees.

Asks the control socket for the server's counters (avatars with their rates
and ages, rejected messages by reason, client-to-server latency) and listens
to the scene's update stream for ``--seconds`` to measure the end-to-end
latency from a client's send to this probe's receipt.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import zmq
from google.protobuf.message import DecodeError

from footfall.latency import LatencyTracker
from footfall.proto.footfall.v1 import footfall_pb2 as pb
from footfall.server import transport


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``footfall probe``."""
    parser.add_argument(
        "--server",
        metavar="HOST[:PORT]",
        default=None,
        help=f"server to ask (default {transport.DEFAULT_HOST}:{transport.DEFAULT_PORT})",
    )
    parser.add_argument(
        "--json", action="store_true", help="print one JSON object instead of text lines"
    )
    parser.add_argument(
        "--seconds",
        type=float,
        default=1.0,
        help="listen this long for the end-to-end latency of the client states, s; 0 skips it",
    )
    parser.add_argument(
        "--timeout", type=float, default=2.0, help="wait this long for a reply, s"
    )
    parser.add_argument(
        "--curve",
        type=Path,
        metavar="DIR",
        help="footfall keys folder with server.key, for a CURVE server (none: no CURVE)",
    )
    parser.add_argument(
        "--key",
        default=transport.DEFAULT_VIEWER_KEY,
        metavar="NAME",
        help="viewer pair NAME.key_secret in the --curve folder, allow-listed in its "
        "authorized-viewers/ (footfall keys DIR --viewer NAME; default: viewer)",
    )


def query(
    address: transport.ServerAddress,
    timeout_s: float = 2.0,
    curve_dir: Path | None = None,
    context: zmq.Context | None = None,
    key_name: str = transport.DEFAULT_VIEWER_KEY,
) -> pb.ProbeReply | None:
    """One probe request to the control socket; ``None`` when no reply in time.

    With ``curve_dir``, the probe presents the viewer pair ``key_name`` (a key
    not in the server's ``authorized-viewers/`` gets no reply).
    """
    context = context or zmq.Context.instance()
    socket = context.socket(zmq.DEALER)
    socket.setsockopt(zmq.LINGER, 0)
    try:
        if curve_dir is not None:
            transport.apply_client_curve(
                socket, transport.load_client_keys(curve_dir, key_name)
            )
        transport.prepare_socket(socket, address.control)
        socket.connect(address.control)
        request = pb.ControlRequest(probe=pb.ProbeRequest())
        socket.send(request.SerializeToString())
        if not socket.poll(int(timeout_s * 1000), zmq.POLLIN):
            return None
        reply = pb.ControlReply()
        try:
            reply.ParseFromString(socket.recv())
        except DecodeError:
            return None
        return reply.probe if reply.WhichOneof("body") == "probe" else None
    finally:
        socket.close(linger=0)


RECEIVE_QUEUE_SCENES = 64
"""Scenes the probe queues when it falls behind: a probe that cannot keep up drops
scenes (its latencies then include up to this many scenes' wait) instead of holding
seconds of them, hundreds of MB at 64 avatars."""


def end_to_end_latency_ms(
    address: transport.ServerAddress,
    seconds: float,
    curve_dir: Path | None = None,
    context: zmq.Context | None = None,
    key_name: str = transport.DEFAULT_VIEWER_KEY,
    tracker: LatencyTracker | None = None,
) -> np.ndarray:
    """Client send to probe receipt, in ms, of every state seen during ``seconds``.

    With ``tracker``, every state is also handed to it (received and "drawn" at
    once: the per-avatar pipeline stages up to this probe).
    """
    context = context or zmq.Context.instance()
    socket = context.socket(zmq.SUB)
    socket.setsockopt(zmq.LINGER, 0)
    socket.setsockopt(zmq.RCVHWM, RECEIVE_QUEUE_SCENES)
    latencies: list[float] = []
    try:
        if curve_dir is not None:
            transport.apply_client_curve(
                socket, transport.load_client_keys(curve_dir, key_name)
            )
        socket.setsockopt(zmq.SUBSCRIBE, transport.UPDATE_TOPIC)
        transport.prepare_socket(socket, address.scene)
        socket.connect(address.scene)
        deadline = time.monotonic() + seconds
        while (remaining := deadline - time.monotonic()) > 0:
            if not socket.poll(max(1, int(remaining * 1000)), zmq.POLLIN):
                continue
            frames = socket.recv_multipart()
            now = time.time()
            message = pb.SceneState()  # fresh: a reused upb message never frees its arena
            try:
                message.ParseFromString(frames[-1])
            except DecodeError:
                continue
            latencies += [(now - state.send_time_s) * 1000.0 for state in message.avatars]
            if tracker is not None:
                for state in message.avatars:
                    tracker.observe(state, message.server_time_s, now)
                    tracker.drawn({state.user: state}, now)
    finally:
        socket.close(linger=0)
    return np.asarray(latencies)


_PROBE_STAGES = ("tracking_to_publish", "publish_to_server", "server_to_viewer")
"""The pipeline stages a probe sees (it draws no frame); the last one ends at the probe."""


def report(
    reply: pb.ProbeReply,
    latencies_ms: np.ndarray,
    address: str,
    stages: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """The probe's JSON object (``stages``: ``LatencyTracker.summary()["users"]``)."""
    stages = stages or {}
    end_to_end: dict[str, Any] = {"samples": int(latencies_ms.size), "p50": None, "p99": None}
    if latencies_ms.size:
        p50, p99 = np.percentile(latencies_ms, [50, 99])
        end_to_end.update(p50=round(float(p50), 3), p99=round(float(p99), 3))
    ingest = reply.ingest_latency
    return {
        "server": address,
        "uptime_s": round(reply.uptime_s, 3),
        "curve": reply.curve,
        "scene_rate_hz": reply.scene_rate_hz,
        "timeout_s": reply.timeout_s,
        "viewers": reply.viewers,
        "avatars": [
            {
                "user": avatar.user,
                "session_id": avatar.session_id,
                "rate_hz": round(avatar.rate_hz, 2),
                "age_s": round(avatar.age_s, 4),
                "accepted": avatar.accepted,
                "has_skeleton": avatar.has_skeleton,
                "latency_ms": {
                    name: stages[avatar.user][name]
                    for name in _PROBE_STAGES
                    if avatar.user in stages
                },
            }
            for avatar in reply.avatars
        ],
        "latency_ms": end_to_end,
        "ingest_latency_ms": {
            "samples": ingest.samples,
            "p50": round(ingest.p50_ms, 3),
            "p99": round(ingest.p99_ms, 3),
            "max": round(ingest.max_ms, 3),
        },
        "rejected": dict(sorted(reply.rejected.items())),
        "accepted": reply.accepted,
        "scenes_published": reply.scenes_published,
        "updates_published": reply.updates_published,
    }


def _text(data: dict[str, Any]) -> str:
    lines = [
        f"server {data['server']}: up {data['uptime_s']:.1f} s, "
        f"scene {data['scene_rate_hz']:.0f} Hz, timeout {data['timeout_s']:.2f} s, "
        f"CURVE {'on' if data['curve'] else 'OFF (unauthenticated)'}, "
        f"{data['viewers']} viewer(s)",
        f"{len(data['avatars'])} avatar(s):",
    ]
    for avatar in data["avatars"]:
        lines.append(
            f"  {avatar['user']:<20} {avatar['rate_hz']:7.1f} Hz  age {avatar['age_s']:.3f} s"
            f"  accepted {avatar['accepted']}"
            + ("" if avatar["has_skeleton"] else "  (waiting for its skeleton)")
        )
        stages = avatar["latency_ms"]
        if stages and stages["publish_to_server"]["samples"]:
            lines.append(
                "    latency p50/p99 ms: "
                + ", ".join(
                    f"{label} {stages[name]['p50_ms']:.2f}/{stages[name]['p99_ms']:.2f}"
                    for name, label in zip(
                        _PROBE_STAGES, ("tracking->publish", "->server", "->probe"), strict=True
                    )
                    if stages[name]["samples"]
                )
            )
    latency = data["latency_ms"]
    if latency["samples"]:
        lines.append(
            f"end-to-end latency (client send -> probe): p50 {latency['p50']:.2f} ms, "
            f"p99 {latency['p99']:.2f} ms over {latency['samples']} states"
        )
    else:
        lines.append("end-to-end latency: no states seen")
    ingest = data["ingest_latency_ms"]
    lines.append(
        f"client -> server latency: p50 {ingest['p50']:.2f} ms, p99 {ingest['p99']:.2f} ms"
    )
    rejected = data["rejected"]
    lines.append(
        "rejected: " + (", ".join(f"{k} {v}" for k, v in rejected.items()) if rejected else "none")
    )
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    """Probe once; 0 on an answer, 1 when no server answered, 2 on bad options."""
    try:
        address = transport.parse_server(args.server)
        if not (0 <= args.seconds < math.inf and 0 < args.timeout < math.inf):
            raise ValueError(
                "--seconds must be finite and >= 0 and --timeout finite and > 0, got "
                f"{args.seconds}, {args.timeout}"
            )
        reply = query(address, args.timeout, args.curve, key_name=args.key)
    except ValueError as error:
        print(f"footfall probe: {error}", file=sys.stderr)
        return 2
    if reply is None:
        print(
            f"footfall probe: no server answered at {address.control} within {args.timeout:g} s",
            file=sys.stderr,
        )
        return 1
    tracker = LatencyTracker()
    latencies = (
        end_to_end_latency_ms(
            address, args.seconds, args.curve, key_name=args.key, tracker=tracker
        )
        if args.seconds
        else None
    )
    data = report(
        reply,
        latencies if latencies is not None else np.zeros(0),
        address.ingest,
        tracker.summary()["users"],
    )
    print(json.dumps(data, indent=2) if args.json else _text(data))
    return 0
