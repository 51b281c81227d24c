"""``footfall bench planner``: per-tick step planning time on a walking sequence.

By default the sequence is a deterministic synthetic walk made here (no files;
``--clip`` times a recorded walk with ground-truth feet instead): the CoM
follows a circle of radius 4 m at 1.1 m/s with a lateral sway toward the
stance foot and a small vertical bob, and the stance feet alternate along the
path every half gait cycle (single support; the swing foot is the other one).
The measured ZMP comes from the CoM's analytic acceleration (SPEC §1). Every
tick times ``Planner.plan`` end to end: validation, r_i, the captured test,
the R search, the α search with its one batched capture-problem solve, t_c.
Wall time (``tick_ms_*``) and this thread's CPU time (``tick_cpu_ms_*``, which
leaves out the time the thread waited for a core on a shared machine) are both
reported, with the 1-minute load average at the end of the run.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from collections import Counter
from pathlib import Path

import numpy as np

from footfall.solver.baselines import METHODS
from footfall.solver.planner import Planner, PlannerConfig
from footfall.solver.polygons import sole_polygon
from footfall.solver.step_plan import PlannerInput
from footfall.solver.zmp import measured_zmp

RATE_HZ = 100.0
SPEED_M_S = 1.1
RADIUS_M = 4.0
STEP_PERIOD_S = 0.55
STEP_WIDTH_M = 0.2
SWAY_M = 0.035
BOB_M = 0.02
COM_HEIGHT_M = 0.95


def _com(times: np.ndarray) -> np.ndarray:
    """``(T, 3)`` CoM of the synthetic walk at ``times`` (s)."""
    arc = SPEED_M_S * times
    angle = arc / RADIUS_M
    path = np.column_stack((RADIUS_M * np.sin(angle), RADIUS_M * (1.0 - np.cos(angle))))
    left = np.column_stack((-np.sin(angle), np.cos(angle)))
    # stance alternates every STEP_PERIOD_S, starting on the left foot: sway toward it
    sway = SWAY_M * np.sin(math.pi * times / STEP_PERIOD_S)
    height = COM_HEIGHT_M + BOB_M * np.cos(2.0 * math.pi * times / STEP_PERIOD_S)
    return np.column_stack((path + sway[:, None] * left, height))


def synthetic_walk(duration_s: float = 20.0) -> list[PlannerInput]:
    """Planner inputs of the synthetic walk, one per 100 Hz tick.

    Args:
        duration_s: Length of the walk, in s, > 0.

    Returns:
        The ``PlannerInput`` of every tick.
    """
    times = np.arange(0.0, duration_s, 1.0 / RATE_HZ)
    step = 1e-4
    position = _com(times)
    velocity = (_com(times + step) - _com(times - step)) / (2.0 * step)
    acceleration = (_com(times + step) - 2.0 * position + _com(times - step)) / step**2
    zmp = measured_zmp(position, acceleration, 0.0)
    inputs = []
    for index, t in enumerate(times):
        stance = int(t // STEP_PERIOD_S)
        stance_side = 1 if stance % 2 == 0 else -1  # +1: the left foot stands
        arc = SPEED_M_S * (stance + 0.5) * STEP_PERIOD_S
        angle = arc / RADIUS_M
        centre = np.array(
            [RADIUS_M * math.sin(angle), RADIUS_M * (1.0 - math.cos(angle))]
        ) + stance_side * 0.5 * STEP_WIDTH_M * np.array([-math.sin(angle), math.cos(angle)])
        inputs.append(
            PlannerInput(
                com_position=position[index],
                com_velocity=velocity[index],
                zmp=zmp[index],
                support_polygon=sole_polygon(centre, angle, 0.25, 0.10),
                support_centre=np.array([centre[0], centre[1], 0.0]),
                heading=angle,
                swing_side=-stance_side,
            )
        )
    return inputs


def recorded_walk(path: Path) -> list[PlannerInput]:
    """Planner inputs from a tracking CSV that has the ground-truth feet (``data/mocap``).

    The tracked pelvis is the CoM (resampled to 100 Hz, zero-phase 6 Hz
    low-pass, central differences); the stance foot is the lower ankle, its
    sole a rectangle under the ankle along the pelvis heading, on the floor of
    the lowest foot point. The truth columns only place the support here: the
    bench measures planning time, not reconstruction quality.

    Args:
        path: A tracking CSV with ``left_foot`` and ``right_foot`` columns.

    Returns:
        The ``PlannerInput`` of every tick.

    Raises:
        ValueError: an unreadable file or one without the foot columns.
    """
    from scipy.signal import butter, filtfilt

    from footfall.client.estimation import heading_from_quaternion
    from footfall.client.sources import load_recording
    from footfall.client.tracking import PELVIS, TRUTH_PARTS

    recording = load_recording(str(path), rate_hz=RATE_HZ)
    feet = recording.truth[:, [TRUTH_PARTS.index("left_foot"), TRUTH_PARTS.index("right_foot")]]
    if not np.all(np.isfinite(feet)):
        raise ValueError(f"clip: expected left_foot and right_foot columns in {path}, got none")
    numerator, denominator = butter(2, 6.0 / (0.5 * RATE_HZ))
    position = filtfilt(numerator, denominator, recording.positions[:, PELVIS], axis=0)
    velocity = np.gradient(position, 1.0 / RATE_HZ, axis=0)
    acceleration = np.gradient(velocity, 1.0 / RATE_HZ, axis=0)
    floor = float(np.min(recording.truth[..., 2]))
    zmp = measured_zmp(position, acceleration, floor)
    inputs = []
    heading = 0.0
    for index in range(position.shape[0]):
        quaternion = recording.orientations[index, PELVIS]
        if np.all(np.isfinite(quaternion)):
            heading = heading_from_quaternion(quaternion)
        stance = int(np.argmin(feet[index, :, 2]))  # 0: left foot stands
        centre = feet[index, stance, :2]
        planar = zmp[index] if np.all(np.isfinite(zmp[index])) else position[index, :2]
        inputs.append(
            PlannerInput(
                com_position=position[index],
                com_velocity=velocity[index],
                zmp=planar,
                support_polygon=sole_polygon(centre, heading, 0.25, 0.10),
                support_centre=np.array([centre[0], centre[1], floor]),
                heading=heading,
                swing_side=-1 if stance == 0 else 1,
            )
        )
    return inputs


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``footfall bench planner``."""
    parser.add_argument("--method", choices=METHODS, default="cps", help="planner method")
    parser.add_argument(
        "--duration", type=float, default=20.0, help="length of the synthetic walk, in s"
    )
    parser.add_argument("--repeat", type=int, default=3, help="passes over the walk")
    parser.add_argument(
        "--clip", type=Path, default=None, metavar="CSV",
        help="time a recorded walk instead (a tracking CSV with ground-truth feet, e.g. "
        "../shared/data/mocap/bandai2_walk_normal.csv); default: the synthetic walk",
    )
    parser.add_argument("--backend", default="fast", help="capture-problem backend")
    parser.add_argument("--json", type=Path, default=None, metavar="OUT",
                        help="also write the figures as a flat JSON object to OUT")


def run(args: argparse.Namespace) -> int:
    """Time ``Planner.plan`` on every tick of the walk; print (and save) the figures."""
    if not math.isfinite(args.duration) or args.duration <= 0.0:
        print(f"footfall bench planner: --duration must be > 0 s, got {args.duration}",
              file=sys.stderr)
        return 2
    if args.repeat < 1:
        print(f"footfall bench planner: --repeat must be >= 1, got {args.repeat}",
              file=sys.stderr)
        return 2
    try:
        planner = Planner(PlannerConfig(method=args.method, backend=args.backend))
    except (ValueError, KeyError) as error:
        print(f"footfall bench planner: {error}", file=sys.stderr)
        return 2
    if args.clip is None:
        inputs = synthetic_walk(args.duration)
        sequence = "synthetic-walk"
        described = f"synthetic walk (circle r={RADIUS_M} m, {SPEED_M_S} m/s)"
    else:
        try:
            inputs = recorded_walk(args.clip)
        except (ValueError, OSError) as error:
            print(f"footfall bench planner: {error}", file=sys.stderr)
            return 2
        sequence = f"clip:{args.clip.name}"
        described = f"recorded clip {args.clip}"
    print(f"planner bench: {described}, {len(inputs)} ticks at {RATE_HZ:.0f} Hz, method "
          f"{args.method}, backend {args.backend}, {args.repeat} passes", file=sys.stderr)
    for planner_input in inputs[:50]:  # warm-up
        planner.plan(planner_input)
    samples, cpu_samples = [], []
    statuses: Counter[str] = Counter()
    for repeat in range(args.repeat):
        for planner_input in inputs:
            start, cpu_start = time.perf_counter(), time.thread_time()
            plan = planner.plan(planner_input)
            cpu_samples.append(time.thread_time() - cpu_start)
            samples.append(time.perf_counter() - start)
            if repeat == 0:
                statuses[plan.status] += 1
        print(f"  pass {repeat + 1}/{args.repeat} done", file=sys.stderr)
    milliseconds = np.array(samples) * 1e3
    cpu_milliseconds = np.array(cpu_samples) * 1e3
    figures: dict[str, object] = {
        "target": "planner",
        "sequence": sequence,
        "method": args.method,
        "backend": args.backend,
        "ticks": int(milliseconds.size),
        "tick_ms_median": float(np.median(milliseconds)),
        "tick_ms_mean": float(np.mean(milliseconds)),
        "tick_ms_p90": float(np.percentile(milliseconds, 90)),
        "tick_ms_p99": float(np.percentile(milliseconds, 99)),
        "tick_ms_max": float(np.max(milliseconds)),
        "tick_cpu_ms_median": float(np.median(cpu_milliseconds)),
        "tick_cpu_ms_p99": float(np.percentile(cpu_milliseconds, 99)),
        "load_average_1min": float(os.getloadavg()[0]),
        "feasible_fraction": statuses["feasible"] / len(inputs),
        "captured_fraction": statuses["captured"] / len(inputs),
        "fallback_fraction": statuses["fallback"] / len(inputs),
    }
    for key, value in figures.items():
        print(f"{key}: {value:.4f}" if isinstance(value, float) else f"{key}: {value}")
    if args.json is not None:
        try:
            args.json.write_text(json.dumps(figures, indent=2) + "\n")
        except OSError as error:
            print(f"footfall bench planner: cannot write {args.json}: {error}", file=sys.stderr)
            return 2
    return 0
