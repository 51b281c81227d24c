"""``footfall replay FILE``: publish a scene recording again, in real time.

Binds the scene socket exactly like a server (``--port`` is the base port,
viewers connect to ``PORT + 1``), so ``footfall viewer`` shows a recording
as it showed the live scene. Scenes go out at their recorded pace (scaled by
``--speed``); a viewer that joins gets every skeleton with the next scene.
"""

from __future__ import annotations

import argparse
import logging
import sys
import time
from pathlib import Path

import zmq

from footfall.lifecycle import log_to_stderr, stop_on_signals
from footfall.proto.footfall.v1 import footfall_pb2 as pb
from footfall.server import transport
from footfall.server.recording import read_header, read_scene_messages

logger = logging.getLogger("footfall.replay")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``footfall replay``."""
    parser.add_argument("file", type=Path, metavar="FILE", help="recording from --record")
    parser.add_argument(
        "--bind",
        default=transport.DEFAULT_HOST,
        metavar="HOST",
        help="interface to listen on; 0.0.0.0 for viewers on other machines",
    )
    parser.add_argument(
        "--port",
        type=int,
        default=transport.DEFAULT_PORT,
        help=f"base port; viewers connect to PORT+{transport.SCENE_PORT_OFFSET}",
    )
    parser.add_argument("--speed", type=float, default=1.0, help="playback speed factor")
    parser.add_argument("--loop", action="store_true", help="start again at the end")
    parser.add_argument(
        "--wait",
        type=float,
        default=0.0,
        metavar="SECONDS",
        help="wait up to this long for a first viewer before starting (0: start at once)",
    )


class Replayer:
    """Publishes recorded scenes on an XPUB socket, keyframing for new viewers."""

    def __init__(self, socket: zmq.Socket) -> None:
        self.socket = socket
        self.skeletons: dict[str, pb.Skeleton] = {}
        self.keyframe_due = True
        self.viewers_joined = 0

    def subscriptions(self) -> None:
        """Note new subscribers (they need every skeleton)."""
        while True:
            try:
                event = self.socket.recv(zmq.NOBLOCK)
            except zmq.Again:
                return
            if event[:1] == b"\x01":
                self.keyframe_due = True
                self.viewers_joined += 1

    def publish(self, message: pb.SceneState) -> None:
        """Send one recorded scene (with every skeleton when a viewer joined)."""
        live = {state.user for state in message.avatars}
        for skeleton in message.skeletons:
            self.skeletons[skeleton.user] = skeleton
        for user in list(self.skeletons):
            if user not in live:
                del self.skeletons[user]
        if self.keyframe_due:
            message = pb.SceneState.FromString(message.SerializeToString())
            del message.skeletons[:]
            message.skeletons.extend(self.skeletons.values())
            message.keyframe = True
            self.keyframe_due = False
        self.socket.send_multipart([transport.SCENE_TOPIC, message.SerializeToString()])


def run(args: argparse.Namespace) -> int:
    """Replay; 0 at the end (or on Ctrl-C), 2 for a bad file or option, 1 if the port is busy."""
    log_to_stderr()
    try:
        if not (args.speed > 0):
            raise ValueError(f"--speed: expected > 0, got {args.speed}")
        if not (args.wait >= 0):
            raise ValueError(f"--wait: expected >= 0, got {args.wait}")
        header = read_header(args.file)
        address = transport.parse_server(f"{args.bind}:{args.port}")
    except ValueError as error:
        print(f"footfall replay: {error}", file=sys.stderr)
        return 2
    stop = stop_on_signals()
    socket: zmq.Socket = zmq.Context.instance().socket(zmq.XPUB)
    socket.setsockopt(zmq.LINGER, 0)
    socket.setsockopt(zmq.SNDHWM, 32)
    socket.setsockopt(zmq.XPUB_VERBOSE, 1)
    try:
        transport.prepare_socket(socket, address.scene)
        socket.bind(address.scene)
    except zmq.ZMQError as error:
        socket.close(linger=0)
        print(f"footfall replay: cannot listen on {address.scene}: {error}", file=sys.stderr)
        return 1
    logger.info(
        "replaying %s (%s v%d, by %s) on %s at speed %g",
        args.file,
        header.schema,
        header.schema_version,
        header.producer,
        address.scene,
        args.speed,
    )
    replayer = Replayer(socket)
    try:
        deadline = time.monotonic() + args.wait
        while args.wait and not stop.is_set() and time.monotonic() < deadline:
            replayer.subscriptions()
            if replayer.viewers_joined:
                break
            socket.poll(50, zmq.POLLIN)
        sent = 0
        while not stop.is_set():
            start_wall = time.monotonic()
            first_time: float | None = None
            for message in read_scene_messages(args.file):
                if first_time is None:
                    first_time = message.server_time_s
                due = start_wall + (message.server_time_s - first_time) / args.speed
                while not stop.is_set() and (wait := due - time.monotonic()) > 0:
                    socket.poll(max(1, int(wait * 1000)), zmq.POLLIN)
                    replayer.subscriptions()
                if stop.is_set():
                    break
                replayer.subscriptions()
                replayer.publish(message)
                sent += 1
            if not args.loop:
                break
        logger.info("replayed %d scenes", sent)
    except ValueError as error:
        print(f"footfall replay: {error}", file=sys.stderr)
        return 2
    finally:
        socket.close(linger=500)  # let the last scenes reach the viewers
    return 0
