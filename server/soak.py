"""``footfall bench soak``: many operators for minutes while faults are injected.

The layout of ``footfall bench network`` (a real server subprocess, load
generator processes of lightweight clients, this process as the viewer), run
for ``--minutes`` while, on a fixed schedule:

* clients are stopped (SIGTERM) and restarted at random, each restart a new
  session, as a real client's is;
* the server is restarted twice (at a third and two thirds of the run);
* one client's network is cut for ``CUT_S``: with ``--compose``, one real
  client's container is taken off the stack's network (``docker network
  disconnect``, then ``connect``); without, one generator is stopped
  (SIGSTOP, then SIGCONT: its sockets fall silent as a cut cable makes them);
* a flooding connection (``footfall.server.bench._flood``) sends garbage at
  ``FLOOD_RATE_HZ`` throughout.

With ``--compose FILE`` the server and the three real clients of the compose
file (``footfall.demo.OPERATORS``) run in containers (``ComposeStack``), the
server's restarts are its container's, and the generators, the flooder and
the viewer reach it through its published ports on 127.0.0.1.

Reported: states lost outside the injected outages (a server restart's window
runs from ``IN_FLIGHT_S`` before its kill to ``SETTLE_S`` after it listens again, a client restart's
and the cut's from the fault until that client's avatar is back), the server's
memory (VmRSS) at the start and end of each of its lifetimes, and for every
fault how long until every affected avatar was back in the viewer's scene.
"""

from __future__ import annotations

import argparse
import json
import math
import multiprocessing
import os
import random
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np

from footfall.processes import signals_ignored, terminate_on_signals
from footfall.server import bench
from footfall.server.compose import ComposeStack

CUT_S = 3.0
"""How long the cut client's traffic stops, s."""
IN_FLIGHT_S = 0.1
"""Before a server's kill: states sent then are still in flight, part of its outage, s."""
SETTLE_S = 1.0
"""After a restarted server listens: the end of its outage window, s."""
FLOOD_RATE_HZ = 5000.0
"""Messages per second of the soak's flooder (three times a client's budget)."""
WARMUP_S = 5.0
"""Unfaulted start, s (the first memory figure is taken at its end)."""
TARGET = {"memory_growth": 0.10, "lost": 0, "back_within_s": 2.5}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``footfall bench soak``."""
    parser.description = __doc__.split("\n\n")[0] if __doc__ else None
    parser.add_argument("--minutes", type=float, default=10.0, help="length of the soak, min")
    parser.add_argument("--clients", type=int, default=64, help="simulated operators")
    parser.add_argument("--rate", type=float, default=100.0, help="states per operator per s")
    parser.add_argument("--generators", type=int, default=8, help="client processes")
    parser.add_argument("--restarts", type=int, default=6, help="client restarts over the run")
    parser.add_argument("--seed", type=int, default=0, help="seed of the fault schedule")
    parser.add_argument(
        "--compose",
        type=Path,
        metavar="FILE",
        help="run the server and three real clients in this compose file's stack "
        "(docker-compose.yml of the checkout; the image from docker/build-images.sh): the "
        "server's restarts are its container's and the cut is `docker network disconnect` of "
        "a client's container; the generators make up the rest of --clients",
    )
    parser.add_argument(
        "--image",
        default=os.environ.get("FOOTFALL_IMAGE", "footfall:local"),
        help="with --compose: the Footfall image (default $FOOTFALL_IMAGE or footfall:local)",
    )
    parser.add_argument("--json", type=Path, metavar="OUT", help="also write the results here")


def _rss_mb(pid: int) -> float:
    """Resident memory of a process, MB (NaN when it is gone)."""
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return math.nan


class _Soak:
    """The processes of one soak and what they reported."""

    def __init__(self, args: argparse.Namespace) -> None:
        from footfall.demo import OPERATORS, free_base_port

        self.args = args
        self.stack: ComposeStack | None = None
        self.compose_users: list[str] = []
        if args.compose is not None:
            self.base = free_base_port("127.0.0.1", 15770)
            self.compose_users = [operator.user for operator in OPERATORS]
            self.stack = ComposeStack(
                args.compose, f"footfallsoak{os.getpid()}",
                ["server", *(f"client-{user}" for user in self.compose_users)],
                self.base, args.image,
            )  # fmt: skip
        else:
            self.base = bench._free_base_port()
        self.ingest = f"tcp://127.0.0.1:{self.base}"
        self.fork = multiprocessing.get_context("fork")
        generated = args.clients - len(self.compose_users)
        users = [f"soak-{k:03d}" for k in range(generated)]
        self.groups = [users[g :: args.generators] for g in range(args.generators)]
        self.phases = [[k / generated for k in range(g, generated, args.generators)]
                       for g in range(args.generators)]  # fmt: skip
        self.generators: dict[int, Any] = {}
        self.pipes: dict[int, Any] = {}
        self.reports: list[dict[str, Any]] = []
        self.incarnations = [0] * args.generators
        self.server: subprocess.Popen | None = None
        self.server_log = tempfile.TemporaryFile()
        self.lifetimes: list[dict[str, float]] = []

    def server_pid(self) -> int | None:
        """The server's process on this machine (None while it is down)."""
        if self.stack is not None:
            return self.stack.main_pid("server")
        return None if self.server is None else self.server.pid

    def start_server(self) -> float:
        """Start the server (with --compose: its container, the stack on the first call).

        The time it answers.
        """
        if self.stack is not None:
            if self.lifetimes:
                self.stack.start("server")
            else:
                self.stack.remove_stale("footfallsoak")
                self.stack.up()
            self._wait_answering()
        else:
            self.server = subprocess.Popen(
                [sys.executable, "-m", "footfall.cli", "server", "--port", str(self.base),
                 "--quiet"],
                stdout=subprocess.DEVNULL, stderr=self.server_log, start_new_session=True,
            )  # fmt: skip
            bench._wait_listening(self.base + 2, self.server, timeout_s=120.0)
        self.lifetimes.append({"started_s": time.time()})
        return time.time()

    def _wait_answering(self, timeout_s: float = 120.0) -> None:
        """Wait until the server's control socket answers a probe.

        (A published port listens on the host even while its container is down.)
        """
        from footfall.server import transport
        from footfall.server.probe_cli import query

        address = transport.ServerAddress("127.0.0.1", self.base)
        deadline = time.monotonic() + timeout_s
        while query(address, 0.5) is None:
            if time.monotonic() > deadline:
                raise RuntimeError(f"the compose server did not answer within {timeout_s:g} s")
            time.sleep(0.05)

    def stop_server(self) -> None:
        if not self.lifetimes or "rss_mb_end" in self.lifetimes[-1]:
            return
        pid = self.server_pid()
        self.lifetimes[-1]["rss_mb_end"] = math.nan if pid is None else _rss_mb(pid)
        if self.stack is not None:
            self.stack.stop("server")
            return
        if self.server is None:
            return
        self.server.send_signal(signal.SIGTERM)
        try:
            self.server.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.server.kill()
            self.server.wait(timeout=10)
        self.server = None

    def cut(self, group: int) -> tuple[list[str], float]:
        """Cut one client's network for ``CUT_S``; who is cut, and when it is connected again.

        With a stack, the last real client's container (a generator group otherwise).
        """
        if self.stack is not None:
            user = self.compose_users[-1]
            self.stack.disconnect(f"client-{user}")
            time.sleep(CUT_S)
            self.stack.connect(f"client-{user}")
            return [user], time.time()
        process = self.generators[group]
        os.kill(process.pid, signal.SIGSTOP)
        time.sleep(CUT_S)
        os.kill(process.pid, signal.SIGCONT)
        return self.groups[group], time.time()

    def start_generator(self, group: int, start_at: float, stop_at: float) -> None:
        self.incarnations[group] += 1
        receiver, sender = self.fork.Pipe(duplex=False)
        process = self.fork.Process(
            target=bench._generate,
            args=(self.ingest, self.groups[group], self.phases[group], self.args.rate, 21,
                  start_at, stop_at, sender, f"-{self.incarnations[group]}", 1.0),
            daemon=True,
        )  # fmt: skip
        process.start()
        self.generators[group] = process
        self.pipes[group] = receiver

    def stop_generator(self, group: int) -> None:
        """Stop one client process (SIGTERM) and keep the report of what it sent."""
        process = self.generators.pop(group)
        process.terminate()  # SIGTERM: it stops sending and reports what it sent
        pipe = self.pipes.pop(group)
        if pipe.poll(10.0):  # read while it writes: a full pipe would block it
            self.reports.append(pipe.recv())
        process.join(timeout=10)


def measure(args: argparse.Namespace) -> dict[str, Any]:
    """Run the soak; the results dictionary."""
    import zmq

    from footfall.proto.footfall.v1 import footfall_pb2 as pb
    from footfall.server import transport
    from footfall.server.probe_cli import query

    soak = _Soak(args)
    rng = random.Random(args.seed)
    duration = args.minutes * 60.0
    flooder = None
    context = zmq.Context()
    try:
        soak.start_server()
        start_at = time.time() + 1.0
        begin = start_at + WARMUP_S
        stop_at = begin + duration
        for group in range(args.generators):
            soak.start_generator(group, start_at, stop_at)
        flood_receiver, flood_sender = soak.fork.Pipe(duplex=False)
        flooder = soak.fork.Process(
            target=bench._flood,
            args=(soak.ingest, start_at, stop_at, flood_sender, FLOOD_RATE_HZ),
            daemon=True,
        )
        flooder.start()
        # the fault schedule: (time, kind, generator)
        faults: list[tuple[float, str, int]] = [
            # the cut falls between the two server restarts, apart from both
            (begin + duration / 3, "server restart", -1),
            (begin + 2 * duration / 3, "server restart", -1),
            (begin + duration / 2, "network cut", rng.randrange(args.generators)),
        ]
        for k in range(args.restarts):
            at = begin + duration * (k + 0.5) / max(args.restarts, 1) + rng.uniform(-2.0, 2.0)
            faults.append((at, "client restart", rng.randrange(args.generators)))
        faults.sort()
        viewer = context.socket(zmq.SUB)
        viewer.setsockopt(zmq.LINGER, 0)
        viewer.setsockopt(zmq.RCVHWM, 200_000)
        viewer.setsockopt(zmq.SUBSCRIBE, transport.UPDATE_TOPIC)
        address = transport.ServerAddress("127.0.0.1", soak.base)
        viewer.connect(address.scene)
        # (user, session) -> (send time of each sequence from base (NaN: not arrived), base);
        # preallocated: no object per state. A generator's sequences start at 0, a real
        # client's (started before the soak) at the first one seen.
        capacity = bench._capacity(start_at, stop_at, args.rate)
        compose_capacity = bench._capacity(start_at, stop_at + 2.0, 2.0 * args.rate)
        compose_users = set(soak.compose_users)
        seen: dict[tuple[str, str], tuple[np.ndarray, int]] = {}
        last_seen: dict[str, float] = {}  # user -> newest send time seen
        outages: list[tuple[float, float, set[str] | None]] = []  # (from, to, users; None: all)
        events: list[dict[str, Any]] = []
        waiting: list[dict[str, Any]] = []  # faults whose avatars are not all back yet
        print(f"bench soak: {args.clients} operators x {args.rate:g} Hz for {args.minutes:g} min, "
              f"{len(faults)} faults, server on {address.ingest}", file=sys.stderr)  # fmt: skip
        next_progress = begin + 60.0
        lock = threading.Lock()
        finished = threading.Event()

        def inject() -> None:
            """The fault schedule, in its own thread: the viewer below never stalls."""
            memory_at = begin
            while time.time() < stop_at - 5.0:
                now = time.time()
                pid = soak.server_pid() if memory_at and now >= memory_at else None
                if pid is not None:
                    soak.lifetimes[-1]["rss_mb_start"] = _rss_mb(pid)
                    memory_at = 0.0
                if not faults or now < faults[0][0]:
                    time.sleep(0.05)
                    continue
                at, kind, group = faults.pop(0)
                every = [u for g in soak.groups for u in g] + soak.compose_users
                affected = soak.groups[group] if group >= 0 else every
                outage: tuple[float, float, set[str] | None]
                if kind == "server restart":
                    killed = time.time()
                    soak.stop_server()
                    up = soak.start_server()
                    # what was in flight to the killed server (its batch, the sockets) is lost
                    # with it: the outage starts IN_FLIGHT_S before the kill
                    outage = (killed - IN_FLIGHT_S, up + SETTLE_S, None)
                    memory_at = up + WARMUP_S  # the new lifetime's first memory figure
                    resumed = up
                elif kind == "client restart":
                    stopped = time.time()
                    soak.stop_generator(group)
                    time.sleep(0.3)
                    resumed = time.time()
                    # what a stopped client had queued but not sent, and what its new
                    # session sends while the server still holds the name for the old one
                    # (until its timeout), is the fault's: the outage lasts until it is back
                    outage = (stopped - 0.2, math.inf, set(affected))
                    soak.start_generator(group, resumed, stop_at)
                else:  # network cut
                    cut_at = time.time()
                    affected, resumed = soak.cut(group)
                    # a real client's connection is replaced only after its heartbeat
                    # timeout and a reconnect: the outage lasts until it is back
                    outage = (cut_at, math.inf if soak.stack else resumed, set(affected))
                event = {"kind": kind, "at_s": round(at - start_at, 2), "avatars": len(affected)}
                with lock:
                    outages.append(outage)
                    events.append(event)
                    waiting.append({"event": event, "users": set(affected), "since": resumed,
                                    "outage": len(outages) - 1})  # fmt: skip
            # the clients it restarted die with the thread that forked them (their parent
            # death signal): it stays until they have reported
            finished.wait(timeout=120.0)

        injector = threading.Thread(target=inject, name="faults", daemon=True)
        injector.start()
        while time.time() < stop_at + 1.5:
            now = time.time()
            if now >= next_progress:
                next_progress += 60.0
                print(f"bench soak: {(now - start_at) / 60.0:.1f} min, {len(events)} faults so "
                      "far", file=sys.stderr)  # fmt: skip
            if not viewer.poll(10, zmq.POLLIN):
                continue
            for _ in range(2000):
                try:
                    frames = viewer.recv_multipart(zmq.NOBLOCK)
                except zmq.Again:
                    break
                received = time.time()
                # a fresh message each time: upb's arena of a reused one keeps every
                # message ever parsed into it (1.5x the bytes; 16 MB/s here)
                message = pb.SceneStateView()
                message.ParseFromString(frames[1])
                for state in message.avatars:
                    key = (state.user, state.session_id)
                    entry = seen.get(key)
                    if entry is None:  # a new session: room for every sequence it can send
                        real = state.user in compose_users
                        entry = seen[key] = (
                            np.full(compose_capacity if real else capacity, np.nan),
                            state.sequence if real else 0,
                        )
                    times, base = entry
                    if 0 <= state.sequence - base < times.size:
                        times[state.sequence - base] = state.send_time_s
                    # back: a state the client sent after the fault (a queued older one is not)
                    last_seen[state.user] = max(last_seen.get(state.user, 0.0), state.send_time_s)
                with lock:
                    for pending in list(waiting):
                        pending["users"] = {
                            u for u in pending["users"] if last_seen.get(u, 0.0) <= pending["since"]
                        }
                        if not pending["users"]:
                            back = round(received - pending["since"], 3)
                            pending["event"]["back_after_s"] = back
                            low, high, users = outages[pending["outage"]]
                            outages[pending["outage"]] = (low, min(high, received), users)
                            waiting.remove(pending)
        for pending in waiting:
            pending["event"]["back_after_s"] = None  # not all back by the end
        probe = query(address, 2.0, context=context)
        viewer.close(linger=0)
        for group in list(soak.generators):
            soak.stop_generator(group)
        finished.set()
        injector.join(timeout=30)
        reports = soak.reports
        flood = flood_receiver.recv() if flood_receiver.poll(10.0) else {"hostile_sent": 0}
    finally:
        # a second SIGTERM or Ctrl-C must not cut the clean-up short (a stack left up)
        with signals_ignored():
            for process in list(soak.generators.values()) + ([flooder] if flooder else []):
                if process.is_alive():
                    process.kill()
            soak.stop_server()
            if soak.stack is not None:
                soak.stack.down()
            context.destroy(linger=0)  # term() would wait for ever for a socket left open

    def in_outage(user: str, stamps: np.ndarray) -> np.ndarray:
        inside = np.zeros(len(stamps), dtype=bool)
        for low, high, users in outages:
            if users is None or user in users:
                inside |= (stamps >= low) & (stamps <= high)
        return inside

    sent = lost = 0
    for report in reports:
        for user, (sequences, stamps) in zip(report["users"], report["sent"], strict=True):
            entry = seen.get((user, f"bench-{user}{report['session']}"))
            counted = sequences[~in_outage(user, stamps)]
            sent += len(counted)
            arrived = ~np.isnan(entry[0][counted]) if entry is not None else np.zeros(0, bool)
            lost += len(counted) - int(np.count_nonzero(arrived))
    real_sent, real_lost, real_lost_at = _real_client_losses(
        seen, compose_users, in_outage, begin, stop_at
    )
    backs = [event["back_after_s"] for event in events]
    worst_back = None if any(b is None for b in backs) or not backs else max(backs)
    growths = [
        (life["rss_mb_end"] - life["rss_mb_start"]) / life["rss_mb_start"]
        for life in soak.lifetimes
        if "rss_mb_start" in life and "rss_mb_end" in life and life["rss_mb_start"] > 0
    ]
    results = {
        "minutes": args.minutes,
        "operators": args.clients,
        "rate_hz": args.rate,
        "states_sent_outside_outages": sent + real_sent,
        "states_lost_outside_outages": lost + real_lost,
        "real_clients": {"users": sorted(compose_users), "states_outside_outages": real_sent,
                         "lost_outside_outages": real_lost,
                         "lost_at_s": [round(t - start_at, 3) for t in real_lost_at[:50]]},
        "faults": events,
        "worst_back_after_s": worst_back,
        "server_lifetimes": [
            {key: round(value - (start_at if key == "started_s" else 0.0), 2)
             for key, value in life.items() if key != "pid"}
            for life in soak.lifetimes
        ],  # fmt: skip
        "server_memory_growth_max": round(max(growths), 4) if growths else None,
        "hostile_sent": flood["hostile_sent"],
        "server_rejected_last_lifetime": dict(probe.rejected) if probe is not None else None,
        "cpu_count": os.cpu_count(),
        "load_average_1min": round(os.getloadavg()[0], 2),
        "stack": "compose" if soak.stack is not None else "processes",
        "compose_project": soak.stack.project if soak.stack is not None else None,
        "network_cut": (
            f"docker network disconnect of client-{soak.compose_users[-1]}'s container for "
            f"{CUT_S:g} s" if soak.stack is not None
            else f"SIGSTOP of one client process for {CUT_S:g} s"
        ),
    }  # fmt: skip
    results["meets_target"] = bool(
        lost + real_lost == TARGET["lost"]
        and worst_back is not None
        and worst_back <= TARGET["back_within_s"]
        and growths
        and max(growths) < TARGET["memory_growth"]
    )
    return results


def _real_client_losses(
    seen: dict[tuple[str, str], tuple[np.ndarray, int]],
    users: set[str],
    in_outage: Any,
    begin: float,
    stop_at: float,
) -> tuple[int, int, list[float]]:
    """States of the real clients sent outside the outages, of them lost, and when.

    A real client numbers its ticks: a sequence missing between two that
    arrived is a lost state, sent at a time interpolated from its neighbours'.
    Only what was sent between ``begin`` and ``stop_at`` counts. The times are the
    lost states' (interpolated) send times, wall clock, s.
    """
    sent = lost = 0
    lost_at: list[float] = []
    for (user, _), (times, _) in seen.items():
        if user not in users:
            continue
        arrived = np.flatnonzero(~np.isnan(times))
        if arrived.size < 2:
            continue
        every = np.arange(arrived[0], arrived[-1] + 1)
        stamps = np.interp(every, arrived, times[arrived])
        counted = every[(stamps >= begin) & (stamps <= stop_at) & ~in_outage(user, stamps)]
        sent += counted.size
        missing = np.isnan(times[counted])
        lost += int(np.count_nonzero(missing))
        lost_at += stamps[np.isin(every, counted[missing])].tolist()
    return sent, lost, sorted(lost_at)


def run(args: argparse.Namespace) -> int:
    """Soak and print; 2 on bad options."""
    if not (0.1 <= args.minutes <= 24 * 60 and 1 <= args.clients <= 1000):
        print("footfall bench soak: expected 0.1..1440 minutes, 1..1000 clients", file=sys.stderr)
        return 2
    if args.compose is not None and not args.compose.is_file():
        print(f"footfall bench soak: no compose file at {args.compose}", file=sys.stderr)
        return 2
    from footfall.demo import OPERATORS

    reserved = len(OPERATORS) if args.compose is not None else 0  # the stack's real clients
    if not (1 <= args.generators <= args.clients - reserved and 0 < args.rate <= 1000
            and args.restarts >= 0):  # fmt: skip
        print("footfall bench soak: expected 1 <= generators <= clients"
              + (f" - {reserved} (the stack's real clients)" if reserved else "")
              + ", 0 < rate <= 1000, restarts >= 0", file=sys.stderr)  # fmt: skip
        return 2
    try:
        with terminate_on_signals():
            results = measure(args)
    except RuntimeError as error:  # no Docker engine, a compose command that failed
        print(f"footfall bench soak: {error}", file=sys.stderr)
        return 1
    text = json.dumps(results, indent=2)
    print(text)
    if args.json is not None:
        args.json.write_text(text + "\n")
    return 0
