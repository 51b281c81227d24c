"""``footfall bench network``: N clients at R Hz through a real server subprocess.

Layout: the server runs as ``footfall server`` in its own process; load
generators (``--generators`` processes, forked) each drive a share of the
clients, one DEALER socket per client, sending pre-built ``AvatarState``
messages (only the sequence and timestamps are appended per send: protobuf's
last-field-wins rule) spread evenly over the tick; the benchmark process is
the viewer, subscribed to full scenes and update batches.

Measured: end-to-end latency from the client stamping ``send_time_s`` just
before sending to the viewer receiving the first scene message that holds
that state (p50/p99/max, ms); states lost (sent during the measured window
and never seen by the viewer); server CPU as a fraction of one core, from
``/proc/PID/stat`` (utime + stime) over the measured window, and the share
of it spent by ZeroMQ's I/O thread (TCP, in the kernel mostly).
"""

from __future__ import annotations

import argparse
import json
import math
import multiprocessing
import os
import signal
import struct
import subprocess
import sys
import tempfile
import time
from multiprocessing.connection import Connection
from pathlib import Path
from typing import Any

import numpy as np

from footfall.processes import die_with_parent, terminate_on_signals

TARGET = {"clients": 64, "rate_hz": 100.0, "lost": 0, "latency_ms_p99": 5.0, "cpu": 0.5}
FLOOD_TARGET = {"hostile": 4, "p99_ratio": 1.5, "lost": 0}
"""Issue 23's fairness goal: with 4 flooders the operators' p99 within 1.5x of no flood."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``footfall bench network``."""
    parser.add_argument("--clients", type=int, default=64, help="simulated clients")
    parser.add_argument("--rate", type=float, default=100.0, help="states per client per s")
    parser.add_argument("--seconds", type=float, default=10.0, help="measured duration, s")
    parser.add_argument("--warmup", type=float, default=2.0, help="unmeasured start, s")
    parser.add_argument("--generators", type=int, default=2, help="load generator processes")
    parser.add_argument(
        "--segments", type=int, default=21, help="segments per avatar (the body has 21)"
    )
    parser.add_argument("--port", type=int, default=0, help="base port (0: pick a free one)")
    parser.add_argument(
        "--hostile",
        type=int,
        default=0,
        metavar="N",
        help="also run N connections that flood the ingest port as fast as they can with "
        "garbage, wrong message types and extra frames while the clients stream (default 0)",
    )
    parser.add_argument(
        "--pairs",
        type=int,
        default=0,
        metavar="K",
        help="with --hostile: K runs without the flood and K with it, alternating in this "
        "one command, and the ratio of the operators' p99 with the flood to the run before "
        "it (a loaded machine's drift falls on both halves of a pair)",
    )
    parser.add_argument(
        "--hostile-target",
        choices=("server", "sink"),
        default="server",
        help="where the flood goes: the server, or a separate process that reads and "
        "discards it (the same load on the machine without the server's share of it: "
        "tells the server's own fairness from CPU contention)",
    )
    parser.add_argument(
        "--server-nice",
        type=int,
        default=0,
        metavar="N",
        help="run the server at this nice value, also as its scheduler autogroup's "
        "(negative needs root; shields it from a loaded machine, the CPU figure stays its own)",
    )
    parser.add_argument(
        "--bench-nice",
        type=int,
        default=0,
        metavar="N",
        help="run the load generators and the viewer at this autogroup nice value "
        "(restored at the end; negative needs root)",
    )
    parser.add_argument(
        "--cost-only",
        action="store_true",
        help="only the server's CPU per state, in-process over inproc sockets (no TCP, no "
        "scheduling waits: the figure that a loaded machine distorts least)",
    )
    parser.add_argument("--json", type=Path, metavar="OUT", help="also write the results here")


def _free_base_port() -> int:
    import socket

    for _ in range(100):
        with socket.socket() as probe:
            probe.bind(("127.0.0.1", 0))
            base = probe.getsockname()[1]
        if base > 65000:
            continue
        holders = []
        try:
            for port in (base, base + 1, base + 2):
                holder = socket.socket()
                holders.append(holder)
                holder.bind(("127.0.0.1", port))
            return base
        except OSError:
            continue
        finally:
            for holder in holders:
                holder.close()
    raise RuntimeError("no free port triple on 127.0.0.1")


def _joints(segments: int) -> int:
    """Joint angles of a body of ``segments`` segments (52 for the 21 of footfall.client.body)."""
    return round(52 * segments / 21)


def _messages(user: str, segments: int, session: str = "") -> tuple[bytes, bytes]:
    """Encoded Skeleton ClientMessage and the AvatarState base of one client.

    ``session`` is the session id (default ``bench-USER``): a restarted client
    is a new session, as a real client's restart is.
    """
    from footfall.proto.footfall.v1 import footfall_pb2 as pb

    session = session or f"bench-{user}"
    rng = np.random.default_rng(abs(hash(user)) % 2**32)
    skeleton = pb.Skeleton(
        user=user,
        session_id=session,
        segment_names=[f"segment_{k}" for k in range(segments)],
        parents=[-1] + [k // 2 for k in range(1, segments)],
        distal_offsets=[0.0, 0.0, -0.2] * segments,
        radii=[0.05] * segments,
        lengths=[0.2] * segments,
        masses=[70.0 / segments] * segments,
        joint_names=[f"joint_{k}" for k in range(_joints(segments))],
        height_m=1.75,
        mass_kg=70.0,
        colour=[0.5, 0.5, 0.5],
    )
    quaternions = rng.normal(size=(segments, 4))
    quaternions /= np.linalg.norm(quaternions, axis=1, keepdims=True)
    state = pb.AvatarState(
        user=user,
        session_id=session,
        method=pb.METHOD_CPS,
        root_position=[0.0, 0.0, 0.95],
        root_orientation=[1.0, 0.0, 0.0, 0.0],
        joint_angles=rng.uniform(-1, 1, _joints(segments)).tolist(),
        segment_positions=rng.uniform(-1, 1, 3 * segments).tolist(),
        segment_orientations=quaternions.ravel().tolist(),
        com_tracked=[0.0, 0.0, 0.95],
        com_body=[0.0, 0.0, 0.97],
        zmp=[0.0, 0.0, 0.0],
        support_polygon=[0.1, 0.1, -0.1, 0.1, -0.1, -0.1, 0.1, -0.1],
        metrics={"contact_stability": 0.98, "steps": 3.0},
    )
    state.left_foot.position[:] = [0.0, 0.1, 0.0]
    state.right_foot.position[:] = [0.0, -0.1, 0.0]
    state.plan.status = pb.PLAN_STATUS_CAPTURED
    state.plan.landing[:] = [0.0, 0.0, 0.0]
    state.plan.duration_s = math.inf
    state.plan.alpha = 0.5
    state.plan.omega_i = 3.2
    state.plan.region_index = -1
    return pb.ClientMessage(skeleton=skeleton).SerializeToString(), state.SerializeToString()


_GENERATOR_TICK_S = 0.0005
"""Least time between two wake-ups of a load generator: whatever fell due
meanwhile is sent then, each state stamped as it is sent (a client is at
most this late on its schedule, never early, and keeps its rate)."""


def _capacity(start_at: float, stop_at: float, rate_hz: float) -> int:
    """Room for every sequence one client can send between the two times.

    The generators and the bench viewer size their arrays with it.
    """
    return math.ceil((stop_at - start_at) * rate_hz) + 2


def _schedule(phases: list[float], period: float, start_at: float) -> tuple[list[int], list[float]]:
    """Send order of the clients within a tick, and their first due times."""
    order = sorted(range(len(phases)), key=lambda index: phases[index])
    return order, [start_at + phases[index] * period for index in order]


CATCH_UP_S = 0.25
"""A generator's tick overdue by more than this is skipped, not sent late, s."""


def _generate(
    ingest: str,
    users: list[str],
    phases: list[float],
    rate_hz: float,
    segments: int,
    start_at: float,
    stop_at: float,
    connection: Connection,
    session: str = "",
    skeleton_every_s: float = 0.0,
) -> None:
    """One load generator process: send every user's states on schedule.

    ``session``: appended to every user's session id (a restarted client).
    ``skeleton_every_s``: also send each skeleton again this often (0: once), as
    a real client answers a restarted server's request for it.
    SIGTERM ends the sending early; what was sent is reported either way. A tick
    overdue by more than ``CATCH_UP_S`` (a stalled process) is skipped, not sent.

    Every user has its own DEALER (its own TCP connection) and sends one
    complete ``AvatarState`` per ``1 / rate_hz`` at its phase of the tick.
    The messages are pre-encoded; per send only the sequence and the two
    timestamps are appended (protobuf's last-field-wins rule), the timestamps
    taken just before the send. The clients fall due in a fixed order, so
    the loop walks that order instead of scanning every client per wake-up,
    and what was sent is kept in preallocated arrays (no per-send objects).
    """
    import zmq

    from footfall.server import wire

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    stopping: list[int] = []
    signal.signal(signal.SIGTERM, lambda signum, frame: stopping.append(signum))
    die_with_parent()  # a bench killed by SIGKILL must not leave its load behind
    context = zmq.Context()
    sockets = []
    skeletons = []
    heads: list[dict[int, bytes]] = []
    bases = []
    tag_sequence, tag_tracking, tag_send = (
        wire.varint(3 << 3),
        wire.varint(4 << 3 | 1),
        wire.varint(5 << 3 | 1),
    )
    for user in users:
        socket = context.socket(zmq.DEALER)
        socket.setsockopt(zmq.LINGER, 0)
        socket.setsockopt(zmq.SNDHWM, 10_000)
        socket.connect(ingest)
        skeleton, base = _messages(user, segments, f"bench-{user}{session}" if session else "")
        socket.send(skeleton)
        skeletons.append(skeleton)
        sockets.append(socket)
        bases.append(base)
        heads.append({})
    period = 1.0 / rate_hz
    order, due = _schedule(phases, period, start_at)
    capacity = _capacity(start_at, stop_at, rate_hz)
    stamps = np.full((len(users), capacity), np.nan)  # [client, sequence]: send time
    sequences = [0] * len(users)
    dropped = skipped = 0
    pack, now_s, sleep, varint = struct.pack, time.time, time.sleep, wire.varint
    noblock = int(zmq.NOBLOCK)
    position, rounds = 0, 0  # next client in ``order``; completed rounds
    next_skeletons = now_s() + skeleton_every_s if skeleton_every_s > 0 else math.inf
    while True:
        now = now_s()
        if now >= stop_at or stopping:
            break
        if now >= next_skeletons:
            next_skeletons = now + skeleton_every_s
            for socket, skeleton in zip(sockets, skeletons, strict=True):
                try:
                    socket.send(skeleton, noblock)
                except zmq.Again:
                    pass
        while due[position] + rounds * period <= now:
            index = order[position]
            if now - (due[position] + rounds * period) > CATCH_UP_S:
                # a tick long past (the process was stalled): skipped, as a client's
                # loop does, instead of a burst of every missed state at once
                skipped += 1
                position += 1
                if position == len(order):
                    position, rounds = 0, rounds + 1
                continue
            sequence = sequences[index]
            sequences[index] = sequence + 1
            encoded_sequence = varint(sequence)
            head = heads[index].get(len(encoded_sequence))
            if head is None:  # the field 1 header, for this length of the sequence
                size = len(bases[index]) + 1 + len(encoded_sequence) + 18
                head = b"\x0a" + varint(size) + bases[index] + tag_sequence
                heads[index][len(encoded_sequence)] = head
            stamp = now_s()
            packed = pack("<d", stamp)
            try:
                sockets[index].send(
                    b"".join((head, encoded_sequence, tag_tracking, packed, tag_send, packed)),
                    noblock,
                )
                stamps[index, sequence] = stamp
            except zmq.Again:
                dropped += 1
            position += 1
            if position == len(order):
                position, rounds = 0, rounds + 1
        wake = due[position] + rounds * period
        sleep(max(wake - now_s(), _GENERATOR_TICK_S))
    sent = []
    for index in range(len(users)):
        row = stamps[index, : sequences[index]]
        kept = np.flatnonzero(~np.isnan(row))
        sent.append((kept, row[kept]))
    connection.send(
        {"users": users, "sent": sent, "dropped": dropped, "skipped": skipped, "session": session}
    )
    connection.close()
    for socket in sockets:
        socket.close(linger=0)
    context.term()


def _flood(
    ingest: str, start_at: float, stop_at: float, connection: Connection, rate_hz: float = 0.0
) -> None:
    """One hostile connection: garbage from ``start_at`` to ``stop_at``.

    As fast as it goes, or about ``rate_hz`` messages per second when given.
    """
    import zmq

    from footfall.proto.footfall.v1 import footfall_pb2 as pb

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    die_with_parent()
    # the flooders stand for remote hosts, whose CPU is not the server's: on a small
    # machine they may only take what the server and the clients leave
    os.nice(19)
    context = zmq.Context()
    socket = context.socket(zmq.DEALER)
    socket.setsockopt(zmq.LINGER, 0)
    socket.setsockopt(zmq.SNDHWM, 100_000)
    socket.connect(ingest)
    payloads = [
        b"\x00\xff definitely not protobuf",
        pb.SceneState(sequence=1).SerializeToString(),  # a valid message of the wrong type
        os.urandom(200),
    ]
    sent = 0
    noblock, more = int(zmq.NOBLOCK), int(zmq.SNDMORE)
    while time.time() < start_at:
        time.sleep(0.01)
    pause = (len(payloads) + 1) / rate_hz if rate_hz > 0 else 0.0
    while time.time() < stop_at:
        try:
            for payload in payloads:
                socket.send(payload, noblock)
            socket.send(b"extra", noblock | more)  # a message of two frames
            socket.send(b"frames", noblock)
            sent += len(payloads) + 1
            if pause:
                time.sleep(pause)
        except zmq.Again:
            time.sleep(0.0005)
    connection.send({"hostile_sent": sent})
    connection.close()
    socket.close(linger=0)
    context.term()


class LoadGenerators:
    """Operators simulated by ``_generate`` processes, for benchmarks that need a loaded server.

    A context manager: the processes start on entry (sending from
    ``start_at`` to ``stop_at``, wall clock) and are stopped (SIGTERM), their
    reports read and the processes reaped on exit.

    Args:
        ingest: The server's ingest endpoint.
        users: One user name per simulated operator.
        rate_hz: States per operator per second.
        start_at: Wall-clock time of the first sends, s.
        stop_at: Wall-clock time after which they stop by themselves, s.
        processes: Generator processes the operators are shared among.
    """

    def __init__(
        self,
        ingest: str,
        users: list[str],
        rate_hz: float,
        start_at: float,
        stop_at: float,
        processes: int = 2,
    ) -> None:
        self._arguments = (ingest, users, rate_hz, start_at, stop_at, processes)
        self._processes: list[Any] = []
        self._pipes: list[Connection] = []

    def __enter__(self) -> LoadGenerators:
        ingest, users, rate_hz, start_at, stop_at, processes = self._arguments
        fork = multiprocessing.get_context("fork")
        for g in range(processes):
            share = users[g::processes]
            if not share:
                continue
            receiver, sender = fork.Pipe(duplex=False)
            phases = [(k + 0.5) / len(share) for k in range(len(share))]
            process = fork.Process(
                target=_generate,
                args=(ingest, share, phases, rate_hz, 21, start_at, stop_at, sender),
                daemon=True,
            )
            process.start()
            self._processes.append(process)
            self._pipes.append(receiver)
        return self

    def __exit__(self, *exc: object) -> None:
        for process in self._processes:
            if process.pid is not None and process.is_alive():
                os.kill(process.pid, signal.SIGTERM)
        for pipe in self._pipes:  # they report what they sent before they exit
            if pipe.poll(10.0):
                pipe.recv()
        for process in self._processes:
            process.join(timeout=5)
            if process.is_alive():
                process.kill()


def stop_process(process: subprocess.Popen) -> None:
    """SIGTERM, then SIGKILL after 10 s; reaped either way."""
    if process.poll() is None:
        process.send_signal(signal.SIGTERM)
        try:
            process.wait(timeout=10)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait(timeout=5)


def _sink(port: int, stop_at: float) -> None:
    """A ROUTER that reads and discards everything until ``stop_at`` (``--hostile-target sink``)."""
    import zmq

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    die_with_parent()
    context = zmq.Context()
    socket = context.socket(zmq.ROUTER)
    socket.setsockopt(zmq.LINGER, 0)
    socket.bind(f"tcp://127.0.0.1:{port}")
    noblock = int(zmq.NOBLOCK)
    while time.time() < stop_at:
        if socket.poll(50, zmq.POLLIN):
            for _ in range(1000):
                try:
                    socket.recv(noblock)
                except zmq.Again:
                    break
    socket.close(linger=0)
    context.term()


def _wait_listening(port: int, server: subprocess.Popen, timeout_s: float) -> None:
    """Wait until the server accepts TCP connections on ``port``.

    Plain sockets, no ZeroMQ: the load generators are forked afterwards and
    must not inherit a ZeroMQ context.
    """
    import socket

    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if server.poll() is not None:
            raise RuntimeError(f"the server exited with status {server.returncode}")
        try:
            with socket.create_connection(("127.0.0.1", port), timeout=0.5):
                return
        except OSError:
            time.sleep(0.05)
    raise RuntimeError(f"the server did not listen on port {port} within {timeout_s:g} s")


def measure_cost(clients: int, ticks: int, segments: int) -> dict[str, Any]:
    """CPU of the server's ingest path per state, in-process.

    ``clients`` DEALERs queue ``ticks`` states each on an inproc ROUTER; the
    server then drains, screens, checks (batched) and admits them exactly as
    its loop does, timed with ``time.process_time``.
    """
    import zmq

    from footfall.server import wire
    from footfall.server.service import MasterServer, ServerConfig

    context = zmq.Context()
    server = MasterServer(ServerConfig(port=_free_base_port()), context=context)
    try:
        server.ingest.bind(f"inproc://bench-{os.getpid()}")
        dealers, bases = [], []
        for index in range(clients):
            dealer = context.socket(zmq.DEALER)
            dealer.setsockopt(zmq.SNDHWM, 0)
            dealer.setsockopt(zmq.LINGER, 0)
            dealer.connect(f"inproc://bench-{os.getpid()}")
            skeleton, base = _messages(f"bench-{index:03d}", segments)
            dealer.send(skeleton)
            dealers.append(dealer)
            bases.append(base)
        time.sleep(0.2)
        server._drain_ingest([])  # the skeletons
        for sequence in range(ticks):
            for dealer, base in zip(dealers, bases, strict=True):
                stamp = struct.pack("<d", time.time())
                inner = b"".join(
                    (base, wire.varint_field(3, sequence), b"\x21", stamp, b"\x29", stamp)
                )
                dealer.send(wire.length_field(1, inner))
        time.sleep(0.5)
        forwarded: list[bytes] = []
        started = time.process_time()
        while True:
            count = len(forwarded)
            server._drain_ingest(forwarded)
            if len(forwarded) == count:
                break
        cpu_s = time.process_time() - started
        for dealer in dealers:
            dealer.close(linger=0)
    finally:
        server.close()
        context.term()
    return {
        "clients": clients,
        "states": len(forwarded),
        "segments": segments,
        "rejected": dict(server.rejections.counts),
        "server_cpu_us_per_state": round(cpu_s / max(1, len(forwarded)) * 1e6, 2),
        "load_average_1min": round(os.getloadavg()[0], 2),
    }


def _cpu_seconds(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _io_thread_seconds(pid: int) -> float:
    """CPU time of the process's ZeroMQ I/O threads (the rest is Python's), in s."""
    total = 0.0
    for task in Path(f"/proc/{pid}/task").iterdir():
        try:
            if task.joinpath("comm").read_text().startswith("ZMQbg/IO"):
                fields = task.joinpath("stat").read_text().rsplit(")", 1)[1].split()
                total += (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
        except OSError:  # a thread that just ended
            continue
    return total


def _prepare_server(nice: int) -> None:
    """In the server child before exec: die with the bench, then take its nice value."""
    die_with_parent()  # a bench killed by SIGKILL must not leave its server behind
    if nice:
        os.nice(nice)


def measure(args: argparse.Namespace) -> dict[str, Any]:
    """Run the benchmark; the results dictionary."""
    base = args.port or _free_base_port()
    server_log = tempfile.TemporaryFile()
    server = subprocess.Popen(
        [sys.executable, "-m", "footfall.cli", "server", "--port", str(base), "--quiet"],
        stdout=subprocess.DEVNULL,
        stderr=server_log,
        start_new_session=True,
        preexec_fn=lambda: _prepare_server(args.server_nice),
    )
    if args.server_nice:
        # Linux autogroup scheduling shares CPU between sessions first; the
        # server has a session of its own, so its nice value must be the group's.
        try:
            Path(f"/proc/{server.pid}/autogroup").write_text(str(args.server_nice))
        except OSError:
            pass
    generators: list[Any] = []
    try:
        _wait_listening(base + 2, server, timeout_s=120.0)  # the last port it binds
        users = [f"bench-{k:03d}" for k in range(args.clients)]
        phases = [k / args.clients for k in range(args.clients)]
        start_at = time.time() + 1.0
        measure_from = start_at + args.warmup
        stop_at = measure_from + args.seconds
        fork = multiprocessing.get_context("fork")
        pipes = []
        for g in range(args.generators):
            receiver, sender = fork.Pipe(duplex=False)
            process = fork.Process(
                target=_generate,
                args=(
                    f"tcp://127.0.0.1:{base}",
                    users[g :: args.generators],
                    phases[g :: args.generators],
                    args.rate,
                    args.segments,
                    start_at,
                    stop_at,
                    sender,
                ),
                daemon=True,
            )
            process.start()
            generators.append(process)
            pipes.append(receiver)
        hostile_pipes = []
        flood_at = f"tcp://127.0.0.1:{base}"
        if args.hostile and args.hostile_target == "sink":
            sink_port = _free_base_port()
            sink = fork.Process(target=_sink, args=(sink_port, stop_at + 1.0), daemon=True)
            sink.start()
            generators.append(sink)
            flood_at = f"tcp://127.0.0.1:{sink_port}"
        for _ in range(args.hostile):
            receiver, sender = fork.Pipe(duplex=False)
            process = fork.Process(
                target=_flood,
                args=(flood_at, measure_from - 0.5, stop_at, sender),
                daemon=True,
            )
            process.start()
            generators.append(process)
            hostile_pipes.append(receiver)
        import zmq

        from footfall.proto.footfall.v1 import footfall_pb2 as pb
        from footfall.server import transport
        from footfall.server.probe_cli import query

        context = zmq.Context()
        viewer = context.socket(zmq.SUB)
        viewer.setsockopt(zmq.LINGER, 0)
        viewer.setsockopt(zmq.RCVHWM, 100_000)
        viewer.setsockopt(zmq.SUBSCRIBE, transport.UPDATE_TOPIC)
        address = transport.ServerAddress("127.0.0.1", base)
        viewer.connect(address.scene)
        # latency of each (client, sequence) at its first sighting, preallocated
        # (a dict of 10^5 tuples would cost the viewer loop garbage collections)
        capacity = _capacity(start_at, stop_at, args.rate)
        rows = {user: k for k, user in enumerate(users)}
        first_seen: list[list[float | None]] = [[None] * capacity for _ in users]
        receive, noblock = viewer.recv_multipart, int(zmq.NOBLOCK)
        cpu_start = cpu_end = None
        wall_start = wall_end = io_start = io_end = 0.0
        # server -> viewer: each update's receipt against its server_time_s stamp
        forwarding = np.full(_capacity(start_at, stop_at, 2000.0), np.nan)
        updates = 0
        deadline = stop_at + 1.0
        print(
            f"bench network: {args.clients} clients x {args.rate:g} Hz for {args.seconds:g} s "
            f"(+{args.warmup:g} s warm-up), server on {address.ingest}"
            + (f", {args.hostile} flooding connections" if args.hostile else ""),
            file=sys.stderr,
        )
        while True:
            now = time.time()
            if cpu_start is None and now >= measure_from:
                cpu_start, wall_start = _cpu_seconds(server.pid), time.monotonic()
                io_start = _io_thread_seconds(server.pid)
            if cpu_end is None and now >= stop_at:
                cpu_end, wall_end = _cpu_seconds(server.pid), time.monotonic()
                io_end = _io_thread_seconds(server.pid)
            if now >= deadline:
                break
            if server.poll() is not None:
                server_log.seek(0)
                raise RuntimeError(f"the server exited early: {server_log.read().decode()}")
            if not viewer.poll(10, zmq.POLLIN):
                continue
            for _ in range(1000):
                try:
                    frames = receive(noblock)
                except zmq.Again:
                    break
                received = time.time()
                # the view keeps arrays as bytes (parsed lighter); a fresh one per message,
                # as a reused upb message keeps every message it ever parsed
                message = pb.SceneStateView()
                message.ParseFromString(frames[1])
                if measure_from <= received < stop_at and updates < forwarding.size:
                    forwarding[updates] = received - message.server_time_s
                    updates += 1
                for state in message.avatars:
                    row = rows.get(state.user)
                    sequence = state.sequence
                    if row is None or sequence >= capacity:
                        continue  # not a bench client's: never counted as received
                    seen = first_seen[row]
                    if seen[sequence] is None:
                        seen[sequence] = received - state.send_time_s
        probe = query(address, 2.0, context=context)
        viewer.close(linger=0)
        context.term()
        reports = [pipe.recv() for pipe in pipes if pipe.poll(10.0)]
        hostile_reports = [pipe.recv() for pipe in hostile_pipes if pipe.poll(10.0)]
    finally:
        for process in generators:
            process.join(timeout=5)
            if process.is_alive():
                process.kill()
        stop_process(server)
    if len(reports) != args.generators:
        raise RuntimeError("a load generator did not report")
    measured_sent = 0
    lost = 0
    latencies = []
    dropped = sum(report["dropped"] for report in reports)
    skipped = sum(report["skipped"] for report in reports)
    for report in reports:
        for user, (sequences, stamps) in zip(report["users"], report["sent"], strict=True):
            window = (stamps >= measure_from) & (stamps < stop_at)
            seen = np.array(first_seen[rows[user]], dtype=float)[sequences[window]]  # None: NaN
            measured_sent += int(window.sum())
            lost += int(np.isnan(seen).sum())
            latencies.append(seen[~np.isnan(seen)] * 1000.0)
    values = np.concatenate(latencies) if latencies else np.empty(0)
    received_count = values.size
    if not received_count:
        values = np.full(1, np.nan)
    p50, p99 = np.percentile(values, [50, 99])
    cpu_fraction = (
        (cpu_end - cpu_start) / (wall_end - wall_start)
        if cpu_start is not None and cpu_end is not None
        else math.nan
    )
    measured = cpu_start is not None and cpu_end is not None
    io_fraction = (io_end - io_start) / (wall_end - wall_start) if measured else math.nan
    hops = forwarding[:updates] * 1000.0
    hop_p50, hop_p99, hop_max = (
        (*np.percentile(hops, [50, 99]), hops.max()) if hops.size else (math.nan,) * 3
    )
    results = {
        "clients": args.clients,
        "rate_hz": args.rate,
        "seconds": args.seconds,
        "segments": args.segments,
        "generators": args.generators,
        "server_nice": args.server_nice,
        "sent": measured_sent,
        "received": received_count,
        "lost": lost + dropped,
        "dropped_at_clients": dropped,
        "late_ticks_skipped": skipped,
        "latency_ms_p50": round(float(p50), 4),
        "latency_ms_p99": round(float(p99), 4),
        "latency_ms_max": round(float(values.max()), 4),
        "server_to_viewer_ms_p50": round(float(hop_p50), 4),
        "server_to_viewer_ms_p99": round(float(hop_p99), 4),
        "server_to_viewer_ms_max": round(float(hop_max), 4),
        "server_updates_received": updates,
        "server_cpu_fraction": round(float(cpu_fraction), 4),
        "server_cpu_io_thread_fraction": round(float(io_fraction), 4),
        "server_cpu_us_per_state": (
            round(float((cpu_end - cpu_start) / measured_sent * 1e6), 2)
            if cpu_start is not None and cpu_end is not None and measured_sent
            else None
        ),
        "hostile_connections": args.hostile,
        "hostile_target": args.hostile_target if args.hostile else None,
        "hostile_sent": sum(report["hostile_sent"] for report in hostile_reports),
        "server_rejected": dict(probe.rejected) if probe is not None else None,
        "server_accepted": probe.accepted if probe is not None else None,
        "server_ingest_latency_ms_p50": (
            round(probe.ingest_latency.p50_ms, 4) if probe is not None else None
        ),
        "server_ingest_latency_ms_p99": (
            round(probe.ingest_latency.p99_ms, 4) if probe is not None else None
        ),
        "cpu_count": os.cpu_count(),
        "load_average_1min": round(os.getloadavg()[0], 2),
    }
    results["meets_target"] = bool(
        results["lost"] == 0
        and results["latency_ms_p99"] <= TARGET["latency_ms_p99"]
        and results["server_cpu_fraction"] <= TARGET["cpu"]
    )
    return results


PAIR_KEYS = ("latency_ms_p50", "latency_ms_p99", "lost", "server_cpu_fraction",
             "hostile_sent", "load_average_1min")  # fmt: skip


def measure_pairs(args: argparse.Namespace) -> dict[str, Any]:
    """``--pairs K``: K runs without the flood and K with it, alternating; their p99 ratios.

    Each run is a ``footfall bench network`` process of its own, as a separate command
    would be: two runs in one process lost states at random (cause not found;
    docs/experiments.md).
    """

    def one_run(hostile: int) -> dict[str, Any]:
        with tempfile.TemporaryDirectory() as folder:
            out = Path(folder) / "run.json"
            argv = [sys.executable, "-m", "footfall.cli", "bench", "network",
                    "--clients", str(args.clients), "--rate", str(args.rate),
                    "--seconds", str(args.seconds), "--warmup", str(args.warmup),
                    "--generators", str(args.generators), "--segments", str(args.segments),
                    "--hostile", str(hostile), "--hostile-target", args.hostile_target,
                    "--server-nice", str(args.server_nice), "--json", str(out)]  # fmt: skip
            run = subprocess.run(argv, stdout=subprocess.DEVNULL, check=False)
            if run.returncode != 0:
                raise RuntimeError(f"a run of the pair exited {run.returncode}")
            return dict(json.loads(out.read_text()))

    pairs = []
    for k in range(args.pairs):
        print(f"bench network: pair {k + 1} of {args.pairs}", file=sys.stderr)
        without, with_flood = one_run(0), one_run(args.hostile)
        pairs.append({
            "without": {key: without[key] for key in PAIR_KEYS},
            "with": {key: with_flood[key] for key in PAIR_KEYS},
            "server_rejected": with_flood["server_rejected"],
            "p99_ratio": round(with_flood["latency_ms_p99"] / without["latency_ms_p99"], 3),
        })  # fmt: skip
    ratios = [pair["p99_ratio"] for pair in pairs]
    lost = sum(pair["with"]["lost"] + pair["without"]["lost"] for pair in pairs)
    return {
        "clients": args.clients,
        "rate_hz": args.rate,
        "seconds": args.seconds,
        "hostile_connections": args.hostile,
        "hostile_target": args.hostile_target,
        "pairs": pairs,
        "p99_ratio_median": round(float(np.median(ratios)), 3),
        "p99_ratio_worst": max(ratios),
        "lost": lost,
        "target": FLOOD_TARGET,
        "cpu_count": os.cpu_count(),
        "meets_target": bool(
            lost == FLOOD_TARGET["lost"] and float(np.median(ratios)) <= FLOOD_TARGET["p99_ratio"]
        ),
    }


def run(args: argparse.Namespace) -> int:
    """Measure and print; 2 on bad options."""
    if not (1 <= args.clients <= 1000 and 0 < args.rate <= 1000 and 0 < args.seconds <= 3600):
        print(
            "footfall bench network: expected 1..1000 clients, 0 < rate <= 1000, "
            "0 < seconds <= 3600",
            file=sys.stderr,
        )
        return 2
    if not 0 <= args.hostile <= 64:
        print("footfall bench network: expected 0..64 --hostile connections", file=sys.stderr)
        return 2
    if not (1 <= args.generators <= args.clients and 0.5 <= args.warmup <= 600):
        print(
            "footfall bench network: expected 1 <= generators <= clients, "
            "0.5 s <= warm-up <= 600 s",
            file=sys.stderr,
        )
        return 2
    if args.pairs and not (args.hostile and 1 <= args.pairs <= 20 and not args.cost_only):
        print("footfall bench network: --pairs K needs --hostile N and 1 <= K <= 20",
              file=sys.stderr)  # fmt: skip
        return 2
    if args.cost_only:
        results = measure_cost(args.clients, max(1, round(args.rate * args.seconds)), args.segments)
    else:
        autogroup = Path("/proc/self/autogroup")
        previous = None
        if args.bench_nice:
            try:
                previous = autogroup.read_text().split("nice")[-1].strip()
                autogroup.write_text(str(args.bench_nice))
            except OSError as error:
                print(f"footfall bench network: cannot set --bench-nice: {error}", file=sys.stderr)
        try:
            with terminate_on_signals():  # SIGTERM/SIGHUP run the clean-up in measure()
                results = measure_pairs(args) if args.pairs else measure(args)
        finally:
            if previous is not None:
                autogroup.write_text(previous)
        results["bench_nice"] = args.bench_nice
    text = json.dumps(results, indent=2)
    print(text)
    if args.json is not None:
        args.json.write_text(text + "\n")
    return 0
