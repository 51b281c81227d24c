"""``footfall vmc``: one avatar of a running scene, sent on over the VMC protocol."""

from __future__ import annotations

import argparse
import logging
import math
import sys
import time
from pathlib import Path

from footfall.lifecycle import log_to_stderr, stop_on_signals
from footfall.server import transport

logger = logging.getLogger("footfall.vmc")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``footfall vmc``."""
    parser.description = (
        "Subscribe to a server's (or relay's) scene and send one avatar's humanoid bones "
        "over the VMC protocol (OSC over UDP) as each of its states arrives: VSeeFace, "
        "Warudo, EVMC4U in Unity and VMC4B in Blender receive it."
    )
    parser.add_argument(
        "--server",
        default=f"{transport.DEFAULT_HOST}:{transport.DEFAULT_PORT}",
        metavar="HOST[:PORT]",
        help="the server or relay (its base port)",
    )
    parser.add_argument("--user", required=True, help="the avatar to send")
    parser.add_argument(
        "--to", required=True, metavar="HOST:PORT", help="the VMC receiver (usually port 39539)"
    )
    parser.add_argument("--curve", type=Path, metavar="DIR", help="footfall keys folder")
    parser.add_argument(
        "--key", default=transport.DEFAULT_VIEWER_KEY, metavar="NAME", help="viewer pair"
    )
    parser.add_argument(
        "--seconds", type=float, default=None, help="stop after this long, s (none: never)"
    )
    parser.add_argument("--quiet", action="store_true", help="log warnings only")


def run(args: argparse.Namespace) -> int:
    """Forward until stopped; 0 on a clean stop, 2 on bad options."""
    from footfall.client.vmc import VmcSender, parse_target
    from footfall.server.subscriber import SceneSubscriber

    log_to_stderr(args.quiet)
    try:
        if args.seconds is not None and not 0 < args.seconds < math.inf:
            raise ValueError(f"--seconds: expected a finite value > 0, got {args.seconds}")
        host, port = parse_target(args.to)
        subscriber = SceneSubscriber(args.server, args.curve, updates=True, key_name=args.key)
    except ValueError as error:
        print(f"footfall vmc: {error}", file=sys.stderr)
        return 2
    stop = stop_on_signals()
    sender: VmcSender | None = None
    last: tuple[str, int] | None = None
    started = time.monotonic()
    logger.info("sending %r from %s to VMC %s:%d", args.user, subscriber.address, host, port)
    try:
        while not stop.is_set():
            if args.seconds is not None and time.monotonic() - started >= args.seconds:
                break
            scene = subscriber.poll(0.05)
            if scene is None or args.user not in scene.avatars:
                continue
            state, skeleton = scene.avatars[args.user], scene.skeletons[args.user]
            if sender is None or sender.skeleton.segment_names != skeleton.segment_names:
                if sender is not None:
                    sender.close()
                try:
                    sender = VmcSender(host, port, skeleton)
                except ValueError as error:
                    print(f"footfall vmc: --to: {error}", file=sys.stderr)
                    return 2
                logger.info("avatar %r found: %d bones", args.user, len(skeleton.segment_names))
            if last == (state.session_id, state.sequence):
                continue
            last = (state.session_id, state.sequence)
            sender.send(state.segment_positions, state.segment_orientations, state.tracking_time_s)
    finally:
        subscriber.close()
        if sender is not None:
            logger.info("stopped: %d frames sent, %d dropped", sender.sent, sender.dropped)
            sender.close()
    return 0
