"""``footfall bench latency``: motion-to-photon through client, server and viewer.

For each operator count: a ``footfall server`` process, one real ``footfall
client`` (a synthetic walker: its tracking sample is stamped as it reaches
the client, so its figures include the whole client tick), load generators
for the other operators (``footfall.server.bench``: pre-encoded states,
stamped as they are sent), and a headless ``footfall viewer --latency``
drawing the live scene offscreen (EGL) as fast as it can, which times every
state it draws from its sample to the end of the first frame that shows it
(its pixels read back), split per stage (``footfall.latency``). Every process
runs on this machine, so every stamp comes from one clock.

Reported per operator count: p50 / p99 / max of motion-to-photon and of each
stage, over all operators and for the real client alone.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from footfall.latency import STAGES

TARGET_P99_MS = {16: 20.0}
"""The issue's goal: motion-to-photon p99 with 16 operators and the viewer on this machine."""

REAL_CLIENT = "op-000"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``footfall bench latency``."""
    parser.add_argument(
        "--operators",
        default="1,16,64",
        metavar="N[,N...]",
        help="operator counts to measure, one run each",
    )
    parser.add_argument("--seconds", type=float, default=8.0, help="viewer run per count, s")
    parser.add_argument("--rate", type=float, default=100.0, help="states per operator per s")
    parser.add_argument(
        "--fps", type=float, default=240.0,
        help="the viewer's frame pace (above what it can draw: every frame starts when the "
        "previous one is done)",
    )  # fmt: skip
    parser.add_argument("--width", type=int, default=1280, help="viewer frame width, px")
    parser.add_argument("--height", type=int, default=720, help="viewer frame height, px")
    parser.add_argument("--json", type=Path, default=None, metavar="OUT", help="write results here")


def _counts(text: str) -> list[int]:
    counts = [int(part) for part in text.split(",") if part.strip()]
    if not counts or any(not 1 <= count <= 256 for count in counts):
        raise ValueError(f"--operators: expected counts in 1..256, got {text!r}")
    return counts


def _start(arguments: list[str], log: Path) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "footfall.cli", *arguments],
        stdout=subprocess.DEVNULL,
        stderr=log.open("wb"),
        start_new_session=True,
    )


def _wait_for_avatars(base: int, count: int, timeout_s: float) -> None:
    from footfall.server import transport
    from footfall.server.probe_cli import query

    address = transport.ServerAddress("127.0.0.1", base)
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        reply = query(address, 2.0)
        if reply is not None and sum(a.has_skeleton for a in reply.avatars) >= count:
            return
        time.sleep(0.2)
    raise RuntimeError(f"{count} operators did not all reach the server within {timeout_s:g} s")


def measure(count: int, args: argparse.Namespace, folder: Path) -> dict[str, Any]:
    """One run with ``count`` operators; its results."""
    from footfall.server import bench as network

    base = network._free_base_port()
    processes: list[subprocess.Popen] = []
    try:
        server = _start(["server", "--port", str(base), "--quiet"], folder / "server.log")
        processes.append(server)
        network._wait_listening(base + 2, server, timeout_s=120.0)
        processes.append(
            _start(
                ["client", "--server", f"127.0.0.1:{base}", "--user", REAL_CLIENT,
                 "--source", "synthetic:figure8?duration=3600", "--height", "1.75",
                 "--rate", f"{args.rate:g}", "--quiet"],
                folder / "client.log",
            )
        )  # fmt: skip
        others = [f"bench-{k:03d}" for k in range(1, count)]
        start_at = time.time() + 0.5
        with network.LoadGenerators(
            f"tcp://127.0.0.1:{base}", others, args.rate, start_at, start_at + args.seconds + 120
        ):
            _wait_for_avatars(base, count, timeout_s=120.0)
            report = folder / f"latency-{count}.json"
            viewer = _start(
                ["viewer", "--server", f"127.0.0.1:{base}", "--headless",
                 "--seconds", f"{args.seconds:g}", "--fps", f"{args.fps:g}", "--samples", "0",
                 "--width", str(args.width), "--height", str(args.height), "--wait", "30",
                 "--snapshot", str(folder / f"last-{count}.png"), "--latency", str(report)],
                folder / "viewer.log",
            )  # fmt: skip
            processes.append(viewer)
            status = viewer.wait(timeout=args.seconds + 180.0)
        if status != 0 or not report.exists():
            log = (folder / "viewer.log").read_text(errors="replace")[-2000:]
            raise RuntimeError(f"the viewer exited {status}: {log}")
        summary = json.loads(report.read_text())
        frames = _frames(folder / "viewer.log")
    finally:
        for process in reversed(processes):
            network.stop_process(process)
    return {
        "operators": count,
        "drawn_states": summary["drawn_states"],
        "superseded_states": summary["superseded_states"],
        "frames": frames,
        "frame_rate": round(frames / args.seconds, 1) if frames else None,
        "all_operators": summary["stages"],
        "real_client": summary["users"].get(REAL_CLIENT),
    }


def _frames(log: Path) -> int | None:
    """Frames the viewer rendered (its last log line says)."""
    for line in reversed(log.read_text(errors="replace").splitlines()):
        if "rendered " in line and " frame(s)" in line:
            return int(line.split("rendered ", 1)[1].split(" ", 1)[0])
    return None


def _table(results: list[dict[str, Any]]) -> str:
    lines = [
        "operators  frames/s  motion-to-photon p50/p99/max ms   "
        + "  ".join(f"{name} p50/p99" for name in STAGES[:-1])
    ]
    for result in results:
        stages = result["all_operators"]
        total = stages["motion_to_photon"]
        lines.append(
            f"{result['operators']:>9}  {result['frame_rate'] or float('nan'):>8.1f}  "
            f"{total['p50_ms']:>8.2f} / {total['p99_ms']:>6.2f} / {total['max_ms']:>6.2f}"
            + "".join(
                f"  {stages[name]['p50_ms']:>8.2f} / {stages[name]['p99_ms']:<6.2f}"
                for name in STAGES[:-1]
            )
        )
        own = result["real_client"]
        if own is not None:
            lines.append(
                f"{'':>9}  real client alone: motion-to-photon p50 "
                f"{own['motion_to_photon']['p50_ms']:.2f} / p99 "
                f"{own['motion_to_photon']['p99_ms']:.2f} ms, its tick (tracking->publish) "
                f"p50 {own['tracking_to_publish']['p50_ms']:.2f} / p99 "
                f"{own['tracking_to_publish']['p99_ms']:.2f} ms"
            )
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    """Measure every operator count; 2 on bad options, 1 when a run failed."""
    try:
        counts = _counts(args.operators)
        if not (0 < args.seconds <= 600 and 0 < args.rate <= 1000 and 1 <= args.fps <= 1000):
            raise ValueError(
                "expected 0 < --seconds <= 600, 0 < --rate <= 1000, 1 <= --fps <= 1000"
            )
    except ValueError as error:
        print(f"footfall bench latency: {error}", file=sys.stderr)
        return 2
    results = []
    with tempfile.TemporaryDirectory(prefix="footfall-latency-") as folder:
        for count in counts:
            print(f"bench latency: {count} operator(s), viewer for {args.seconds:g} s ...",
                  file=sys.stderr)  # fmt: skip
            try:
                results.append(measure(count, args, Path(folder)))
            except (RuntimeError, subprocess.TimeoutExpired) as error:
                print(f"footfall bench latency: {count} operators: {error}", file=sys.stderr)
                return 1
    data: dict[str, Any] = {
        "runs": results,
        "cpu_count": os.cpu_count(),
        "load_average_1min": round(os.getloadavg()[0], 2),
        "viewer": f"{args.width}x{args.height}, headless (EGL), no multisampling",
    }
    for count, goal in TARGET_P99_MS.items():
        for result in results:
            if result["operators"] == count:
                data[f"meets_target_{count}"] = (
                    result["all_operators"]["motion_to_photon"]["p99_ms"] <= goal
                )
    print(_table(results))
    print(f"machine: {data['cpu_count']} CPUs, load {data['load_average_1min']}")
    if args.json is not None:
        args.json.write_text(json.dumps(data, indent=2) + "\n")
    return 0
