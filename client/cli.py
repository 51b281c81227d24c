"""``footfall client``: one operator's avatar, computed here and published to a server.

Reads a tracking source (``footfall.client.sources.open_source``: a file, a synthetic
motion or a ``dtrack://`` or ``natnet://`` listen address) at the tick rate, runs
``footfall.client.avatar.Avatar`` on every frame and publishes every state with
``footfall.client.publisher.Publisher``. The server may come and go: states are
dropped while it is away, the avatar keeps going, and the publisher
reconnects by itself. File and synthetic sources start again at their end
unless ``--once``. Ctrl-C / SIGTERM stop it cleanly (exit 0).
"""

from __future__ import annotations

import argparse
import dataclasses
import logging
import math
import signal
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from types import FrameType
from typing import TYPE_CHECKING

from footfall.client.options import add_balance_arguments, add_body_arguments
from footfall.client.tracking import TrackingFrame
from footfall.lifecycle import log_to_stderr
from footfall.server import transport
from footfall.state import METHODS

if TYPE_CHECKING:  # the avatar (numpy, the solver) is imported when the client runs
    from footfall.client.avatar import AvatarConfig

logger = logging.getLogger("footfall.client")

PROGRESS_INTERVAL_S = 10.0
CALIBRATION_PATIENCE = 10
"""How many ``--calibration-s`` to wait for an upright operator (or a T-pose)."""


def _colour(text: str) -> tuple[float, float, float]:
    try:
        values = tuple(float(part) for part in text.split(","))
    except ValueError:
        values = ()
    if len(values) != 3 or not all(0.0 <= value <= 1.0 for value in values):
        raise argparse.ArgumentTypeError(f"expected R,G,B with each in [0, 1], got {text!r}")
    return values  # type: ignore[return-value]


def avatar_config(args: argparse.Namespace) -> AvatarConfig:
    """The avatar configuration of parsed ``footfall client`` options.

    Raises:
        ValueError: as ``AvatarConfig`` for values out of range.
    """
    from footfall.client import body_options
    from footfall.client.avatar import AvatarConfig

    return AvatarConfig(
        user=args.user,
        method=args.method,
        colour=args.colour,
        rate_hz=args.rate,
        landing_rule=args.landing_rule,
        standing_com=args.standing_com,
    ).with_profile(body_options.given_profile(args, args.source))


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``footfall client``."""
    parser.add_argument(
        "--server",
        metavar="HOST[:PORT]",
        default=None,
        help=f"server (base port; default {transport.DEFAULT_HOST}:{transport.DEFAULT_PORT})",
    )
    parser.add_argument("--user", default="operator", help="user name, unique on the server")
    parser.add_argument(
        "--source",
        required=True,
        help="tracking: a .csv/.bvh/.c3d file, a synthetic motion (figure8, standing, ...,"
        " synthetic:NAME?duration=60), dtrack://HOST:PORT to listen on (ART DTrack2) or"
        " natnet://HOST[:PORT]?waist=ID&head=ID&left_hand=ID&right_hand=ID (OptiTrack Motive;"
        " HOST a multicast group such as Motive's 239.255.42.99 or a listen address, PORT"
        " default 1511, Motive's Y-up room by default, up=z for a Z-up one)",
    )
    parser.add_argument(
        "--method", choices=METHODS, default="cps", help="balance controller (SPEC §4)"
    )
    add_body_arguments(
        parser, "over the first --calibration-s of tracking, before the avatar starts"
    )
    parser.add_argument(
        "--calibration-s",
        type=float,
        default=3.0,
        metavar="S",
        help="how long to measure the operator, who stands or walks upright meanwhile (or "
        "holds the T-pose), s (default 3)",
    )
    parser.add_argument("--colour", type=_colour, metavar="R,G,B", help="avatar colour, [0, 1]")
    parser.add_argument("--rate", type=float, default=100.0, help="tick rate, Hz")
    add_balance_arguments(parser)
    parser.add_argument(
        "--curve",
        type=Path,
        metavar="DIR",
        help="footfall keys folder with server.key and the client pair (none: no CURVE)",
    )
    parser.add_argument(
        "--vmc",
        default=None,
        metavar="HOST:PORT",
        help="also send every tick's humanoid bones over the VMC protocol (OSC over UDP) "
        "to a receiver: VSeeFace, Warudo, EVMC4U in Unity, VMC4B in Blender (port 39539)",
    )
    parser.add_argument(
        "--key",
        default=None,
        metavar="NAME",
        help="client pair NAME.key_secret in the --curve folder (footfall keys DIR --client "
        "NAME); default: the --user name. A key speaks for the user it was made for only",
    )
    parser.add_argument("--seed", type=int, default=0, help="seed of synthetic motions")
    parser.add_argument(
        "--once", action="store_true", help="stop at the end of a file or synthetic source"
    )
    parser.add_argument(
        "--seconds", type=float, default=None, help="stop after this long, s (none: never)"
    )
    parser.add_argument("--quiet", action="store_true", help="log warnings only")


def _frames(open_frames: object, once: bool, period_s: float) -> Iterator[TrackingFrame]:
    """Frames of the source, restarted at its end (times kept increasing)."""
    offset = 0.0
    while True:
        last = None
        for frame in open_frames():  # type: ignore[operator]
            last = frame
            yield (
                frame if offset == 0.0 else dataclasses.replace(frame, time_s=frame.time_s + offset)
            )
        if once or last is None:
            return
        offset += last.time_s + period_s


def _calibrate(
    config: AvatarConfig, frames: Iterator[TrackingFrame], args: argparse.Namespace
) -> tuple[AvatarConfig, list[TrackingFrame]]:
    """Measure the operator over the first ``--calibration-s`` of ``frames``.

    An operator not yet upright (seated, bent over the kit), or not yet in
    the T-pose with ``--calibrate tpose``, is waited for, up to
    ``CALIBRATION_PATIENCE`` times the window: the measurement is tried again
    every window over the last ``CALIBRATION_PATIENCE`` windows seen. The
    frames returned are the last window of them (the avatar settles on those).

    Returns:
        The configuration with the measured body, and the frames to settle on.

    Raises:
        ValueError: still too few upright (or T-pose) samples, or the source
            ended (``footfall.client.calibration.measure_profile``).
    """
    from footfall.client import body_options

    seconds = args.calibration_s
    if args.calibrate == "tpose":
        logger.info(
            "measuring the operator: stand upright with both arms straight out to the sides "
            "(a T-pose) for %g s", seconds,
        )
    else:
        logger.info("measuring the operator over %g s: stand or walk upright", seconds)
    measured: list[TrackingFrame] = []
    next_try_s = math.inf
    waiting = False
    for frame in frames:
        measured.append(frame)
        if len(measured) == 1:
            next_try_s = frame.time_s + seconds
        if frame.time_s < next_try_s:
            continue
        try:
            calibration = body_options.measure(args, measured, args.source, config.ground_z)
            break
        except ValueError as error:
            if frame.time_s - measured[0].time_s >= CALIBRATION_PATIENCE * seconds:
                raise
            if not waiting:
                logger.warning("still measuring: %s", error)
                waiting = True
            next_try_s = frame.time_s + seconds
    else:
        calibration = body_options.measure(args, measured, args.source, config.ground_z)
    for line in calibration.describe().splitlines():
        logger.info("operator measured: %s", line.strip())
    last = measured[-1].time_s
    return config.with_profile(calibration.profile), [
        frame for frame in measured if frame.time_s >= last - seconds
    ]


def run(args: argparse.Namespace) -> int:
    """Run the avatar until stopped; 0 on a clean stop, 2 on bad options or source."""
    log_to_stderr(args.quiet)
    from footfall.client import body_options
    from footfall.client.avatar import Avatar
    from footfall.client.publisher import Publisher
    from footfall.client.sources import open_source

    try:
        if not 1.0 <= args.rate <= 1000.0:
            raise ValueError(f"--rate: expected 1..1000 Hz, got {args.rate}")
        if args.seconds is not None and not args.seconds > 0:
            raise ValueError(f"--seconds: expected > 0, got {args.seconds}")
        if not 0.3 <= args.calibration_s <= 60.0:
            raise ValueError(f"--calibration-s: expected 0.3..60 s, got {args.calibration_s}")
        address = transport.parse_server(args.server)
        config = avatar_config(args)
        source = open_source(args.source, rate_hz=args.rate, realtime=True, seed=args.seed)
    except ValueError as error:
        print(f"footfall client: {error}", file=sys.stderr)
        return 2
    frames = _frames(source.frames, args.once, 1.0 / args.rate)
    warmup: list[TrackingFrame] = []
    if body_options.wants_measurement(args):
        try:
            config, warmup = _calibrate(config, frames, args)
        except (ValueError, KeyboardInterrupt) as error:
            source.close()
            if isinstance(error, KeyboardInterrupt):
                return 0
            print(f"footfall client: measuring the operator: {error}", file=sys.stderr)
            return 2
    else:
        logger.info("body as given: %s", config.profile.describe())
    try:
        written = body_options.save_if_asked(args, config.profile)
    except OSError as error:
        source.close()
        print(f"footfall client: --save-profile: {error}", file=sys.stderr)
        return 2
    if written:
        logger.info("wrote the body profile to %s", written)
    vmc = None
    try:
        avatar = Avatar(config)
        if args.vmc is not None:
            from footfall.client.vmc import VmcSender, parse_target

            vmc = VmcSender(*parse_target(args.vmc), avatar.skeleton)
        publisher = Publisher(
            address, avatar.skeleton, args.curve, key_name=args.key or config.user
        )
    except ValueError as error:
        source.close()
        print(f"footfall client: {error}", file=sys.stderr)
        return 2
    stop = threading.Event()

    def on_signal(signum: int, frame: FrameType | None) -> None:
        stop.set()

    previous = {sig: signal.signal(sig, on_signal) for sig in (signal.SIGTERM, signal.SIGINT)}
    if args.curve is None:
        logger.warning("CURVE is OFF: this client's traffic is unauthenticated and unencrypted")
    logger.info(
        "user %r (session %s) from %s at %g Hz, publishing to %s",
        config.user,
        avatar.session_id,
        source.name,
        args.rate,
        address.ingest,
    )
    started = time.monotonic()
    next_progress = started + PROGRESS_INTERVAL_S
    ticks = 0
    skipped = 0
    try:
        for frame in warmup:
            # the measured frames are past: they settle the filters and the gait, unpublished
            try:
                avatar.step(frame)
            except ValueError:
                skipped += 1
        for frame in frames:
            if stop.is_set():
                break
            try:  # the sample is in hand now: motion-to-photon starts here
                state = avatar.step(frame, sample_time_s=time.time())
            except ValueError as error:
                skipped += 1
                if skipped == 1:
                    logger.warning("skipping frames the avatar cannot use: %s", error)
                publisher.heartbeat()  # still alive (once a state went out)
                continue
            publisher.publish(state)
            if vmc is not None:
                vmc.send(state.segment_positions, state.segment_orientations, state.tracking_time_s)
            ticks += 1
            now = time.monotonic()
            if args.seconds is not None and now - started >= args.seconds:
                break
            if now >= next_progress:
                next_progress = now + PROGRESS_INTERVAL_S
                logger.info(
                    "%d ticks, %d messages sent, %d dropped (server away), server %s",
                    ticks,
                    publisher.sent,
                    publisher.dropped,
                    "connected" if publisher.connected else "not connected",
                )
    finally:
        publisher.close()
        source.close()
        if vmc is not None:
            vmc.close()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    logger.info(
        "stopped after %d ticks: %d sent, %d dropped, %d frames skipped",
        ticks,
        publisher.sent,
        publisher.dropped,
        skipped,
    )
    return 0
