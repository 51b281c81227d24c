"""``footfall bench soak``: many operators for minutes while faults are injected.

The layout of ``footfall bench network`` (a real server subprocess, load
generator processes of lightweight clients, this process as the viewer), run
for ``--minutes`` while, on a fixed schedule:

* clients are stopped (SIGTERM) and restarted at random, each restart a new
  session, as a real client's is;
* the server is restarted twice (at a third and two thirds of the run);
* one generator's traffic is cut for ``CUT_S`` (SIGSTOP, then SIGCONT: its
  sockets fall silent as a cut cable makes them; in the compose stack
  ``docker network disconnect`` is the same fault);
* a flooding connection (``footfall.server.bench._flood``) sends garbage at
  ``FLOOD_RATE_HZ`` throughout.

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

from footfall.processes import terminate_on_signals
from footfall.server import bench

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
        self.args = args
        self.base = bench._free_base_port()
        self.ingest = f"tcp://127.0.0.1:{self.base}"
        self.fork = multiprocessing.get_context("fork")
        users = [f"soak-{k:03d}" for k in range(args.clients)]
        self.groups = [users[g :: args.generators] for g in range(args.generators)]
        self.phases = [[k / args.clients for k in range(g, args.clients, args.generators)]
                       for g in range(args.generators)]  # fmt: skip
        self.generators: dict[int, Any] = {}
        self.pipes: dict[int, Any] = {}
        self.reports: list[dict[str, Any]] = []
        self.incarnations = [0] * args.generators
        self.server: subprocess.Popen | None = None
        self.server_log = tempfile.TemporaryFile()
        self.lifetimes: list[dict[str, float]] = []

    def start_server(self) -> float:
        """Start the server; the time it listens."""
        self.server = subprocess.Popen(
            [sys.executable, "-m", "footfall.cli", "server", "--port", str(self.base), "--quiet"],
            stdout=subprocess.DEVNULL, stderr=self.server_log, start_new_session=True,
        )
        bench._wait_listening(self.base + 2, self.server, timeout_s=120.0)
        self.lifetimes.append({"started_s": time.time(), "pid": float(self.server.pid)})
        return time.time()

    def stop_server(self) -> None:
        if self.server is None:
            return
        lifetime = self.lifetimes[-1]
        lifetime["rss_mb_end"] = _rss_mb(self.server.pid)
        self.server.send_signal(signal.SIGTERM)
        try:
            self.server.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.server.kill()
            self.server.wait(timeout=10)
        self.server = None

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
            (begin + duration / 3, "server restart", -1),
            (begin + 2 * duration / 3, "server restart", -1),
            (begin + duration / 2 + 7.0, "network cut", rng.randrange(args.generators)),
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
        # (user, session) -> which sequences arrived (preallocated: no object per state)
        capacity = bench._capacity(start_at, stop_at, args.rate)
        seen: dict[tuple[str, str], np.ndarray] = {}
        last_seen: dict[str, float] = {}  # user -> newest send time seen
        outages: list[tuple[float, float, set[str] | None]] = []  # (from, to, users; None: all)
        events: list[dict[str, Any]] = []
        waiting: list[dict[str, Any]] = []  # faults whose avatars are not all back yet
        message = pb.SceneStateView()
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
                if memory_at and now >= memory_at and soak.server is not None:
                    soak.lifetimes[-1]["rss_mb_start"] = _rss_mb(soak.server.pid)
                    memory_at = 0.0
                if not faults or now < faults[0][0]:
                    time.sleep(0.05)
                    continue
                at, kind, group = faults.pop(0)
                affected = soak.groups[group] if group >= 0 else [u for g in soak.groups for u in g]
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
                    process = soak.generators[group]
                    os.kill(process.pid, signal.SIGSTOP)
                    time.sleep(CUT_S)
                    os.kill(process.pid, signal.SIGCONT)
                    resumed = time.time()
                    outage = (resumed - CUT_S, resumed, set(affected))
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
                message.ParseFromString(frames[1])
                for state in message.avatars:
                    key = (state.user, state.session_id)
                    arrived = seen.get(key)
                    if arrived is None:  # a new session: room for every sequence it can send
                        arrived = seen[key] = np.zeros(capacity, dtype=bool)
                    if state.sequence < capacity:
                        arrived[state.sequence] = True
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
        for process in list(soak.generators.values()) + ([flooder] if flooder else []):
            if process.is_alive():
                process.kill()
        soak.stop_server()
        context.term()
    sent = lost = 0
    for report in reports:
        for user, (sequences, stamps) in zip(report["users"], report["sent"], strict=True):
            arrived = seen.get((user, f"bench-{user}{report['session']}"))
            inside = np.zeros(len(stamps), dtype=bool)
            for low, high, users in outages:
                if users is None or user in users:
                    inside |= (stamps >= low) & (stamps <= high)
            counted = sequences[~inside]
            sent += len(counted)
            lost += len(counted) if arrived is None else int(np.count_nonzero(~arrived[counted]))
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
        "states_sent_outside_outages": sent,
        "states_lost_outside_outages": lost,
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
        "network_cut": "SIGSTOP of one client process for 3 s (docker network disconnect in "
                       "the compose stack is the same fault, not run here)",
    }  # fmt: skip
    results["meets_target"] = bool(
        lost == TARGET["lost"]
        and worst_back is not None
        and worst_back <= TARGET["back_within_s"]
        and growths
        and max(growths) < TARGET["memory_growth"]
    )
    return results


def run(args: argparse.Namespace) -> int:
    """Soak and print; 2 on bad options."""
    if not (0.1 <= args.minutes <= 24 * 60 and 1 <= args.clients <= 1000):
        print("footfall bench soak: expected 0.1..1440 minutes, 1..1000 clients", file=sys.stderr)
        return 2
    if not (1 <= args.generators <= args.clients and 0 < args.rate <= 1000 and args.restarts >= 0):
        print("footfall bench soak: expected 1 <= generators <= clients, 0 < rate <= 1000, "
              "restarts >= 0", file=sys.stderr)  # fmt: skip
        return 2
    with terminate_on_signals():
        results = measure(args)
    text = json.dumps(results, indent=2)
    print(text)
    if args.json is not None:
        args.json.write_text(text + "\n")
    return 0
