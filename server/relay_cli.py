"""``footfall relay``: republish a server's scene to many viewers until Ctrl-C / SIGTERM."""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

import zmq

from footfall.lifecycle import log_to_stderr, stop_on_signals
from footfall.server import transport

DEFAULT_RELAY_PORT = transport.DEFAULT_PORT + 10


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``footfall relay``."""
    parser.description = (
        "Subscribe to a server's (or another relay's) scene and republish it, so that "
        "hundreds of viewers load the relay instead of the master. Viewers connect with "
        f"--server HOST:PORT as to a master (the scene on PORT+{transport.SCENE_PORT_OFFSET}); "
        "every new viewer's subscription reaches the master, whose next full scene carries "
        "every skeleton. Relays chain."
    )
    parser.add_argument(
        "--server",
        default=f"{transport.DEFAULT_HOST}:{transport.DEFAULT_PORT}",
        metavar="HOST[:PORT]",
        help="the upstream master or relay (its base port)",
    )
    parser.add_argument(
        "--bind",
        default=transport.DEFAULT_HOST,
        metavar="HOST",
        help="interface the viewers connect to; 0.0.0.0 for viewers on other machines",
    )
    parser.add_argument(
        "--port",
        type=int,
        default=DEFAULT_RELAY_PORT,
        help=f"base port: viewers get the scene on PORT+{transport.SCENE_PORT_OFFSET}",
    )
    parser.add_argument(
        "--curve",
        type=Path,
        metavar="DIR",
        help="CURVE keys folder from 'footfall keys DIR': the relay serves its viewers with "
        "the folder's server pair and authorized-viewers/, and presents --key upstream",
    )
    parser.add_argument(
        "--key",
        default=transport.DEFAULT_VIEWER_KEY,
        metavar="NAME",
        help="with --curve: the viewer pair (footfall keys DIR --viewer NAME) shown upstream",
    )
    parser.add_argument(
        "--high-water-mark",
        type=int,
        default=100,
        metavar="N",
        help="messages queued per viewer before that viewer loses scenes (a full scene of "
        "64 avatars is ~130 kB: a slow viewer costs the relay at most N of them)",
    )
    parser.add_argument(
        "--stats-every",
        type=float,
        default=10.0,
        metavar="S",
        help="log what was forwarded every S seconds (0: only at the end)",
    )
    parser.add_argument("--quiet", action="store_true", help="log warnings only")


def run(args: argparse.Namespace) -> int:
    """Relay until interrupted; 0 on a clean stop, 2 on bad options, 1 if the port is busy."""
    from footfall.server.relay import Relay, RelayConfig

    log_to_stderr(args.quiet)
    log = logging.getLogger("footfall.relay")
    if not args.stats_every >= 0:
        print("footfall relay: --stats-every: expected seconds >= 0", file=sys.stderr)
        return 2
    try:
        upstream = transport.parse_server(args.server)
        config = RelayConfig(
            upstream=upstream,
            bind_host=args.bind,
            port=args.port,
            curve_dir=args.curve,
            key_name=args.key,
            high_water_mark=args.high_water_mark,
        )
        relay = Relay(config)
    except ValueError as error:
        print(f"footfall relay: {error}", file=sys.stderr)
        return 2
    except zmq.ZMQError as error:
        print(
            f"footfall relay: cannot listen on {args.bind}:{args.port + 1}: {error}",
            file=sys.stderr,
        )
        return 1
    stop = stop_on_signals()
    relay.start()
    log.info("relaying %s to viewers on %s%s", upstream.scene, relay.endpoint,
             ", CURVE on both sides" if args.curve else "")
    if args.curve is None:
        log.warning(transport.UNAUTHENTICATED_WARNING)
    interval = args.stats_every or None
    try:
        while not stop.wait(interval):
            log.info("forwarded %s", _summary(relay.statistics()))
    finally:
        last = relay.statistics()
        relay.close()
        log.info("stopped: forwarded %s", _summary(last))
    return 0


def _summary(statistics: dict[str, int] | None) -> str:
    if statistics is None:
        return "(no answer from the proxy)"
    return (
        f"{statistics['upstream_messages_in']} messages from upstream "
        f"({statistics['upstream_bytes_in'] / 1e6:.1f} MB), "
        f"{statistics['viewer_messages_out']} to viewers "
        f"({statistics['viewer_bytes_out'] / 1e6:.1f} MB), "
        f"{statistics['viewer_messages_in']} subscriptions"
    )
