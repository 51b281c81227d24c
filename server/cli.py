"""``footfall server``: run the master server until Ctrl-C / SIGTERM."""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

import zmq

from footfall.lifecycle import log_to_stderr, stop_on_signals
from footfall.server import transport


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``footfall server``."""
    parser.description = (
        "Aggregate every client's avatar into one scene and publish it to viewers. "
        f"Ports: clients PORT, viewers PORT+{transport.SCENE_PORT_OFFSET}, "
        f"probe PORT+{transport.CONTROL_PORT_OFFSET}."
    )
    parser.add_argument(
        "--bind",
        default=transport.DEFAULT_HOST,
        metavar="HOST",
        help="interface to listen on; 0.0.0.0 for clients on other machines",
    )
    parser.add_argument("--port", type=int, default=transport.DEFAULT_PORT, help="base port")
    parser.add_argument("--rate", type=float, default=60.0, help="full-scene rate, Hz")
    parser.add_argument(
        "--timeout", type=float, default=1.0, help="remove an avatar silent this long, s"
    )
    parser.add_argument(
        "--curve",
        type=Path,
        metavar="DIR",
        help="CURVE keys folder from 'footfall keys DIR': accept only allow-listed clients",
    )
    parser.add_argument(
        "--record", type=Path, metavar="FILE", help="write every full scene to FILE"
    )
    parser.add_argument(
        "--max-message-bytes",
        type=int,
        default=transport.MAX_MESSAGE_BYTES,
        help="reject larger client frames",
    )
    parser.add_argument(
        "--max-avatars", type=int, default=256, help="refuse new users beyond this many"
    )
    parser.add_argument("--quiet", action="store_true", help="log warnings only")


def run(args: argparse.Namespace) -> int:
    """Serve until interrupted; 0 on a clean stop, 2 on bad options, 1 if a port is busy."""
    from footfall.server.service import MasterServer, ServerConfig

    log_to_stderr(args.quiet)
    log = logging.getLogger("footfall.server")
    try:
        config = ServerConfig(
            bind_host=args.bind,
            port=args.port,
            scene_rate_hz=args.rate,
            timeout_s=args.timeout,
            curve_dir=args.curve,
            record_path=args.record,
            max_message_bytes=args.max_message_bytes,
            max_avatars=args.max_avatars,
        )
        server = MasterServer(config)
    except ValueError as error:
        print(f"footfall server: {error}", file=sys.stderr)
        return 2
    except zmq.ZMQError as error:
        print(
            f"footfall server: cannot listen on {args.bind}:{args.port}..{args.port + 2}: {error}",
            file=sys.stderr,
        )
        return 1

    stop_on_signals(server.stop_event)
    address = transport.ServerAddress(args.bind, args.port)
    log.info(
        "listening: clients %s, viewers %s, probe %s; scene %.0f Hz, timeout %.2f s",
        address.ingest,
        address.scene,
        address.control,
        config.scene_rate_hz,
        config.timeout_s,
    )
    if config.curve_dir is None:
        log.warning(transport.UNAUTHENTICATED_WARNING)
        if not args.bind.startswith("127.") and args.bind not in ("localhost", "::1"):
            log.warning("listening on %s without CURVE: other machines can reach it", args.bind)
    else:
        log.info("CURVE on: keys from %s, clients allow-listed in its authorized/", args.curve)
    if config.record_path is not None:
        log.info("recording full scenes to %s", config.record_path)
    try:
        server.run()
    finally:
        server.close()
        log.info(
            "stopped: %d states accepted, %d scenes published, rejected %s",
            server.accepted,
            server.scenes_published,
            dict(server.rejections.counts) or "nothing",
        )
    return 0
