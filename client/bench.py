"""``footfall bench client``: the whole client tick, with the IK and planner shares.

Runs one avatar over a synthetic walking sequence (the same code path as
``footfall client``, without the socket) and times every tick with
``time.perf_counter``: the whole ``Avatar.step`` and, separately, the body
IK and the step planner inside it. Timing goals are checked here, never in
tests (SPEC §10: the whole tick <= 1 ms median, IK <= 0.5 ms median).
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from pathlib import Path

import numpy as np

from footfall.client.avatar import Avatar, AvatarConfig
from footfall.state import METHODS

WARM_UP_TICKS = 20
"""Ticks run before timing starts (imports, caches, first solves)."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``footfall bench client``."""
    parser.add_argument(
        "--motion", default="synthetic:figure8", help="tracking source the avatar runs on"
    )
    parser.add_argument("--ticks", type=int, default=3000, help="ticks to time (100 Hz)")
    parser.add_argument("--method", choices=METHODS, default="cps", help="balance method")
    parser.add_argument("--json", metavar="OUT", help="also write the figures as JSON here")


def _summary(values_s: np.ndarray) -> dict[str, float]:
    milliseconds = values_s * 1e3
    return {
        "median": float(np.median(milliseconds)),
        "p90": float(np.percentile(milliseconds, 90)),
        "p99": float(np.percentile(milliseconds, 99)),
        "max": float(np.max(milliseconds)),
    }


def measure(motion: str, ticks: int, method: str) -> dict[str, float]:
    """Time ``ticks`` avatar ticks on ``motion``; figures in ms.

    Raises:
        ValueError: a bad motion spec or tick count.
    """
    from footfall.client.sources import open_source

    if ticks < 1:
        raise ValueError(f"ticks: expected at least 1, got {ticks}")
    source = open_source(motion)
    frames = list(source.frames())
    source.close()
    if not frames:
        raise ValueError(f"motion: {motion!r} gives no frames")
    avatar = Avatar(AvatarConfig(method=method))
    needed = ticks + WARM_UP_TICKS
    totals = np.empty(ticks)
    bodies = np.empty(ticks)
    planners = np.empty(ticks)
    offset = 0.0
    span = frames[-1].time_s - frames[0].time_s + 0.01
    for index in range(needed):
        frame = frames[index % len(frames)]
        if index and index % len(frames) == 0:
            offset += span
        if offset:
            frame = type(frame)(frame.time_s + offset, frame.positions, frame.orientations,
                                frame.truth, frame.flags)
        start = time.perf_counter()
        avatar.step(frame)
        elapsed = time.perf_counter() - start
        if index >= WARM_UP_TICKS:
            slot = index - WARM_UP_TICKS
            totals[slot] = elapsed
            bodies[slot] = avatar.last_timing.body_s
            planners[slot] = avatar.last_timing.planning_s
    total, body, planner = _summary(totals), _summary(bodies), _summary(planners)
    return {
        "ticks": float(ticks),
        "tick_ms_median": total["median"],
        "tick_ms_p90": total["p90"],
        "tick_ms_p99": total["p99"],
        "tick_ms_max": total["max"],
        "ik_ms_median": body["median"],
        "ik_ms_p99": body["p99"],
        "planner_ms_median": planner["median"],
        "planner_ms_p99": planner["p99"],
        "ik_share_median": float(np.median(bodies / totals)),
        "rest_ms_median": float(np.median(totals - bodies - planners) * 1e3),
    }


def run(args: argparse.Namespace) -> int:
    """Run the benchmark and print a table; returns the exit code."""
    try:
        figures = measure(args.motion, args.ticks, args.method)
    except ValueError as error:
        print(f"footfall bench client: {error}", file=sys.stderr)
        return 2
    print(f"client tick on {args.motion} ({args.method}, {args.ticks} ticks):")
    print(f"  whole tick  median {figures['tick_ms_median']:.3f} ms   "
          f"p99 {figures['tick_ms_p99']:.3f} ms   (goal: median <= 1 ms)")
    print(f"  body IK     median {figures['ik_ms_median']:.3f} ms   "
          f"p99 {figures['ik_ms_p99']:.3f} ms   (goal: median <= 0.5 ms)")
    print(f"  planner     median {figures['planner_ms_median']:.3f} ms   "
          f"p99 {figures['planner_ms_p99']:.3f} ms")
    print(f"  the rest    median {figures['rest_ms_median']:.3f} ms   "
          "(CoM filter, heading, gait, state)")
    if args.json:
        document = dict(figures)
        document_info = {
            "motion": args.motion,
            "method": args.method,
            "machine": f"{platform.machine()} {platform.processor() or ''}".strip(),
            "python": platform.python_version(),
        }
        path = Path(args.json)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps({**document, **document_info}, indent=2) + "\n")
    return 0
