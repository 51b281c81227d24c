"""``footfall bench relay``: many viewers behind relays, and what they cost the master.

A ``footfall server`` with ``--operators`` load-generated operators
(``footfall.server.bench``), measured twice for ``--seconds`` each: first with
one viewer on the master, then with ``--relays`` ``footfall relay`` processes
and ``--viewers`` viewers spread over them (SUB sockets in a few processes,
each reading every full scene and noting its sequence number; a gap is a
scene lost between the master and that viewer). Reported: the master's CPU
in both runs and their ratio, each relay's CPU, scenes lost per viewer.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import os
import signal
import subprocess
import sys
import tempfile
import time
from multiprocessing.connection import Connection
from pathlib import Path
from typing import Any

from footfall.processes import die_with_parent

TARGET = {"cpu_ratio": 1.10, "lost": 0}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``footfall bench relay``."""
    parser.add_argument("--operators", type=int, default=64, help="load-generated operators")
    parser.add_argument("--viewers", type=int, default=200, help="viewers behind the relays")
    parser.add_argument("--relays", type=int, default=2, help="relay processes")
    parser.add_argument("--seconds", type=float, default=10.0, help="each measured run, s")
    parser.add_argument(
        "--viewer-processes", type=int, default=4, help="processes holding the viewers' sockets"
    )
    parser.add_argument("--json", type=Path, default=None, metavar="OUT", help="write results here")


def _sequence(payload: bytes) -> int | None:
    """The ``sequence`` of an encoded full ``SceneState`` (field 2 after the double field 1)."""
    if len(payload) < 11 or payload[0] != 0x09 or payload[9] != 0x10:
        return None
    value, shift = 0, 0
    for byte in payload[10:20]:
        value |= (byte & 0x7F) << shift
        if not byte & 0x80:
            return value
        shift += 7
    return None


def _watch(endpoints: list[str], start_at: float, stop_at: float, connection: Connection) -> None:
    """One process of viewers: a SUB socket per endpoint, full scenes counted by sequence."""
    import zmq

    from footfall.server import transport

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    die_with_parent()
    context = zmq.Context()
    poller = zmq.Poller()
    sockets = []
    for endpoint in endpoints:
        socket = context.socket(zmq.SUB)
        socket.setsockopt(zmq.LINGER, 0)
        socket.setsockopt(zmq.RCVHWM, 100)
        socket.setsockopt(zmq.SUBSCRIBE, transport.SCENE_TOPIC)
        socket.connect(endpoint)
        poller.register(socket, zmq.POLLIN)
        sockets.append(socket)
    seen: list[list[int]] = [[] for _ in sockets]
    index = {socket: k for k, socket in enumerate(sockets)}
    noblock = int(zmq.NOBLOCK)
    while time.time() < stop_at:
        for socket, _ in poller.poll(50):
            for _ in range(100):
                try:
                    frames = socket.recv_multipart(noblock)
                except zmq.Again:
                    break
                if start_at <= time.time() < stop_at:
                    sequence = _sequence(frames[-1])
                    if sequence is not None:
                        seen[index[socket]].append(sequence)
    connection.send(seen)
    connection.close()
    for socket in sockets:
        socket.close(linger=0)
    context.term()


def _lost(sequences: list[int]) -> tuple[int, int]:
    """Scenes missing between the first and last seen, and the scenes seen."""
    if not sequences:
        return 0, 0
    distinct = len(set(sequences))
    return max(sequences) - min(sequences) + 1 - distinct, distinct


def _watch_run(
    endpoints: list[str], processes: int, seconds: float, server_pid: int, relay_pids: list[int]
) -> dict[str, Any]:
    """Viewers on ``endpoints`` for ``seconds`` (after 2 s to connect); CPU and losses."""
    from footfall.server.bench import _cpu_seconds

    fork = multiprocessing.get_context("fork")
    start_at = time.time() + 2.0
    stop_at = start_at + seconds
    pipes, workers = [], []
    for k in range(processes):
        share = endpoints[k::processes]
        if not share:
            continue
        receiver, sender = fork.Pipe(duplex=False)
        worker = fork.Process(target=_watch, args=(share, start_at, stop_at, sender), daemon=True)
        worker.start()
        pipes.append(receiver)
        workers.append(worker)
    while time.time() < start_at:
        time.sleep(0.01)
    pids = [server_pid, *relay_pids]
    before = {pid: _cpu_seconds(pid) for pid in pids}
    wall = time.monotonic()
    while time.time() < stop_at:
        time.sleep(0.05)
    elapsed = time.monotonic() - wall
    cpu = {pid: (_cpu_seconds(pid) - before[pid]) / elapsed for pid in pids}
    seen = [row for pipe in pipes if pipe.poll(30.0) for row in pipe.recv()]
    for worker in workers:
        worker.join(timeout=10)
        if worker.is_alive():
            worker.kill()
    losses = [_lost(row) for row in seen]
    return {
        "viewers": len(endpoints),
        "viewers_reporting": len(seen),
        "master_cpu_fraction": round(cpu[server_pid], 4),
        "relay_cpu_fractions": [round(cpu[pid], 4) for pid in relay_pids],
        "scenes_seen_per_viewer_min": min((s for _, s in losses), default=0),
        "scenes_lost": sum(lost for lost, _ in losses),
        "viewers_with_losses": sum(lost > 0 for lost, _ in losses),
    }


def measure(args: argparse.Namespace, folder: Path) -> dict[str, Any]:
    """Both runs; the results."""
    from footfall.server import bench as network
    from footfall.server import transport

    base = network._free_base_port()
    started: list[subprocess.Popen] = []

    def start(arguments: list[str], name: str) -> subprocess.Popen:
        process = subprocess.Popen(
            [sys.executable, "-m", "footfall.cli", *arguments],
            stdout=subprocess.DEVNULL,
            stderr=(folder / f"{name}.log").open("wb"),
            start_new_session=True,
        )
        started.append(process)
        return process

    try:
        server = start(["server", "--port", str(base), "--quiet"], "server")
        network._wait_listening(base + 2, server, timeout_s=120.0)
        users = [f"bench-{k:03d}" for k in range(args.operators)]
        start_at = time.time() + 0.5
        with network.LoadGenerators(
            f"tcp://127.0.0.1:{base}", users, 100.0, start_at, start_at + 2 * args.seconds + 60
        ):
            time.sleep(2.0)
            master = transport.ServerAddress("127.0.0.1", base)
            direct = _watch_run([master.scene], 1, args.seconds, server.pid, [])
            relays, ports = [], []
            for k in range(args.relays):
                ports.append(network._free_base_port())
                relays.append(
                    start(["relay", "--server", f"127.0.0.1:{base}", "--port", str(ports[-1]),
                           "--quiet"], f"relay-{k}")
                )  # fmt: skip
            for relay, port in zip(relays, ports, strict=True):
                network._wait_listening(port + transport.SCENE_PORT_OFFSET, relay, 60.0)
            endpoints = [transport.ServerAddress("127.0.0.1", port).scene for port in ports]
            spread = [endpoints[k % len(endpoints)] for k in range(args.viewers)]
            relayed = _watch_run(
                spread, args.viewer_processes, args.seconds, server.pid, [r.pid for r in relays]
            )
    finally:
        for process in reversed(started):
            network.stop_process(process)
    ratio = relayed["master_cpu_fraction"] / max(direct["master_cpu_fraction"], 1e-9)
    return {
        "operators": args.operators,
        "relays": args.relays,
        "seconds": args.seconds,
        "one_viewer_on_the_master": direct,
        "viewers_behind_relays": relayed,
        "master_cpu_ratio": round(ratio, 3),
        "cpu_count": os.cpu_count(),
        "load_average_1min": round(os.getloadavg()[0], 2),
        "meets_target": bool(
            ratio <= TARGET["cpu_ratio"] and relayed["scenes_lost"] == TARGET["lost"]
        ),
    }


def run(args: argparse.Namespace) -> int:
    """Measure and print; 2 on bad options."""
    if not (
        1 <= args.operators <= 256
        and 1 <= args.viewers <= 1000
        and 1 <= args.relays <= 16
        and 1 <= args.viewer_processes <= 64
        and 0 < args.seconds <= 600
    ):
        print(
            "footfall bench relay: expected 1..256 operators, 1..1000 viewers, 1..16 relays, "
            "1..64 viewer processes, 0 < seconds <= 600",
            file=sys.stderr,
        )
        return 2
    print(
        f"bench relay: {args.operators} operators; 1 viewer on the master, then "
        f"{args.viewers} viewers behind {args.relays} relays, {args.seconds:g} s each",
        file=sys.stderr,
    )
    with tempfile.TemporaryDirectory(prefix="footfall-relay-") as folder:
        results = measure(args, Path(folder))
    print(json.dumps(results, indent=2))
    if args.json is not None:
        args.json.write_text(json.dumps(results, indent=2) + "\n")
    return 0
